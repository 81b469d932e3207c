"""Returns of the scripted demonstrations next to a uniform random policy, per mission.

``python -m gail_trainer.demo_returns`` replays each mission's script
(:func:`swarm_behaviors.missions.demo_script`) in its arena with 5 seeds (3 robots,
51 s, control period 1 s, behaviours acting every 0.1 s physics step) and prints a
Markdown table of the episode return, mean and standard deviation over the seeds, next
to a random policy that draws each robot's (v, w) uniformly from [0, 0.31] x [-1.9, 1.9]
at every control step. The paper's manual foraging demonstrations scored above 150.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from feature_aggregator.features import AVERAGE_SPEED
from swarm_bags.rollout import Rollout, env_seeds, rollout_script
from swarm_behaviors.missions import demo_script
from swarm_interface.workspace import ARENA_DIR
from swarm_robot.arena import Arena, load_arena
from swarm_robot.missions import MISSIONS
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW

from .rollouts import run_policy

"""The mission arenas in a source checkout: ``ros2_ws/config/arenas/<mission>.json``."""


def uniform_random_policy(seed: int | Sequence[int]):
    """An actor ``(local (E, N, 10), features) -> (E, N, 2)`` drawing (v, w) uniformly within the robot's limits."""
    rng = np.random.default_rng(seed)

    def act(local: np.ndarray, features: np.ndarray) -> np.ndarray:
        return rng.uniform(ACTION_LOW, ACTION_HIGH, size=(*local.shape[:2], 2))

    return act


def mission_returns(mission: str, arena: Arena, *, seeds: Sequence[int], n_robots: int = 3,
                    duration: float = 51.0, control_period: float = 1.0) -> tuple[Rollout, Rollout]:
    """Rollouts (one env per seed) of the mission's script and of the uniform random policy, both
    scored by the reward of ``arena.mission``."""
    demo = rollout_script(demo_script(mission, n_robots=n_robots), arena=arena, n_envs=len(seeds), n_robots=n_robots,
                          seeds=list(seeds), duration=duration, control_period=control_period)
    rand = run_policy(uniform_random_policy(list(seeds)), arena=arena, seeds=seeds, n_robots=n_robots,
                      episode_seconds=duration, control_period=control_period)
    return demo, rand


def returns_table(*, arena_dir: str | Path = ARENA_DIR, seeds: Sequence[int] = range(5),
                  n_robots: int = 3, duration: float = 51.0, control_period: float = 1.0,
                  missions: Sequence[str] = MISSIONS) -> str:
    """The Markdown table of demonstration vs random-policy returns (mean +- std over seeds)."""
    seeds = env_seeds(list(seeds), len(list(seeds)))
    lines = [
        f"Episode return over {duration:g} s, {n_robots} robots, control period {control_period:g} s, "
        f"seeds {', '.join(map(str, seeds))} (mean +- std over seeds).",
        "",
        "| mission | scripted demonstration | uniform random policy | demo mean speed (m/s) |",
        "| --- | --- | --- | --- |",
    ]
    for mission in missions:
        arena = load_arena(Path(arena_dir) / f"{mission}.json", n_robots=n_robots)
        demo, rand = mission_returns(mission, arena, seeds=seeds, n_robots=n_robots, duration=duration,
                                     control_period=control_period)
        speed = demo.features[1:, :, AVERAGE_SPEED].mean()
        lines.append(f"| {mission} | {_mean_std(demo.returns)} | {_mean_std(rand.returns)} | {speed:.3f} |")
    return "\n".join(lines) + "\n"


def _mean_std(values: np.ndarray) -> str:
    return f"{values.mean():.2f} +- {values.std():.2f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gail_trainer.demo_returns", description=__doc__.split("\n\n")[0])
    parser.add_argument("--arena-dir", default=str(ARENA_DIR), help="directory of <mission>.json arenas")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(5)), help="one rollout per seed")
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--duration", type=float, default=51.0, help="episode length (s)")
    parser.add_argument("--control-period", type=float, default=1.0, help="s")
    parser.add_argument("--mission", choices=MISSIONS, action="append", help="only these missions (repeatable)")
    args = parser.parse_args(argv)
    sys.stdout.write(returns_table(arena_dir=args.arena_dir, seeds=args.seeds, n_robots=args.robots,
                                   duration=args.duration, control_period=args.control_period,
                                   missions=args.mission or MISSIONS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
