"""Trivial policies a score has to beat: standing still, straight at full speed, the Random behaviour.

A swarm that reaches a demonstration's return by doing nothing has not imitated it:
the report scores every final policy against the best of these too. Each is rolled
out like an evaluated policy (3 robots, 51 s, control period 1 s) on given spawn
seeds; Random is the behaviour controller's ballistic motion (full speed, turn in
place at walls), acting every physics step as in a scripted demonstration.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm_bags.rollout import Rollout, rollout_script
from swarm_behaviors.commands import Command
from swarm_behaviors.script import DemoScript, ScriptEvent
from swarm_robot.arena import Arena
from swarm_robot.robot_model import V_MAX

from ..rollouts import run_policy

TRIVIAL_POLICIES = ("stand_still", "straight", "random")
"""Names of the trivial policies, in report order."""
DEMONSTRATED_TRIVIAL = {"standing_still": "stand_still", "full_speed": "random"}
"""The trivial policy that is itself the demonstrated behaviour of a mission (excluded from its baseline)."""


def constant_command(v: float, w: float):
    """An actor commanding every robot (v m/s, w rad/s) at every control step."""
    def act(local: np.ndarray, features: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.asarray((v, w), dtype=np.float64), (*local.shape[:2], 2)).copy()
    return act


def trivial_rollout(name: str, *, arena: Arena, seeds: Sequence[int], n_robots: int = 3,
                    episode_seconds: float = 51.0, control_period: float = 1.0, physics_dt: float = 0.1) -> Rollout:
    """One episode per seed of trivial policy ``name`` (one of :data:`TRIVIAL_POLICIES`)."""
    if name not in TRIVIAL_POLICIES:
        raise ValueError(f"trivial policy: unknown {name!r}; expected one of {TRIVIAL_POLICIES}")
    if name == "random":
        script = DemoScript(events=(ScriptEvent(0.0, Command(behavior="random", robots=None)),),
                            mission=arena.mission, duration=episode_seconds)
        return rollout_script(script, arena=arena, n_envs=len(seeds), n_robots=n_robots, seeds=list(seeds),
                              duration=episode_seconds, control_period=control_period, physics_dt=physics_dt)
    act = constant_command(0.0, 0.0) if name == "stand_still" else constant_command(V_MAX, 0.0)
    return run_policy(act, arena=arena, seeds=seeds, n_robots=n_robots, episode_seconds=episode_seconds,
                      control_period=control_period, physics_dt=physics_dt)


def baseline_candidates(mission: str) -> tuple[str, ...]:
    """The trivial policies a mission's second score compares against (all but its demonstrated behaviour)."""
    return tuple(n for n in TRIVIAL_POLICIES if n != DEMONSTRATED_TRIVIAL.get(mission))
