"""The controller: compute time of one control step, age of the input it acts on, CPU share of 10 nodes.

* ``controller_step_time``: one control step of one robot as the node runs it, in this
  process: the inputs of one 10 Hz period (odometry, a 360-beam scan through the
  protection layer's obstacle test, the poses of a 10-robot swarm), the observation (lidar
  from poses by the simulator's lidar, virtual ground sensor), the exported 64-64 policy,
  the protection layer, and the publication of the Twist through rclpy (no subscriber).
  Median over many steps; the goal is under 1 ms (the baseline).
* ``controller_input_age``: against the simulator node (10 robots, real time, sensors at
  10 Hz) with one controller node per robot at 10 Hz on simulated time, the age of the
  newest input each step acts on (step time minus the newest header stamp; the nodes
  report it on ``~/status`` once a second): median and 95th percentile over every report.
  Sensors arrive every 0.1 s, so 0 to 0.1 s is what the rates allow.
* ``controller_cpu_share``: the CPU time (user + system, /proc) of those 10 controller
  processes over the same window, in cores; the baseline is the simulator node
  publishing every topic of the 10 robots in the same window.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from sim_node import cpu_seconds

from swarm_interface.workspace import ARENA_DIR

ROBOTS = 10
RATE = 10.0
BEAMS = 360
START_TIMEOUT = 90.0
SETTLE = 2.0
"""Seconds between the last controller driving and the window (discovery, first status messages)."""


def trained_size_policy(path: Path) -> None:
    """A policy of the trained size (10-64-64-2, tanh) with random weights: the compute is the same."""
    from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, OBS_LABELS
    from turtlebot_controller.policy_runtime import save_policy

    rng = np.random.default_rng(0)
    weights = [rng.normal(size=(64, 10)) * 0.3, rng.normal(size=(64, 64)) * 0.3, rng.normal(size=(2, 64)) * 0.3]
    save_policy(path, weights=weights, biases=[np.zeros(64), np.zeros(64), np.array([0.5, 0.0])], activation="tanh",
                obs_labels=OBS_LABELS, action_low=ACTION_LOW, action_high=ACTION_HIGH)


def step_time(policy_path: Path, steps: int) -> float:
    """Median seconds of one control step (see the module docstring)."""
    from geometry_msgs.msg import Twist

    from swarm_interface.spin import BackgroundNode
    from swarm_robot.arena import load_arena
    from swarm_robot.protection import HardwareProtection
    from swarm_sim_node.scan import cast_scan
    from turtlebot_controller.core import ControllerCore
    from turtlebot_controller.policy_runtime import load_policy

    arena = load_arena(ARENA_DIR / "foraging.json")
    core = ControllerCore(policy=load_policy(policy_path), robots=range(ROBOTS), robot=0, arena=arena,
                          protection=HardwareProtection())
    rng = np.random.default_rng(1)
    pos = rng.uniform(-1.8, 1.8, (steps, ROBOTS, 2))
    theta = rng.uniform(-np.pi, np.pi, (steps, ROBOTS))
    scans = [cast_scan(pos[k:k + 1], theta[k:k + 1], range_max=3.0)[0, 0].tolist() for k in range(steps)]
    host = BackgroundNode("controller_step_bench")
    pub = host.node.create_publisher(Twist, "/bench/cmd_vel", 10)
    times = np.empty(steps)
    try:
        for k in range(steps):
            now = k * 100_000_000
            t0 = time.perf_counter()
            core.on_odom(0.2, now)
            core.on_scan(scans[k], 0.0, 2 * np.pi / BEAMS, 0.0, 3.0, now)
            for r in range(ROBOTS):
                core.on_pose(r, pos[k, r, 0], pos[k, r, 1], theta[k, r], now)
            d = core.step(now)
            msg = Twist()
            msg.linear.x, msg.angular.z = float(d.cmd[0]), float(d.cmd[1])
            pub.publish(msg)
            times[k] = time.perf_counter() - t0
    finally:
        host.close()
    return float(np.median(times[steps // 10:]))


def swarm_run(policy_path: Path, seconds: float, node_params: dict | None = None, *, env: dict | None = None,
              during=None) -> dict:
    """Simulator + one controller per robot: input ages and CPU shares over ``seconds`` of wall time.

    ``node_params`` are added to every controller's parameters (a configuration of :data:`CONFIGS`),
    ``env`` to the processes' environment; ``during(controller_pids)`` (e.g. a profiler) runs in the window
    instead of a sleep of ``seconds``."""
    from std_msgs.msg import String

    from swarm_interface.spin import BackgroundNode
    from swarmgail.node_params import write_params_file
    from swarmgail.orchestrator import NodeSpec, Supervisor
    from turtlebot_controller.status import status_topic

    log = Path(tempfile.mkdtemp(prefix="controller-bench-"))
    params = {"swarm_sim": {"robots": ROBOTS, "arena_file": str(ARENA_DIR / "crowd.json"), "rate_factor": 1.0}}
    specs = [NodeSpec("swarm_sim", "swarm_sim_node.node")]
    for i in range(ROBOTS):
        params[f"/robot_{i}/turtlebot_controller"] = {
            "robot": i, "robots": list(range(ROBOTS)), "policy": str(policy_path), "control_rate": RATE,
            "bumper_source": "bumper", "use_sim_time": True, "scan_yaw": 0.0, "pose_freeze_timeout": 0.0,
            **(node_params or {})}
        specs.append(NodeSpec(f"controller_{i}", "turtlebot_controller.node", ("-r", f"__ns:=/robot_{i}")))
    supervisor = Supervisor(specs, params_file=write_params_file(params, log / "params.yaml"), log_dir=log,
                            env={**os.environ, **(env or {})})
    reports: list[dict] = []
    host = BackgroundNode("controller_swarm_bench")
    for i in range(ROBOTS):
        host.node.create_subscription(String, status_topic(f"/robot_{i}"), lambda m: reports.append(json.loads(m.data)),
                                      100)
    supervisor.start()
    sim, ctls = supervisor.processes[0], supervisor.processes[1:]
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while len({r["robot"] for r in reports if r["driving"]}) < ROBOTS:
            if supervisor.exited() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the controllers did not all drive (logs in {log})")
            time.sleep(0.1)
        time.sleep(SETTLE)
        first = len(reports)
        w0, c0, s0 = time.monotonic(), [cpu_seconds(p.pid) for p in ctls], cpu_seconds(sim.pid)
        if during is None:
            time.sleep(seconds)
        else:
            during([p.pid for p in ctls])
        w1, c1, s1 = time.monotonic(), [cpu_seconds(p.pid) for p in ctls], cpu_seconds(sim.pid)
        window = [r for r in reports[first:] if r["driving"] and r.get("newest_age") is not None]
        if supervisor.exited() is not None:
            raise RuntimeError(f"a node exited during the window (logs in {log})")
    finally:
        host.close()
        supervisor.stop()
    ages = np.array([r["newest_age"] for r in window])
    wall = w1 - w0
    return {"age_median": float(np.median(ages)), "age_p95": float(np.percentile(ages, 95)), "samples": len(ages),
            "cpu": (sum(c1) - sum(c0)) / wall, "sim_cpu": (s1 - s0) / wall,
            "per_robot": [(b - a) / wall for a, b in zip(c0, c1)], "load_average": os.getloadavg()[0]}


def run(*, quick: bool = False) -> list[dict]:
    os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 80)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    policy = Path(tempfile.mkdtemp(prefix="controller-policy-")) / "policy"
    trained_size_policy(policy)
    steps, seconds = (300, 5.0) if quick else (3000, 20.0)
    step = step_time(policy, steps)
    swarm = swarm_run(policy, seconds)
    base = {"robots_in_swarm": ROBOTS, "lidar": "poses", "protection": True, "scan_beams": BEAMS}
    timing = {"timing": f"median of {steps} steps"}
    window = {"control_rate_hz": RATE, "controllers": ROBOTS, "sim_rate_factor": 1.0,
              "timing": f"{seconds:g} s window, {swarm['samples']} reports"}
    return [
        {"benchmark": "controller_step_time", "params": {**base, **timing}, "value": step * 1e3, "unit": "ms",
         "baseline": "goal", "baseline_value": 1.0, "ratio": step * 1e3},
        {"benchmark": "controller_input_age_median", "params": window, "value": swarm["age_median"] * 1e3,
         "unit": "ms", "baseline": "sensor period", "baseline_value": 100.0, "ratio": swarm["age_median"] * 10},
        {"benchmark": "controller_input_age_p95", "params": window, "value": swarm["age_p95"] * 1e3,
         "unit": "ms", "baseline": "sensor period", "baseline_value": 100.0, "ratio": swarm["age_p95"] * 10},
        {"benchmark": "controller_cpu_share", "params": window, "value": swarm["cpu"], "unit": "cores",
         "baseline": "sim node, same window", "baseline_value": swarm["sim_cpu"],
         "ratio": swarm["cpu"] / swarm["sim_cpu"] if swarm["sim_cpu"] > 0 else None},
    ]
