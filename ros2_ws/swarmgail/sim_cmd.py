"""``swarmgail sim``: the simulated swarm as three ROS 2 nodes, started and watched by this process.

Starts ``swarm_sim_node.node`` (simulator), ``swarm_behaviors.node`` (behaviours),
``feature_aggregator.node`` (features and reward) and, unless ``--no-ui``,
``swarm_ui.node`` (the browser tool, its URL on the first line), each its own process with
parameters from ``ros2_ws/config/<node>.yaml`` (and ``config/missions/<mission>.yaml``
when present) plus the command line, written to one ``--params-file``. Prints a live
status line (simulated time, real-time factor, reward), publishes the latched
``/swarm/session``, and stops every node cleanly on Ctrl-C or after ``--duration``
wall seconds. Exits 0 after a clean stop, 1 naming the node if one exits on its own
or does not stop cleanly, 2 on bad arguments.

Unless set by the user, ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST are
set (:mod:`swarmgail.ros_env`) for the nodes and for this process, with a FastDDS
profile that keeps the traffic on loopback and shared memory. Stale FastDDS shared
memory of dead processes is reclaimed before the nodes start, and the node logs are
kept (the directory is printed at start and at the end).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import socket
import sys
import tempfile
from pathlib import Path
from urllib.parse import urlencode

from swarm_interface import topics
from swarm_interface.workspace import ARENA_DIR, BAG_DIR, CONFIG_DIR, MISSION_DIR
from swarm_ui.access import TOKEN_ENV, new_token, token_from
from swarmgail.node_params import ConfigError, node_parameters, write_params_file
from swarmgail.orchestrator import NodeSpec, Supervisor, describe_exit, install_stop_handlers, restore_handlers, watch
from swarmgail.ros_env import EXPORTED, apply_ros_defaults, describe

NODES = (
    NodeSpec("swarm_sim", "swarm_sim_node.node"),
    NodeSpec("swarm_behaviors", "swarm_behaviors.node"),
    NodeSpec("feature_aggregator", "feature_aggregator.node"),
)
UI_NODE = NodeSpec("swarm_ui", "swarm_ui.node")
DEFAULT_MISSION = "foraging"
DEFAULT_UI_PORT = 8765


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--mission", default=None,
                        help=f"mission (reward; arena config/arenas/<mission>.json unless --arena): default "
                             f"the --arena file's mission, else {DEFAULT_MISSION}")
    parser.add_argument("--robots", type=int, default=3, help="number of robots (default 3)")
    parser.add_argument("--rate-factor", type=float, default=1.0,
                        help="simulated seconds per wall second; 0 = as fast as possible (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="spawn and behaviour seed (default 0)")
    parser.add_argument("--arena", type=Path, default=None, help="arena file (default: the mission's)")
    parser.add_argument("--duration", type=float, default=None,
                        help="stop cleanly after this many wall seconds (default: run until Ctrl-C)")
    parser.add_argument("--status-period", type=float, default=1.0, help="wall seconds between status lines")
    parser.add_argument("--log-dir", type=Path, default=None,
                        help="directory for the node logs, kept after the run (default: a fresh temporary directory)")
    parser.add_argument("--no-ui", action="store_true", help="do not start the browser tool (swarm_ui node)")
    parser.add_argument("--ui-port", type=int, default=DEFAULT_UI_PORT,
                        help=f"port of the browser tool on 127.0.0.1 (default {DEFAULT_UI_PORT}; a free one if taken)")
    parser.add_argument("--bag-dir", type=Path, default=BAG_DIR,
                        help=f"where bags recorded from the page go (default {BAG_DIR})")


def check_arguments(args: argparse.Namespace) -> tuple[str, Path, dict]:
    """The mission, the arena path and the arena's JSON object; ValueError naming the bad argument."""
    from swarm_robot.arena import ArenaError, load_arena
    from swarm_robot.missions import MISSIONS

    if not 1 <= args.robots <= 1000:
        raise ValueError(f"--robots must be in [1, 1000], got {args.robots}")
    if not (math.isfinite(args.rate_factor) and args.rate_factor >= 0):
        raise ValueError(f"--rate-factor must be a finite number >= 0, got {args.rate_factor}")
    if not 0 <= args.seed < 2 ** 32:
        raise ValueError(f"--seed must be in [0, 2**32), got {args.seed}")
    if args.duration is not None and not args.duration > 0:
        raise ValueError(f"--duration must be positive, got {args.duration}")
    if not 0 <= args.ui_port <= 65535:
        raise ValueError(f"--ui-port must be in [0, 65535], got {args.ui_port}")
    if not args.status_period > 0:
        raise ValueError(f"--status-period must be positive, got {args.status_period}")
    if args.mission is not None and args.mission not in MISSIONS:
        raise ValueError(f"--mission must be one of {', '.join(MISSIONS)}, got {args.mission!r}")
    if args.arena is None:
        mission = args.mission or DEFAULT_MISSION
        path = ARENA_DIR / f"{mission}.json"
    else:
        path = args.arena
    try:
        arena = load_arena(path.resolve(), args.robots)
    except ArenaError as exc:
        hint = f" (--arena {ARENA_DIR / 'crowd.json'} holds up to 121)" if exc.field == "spawn_zones" else ""
        raise ValueError(f"arena {path}: {exc}{hint}") from None
    mission = args.mission or arena.mission
    if mission not in MISSIONS:
        raise ValueError(f"arena {path} has mission {mission!r}, which has no reward; pass --mission "
                         f"(one of {', '.join(MISSIONS)})")
    return mission, path.resolve(), arena.to_dict()


def parameters(args: argparse.Namespace, arena_path: Path, mission: str, ui: dict | None = None) -> dict:
    """Every node's parameters: config files, then the values this command decides.

    ``ui``: the browser tool's own parameters (port, directories); None leaves it out.
    """
    common = {"robots": args.robots, "arena_file": str(arena_path)}
    poses = {"pose_array_topic": topics.POSES}  # one message a tick from the simulator instead of one per robot
    overrides = {
        "swarm_sim": {**common, "seed": args.seed, "rate_factor": float(args.rate_factor)},
        "swarm_behaviors": {**common, **poses, "seed": args.seed, "use_sim_time": True},
        "feature_aggregator": {**common, **poses, "mission": mission, "use_sim_time": True},
    }
    names = [n.name for n in NODES]
    if ui is not None:
        overrides[UI_NODE.name] = {**common, **poses, **ui}
        names.append(UI_NODE.name)
    return node_parameters(names, mission=mission, config_dir=CONFIG_DIR, mission_dir=MISSION_DIR,
                           overrides=overrides)


def ui_port(wanted: int) -> int:
    """``wanted`` if it is free on 127.0.0.1, else a free port the system picks."""
    for port in (wanted, 0):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds: TIME_WAIT is free
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                continue
            return sock.getsockname()[1]
    raise ValueError("no free port on 127.0.0.1 for the browser tool")


def run(args: argparse.Namespace) -> int:
    own_log_dir = args.log_dir is None
    log_dir = Path(tempfile.mkdtemp(prefix="swarmgail-sim-")) if own_log_dir else args.log_dir
    try:
        mission, arena_path, arena = check_arguments(args)
        port = None if args.no_ui else ui_port(args.ui_port)
        # the page's token: SWARM_UI_TOKEN if set (a page then reconnects across restarts), else new for this run;
        # to the UI node in its environment only (not its parameters: the domain can read those)
        token = None if port is None else token_from(os.environ) or new_token()
        ui = None if port is None else {"port": port, "bag_dir": str(args.bag_dir.resolve()),
                                        "arena_dir": str(log_dir / "arenas"), "rate_factor": float(args.rate_factor)}
        params = parameters(args, arena_path, mission, ui)
    except (ValueError, ConfigError) as exc:
        print(f"swarmgail sim: error: {exc}", file=sys.stderr)
        if own_log_dir:
            shutil.rmtree(log_dir, ignore_errors=True)
        return 2

    env = apply_ros_defaults(dict(os.environ))
    os.environ.update({k: env[k] for k in EXPORTED if k in env})
    if token is not None:
        env[TOKEN_ENV] = token
    log_dir.mkdir(parents=True, exist_ok=True)
    params_file = write_params_file(params, log_dir / "params.yaml")
    specs = NODES if port is None else (*NODES, UI_NODE)
    supervisor = Supervisor(specs, params_file=params_file, log_dir=log_dir, env=env)
    stop_request: list[int] = []
    previous = install_stop_handlers(stop_request.append)
    failed, taken = None, False
    try:
        supervisor.start()
        page = "" if token is None else f"; open http://127.0.0.1:{port}/?{urlencode({'token': token})}"
        print(f"swarmgail sim: mission {mission}, {args.robots} robots, seed {args.seed}, "
              f"rate factor {args.rate_factor or 'unbounded'}; {describe(env)}{page}", flush=True)
        if supervisor.reclaimed:
            print(f"swarmgail sim: removed {len(supervisor.reclaimed)} files of dead DDS processes from /dev/shm",
                  flush=True)
        for proc in supervisor.processes:
            print(f"swarmgail sim: started {proc.name} (pid {proc.pid})", flush=True)
        print(f"swarmgail sim: node logs and parameters in {log_dir}", flush=True)
        failed = _watch(supervisor, args, mission, arena, params, stop_request)
    except DomainTaken as exc:
        print(f"swarmgail sim: error: {exc}", file=sys.stderr)
        taken = True
    finally:
        codes = supervisor.stop()
        restore_handlers(previous)
    unclean = [] if taken else [  # a node stopped while still starting up may exit by SIGINT
        name for name, code in codes.items() if code != 0 and (failed is None or name != failed.name)]
    for name in unclean:
        print(f"swarmgail sim: node {name} did not stop cleanly ({describe_exit(codes[name])})", file=sys.stderr)
    if failed is None and not unclean and not taken:
        print(f"swarmgail sim: node logs kept in {log_dir}", flush=True)
        print("swarmgail sim: stopped cleanly", flush=True)
        return 0
    print(f"swarmgail sim: node logs kept in {log_dir}", file=sys.stderr, flush=True)
    return 1


class DomainTaken(RuntimeError):
    """Another simulator runs in this ROS domain: its /clock and topics would mix with ours."""


def _watch(supervisor: Supervisor, args: argparse.Namespace, mission: str, arena: dict, params: dict,
           stop_request: list[int]):
    """Spin the status node until a stop request, the duration, or a node exit (returned).

    Raises :class:`DomainTaken` if this run is the newcomer beside another simulator in
    the domain: another ``swarmgail sim`` that started earlier, or (a simulator started
    some other way) ``/clock`` stepping back from a time our own simulator cannot have
    reached yet (:meth:`SimStatus.domain_conflict`). The run that was there first only warns.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from swarm_bags.session import Session
    from swarmgail.sim_status import SimStatus

    session = Session(mission=mission, arena=arena, n_robots=args.robots,
                      control_period=float(params["feature_aggregator"].get("control_period", 1.0)),
                      physics_dt=float(params["swarm_sim"].get("physics_dt", 0.1)), seed=args.seed, clock="sim",
                      source="sim", duration=None)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        status = SimStatus(session=session)
        executor = SingleThreadedExecutor()
        executor.add_node(status)
        warned = []

        def check_domain(elapsed: float) -> None:
            conflict = None if warned else status.domain_conflict(elapsed=elapsed, rate_factor=args.rate_factor)
            if conflict is None:
                return
            seen, newcomer = conflict
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            if newcomer:
                raise DomainTaken(f"{seen} is already running in ROS_DOMAIN_ID={domain}; its clock and robot "
                                  f"topics would mix with this one's. Stop it, or start this one in another "
                                  f"domain: ROS_DOMAIN_ID=<0-101> swarmgail sim ...")
            print(("\n" if sys.stdout.isatty() else "") + f"swarmgail sim: warning: {seen} joined "
                  f"ROS_DOMAIN_ID={domain} (a newer swarmgail sim stops itself)", file=sys.stderr, flush=True)
            warned.append(seen)

        return watch(supervisor, executor, stop_request, prog="swarmgail sim", status_line=status.line,
                     status_period=args.status_period, duration=args.duration, check=check_domain)
    finally:
        rclpy.try_shutdown()
