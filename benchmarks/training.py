"""Training speed: GAIL steps per second in-process vs. ``--sim ros``, and the wall time of a paper-protocol run.

Records:

* ``gail_training_steps`` (sim=inprocess and sim=ros): agent steps per second of the
  same GAIL run (aggregation, the configuration's defaults: 64 envs x 3 robots,
  51-step episodes, one round per episode) over ``rounds`` rounds, from the run's
  own clock (``rounds.csv`` ``seconds``: training time without set-up). The ros
  record drives one lock-step simulator node of 64 envs in another process and has
  the in-process rate as its baseline (goal: ratio >= 0.5). ``identical`` says
  whether both backends produced the same per-round returns (same seed, same
  trajectories). Each backend runs twice, interleaved; the faster attempt counts.
* ``gail_full_run_wall_time``: the wall time of one whole GAIL run of the paper's
  protocol with the default configuration (5 demonstration rollouts, 100
  snapshots, default budget), demonstrations and export included; baseline the
  10-minute goal. With ``--quick`` it runs a few rounds and extrapolates
  (set-up + rounds x time per round; ``extrapolated`` in the params).
"""
from __future__ import annotations

import os
import random
import shutil
import tempfile
import time
from pathlib import Path

MISSION = "aggregation"
SPEED_ROUNDS = 8
QUICK_SPEED_ROUNDS = 2
QUICK_FULL_ROUNDS = 4
GOAL_SECONDS = 600.0


def _isolate_ros() -> None:
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _demonstrations(cfg):
    from gail_trainer.demonstrations import from_rollout
    from gail_trainer.swarm_task import mission_arena
    from swarm_bags.rollout import rollout_script
    from swarm_behaviors.script import load_script
    from swarm_interface.workspace import MISSION_DIR

    script = load_script(MISSION_DIR / f"{cfg.mission}.demo.json")
    rollout = rollout_script(script, arena=mission_arena(cfg.mission), n_envs=cfg.demo_rollouts,
                             n_robots=cfg.robots, seeds=cfg.seed)
    return from_rollout(rollout, source="scripted")


def _config(out: Path, **changes):
    from gail_trainer.config import TrainConfig

    return TrainConfig(algo="gail", mission=MISSION, out=str(out), demos=("script",), **changes)


def _rate(cfg, demos, backend=None) -> tuple[float, list[float]]:
    """Agent steps/s of a GAIL run and its per-round mission returns."""
    from gail_trainer.gail import train_gail
    from gail_trainer.run_files import RunFiles, read_rounds

    train_gail(cfg, demos, backend=backend, overwrite=True, progress=False)
    rows = read_rounds(RunFiles(cfg.out).rounds_csv)
    return rows[-1]["timesteps"] / rows[-1]["seconds"], [r["mission_return_mean"] for r in rows]


def _ros_rate(cfg, demos) -> tuple[float, list[float]]:
    import rclpy

    from gail_trainer.lockstep_client import GailTrainerNode
    from gail_trainer.lockstep_launch import lockstep_nodes
    from gail_trainer.swarm_task import default_arena_path

    with lockstep_nodes((cfg.envs,), robots=cfg.robots, arena_file=default_arena_path(cfg.mission),
                        prefix="bench_lockstep") as names:
        rclpy.init()
        try:
            node = GailTrainerNode(sim_nodes=names, n_robots=cfg.robots, control_period=cfg.control_period,
                                   mission=cfg.mission, timeout=60)
            try:
                return _rate(cfg, demos, backend=node)
            finally:
                node.close()
        finally:
            rclpy.shutdown()


def speed_records(tmp: Path, rounds: int) -> list[dict]:
    base = _config(tmp / "speed")
    cfg = _config(tmp / "speed", timesteps=rounds * base.round_timesteps, snapshots=rounds)
    demos = _demonstrations(cfg)
    local, ros = [], []
    for _ in range(2):
        local.append(_rate(cfg, demos))
        ros.append(_ros_rate(_config(tmp / "speed", timesteps=cfg.timesteps, snapshots=rounds, sim="ros",
                                     sim_nodes=("bench_lockstep_0",)), demos))
    best_local, best_ros = max(local)[0], max(ros)[0]
    identical = all(a[1] == b[1] for a, b in zip(local, ros))
    params = {"mission": MISSION, "envs": cfg.envs, "robots": cfg.robots, "rounds": rounds,
              "round_steps": cfg.round_timesteps, "torch_threads": cfg.torch_threads,
              "timing": "best of 2 interleaved runs, training time without set-up"}
    return [
        {"benchmark": "gail_training_steps", "params": {**params, "sim": "inprocess"}, "value": best_local,
         "unit": "agent-steps/s", "baseline": None, "baseline_value": None, "ratio": None},
        {"benchmark": "gail_training_steps", "params": {**params, "sim": "ros", "sim_nodes": 1,
                                                        "identical": identical},
         "value": best_ros, "unit": "agent-steps/s", "baseline": "gail_training_steps sim=inprocess",
         "baseline_value": best_local, "ratio": best_ros / best_local},
    ]


def full_run_record(tmp: Path, quick: bool) -> dict:
    from gail_trainer.gail import train_gail
    from gail_trainer.run_files import RunFiles, read_rounds

    default = _config(tmp / "full")
    cfg = default if not quick else _config(tmp / "full", timesteps=QUICK_FULL_ROUNDS * default.round_timesteps)
    start = time.perf_counter()
    demos = _demonstrations(cfg)
    train_gail(cfg, demos, overwrite=True, progress=False)
    wall = time.perf_counter() - start
    rows = read_rounds(RunFiles(cfg.out).rounds_csv)
    training = rows[-1]["seconds"]
    value = wall if not quick else (wall - training) + training / len(rows) * default.rounds
    return {"benchmark": "gail_full_run_wall_time",
            "params": {"mission": MISSION, "timesteps": default.timesteps, "rounds": default.rounds,
                       "snapshots": default.snapshots, "envs": default.envs, "demo_rollouts": default.demo_rollouts,
                       "measured_rounds": len(rows), "extrapolated": quick, "setup_s": round(wall - training, 2)},
            "value": value, "unit": "s", "baseline": "goal: 10 min on 2 cores", "baseline_value": GOAL_SECONDS,
            "ratio": value / GOAL_SECONDS}


def run(*, quick: bool = False) -> list[dict]:
    _isolate_ros()
    tmp = Path(tempfile.mkdtemp(prefix="bench_training_"))
    try:
        records = speed_records(tmp, QUICK_SPEED_ROUNDS if quick else SPEED_ROUNDS)
        records.append(full_run_record(tmp, quick))
        return records
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
