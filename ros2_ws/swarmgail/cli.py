"""`swarmgail`: one command-line entry point; each subcommand lives in its own module.

A subcommand module defines ``add_arguments(parser)`` and ``run(args) -> int``.
"""
from __future__ import annotations

import argparse
import importlib
import re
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
    "controller": ("swarmgail.controller_cmd", "run a policy's controller nodes (one per robot) on the running sim"),
    "real": ("swarmgail.real_cmd", "a real-robot session: aggregator on mocap poses, topic checks, optional recording"),
    "experiment": ("swarmgail.experiment_cmd", "run the paper's experiment grid on Ray and write its report"),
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


NEGATIVE_VALUE = re.compile(r"^-\.?\d[^\s]*$")
"""A value such as ``-1.2,0.5`` or ``-3``: argparse alone would take ``-1.2,0.5`` for an option."""


def attach_negative_values(argv: list[str]) -> list[str]:
    """``--target -1.2,0.5`` -> ``--target=-1.2,0.5``, so negative coordinates need no ``=``."""
    out: list[str] = []
    for token in argv:
        if out and NEGATIVE_VALUE.match(token) and out[-1].startswith("--") and "=" not in out[-1] and out[-1] != "--":
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(attach_negative_values(argv))
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
