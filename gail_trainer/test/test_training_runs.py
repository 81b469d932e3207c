"""Training runs through the real CLI: bag -> GAIL -> exported policy -> evaluation; PPO -> bags -> GAIL; resume."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np

from gail_trainer.config import TrainConfig
from gail_trainer.evaluation import read_csv
from gail_trainer.run_files import RunFiles
from swarmgail.cli import main as swarmgail
from turtlebot_controller.policy_runtime import load_policy

SMALL = ["--envs", "4", "--snapshots", "4", "--demo-batch-size", "128"]
"""4 envs x 3 robots x 51 steps = 612 agent steps per round."""


def rounds(files: RunFiles) -> list[dict]:
    with open(files.rounds_csv, newline="") as fh:
        return list(csv.DictReader(fh))


def test_bag_to_exported_policy_that_evaluation_scores(demo_bag, tmp_path, capsys):
    out = tmp_path / "runs" / "fs"
    assert swarmgail(["train", "gail", "--mission", "full_speed", "--demos", str(demo_bag), "--out", str(out),
                      "--timesteps", "3060", "--seed", "1", "--no-progress", *SMALL]) == 0
    files = RunFiles(out)
    cfg = TrainConfig.load(files.config)
    assert (cfg.algo, cfg.rounds, cfg.demos) == ("gail", 5, (str(demo_bag),))
    assert "Discriminator Adam learning rate" in json.loads(files.config.read_text())["_doc"]["disc_lr"]
    log = rounds(files)
    assert [int(r["round"]) for r in log] == list(range(5))
    assert all(0.0 <= float(r["disc_acc"]) <= 1.0 and float(r["disc_loss"]) > 0 for r in log)
    assert np.isfinite([float(r["mission_return_mean"]) for r in log]).all()
    assert files.snapshot_indices() == [0, 1, 2, 3, 4]
    assert list(files.tensorboard.glob("events.out.tfevents.*"))
    demos = json.loads(files.demonstrations.read_text())
    assert demos["rollouts"] == 5 and demos["transitions"] == 5 * 3 * 51 and demos["source"] == "scripted"
    assert min(demos["returns"]) > 10.0  # the Random demonstration drives at full speed most of the time

    policy = load_policy(files.policy)
    assert policy.metadata["snapshot"] == 4 and policy.metadata["mission"] == "full_speed"
    assert policy(np.zeros(10)).shape == (2,)

    capsys.readouterr()
    assert swarmgail(["evaluate", str(out), "--out", str(tmp_path / "eval")]) == 0
    rows = read_csv(tmp_path / "eval" / "returns.csv")
    stages = {st: [r.ret for r in rows if r.stage == st] for st in ("demonstration", "first", "final")}
    assert [len(v) for v in stages.values()] == [5, 5, 5]
    assert np.allclose(stages["demonstration"], demos["returns"], atol=1e-5)
    assert all(0.0 <= r <= 0.31 * 51 for r in stages["first"] + stages["final"])
    assert (tmp_path / "eval" / "returns_full_speed.png").stat().st_size > 5000
    assert "full_speed" in capsys.readouterr().out


def test_ppo_rollouts_are_bags_that_gail_takes_like_demonstrations(tmp_path):
    ppo = tmp_path / "ppo"
    assert swarmgail(["train", "ppo", "--mission", "full_speed", "--out", str(ppo), "--timesteps", "1224",
                      "--no-progress", *SMALL]) == 0
    bags = sorted((ppo / "demos").iterdir())
    assert [b.name for b in bags] == [f"rollout_{k}" for k in range(5)]
    assert all((b / "metadata.yaml").is_file() for b in bags)
    gail = tmp_path / "gail"
    assert swarmgail(["train", "gail", "--mission", "full_speed", "--demos", ",".join(map(str, bags)),
                      "--out", str(gail), "--timesteps", "1224", "--no-progress", *SMALL]) == 0
    demos = json.loads(RunFiles(gail).demonstrations.read_text())
    assert demos["source"] == "ppo" and demos["rollouts"] == 5 and len(set(demos["seeds"])) == 5
    # the bags hold what the PPO policy did: evaluating it on the same seeds gives the same returns
    from gail_trainer.evaluation import evaluate_policy
    cfg = TrainConfig.load(ppo / "config.json")
    assert np.allclose(evaluate_policy(ppo / "policy.npz", cfg, demos["seeds"]), demos["returns"], atol=1e-4)


def test_an_interrupted_run_resumes_from_its_last_snapshot(demo_bag, tmp_path):
    out = tmp_path / "resume"
    args = ["train", "gail", "--mission", "full_speed", "--demos", str(demo_bag), "--out", str(out), "--timesteps",
            str(612 * 24), "--envs", "4", "--snapshots", "24", "--demo-batch-size", "128", "--no-progress"]
    files = RunFiles(out)
    proc = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while (files.latest_checkpoint() or (0,))[0] < 3:
            assert proc.poll() is None and time.monotonic() < deadline, "the run ended before it was interrupted"
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    resume_at = files.latest_checkpoint()[0]
    assert 3 <= resume_at < 24
    first = files.snapshot(1).read_bytes()
    mtime = os.stat(files.snapshot(1)).st_mtime_ns

    assert swarmgail(args) == 0
    log = rounds(files)
    assert [int(r["round"]) for r in log] == list(range(24))  # each round once: continued, not started over
    assert [int(r["timesteps"]) for r in log] == [612 * (k + 1) for k in range(24)]
    assert files.snapshot(1).read_bytes() == first and os.stat(files.snapshot(1)).st_mtime_ns == mtime
    assert files.snapshot_indices() == list(range(25))
    assert load_policy(files.policy).metadata["round"] == 24

    # the same directory with another configuration is refused, naming the difference
    assert swarmgail([*args[:-1], "--seed", "9", "--no-progress"]) == 1


def test_bad_options_are_named(tmp_path, capsys):
    assert swarmgail(["train", "gail", "--mission", "full_speed", "--demos", "x", "--out", str(tmp_path / "a"),
                      "--timesteps", "10"]) == 2
    assert "timesteps: 10 is less than one round" in capsys.readouterr().err
    assert swarmgail(["train", "ppo", "--mission", "nowhere", "--out", str(tmp_path / "b")]) == 2
    assert "mission: must be one of" in capsys.readouterr().err
    assert swarmgail(["train", "gail", "--mission", "full_speed", "--demos", str(tmp_path / "missing"),
                      "--out", str(tmp_path / "c"), "--no-progress"]) == 1
    assert "demos: no bag at" in capsys.readouterr().err
    assert swarmgail(["evaluate", str(tmp_path)]) == 1
    assert "not a run directory" in capsys.readouterr().err
