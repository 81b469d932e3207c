"""``swarmgail real --mission M --robots 0,1,2 [--record bags/NAME]``: a real-robot session, no simulator.

Starts the feature aggregator on the motion-capture poses and the robots' odometry
(wall clock), waits until every robot's pose, odom and scan are alive (``--wait`` s;
otherwise it names the silent robot and its topics and exits 1), then optionally
records the session with ``swarmgail record`` and prints a status line that names any
robot whose topics fall silent. The controllers run on the robots themselves
(``turtlebot_controller``, see its README). Robot ids are 0..N-1, the aggregator's and
the recorder's numbering. ``--namespace`` and ``--pose-topic`` are a template with ``{i}``
(``/tb4_{i}``) or one name per robot, comma-separated (``/robot1,/robot2,/robot3``, as in
the TurtleBot 4 manual); robot k's topics are remapped onto the interface's ``/robot_k/...``
for the aggregator. Discovery is the environment's (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``; ROS's defaults, domain 0 and the subnet, when unset),
printed at start. The aggregator and the watcher subscribe best effort, which matches the
Create 3's best-effort odometry and reliable publishers alike. ``--pose-relay`` also starts
the base station's pose relay (``/swarm/poses``, one PoseArray; controllers then read it
with ``pose_array_topic:=/swarm/poses``).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from swarm_interface import topics as T
from swarm_interface.workspace import ARENA_DIR
from swarmgail.node_params import ConfigError, node_parameters, write_params_file
from swarmgail.orchestrator import NodeSpec, Supervisor, describe_exit, install_stop_handlers, restore_handlers
from swarmgail.ros_env import describe_discovery, lab_env

AGGREGATOR = NodeSpec("feature_aggregator", "feature_aggregator.node")
RELAY = NodeSpec("pose_relay", "turtlebot_controller.pose_relay")
KINDS = ("pose", "odom", "scan")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mission", required=True, help="mission (reward; arena config/arenas/<mission>.json)")
    parser.add_argument("--robots", required=True, help="robot ids, comma-separated: 0,1,...,N-1")
    parser.add_argument("--record", type=Path, default=None, help="record the session into this bag directory")
    parser.add_argument("--arena", type=Path, default=None, help="arena file (default: the mission's)")
    parser.add_argument("--namespace", default="/robot_{i}",
                        help="robot topic prefix: a template with {i} or one per robot, comma-separated "
                             "(default /robot_{i}; e.g. /robot1,/robot2)")
    parser.add_argument("--pose-topic", default="/vicon/robot_{i}/robot_{i}",
                        help="motion-capture pose topic: a template with {i} or one per robot, comma-separated "
                             "(default /vicon/robot_{i}/robot_{i})")
    parser.add_argument("--pose-relay", action="store_true",
                        help="also relay every robot's pose into one PoseArray on /swarm/poses for the controllers")
    parser.add_argument("--wait", type=float, default=10.0, help="seconds to wait for every robot's topics")
    parser.add_argument("--silent-after", type=float, default=1.0, help="seconds after which a topic is silent")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    parser.add_argument("--status-period", type=float, default=1.0, help="wall seconds between status lines")


def robot_ids(text: str) -> list[int]:
    """``"0,1,2"`` -> [0, 1, 2]; ValueError unless the ids are 0..N-1."""
    try:
        ids = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"--robots must be comma-separated integers, got {text!r}") from None
    if sorted(ids) != list(range(len(ids))) or not ids:
        raise ValueError(f"--robots must be the ids 0..N-1 (the aggregator's and recorder's numbering), got {text!r}")
    return sorted(ids)


def per_robot(text: str, n: int, what: str) -> list[str]:
    """Robot k's name from a template with ``{i}`` or a comma-separated list of ``n`` names."""
    if "{i}" in text:
        return [T.robot_topic(text, k) for k in range(n)]
    names = [t.strip() for t in text.split(",") if t.strip()]
    if len(names) != n:
        raise ValueError(f"{what} must be a template with {{i}} or {n} comma-separated names, one per robot, "
                         f"got {text!r}")
    return names


def remaps(namespaces: list[str], poses: list[str]) -> tuple[str, ...]:
    """``-r`` arguments mapping the interface's names of robot k onto the lab's."""
    out: list[str] = []
    for k, (ns, pose) in enumerate(zip(namespaces, poses)):
        for ours, theirs in ((T.robot_topic("odom", k), f"{ns.rstrip('/')}/odom"),
                             (T.robot_topic("pose", k), pose)):
            if ours != theirs:
                out += ["-r", f"{ours}:={theirs}"]
    return tuple(out)


def run(args: argparse.Namespace) -> int:
    from swarm_robot.arena import ArenaError, load_arena
    from swarm_robot.missions import MISSIONS

    try:
        robots = robot_ids(args.robots)
        if args.mission not in MISSIONS:
            raise ValueError(f"--mission must be one of {', '.join(MISSIONS)}, got {args.mission!r}")
        arena_path = (args.arena or ARENA_DIR / f"{args.mission}.json").resolve()
        load_arena(arena_path)
        if args.record is not None and args.record.exists():
            raise ValueError(f"--record {args.record} exists already")
        namespaces = per_robot(args.namespace, len(robots), "--namespace")
        poses = per_robot(args.pose_topic, len(robots), "--pose-topic")
        if args.record is not None and remaps(namespaces, poses):
            raise ValueError("--record records the interface's names (/robot_i/..., /vicon/robot_i/robot_i); with "
                             "other --namespace or --pose-topic names remap them on the robots and the receiver")
        aggregator = NodeSpec(AGGREGATOR.name, AGGREGATOR.module, remaps(namespaces, poses))
        specs = [aggregator]
        params = node_parameters([AGGREGATOR.name], mission=args.mission, overrides={AGGREGATOR.name: {
            "robots": len(robots), "arena_file": str(arena_path), "mission": args.mission,
            "ground_color_source": "arena", "reliable": False}})
        if args.pose_relay:
            specs.append(NodeSpec(RELAY.name, RELAY.module, remaps(namespaces, poses)))
            params[RELAY.name] = {"robots": robots, "output_topic": T.POSES}
    except (ValueError, ArenaError, ConfigError) as exc:
        print(f"swarmgail real: error: {exc}", file=sys.stderr)
        return 2
    env = lab_env(dict(os.environ))
    log_dir = Path(tempfile.mkdtemp(prefix="swarmgail-real-"))
    supervisor = Supervisor(specs, params_file=write_params_file(params, log_dir / "params.yaml"),
                            log_dir=log_dir, env=env)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop_request: list[int] = []
    previous = install_stop_handlers(stop_request.append)
    recorder, status = None, 0
    try:
        watcher, liveness = _watcher(robots, namespaces, poses, args)
        executor = SingleThreadedExecutor()
        executor.add_node(watcher)
        supervisor.start()
        print(f"swarmgail real: mission {args.mission}, robots {robots} at {', '.join(namespaces)}; discovery "
              f"{describe_discovery(env)}; logs in {log_dir}", flush=True)
        deadline = time.monotonic() + args.wait
        while liveness.silent(time.monotonic()) and time.monotonic() < deadline and not stop_request:
            executor.spin_once(timeout_sec=0.05)
        if liveness.silent(time.monotonic()):
            print(f"swarmgail real: error: {liveness.describe(time.monotonic())} (after {args.wait:g} s)",
                  file=sys.stderr)
            return 1
        print(f"swarmgail real: {liveness.describe(time.monotonic())}", flush=True)
        if args.record is not None:
            recorder = subprocess.Popen([sys.executable, "-m", "swarmgail.cli", "record", "--out", str(args.record),
                                         "--mission", args.mission, "--arena", str(arena_path), "--robots",
                                         str(len(robots)), "--clock", "wall", "--session-timeout", "0.5"], env=env)
        status = _watch(supervisor, executor, liveness, args, stop_request)
    finally:
        if recorder is not None and recorder.poll() is None:
            recorder.send_signal(2)
            recorder.wait(timeout=30)
        codes = supervisor.stop()
        restore_handlers(previous)
        rclpy.try_shutdown()
    unclean = [f"{n} ({describe_exit(c)})" for n, c in codes.items() if c != 0]
    if unclean:
        print(f"swarmgail real: did not stop cleanly: {', '.join(unclean)}", file=sys.stderr)
        return 1
    if recorder is not None and recorder.returncode != 0:
        print(f"swarmgail real: the recorder failed ({describe_exit(recorder.returncode)})", file=sys.stderr)
        return 1
    shutil.rmtree(log_dir, ignore_errors=True)
    return status


def _watcher(robots, namespaces, poses, args):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    from turtlebot_controller.status import Liveness

    liveness = Liveness(robots, KINDS, timeout=args.silent_after)
    node = Node("swarmgail_real")
    for i in robots:
        prefix = namespaces[i].rstrip("/")
        for kind, msg_type, name in (("pose", PoseStamped, poses[i]), ("odom", Odometry, f"{prefix}/odom"),
                                     ("scan", LaserScan, f"{prefix}/scan")):
            node.create_subscription(msg_type, name,
                                     lambda m, i=i, k=kind: liveness.heard(i, k, time.monotonic()),
                                     qos_profile_sensor_data)
    return node, liveness


def _watch(supervisor, executor, liveness, args, stop_request) -> int:
    start = next_status = time.monotonic()
    while not stop_request:
        executor.spin_once(timeout_sec=0.05)
        dead = supervisor.exited()
        if dead is not None:
            print(f"swarmgail real: {dead.name} exited ({describe_exit(dead.poll())}):\n{dead.log_tail()}",
                  file=sys.stderr)
            return 1
        now = time.monotonic()
        if now >= next_status:
            next_status = now + args.status_period
            print(f"swarmgail real: {liveness.describe(now)}", flush=True)
        if args.duration is not None and now - start >= args.duration:
            break
    return 0
