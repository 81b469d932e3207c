"""``swarmgail demo``: run a mission's scripted demonstration through the real nodes and record it.

Starts the simulator, behaviours and aggregator nodes (as ``swarmgail sim`` does, in
their own processes), records every interface topic in this process
(:class:`~swarmgail.bags.recorder_node.BagRecorder`) and plays
``swarm_behaviors.missions.demo_script(mission)`` onto ``/swarm/command`` and
``/swarm/beacons`` at its simulated times (:class:`~swarmgail.script_player_node.ScriptPlayer`).

Timeline, in simulated time, so that the recording is the script's episode:

1. The nodes come up; robots stand still at their spawn (seed ``--seed``) while the
   behaviours node says Stop. The recorder subscribes to every topic.
2. The simulator is paused at clock ``c``; the behaviours node is reset (Stop,
   re-seeded) and so is the aggregator, whose first tick is then the next sensor
   set. The episode starts at ``t0 = c + physics_dt`` (the spawn state: the step
   from ``c`` holds the zero command); the session (with ``episode_start = t0`` and
   the script) is handed to the recorder, whose first message it becomes.
3. An event at script time ``t`` is sent while the simulator is paused at
   ``t0 + t - physics_dt`` and acknowledged on ``/swarm/command_status`` before it
   resumes, so the behaviours node applies it from its tick at ``t0 + t``, the
   physics step the in-process ``rollout_script`` applies it to. Before each later
   event the simulator slows down to ``SLOW_RATE`` so the pause lands on that step.
4. At ``t0 + duration`` the simulator is paused, the last messages are collected
   and the bag is closed.

The simulator runs ``--rate-factor`` times faster than real time (default 4).
Exit status 0 on a complete bag, 2 on bad arguments, 1 when the system fails
(a node dies, a step times out, an event is rejected, Ctrl-C).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from swarmgail import ARENA_DIR
from swarmgail.bags.errors import BagError

DEFAULT_RATE = 4.0
SLOW_RATE = 0.5
"""Rate factor while approaching a later event (a physics step every 0.2 wall s at 0.1 s steps)."""
SLOW_LEAD = 1.0
"""Simulated seconds before a later event at which the simulator slows down."""
SETTLE = 0.3
"""Wall seconds to let messages in flight arrive after a pause."""


class DemoError(RuntimeError):
    """The demonstration could not be recorded; the message says which step failed."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from swarm_sim_node.missions import MISSIONS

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


def prepare(args: argparse.Namespace):
    """Validate the arguments: (script, arena path, arena JSON, node parameters, duration); ValueError naming the problem."""
    from swarm_behaviors.missions import demo_script
    from swarmgail import sim_cmd
    from swarmgail.bags.session import read_arena_file

    if args.out.exists():
        raise ValueError(f"{args.out} exists already; choose another --out or remove it")
    if not 1 <= args.robots <= 1000:
        raise ValueError(f"--robots must be in [1, 1000], got {args.robots}")
    if not 0 <= args.seed < 2 ** 31:
        raise ValueError(f"--seed must be in [0, 2**31), got {args.seed}")
    if not (args.rate_factor >= 0 and args.rate_factor < float("inf")):
        raise ValueError(f"--rate-factor must be a finite number >= 0, got {args.rate_factor}")
    script = demo_script(args.mission, n_robots=args.robots)
    duration = script.duration if args.duration is None else args.duration
    arena_path = (ARENA_DIR / f"{args.mission}.json").resolve()
    arena = read_arena_file(arena_path)
    from swarm_sim_node.arena import parse_arena

    parsed = parse_arena(arena)
    parsed.check_capacity(args.robots)
    script.validate(n_robots=args.robots, bounds=parsed.bounds)
    sim_args = argparse.Namespace(robots=args.robots, seed=args.seed, rate_factor=float(args.rate_factor))
    params = sim_cmd.parameters(sim_args, arena_path, args.mission)
    cp = float(params["feature_aggregator"].get("control_period", 1.0))
    steps = round(duration / cp)
    if steps < 1 or abs(steps * cp - duration) > 1e-6:
        raise ValueError(f"--duration {duration} s must be a positive multiple of the control period {cp} s")
    return script, arena_path, arena, params, duration


def run(args: argparse.Namespace) -> int:
    from swarm_behaviors.commands import CommandError
    from swarmgail.node_params import ConfigError, write_params_file
    from swarmgail.orchestrator import Supervisor, install_stop_handlers, restore_handlers
    from swarmgail.ros_env import describe
    from swarmgail.sim_cmd import NODES

    try:
        script, arena_path, arena, params, duration = prepare(args)
    except (ValueError, ConfigError, BagError, CommandError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(43 + os.getpid() % 57))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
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
        info = record_demo(args, script=script, arena=arena, params=params, duration=duration,
                           supervisor=supervisor, stop_request=stop_request)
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


def record_demo(args, *, script, arena: dict, params: dict, duration: float, supervisor, stop_request) -> str:
    """Play and record the demonstration on the running nodes; returns a one-line summary."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from gail_trainer.rollouts import rollout_script
    from swarm_sim_node.arena import parse_arena
    from swarmgail.bags.info import bag_info
    from swarmgail.bags.recorder_node import BagRecorder, spin_recorder
    from swarmgail.bags.session import EPISODE_START_KEY, Session
    from swarmgail.script_player_node import ScriptPlayer

    dt = float(params["swarm_sim"].get("physics_dt", 0.1))
    cp = float(params["feature_aggregator"].get("control_period", 1.0))
    dt_ns = int(round(dt * 1e9))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        executor = SingleThreadedExecutor()
        player = ScriptPlayer()
        recorder = BagRecorder(out=args.out, clock="sim", n_robots=args.robots, scan=args.scan,
                               session_timeout=1e9, keep_early=False)
        executor.add_node(player)
        executor.add_node(recorder)

        def spin_until(done, what: str, timeout: float = args.timeout) -> None:
            deadline = time.monotonic() + timeout
            while not done():
                if stop_request:
                    raise DemoError("interrupted; the demonstration was not recorded completely")
                dead = supervisor.exited()
                if dead is not None:
                    raise DemoError(f"node {dead.name} exited while {what}; last lines of its log:\n"
                                    f"{dead.log_tail()}")
                if recorder.error:
                    raise DemoError(f"recorder: {recorder.error}")
                if time.monotonic() > deadline:
                    raise DemoError(f"timed out after {timeout:g} s {what}")
                executor.spin_once(timeout_sec=0.005)

        def wait(future, what: str):
            spin_until(future.done, what)
            result = future.result()
            if hasattr(result, "success") and not result.success:
                raise DemoError(f"{what}: {result.message}")
            return result

        def settle(seconds: float = SETTLE) -> None:
            end = time.monotonic() + seconds
            spin_until(lambda: time.monotonic() >= end, "settling")

        def pause_at(target_ns: int, slow: bool) -> None:
            if slow and (args.rate_factor == 0 or args.rate_factor > SLOW_RATE):
                spin_until(lambda: player.clock_ns >= target_ns - int(SLOW_LEAD * 1e9), "approaching an event")
                wait(player.set_rate_factor(SLOW_RATE), "slowing the simulator down")
            spin_until(lambda: player.clock_ns >= target_ns, "approaching an event")
            wait(player.call("pause"), "pausing the simulator")
            settle()
            if player.clock_ns != target_ns:
                print(f"swarmgail demo: warning: paused at {player.clock_ns * 1e-9:.3f} s instead of "
                      f"{target_ns * 1e-9:.3f} s; the bag records the late event as it happened", file=sys.stderr)

        def send(events) -> None:
            for event in events:  # one at a time, so the behaviours node applies them in the script's order
                first = len(player.statuses)
                player.send(event)
                spin_until(lambda: len(player.statuses) > first, "waiting for /swarm/command_status")
                status = player.statuses[first]
                if status.get("status") != "accepted":
                    raise DemoError(f"the behaviours node rejected the {event.kind} at {event.time:g} s: "
                                    f"{status.get('reason', status)}")

        spin_until(lambda: player.ready() and recorder.matched() and recorder.sim_time_ns is not None,
                   "starting the nodes")
        wait(player.call("pause"), "pausing the simulator")
        settle()
        wait(player.call("reset_behaviors"), "resetting the behaviours")
        wait(player.call("reset_features"), "resetting the feature aggregator")
        t0 = player.clock_ns + dt_ns
        session = Session(mission=args.mission, arena=arena, n_robots=args.robots, control_period=cp,
                          physics_dt=dt, seed=args.seed, clock="sim", source="demo", duration=duration,
                          extra={EPISODE_START_KEY: t0 * 1e-9, "script": script.to_dict(),
                                 "rate_factor": args.rate_factor})
        recorder.provide_session(session)
        spin_until(recorder.ready, "starting the recording")

        groups: dict[float, list] = {}
        for event in script.events:
            if event.time < duration:
                groups.setdefault(event.time, []).append(event)
        for k, (when, events) in enumerate(sorted(groups.items())):
            target = t0 + int(round(when * 1e9)) - dt_ns
            if k or player.clock_ns != target:
                pause_at(target, slow=True)
            send(events)
            if args.rate_factor == 0 or args.rate_factor > SLOW_RATE:
                wait(player.set_rate_factor(args.rate_factor), "restoring the rate factor")
            wait(player.call("resume"), "resuming the simulator")
        end = t0 + int(round(duration * 1e9))
        spin_until(lambda: player.clock_ns >= end, "running the episode", timeout=args.timeout + duration * 10)
        wait(player.call("pause"), "pausing the simulator at the end")
        settle(2 * SETTLE)
        recorder.finished = True
        info = spin_recorder(recorder, executor)
    finally:
        rclpy.try_shutdown()
    summary = bag_info(args.out, mission=args.mission)
    reference = rollout_script(script, arena=parse_arena(arena), n_envs=1, n_robots=args.robots, seeds=args.seed,
                               duration=duration, control_period=cp, physics_dt=dt)
    problems = f"; problems: {'; '.join(summary.problems)}" if summary.problems else ""
    return (f"wrote {args.out}: {info['message_count']} messages, episode {duration:g} s, return "
            f"{summary.return_:.4g} (in-process replay of the script with seed {args.seed}: "
            f"{float(reference.returns[0]):.4g}){problems}")
