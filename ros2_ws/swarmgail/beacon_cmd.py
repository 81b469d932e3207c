"""``swarmgail beacon``: beacon control from the command line, the whole set on ``/swarm/beacons``.

``swarmgail beacon set --beacon 1.3,0,0.5,come,-1.3,0 --beacon -1.3,0,0.5,come,1.3,0``
replaces the beacon set by these two (ids b0, b1); ``swarmgail beacon clear`` removes
every beacon. Each ``--beacon`` is ``X,Y,RADIUS,BEHAVIOR[,TX,TY[,MAX_SPEED]]`` (metres,
m/s). The set carries an ``id`` (``--id``, default generated) that the reply echoes.
Prints the behaviours node's reply; exit status 0 accepted, 1 rejected, 2 bad
arguments, 3 no behaviours node answered. ``--dry-run`` prints the JSON and the
equivalent ``ros2 topic pub --once`` line.
"""
from __future__ import annotations

import argparse
import sys

from swarm_behaviors.command_client import EXIT_REJECTED
from swarm_behaviors.commands import BEHAVIORS, CommandError, parse_beacons
from swarmgail.ros2_cli import generated_id, publish_message


def parse_beacon(text: str) -> dict:
    """One ``X,Y,RADIUS,BEHAVIOR[,TX,TY[,MAX_SPEED]]`` argument as a beacon object (without id)."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (4, 6, 7) or parts[3] not in BEHAVIORS:
        raise argparse.ArgumentTypeError(
            f"expected X,Y,RADIUS,BEHAVIOR[,TX,TY[,MAX_SPEED]] with BEHAVIOR one of {', '.join(BEHAVIORS)}; "
            f"got {text!r}")
    try:
        numbers = [float(p) for p in parts[:3] + parts[4:]]
    except ValueError:
        raise argparse.ArgumentTypeError(f"X, Y, RADIUS, TX, TY and MAX_SPEED must be numbers; got {text!r}") from None
    beacon = {"center": numbers[:2], "radius": numbers[2], "behavior": parts[3]}
    if len(parts) >= 6:
        beacon["target"] = numbers[3:5]
    if len(parts) == 7:
        beacon["max_speed"] = numbers[5]
    return beacon


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    set_parser = sub.add_parser("set", help="replace the beacon set", description="replace the beacon set")
    set_parser.add_argument("--beacon", type=parse_beacon, action="append", required=True,
                            metavar="X,Y,R,BEHAVIOR[,TX,TY[,MAX_SPEED]]",
                            help="a beacon (repeat for several), e.g. --beacon -1,0,0.5,stop")
    clear_parser = sub.add_parser("clear", help="remove every beacon", description="remove every beacon")
    for p in (set_parser, clear_parser):
        p.add_argument("--id", default=None, help="tag of the set, echoed in the status (default: generated)")
        p.add_argument("--timeout", type=float, default=10.0,
                       help="seconds to wait for the node, per phase: discovery, then the answer (default 10)")
        p.add_argument("--dry-run", action="store_true", help="print the message and the ros2 command; send nothing")


def build_beacons(args: argparse.Namespace) -> dict:
    """The ``/swarm/beacons`` object of the arguments, checked against the schema."""
    beacons = [{"id": f"b{i}", **b} for i, b in enumerate(args.beacon)] if args.action == "set" else []
    message = {"id": args.id or generated_id("beacon"), "beacons": beacons}
    parse_beacons(message)
    return message


def run(args: argparse.Namespace) -> int:
    from swarm_interface import topics

    try:
        message = build_beacons(args)
    except CommandError as exc:
        print(f"rejected: {exc}", file=sys.stderr)
        return EXIT_REJECTED
    return publish_message(topics.BEACONS, message, kind="beacons", command_id=message["id"],
                           timeout=args.timeout, dry_run=args.dry_run)
