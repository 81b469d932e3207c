"""`swarmgail`: one command-line entry point; each subcommand lives in its own module.

A subcommand module defines ``add_arguments(parser)`` and ``run(args) -> int``.
"""
from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = {
    "sim": ("swarmgail.sim_cmd", "start the simulated swarm (simulator, behaviours, aggregator nodes)"),
    "teleop": ("swarmgail.teleop_cmd", "send a selection-control command to /swarm/command"),
    "beacon": ("swarmgail.beacon_cmd", "place or clear beacons on /swarm/beacons"),
    "record": ("swarmgail.record_cmd", "record the interface topics into an MCAP rosbag2 bag"),
    "demo": ("swarmgail.demo_cmd", "run a mission's scripted demonstration through the nodes and record it"),
    "bag": ("swarmgail.bag_cmd", "inspect (info) or repair (recover) a bag"),
    "train": ("swarmgail.train_cmd", "train a policy: `train gail` from bags or `train ppo` on the reward"),
    "evaluate": ("swarmgail.evaluate_cmd", "evaluate trained runs and plot their returns"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmgail", description="Teach a robot swarm by demonstration.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in SUBCOMMANDS.items():
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
