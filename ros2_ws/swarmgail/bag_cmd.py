"""``swarmgail bag info PATH`` and ``swarmgail bag recover PATH``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_bags.errors import BagError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bag_command", required=True, metavar="ACTION")
    info = sub.add_parser("info", help="topics, counts, duration, mission, return and problems of a bag")
    info.add_argument("path", type=Path, help="bag directory (or its .mcap file)")
    info.add_argument("--mission", default=None, help="also check that the bag records this mission")
    recover = sub.add_parser("recover", help="rebuild the index and metadata.yaml of a bag whose recorder died")
    recover.add_argument("path", type=Path, help="bag directory (or its .mcap file)")
    recover.add_argument("--force", action="store_true", help="rewrite even a bag without problems")


def run(args: argparse.Namespace) -> int:
    from swarm_bags.info import bag_info, format_info
    from swarm_bags.recover import recover_bag

    try:
        if args.bag_command == "info":
            info = bag_info(args.path, mission=args.mission)
            print(format_info(info))
            if info.problems:
                more = f" (and {len(info.problems) - 1} more problems)" if len(info.problems) > 1 else ""
                print(f"error: {args.path}: {info.problems[0]}{more}", file=sys.stderr)
                return 2
            return 0
        report = recover_bag(args.path, force=args.force)
        print(report.summary())
        return 0
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {args.path}: {exc.strerror or exc}", file=sys.stderr)
        return 2
