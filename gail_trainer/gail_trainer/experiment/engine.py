"""Run a DAG of jobs on Ray: local on this machine's cores by default, or on a cluster.

:func:`run_jobs` submits every job whose dependencies are done, at most one per
CPU of the Ray cluster at a time (each job is single-threaded), and waits. A job
whose done marker (``OUT/jobs/<id>.json``) exists with the same parameter key is
not run again, so an interrupted grid resumes by running the same command: the
jobs that finished are skipped, a half-finished training run resumes from its
newest checkpoint. A failed job is reported and its dependants are skipped; the
others go on. A job (or the engine) that cannot write a file (a full disk: a
:class:`~swarm_interface.atomic.WriteError`, or an ``OSError`` of
:data:`~swarm_interface.atomic.WRITE_ERRNOS`) stops the session instead: the running
jobs are cancelled and :class:`JobWriteError` is raised. Every file is written
atomically, so a job whose marker was not written is not done and runs again in the
next session (a training run from its newest checkpoint).

``address`` (or ``RAY_ADDRESS``) connects to a running Ray cluster instead of
starting a local one; the workers must see the experiment directory at the same
path (a shared file system) and have the packages installed.
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from swarm_interface.atomic import atomic_write_text, describe, is_write_error

from .grid import Job
from .jobs import run_job


class ExperimentConflict(RuntimeError):
    """The experiment directory holds a finished job with other parameters."""


class JobWriteError(RuntimeError):
    """A job could not write a file (``error``, naming it); the session stopped, the running jobs cancelled."""

    def __init__(self, job_id: str, error: OSError, progress: Progress):
        super().__init__(f"job {job_id}: {describe(error)}")
        self.job_id, self.error, self.progress = job_id, error, progress


@dataclass
class Progress:
    """Counts of a grid's jobs and an estimate of the time left."""

    total: int
    done: int = 0
    skipped: int = 0
    """Done before this session (markers on disk)."""
    running: int = 0
    failed: int = 0
    blocked: int = 0
    """Not run because a dependency failed."""
    eta_seconds: float | None = None
    seconds_by_kind: dict[str, list[float]] = field(default_factory=dict)
    seconds_per_round: float | None = None
    """Mean wall seconds per training round of the finished training jobs."""

    def finished(self, job: Job, seconds: float) -> None:
        """Count a finished job's duration in the estimates."""
        self.seconds_by_kind.setdefault(job.kind, []).append(seconds)
        rounds = job_rounds(job)
        if rounds:
            self._round_times.append(seconds / rounds)
            self.seconds_per_round = sum(self._round_times) / len(self._round_times)

    _round_times: list[float] = field(default_factory=list, repr=False)

    @property
    def left(self) -> int:
        return self.total - self.done - self.running - self.failed - self.blocked

    def line(self) -> str:
        eta = "?" if self.eta_seconds is None else _duration(self.eta_seconds)
        extra = f", {self.failed} failed, {self.blocked} blocked" if self.failed or self.blocked else ""
        return (f"[{time.strftime('%H:%M:%S')}] {self.done}/{self.total} done ({self.skipped} before), "
                f"{self.running} running, {self.left} left{extra}; ETA {eta}")


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    return f"{seconds / 60:.1f} min" if seconds < 3600 else f"{seconds / 3600:.1f} h"


def load_marker(path: Path) -> dict | None:
    """The JSON of a done-marker file; None if there is none, or not a complete one (the job is not done)."""
    try:
        marker = json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    return marker if isinstance(marker, dict) else None


def read_marker(job: Job, out: str | Path) -> dict | None:
    """The done marker of ``job``, or None; raises :class:`ExperimentConflict` if it has another key."""
    path = job.marker(out)
    marker = load_marker(path)
    if marker is None:
        return None
    if marker.get("key") != job.key:
        raise ExperimentConflict(f"{path}: job {job.id} finished with other parameters; use another --out "
                                 f"or delete the experiment directory")
    return marker


def execute(job: Job, out: str, runner: Callable[[Job], dict] = run_job) -> dict:
    """Run one job (in a Ray worker) and write its done marker atomically; the marker."""
    start, cpu = time.time(), time.process_time()
    result = runner(job)
    marker = {"id": job.id, "kind": job.kind, "key": job.key, "seconds": time.time() - start,
              "cpu_seconds": time.process_time() - cpu,
              "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "pid": os.getpid(), "result": result}
    path = job.marker(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(marker, indent=2) + "\n")
    return marker


def done_jobs(jobs: Sequence[Job], out: str | Path) -> int:
    """How many of ``jobs`` have a complete done marker with their key in ``out``."""
    return sum(1 for j in jobs if (m := load_marker(j.marker(out))) is not None and m.get("key") == j.key)


def append_session(out: str | Path, session: dict) -> None:
    """Add one engine session to ``out/engine.jsonl`` (the file rewritten atomically: no line is ever cut)."""
    path = Path(out) / "engine.jsonl"
    text = path.read_text() if path.is_file() else ""
    if text and not text.endswith("\n"):
        text += "\n"
    atomic_write_text(path, text + json.dumps(session) + "\n")


def job_rounds(job: Job) -> int | None:
    """Training rounds of a ppo or gail job (None for the others)."""
    if "config" not in job.params:
        return None
    from ..config import TrainConfig

    return TrainConfig(**job.params["config"]).rounds


def estimate(progress: Progress, remaining: Sequence[Job], running_since: Sequence[tuple[Job, float]],
             slots: int) -> float | None:
    """Seconds left, spread over ``slots``: per job the mean duration of its kind's finished jobs, or for a
    training kind with none finished yet, the other training jobs' seconds per round x its rounds."""
    means = {k: sum(v) / len(v) for k, v in progress.seconds_by_kind.items() if v}
    if not means:
        return None
    fallback = max(means.values())
    per_round = progress.seconds_per_round

    def expected(job: Job) -> float:
        if job.kind in means:
            return means[job.kind]
        rounds = job_rounds(job)
        return per_round * rounds if rounds and per_round else fallback

    now = time.time()
    work = sum(expected(j) for j in remaining)
    work += sum(max(0.0, expected(j) - (now - t0)) for j, t0 in running_since)
    return work / max(1, slots)


def connect(address: str | None = None, num_cpus: int | None = None) -> bool:
    """Start or join Ray unless it is running in this process; whether this call started it."""
    import ray

    if ray.is_initialized():
        return False
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address:
        ray.init(address=address, log_to_driver=False)
        return True
    for attempt in range(1, LOCAL_START_ATTEMPTS + 1):
        try:
            ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
            return True
        except Exception as exc:  # Ray raises a bare Exception when its raylet misses its 30 s start window
            ray.shutdown()
            if attempt == LOCAL_START_ATTEMPTS:
                raise EngineStartError(f"the local Ray did not start in {attempt} attempts ({exc}); the machine "
                                       f"may be overloaded (load average {os.getloadavg()[0]:.1f} on "
                                       f"{os.cpu_count()} cores): rerun when it is less busy") from exc
    return True


LOCAL_START_ATTEMPTS = 3
"""Tries to start the local Ray: on a loaded machine its raylet can miss Ray's fixed 30 s window."""


class EngineStartError(RuntimeError):
    """Ray could not be started or joined."""


def run_jobs(jobs: Sequence[Job], out: str | Path, *, address: str | None = None, num_cpus: int | None = None,
             runner: Callable[[Job], dict] = run_job, retries: int = 0, report: Callable[[str], None] = print,
             interval: float = 10.0) -> Progress:
    """Run the jobs not yet done, dependencies first; returns the final counts.

    Args:
        jobs: the DAG (dependencies named by job id; they must be in ``jobs``).
        out: the experiment directory (done markers in ``out/jobs``).
        address: a Ray cluster to join (default: ``RAY_ADDRESS``, else a local Ray on ``num_cpus`` cores).
        num_cpus: cores of the local Ray (default: all).
        runner: the function a worker calls with each job (default :func:`~.jobs.run_job`).
        retries: Ray's retries of a job whose worker died (the retry resumes from the checkpoint).
        report: where the progress lines go.
        interval: seconds between progress lines while nothing finishes.

    Raises :class:`JobWriteError` when a job could not write a file (see the module docstring).
    """
    import ray

    out = str(out)
    ids = {j.id for j in jobs}
    if missing := sorted({d for j in jobs for d in j.deps} - ids):
        raise ValueError(f"jobs: dependencies {missing} are not jobs of the grid")
    progress = Progress(total=len(jobs))
    done: set[str] = set()
    for job in jobs:
        marker = read_marker(job, out)
        if marker is not None:
            done.add(job.id)
            progress.finished(job, float(marker["seconds"]))
    progress.done = progress.skipped = len(done)
    owned = connect(address, num_cpus)
    session = {"start": time.time(), "skipped": len(done), "total": len(jobs), "load": os.getloadavg()[0],
               "cpus": os.cpu_count()}
    task = ray.remote(num_cpus=1, max_retries=retries)(execute)
    pending: dict = {}  # ObjectRef -> (job, start time)
    failed: set[str] = set()
    waiting = [j for j in jobs if j.id not in done]
    last = 0.0
    completed = False
    try:
        slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
        while waiting or pending:
            for job in list(waiting):
                if any(d in failed for d in job.deps):
                    waiting.remove(job)
                    failed.add(job.id)
                    progress.blocked += 1
                elif len(pending) < slots and all(d in done for d in job.deps):
                    waiting.remove(job)
                    pending[task.remote(job, out, runner)] = (job, time.time())
            progress.running = len(pending)
            now = time.time()
            if now - last >= interval:
                progress.eta_seconds = estimate(progress, waiting, list(pending.values()), slots)
                report(progress.line())
                last = now
            if not pending:
                if waiting:
                    raise ValueError(f"jobs: circular dependencies among {[j.id for j in waiting]}")
                continue
            finished, _ = ray.wait(list(pending), num_returns=1, timeout=interval)
            for ref in finished:
                job, _ = pending.pop(ref)
                try:
                    marker = ray.get(ref)
                except Exception as exc:  # the job's own error, or its worker died
                    failed.add(job.id)
                    progress.failed += 1
                    cause = getattr(exc, "cause", None) or exc  # a RayTaskError holds the job's exception
                    if is_write_error(cause):  # a full disk: the other jobs would fail alike
                        raise JobWriteError(job.id, cause, progress) from exc
                    report(f"job {job.id} failed: {type(exc).__name__}: {str(exc).strip().splitlines()[-3:]}")
                else:
                    done.add(job.id)
                    progress.done += 1
                    progress.finished(job, float(marker["seconds"]))
                last = 0.0
        progress.running = 0
        progress.eta_seconds = 0.0
        report(progress.line())
        completed = True
    except (KeyboardInterrupt, JobWriteError):
        for ref in pending:  # cancelled mid-write, they leave complete files: they resume next session
            ray.cancel(ref, force=True)
        progress.running = 0
        raise
    finally:
        session.update(end=time.time(), done=progress.done, failed=progress.failed)
        try:
            Path(out).mkdir(parents=True, exist_ok=True)
            append_session(out, session)
        except OSError:
            if completed:  # else the error in flight is the one to report
                raise
        finally:
            if owned:
                ray.shutdown()
    return progress
