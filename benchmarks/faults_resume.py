"""Fault injection, issue 10 item 4: a training run SIGKILLed after a checkpoint and resumed vs. the uninterrupted run.

For GAIL (from the shipped aggregation demonstration) and PPO: one uninterrupted
``swarmgail train`` run, and one run of the same command and seed that is SIGKILLed
once its checkpoint ``kill_after`` is complete and then started again (it resumes).
:func:`gail_trainer.run_comparison.compare_runs` compares them: every snapshot's
weights and metadata, ``rounds.csv`` (but the wall-clock seconds) and the newest
checkpoint's full state (model, optimisers, discriminator, every generator, counters).

Record ``faults.resume`` (one per algorithm): value = snapshots that differ (goal 0);
params carry the largest weight difference, the ``rounds.csv`` rows and checkpoint
state entries that differ, and the last round's return difference (all goal 0).
"""
from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

MISSION = "aggregation"
FULL = {"envs": 8, "rounds": 10, "kill_after": 4}
QUICK = {"envs": 2, "rounds": 4, "kill_after": 2}


def _command(algo: str, envs: int, rounds: int) -> list[str]:
    from swarm_interface.workspace import BAG_DIR

    steps = envs * 3 * 51 * rounds
    args = ["train", algo, "--mission", MISSION, "--envs", str(envs), "--timesteps", str(steps),
            "--snapshots", str(rounds), "--seed", "5", "--eval-episodes", "1", "--no-progress"]
    if algo == "gail":
        args += ["--demos", str(BAG_DIR / MISSION / "demo"), "--demo-batch-size", "128"]
    return [sys.executable, "-m", "swarmgail.cli", *args]


def resume_difference(algo: str = "gail", *, envs: int = FULL["envs"], rounds: int = FULL["rounds"],
                      kill_after: int = FULL["kill_after"]) -> dict:
    """The figures of one uninterrupted vs. killed-and-resumed run pair (see the module docstring)."""
    from gail_trainer.run_comparison import compare_runs, kill_at_checkpoint

    tmp = Path(tempfile.mkdtemp(prefix="bench_faults_resume_"))
    try:
        command = _command(algo, envs, rounds)
        subprocess.run([*command, "--out", str(tmp / "whole")], check=True, stdout=subprocess.DEVNULL)
        killed_at = kill_at_checkpoint([*command, "--out", str(tmp / "resumed")], tmp / "resumed",
                                       after_round=kill_after, timeout=1800)
        subprocess.run([*command, "--out", str(tmp / "resumed")], check=True, stdout=subprocess.DEVNULL)
        diff = compare_runs(tmp / "whole", tmp / "resumed")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"algo": algo, "mission": MISSION, "envs": envs, "robots": 3, "rounds": rounds,
            "killed_after_round": killed_at, "snapshots": diff.snapshots,
            "differing_snapshots": len(diff.differing_snapshots),
            "max_weight_difference": diff.max_weight_difference, "differing_rounds": len(diff.differing_rounds),
            "final_return_difference": diff.final_return_difference,
            "differing_state_entries": len(diff.state_differences)}


def run(*, quick: bool = False) -> list[dict]:
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
    size = QUICK if quick else FULL
    records = []
    for algo in ("gail", "ppo"):
        figures = resume_difference(algo, **size)
        records.append({"benchmark": "faults.resume", "params": figures, "value": figures["differing_snapshots"],
                        "unit": "snapshots differing", "baseline": "goal: 0 differences", "baseline_value": None,
                        "ratio": None})
    return records
