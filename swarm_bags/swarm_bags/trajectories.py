"""A demonstration bag becomes per-robot feature-action trajectories at the control period.

Two paths, both returning :class:`gail_trainer.rollouts.Rollout` arrays (so the
trainer's ``gail_trainer.demonstrations.from_rollout`` takes either) and, as
``imitation`` trajectories, one :class:`~imitation.data.types.TrajectoryWithRew` per
robot per rollout (``terminal=True``) whose observation is the joint vector of
:mod:`feature_aggregator.joint_obs` (the robot's 10 local values, then the 23 swarm
features and the episode time: 34 values per control step) and whose action is the robot's mean (v m/s,
w rad/s) command over the control period (physical units, not normalised).

Re-execution (:func:`bag_rollout`, :func:`bag_rollouts`): the accepted
``/swarm/command`` and ``/swarm/beacons`` messages with their times since the
episode start (plus one physics step: see :func:`bag_script`) become a :class:`~swarm_behaviors.script.DemoScript`
(:func:`bag_script`), which ``swarm_bags.rollout.rollout_script`` runs in the
fast in-process simulator with new seeds; seed ``s`` gives env seeds ``s, s+1, ...``
and defaults to the session's seed. This path is exact: the same bag and seed give
bit-identical arrays to running the same script in-process with that seed, and
rollout 0 with the session's seed re-creates the recorded run's spawn.

Recorded topics (:func:`recorded_rollout`, :func:`bag_trajectories`): the run as it
happened over DDS, sampled at ``t_k = episode_start + k * control_period``:
positions and headings from the ``/vicon`` poses stamped ``t_k``, speed from the
odometry stamped ``t_k``, the 5 lidar sectors from all robots' poses with the
engine's own sensor code (``SwarmSim.set_state`` then ``observe()``), ground colour
looked up in the session's arena at those poses (as the simulator computes its
``/robot_i/ground_color`` and the aggregator reads colours by default; a real robot has
no colour topic), bumper = any contact reported in the period, features = the last
``/swarm/features`` message received by ``t_k`` + half a control period, reward of
step k = the ``/swarm/reward`` message of ``t_{k+1}``, and the action = the
zero-order-hold mean over the period's physics steps of the robot's last received
``cmd_vel`` (clamped to the robot's limits, as the simulator applies it). Messages
without a header stamp are placed by their log time (the recorder's clock when they
arrived), so a node that lags by a physics step shifts that value by one step: the
real-time DDS system is not bit-deterministic, and this path reproduces what the
nodes published within that tolerance, not bit for bit.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from imitation.data.types import TrajectoryWithRew

from feature_aggregator.joint_obs import joint_obs
from swarm_behaviors.commands import CommandError, parse_beacons, parse_command
from swarm_behaviors.script import DemoScript, ScriptEvent
from swarm_interface import topics as T
from swarm_interface.ros_messages import quaternion_to_yaw
from swarm_robot.robot_model import clamp_action
from swarm_sim_node.engine import SwarmSim

from .errors import BagError
from .reader import Bag, read_bag
from .rollout import Rollout, rollout_script
from .session import EPISODE_START_KEY

# ----------------------------------------------------------------- loading

def load_demonstration(path: str | Path | Bag, *, mission: str | None = None, topics: bool = False) -> Bag:
    """Read a bag and refuse it (:class:`BagError` naming the problem) if it cannot be a demonstration.

    It must be complete (closed, indexed, undamaged: run ``swarmgail bag recover``
    first), hold a valid session, be of ``mission`` when given, and with ``topics``
    hold every topic the recorded-topic path needs.
    """
    bag = path if isinstance(path, Bag) else read_bag(path)
    if bag.problems:
        more = f" (and {len(bag.problems) - 1} more problems)" if len(bag.problems) > 1 else ""
        raise BagError(f"{bag.name}: {bag.problems[0]}{more}")
    if bag.session is None:
        raise BagError(f"{bag.name}: {bag.session_error}")
    if mission is not None and bag.session.mission != mission:
        raise BagError(f"{bag.name}: recorded mission is {bag.session.mission!r}, not {mission!r}")
    if topics:
        counts = bag.counts()
        missing = [t for t in T.required_topics(bag.session.n_robots) if counts.get(t, 0) == 0]
        if missing:
            raise BagError(f"{bag.name}: missing topics: {', '.join(missing)}")
    return bag


def episode_start_ns(bag: Bag) -> int:
    """Start of the recorded episode in the bag's time base (ns): the session's, else the bag's first message."""
    start = bag.session.extra.get(EPISODE_START_KEY) if bag.session else None
    if start is not None:
        return int(round(float(start) * 1e9))
    return bag.start_time() or 0


# ---------------------------------------------------------- re-execution

def _status_kinds(bag: Bag) -> list[tuple[str, str | None]]:
    """(kind, status) of every readable ``/swarm/command_status`` answer, in order."""
    out = []
    for m in bag.on(T.COMMAND_STATUS):
        try:
            status = json.loads(m.decode().data)
        except (json.JSONDecodeError, BagError):
            continue
        if isinstance(status, dict) and status.get("kind") in ("command", "beacons"):
            out.append((status["kind"], status.get("status")))
    return out


def bag_script(bag: Bag) -> tuple[DemoScript, int]:
    """The script the bag's accepted commands and beacon sets form, and how many messages were dropped.

    A message logged while the clock read ``tau`` reaches the behaviours node between
    two of its ticks, so it first acts at the next tick ``tau + physics_dt``: the event
    time is ``tau + physics_dt - episode start`` in seconds (earlier ones apply at 0).
    When every message has its answer on ``/swarm/command_status`` (matched in order,
    per kind), the answers decide which were accepted and the order in which the
    behaviours node applied them; otherwise messages count in the bag's order and as
    accepted when they parse for this swarm and arena.
    """
    session = bag.session
    arena = session.arena_object()
    start = episode_start_ns(bag) - int(round(session.physics_dt * 1e9))
    sent = [(m, "command" if m.topic == T.COMMAND else "beacons") for m in bag.messages
            if m.topic in (T.COMMAND, T.BEACONS)]
    statuses = _status_kinds(bag)
    by_kind = {k: [m for m, kind in sent if kind == k] for k in ("command", "beacons")}
    if all(sum(1 for kind, _ in statuses if kind == k) == len(by_kind[k]) for k in by_kind):
        queues = {k: iter(v) for k, v in by_kind.items()}
        ordered = [(next(queues[kind]), kind, verdict) for kind, verdict in statuses]
    else:
        ordered = [(m, kind, None) for m, kind in sent]
    events, dropped = [], 0
    for m, kind, verdict in ordered:
        if verdict == "rejected":
            dropped += 1
            continue
        when = max(0.0, round((m.log_time - start) * 1e-9, 9))
        try:
            text = m.decode().data
            if kind == "command":
                event = ScriptEvent(time=when, command=parse_command(text, n_robots=session.n_robots,
                                                                     bounds=arena.bounds))
            else:
                event = ScriptEvent(time=when, beacons=tuple(parse_beacons(text, bounds=arena.bounds)))
        except (CommandError, BagError):
            dropped += 1
            continue
        events.append(event)
    return DemoScript(events=tuple(events), mission=session.mission, duration=_duration(bag)), dropped


def _duration(bag: Bag) -> float:
    """Episode length (s): the session's planned duration, else the recorded span, in whole control periods."""
    s = bag.session
    if s.duration is not None:
        span = s.duration
    else:
        span = ((bag.end_time() or 0) - episode_start_ns(bag)) * 1e-9
    steps = int(np.floor(span / s.control_period + 1e-6))
    if steps < 1:
        raise BagError(f"{bag.name}: the episode lasts {span:.2f} s, less than one control period "
                       f"({s.control_period} s)")
    return steps * s.control_period


def bag_rollout(path: str | Path | Bag, *, n_rollouts: int = 5, seed: int | None = None,
                mission: str | None = None, duration: float | None = None) -> Rollout:
    """Re-execute the bag's commands in ``n_rollouts`` in-process environments (see the module docstring).

    ``seed`` defaults to the session's seed (0 if the bag has none); ``duration`` (s)
    to the recorded episode's length.
    """
    bag = load_demonstration(path, mission=mission)
    if n_rollouts < 1:
        raise ValueError(f"n_rollouts must be >= 1, got {n_rollouts}")
    s = bag.session
    script, _ = bag_script(bag)
    base = seed if seed is not None else (s.seed if s.seed is not None else 0)
    return rollout_script(script, arena=s.arena_object(), n_envs=n_rollouts, n_robots=s.n_robots, seeds=base,
                          duration=duration or script.duration, control_period=s.control_period,
                          physics_dt=s.physics_dt, mission=s.mission)


def rollout_to_trajectories(rollout: Rollout, *, action_map=None) -> list[TrajectoryWithRew]:
    """One trajectory per (rollout, robot), env-major (robot i of rollout e at e*N + i).

    Joint obs (T+1, 34 + K) (time: step x the rollout's control period), acts (T, 2) physical
    (v m/s, w rad/s) or ``action_map(acts)`` (the trainer passes its normalisation), rewards (T,)
    of the robot's env.
    """
    obs, features, acts, rewards = (np.asarray(a) for a in (rollout.obs, rollout.features, rollout.acts,
                                                             rollout.rewards))
    t1, e, n = obs.shape[:3]
    if features.shape[:2] != (t1, e) or acts.shape[:3] != (t1 - 1, e, n) or rewards.shape != (t1 - 1, e):
        raise ValueError(f"rollout arrays disagree: obs {obs.shape}, features {features.shape}, acts {acts.shape}, "
                         f"rewards {rewards.shape} (need (T+1,E,N,10), (T+1,E,23), (T,E,N,2), (T,E))")
    clock = np.arange(t1, dtype=np.float64)[:, None] * float(rollout.control_period)
    joint = joint_obs(obs, features, clock)
    acts = np.asarray(acts if action_map is None else action_map(acts), dtype=np.float32)
    rews = rewards.astype(np.float32)
    return [TrajectoryWithRew(obs=joint[:, k, i], acts=acts[:, k, i], infos=None, terminal=True, rews=rews[:, k])
            for k in range(e) for i in range(n)]


def bag_rollouts(path: str | Path | Bag, *, n_rollouts: int = 5, seed: int | None = None,
                 mission: str | None = None) -> list[TrajectoryWithRew]:
    """The paper's rollouts of one demonstration: ``n_rollouts`` x robots trajectories (re-execution path)."""
    return rollout_to_trajectories(bag_rollout(path, n_rollouts=n_rollouts, seed=seed, mission=mission))


# ------------------------------------------------------- recorded topics

def _stamped(bag: Bag, topic: str, grid: np.ndarray, tol: int, read) -> np.ndarray:
    """Values (K, ...) of the messages of ``topic`` whose header stamp is within ``tol`` ns of each grid time."""
    msgs = [m.decode() for m in bag.on(topic)]
    stamps = np.array([msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for msg in msgs], dtype=np.int64)
    if len(stamps) == 0:
        raise BagError(f"{bag.name}: no messages on {topic}")
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    idx = np.clip(np.searchsorted(stamps, grid), 1, len(stamps) - 1) if len(stamps) > 1 else np.zeros(len(grid), int)
    if len(stamps) > 1:
        idx = np.where(np.abs(stamps[idx - 1] - grid) <= np.abs(stamps[idx] - grid), idx - 1, idx)
    far = np.abs(stamps[idx] - grid) > tol
    if far.any():
        k = int(np.flatnonzero(far)[0])
        raise BagError(f"{bag.name}: {topic} has no message stamped {grid[k] * 1e-9:.3f} s "
                       f"(nearest {stamps[idx[k]] * 1e-9:.3f} s)")
    return np.array([read(msgs[order[i]]) for i in idx])


def _logged(bag: Bag, topic: str, read) -> tuple[np.ndarray, list]:
    msgs = bag.on(topic)
    return np.array([m.log_time for m in msgs], dtype=np.int64), [read(m.decode()) for m in msgs]


def _last_by(times: np.ndarray, values: list, at: np.ndarray, window: int, what: str, bag: Bag) -> list:
    """The last value logged in ``(at - window, at]`` for each time of ``at`` (ns)."""
    idx = np.searchsorted(times, at, side="right") - 1
    stale = (idx < 0) | (times[np.maximum(idx, 0)] <= at - window) if len(times) else np.ones(len(at), bool)
    if stale.any():
        k = int(np.flatnonzero(stale)[0])
        raise BagError(f"{bag.name}: no {what} received in the {window * 1e-9:g} s before {at[k] * 1e-9:.3f} s")
    return [values[i] for i in idx]


def _held_mean(times: np.ndarray, cmds: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Mean over the last axis of ``starts`` (T, S) of the last command (clamped) logged by each start; 0 before any."""
    idx = np.searchsorted(times, starts, side="right") - 1
    held = clamp_action(cmds[np.maximum(idx, 0)]) if len(cmds) else np.zeros(starts.shape + (2,))
    return np.where((idx >= 0)[..., None], held, 0.0).mean(axis=-2)


def recorded_rollout(path: str | Path | Bag, *, mission: str | None = None) -> Rollout:
    """The recorded run's arrays (E = 1) rebuilt from its topics (see the module docstring)."""
    bag = load_demonstration(path, mission=mission, topics=True)
    s = bag.session
    arena = s.arena_object()
    n = s.n_robots
    cp, dt = int(round(s.control_period * 1e9)), int(round(s.physics_dt * 1e9))
    substeps = int(round(cp / dt))
    t0 = episode_start_ns(bag)
    last_pose = min(max(m.log_time for m in bag.on(T.robot_topic("pose", i))) for i in range(n))
    end = min(t0 + int(round(_duration(bag) * 1e9)), last_pose)
    n_steps = int((end - t0) // cp)
    if n_steps < 1:
        raise BagError(f"{bag.name}: the poses cover less than one control period after the episode start")
    grid = t0 + cp * np.arange(n_steps + 1, dtype=np.int64)

    pos = np.empty((n_steps + 1, n, 2))
    theta = np.empty((n_steps + 1, n))
    speed = np.empty((n_steps + 1, n))
    bumper = np.zeros((n_steps + 1, n), dtype=bool)
    acts = np.empty((n_steps, n, 2))
    physics = grid[:-1, None] + dt * np.arange(substeps)[None, :]  # (T, S) starts of the physics steps
    for i in range(n):
        pose = _stamped(bag, T.robot_topic("pose", i), grid, dt // 2,
                        lambda m: (m.pose.position.x, m.pose.position.y,
                                   quaternion_to_yaw(m.pose.orientation.x, m.pose.orientation.y,
                                                     m.pose.orientation.z, m.pose.orientation.w)))
        pos[:, i], theta[:, i] = pose[:, :2], pose[:, 2]
        speed[:, i] = np.abs(_stamped(bag, T.robot_topic("odom", i), grid, dt // 2,
                                      lambda m: m.twist.twist.linear.x))
        times, values = _logged(bag, T.robot_topic("bumper", i), lambda m: m.data)
        hit = np.array(values, dtype=bool)
        windows = np.searchsorted(times, np.concatenate(([grid[0] - dt // 2], grid + dt // 2)), side="right")
        bumper[:, i] = [hit[a:b].any() for a, b in zip(windows[:-1], windows[1:])]
        times, values = _logged(bag, T.robot_topic("cmd_vel", i), lambda m: getattr(m, "twist", m))
        cmds = np.array([(v.linear.x, v.angular.z) for v in values], dtype=np.float64).reshape(-1, 2)
        acts[:, i] = _held_mean(times, cmds, physics + dt // 2)

    sim = SwarmSim(arena, n_envs=n_steps + 1, n_robots=n, physics_dt=s.physics_dt, control_period=s.control_period)
    sim.set_state(pos, theta, speed=speed, bumper=bumper)
    obs = sim.observe()

    times, values = _logged(bag, T.FEATURES, lambda m: np.asarray(m.data, dtype=np.float64))
    features = np.array(_last_by(times, values, grid + cp // 2, cp, "features", bag))
    if features.ndim != 2 or features.shape[1] != 23:
        raise BagError(f"{bag.name}: {T.FEATURES} holds {features.shape[-1]} values per message, not 23")
    times, values = _logged(bag, T.REWARD, lambda m: float(m.data))
    rewards = np.array(_last_by(times, values, grid[1:] + cp // 2, cp, "reward", bag))
    return Rollout(obs=obs[:, None], features=features[:, None], acts=acts[:, None], rewards=rewards[:, None],
                   pos=pos[:, None], theta=theta[:, None], seeds=(s.seed if s.seed is not None else 0,),
                   mission=s.mission, control_period=float(s.control_period))


def bag_trajectories(path: str | Path | Bag, *, mission: str | None = None) -> list[TrajectoryWithRew]:
    """One trajectory per robot of the run as recorded (recorded-topic path)."""
    return rollout_to_trajectories(recorded_rollout(path, mission=mission))
