"""What one job of the grid does, in whatever process the engine runs it.

Every job is a plain function of its JSON parameters that writes its results into the
experiment directory; rerunning it is safe: training resumes from the run's newest
checkpoint (:class:`~gail_trainer.training.RoundRunner`), evaluations are rewritten.
Every file is written atomically (:mod:`swarm_interface.atomic`); where a job writes
several, the one the report looks for (the CSV) is written last.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from feature_aggregator.joint_obs import SWARM
from swarm_interface.atomic import atomic_open, atomic_path

from ..config import TrainConfig
from ..sim_backend import episode_seed
from ..swarm_task import mission_arena
from .grid import Job
from .trivial import TRIVIAL_POLICIES, trivial_rollout

TRIVIAL_SEED = 9_000_000
"""Seed of the spawn seeds of the trivial policies' episodes."""
EVALUATION_CSV = "evaluation.csv"
FEATURES_NPZ = "features.npz"
TRIVIAL_CSV = "trivial.csv"


def run_job(job: Job) -> dict:
    """Run ``job``; a small JSON result (paths, counts)."""
    import torch as th

    th.set_num_threads(1)
    if job.kind in ("ppo", "gail"):
        return train_job(TrainConfig(**job.params["config"]))
    if job.kind == "eval":
        return evaluate_job(job.params["run"])
    if job.kind == "trivial":
        return trivial_job(job.params["mission"], job.params["out"], episodes=job.params["episodes"])
    if job.kind == "scale":
        from .scaling import scale_run_job

        return scale_run_job(**job.params)
    if job.kind == "scale_reference":
        from .scaling import scale_reference_job

        return scale_reference_job(**job.params)
    raise ValueError(f"job {job.id}: unknown kind {job.kind!r}")


def train_job(cfg: TrainConfig) -> dict:
    """Train (or resume) one PPO or GAIL run."""
    from ..run_files import RunFiles
    from ..train import train

    resumed = RunFiles(cfg.out).latest_checkpoint()
    policy = train(cfg, progress=False)
    return {"policy": str(policy), "resumed_at_round": resumed[0] if resumed else 0, "rounds": cfg.rounds}


def demonstration_features(cfg: TrainConfig) -> np.ndarray:
    """Swarm features (T+1, R, 23) of a GAIL run's demonstrations, one column per (rollout, robot) trajectory."""
    from ..demonstrations import load_demonstrations

    demos = load_demonstrations(cfg)
    return np.stack([np.asarray(t.obs)[:, SWARM] for t in demos.trajectories], axis=1)


def evaluate_job(run: str) -> dict:
    """Evaluate a GAIL run: ``evaluation.csv`` (returns) and ``features.npz`` (demonstration, first, final)."""
    from ..evaluation import evaluate_run_rollouts, write_csv
    from ..run_files import RunFiles

    rows, rollouts = evaluate_run_rollouts(run)
    cfg = TrainConfig.load(RunFiles(run).config)
    with atomic_path(Path(run) / FEATURES_NPZ) as tmp:
        np.savez_compressed(tmp, demonstration=demonstration_features(cfg),
                            **{stage: r.features for stage, r in rollouts.items()})
    write_csv(rows, Path(run) / EVALUATION_CSV)
    return {"episodes": len(rows)}


def trivial_seeds(episodes: int) -> tuple[int, ...]:
    return tuple(episode_seed(TRIVIAL_SEED, k) for k in range(episodes))


def trivial_job(mission: str, out: str, *, episodes: int) -> dict:
    """Roll out every trivial policy ``episodes`` times: ``trivial.csv`` and ``features.npz`` in ``out``."""
    arena = mission_arena(mission)
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    rollouts = {name: trivial_rollout(name, arena=arena, seeds=trivial_seeds(episodes)) for name in TRIVIAL_POLICIES}
    with atomic_path(path / FEATURES_NPZ) as tmp:
        np.savez_compressed(tmp, **{name: r.features for name, r in rollouts.items()})
    with atomic_open(path / TRIVIAL_CSV, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["mission", "policy", "episode", "return"])
        for name, r in rollouts.items():
            writer.writerows([mission, name, k, f"{v:.6g}"] for k, v in enumerate(r.returns))
    return {"episodes": episodes * len(rollouts)}


def read_trivial_csv(path: str | Path) -> dict[str, list[float]]:
    """policy -> returns of a ``trivial.csv``."""
    out: dict[str, list[float]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["policy"], []).append(float(row["return"]))
    return out
