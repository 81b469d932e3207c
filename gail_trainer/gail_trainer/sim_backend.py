"""Simulator backends for training: in-process shards, or lock-step nodes over ROS 2.

A backend simulates E environments of N robots as one or more *shards* (one
:class:`~swarm_sim_node.lockstep.LockstepSim` each, in-process or inside a
``lockstep_node``); the trainer sees their envs concatenated. Shard ``k`` of a
reset from ``seed`` is respawned from :func:`shard_seed` ``(seed, k)`` on every
backend, so the same seed and shard sizes give the same trajectories in-process
and over ROS (:class:`gail_trainer.lockstep_client.GailTrainerNode`).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from swarm_robot.arena import Arena
from swarm_sim_node.lockstep import MAX_SEED, LockstepSim, SimState


def shard_seed(seed: int, shard: int) -> int:
    """The spawn seed of shard ``shard`` for a reset from ``seed`` (an int in [0, 2**31))."""
    return int(np.random.SeedSequence([int(seed), int(shard)]).generate_state(1)[0]) % MAX_SEED


def episode_seed(seed: int, episode: int) -> int:
    """The reset seed of the ``episode``-th episode of a run seeded ``seed``."""
    return int(np.random.SeedSequence([int(seed), 1_000_003, int(episode)]).generate_state(1)[0]) % MAX_SEED


class SimBackend(Protocol):
    """E envs of N robots stepped together; ``shards`` lists the envs of each shard."""

    n_envs: int
    n_robots: int
    control_period: float
    shards: tuple[int, ...]

    def reset(self, seed: int) -> SimState:
        """Respawn every env (shard k from ``shard_seed(seed, k)``); the initial state."""

    def step(self, cmd: np.ndarray) -> SimState:
        """Hold ``cmd`` (E, N, 2) (v m/s, w rad/s) for one control period; the new state."""

    def close(self) -> None:
        """Release the backend's resources."""


class LocalSim:
    """The in-process backend: shards of :class:`LockstepSim` in this process.

    Args:
        arena: the mission's arena.
        shards: envs per shard, e.g. ``(64,)`` or ``(64, 64)``.
        n_robots: robots per env.
        physics_dt: integration step (s).
        control_period: seconds per control step.
        protection: model the real robots' hardware protection layer in every env.
    """

    def __init__(self, arena: Arena, *, shards: Sequence[int], n_robots: int, physics_dt: float = 0.1,
                 control_period: float = 1.0, protection: bool = False):
        if not shards or min(shards) < 1:
            raise ValueError(f"shards must list >= 1 envs each, got {shards}")
        self.shards = tuple(int(s) for s in shards)
        self.n_envs, self.n_robots = sum(self.shards), int(n_robots)
        self.control_period = float(control_period)
        self._sims = [LockstepSim(arena, n_envs=s, n_robots=n_robots, physics_dt=physics_dt,
                                  control_period=control_period, protection=protection) for s in self.shards]
        self._cuts = np.cumsum(self.shards)[:-1]

    def reset(self, seed: int) -> SimState:
        return SimState.concat([sim.reset(shard_seed(seed, k)) for k, sim in enumerate(self._sims)])

    def reset_envs(self, seeds: Sequence[int]) -> SimState:
        """Respawn env e from ``seeds[e]`` alone, as ``swarm_bags.rollout.rollout_script`` does."""
        if len(seeds) != self.n_envs:
            raise ValueError(f"need one seed per env ({self.n_envs}), got {len(seeds)}")
        parts = np.split(np.asarray(seeds), self._cuts)
        return SimState.concat([sim.reset_envs(p) for sim, p in zip(self._sims, parts)])

    def step(self, cmd: np.ndarray) -> SimState:
        cmd = np.asarray(cmd, dtype=np.float64)
        if cmd.shape != (self.n_envs, self.n_robots, 2):
            raise ValueError(f"cmd must be shaped ({self.n_envs}, {self.n_robots}, 2), got {cmd.shape}")
        return SimState.concat([sim.step(c) for sim, c in zip(self._sims, np.split(cmd, self._cuts))])

    def poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Current positions (E, N, 2) m and headings (E, N) rad of every env."""
        return (np.concatenate([s.sim.pos for s in self._sims]), np.concatenate([s.sim.theta for s in self._sims]))

    def close(self) -> None:
        self._sims = []
