"""Fault injection: the reliability figures of issue 10, measured on the real nodes over real DDS.

Run by ``make bench`` (module ``faults`` of :mod:`run`) or, with items 4 (:mod:`faults_resume`)
and 7 (:mod:`faults_load`), by ``make faults`` (``benchmarks/run.py --only faults faults_resume
faults_load``). Each item of issue 10 is one function returning its
records (:data:`ITEMS`, in the order they run); add an item by adding a function there.
Records follow the harness's schema (README.md); ``params["item"]`` is the issue item and
``params["goal"]`` the value the system must reach. Figures are counts, not times:

* item 1, :func:`command_bursts`: commands and beacon sets answered, in order, out of a
  burst of 50 (then a ``stop``), and out of 1,000 commands/s for 10 s (2 s with ``--quick``),
  sent to the behaviours node with the command QoS.
* item 2, :func:`busy_domain`: with ``swarmgail sim`` running, ``swarmgail demo`` in its
  domain must refuse (exit 1) and the sim's clock must never step back.
* item 5, :func:`orphans_and_shm`: node processes still running after their starter
  (``swarmgail sim``, ``swarmgail train --launch-sim-nodes 1``) was SIGKILLed, and the
  FastDDS segments of SIGKILLed processes left in /dev/shm once an orchestrator started.

Every wait has a deadline (a figure then shows the shortfall); nothing is timed. The ROS
domain is ``ROS_DOMAIN_ID`` or 70.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

BURST = 50
RATE = 1000.0
"""Commands per second of the sustained load."""
DEADLINE = 60.0
"""Wall seconds any one wait may take."""


def _record(name: str, value: float, unit: str, *, item: int, goal: float, **params) -> dict:
    return {"benchmark": f"faults_{name}", "params": {"item": item, "goal": goal, **params}, "value": float(value),
            "unit": unit, "baseline": None, "baseline_value": None, "ratio": None}


def _env() -> dict:
    from swarmgail.ros_env import apply_ros_defaults

    env = apply_ros_defaults(dict(os.environ), domain_id=os.environ.get("ROS_DOMAIN_ID", "70"))
    os.environ.update(env)
    return env


def _wait(condition, timeout: float = DEADLINE, poll: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)
    return True


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


# ------------------------------------------------------------------ item 1


def command_bursts(*, quick: bool = False) -> list[dict]:
    """Item 1: every command and beacon set answered, in order, in a burst and under a sustained load."""
    import rclpy
    from std_msgs.msg import String

    from swarm_interface.qos import COMMAND_QOS
    from swarm_interface.spin import BackgroundNode

    env = _env()
    seconds = 2.0 if quick else 10.0
    node = subprocess.Popen([sys.executable, "-m", "swarm_behaviors.node", "--ros-args", "-p", "robots:=3"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe = BackgroundNode("faults_commands")
    answers: list[dict] = []
    try:
        probe.node.create_subscription(String, "/swarm/command_status",
                                       lambda m: answers.append(json.loads(m.data)), COMMAND_QOS)
        commands = probe.node.create_publisher(String, "/swarm/command", COMMAND_QOS)
        beacons = probe.node.create_publisher(String, "/swarm/beacons", COMMAND_QOS)
        if not _wait(lambda: commands.get_subscription_count() and beacons.get_subscription_count()
                     and probe.node.count_publishers("/swarm/command_status")):
            raise RuntimeError("the behaviours node did not come up")
        time.sleep(0.5)

        def answered(kind: str, ids: list[str]) -> tuple[int, bool]:
            want = set(ids)
            _wait(lambda: sum(a.get("id") in want for a in list(answers) if a["kind"] == kind) >= len(ids))
            got = [a["id"] for a in list(answers) if a["kind"] == kind and a.get("id") in want]
            return len(got), got == ids

        ids = [f"burst-{k}" for k in range(BURST)] + ["burst-stop"]
        for k, cid in enumerate(ids):
            behavior = "stop" if cid == "burst-stop" else ("random", "deploy")[k % 2]
            commands.publish(String(data=json.dumps({"behavior": behavior, "robots": "all", "id": cid})))
        n_commands, commands_in_order = answered("command", ids)
        set_ids = [f"set-{k}" for k in range(BURST)]
        for k, sid in enumerate(set_ids):
            zone = {"center": [0.0, 0.0], "radius": 0.1 + 0.01 * k, "behavior": "stop"}
            beacons.publish(String(data=json.dumps({"id": sid, "beacons": [zone]})))
        n_sets, sets_in_order = answered("beacons", set_ids)

        load_ids = [f"load-{k}" for k in range(int(RATE * seconds))]
        start = time.monotonic()
        for k, cid in enumerate(load_ids):
            while time.monotonic() < start + k / RATE:
                time.sleep(0.0002)
            commands.publish(String(data=json.dumps({"behavior": "stop", "robots": "all", "id": cid})))
        n_load, load_in_order = answered("command", load_ids)
    finally:
        probe.close()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
        if rclpy.ok():
            rclpy.try_shutdown()
    return [
        _record("burst_commands_answered", n_commands, f"of {len(ids)} answered", item=1, goal=len(ids),
                in_order=commands_in_order, burst=BURST),
        _record("burst_beacon_sets_answered", n_sets, f"of {len(set_ids)} answered", item=1, goal=len(set_ids),
                in_order=sets_in_order, burst=BURST),
        _record("sustained_commands_answered", n_load, f"of {len(load_ids)} answered", item=1, goal=len(load_ids),
                in_order=load_in_order, rate_hz=RATE, seconds=seconds),
    ]


# ------------------------------------------------------------------ item 2


def busy_domain(*, quick: bool = False) -> list[dict]:
    """Item 2: `swarmgail demo` beside a running `swarmgail sim` refuses and leaves the sim's clock alone."""
    import tempfile

    env = _env()
    sim = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "3",
                            "--rate-factor", "2", "--status-period", "0.5"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        if not _wait(lambda: "RTF" in (sim.stdout.readline() or "RTF"), DEADLINE):
            raise RuntimeError("swarmgail sim did not start")
        with tempfile.TemporaryDirectory() as tmp:
            demo = subprocess.run([sys.executable, "-m", "swarmgail.cli", "demo", "--mission", "foraging", "--out",
                                   str(Path(tmp) / "hijack")], env=env, capture_output=True, text=True, timeout=300)
            bag_written = (Path(tmp) / "hijack").exists()
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=30)
        stderr = sim.stderr.read()
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    return [
        _record("demo_in_busy_domain_refused", demo.returncode == 1 and not bag_written, "1 = refused", item=2,
                goal=1, exit_code=demo.returncode),
        _record("sim_clock_jumps_caused_by_demo", stderr.count("went back"), "jumps", item=2, goal=0),
    ]


# ------------------------------------------------------------------ item 5


def orphans_and_shm(*, quick: bool = False) -> list[dict]:
    """Item 5: no node outlives its SIGKILLed starter; dead processes' segments are gone once an orchestrator starts."""
    import tempfile

    from swarm_interface.processes import MIN_AGE, SHM_DIR, stale_segments

    env = _env()
    before = {p.name for p in stale_segments(min_age=0.0)}

    def kill_starter(cmd: list[str], is_node, expected: int) -> tuple[int, int]:
        """(nodes it had started, nodes still running a deadline after the starter was SIGKILLed)."""
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        nodes: list[int] = []
        try:
            def started() -> bool:
                nodes[:] = [c for c in _children(proc.pid) if is_node(c)]
                return len(nodes) >= expected or proc.poll() is not None
            _wait(started, 120)
            time.sleep(3.0)  # let the nodes' participants come up (and map their shared memory)
            proc.kill()
            proc.wait()
            _wait(lambda: not any(_alive(p) for p in nodes), 30)
            left = [p for p in nodes if _alive(p)]
        finally:
            for p in nodes:
                if _alive(p):
                    os.kill(p, signal.SIGKILL)
        return len(nodes), len(left)

    def cmdline(pid: int) -> str:
        try:
            return Path(f"/proc/{pid}/cmdline").read_text()
        except OSError:
            return ""

    sim_nodes, sim_left = kill_starter([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "3"],
                                       lambda pid: "swarm_" in cmdline(pid) or "feature_aggregator" in cmdline(pid), 3)
    with tempfile.TemporaryDirectory() as tmp:
        train_nodes, train_left = kill_starter(
            [sys.executable, "-m", "swarmgail.cli", "train", "ppo", "--mission", "aggregation", "--envs", "2",
             "--timesteps", "1000000", "--no-progress", "--out", str(Path(tmp) / "run"), "--sim", "ros",
             "--launch-sim-nodes", "1"], lambda pid: "lockstep_node" in cmdline(pid), 1)
    leaked = {p.name for p in stale_segments(min_age=0.0)} - before
    time.sleep(MIN_AGE)  # younger lock files are left alone: their participant may be starting up
    subprocess.run([sys.executable, "-m", "swarmgail.cli", "sim", "--no-ui", "--robots", "1", "--duration", "2"],
                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    remaining = {n for n in leaked if (SHM_DIR / n).exists()}
    return [
        _record("nodes_left_after_sim_sigkill", sim_left, f"of {sim_nodes} nodes", item=5, goal=0),
        _record("nodes_left_after_trainer_sigkill", train_left, f"of {train_nodes} nodes", item=5, goal=0),
        _record("shm_segments_left_by_sigkills", len(leaked), "segments before reclaim", item=5, goal=len(leaked)),
        _record("shm_segments_left_after_orchestrator_start", len(remaining), f"of {len(leaked)} segments", item=5,
                goal=0),
    ]


ITEMS = (command_bursts, busy_domain, orphans_and_shm)
"""One function per item of issue 10, each ``f(*, quick) -> list[record]``."""


def run(*, quick: bool = False) -> list[dict]:
    records = []
    for item in ITEMS:
        print(f"   {item.__name__} ...", flush=True)
        records += item(quick=quick)
    return records
