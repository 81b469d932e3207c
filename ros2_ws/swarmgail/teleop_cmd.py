"""``swarmgail teleop``: selection control from the command line, one command on ``/swarm/command``.

``swarmgail teleop come --robots 0,2 --target 1.0,-0.5`` publishes
``{"behavior": "come", "robots": [0, 2], "target": [1.0, -0.5], "id": ...}``, waits for the
behaviours node's reply on ``/swarm/command_status`` and prints it. Exit status: 0
accepted, 1 rejected (locally or by the node), 2 bad arguments, 3 no behaviours node answered.
``--dry-run`` prints the JSON and the equivalent ``ros2 topic pub --once`` line instead.
"""
from __future__ import annotations

import argparse
import sys

from swarm_behaviors.command_client import EXIT_REJECTED
from swarm_behaviors.commands import BEHAVIORS, CommandError, parse_command
from swarmgail.ros2_cli import generated_id, publish_message


def parse_robots(text: str):
    """``all`` or comma-separated robot ids ``0,2`` (argparse type)."""
    if text.strip() == "all":
        return "all"
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected 'all' or comma-separated robot ids like 0,2; got {text!r}") from None


def parse_numbers(count: int):
    def parse(text: str) -> list[float]:
        try:
            values = [float(part) for part in text.split(",")]
        except ValueError:
            values = []
        if len(values) != count:
            raise argparse.ArgumentTypeError(f"expected {count} comma-separated numbers, got {text!r}")
        return values
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("behavior", choices=BEHAVIORS, help="behaviour to assign")
    parser.add_argument("--robots", type=parse_robots, default="all", help="'all' (default) or ids like 0,2")
    parser.add_argument("--target", type=parse_numbers(2), default=None, metavar="X,Y",
                        help="target in metres (required for come and leave), e.g. --target -1.2,0.5")
    parser.add_argument("--max-speed", type=float, default=None, help="cap on the linear speed, m/s (0, 0.31]")
    parser.add_argument("--id", default=None, help="tag echoed in the status (default: generated)")
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="seconds to wait for the node, per phase: discovery, then the answer (default 10)")
    parser.add_argument("--dry-run", action="store_true", help="print the message and the ros2 command; send nothing")


def build_command(args: argparse.Namespace) -> dict:
    """The command object of the arguments, checked against the schema (CommandError on a bad one)."""
    command = {"behavior": args.behavior, "robots": args.robots}
    if args.target is not None:
        command["target"] = args.target
    if args.max_speed is not None:
        command["max_speed"] = args.max_speed
    command["id"] = args.id or generated_id("teleop")
    parse_command(command, n_robots=None)
    return command


def run(args: argparse.Namespace) -> int:
    from swarm_interface import topics

    try:
        command = build_command(args)
    except CommandError as exc:
        print(f"rejected: {exc}", file=sys.stderr)
        return EXIT_REJECTED
    return publish_message(topics.COMMAND, command, kind="command", command_id=command["id"],
                           timeout=args.timeout, dry_run=args.dry_run)
