"""Training runs through the real CLI: bag -> GAIL -> exported policy -> evaluation; PPO -> bags -> GAIL; resume."""
import csv
import json
import shutil
import sys

import numpy as np
import torch

from gail_trainer.config import TrainConfig
from gail_trainer.evaluation import read_csv
from gail_trainer.run_comparison import compare_runs, kill_at_checkpoint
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


def killed_and_resumed(args: list[str], out, *, after_round: int) -> int:
    """SIGKILL ``swarmgail train ... --out out`` once checkpoint ``after_round`` is complete, then rerun it; the round
    it resumed at."""
    command = [sys.executable, "-m", "swarmgail.cli", *args, "--out", str(out)]
    resumed_at = kill_at_checkpoint(command, out, after_round=after_round, timeout=240)
    assert swarmgail([*args, "--out", str(out)]) == 0
    return resumed_at


def test_a_killed_gail_run_resumes_into_the_uninterrupted_run(demo_bag, tmp_path):
    args = ["train", "gail", "--mission", "full_speed", "--demos", str(demo_bag), "--timesteps", str(306 * 6),
            "--envs", "2", "--snapshots", "6", "--demo-batch-size", "128", "--seed", "3", "--no-progress"]
    assert swarmgail([*args, "--out", str(tmp_path / "whole")]) == 0
    files = RunFiles(tmp_path / "resumed")
    resumed_at = killed_and_resumed(args, files.root, after_round=2)
    assert 2 <= resumed_at < 6
    log = rounds(files)
    assert [int(r["round"]) for r in log] == list(range(6))  # each round once: continued, not started over
    assert [int(r["timesteps"]) for r in log] == [306 * (k + 1) for k in range(6)]
    assert files.snapshot_indices() == list(range(7)) and load_policy(files.policy).metadata["round"] == 6

    diff = compare_runs(tmp_path / "whole", files.root)
    assert diff.snapshots == 7 and diff.identical, diff  # snapshots, rounds.csv and the final state, bit for bit

    # the comparison sees one changed weight, round or state entry
    shutil.copytree(files.root, tmp_path / "changed")
    changed = RunFiles(tmp_path / "changed")
    weights = dict(np.load(changed.snapshot(5)))
    weights["bias_0"][3] += 1e-6
    np.savez(changed.snapshot(5), **weights)
    log[2]["mission_return_mean"] = str(float(log[2]["mission_return_mean"]) + 1e-3)
    with open(changed.rounds_csv, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(log[0]))
        writer.writeheader()
        writer.writerows(log)
    state_file = changed.latest_checkpoint()[1] / "trainer.pt"
    state = torch.load(state_file, weights_only=False)
    state["extra"]["disc_step"] += 1
    torch.save(state, state_file)
    diff = compare_runs(files.root, changed.root)
    assert diff.differing_snapshots == (5,) and 0 < diff.max_weight_difference < 1e-5
    assert diff.differing_rounds == (2,) and diff.state_differences == ("/trainer/extra/disc_step",)

    # the same directory with another configuration is refused, naming the difference
    assert swarmgail([*args[:-1], "--seed", "9", "--no-progress", "--out", str(files.root)]) == 1


def test_a_killed_ppo_run_resumes_into_the_uninterrupted_run(tmp_path):
    args = ["train", "ppo", "--mission", "full_speed", "--timesteps", str(306 * 5), "--envs", "2", "--snapshots", "5",
            "--eval-episodes", "1", "--no-progress"]
    assert swarmgail([*args, "--out", str(tmp_path / "whole")]) == 0
    assert 2 <= killed_and_resumed(args, tmp_path / "resumed", after_round=2) < 5
    diff = compare_runs(tmp_path / "whole", tmp_path / "resumed")
    assert diff.snapshots == 6 and diff.identical, diff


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
