"""``swarmgail record``: record the interface topics of a running swarm into an MCAP rosbag2 bag.

The session (mission, arena, robots, control period, seed) comes from the latched
``/swarm/session`` topic that ``swarmgail sim`` publishes; ``--mission`` (with
``--arena``, ``--seed``, ``--robots``) describes a system that does not publish it
and also makes the recorder refuse a running system of another mission.

Like every ``swarmgail`` command it talks in ROS_DOMAIN_ID 42 over the localhost-only
FastDDS profile unless the environment says otherwise (:mod:`swarmgail.ros_env`), and
prints the variables it used. Prints its progress (seconds of the bag's clock, messages, bytes written) every
``--progress-period`` seconds. Exit status: 0 a closed bag, 2 bad arguments, 3 nobody
answered (no ``/swarm/session`` and no ``--mission``), 1 when the recording fails
otherwise (another mission, a second system in the ROS domain: the bag is then closed
with what came before; a full disk or another write error: one line ``error: recording
stopped: ...`` names the bag, the time and messages kept, and what to do, as
:meth:`swarm_bags.writer.WriteFailure.line` words it).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_bags.errors import BagError
from swarm_bags.session import Session, read_arena_file
from swarm_behaviors.command_client import EXIT_NO_ANSWER
from swarm_interface.workspace import ARENA_DIR

DEFAULT_ROBOTS = 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, type=Path, help="bag directory to create, e.g. bags/my_demo")
    parser.add_argument("--duration", type=float, default=None,
                        help="stop after this many seconds of the bag's clock (default: until Ctrl-C)")
    parser.add_argument("--robots", type=int, default=None,
                        help=f"number of robots when the system publishes no session (default {DEFAULT_ROBOTS})")
    parser.add_argument("--mission", default=None, help="mission of a system that publishes no /swarm/session; "
                        "also refuses a running system of another mission")
    parser.add_argument("--arena", type=Path, default=None, help="arena file (default: the mission's)")
    parser.add_argument("--seed", type=int, default=None, help="seed of the recorded run, if known")
    parser.add_argument("--control-period", type=float, default=1.0, help="control period in seconds (default 1)")
    parser.add_argument("--scan", action="store_true", help="also record /robot_i/scan (large)")
    parser.add_argument("--clock", choices=("auto", "sim", "wall"), default="auto",
                        help="time base: sim (/clock), wall, or auto (sim when /clock is published)")
    parser.add_argument("--session-timeout", type=float, default=5.0,
                        help="seconds to wait for /swarm/session (default 5)")
    parser.add_argument("--progress-period", type=float, default=5.0,
                        help="wall seconds between progress lines (default 5)")


def fallback_session(args: argparse.Namespace) -> Session | None:
    """The session described by the command line, or None without ``--mission``."""
    if args.mission is None:
        return None
    arena_path = args.arena or ARENA_DIR / f"{args.mission}.json"
    arena = read_arena_file(arena_path)
    if arena.get("mission") != args.mission:
        raise BagError(f"arena {arena_path} is for mission {arena.get('mission')!r}, not {args.mission!r}")
    return Session(mission=args.mission, arena=arena, n_robots=args.robots or DEFAULT_ROBOTS,
                   control_period=args.control_period, seed=args.seed, clock="sim", source="record",
                   duration=args.duration)


def run(args: argparse.Namespace) -> int:
    import rclpy

    from swarm_bags.recorder_node import BagRecorder, spin_recorder
    from swarmgail.ros_env import apply_ros_defaults, describe

    try:
        if args.out.exists():
            raise BagError(f"{args.out} exists already; choose another --out or remove it")
        if args.duration is not None and args.duration <= 0:
            raise BagError(f"--duration must be positive, got {args.duration}")
        if args.robots is not None and args.robots < 1:
            raise BagError(f"--robots must be >= 1, got {args.robots}")
        if not args.progress_period > 0:
            raise BagError(f"--progress-period must be positive, got {args.progress_period}")
        fallback = fallback_session(args)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    apply_ros_defaults()
    recorder = None
    try:
        rclpy.init()
        try:
            recorder = BagRecorder(out=args.out, fallback_session=fallback, expect_mission=args.mission,
                                   clock=args.clock, duration=args.duration, scan=args.scan, n_robots=args.robots,
                                   session_timeout=args.session_timeout)
            print(f"waiting for the session and topics in {describe()}; recording into {args.out} (Ctrl-C stops)",
                  flush=True)
            info = spin_recorder(recorder, progress=lambda text: print(f"recording: {text}", flush=True),
                                 progress_period=args.progress_period)
            recorder.destroy_node()
        finally:
            rclpy.try_shutdown()
    except BagError as exc:
        stopped = "recording stopped: " if recorder is not None and recorder.write_failure is not None else ""
        print(f"error: {stopped}{exc}", file=sys.stderr)
        if recorder is None:
            return 2
        return EXIT_NO_ANSWER if recorder.nobody_answered else 1
    seconds = info["duration"]["nanoseconds"] * 1e-9
    skipped = f"; not recorded: {', '.join(sorted(recorder.skipped))}" if recorder.skipped else ""
    print(f"wrote {args.out}: {info['message_count']} messages over {seconds:.1f} s{skipped}")
    return 0
