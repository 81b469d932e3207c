"""Real-time factor and CPU share of the simulator NODE publishing every robot topic at 10 Hz.

The node (``python -m swarm_sim_node.node``) runs as its own process with N = 3, 30
and 100 robots in the ``crowd`` arena (one spawn zone covering the whole 4 m x 4 m
arena, so 100 robots fit), physics_dt 0.1 s and publish_rate 10 Hz of simulated time:
every physics step it publishes /clock and, per robot, odom, a 360-beam scan, bumper,
ground_color and the Vicon pose (5 N + 1 messages per simulated 0.1 s). The robots get
no commands (so nothing else loads the machine); the scan cost does not depend on it.

Two modes:

* ``rate_factor 0`` (as fast as possible): the achieved real-time factor
  (simulated seconds per wall second, read from the node's own /clock, the only topic
  this process subscribes) and the node's CPU share (user + system time from
  ``/proc/<pid>/stat`` over the same window, in cores). RTF >= 1 at a CPU share
  <= 1 means the node keeps real time on one core; 1 / RTF is the core fraction real
  time needs. Messages/s = (5 N + 1) x 10 x RTF, the node's own throughput.
* ``rate_factor 1`` (real time) with 100 robots: the RTF (should be 1) and the CPU share
  real time actually costs.

Each case: start the node in a private ROS domain, wait for its clock, warm up, then
time ``repeats`` windows of ``seconds`` and keep the window with the best RTF (noise on
a shared machine only slows a run down).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

from swarm_interface.workspace import ARENA_DIR

ROBOTS = (3, 30, 100)
PUBLISH_RATE = 10.0
PHYSICS_DT = 0.1
SCAN_BEAMS = 360
ARENA = "crowd"
TOPICS_PER_ROBOT = 5
"""odom, scan, bumper, ground_color, pose."""
START_TIMEOUT = 60.0


@dataclass(frozen=True)
class Protocol:
    repeats: int
    seconds: float
    warmup: float

    @property
    def statistic(self) -> str:
        return f"best of {self.repeats} windows of {self.seconds:g} s after {self.warmup:g} s warm-up"


FULL = Protocol(repeats=3, seconds=4.0, warmup=2.0)
QUICK = Protocol(repeats=1, seconds=1.5, warmup=1.0)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of process ``pid`` from /proc/<pid>/stat."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class ClockWatch:
    """Latest /clock (s) of the node under test in ``sim_time``, received by a background node."""

    def __init__(self):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        from swarm_interface.spin import BackgroundNode

        self.sim_time: float | None = None
        self._node = BackgroundNode("sim_node_bench")
        self._node.node.create_subscription(Clock, "/clock", self._on_clock,
                                            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    def _on_clock(self, msg) -> None:
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9

    def close(self) -> None:
        self._node.close()


def measure(robots: int, rate_factor: float, protocol: Protocol) -> dict:
    """Start the node, time it; ``{"rtf": .., "cpu": ..}`` of the best window."""
    cmd = [sys.executable, "-m", "swarm_sim_node.node", "--ros-args",
           "-p", f"robots:={robots}", "-p", f"arena_file:={ARENA_DIR / f'{ARENA}.json'}",
           "-p", f"rate_factor:={float(rate_factor)}", "-p", f"publish_rate:={PUBLISH_RATE}",
           "-p", f"physics_dt:={PHYSICS_DT}", "-p", f"scan_beams:={SCAN_BEAMS}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    watch = ClockWatch()
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while watch.sim_time is None:
            if proc.poll() is not None:
                raise RuntimeError(f"sim node exited ({proc.returncode}): {proc.stderr.read()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"no /clock from the sim node within {START_TIMEOUT:g} s")
            time.sleep(0.05)
        time.sleep(protocol.warmup)
        best = None
        for _ in range(protocol.repeats):
            w0, s0, c0 = time.monotonic(), watch.sim_time, cpu_seconds(proc.pid)
            time.sleep(protocol.seconds)
            w1, s1, c1 = time.monotonic(), watch.sim_time, cpu_seconds(proc.pid)
            window = {"rtf": (s1 - s0) / (w1 - w0), "cpu": (c1 - c0) / (w1 - w0)}
            if best is None or window["rtf"] > best["rtf"]:
                best = window
        return best
    finally:
        watch.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def records_of(robots: int, rate_factor: float, result: dict, protocol: Protocol) -> list[dict]:
    mode = "unbounded" if rate_factor == 0 else rate_factor
    params = {"robots": robots, "rate_factor": mode, "publish_rate_hz": PUBLISH_RATE, "physics_dt": PHYSICS_DT,
              "scan_beams": SCAN_BEAMS, "arena": ARENA, "timing": protocol.statistic}
    rtf, cpu = result["rtf"], result["cpu"]
    out = [
        {"benchmark": "sim_node_real_time_factor", "params": params, "value": rtf, "unit": "sim s / wall s",
         "baseline": "real time", "baseline_value": 1.0, "ratio": rtf},
        {"benchmark": "sim_node_cpu_share", "params": params, "value": cpu, "unit": "cores",
         "baseline": "one core", "baseline_value": 1.0, "ratio": cpu},
        {"benchmark": "sim_node_messages", "params": params,
         "value": (TOPICS_PER_ROBOT * robots + 1) * PUBLISH_RATE * rtf, "unit": "msg/s",
         "baseline": None, "baseline_value": None, "ratio": None},
    ]
    if rate_factor == 0:
        out.append({"benchmark": "sim_node_real_time_core_fraction", "params": params, "value": cpu / rtf,
                    "unit": "cores at RTF 1", "baseline": "one core", "baseline_value": 1.0, "ratio": cpu / rtf})
    return out


def run(*, quick: bool = False) -> list[dict]:
    protocol = QUICK if quick else FULL
    os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 80)  # private: no other system's /clock
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    records = []
    for robots in ROBOTS:
        records += records_of(robots, 0.0, measure(robots, 0.0, protocol), protocol)
    records += records_of(ROBOTS[-1], 1.0, measure(ROBOTS[-1], 1.0, protocol), protocol)
    return records
