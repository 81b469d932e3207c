"""``swarmgail demo``: run a mission's scripted demonstration through the real nodes and record it.

Starts the simulator, behaviours and aggregator nodes (as ``swarmgail sim`` does, in
their own processes), then :func:`swarm_bags.demo_recording.record_demo` records every
interface topic in this process (:class:`~swarm_bags.recorder_node.BagRecorder`) and plays
``swarm_behaviors.missions.demo_script(mission)`` onto ``/swarm/command`` and
``/swarm/beacons`` at its simulated times (:class:`~swarm_bags.script_player_node.ScriptPlayer`).

The timeline (in simulated time, so that the recording is the script's episode) is
described in :mod:`swarm_bags.demo_recording`.

The simulator runs ``--rate-factor`` times faster than real time (default 4). Before
it starts its nodes it listens to the ROS domain for a few seconds and refuses to run
where another simulator or swarm already runs (its services and clock would be this
run's: :func:`swarm_interface.domain.refuse_busy_domain`). While it runs it prints the
episode time, messages and bytes written every ``--progress-period`` seconds.
Exit status 0 on a complete bag, 2 on bad arguments, 1 when the system fails
(a busy domain, a node dies, a step times out, an event is rejected, the bag has
problems, Ctrl-C).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

from swarm_bags.errors import BagError
from swarm_interface.workspace import ARENA_DIR

DEFAULT_RATE = 4.0
DEMO_MAX_LATENCY = 30.0
"""Seconds of simulated time the aggregator waits for a lagging pose/odom stream during a demo."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from swarm_robot.missions import MISSIONS

    parser.add_argument("--mission", required=True, choices=MISSIONS, help="mission whose scripted demo to run")
    parser.add_argument("--out", required=True, type=Path, help="bag directory to create, e.g. bags/foraging")
    parser.add_argument("--seed", type=int, default=0, help="spawn and behaviour seed (default 0)")
    parser.add_argument("--robots", type=int, default=3, help="number of robots (default 3)")
    parser.add_argument("--duration", type=float, default=None, help="episode length in s (default: the script's, 51)")
    parser.add_argument("--rate-factor", type=float, default=DEFAULT_RATE,
                        help=f"simulated seconds per wall second; 0 = as fast as possible (default {DEFAULT_RATE:g})")
    parser.add_argument("--scan", action="store_true", help="also record /robot_i/scan (large)")
    parser.add_argument("--timeout", type=float, default=90.0, help="wall seconds allowed for any one step")
    parser.add_argument("--log-dir", type=Path, default=None, help="keep the node logs here (default: temporary)")
    parser.add_argument("--progress-period", type=float, default=5.0,
                        help="wall seconds between progress lines (default 5)")


def prepare(args: argparse.Namespace):
    """Validate the arguments: (script, arena path, arena JSON, node parameters, duration); ValueError naming the
    problem."""
    from swarm_bags.session import read_arena_file
    from swarm_behaviors.missions import demo_script
    from swarmgail import sim_cmd

    if args.out.exists():
        raise ValueError(f"{args.out} exists already; choose another --out or remove it")
    if not 1 <= args.robots <= 1000:
        raise ValueError(f"--robots must be in [1, 1000], got {args.robots}")
    if not 0 <= args.seed < 2 ** 31:
        raise ValueError(f"--seed must be in [0, 2**31), got {args.seed}")
    if not (args.rate_factor >= 0 and args.rate_factor < float("inf")):
        raise ValueError(f"--rate-factor must be a finite number >= 0, got {args.rate_factor}")
    if not args.progress_period > 0:
        raise ValueError(f"--progress-period must be positive, got {args.progress_period}")
    script = demo_script(args.mission, n_robots=args.robots)
    duration = script.duration if args.duration is None else args.duration
    arena_path = (ARENA_DIR / f"{args.mission}.json").resolve()
    arena = read_arena_file(arena_path)
    from swarm_robot.arena import parse_arena

    parsed = parse_arena(arena)
    parsed.check_capacity(args.robots)
    script.validate(n_robots=args.robots, bounds=parsed.bounds)
    sim_args = argparse.Namespace(robots=args.robots, seed=args.seed, rate_factor=float(args.rate_factor))
    params = sim_cmd.parameters(sim_args, arena_path, args.mission)
    # A recording is judged afterwards, not steered live: the aggregator waits for every stream
    # of a tick rather than using stale values when a loaded machine delays one.
    params["feature_aggregator"]["max_latency"] = max(float(params["feature_aggregator"].get("max_latency", 0.5)),
                                                      DEMO_MAX_LATENCY)
    cp = float(params["feature_aggregator"].get("control_period", 1.0))
    steps = round(duration / cp)
    if steps < 1 or abs(steps * cp - duration) > 1e-6:
        raise ValueError(f"--duration {duration} s must be a positive multiple of the control period {cp} s")
    return script, arena_path, arena, params, duration


def run(args: argparse.Namespace) -> int:
    from swarm_bags.demo_recording import DemoError, record_demo
    from swarm_behaviors.commands import CommandError
    from swarm_interface.domain import DomainBusy, refuse_busy_domain
    from swarmgail.node_params import ConfigError, write_params_file
    from swarmgail.orchestrator import Supervisor, install_stop_handlers, restore_handlers
    from swarmgail.ros_env import EXPORTED, apply_ros_defaults, describe
    from swarmgail.sim_cmd import NODES

    try:
        script, arena_path, arena, params, duration = prepare(args)
    except (ValueError, ConfigError, BagError, CommandError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env = apply_ros_defaults(dict(os.environ), domain_id=str(43 + os.getpid() % 57))
    os.environ.update({k: env[k] for k in EXPORTED if k in env})
    print(f"swarmgail demo: checking that ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} is free ...", flush=True)
    try:
        refuse_busy_domain(starting="swarmgail demo", services=[f"/{n.name}/{s}" for n, s in zip(
            NODES, ("pause", "reset", "reset"))])
    except DomainBusy as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    own_log_dir = args.log_dir is None
    log_dir = Path(tempfile.mkdtemp(prefix="swarmgail-demo-")) if own_log_dir else args.log_dir
    log_dir.mkdir(parents=True, exist_ok=True)
    supervisor = Supervisor(NODES, params_file=write_params_file(params, log_dir / "params.yaml"), log_dir=log_dir,
                            env=env)
    stop_request: list[int] = []
    previous = install_stop_handlers(stop_request.append)
    print(f"swarmgail demo: {args.mission}, {args.robots} robots, seed {args.seed}, {duration:g} s at rate factor "
          f"{args.rate_factor or 'unbounded'}; {describe(env)}", flush=True)
    try:
        supervisor.start()
        info = record_demo(out=args.out, mission=args.mission, n_robots=args.robots, seed=args.seed, script=script,
                           arena=arena, params=params, duration=duration, rate_factor=args.rate_factor,
                           timeout=args.timeout, scan=args.scan, node_exited=supervisor.exited,
                           stop_request=stop_request, progress_period=args.progress_period,
                           progress=lambda text: print(f"swarmgail demo: {text}", flush=True))
    except (DemoError, BagError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        print(f"swarmgail demo: node logs kept in {log_dir}", file=sys.stderr)
        return 1
    finally:
        supervisor.stop()
        restore_handlers(previous)
    if own_log_dir:
        shutil.rmtree(log_dir, ignore_errors=True)
    print(info)
    return 0
