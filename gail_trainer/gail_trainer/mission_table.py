"""One GAIL run per mission and a table of the mean returns of demonstration, first and final policy.

``python -m gail_trainer.mission_table [--missions M,...] [--out runs/mission_table] [--jobs 2]
[--timesteps T] [--seed S]``

For each mission the demonstration is the first shipped bag ``bags/<mission>/*/``
(replayed into 5 rollouts); without one, the mission's scripted demonstration
``ros2_ws/config/missions/<mission>.demo.json`` is rolled out in-process instead
(marked ``script`` in the table). Each run uses the default configuration (paper
protocol) unless ``--timesteps`` changes the budget; runs are spread over
``--jobs`` processes (2: about 5 minutes for all six on 2 cores). Writes ``OUT/<mission>/``
(the runs), ``OUT/returns.csv``, the violin plots and ``OUT/table.md``, and prints the table.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import sys
import time
from pathlib import Path

import numpy as np

from swarm_interface.atomic import atomic_write_text
from swarm_robot.missions import MISSIONS


def demonstration_for(mission: str) -> Path | None:
    """The first shipped demonstration bag of ``mission``, if any."""
    from swarm_interface.workspace import BAG_DIR

    found = sorted(p.parent for p in (BAG_DIR / mission).glob("*/metadata.yaml"))
    return found[0] if found else None


def run_mission(mission: str, out: str, timesteps: int | None, seed: int) -> tuple[str, str, float]:
    """Train one GAIL run of ``mission`` into ``out/<mission>``; (mission, demonstration used, wall seconds)."""
    from .config import TrainConfig
    from .demonstrations import from_rollout
    from .train import train

    start = time.perf_counter()
    bag = demonstration_for(mission)
    extra = {"timesteps": timesteps} if timesteps else {}
    if bag is not None:
        cfg = TrainConfig(algo="gail", mission=mission, out=str(Path(out) / mission), demos=(str(bag),), seed=seed,
                          **extra)
        train(cfg, progress=False)
        return mission, _shown(bag), time.perf_counter() - start
    from swarm_bags.rollout import rollout_script
    from swarm_behaviors.script import load_script
    from swarm_interface.workspace import MISSION_DIR

    from .swarm_task import mission_arena

    script = MISSION_DIR / f"{mission}.demo.json"
    cfg = TrainConfig(algo="gail", mission=mission, out=str(Path(out) / mission), demos=(str(script),), seed=seed,
                      demo_source="scripted", **extra)
    rollout = rollout_script(load_script(script), arena=mission_arena(mission), n_envs=cfg.demo_rollouts,
                             n_robots=cfg.robots, seeds=seed)
    train(cfg, demonstrations=from_rollout(rollout, source="scripted", names=[str(script)]), progress=False)
    return mission, f"script {script.name}", time.perf_counter() - start


def _shown(path: Path) -> str:
    from swarm_interface.workspace import REPO_ROOT

    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def table(rows, demos: dict[str, str], seconds: dict[str, float]) -> str:
    """Markdown table: per mission, mean +- std of the demonstration, first and final returns."""
    lines = ["| mission | demonstration | first policy | final policy | demonstration source | run time |",
             "| --- | ---: | ---: | ---: | --- | ---: |"]
    for m in MISSIONS:
        if m not in demos:
            continue
        cells = []
        for stage in ("demonstration", "first", "final"):
            values = [r.ret for r in rows if r.mission == m and r.stage == stage]
            cells.append(f"{np.mean(values):.3f} ± {np.std(values):.3f}" if values else "-")
        lines.append(f"| {m} | {' | '.join(cells)} | {demos[m]} | {seconds[m] / 60:.1f} min |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gail_trainer.mission_table", description=__doc__.splitlines()[0])
    parser.add_argument("--missions", default=",".join(MISSIONS), help="comma-separated missions (default: all six)")
    parser.add_argument("--out", default="runs/mission_table", help="output directory")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2)")
    parser.add_argument("--timesteps", type=int, default=None, help="training budget per run (default: the config's)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    missions = [m for m in args.missions.split(",") if m]
    unknown = [m for m in missions if m not in MISSIONS]
    if unknown or args.jobs < 1:
        parser.error(f"unknown missions {unknown}" if unknown else "--jobs must be >= 1")

    from .evaluation import evaluate_runs

    demos, seconds = {}, {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_mission, m, args.out, args.timesteps, args.seed) for m in missions]
        for f in concurrent.futures.as_completed(futures):
            mission, demo, wall = f.result()
            demos[mission], seconds[mission] = demo, wall
            print(f"{mission}: trained in {wall / 60:.1f} min", flush=True)
    rows, paths = evaluate_runs([Path(args.out) / m for m in missions], args.out)
    text = table(rows, demos, seconds)
    atomic_write_text(Path(args.out) / "table.md", text + "\n")
    print(text)
    for p in paths:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
