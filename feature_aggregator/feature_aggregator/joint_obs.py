"""Layout of the joint observation of one robot: its local values, its swarm's features, the episode time.

The vector has 34 values: the robot's 10 local observations
(:data:`swarm_robot.robot_model.OBS_LABELS`: |v|, 5 lidar sectors, ground
one-hot, bumper), the 23 swarm-level features of its environment
(:data:`feature_aggregator.features.FEATURE_LABELS`) and the time since the episode
started (s), then the K local extras of a beyond-paper observation set
(:mod:`swarm_robot.observation_sets`; K = 0 for the paper's), from ``EXTRAS_START`` on.
The policy reads only ``LOCAL`` and the extras; the paper's GAIL discriminator only ``SWARM``
(plus the action); the beyond-paper discriminator and critic may also read ``TIME``.
"""
from __future__ import annotations

import numpy as np

from feature_aggregator.features import FEATURE_LABELS
from swarm_robot.robot_model import OBS_LABELS

TIME_LABEL = "episode_time"
JOINT_LABELS = (*OBS_LABELS, *FEATURE_LABELS, TIME_LABEL)
"""The 34 labels of the joint observation, in order."""
LOCAL = slice(0, len(OBS_LABELS))
"""The robot's 10 local values."""
SWARM = slice(len(OBS_LABELS), len(OBS_LABELS) + len(FEATURE_LABELS))
"""The 23 swarm features."""
TIME = slice(SWARM.stop, SWARM.stop + 1)
"""The time since the episode started (s)."""
EXTRAS_START = TIME.stop
"""Where the local extras of an observation set begin."""
assert (LOCAL, SWARM, TIME) == (slice(0, 10), slice(10, 33), slice(33, 34))


def joint_obs(local: np.ndarray, features: np.ndarray, time: np.ndarray | float) -> np.ndarray:
    """Joint observations (..., E, N, 34 + K) float32.

    Args:
        local: (..., E, N, 10 + K) the 10 local values, then K extras.
        features: (..., E, 23) the swarm features of each env.
        time: seconds since the episode started, broadcastable to (..., E) (a scalar for one step).
    """
    local = np.asarray(local, dtype=np.float32)
    feats = np.asarray(features, dtype=np.float32)
    if local.shape[-1] < LOCAL.stop or feats.shape[-1] != SWARM.stop - SWARM.start:
        raise ValueError(f"need local (..., {LOCAL.stop} or more) and features (..., {SWARM.stop - SWARM.start}), "
                         f"got {local.shape} and {feats.shape}")
    if local.shape[:-2] != feats.shape[:-1]:
        raise ValueError(f"local {local.shape} and features {feats.shape} disagree on the leading axes")
    clock = np.broadcast_to(np.asarray(time, dtype=np.float32), feats.shape[:-1])
    swarm = np.concatenate((feats, clock[..., None]), axis=-1)
    swarm = np.broadcast_to(swarm[..., None, :], (*local.shape[:-1], swarm.shape[-1]))
    return np.concatenate((local[..., LOCAL], swarm, local[..., LOCAL.stop:]), axis=-1)
