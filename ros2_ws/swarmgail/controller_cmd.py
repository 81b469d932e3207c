"""``swarmgail controller --policy P [--robots N | --robot I]``: a policy's controllers on a running sim.

Starts one ``turtlebot_controller`` node per driven robot, each its own process in
namespace ``/robot_i`` (as on real robots), on simulated time, against the swarm that
``swarmgail sim`` runs in this ROS domain (its latched ``/swarm/session`` gives the
number of robots; ``--swarm`` overrides it). The behaviours node releases every robot
whose ``cmd_vel`` a controller publishes, so no two publishers fight over it. Prints a
status line (robots driving, inputs fresh, protection events) and stops the
controllers cleanly (each sends a final stop) on Ctrl-C or after ``--duration``. Exits
0 after a clean stop, 1 if a controller exits on its own, 2 on bad arguments or when
no simulator answers.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from swarmgail.node_params import write_params_file
from swarmgail.orchestrator import NodeSpec, Supervisor, describe_exit, install_stop_handlers, restore_handlers, watch
from swarmgail.ros_env import apply_ros_defaults, describe

MODULE = "turtlebot_controller.node"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", required=True, type=Path,
                        help="exported policy (runs/NAME/policy or a run directory)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--robots", type=int, default=None, metavar="N", help="drive robots 0..N-1 (default: all)")
    which.add_argument("--robot", type=int, default=None, metavar="I", help="drive robot I only")
    parser.add_argument("--swarm", type=int, default=None, metavar="N",
                        help="robots in the simulator (default: from its /swarm/session)")
    parser.add_argument("--control-rate", type=float, default=10.0, help="Hz (default 10, as on the real robots)")
    parser.add_argument("--lidar-source", choices=("poses", "scan"), default="poses",
                        help="lidar sectors from the robots' poses (the trained lidar, default) or the scan")
    parser.add_argument("--no-protection", action="store_true", help="without the hardware protection layer")
    parser.add_argument("--wait", type=float, default=15.0, help="seconds to wait for the simulator (default 15)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    parser.add_argument("--status-period", type=float, default=1.0, help="wall seconds between status lines")
    parser.add_argument("--log-dir", type=Path, default=None, help="node logs (default: a temporary directory)")


def controller_parameters(robot: int, *, swarm: int, policy: Path, control_rate: float, lidar_source: str,
                          protection: bool) -> dict:
    """The parameters of robot ``robot``'s controller against the simulator: its laser frame is the base
    frame (``scan_yaw`` 0, not a TurtleBot 4's +90 deg) and its poses are exact (never "frozen")."""
    return {"robot": robot, "robots": list(range(swarm)), "policy": str(policy), "control_rate": float(control_rate),
            "lidar_source": lidar_source, "bumper_source": "bumper", "protection": protection, "use_sim_time": True,
            "scan_yaw": 0.0, "pose_freeze_timeout": 0.0}


def _robots(args: argparse.Namespace, swarm: int) -> list[int]:
    if args.robot is not None:
        if not 0 <= args.robot < swarm:
            raise ValueError(f"--robot must be in [0, {swarm}) (the simulator has {swarm} robots), got {args.robot}")
        return [args.robot]
    n = swarm if args.robots is None else args.robots
    if not 1 <= n <= swarm:
        raise ValueError(f"--robots must be in [1, {swarm}] (the simulator has {swarm} robots), got {n}")
    return list(range(n))


def run(args: argparse.Namespace) -> int:
    from turtlebot_controller.policy_runtime import PolicyFormatError, load_policy

    if not (math.isfinite(args.control_rate) and args.control_rate > 0):
        print(f"swarmgail controller: error: --control-rate must be positive, got {args.control_rate}", file=sys.stderr)
        return 2
    try:
        load_policy(args.policy)
    except PolicyFormatError as exc:
        print(f"swarmgail controller: error: --policy: {exc}", file=sys.stderr)
        return 2
    env = apply_ros_defaults(dict(os.environ))
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop_request: list[int] = []
    previous = install_stop_handlers(stop_request.append)
    supervisor = None
    try:
        watcher = make_watcher()
        executor = SingleThreadedExecutor()
        executor.add_node(watcher)
        swarm = args.swarm if args.swarm is not None else watcher.wait_session(executor, args.wait, stop_request)
        if swarm is None:
            print(f"swarmgail controller: error: no simulator in {describe(env)} answered within {args.wait:g} s "
                  f"(start `swarmgail sim` first, or pass --swarm N)", file=sys.stderr)
            return 2
        try:
            robots = _robots(args, swarm)
        except ValueError as exc:
            print(f"swarmgail controller: error: {exc}", file=sys.stderr)
            return 2
        own_log_dir = args.log_dir is None
        log_dir = Path(tempfile.mkdtemp(prefix="swarmgail-controller-")) if own_log_dir else args.log_dir
        log_dir.mkdir(parents=True, exist_ok=True)
        params = {f"/robot_{i}/turtlebot_controller": controller_parameters(
            i, swarm=swarm, policy=args.policy.resolve(), control_rate=args.control_rate,
            lidar_source=args.lidar_source, protection=not args.no_protection) for i in robots}
        specs = [NodeSpec(f"controller_{i}", MODULE, ("-r", f"__ns:=/robot_{i}")) for i in robots]
        supervisor = Supervisor(specs, params_file=write_params_file(params, log_dir / "params.yaml"),
                                log_dir=log_dir, env=env)
        board = watcher.watch(robots)
        supervisor.start()
        print(f"swarmgail controller: policy {args.policy}, robots {robots} of {swarm}, {args.control_rate:g} Hz, "
              f"protection {'off' if args.no_protection else 'on'}; {describe(env)}; logs in {log_dir}", flush=True)
        failed = watch(supervisor, executor, stop_request, prog="swarmgail controller", status_line=board.line,
                       status_period=args.status_period, duration=args.duration)
    finally:
        codes = supervisor.stop() if supervisor is not None else {}
        restore_handlers(previous)
        rclpy.try_shutdown()
    unclean = [name for name, code in codes.items() if code != 0 and (failed is None or name != failed.name)]
    for name in unclean:
        print(f"swarmgail controller: {name} did not stop cleanly ({describe_exit(codes[name])})", file=sys.stderr)
    if failed is None and not unclean:
        print("swarmgail controller: stopped cleanly (every robot sent a final stop)", flush=True)
        if own_log_dir:
            shutil.rmtree(log_dir, ignore_errors=True)
        return 0
    return 1


def make_watcher():
    """The command's own node: the simulator's session, then the controllers' status topics."""
    from rclpy.node import Node
    from std_msgs.msg import String

    from swarm_bags.recorder_node import SESSION_QOS
    from swarm_interface.topics import SESSION
    from turtlebot_controller.status import StatusBoard, status_topic

    class Watcher(Node):
        def __init__(self):
            super().__init__("swarmgail_controller")
            self.session: dict | None = None
            self.create_subscription(String, SESSION, self._on_session, SESSION_QOS)

        def _on_session(self, msg: String) -> None:
            try:
                self.session = json.loads(msg.data)
            except ValueError:
                pass

        def wait_session(self, executor, timeout: float, stop_request) -> int | None:
            """The simulator's robot count from its session, or None after ``timeout`` s."""
            deadline = time.monotonic() + timeout
            while self.session is None and time.monotonic() < deadline and not stop_request:
                executor.spin_once(timeout_sec=0.05)
            n = (self.session or {}).get("n_robots")
            return n if isinstance(n, int) and n >= 1 else None

        def watch(self, robots) -> StatusBoard:
            board = StatusBoard(robots)
            for i in robots:
                self.create_subscription(String, status_topic(f"/robot_{i}"), lambda m: board.update(m.data), 10)
            return board

    return Watcher()
