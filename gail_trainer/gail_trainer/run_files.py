"""The files of a run directory, its snapshot schedule, round log and resumable checkpoints.

Layout of ``runs/NAME/``::

    config.json              the TrainConfig (with field docs)
    demonstrations.json      (gail) demonstration source, bags and rollout returns
    rounds.csv               one row per round: timesteps, wall time, mission return, discriminator stats
    tb/                      TensorBoard event files
    snapshots/policy_XXX.*   exported policies: 000 = initial, then ``snapshots`` evenly spaced, the last = final
    checkpoint/latest.json   the round the newest complete checkpoint resumes at
    checkpoint/round_NNNNN/  ppo.zip and trainer.pt: everything the rest of the run depends on (below)
    policy.npz, policy.json  the final policy (numpy runtime format)

A checkpoint is written with every snapshot; ``latest.json`` is replaced
atomically after the checkpoint's files are complete, so an interruption at any
moment leaves the previous checkpoint usable. Every file of the run is written
atomically (:mod:`swarm_interface.atomic`: a temporary beside it, fsynced, then
renamed into place; ``rounds.csv`` is rewritten whole each round), so a crash or a
failed write (a full disk) leaves each file complete, old or new; only the
TensorBoard event files in ``tb/`` are appended. A failed write ends ``swarmgail
train`` with one line naming the file and the checkpoint the run resumes from
(:func:`resume_note`).

A checkpoint is taken between rounds (rounds are whole episodes) and holds all
that the rest of the run depends on, so that a resumed run writes the same
snapshots, ``rounds.csv`` (but its wall-clock ``seconds``) and final policy as the
uninterrupted run, bit for bit:

* ``ppo.zip`` (SB3 ``PPO.save``): policy and value weights, their Adam state, and
  SB3's counters (``num_timesteps``, ``_n_updates``, episode info buffer). Its
  rollout buffer, last observation and episode starts are not saved: every round
  starts with an empty buffer and a fresh episode, which the resumed run re-creates
  by resetting the env.
* ``trainer.pt`` (``torch.save`` of a dict, format :data:`CHECKPOINT_FORMAT`):
  ``round``; ``elapsed`` (training seconds so far); ``rng``: the torch, numpy and
  Python global generators and the model's action/observation space generators;
  ``env``: ``{"seed", "episode"}``, the episode in progress, which had just begun
  (its reset is a function of ``episode_seed(seed, episode)`` alone, so the
  resumed run restarts it in the same state); ``extra``: the algorithm's state;
  for GAIL ``disc`` (discriminator weights with its running input normalisation),
  ``disc_opt`` (its Adam state), imitation's ``disc_step`` and ``global_step``
  counters, and ``expert`` (the expert batch sampler's generator, epoch order and
  position, see :class:`gail_trainer.gail.ExpertBatches`). imitation's generator
  replay buffer is not saved: it holds one round of samples and every round
  replaces all of them before the discriminator samples from it.

Not in a checkpoint, because a resumed run rebuilds them exactly: the
demonstrations (re-executed from the bags with their recorded seeds, behaviours'
generators included) and the simulator (every reset respawns from its seed, see
``swarm_sim_node.engine.SwarmSim.reset``).

Format 1 (``torch_rng``, ``numpy_rng``, ``episode``) is still read; a run resumed
from it continues, but not bit for bit.
"""
from __future__ import annotations

import csv
import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from swarm_interface.atomic import WriteError, atomic_open, atomic_write_text, describe

from .config import TrainConfig

CHECKPOINT_FORMAT = 2
"""Version of ``trainer.pt``."""
RESUMABLE_CHANGES = frozenset({"sim", "sim_nodes", "ros_timeout", "torch_threads"})
"""Fields a resumed run may change: they do not change the results (same seed, same trajectories)."""


class RunConflict(RuntimeError):
    """The run directory holds a different run."""


class RunFiles:
    """Paths of one run directory."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.config = self.root / "config.json"
        self.demonstrations = self.root / "demonstrations.json"
        self.rounds_csv = self.root / "rounds.csv"
        self.tensorboard = self.root / "tb"
        self.snapshots = self.root / "snapshots"
        self.checkpoints = self.root / "checkpoint"
        self.latest = self.checkpoints / "latest.json"
        self.policy = self.root / "policy.npz"

    def snapshot(self, index: int) -> Path:
        """The exported policy file of snapshot ``index`` (0 = initial policy)."""
        return self.snapshots / f"policy_{index:03d}.npz"

    def snapshot_indices(self) -> list[int]:
        """Indices of the snapshots on disk, ascending."""
        return sorted(int(p.stem.split("_")[1]) for p in self.snapshots.glob("policy_*.npz"))

    def checkpoint_dir(self, round_: int) -> Path:
        return self.checkpoints / f"round_{round_:05d}"

    def latest_checkpoint(self) -> tuple[int, Path] | None:
        """(round to resume at, checkpoint directory) of the newest complete checkpoint, if any."""
        if not self.latest.is_file():
            return None
        info = json.loads(self.latest.read_text())
        path = self.checkpoints / info["dir"]
        return (int(info["round"]), path) if path.is_dir() else None

    def commit_checkpoint(self, round_: int) -> None:
        """Point ``latest.json`` at round ``round_``'s (complete) checkpoint and drop older ones."""
        atomic_write_text(self.latest, json.dumps({"round": round_, "dir": self.checkpoint_dir(round_).name}) + "\n")
        for old in self.checkpoints.glob("round_*"):
            if old.name != self.checkpoint_dir(round_).name:
                shutil.rmtree(old, ignore_errors=True)


def open_run(cfg: TrainConfig, *, overwrite: bool = False) -> RunFiles:
    """Create or reopen ``cfg.out``: a new run, a resumable one with the same configuration, or a conflict.

    Raises :class:`RunConflict` naming the differing fields when the directory holds a
    run with another configuration (unless ``overwrite``, which deletes it).
    """
    files = RunFiles(cfg.out)
    if files.config.is_file():
        stored = TrainConfig.load(files.config)
        diffs = [d for d in cfg.differences(stored) if d not in RESUMABLE_CHANGES]
        if overwrite:
            shutil.rmtree(files.root)
        elif diffs:
            raise RunConflict(f"{files.root} holds a run with a different configuration "
                              f"(differs in {', '.join(diffs)}); use another --out or --overwrite")
    elif overwrite and files.root.exists():
        shutil.rmtree(files.root)
    files.root.mkdir(parents=True, exist_ok=True)
    files.snapshots.mkdir(exist_ok=True)
    files.checkpoints.mkdir(exist_ok=True)
    cfg.save(files.config)
    return files


def resume_note(files: RunFiles) -> str:
    """What an interrupted run kept, for the one line it ends with: the checkpoint the same command resumes from."""
    try:
        latest = files.latest_checkpoint()
    except (OSError, ValueError, KeyError):
        latest = None
    if latest is None:
        return "no checkpoint is complete yet: the same command starts the run over"
    round_, path = latest
    return f"the run is resumable from round {round_} ({path}): run the same command again"


def failure_line(files: RunFiles, exc: OSError) -> str:
    """``error: no space left on device writing runs/x/...; the run is resumable from round 2 (...)...``."""
    return f"error: {describe(exc)}; {resume_note(files)}"


def snapshot_rounds(rounds: int, snapshots: int) -> list[int]:
    """The rounds (1-based counts of finished rounds) after which snapshots 1..S are taken.

    Evenly spaced, the last after the final round; with fewer rounds than snapshots,
    one after every round.
    """
    s = min(snapshots, rounds)
    return sorted({int(np.ceil(i * rounds / s)) for i in range(1, s + 1)})


class RoundLog:
    """Per-round metrics to ``rounds.csv`` and TensorBoard (``tb/``), continued across resumes.

    The CSV is rewritten whole (atomically) after every round, so it always holds complete
    rows; a failed TensorBoard write is raised as a :class:`~swarm_interface.atomic.WriteError`
    naming ``tb/``.

    Args:
        files: the run directory.
        columns: CSV columns after ``round``.
        start_round: rounds already done; CSV rows of later rounds (from an interrupted
            attempt past the last checkpoint) are dropped.
    """

    def __init__(self, files: RunFiles, *, columns: Sequence[str], start_round: int):
        from torch.utils.tensorboard import SummaryWriter

        self.path = files.rounds_csv
        self.columns = ["round", *columns]
        self._rows: list[dict] = []
        if start_round and self.path.is_file():
            with open(self.path, newline="") as fh:
                self._rows = [r for r in csv.DictReader(fh) if int(r["round"]) < start_round]
        self._write_csv()
        self._tb_dir = files.tensorboard
        try:
            self._tb = SummaryWriter(str(files.tensorboard), purge_step=None)
        except OSError as exc:
            raise WriteError.of(exc, self._tb_dir) from exc

    def _write_csv(self) -> None:
        with atomic_open(self.path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.columns)
            writer.writeheader()
            writer.writerows(self._rows)

    def write(self, round_: int, values: Mapping[str, float], *, step: int) -> None:
        """Add round ``round_`` (0-based) to the CSV and log the values to TensorBoard at ``step`` (timesteps)."""
        self._rows.append({"round": round_, **{k: _fmt(values.get(k)) for k in self.columns[1:]}})
        try:
            self._write_csv()
        except BaseException:
            self._rows.pop()
            raise
        try:
            for k, v in values.items():
                if v is not None and np.isfinite(v):
                    self._tb.add_scalar(k.replace("_", "/", 1) if "_" in k else k, float(v), step)
            self._tb.flush()
        except OSError as exc:
            raise WriteError.of(exc, self._tb_dir) from exc

    def close(self) -> None:
        try:
            self._tb.close()
        except OSError as exc:
            raise WriteError.of(exc, self._tb_dir) from exc


def _fmt(v) -> str:
    return "" if v is None else f"{v:.6g}" if isinstance(v, float) else str(v)


def read_rounds(path: str | Path) -> list[dict[str, float]]:
    """The rows of a ``rounds.csv`` with numeric values."""
    with open(path, newline="") as fh:
        return [{k: float(v) if v != "" else float("nan") for k, v in row.items()} for row in csv.DictReader(fh)]
