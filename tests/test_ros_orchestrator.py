"""``swarmgail sim``: starts the three nodes, prints status, stops cleanly, and fails loudly when a node dies."""
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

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
    assert re.search(r"^swarmgail sim: mission .*; open http://127\.0\.0\.1:\d+/\?token=[\w-]+$",
                     done.stdout.splitlines()[0]), done.stdout
    assert STATUS.search(done.stdout), done.stdout
    assert done.stdout.rstrip().endswith("stopped cleanly")
    assert all(gone(int(pid)) for pid in started.values())


@pytest.mark.ros
def test_a_node_that_dies_makes_sim_exit_non_zero_naming_it(tmp_path):
    proc = subprocess.Popen(sim_command("--log-dir", str(tmp_path), "--no-ui"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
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


@pytest.mark.ros
def test_demo_refuses_a_running_sim_which_says_paused_and_keeps_its_logs(tmp_path):
    """`swarmgail demo` in a busy domain exits 1 without touching the sim; the sim's status says PAUSED
    while paused, and its node-log folder outlives a clean stop."""
    from ros_system import Probe
    from std_srvs.srv import Trigger

    sim = subprocess.Popen(sim_command("--no-ui"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(line) for line in sim.stdout], daemon=True)
    reader.start()
    seen: list[str] = []

    def read_until(pattern, timeout: float = 60) -> re.Match:
        deadline = time.monotonic() + timeout
        while True:
            seen.append(lines.get(timeout=max(deadline - time.monotonic(), 0.1)))
            found = re.search(pattern, seen[-1])
            if found:
                return found
    probe = None
    try:
        log_dir = read_until(r"node logs and parameters in (\S+)").group(1)
        read_until(STATUS)
        demo = subprocess.run([sys.executable, "-m", "swarmgail.cli", "demo", "--mission", "foraging", "--out",
                               str(tmp_path / "hijack")], capture_output=True, text=True, timeout=120)
        assert demo.returncode == 1, demo.stdout + demo.stderr
        assert re.search(r"error: ROS_DOMAIN_ID=\d+ is busy: .*(swarmgail pid \d+|/clock|/swarm_sim/pause)",
                         demo.stderr), demo.stderr
        assert not (tmp_path / "hijack").exists()
        probe = Probe("pause_probe")
        assert probe.call("/swarm_sim/pause", Trigger).success
        read_until(r"\| PAUSED \(clock still for \d+ s")
        assert probe.call("/swarm_sim/resume", Trigger).success
        read_until(r"RTF\s+[\d.]+ \| reward")
        assert sim.poll() is None
        sim.send_signal(signal.SIGINT)
        assert sim.wait(timeout=30) == 0
        stderr = sim.stderr.read()
        assert "warning" not in stderr and "went back" not in stderr, stderr  # the demo never touched it
    finally:
        if probe is not None:
            probe.close()
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    reader.join(timeout=10)
    rest = "".join(seen) + "".join(lines.get() for _ in range(lines.qsize()))
    assert f"node logs kept in {log_dir}" in rest, rest
    assert (Path(log_dir) / "swarm_sim.log").exists() and (Path(log_dir) / "params.yaml").exists()
