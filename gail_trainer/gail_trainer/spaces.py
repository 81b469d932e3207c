"""Observation and action spaces of one agent slot, and the action scaling.

An agent slot is one robot of one environment. Its observation is the joint vector
``(34 + K,)`` float32 of :mod:`feature_aggregator.joint_obs`: the robot's 10 local values
(``LOCAL``), the 23 swarm features of its environment (``SWARM``), the episode time (``TIME``, s),
then the K extras of its
observation set (:mod:`swarm_robot.observation_sets`; none in the paper's).

The policy acts in the normalised box ``[-1, 1]^2``; :func:`to_physical` maps it
affinely to the robot's (v m/s, w rad/s) limits ``[0, 0.31] x [-1.9, 1.9]`` and
:func:`to_normalized` is its inverse. Demonstration actions are stored physical and
normalised when they become imitation trajectories, so the discriminator compares
generator and expert actions in the same (normalised) units.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from feature_aggregator.joint_obs import JOINT_LABELS, LOCAL, SWARM
from swarm_robot.observation_sets import OBSERVATIONS, check_observation
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW

OBS_DIM = len(JOINT_LABELS)
"""Length of the joint observation (10 local + 23 swarm features + the episode time)."""
N_LOCAL = LOCAL.stop - LOCAL.start
N_SWARM = SWARM.stop - SWARM.start
ACTION_LABELS = ("v", "w")
"""Physical action components: linear (m/s) and angular (rad/s) velocity."""

_LOW = np.asarray(ACTION_LOW, dtype=np.float64)
_HIGH = np.asarray(ACTION_HIGH, dtype=np.float64)


def observation_space(observation: str = "paper") -> spaces.Box:
    """The joint observation space of observation set ``observation``: (34 + K,) float32, unbounded
    (features are not normalised)."""
    return spaces.Box(-np.inf, np.inf, shape=(OBS_DIM + len(OBSERVATIONS[check_observation(observation)]),),
                      dtype=np.float32)


def action_space() -> spaces.Box:
    """The normalised action space ``[-1, 1]^2`` float32 the policy acts in."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def to_physical(action: np.ndarray) -> np.ndarray:
    """Normalised actions (..., 2), clipped to [-1, 1], -> physical (v m/s, w rad/s) float64."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return _LOW + (a + 1.0) * 0.5 * (_HIGH - _LOW)


def to_normalized(action: np.ndarray) -> np.ndarray:
    """Physical actions (..., 2) (v m/s, w rad/s) -> normalised float32, clipped to [-1, 1]."""
    a = np.asarray(action, dtype=np.float64)
    return np.clip(2.0 * (a - _LOW) / (_HIGH - _LOW) - 1.0, -1.0, 1.0).astype(np.float32)
