"""Evaluate trained runs: returns of the first and final policies and of the demonstrations, CSV and violins.

Paper section V: every policy is evaluated ``eval_episodes`` (5) times in simulation;
the figure shows, per mission, violins of the returns of the demonstrations, of the
initial policies (pi_0) and of the final ones, coloured by the demonstration source
(human-operated or scripted vs. PPO-trained), dark for pi_0 and light for the final
policy, with one black dot per evaluation.

Policies are loaded from their exported files with
``turtlebot_controller.policy_runtime.load_policy`` (numpy only), deterministic. The
first and final policies of a run are evaluated on the same spawn seeds: those of
the demonstration rollouts when the run recorded them, else seeds derived from the
run seed. Each run is evaluated with the hardware protection layer if it was trained
with it (``TrainConfig.protection``), unless ``protection`` says otherwise: evaluating
every run with it measures how policies fare behind the real robots' layer.
"""
from __future__ import annotations

import csv
import json
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from swarm_bags.rollout import Rollout
from swarm_interface.atomic import atomic_open, atomic_path
from swarm_robot.missions import MISSIONS
from turtlebot_controller.policy_runtime import load_policy

from .config import TrainConfig
from .rollouts import run_policy, runtime_actor
from .run_files import RunFiles
from .sim_backend import episode_seed
from .swarm_task import mission_arena

EVAL_SEED_OFFSET = 5_000_000
"""Added to the run seed for evaluation spawn seeds when the demonstrations' are unknown."""
STAGES = ("demonstration", "first", "final")
SOURCE_COLORS = {"human": ("#1f4e99", "#4f86d9", "#a9c8f5"), "scripted": ("#1f4e99", "#4f86d9", "#a9c8f5"),
                 "ppo": ("#7a4419", "#b06b32", "#e2b48a")}
"""Per source, the (demonstration, first, final) colours: blue for human/scripted, brown for PPO."""


@dataclass(frozen=True)
class EvalRow:
    """One evaluation episode (or demonstration rollout) of one run."""

    run: str
    mission: str
    algo: str
    source: str
    stage: str
    episode: int
    ret: float


def run_source(files: RunFiles, cfg: TrainConfig) -> str:
    """The demonstration source of a run: human, scripted or ppo (a PPO run is its own source)."""
    if cfg.algo == "ppo":
        return "ppo"
    if cfg.demo_source:
        return cfg.demo_source
    if files.demonstrations.is_file():
        return json.loads(files.demonstrations.read_text()).get("source") or "human"
    return "human"


def evaluation_seeds(files: RunFiles, cfg: TrainConfig) -> tuple[int, ...]:
    """Spawn seeds of the evaluation episodes of a run (see the module docstring)."""
    if files.demonstrations.is_file():
        seeds = json.loads(files.demonstrations.read_text()).get("seeds") or []
        if len(seeds) >= cfg.eval_episodes:
            return tuple(int(s) for s in seeds[:cfg.eval_episodes])
    return tuple(episode_seed(cfg.seed + EVAL_SEED_OFFSET, k) for k in range(cfg.eval_episodes))


def policy_rollout(path: str | Path, cfg: TrainConfig, seeds: Sequence[int],
                   protection: bool | None = None) -> Rollout:
    """Episodes (one env per seed) of the exported policy at ``path`` in ``cfg``'s arena and timing
    (with the protection layer if ``protection``, default ``cfg.protection``)."""
    arena = mission_arena(cfg.mission, cfg.arena or None)
    policy = load_policy(path)
    return run_policy(runtime_actor(policy), arena=arena, seeds=seeds, n_robots=cfg.robots,
                      episode_seconds=cfg.episode_seconds, control_period=cfg.control_period,
                      physics_dt=cfg.physics_dt, protection=cfg.protection if protection is None else protection,
                      observation=policy.observation)


def evaluate_policy(path: str | Path, cfg: TrainConfig, seeds: Sequence[int],
                    protection: bool | None = None) -> np.ndarray:
    """Mission returns (len(seeds),) of the exported policy at ``path``, one episode per seed."""
    return policy_rollout(path, cfg, seeds, protection).returns


def evaluate_run(run: str | Path, protection: bool | None = None) -> list[EvalRow]:
    """Rows for the demonstrations (GAIL runs), the first (snapshot 0) and the final policy of ``run``
    (policies with the protection layer if ``protection``, default: as the run was trained)."""
    return evaluate_run_rollouts(run, protection)[0]


def evaluate_run_rollouts(run: str | Path, protection: bool | None = None) -> tuple[list[EvalRow], dict[str, Rollout]]:
    """:func:`evaluate_run`'s rows and the evaluation rollouts of the ``first`` and ``final`` policies."""
    files = RunFiles(run)
    if not files.config.is_file():
        raise FileNotFoundError(f"{run}: not a run directory (no config.json)")
    cfg = TrainConfig.load(files.config)
    if not files.policy.is_file():
        raise FileNotFoundError(f"{run}: no final policy (policy.npz); is the run finished?")
    source = run_source(files, cfg)
    seeds = evaluation_seeds(files, cfg)
    rows = []

    def add(stage: str, returns: Iterable[float]) -> None:
        rows.extend(EvalRow(str(run), cfg.mission, cfg.algo, source, stage, k, float(r)) for k, r in enumerate(returns))

    if cfg.algo == "gail" and files.demonstrations.is_file():
        info = json.loads(files.demonstrations.read_text())
        horizon = info.get("horizon_seconds")
        if horizon and abs(horizon - cfg.episode_seconds) > 1e-6:
            warnings.warn(f"{run}: the demonstration returns cover {horizon:g} s, the policies' "
                          f"{cfg.episode_seconds:g} s", stacklevel=2)
        add("demonstration", info["returns"])
    rollouts = {"first": policy_rollout(files.snapshot(0), cfg, seeds, protection),
                "final": policy_rollout(files.policy, cfg, seeds, protection)}
    for stage, rollout in rollouts.items():
        add(stage, rollout.returns)
    return rows, rollouts


def write_csv(rows: Sequence[EvalRow], path: str | Path) -> Path:
    """Write the rows (columns run, mission, algo, source, stage, episode, return), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["run", "mission", "algo", "source", "stage", "episode", "return"])
        for r in rows:
            d = asdict(r)
            writer.writerow([d["run"], d["mission"], d["algo"], d["source"], d["stage"], d["episode"],
                             f"{d['ret']:.6g}"])
    return path


def read_csv(path: str | Path) -> list[EvalRow]:
    with open(path, newline="") as fh:
        return [EvalRow(r["run"], r["mission"], r["algo"], r["source"], r["stage"], int(r["episode"]),
                        float(r["return"]))
                for r in csv.DictReader(fh)]


def _groups(rows: Sequence[EvalRow]) -> list[tuple[str, str, str, list[float]]]:
    """(algo, source, stage, returns) of one mission's rows in plotting order: GAIL runs by source, then PPO runs."""
    out = []
    for algo in ("gail", "ppo"):
        for source in SOURCE_COLORS:
            for stage in STAGES:
                values = [r.ret for r in rows if (r.algo, r.source, r.stage) == (algo, source, stage)]
                if values:
                    out.append((algo, source, stage, values))
    return out


def plot_mission(ax, rows: Sequence[EvalRow], mission: str) -> None:
    """Violins of one mission's returns on ``ax``, one per (algo, source, stage), with a dot per evaluation."""
    groups = _groups([r for r in rows if r.mission == mission])
    rng = np.random.default_rng(0)
    labels = {"demonstration": "demo", "first": r"$\pi_0$", "final": r"$\pi_{final}$"}
    for x, (_algo, source, stage, values) in enumerate(groups):
        color = SOURCE_COLORS[source][STAGES.index(stage)]
        if len(set(values)) > 1:
            parts = ax.violinplot([values], positions=[x], widths=0.8, showextrema=False)
            for body in parts["bodies"]:
                body.set_facecolor(color)
                body.set_edgecolor("black")
                body.set_alpha(0.9)
        else:
            ax.hlines(values[0], x - 0.3, x + 0.3, color=color, linewidth=3)
        ax.scatter(x + rng.uniform(-0.08, 0.08, len(values)), values, s=12, facecolors="none", edgecolors="black",
                   linewidths=0.8, zorder=3)
    names = [f"{labels[st]}\n{'PPO run' if algo == 'ppo' else src}" for algo, src, st, _ in groups]
    ax.set_xticks(range(len(groups)), names, fontsize=7)
    ax.set_title(mission.replace("_", " "))
    ax.set_ylabel("return")


def save_figure(fig, path: Path, *, dpi: int, written: list[Path] | None = None) -> Path:
    """``fig.savefig(path)`` atomically (the PNG has its name: the same bytes); closes the figure; appends
    ``path`` to ``written`` once it is complete."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
        plt.close(fig)
    if written is not None:
        written.append(path)
    return path


def plot_violins(rows: Sequence[EvalRow], out_dir: str | Path, *, written: list[Path] | None = None) -> list[Path]:
    """One PNG per mission (``returns_<mission>.png``) and all missions in ``returns.png``; their paths
    (each also appended to ``written`` as soon as it is complete)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    missions = [m for m in MISSIONS if any(r.mission == m for r in rows)]
    paths = []
    for m in missions:
        fig, ax = plt.subplots(figsize=(4, 3.2), constrained_layout=True)
        plot_mission(ax, rows, m)
        paths.append(save_figure(fig, out_dir / f"returns_{m}.png", dpi=120, written=written))
    if missions:
        cols = min(3, len(missions))
        nrows = int(np.ceil(len(missions) / cols))
        fig, axes = plt.subplots(nrows, cols, figsize=(4 * cols, 3.2 * nrows), constrained_layout=True, squeeze=False)
        for ax, m in zip(axes.flat, missions):
            plot_mission(ax, rows, m)
        for ax in list(axes.flat)[len(missions):]:
            ax.set_visible(False)
        paths.append(save_figure(fig, out_dir / "returns.png", dpi=120, written=written))
    return paths


def evaluate_runs(runs: Sequence[str | Path], out_dir: str | Path, protection: bool | None = None, *,
                  written: list[Path] | None = None) -> tuple[list[EvalRow], list[Path]]:
    """Evaluate every run (see :func:`evaluate_run`); write ``returns.csv`` and the violin PNGs into ``out_dir``.

    Each file is written atomically and appended to ``written`` once complete (what a
    failed write, a :class:`~swarm_interface.atomic.WriteError`, left done)."""
    written = [] if written is None else written
    rows = [row for run in runs for row in evaluate_run(run, protection)]
    written.append(write_csv(rows, Path(out_dir) / "returns.csv"))
    paths = [written[-1], *plot_violins(rows, out_dir, written=written)]
    return rows, paths
