"""The scaling study: policies trained with 3 robots evaluated with more robots in an arena scaled to the same density.

With N robots every length of the arena (bounds, walls, patches, spawn zones, beacons) is
multiplied by ``sqrt(N / 3)``, so robots per square metre stay those of training. The
references are scaled alike: the scripted demonstration (its targets and beacons scaled)
and, for the PPO source, the PPO policy, each rolled out with N robots. The policies
read only their local observation, so they run unchanged on any swarm size.
"""
from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

from swarm_bags.rollout import Rollout, rollout_script
from swarm_behaviors.missions import demo_script
from swarm_behaviors.script import DemoScript
from swarm_interface.atomic import atomic_open
from swarm_robot.arena import Arena, parse_arena
from turtlebot_controller.policy_runtime import load_policy

from ..rollouts import run_policy, runtime_actor
from ..sim_backend import episode_seed
from ..swarm_task import mission_arena

TRAINED_ROBOTS = 3
SCALE_SEED = 11_000_000
"""Seed of the spawn seeds of the scaling episodes."""
SCALING_CSV = "scaling.csv"


def _scaled(value, k: float):
    if isinstance(value, (int, float)):
        return value * k
    return [_scaled(v, k) for v in value]


def scale_arena(arena: Arena, factor: float) -> Arena:
    """``arena`` with every length multiplied by ``factor``."""
    data = arena.to_dict()
    data["bounds"] = _scaled(data["bounds"], factor)
    for wall in data["walls"]:
        wall["start"], wall["end"] = _scaled(wall["start"], factor), _scaled(wall["end"], factor)
    for shape in (*data["patches"], *data["spawn_zones"], *data["beacons"]):
        for key in ("center", "radius", "size", "target"):
            if shape.get(key) is not None:
                shape[key] = _scaled(shape[key], factor)
    return parse_arena(data)


def scale_script(script: DemoScript, factor: float) -> DemoScript:
    """``script`` with its command targets and beacons (centres, radii, targets) multiplied by ``factor``."""
    def point(p):
        return None if p is None else (p[0] * factor, p[1] * factor)

    events = []
    for e in script.events:
        if e.command is not None:
            e = dataclasses.replace(e, command=dataclasses.replace(e.command, target=point(e.command.target)))
        else:
            e = dataclasses.replace(e, beacons=tuple(dataclasses.replace(b, center=point(b.center),
                                                                         radius=b.radius * factor,
                                                                         target=point(b.target)) for b in e.beacons))
        events.append(e)
    return dataclasses.replace(script, events=tuple(events))


def density_factor(n_robots: int) -> float:
    return math.sqrt(n_robots / TRAINED_ROBOTS)


def scale_seeds(episodes: int) -> tuple[int, ...]:
    return tuple(episode_seed(SCALE_SEED, k) for k in range(episodes))


def scaled_policy_rollout(policy: str | Path, mission: str, n_robots: int, episodes: int) -> Rollout:
    """Episodes of an exported policy with ``n_robots`` robots in the mission's arena scaled to keep density."""
    arena = scale_arena(mission_arena(mission), density_factor(n_robots))
    policy = load_policy(policy)
    return run_policy(runtime_actor(policy), arena=arena, seeds=scale_seeds(episodes), n_robots=n_robots,
                      observation=policy.observation)


def scaled_demo_rollout(mission: str, n_robots: int, episodes: int) -> Rollout:
    """Episodes of the mission's scripted demonstration with ``n_robots`` robots, arena and script scaled."""
    k = density_factor(n_robots)
    arena = scale_arena(mission_arena(mission), k)
    script = scale_script(demo_script(mission, n_robots=n_robots), k)
    return rollout_script(script, arena=arena, n_envs=episodes, n_robots=n_robots, seeds=list(scale_seeds(episodes)))


def write_rows(path: Path, rows: Sequence[tuple[str, int, int, float]]) -> Path:
    """``scaling.csv``: stage, robots, episode, return (atomically)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["stage", "robots", "episode", "return"])
        w.writerows([stage, n, k, f"{r:.6g}"] for stage, n, k, r in rows)
    return path


def read_rows(path: str | Path) -> list[tuple[str, int, int, float]]:
    with open(path, newline="") as fh:
        return [(r["stage"], int(r["robots"]), int(r["episode"]), float(r["return"])) for r in csv.DictReader(fh)]


def scale_run_job(run: str, mission: str, robots: Sequence[int], episodes: int) -> dict:
    """A GAIL run's initial and final policies at each swarm size: ``scaling.csv`` in the run."""
    from ..run_files import RunFiles

    files = RunFiles(run)
    rows = []
    for n in robots:
        for stage, policy in (("first", files.snapshot(0)), ("final", files.policy)):
            rows += [(stage, n, k, float(r)) for k, r in
                     enumerate(scaled_policy_rollout(policy, mission, n, episodes).returns)]
    write_rows(Path(run) / SCALING_CSV, rows)
    return {"episodes": len(rows)}


def scale_reference_job(out: str, mission: str, robots: Sequence[int], episodes: int, ppo_policy: str | None) -> dict:
    """The references at each swarm size: ``scripted`` (the scaled script) and ``ppo`` (the PPO policy)."""
    rows = []
    for n in robots:
        rows += [("scripted", n, k, float(r)) for k, r in enumerate(scaled_demo_rollout(mission, n, episodes).returns)]
        if ppo_policy:
            rows += [("ppo", n, k, float(r)) for k, r in
                     enumerate(scaled_policy_rollout(ppo_policy, mission, n, episodes).returns)]
    write_rows(Path(out) / SCALING_CSV, rows)
    return {"episodes": len(rows)}
