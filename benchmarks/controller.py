"""The controller: compute time of one control step; input age and CPU cost of 10 nodes against the simulator.

* ``controller_step_time``: one control step of one robot as the node runs it, in this
  process: the inputs of one 10 Hz period (odometry, a 360-beam scan through the
  protection layer's obstacle test, the poses of a 10-robot swarm), the observation (lidar
  from poses by the simulator's lidar, virtual ground sensor), the exported 64-64 policy,
  the protection layer, and the publication of the Twist through rclpy (no subscriber).
  Median over many steps; the goal is under 1 ms (the baseline).

The others run the simulator node (10 robots, ``crowd`` arena, real time, sensors at 10 Hz)
with one controller node per robot at 10 Hz on simulated time, each node its own process,
once per configuration of :data:`CONFIGS` (``pose_topics``, the baseline: every robot's pose
from its own PoseStamped topic, the node's default settings; ``pose_array``: every pose from
the simulator's one ``/swarm/poses`` PoseArray), the configurations alternating
(``repeats`` rounds), so that a change in the shared machine's load hits each alike:

* ``controller_cpu_per_robot``: the CPU time (user + system, ``/proc/<pid>/stat``) of the 10
  controller processes per simulated second over the window, divided by 10: the cores one
  controller needs at 10 Hz in real time (per simulated second, so that a simulator slowed by
  the machine's load does not make the controllers look cheaper; ``params["rtf"]`` is its
  real-time factor). The lowest of the repeats (other processes only ever add to it). The
  baseline configuration's record has the issue's goal, 0.02 cores, as baseline; the other
  configurations' records have the baseline configuration measured in the same run.
* ``controller_cpu_share``: the 10 controllers together (cores, same window and repeat),
  against the simulator node publishing every topic of the 10 robots in the same window.
* ``controller_input_age_median`` / ``_p95``: the age of the newest input each step acts on
  (step time minus the newest header stamp; the nodes report it on ``~/status`` once a
  second), over every report of that repeat. Sensors arrive every 0.1 s, so 0 to 0.1 s is what
  the rates allow.

``python benchmarks/controller.py --before DIR`` runs the swarm rounds with a second copy of the
controller package as well (``DIR`` holds its ``turtlebot_controller`` package, put first on
the nodes' ``PYTHONPATH``), interleaved with the working tree's, and prints the per-robot cores
of each: a before/after of a code change in one run.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from sim_node import cpu_seconds

from swarm_interface import topics
from swarm_interface.workspace import ARENA_DIR

ROBOTS = 10
RATE = 10.0
BEAMS = 360
START_TIMEOUT = 90.0
SETTLE = 2.0
"""Seconds between the last controller driving and the window (discovery, first status messages)."""
GOAL_CORES = 0.02
"""Issue 22, item 7: at most this many cores per controller at 10 Hz on this machine."""
CONFIGS: dict[str, dict] = {
    "pose_topics": {},
    "pose_array": {"pose_array_topic": topics.POSES},
}
"""Controller parameters of each configuration, beyond those every one gets (:func:`swarm_run`); the first is
the baseline (the default settings, one PoseStamped topic per robot)."""
BASELINE = next(iter(CONFIGS))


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
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from swarm_interface.ros_messages import stamp_to_ns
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
    clock = [0]
    host = BackgroundNode("controller_swarm_bench")
    for i in range(ROBOTS):
        host.node.create_subscription(String, status_topic(f"/robot_{i}"), lambda m: reports.append(json.loads(m.data)),
                                      100)
    host.node.create_subscription(Clock, topics.CLOCK, lambda m: clock.__setitem__(0, stamp_to_ns(
        m.clock.sec, m.clock.nanosec)), QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    supervisor.start()
    sim, ctls = supervisor.processes[0], supervisor.processes[1:]
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while len(driving := {r["robot"] for r in reports if r["driving"]}) < ROBOTS:
            if supervisor.exited() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"robots {sorted(set(range(ROBOTS)) - driving)} did not drive (logs in {log})")
            time.sleep(0.1)
        time.sleep(SETTLE)
        first = len(reports)
        w0, k0, c0, s0 = time.monotonic(), clock[0], [cpu_seconds(p.pid) for p in ctls], cpu_seconds(sim.pid)
        if during is None:
            time.sleep(seconds)
        else:
            during([p.pid for p in ctls])
        w1, k1, c1, s1 = time.monotonic(), clock[0], [cpu_seconds(p.pid) for p in ctls], cpu_seconds(sim.pid)
        window = [r for r in reports[first:] if r["driving"] and r.get("newest_age") is not None]
        if supervisor.exited() is not None:
            raise RuntimeError(f"{supervisor.exited().name} exited during the window (logs in {log})")
    finally:
        host.close()
        supervisor.stop()
    ages = np.array([r["newest_age"] for r in window])
    wall, simulated = w1 - w0, (k1 - k0) / 1e9
    if simulated <= 0:
        raise RuntimeError(f"the simulator's clock stood still during the window (logs in {log})")
    return {"age_median": float(np.median(ages)), "age_p95": float(np.percentile(ages, 95)), "samples": len(ages),
            "cpu": (sum(c1) - sum(c0)) / wall, "sim_cpu": (s1 - s0) / wall, "rtf": simulated / wall,
            "per_robot": (sum(c1) - sum(c0)) / ROBOTS / simulated, "load_average": os.getloadavg()[0]}


def interleaved(policy_path: Path, seconds: float, repeats: int, variants: dict[str, tuple[dict, dict | None]]
                ) -> dict[str, dict]:
    """``repeats`` rounds of :func:`swarm_run` over ``variants`` ({name: (node parameters, environment)}), in
    turn; per variant, the run with the lowest per-robot cores, with ``"repeats"`` (every run's cores)."""
    best: dict[str, dict] = {}
    for _ in range(repeats):
        for name, (node_params, env) in variants.items():
            try:
                run = swarm_run(policy_path, seconds, node_params, env=env)
            except RuntimeError as exc:  # a start that failed on the loaded machine: once more, then give up
                print(f"   {name}: {exc}; again", flush=True)
                run = swarm_run(policy_path, seconds, node_params, env=env)
            seen = best.get(name, {}).get("repeats", []) + [run["per_robot"]]
            if name not in best or run["per_robot"] < best[name]["per_robot"]:
                best[name] = run
            best[name]["repeats"] = seen
    return best


def run(*, quick: bool = False) -> list[dict]:
    os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 80)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    policy = Path(tempfile.mkdtemp(prefix="controller-policy-")) / "policy"
    trained_size_policy(policy)
    steps, seconds, repeats = (300, 5.0, 1) if quick else (3000, 20.0, 3)
    step = step_time(policy, steps)
    swarms = interleaved(policy, seconds, repeats, {name: (p, None) for name, p in CONFIGS.items()})
    base = {"robots_in_swarm": ROBOTS, "lidar": "poses", "protection": True, "scan_beams": BEAMS}
    records = [{"benchmark": "controller_step_time", "params": {**base, "timing": f"median of {steps} steps"},
                "value": step * 1e3, "unit": "ms", "baseline": "goal", "baseline_value": 1.0, "ratio": step * 1e3}]
    reference = swarms[BASELINE]["per_robot"]
    for name, swarm in swarms.items():
        window = {"config": name, "control_rate_hz": RATE, "controllers": ROBOTS, "sim_rate_factor": 1.0,
                  "rtf": round(swarm["rtf"], 3), "load_average": round(swarm["load_average"], 2),
                  "timing": f"lowest of {repeats} interleaved {seconds:g} s windows, {swarm['samples']} reports"}
        cpu = swarm["per_robot"]
        if name == BASELINE:
            against = {"baseline": "goal", "baseline_value": GOAL_CORES, "ratio": cpu / GOAL_CORES}
        else:
            against = {"baseline": f"{BASELINE} config, same run", "baseline_value": reference,
                       "ratio": cpu / reference}
        records += [
            {"benchmark": "controller_cpu_per_robot", "params": {**window, **CONFIGS[name], "goal": GOAL_CORES,
                                                                  "repeats": [round(c, 4) for c in swarm["repeats"]]},
             "value": cpu, "unit": "cores", **against},
            {"benchmark": "controller_cpu_share", "params": window, "value": swarm["cpu"], "unit": "cores",
             "baseline": "sim node, same window", "baseline_value": swarm["sim_cpu"],
             "ratio": swarm["cpu"] / swarm["sim_cpu"] if swarm["sim_cpu"] > 0 else None},
            {"benchmark": "controller_input_age_median", "params": window, "value": swarm["age_median"] * 1e3,
             "unit": "ms", "baseline": "sensor period", "baseline_value": 100.0, "ratio": swarm["age_median"] * 10},
            {"benchmark": "controller_input_age_p95", "params": window, "value": swarm["age_p95"] * 1e3,
             "unit": "ms", "baseline": "sensor period", "baseline_value": 100.0, "ratio": swarm["age_p95"] * 10},
        ]
    return records


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Per-robot controller cores of each configuration, interleaved; "
                                                 "with --before, also of another copy of the controller package.")
    parser.add_argument("--before", type=Path, help="directory holding the other turtlebot_controller package")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--config", nargs="+", choices=CONFIGS, default=list(CONFIGS))
    args = parser.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 80)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    policy = Path(tempfile.mkdtemp(prefix="controller-policy-")) / "policy"
    trained_size_policy(policy)
    variants = {}
    for name in args.config:
        if args.before is not None:
            path = os.pathsep.join(filter(None, (str(args.before.resolve()), os.environ.get("PYTHONPATH"))))
            variants[f"before {name}"] = (CONFIGS[name], {"PYTHONPATH": path})
        variants[name] = (CONFIGS[name], None)
    for name, swarm in interleaved(policy, args.seconds, args.repeats, variants).items():
        print(f"{name:20s} {swarm['per_robot']:.4f} cores per robot (lowest of {swarm['repeats']}; "
              f"rtf {swarm['rtf']:.2f}, load {swarm['load_average']:.1f}, input age median "
              f"{swarm['age_median'] * 1e3:.0f} ms, p95 {swarm['age_p95'] * 1e3:.0f} ms)")
