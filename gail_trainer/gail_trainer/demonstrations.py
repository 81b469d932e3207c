"""Demonstrations for GAIL: rollouts of a demonstration as ``imitation`` trajectories.

Every robot of every rollout is one trajectory: its joint observations (T+1, 33)
(local values, then its env's features) and its actions (T, 2) normalised to
``[-1, 1]`` as the policy acts (:func:`gail_trainer.spaces.to_normalized`), with the
env's mission reward per step. A :class:`Demonstrations` keeps the trajectories,
the mission return of each rollout and where they came from (for the plots).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from imitation.data.types import TrajectoryWithRew

from .spaces import to_normalized


@dataclass(frozen=True)
class Demonstrations:
    """The expert data of a GAIL run."""

    trajectories: tuple[TrajectoryWithRew, ...]
    """One per (rollout, robot), normalised actions."""
    returns: tuple[float, ...]
    """Mission return of each rollout (sum of the env's step rewards)."""
    source: str
    """human, scripted or ppo."""
    names: tuple[str, ...] = ()
    """Where they came from (bag paths)."""
    seeds: tuple[int, ...] = ()
    """Spawn seed of each rollout, if known (evaluation reuses them)."""

    @property
    def n_transitions(self) -> int:
        return sum(len(t.acts) for t in self.trajectories)


def from_rollout(rollout, *, source: str, names: Sequence[str] = ()) -> Demonstrations:
    """Demonstrations from one :class:`gail_trainer.rollouts.Rollout` (actions normalised as the policy acts)."""
    from swarm_bags.trajectories import rollout_to_trajectories

    trajs = rollout_to_trajectories(rollout, action_map=to_normalized)
    return Demonstrations(trajectories=tuple(trajs), returns=tuple(np.asarray(rollout.rewards).sum(0).tolist()),
                          source=source, names=tuple(names), seeds=tuple(getattr(rollout, "seeds", ())))


SESSION_SOURCES = {"ppo": "ppo", "demo": "scripted", "script": "scripted", "scripted": "scripted"}
"""Bag session ``source`` -> demonstration source; any other (``record``, teleop) is ``human``."""


def bag_demonstrations(path: str | Path, *, mission: str, n_rollouts: int = 5,
                       seed: int | None = None) -> tuple[object, str]:
    """The rollout arrays of one demonstration bag and its source (human, scripted or ppo).

    A bag holding selection or beacon commands is re-executed into ``n_rollouts``
    rollouts from ``seed`` (default: the bag's own seed, so rollout 0 re-creates the
    recorded run); a bag without commands (a PPO rollout, or robots driven by
    ``cmd_vel``) is one rollout read from its recorded topics.
    """
    from swarm_bags.trajectories import bag_rollout, bag_script, load_demonstration, recorded_rollout

    bag = load_demonstration(path, mission=mission)
    source = SESSION_SOURCES.get(bag.session.source, "human")
    script, _ = bag_script(bag)
    if script.events:
        return bag_rollout(bag, n_rollouts=n_rollouts, seed=seed, mission=mission), source
    return recorded_rollout(bag, mission=mission), source


def combine(parts: Sequence[Demonstrations], *, source: str = "") -> Demonstrations:
    """One set of demonstrations from several (their trajectories, returns, names and seeds concatenated)."""
    sources = sorted({p.source for p in parts})
    if not source and len(sources) > 1:
        raise ValueError(f"demos: the bags mix demonstration sources {sources}; set --demo-source")
    return Demonstrations(trajectories=tuple(t for p in parts for t in p.trajectories),
                          returns=tuple(r for p in parts for r in p.returns), source=source or sources[0],
                          names=tuple(n for p in parts for n in p.names), seeds=tuple(s for p in parts for s in p.seeds))


def load_demonstrations(cfg) -> Demonstrations:
    """The demonstrations of a GAIL configuration: every bag of ``cfg.demos`` (see :func:`bag_demonstrations`)."""
    parts = []
    for path in cfg.demos:
        if not Path(path).exists():
            raise FileNotFoundError(f"demos: no bag at {path}")
        rollout, source = bag_demonstrations(path, mission=cfg.mission, n_rollouts=cfg.demo_rollouts)
        parts.append(from_rollout(rollout, source=source, names=[str(path)]))
    return combine(parts, source=cfg.demo_source)
