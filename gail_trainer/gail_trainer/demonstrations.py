"""Demonstrations for GAIL: rollouts of a demonstration as ``imitation`` trajectories.

Every robot of every rollout is one trajectory: its joint observations (T+1, 34 + K)
(local values, its env's features, the local extras of the run's observation set) and its actions (T, 2) normalised to
``[-1, 1]`` as the policy acts (:func:`gail_trainer.spaces.to_normalized`), with the
env's mission reward per step. A :class:`Demonstrations` keeps the trajectories,
the mission return of each rollout and where they came from (for the plots).

Demonstrations and policies are compared over the same episode: a bag with commands is
re-executed for exactly the training horizon (``episode_seconds``; commands after it are
left out, a shorter bag's last commands stay in force to its end), a recorded rollout is
cut to it (one shorter than the horizon is refused). :func:`horizon_note` says what was done.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Collection, Sequence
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
    horizon: float = 0.0
    """Episode length (s) the returns and trajectories cover (0: unknown)."""
    notes: tuple[str, ...] = ()
    """How each bag was fitted to the horizon (:func:`horizon_note`), where it was."""

    @property
    def n_transitions(self) -> int:
        return sum(len(t.acts) for t in self.trajectories)


def from_rollout(rollout, *, source: str, names: Sequence[str] = (), observation: str = "paper") -> Demonstrations:
    """Demonstrations from one :class:`gail_trainer.rollouts.Rollout` (actions normalised as the policy acts),
    observed in set ``observation`` (the extras rebuilt from the rollout's headings and ground colours)."""
    from swarm_bags.trajectories import rollout_to_trajectories
    from swarm_robot.observation_sets import extend_observations

    if observation != "paper":
        rollout = dataclasses.replace(rollout, obs=extend_observations(observation, rollout.obs, rollout.theta))
    trajs = rollout_to_trajectories(rollout, action_map=to_normalized)
    return Demonstrations(trajectories=tuple(trajs), returns=tuple(np.asarray(rollout.rewards).sum(0).tolist()),
                          source=source, names=tuple(names), seeds=tuple(getattr(rollout, "seeds", ())),
                          horizon=float(rollout.n_steps * rollout.control_period))


def horizon_note(name: str, recorded: float, horizon: float, *, replayed: bool) -> str:
    """What fitting a bag of ``recorded`` seconds to a ``horizon`` of seconds did ('' if they agree)."""
    if abs(recorded - horizon) < 1e-6:
        return ""
    if replayed:
        how = ("its commands after that left out" if recorded > horizon
               else "its last commands held to the end")
        return f"{name}: recorded {recorded:g} s, re-executed for the training horizon of {horizon:g} s ({how})"
    return f"{name}: recorded {recorded:g} s, cut to the training horizon of {horizon:g} s"


def cut_rollout(rollout, steps: int, *, name: str):
    """The first ``steps`` control steps of a recorded rollout; ValueError if it has fewer."""
    if rollout.n_steps < steps:
        raise ValueError(f"demos: {name} covers {rollout.n_steps * rollout.control_period:g} s, shorter than the "
                         f"training horizon of {steps * rollout.control_period:g} s; pass --episode-seconds "
                         f"{rollout.n_steps * rollout.control_period:g} or a longer bag")
    return dataclasses.replace(rollout, obs=rollout.obs[:steps + 1], features=rollout.features[:steps + 1],
                               acts=rollout.acts[:steps], rewards=rollout.rewards[:steps],
                               pos=rollout.pos[:steps + 1], theta=rollout.theta[:steps + 1])


SESSION_SOURCES = {"ppo": "ppo", "demo": "scripted", "script": "scripted", "scripted": "scripted"}
"""Bag session ``source`` -> demonstration source; any other (``record``, teleop) is ``human``."""


def bag_demonstrations(path, *, mission: str, n_rollouts: int = 5, seed: int | None = None,
                       horizon: float | None = None) -> tuple[object, str, str]:
    """The rollout arrays of one demonstration bag, its source (human, scripted or ppo) and its horizon note.

    A bag holding selection or beacon commands is re-executed into ``n_rollouts``
    rollouts from ``seed`` (default: the bag's own seed, so rollout 0 re-creates the
    recorded run) for ``horizon`` seconds (default: the recorded length); a bag without
    commands (a PPO rollout, or robots driven by ``cmd_vel``) is one rollout read from its
    recorded topics, cut to ``horizon``. The note (:func:`horizon_note`) is '' when the
    recorded length was the horizon.
    """
    from swarm_bags.trajectories import bag_rollout, bag_script, load_demonstration, recorded_rollout

    bag = load_demonstration(path, mission=mission)
    name = str(bag.name)
    source = SESSION_SOURCES.get(bag.session.source, "human")
    script, _ = bag_script(bag)
    if script.events:
        rollout = bag_rollout(bag, n_rollouts=n_rollouts, seed=seed, mission=mission, duration=horizon)
        return rollout, source, horizon_note(name, script.duration, horizon or script.duration, replayed=True)
    rollout = recorded_rollout(bag, mission=mission)
    if horizon is None:
        return rollout, source, ""
    recorded = rollout.n_steps * rollout.control_period
    steps = int(round(horizon / rollout.control_period))
    return (cut_rollout(rollout, steps, name=name), source,
            horizon_note(name, recorded, horizon, replayed=False))


def combine(parts: Sequence[Demonstrations], *, source: str = "") -> Demonstrations:
    """One set of demonstrations from several (their trajectories, returns, names and seeds concatenated)."""
    sources = sorted({p.source for p in parts})
    if not source and len(sources) > 1:
        raise ValueError(f"demos: the bags mix demonstration sources {sources}; set --demo-source")
    horizons = sorted({p.horizon for p in parts})
    if len(horizons) > 1:
        raise ValueError(f"demos: the demonstrations cover different horizons {horizons} s")
    return Demonstrations(trajectories=tuple(t for p in parts for t in p.trajectories),
                          returns=tuple(r for p in parts for r in p.returns), source=source or sources[0],
                          names=tuple(n for p in parts for n in p.names),
                          seeds=tuple(s for p in parts for s in p.seeds), horizon=horizons[0],
                          notes=tuple(n for p in parts for n in p.notes))


SESSION_FIELDS = {"robots": ("n_robots", "robots"), "control_period": ("control_period", "control period"),
                  "physics_dt": ("physics_dt", "physics step")}
"""Configuration field -> (session key, words) of the settings a demonstration bag fixes besides its arena."""


def _bags(cfg) -> list:
    """Every bag of ``cfg.demos`` (a ``swarm_bags.reader.Bag``), each checked to be a demonstration of the mission."""
    from swarm_bags.trajectories import load_demonstration

    out = []
    for path in cfg.demos:
        if not Path(path).exists():
            raise FileNotFoundError(f"demos: no bag at {path}")
        out.append(load_demonstration(path, mission=cfg.mission))
    return out


def _same_arena(a, b) -> bool:
    """Whether two arenas are the same but for their names."""
    return dataclasses.replace(a, name="") == dataclasses.replace(b, name="")


def fit_to_demonstrations(cfg, *, given: Collection[str] = (), bags: Sequence | None = None):
    """``cfg`` with the robots, control period, physics step and arena its demonstration bags were recorded with.

    A field in ``given`` (set on the command line) is kept and must agree with every
    bag; the others are taken from the bags, which must agree with each other. The
    arena is compared without its name; one that is not the mission's shipped arena is
    named by the first bag's path (``cfg.arena``; see
    :func:`gail_trainer.swarm_task.mission_arena`). Raises ValueError naming both
    values and the bag(s) of a contradiction. ``bags``: the bags of ``cfg.demos``, if
    already read.
    """
    from .swarm_task import mission_arena

    if cfg.algo != "gail" or not cfg.demos:
        return cfg
    sessions = [(b.name, b.session) for b in (bags if bags is not None else _bags(cfg))]
    changes = {}
    first_path, first = sessions[0]
    for fld, (key, words) in SESSION_FIELDS.items():
        for path, session in sessions[1:]:
            if getattr(session, key) != getattr(first, key):
                raise ValueError(f"demos: {first_path} was recorded with {words} {getattr(first, key)}, "
                                 f"{path} with {getattr(session, key)}")
        recorded = getattr(first, key)
        if fld in given and getattr(cfg, fld) != recorded:
            raise ValueError(f"{fld}: --{fld.replace('_', '-')} {getattr(cfg, fld)} contradicts {first_path}, "
                             f"recorded with {words} {recorded}")
        changes[fld] = recorded
    arenas = [(path, session.arena_object()) for path, session in sessions]
    for path, arena in arenas[1:]:
        if not _same_arena(arena, arenas[0][1]):
            raise ValueError(f"demos: {first_path} was recorded in arena {arenas[0][1].name!r}, {path} in another "
                             f"arena {arena.name!r}")
    recorded = arenas[0][1]
    if "arena" in given and cfg.arena:
        if not _same_arena(mission_arena(cfg.mission, cfg.arena), recorded):
            raise ValueError(f"arena: --arena {cfg.arena} contradicts {first_path}, recorded in another arena "
                             f"{recorded.name!r}")
    elif not _same_arena(mission_arena(cfg.mission), recorded):
        changes["arena"] = first_path
    return dataclasses.replace(cfg, **changes)


def load_demonstrations(cfg) -> Demonstrations:
    """The demonstrations of a GAIL configuration: every bag of ``cfg.demos`` over the training horizon
    ``cfg.episode_seconds`` (see :func:`bag_demonstrations`).

    Raises ValueError when the bags were recorded with other robots, control period,
    physics step or arena than ``cfg`` (see :func:`fit_to_demonstrations`).
    """
    bags = _bags(cfg)
    fitted = fit_to_demonstrations(cfg, given=(*SESSION_FIELDS, "arena"), bags=bags)
    if fitted.arena != cfg.arena:
        raise ValueError(f"arena: {bags[0].name} was recorded in another arena {bags[0].session.arena_object().name!r} "
                         f"than the mission's default; pass --arena {bags[0].name}")
    parts = []
    for path, bag in zip(cfg.demos, bags):
        rollout, source, note = bag_demonstrations(bag, mission=cfg.mission, n_rollouts=cfg.demo_rollouts,
                                                   horizon=cfg.episode_seconds)
        part = from_rollout(rollout, source=source, names=[str(path)], observation=cfg.observation)
        parts.append(dataclasses.replace(part, notes=(note,) if note else ()))
    return combine(parts, source=cfg.demo_source)
