"""Episodes as arrays per control step, and a demonstration script re-executed in-process.

:class:`Rollout` is the one episode type of the project: a script's, a recorded bag's
or a policy's (``gail_trainer.rollouts.run_policy``). :func:`rollout_script` replays a
script (how a script becomes demonstration data, and how a recorded bag is
re-simulated): the same :class:`~swarm_sim_node.engine.SwarmSim`,
:class:`~swarm_behaviors.controller.SwarmBehaviors`,
:class:`~feature_aggregator.features.SwarmFeatures` and
:class:`~feature_aggregator.rewards.MissionReward` the ROS nodes wrap, vectorised over
environments; behaviours act every physics step, data is sampled every control period.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from feature_aggregator.features import SwarmFeatures
from feature_aggregator.rewards import MissionReward
from swarm_behaviors.controller import SwarmBehaviors
from swarm_behaviors.script import DemoScript
from swarm_robot.arena import Arena
from swarm_robot.robot_model import OBS_LABELS
from swarm_sim_node.engine import SwarmSim

BUMPER = OBS_LABELS.index("bumper")
TIME_TOLERANCE = 1e-9
"""An event at time t applies at the first physics step starting at or after t - this (s)."""


@dataclass(frozen=True)
class Rollout:
    """One episode, of a script or a policy, in E environments, sampled every control period (T steps).

    Step t's ``acts`` pair with step t's ``obs`` and ``features``; ``rewards[t]`` is the
    reward of the transition from step t to t + 1.

    Attributes:
        obs: (T+1, E, N, 10 + K) float32 local observations (bumper = any contact in the period; K extras of
            an observation set after the 10, :mod:`swarm_robot.observation_sets`).
        features: (T+1, E, 23) float64 swarm features.
        acts: (T, E, N, 2) each robot's mean (v m/s, w rad/s) command over the period.
        rewards: (T, E) mission reward per step.
        pos: (T+1, E, N, 2) m; theta: (T+1, E, N) rad.
        seeds: the E per-env seeds; mission; control_period (s).
    """

    obs: np.ndarray
    features: np.ndarray
    acts: np.ndarray
    rewards: np.ndarray
    pos: np.ndarray
    theta: np.ndarray
    seeds: tuple[int, ...]
    mission: str
    control_period: float

    @property
    def returns(self) -> np.ndarray:
        """(E,) sum of the rewards of each env's episode."""
        return self.rewards.sum(axis=0)

    @property
    def n_steps(self) -> int:
        return self.acts.shape[0]


def env_seeds(seeds: int | Sequence[int], n_envs: int) -> tuple[int, ...]:
    """Per-env seeds: an int ``s`` gives ``s, s + 1, ..., s + E - 1``; a sequence must hold E ints."""
    if isinstance(seeds, (int, np.integer)):
        return tuple(int(seeds) + e for e in range(n_envs))
    out = tuple(int(s) for s in seeds)
    if len(out) != n_envs:
        raise ValueError(f"need one seed per env ({n_envs}), got {len(out)}")
    return out


def rollout_script(script: DemoScript, *, arena: Arena, n_envs: int, n_robots: int,
                   seeds: int | Sequence[int], duration: float = 51.0, control_period: float = 1.0,
                   physics_dt: float = 0.1, mission: str | None = None) -> Rollout:
    """Run ``script`` in ``n_envs`` independent copies of ``arena`` for ``duration`` s.

    Env e spawns its robots with ``numpy.random.default_rng(seeds[e])`` (the simulator's
    spawn sampler) and draws its random-walk turns from ``seeds[e]`` too, so an env's
    rollout depends only on its own seed. The behaviours act every physics step; an
    event at time t applies before the first physics step starting at or after t, and
    events later than ``duration`` never apply. ``mission`` defaults to
    ``arena.mission``. Raises :class:`~swarm_behaviors.commands.CommandError` if the
    script does not fit the swarm or arena (checked before anything runs).
    """
    script.validate(n_robots=n_robots, bounds=arena.bounds)
    seeds = env_seeds(seeds, n_envs)
    behaviors = SwarmBehaviors(n_envs=n_envs, n_robots=n_robots, arena=arena, seed=seeds)
    events = script.events
    next_event = 0

    def drive(step: int, sim: SwarmSim, contact: np.ndarray) -> np.ndarray:
        nonlocal next_event
        now = step * physics_dt
        while next_event < len(events) and events[next_event].time <= now + TIME_TOLERANCE:
            event = events[next_event]
            if event.command is not None:
                behaviors.apply(event.command)
            else:
                behaviors.set_beacons(event.beacons)
            next_event += 1
        return behaviors.act(pos=sim.pos, theta=sim.theta, bumper=contact, dt=physics_dt)

    return _simulate(arena=arena, n_envs=n_envs, n_robots=n_robots, seeds=seeds, duration=duration,
                     control_period=control_period, physics_dt=physics_dt, mission=mission, every_physics_step=drive)


def _simulate(*, arena: Arena, n_envs: int, n_robots: int, seeds: tuple[int, ...], duration: float,
              control_period: float, physics_dt: float, mission: str | None,
              every_physics_step: Callable[[int, SwarmSim, np.ndarray], np.ndarray]) -> Rollout:
    """The script episode loop: spawn per seed, step, record obs/features/acts/rewards/poses."""
    mission = arena.mission if mission is None else mission
    n_steps = int(round(duration / control_period))
    if n_steps < 1 or abs(n_steps * control_period - duration) > 1e-6:
        raise ValueError(f"duration {duration} s must be a positive multiple of the control period {control_period} s")
    sim = SwarmSim(arena, n_envs=n_envs, n_robots=n_robots, physics_dt=physics_dt,
                   control_period=control_period, seed=seeds[0])
    if abs(sim.substeps * physics_dt - control_period) > 1e-6:
        raise ValueError(f"control period {control_period} s must be a multiple of physics_dt {physics_dt} s")
    starts = []
    for s in seeds:
        sim.rng = np.random.default_rng(s)
        starts.append(sim.spawn(1))
    sim.set_state(np.concatenate([p for p, _ in starts]), np.concatenate([t for _, t in starts]))
    features = SwarmFeatures(n_envs=n_envs, n_robots=n_robots, bounds=arena.bounds)
    reward = MissionReward(mission=mission, n_envs=n_envs, n_robots=n_robots)

    e, n = n_envs, n_robots
    obs = np.empty((n_steps + 1, e, n, len(OBS_LABELS)), dtype=np.float32)
    feats = np.empty((n_steps + 1, e, features.n_features))
    acts = np.empty((n_steps, e, n, 2))
    rewards = np.empty((n_steps, e))
    pos = np.empty((n_steps + 1, e, n, 2))
    theta = np.empty((n_steps + 1, e, n))

    feats[0] = features.update(positions=sim.pos, speeds=sim.speed, colors=sim.ground_color(), dt=0.0)
    obs[0] = sim.observe()
    pos[0], theta[0] = sim.pos, sim.theta
    contact = np.zeros((e, n), dtype=bool)
    step = 0
    for t in range(n_steps):
        total = np.zeros((e, n, 2))
        latch = np.zeros((e, n), dtype=bool)
        for _ in range(sim.substeps):
            sim.set_command(every_physics_step(step, sim, contact))
            total += sim.cmd
            sim.physics_step()
            contact = sim.read_bumper()
            latch |= contact
            step += 1
        acts[t] = total / sim.substeps
        o = sim.observe()
        o[..., BUMPER] = latch
        obs[t + 1] = o
        colors = sim.ground_color()
        feats[t + 1] = f = features.update(positions=sim.pos, speeds=sim.speed, colors=colors, dt=control_period)
        rewards[t] = reward.step(features=f, positions=sim.pos, colors=colors)
        pos[t + 1], theta[t + 1] = sim.pos, sim.theta
    return Rollout(obs=obs, features=feats, acts=acts, rewards=rewards, pos=pos, theta=theta,
                   seeds=seeds, mission=mission, control_period=float(control_period))
