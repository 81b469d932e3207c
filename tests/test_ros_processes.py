"""No orphaned or leaked processes: children die with their starter; dead DDS processes' shared memory is reclaimed."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarm_interface.processes import MIN_AGE, SEGMENT_LOCK, SHM_DIR, reclaim_stale_segments

pytestmark = pytest.mark.ros

PARTICIPANT = ("import rclpy, time; rclpy.init(); n = rclpy.create_node('shm_owner'); print('up', flush=True); "
               "time.sleep(600)")


def segment_locks(pid: int) -> set[str]:
    """Names of the FastDDS segment lock files the live process ``pid`` holds open."""
    out = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = Path(os.readlink(fd))
        except OSError:
            continue
        if target.parent == SHM_DIR and SEGMENT_LOCK.match(target.name):
            out.add(target.name)
    return out


def age(path: Path) -> float:
    """Seconds since ``path`` was last modified (infinite once it is gone)."""
    try:
        return time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return float("inf")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by its parent) counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except OSError:
        return False


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out after {timeout:g} s waiting for {what}"
        time.sleep(0.1)


def start_participant() -> tuple[subprocess.Popen, set[str]]:
    """A child with one DDS participant; returns it with the segment lock files it holds."""
    proc = subprocess.Popen([sys.executable, "-c", PARTICIPANT], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "up"
    wait_for(lambda: segment_locks(proc.pid), 30, "the participant's shared-memory segment")
    return proc, segment_locks(proc.pid)


def test_the_segments_of_a_sigkilled_participant_are_reclaimed_and_a_live_ones_kept():
    if not SHM_DIR.is_dir():
        pytest.skip("no /dev/shm")
    dead, dead_locks = start_participant()
    live, live_locks = start_participant()
    try:
        dead.kill()
        dead.wait()
        wait_for(lambda: all(age(SHM_DIR / n) > MIN_AGE for n in dead_locks), 30,
                 "the dead segments to be older than a starting one")
        reclaim_stale_segments()  # another orchestrator on the machine may have reclaimed them first
        assert not any((SHM_DIR / n).exists() or (SHM_DIR / n[:-3]).exists() for n in dead_locks)
        assert live_locks and all((SHM_DIR / n).exists() and (SHM_DIR / n[:-3]).exists() for n in live_locks)
    finally:
        live.kill()
        live.wait()
        dead.kill() if dead.poll() is None else None
    reclaim_stale_segments()


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")
    except OSError:
        return ""


@pytest.mark.slow
def test_sigkilled_trainer_leaves_no_lockstep_node_behind(tmp_path):
    train = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "train", "ppo", "--mission", "aggregation",
                              "--envs", "2", "--timesteps", str(100 * 2 * 3 * 51), "--no-progress",
                              "--out", str(tmp_path / "run"), "--sim", "ros", "--launch-sim-nodes", "1"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        node: list[int] = []

        def lockstep_started() -> bool:
            assert train.poll() is None, train.stderr.read().decode()[-2000:]
            node[:] = [c for c in children(train.pid) if "swarm_sim_node.lockstep_node" in cmdline(c)]
            return bool(node)
        wait_for(lockstep_started, 120, "the trainer to start its lock-step node")
        train.kill()
        train.wait()
        wait_for(lambda: not alive(node[0]), 30, f"the lock-step node (pid {node[0]}) to exit after its trainer died")
    finally:
        if train.poll() is None:
            train.kill()
            train.wait()
        for pid in node:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
