"""``swarmgail real --mission M --robots 0,1,2 [--record bags/NAME]``: a real-robot session, no simulator.

Starts the feature aggregator on the motion-capture poses and the robots' odometry
(wall clock), waits until every robot's pose, odom and scan are alive (``--wait`` s;
otherwise it names the silent robot and its topics and exits 1), then optionally
records the session with ``swarmgail record`` and prints a status line that names any
robot whose topics fall silent. The controllers run on the robots themselves
(``turtlebot_controller``, see its README). Robot ids are 0..N-1, the aggregator's and
the recorder's numbering; ``--namespace`` and ``--pose-topic`` are topic templates
with ``{i}``.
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

from swarm_sim_node.workspace import ARENA_DIR
from swarmgail.node_params import ConfigError, node_parameters, write_params_file
from swarmgail.orchestrator import NodeSpec, Supervisor, describe_exit, install_stop_handlers, restore_handlers
from swarmgail.ros_env import apply_ros_defaults, describe

AGGREGATOR = NodeSpec("feature_aggregator", "feature_aggregator.node")
KINDS = ("pose", "odom", "scan")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mission", required=True, help="mission (reward; arena config/arenas/<mission>.json)")
    parser.add_argument("--robots", required=True, help="robot ids, comma-separated: 0,1,...,N-1")
    parser.add_argument("--record", type=Path, default=None, help="record the session into this bag directory")
    parser.add_argument("--arena", type=Path, default=None, help="arena file (default: the mission's)")
    parser.add_argument("--namespace", default="/robot_{i}", help="robot topic prefix (default /robot_{i})")
    parser.add_argument("--pose-topic", default="/vicon/robot_{i}/robot_{i}",
                        help="motion-capture pose topic (default /vicon/robot_{i}/robot_{i})")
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


def run(args: argparse.Namespace) -> int:
    from swarm_sim_node.arena import ArenaError, load_arena
    from swarm_sim_node.missions import MISSIONS

    try:
        robots = robot_ids(args.robots)
        if args.mission not in MISSIONS:
            raise ValueError(f"--mission must be one of {', '.join(MISSIONS)}, got {args.mission!r}")
        arena_path = (args.arena or ARENA_DIR / f"{args.mission}.json").resolve()
        load_arena(arena_path)
        if args.record is not None and args.record.exists():
            raise ValueError(f"--record {args.record} exists already")
        prefix = args.namespace.rstrip("/")
        params = node_parameters([AGGREGATOR.name], mission=args.mission, overrides={AGGREGATOR.name: {
            "robots": len(robots), "arena_file": str(arena_path), "mission": args.mission,
            "pose_topic": args.pose_topic, "odom_topic": f"{prefix}/odom", "ground_color_source": "arena"}})
    except (ValueError, ArenaError, ConfigError) as exc:
        print(f"swarmgail real: error: {exc}", file=sys.stderr)
        return 2
    env = apply_ros_defaults(dict(os.environ))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    log_dir = Path(tempfile.mkdtemp(prefix="swarmgail-real-"))
    supervisor = Supervisor([AGGREGATOR], params_file=write_params_file(params, log_dir / "params.yaml"),
                            log_dir=log_dir, env=env)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop_request: list[int] = []
    previous = install_stop_handlers(stop_request.append)
    recorder, status = None, 0
    try:
        watcher, liveness = _watcher(robots, args)
        executor = SingleThreadedExecutor()
        executor.add_node(watcher)
        supervisor.start()
        print(f"swarmgail real: mission {args.mission}, robots {robots}; {describe(env)}; logs in {log_dir}", flush=True)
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


def _watcher(robots, args):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import LaserScan

    from swarm_sim_node import topics
    from turtlebot_controller.status import Liveness

    liveness = Liveness(robots, KINDS, timeout=args.silent_after)
    node = Node("swarmgail_real")
    prefix = args.namespace.rstrip("/")
    for i in robots:
        for kind, msg_type, pattern in (("pose", PoseStamped, args.pose_topic), ("odom", Odometry, f"{prefix}/odom"),
                                        ("scan", LaserScan, f"{prefix}/scan")):
            node.create_subscription(msg_type, topics.robot_topic(pattern, i),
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
