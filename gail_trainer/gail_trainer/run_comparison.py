"""Is a resumed run the run? Compare two run directories, and kill a run at a checkpoint to find out.

:func:`compare_runs` compares what two runs of the same configuration wrote: every
snapshot (weights array for array, metadata but the run directory), ``rounds.csv``
(but the wall-clock ``seconds``), the final policy, and the newest checkpoint's
full state (SB3 model and optimiser, the ``trainer.pt`` dict but ``elapsed``).
:func:`kill_at_checkpoint` runs a training command in a child process and SIGKILLs
it once a given checkpoint is complete: the fault of issue 10, item 4.
"""
from __future__ import annotations

import io
import json
import signal
import subprocess
import tempfile
import time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch as th

from .run_files import RunFiles, read_rounds

IGNORED_STATE = frozenset({"elapsed"})
"""``trainer.pt`` entries that are wall-clock measurements, not run state."""
SB3_COUNTERS = ("num_timesteps", "_n_updates", "_episode_num", "_num_timesteps_at_start")


@dataclass(frozen=True)
class RunDifference:
    """What differs between two runs (all empty/zero when one is the other bit for bit)."""

    snapshots: int
    """Snapshots compared (those of the first run)."""
    differing_snapshots: tuple[int, ...]
    """Indices of the snapshots whose weights or metadata differ (or that one run lacks)."""
    max_weight_difference: float
    """Largest absolute difference of a snapshot or final-policy weight (inf if one lacks a policy)."""
    differing_rounds: tuple[int, ...]
    """Rounds whose ``rounds.csv`` row differs outside ``seconds`` (or that one run lacks)."""
    final_return_difference: float
    """Difference of the last round's mean mission return (second minus first run)."""
    state_differences: tuple[str, ...]
    """Paths of the newest checkpoints' state entries that differ, e.g. ``ppo/policy.pth/log_std``."""

    @property
    def identical(self) -> bool:
        return not (self.differing_snapshots or self.differing_rounds or self.state_differences
                    or self.max_weight_difference or self.final_return_difference)


def _policy_arrays(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["metadata"] = {k: v for k, v in meta.get("metadata", {}).items() if k != "run"}
    return arrays, meta


def _policy_difference(a: Path, b: Path) -> tuple[float, bool]:
    """(largest weight difference, whether layout and metadata agree) of two exported policies (inf: no such file)."""
    if not (a.is_file() and b.is_file()):
        return float("inf"), False
    (wa, ma), (wb, mb) = _policy_arrays(a), _policy_arrays(b)
    if wa.keys() != wb.keys() or any(wa[k].shape != wb[k].shape for k in wa):
        return float("inf"), False
    worst = max((float(np.abs(wa[k].astype(np.float64) - wb[k]).max()) for k in wa if wa[k].size), default=0.0)
    return worst, ma == mb


def sb3_state(path: str | Path) -> dict:
    """The tensors of an SB3 ``PPO.save`` file (``policy.pth``, ``policy.optimizer.pth``) and its counters."""
    out = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.endswith(".pth"):
                out[name] = th.load(io.BytesIO(z.read(name)), weights_only=False)
        data = json.loads(z.read("data"))
    out["counters"] = {k: data.get(k) for k in SB3_COUNTERS}
    return out


def state_differences(a, b, path: str = "") -> list[str]:
    """Paths where two nested dicts/lists of tensors, arrays and values differ (exactly)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}" for k in sorted(set(a) ^ set(b), key=str)]
        for k in sorted(set(a) & set(b), key=str):
            if k not in IGNORED_STATE:
                out += state_differences(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b) or all(isinstance(x, (int, float, str, type(None))) for x in (*a, *b)):
            return [] if a == b else [path]
        return [d for k, (x, y) in enumerate(zip(a, b)) for d in state_differences(x, y, f"{path}[{k}]")]
    if isinstance(a, th.Tensor) and isinstance(b, th.Tensor):
        return [] if a.shape == b.shape and a.dtype == b.dtype and th.equal(a, b) else [path]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return [] if np.shape(a) == np.shape(b) and np.array_equal(a, b) else [path]
    return [] if type(a) is type(b) and a == b else [path]


def checkpoint_state(files: RunFiles) -> dict:
    """The newest checkpoint of a run: ``{"round", "ppo": sb3_state, "trainer": trainer.pt}``."""
    latest = files.latest_checkpoint()
    if latest is None:
        raise FileNotFoundError(f"{files.root}: no checkpoint")
    round_, path = latest
    return {"round": round_, "ppo": sb3_state(path / "ppo.zip"),
            "trainer": th.load(path / "trainer.pt", weights_only=False)}


def compare_runs(first: str | Path, second: str | Path) -> RunDifference:
    """How the run in ``second`` differs from the one in ``first`` (see the module docstring)."""
    a, b = RunFiles(first), RunFiles(second)
    indices = a.snapshot_indices()
    differing, worst = [], 0.0
    for i in sorted(set(indices) | set(b.snapshot_indices())):
        d, same_meta = _policy_difference(a.snapshot(i), b.snapshot(i))
        if d or not same_meta:
            differing.append(i)
        worst = max(worst, d)
    worst = max(worst, _policy_difference(a.policy, b.policy)[0])
    rows_a, rows_b = ({int(r["round"]): r for r in read_rounds(f.rounds_csv)} for f in (a, b))
    same = lambda x, y: all(k == "seconds" or x[k] == y.get(k) or (np.isnan(x[k]) and np.isnan(y.get(k, 0.0)))
                            for k in x)
    rounds = tuple(r for r in sorted(set(rows_a) | set(rows_b))
                   if r not in rows_a or r not in rows_b or not same(rows_a[r], rows_b[r]))
    last = max(rows_a) if rows_a else None
    ret = (rows_b[last]["mission_return_mean"] - rows_a[last]["mission_return_mean"]
           if last is not None and last in rows_b else float("nan"))
    return RunDifference(snapshots=len(indices), differing_snapshots=tuple(differing),
                         max_weight_difference=worst,
                         differing_rounds=rounds, final_return_difference=float(ret),
                         state_differences=tuple(state_differences(checkpoint_state(a), checkpoint_state(b))))


def kill_at_checkpoint(command: Sequence[str], out: str | Path, *, after_round: int, timeout: float = 300.0,
                       env: dict | None = None) -> int:
    """Run a training ``command`` writing ``out``; SIGKILL it once a checkpoint at ``after_round`` or later exists.

    Returns the round of the checkpoint it left (>= ``after_round``). Raises
    RuntimeError if the run ends first or ``timeout`` seconds pass.
    """
    files = RunFiles(out)
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(list(command), stdout=subprocess.DEVNULL, stderr=log, env=env)
        deadline = time.monotonic() + timeout
        try:
            while (files.latest_checkpoint() or (0,))[0] < after_round:
                if proc.poll() is not None:
                    log.seek(0)
                    raise RuntimeError(f"the run ended (status {proc.returncode}) before checkpoint {after_round}: "
                                       f"{log.read().decode(errors='replace')[-2000:]}")
                if time.monotonic() > deadline:
                    raise RuntimeError(f"no checkpoint {after_round} within {timeout} s")
                time.sleep(0.01)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGKILL)
            proc.wait()
    return files.latest_checkpoint()[0]
