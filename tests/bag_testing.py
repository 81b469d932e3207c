"""Helpers of the recorder's process tests: child processes, their logs, and FastDDS shared memory left by SIGKILL.

A FastDDS participant maps segments ``/dev/shm/fastdds_*`` (with ``*_el`` lock files
and ``sem.fastdds_*_mutex`` semaphores). A process killed with SIGKILL cannot remove
them; :class:`ShmGuard` notes which segments a child maps while it is alive and,
after it died, removes those that no live process maps any more, so other test runs
and other engineers' processes on the machine keep theirs.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

SHM = Path("/dev/shm")
PUBLISHER = Path(__file__).with_name("bag_publisher.py")


def fastdds_segments(pid: int) -> set[Path]:
    """FastDDS shared-memory files the live process ``pid`` has mapped."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return set()
    out = set()
    for line in maps.splitlines():
        parts = line.split(maxsplit=5)
        if len(parts) == 6 and parts[5].startswith(str(SHM / "fastdds_")):
            out.add(Path(parts[5].split(" (deleted)")[0]))
        if len(parts) == 6 and parts[5].startswith(str(SHM / "sem.fastdds_")):
            out.add(Path(parts[5]))
    return out


def mapped_by_anyone() -> set[Path]:
    """Every /dev/shm file some live process maps."""
    out = set()
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                for line in (proc / "maps").read_text().splitlines():
                    parts = line.split(maxsplit=5)
                    if len(parts) == 6 and parts[5].startswith(str(SHM)):
                        out.add(Path(parts[5]))
            except OSError:
                continue
    return out


class ShmGuard:
    """Collects a child's FastDDS segments while it runs; :meth:`cleanup` removes the orphaned ones."""

    def __init__(self) -> None:
        self.segments: set[Path] = set()

    def note(self, pid: int) -> None:
        self.segments |= fastdds_segments(pid)

    def cleanup(self) -> list[Path]:
        """Remove noted segments (and their lock files/semaphores) no live process maps; returns them."""
        live = mapped_by_anyone()
        removed = []
        for seg in sorted(self.segments):
            if seg in live:
                continue
            related = [seg, seg.with_name(seg.name + "_el")]
            if not seg.name.startswith("sem."):
                related.append(seg.with_name(f"sem.{seg.name}_mutex"))
            for path in related:
                try:
                    path.unlink()
                    removed.append(path)
                except FileNotFoundError:
                    pass
        return removed


def python(args: list[str], *, log_dir: Path, name: str, env: dict | None = None) -> subprocess.Popen:
    """Start ``python args...`` with stdout/stderr in ``log_dir/name.{out,err}``."""
    out = open(log_dir / f"{name}.out", "w")
    err = open(log_dir / f"{name}.err", "w")
    return subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, env={**os.environ, **(env or {})})


def swarmgail(args: list[str], *, log_dir: Path, name: str) -> subprocess.Popen:
    return python(["-m", "swarmgail.cli", *args], log_dir=log_dir, name=name)


def publisher(*, log: Path, log_dir: Path, robots: int = 2, rate: float = 20.0, rounds: int | None = None,
              session: str | None = None) -> subprocess.Popen:
    args = [str(PUBLISHER), "--robots", str(robots), "--rate", str(rate), "--log", str(log)]
    if rounds is not None:
        args += ["--rounds", str(rounds)]
    if session is not None:
        args += ["--session", session]
    return python(args, log_dir=log_dir, name="publisher")


def read_log(path: Path) -> tuple[list[dict], bool]:
    """(rounds published, with their wall time ns; whether the publisher finished)."""
    rounds, done = [], False
    if path.exists():
        for line in path.read_text().splitlines():
            if not line.strip():
                continue
            entry = json.loads(line)
            if entry.get("done"):
                done = True
            else:
                rounds.append(entry)
    return rounds, done


def wait_for(predicate, *, timeout: float, step: float = 0.1, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(step)


def stop(proc: subprocess.Popen, sig: int, timeout: float = 20.0) -> int:
    """Send ``sig`` and wait for the process; kill it if it does not exit in time."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise
