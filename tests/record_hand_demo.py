"""Record the shipped hand demonstration of Aggregation through the browser tool.

    .venv/bin/python tests/record_hand_demo.py --out bags/aggregation/hand

Runs :func:`ui_browser.record_hand_aggregation` (the procedure ``tests/test_ui_hand_demo.py``
tests): ``swarmgail sim --mission aggregation --robots 3 --rate-factor 3 --seed 3`` with its
page in headless chromium, Record, ``a``, ``c``, a click on the arena centre, Stop after 55 s
of simulated time. It runs in its own ROS domain (``--domain-id``, default 77) with
localhost-only discovery, then prints the bag's duration and its re-executed return over 5
rollouts against standing still on the same seeds.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, type=Path, help="bag directory to create (must not exist)")
    parser.add_argument("--domain-id", type=int, default=77, help="ROS_DOMAIN_ID to run in (default 77)")
    parser.add_argument("--rate-factor", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args(argv)
    out = args.out.resolve()
    if out.exists():
        parser.error(f"{args.out} exists already; remove it first")
    # before anything starts a ROS context or a node: our own, localhost-only domain
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

    from ui_browser import record_hand_aggregation

    from swarm_bags.reader import read_bag
    from swarm_bags.rollout import rollout_script
    from swarm_bags.trajectories import bag_rollout
    from swarm_behaviors.commands import Command
    from swarm_behaviors.script import DemoScript, ScriptEvent

    hand = record_hand_aggregation(out.parent, out.name, rate_factor=args.rate_factor, seed=args.seed)
    bag = read_bag(hand.path)
    duration = (bag.end_time() - bag.start_time()) * 1e-9
    demo = bag_rollout(hand.path, n_rollouts=5, duration=51.0)
    stop = DemoScript(events=(ScriptEvent(0.0, Command(behavior="stop", robots=None)),),
                      mission=bag.session.mission, duration=51.0)
    still = rollout_script(stop, arena=bag.session.arena_object(), n_envs=5, n_robots=bag.session.n_robots,
                           seeds=list(demo.seeds), duration=51.0, control_period=bag.session.control_period,
                           physics_dt=bag.session.physics_dt)
    print(f"wrote {hand.path}: {duration:.1f} s, {bag.session.mission}, {bag.session.n_robots} robots, "
          f"seed {bag.session.seed}; command {hand.command}")
    print(f"re-executed return over seeds {list(demo.seeds)}: mean {demo.returns.mean():.1f} "
          f"{demo.returns.round(1).tolist()}; standing still {still.returns.mean():.1f} "
          f"{still.returns.round(1).tolist()}; {hand.wall_seconds:.0f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
