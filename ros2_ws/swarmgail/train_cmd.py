"""``swarmgail train gail|ppo``: train a policy by GAIL from demonstration bags, or by PPO on the mission reward.

Examples::

    swarmgail train gail --mission aggregation --demos bags/aggregation/demo --out runs/agg_human
    swarmgail train ppo --mission aggregation --out runs/agg_ppo
    swarmgail train gail --mission aggregation --demos runs/agg_ppo/demos/rollout_0 --out runs/agg_from_ppo
    swarmgail train ppo --mission full_speed --out runs/fs --sim ros --launch-sim-nodes 2

Restarting the same command after an interruption resumes the run from its last
snapshot, exactly as if it had not been interrupted. ``train gail`` takes the robots,
control period, physics step and arena from the demonstration bags unless given; an
option that contradicts a bag, or bags that contradict each other, are refused.
``--launch-sim-nodes K`` starts K local lock-step nodes (localhost discovery
and the loopback-only FastDDS profile of :mod:`swarmgail.ros_env`, in the user's
ROS_DOMAIN_ID); it exits 1 when nodes of their names already run in the domain, and the
nodes die with the trainer. Every option is a field of ``gail_trainer.config.TrainConfig``, saved in
``runs/NAME/config.json``. A failed write (a full disk) ends the command with exit status 1 and one
line naming the file, the error and the checkpoint the run is resumable from; every file of the run
is written atomically, so none is left half-written.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import sys

from gail_trainer.config import add_config_arguments, config_from_args, explicit_fields
from gail_trainer.demonstrations import fit_to_demonstrations
from gail_trainer.run_files import RunConflict, RunFiles, failure_line
from swarm_interface.atomic import WriteError
from swarm_interface.workspace import REPO_ROOT


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="algo_command", required=True, metavar="ALGO")
    for algo, text in (("gail", "imitate demonstration bags (GAIL with a swarm-level discriminator)"),
                       ("ppo", "maximise the mission reward (PPO baseline); its rollouts become demonstration bags")):
        p = sub.add_parser(algo, help=text, description=text)
        add_config_arguments(p, algo=algo)
        p.add_argument("--overwrite", action="store_true", help="delete an existing, different run in --out first")
        p.add_argument("--launch-sim-nodes", type=int, default=0, metavar="K",
                       help="with --sim ros: start K local lock-step simulator nodes sharing --envs (default: use "
                            "running nodes named by --sim-nodes)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from gail_trainer.lockstep_launch import lockstep_nodes
    from gail_trainer.swarm_task import default_arena_path
    from gail_trainer.train import train
    from swarm_interface.domain import DomainBusy
    from swarmgail.ros_env import apply_ros_defaults

    try:
        cfg = config_from_args(args)
    except ValueError as exc:
        print(f"swarmgail train {args.algo}: {exc}", file=sys.stderr)
        return 2
    try:
        cfg = fit_to_demonstrations(cfg, given=explicit_fields(args))
    except (FileNotFoundError, ValueError) as exc:
        print(f"swarmgail train {cfg.algo}: {exc}", file=sys.stderr)
        return 1
    launch = args.launch_sim_nodes
    if launch and cfg.sim != "ros":
        print("swarmgail train: --launch-sim-nodes needs --sim ros", file=sys.stderr)
        return 2
    if launch and not 1 <= launch <= cfg.envs:
        print(f"swarmgail train: --launch-sim-nodes must be in [1, --envs={cfg.envs}]", file=sys.stderr)
        return 2
    if launch:  # local nodes only: localhost discovery and the loopback-only profile, in the user's domain
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        apply_ros_defaults(os.environ, domain_id=os.environ.get("ROS_DOMAIN_ID", "0"))
    with contextlib.ExitStack() as stack:
        if launch:
            shards = [cfg.envs // launch + (k < cfg.envs % launch) for k in range(launch)]
            try:
                names = stack.enter_context(lockstep_nodes(
                    shards, robots=cfg.robots, arena_file=cfg.arena or default_arena_path(cfg.mission),
                    physics_dt=cfg.physics_dt, control_period=cfg.control_period,
                    protection=cfg.protection))
            except DomainBusy as exc:
                print(f"swarmgail train {cfg.algo}: {exc}", file=sys.stderr)
                return 1
            cfg.sim_nodes = tuple(names)
        try:
            policy = train(cfg, overwrite=args.overwrite, progress=not args.no_progress)
        except WriteError as exc:
            print(f"swarmgail train {cfg.algo}: {failure_line(RunFiles(cfg.out), exc)}", file=sys.stderr)
            return 1
        except (RunConflict, FileNotFoundError, ValueError, TimeoutError) as exc:
            print(f"swarmgail train {cfg.algo}: {exc}", file=sys.stderr)
            return 1
        except OSError as exc:  # a writer outside swarm_interface.atomic (TensorBoard's, a bag's)
            print(f"swarmgail train {cfg.algo}: {failure_line(RunFiles(cfg.out), exc)}", file=sys.stderr)
            return 1
    print(f"final policy: {_shown(policy)}")
    return 0


def _shown(path) -> str:
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)
