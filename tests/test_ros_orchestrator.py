"""``swarmgail sim``: starts the three nodes, prints status, stops cleanly, and fails loudly when a node dies."""
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

STATUS = re.compile(r"sim\s+[\d.]+ s \| RTF\s+[\d.]+ \| reward\s+-?[\d.]+")
STARTED = re.compile(r"started (\w+) \(pid (\d+)\)")


def sim_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "swarmgail.cli", "sim", "--robots", "3", "--rate-factor", "3",
            "--status-period", "0.5", *args]


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_bad_arguments_exit_2_naming_the_argument():
    done = subprocess.run(sim_command("--mission", "juggling"), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--mission must be one of" in done.stderr


@pytest.mark.ros
def test_sim_starts_prints_status_and_stops_cleanly_after_the_duration():
    done = subprocess.run(sim_command("--duration", "8"), capture_output=True, text=True, timeout=90)
    assert done.returncode == 0, done.stdout + done.stderr
    started = dict(STARTED.findall(done.stdout))
    assert set(started) == {"swarm_sim", "swarm_behaviors", "feature_aggregator", "swarm_ui"}
    assert re.search(r"^swarmgail sim: mission .*; open http://127\.0\.0\.1:\d+/$", done.stdout.splitlines()[0]), done.stdout
    assert STATUS.search(done.stdout), done.stdout
    assert done.stdout.rstrip().endswith("stopped cleanly")
    assert all(gone(int(pid)) for pid in started.values())


@pytest.mark.ros
def test_a_node_that_dies_makes_sim_exit_non_zero_naming_it(tmp_path):
    proc = subprocess.Popen(sim_command("--log-dir", str(tmp_path), "--no-ui"), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout], daemon=True).start()
    started: dict[str, int] = {}
    deadline = time.monotonic() + 60
    try:
        while True:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.1))
            started.update({name: int(pid) for name, pid in STARTED.findall(line)})
            if STATUS.search(line):
                break
        os.kill(started["swarm_behaviors"], signal.SIGKILL)
        code = proc.wait(timeout=30)
        stderr = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 1
    assert "node swarm_behaviors" in stderr and "exited unexpectedly (killed by SIGKILL)" in stderr, stderr
    assert all(gone(pid) for pid in started.values())
    assert (tmp_path / "swarm_behaviors.log").exists() and (tmp_path / "params.yaml").exists()


@pytest.mark.ros
def test_a_second_sim_in_the_same_domain_gives_way_and_the_first_keeps_running():
    """The newcomer stops its nodes and exits 1 naming the other run; the first is untouched."""
    first = subprocess.Popen(sim_command("--no-ui"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in first.stdout], daemon=True).start()
    deadline = time.monotonic() + 60
    try:
        while not STATUS.search(lines.get(timeout=max(deadline - time.monotonic(), 0.1))):
            pass
        second = subprocess.run(sim_command("--duration", "20", "--no-ui"), capture_output=True, text=True, timeout=90)
        assert second.returncode == 1, (second.stdout, first.poll() is not None and first.stderr.read())
        # told apart by the first run's session, or by its clock being ahead of any this run could have
        assert re.search(r"error: (another swarmgail sim \(pid \d+ on .+\)|/clock went back from [\d.]+ s to [\d.]+ s: "
                         r"another simulator) is already running in ROS_DOMAIN_ID=", second.stderr), second.stderr
        assert "did not stop cleanly" not in second.stderr, second.stderr
        started = dict(STARTED.findall(second.stdout))
        assert set(started) == {"swarm_sim", "swarm_behaviors", "feature_aggregator"}  # --no-ui
        assert all(gone(int(pid)) for pid in started.values())
        assert first.poll() is None
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=30) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
