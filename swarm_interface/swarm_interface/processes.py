"""Node processes that never outlive their starter, and the shared memory dead DDS processes leave.

:func:`die_with_parent` is the ``preexec_fn`` of every child the orchestrator
(``swarmgail sim``, ``demo``) or the trainer (``--launch-sim-nodes``) starts: the kernel
sends the child SIGTERM when its parent dies, however it dies (SIGKILL included), and
the node then stops cleanly (:func:`swarm_interface.spin.run_node`).

FastDDS's shared-memory transport keeps, per participant, a segment
``/dev/shm/fastdds_<16 hex>`` with a lock file ``fastdds_<16 hex>_el`` that the owner
holds locked (``flock``) as long as it lives (FastDDS 2.x named them ``fastrtps_*``).
A process killed with SIGKILL cannot remove them (549 KB each).
:func:`reclaim_stale_segments` removes the segments whose lock file nobody holds, the
test FastDDS's own ``fastdds shm clean`` uses, and only those older than :data:`MIN_AGE`
(a participant being created takes its lock within microseconds of creating the file). Port segments
(``fastdds_port<N>``) are shared by every participant of a domain and left alone.
"""
from __future__ import annotations

import ctypes
import fcntl
import os
import re
import signal
import time
from pathlib import Path

PR_SET_PDEATHSIG = 1
SHM_DIR = Path("/dev/shm")
SEGMENT_LOCK = re.compile(r"^(fastdds|fastrtps)_[0-9a-f]{16}_el$")
MIN_AGE = 1.0
"""Seconds a lock file must exist before its segment may be reclaimed."""


def die_with_parent() -> None:
    """In a child, before exec: receive SIGTERM when the parent exits (Linux; elsewhere a no-op)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def lock_is_held(path: Path) -> bool:
    """Whether some live process holds ``path`` locked (flock); False if it can be locked now."""
    try:
        with open(path, "rb") as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(f, fcntl.LOCK_UN)
        return False
    except BlockingIOError:
        return True
    except OSError:  # vanished, or not ours to open: not provably stale
        return True


def stale_segments(shm_dir: Path = SHM_DIR, *, min_age: float = MIN_AGE) -> list[Path]:
    """Lock files of FastDDS segments whose owner is dead (lock free, older than ``min_age`` s)."""
    now = time.time()
    out = []
    try:
        names = sorted(os.listdir(shm_dir))
    except OSError:
        return out
    for name in names:
        if not SEGMENT_LOCK.match(name):
            continue
        lock = shm_dir / name
        try:
            if now - lock.stat().st_mtime < min_age:
                continue
        except OSError:
            continue
        if not lock_is_held(lock):
            out.append(lock)
    return out


def reclaim_stale_segments(shm_dir: Path = SHM_DIR, *, min_age: float = MIN_AGE) -> list[Path]:
    """Remove the segments (and lock files) of dead FastDDS participants; returns the files removed."""
    removed = []
    for lock in stale_segments(shm_dir, min_age=min_age):
        for path in (lock.with_name(lock.name[:-len("_el")]), lock):
            try:
                path.unlink()
                removed.append(path)
            except OSError:
                pass
    return removed
