"""Record a scripted demonstration on running nodes: the player and the recorder in one process.

``swarmgail demo`` starts the simulator, behaviours and aggregator nodes (as
``swarmgail sim`` does, in their own processes) and calls :func:`record_demo`, which
records every interface topic in this process
(:class:`~swarm_bags.recorder_node.BagRecorder`) and plays
``swarm_behaviors.missions.demo_script(mission)`` onto ``/swarm/command`` and
``/swarm/beacons`` at its simulated times (:class:`~swarm_bags.script_player_node.ScriptPlayer`).

Timeline, in simulated time, so that the recording is the script's episode:

1. The nodes come up; robots stand still at their spawn (seed ``--seed``) while the
   behaviours node says Stop. The recorder subscribes to every topic.
2. The simulator is paused at clock ``c``; the behaviours node is reset (Stop,
   re-seeded) and so is the aggregator, with its first tick fixed at ``t0`` (messages
   of the old episode that arrive late are ignored). The episode starts at
   ``t0 = c + physics_dt`` (the spawn state: the step from ``c`` holds the zero
   command); the session (with ``episode_start = t0`` and
   the script) is handed to the recorder, whose first message it becomes.
3. An event at script time ``t`` is sent while the simulator is paused at
   ``t0 + t - physics_dt`` and acknowledged on ``/swarm/command_status`` before it
   resumes, so the behaviours node applies it from its tick at ``t0 + t``, the
   physics step the in-process ``rollout_script`` applies it to. Before each later
   event the simulator slows down to ``SLOW_RATE`` so the pause lands on that step.
4. At ``t0 + duration`` the simulator is paused, the last messages are collected
   and the bag is closed. A bag with problems (:func:`swarm_bags.info.bag_info`) fails
   the demonstration.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

SLOW_RATE = 0.5
"""Rate factor while approaching a later event (a physics step every 0.2 wall s at 0.1 s steps)."""
SLOW_LEAD = 1.0
"""Simulated seconds before a later event at which the simulator slows down."""
SETTLE = 0.3
"""Wall seconds to let messages in flight arrive after a pause."""


class DemoError(RuntimeError):
    """The demonstration could not be recorded; the message says which step failed."""


def record_demo(*, out: Path, mission: str, n_robots: int, seed: int, script, arena: dict, params: dict,
                duration: float, rate_factor: float, timeout: float, scan: bool = False,
                node_exited: Callable[[], object | None] = lambda: None,
                stop_request: list | None = None, progress: Callable[[str], None] | None = None,
                progress_period: float = 5.0) -> str:
    """Play ``script`` on the running nodes and record it into the bag ``out``; a one-line summary.

    Args:
        arena: the arena JSON object the simulator runs; params: ``{node: {parameter: value}}``
            of the running nodes (physics_dt, control_period); duration: episode length (s);
        rate_factor: simulated seconds per wall second between events (0 = unbounded);
        timeout: wall seconds allowed for any one step.
        node_exited: returns a dead node (with ``name`` and ``log_tail()``) or None;
        stop_request: a list that becomes non-empty when the user asks to stop.
        progress: called every ``progress_period`` wall seconds with the episode time and
            what the recorder has written.
    Raises :class:`DemoError` naming the step that failed, or the problems of the bag written.
    """
    stop_request = [] if stop_request is None else stop_request
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from swarm_interface import topics as T
    from swarm_interface.tap import spin_once_with_tap
    from swarm_robot.arena import parse_arena

    from .info import bag_info
    from .recorder_node import BagRecorder, ProgressTicker, spin_recorder
    from .rollout import rollout_script
    from .script_player_node import ScriptPlayer
    from .session import EPISODE_START_KEY, Session

    dt = float(params["swarm_sim"].get("physics_dt", 0.1))
    cp = float(params["feature_aggregator"].get("control_period", 1.0))
    dt_ns = int(round(dt * 1e9))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        executor = SingleThreadedExecutor()
        player = ScriptPlayer()
        recorder = BagRecorder(out=out, clock="sim", n_robots=n_robots, scan=scan,
                               session_timeout=1e9, keep_early=False)
        executor.add_node(player)
        executor.add_node(recorder)

        ticker = ProgressTicker(progress, progress_period)
        episode_start: list[int] = []

        def state(what: str) -> str:
            if not episode_start or player.clock_ns is None:
                return what
            elapsed = max(player.clock_ns - episode_start[0], 0) * 1e-9
            return f"episode {elapsed:.1f} / {duration:g} s; {recorder.progress()}"

        def spin_until(done, what: str, timeout: float = timeout) -> None:
            deadline = time.monotonic() + timeout
            while not done():
                ticker.tick(lambda: state(what))
                if stop_request:
                    raise DemoError("interrupted; the demonstration was not recorded completely")
                dead = node_exited()
                if dead is not None:
                    raise DemoError(f"node {dead.name} exited while {what}; last lines of its log:\n"
                                    f"{dead.log_tail()}")
                if recorder.error:
                    raise DemoError(f"recorder: {recorder.error}")
                if time.monotonic() > deadline:
                    raise DemoError(f"timed out after {timeout:g} s {what}")
                spin_once_with_tap(executor, recorder.tap, 0.005)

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
            if slow and (rate_factor == 0 or rate_factor > SLOW_RATE):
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
                spin_until(lambda first=first: len(player.statuses) > first, "waiting for /swarm/command_status")
                status = player.statuses[first]
                if status.get("status") != "accepted":
                    raise DemoError(f"the behaviours node rejected the {event.kind} at {event.time:g} s: "
                                    f"{status.get('reason', status)}")

        spin_until(lambda: player.ready() and recorder.matched() and recorder.sim_time_ns is not None,
                   "starting the nodes")
        clocks = player.count_publishers(T.CLOCK)
        if clocks > 1:  # a simulator the start-up survey did not see yet: its services would answer too
            raise DemoError(f"{clocks} simulators publish {T.CLOCK} in this ROS domain; another one is running, "
                            f"stop it or use another ROS_DOMAIN_ID (nothing was paused or reset)")
        wait(player.call("pause"), "pausing the simulator")
        settle()
        wait(player.call("reset_behaviors"), "resetting the behaviours")
        t0 = player.clock_ns + dt_ns
        for result in wait(player.set_episode_start(t0), "setting the aggregator's episode start").results:
            if not result.successful:
                raise DemoError(f"setting the aggregator's episode start: {result.reason}")
        wait(player.call("reset_features"), "resetting the feature aggregator")
        session = Session(mission=mission, arena=arena, n_robots=n_robots, control_period=cp,
                          physics_dt=dt, seed=seed, clock="sim", source="demo", duration=duration,
                          extra={EPISODE_START_KEY: t0 * 1e-9, "script": script.to_dict(),
                                 "rate_factor": rate_factor})
        recorder.provide_session(session)
        episode_start.append(t0)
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
            if rate_factor == 0 or rate_factor > SLOW_RATE:
                wait(player.set_rate_factor(rate_factor), "restoring the rate factor")
            wait(player.call("resume"), "resuming the simulator")
        end = t0 + int(round(duration * 1e9))
        spin_until(lambda: player.clock_ns >= end, "running the episode", timeout=timeout + duration * 10)
        wait(player.call("pause"), "pausing the simulator at the end")
        settle(2 * SETTLE)
        recorder.finished = True
        info = spin_recorder(recorder, executor)
    finally:
        rclpy.try_shutdown()
    summary = bag_info(out, mission=mission)
    reference = rollout_script(script, arena=parse_arena(arena), n_envs=1, n_robots=n_robots, seeds=seed,
                               duration=duration, control_period=cp, physics_dt=dt)
    text = (f"wrote {out}: {info['message_count']} messages, episode {duration:g} s, return "
            f"{summary.return_:.4g} (in-process replay of the script with seed {seed}: "
            f"{float(reference.returns[0]):.4g})")
    if summary.problems:
        raise DemoError(f"{text}, but the bag has problems: {'; '.join(summary.problems)}")
    return text
