"""Console script ``gail_trainer``: the trainer as a ROS 2 node driving lock-step simulator nodes.

``gail_trainer gail|ppo --mission M --out runs/NAME [...] [--ros-args ...]`` trains
exactly as ``swarmgail train ... --sim ros``; the node itself is
:class:`gail_trainer.lockstep_client.GailTrainerNode`.
"""
from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from .config import add_config_arguments, config_from_args, explicit_fields
from .demonstrations import fit_to_demonstrations
from .lockstep_client import NODE_NAME
from .run_files import RunFiles, failure_line
from .train import train


def main(args=None) -> int:
    """``gail_trainer gail|ppo --mission M --out runs/NAME [...]``: train with --sim ros."""
    argv = rclpy.utilities.remove_ros_args(sys.argv if args is None else args)[1:]
    parser = argparse.ArgumentParser(prog=NODE_NAME, description=main.__doc__)
    sub = parser.add_subparsers(dest="algo", required=True)
    for algo in ("gail", "ppo"):
        p = sub.add_parser(algo)
        add_config_arguments(p, algo=algo)
        p.add_argument("--overwrite", action="store_true", help="delete a different run in --out first")
    ns = parser.parse_args(argv)
    ns.sim = "ros"
    try:
        cfg = fit_to_demonstrations(config_from_args(ns), given=explicit_fields(ns))
    except (FileNotFoundError, ValueError) as exc:
        parser.error(str(exc))
    try:
        with rclpy.init(args=args):
            train(cfg, overwrite=ns.overwrite)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    except OSError as exc:  # a failed write (a full disk): one line, the run stays resumable
        print(f"{NODE_NAME}: {failure_line(RunFiles(cfg.out), exc)}", file=sys.stderr)
        return 1
    return 0
