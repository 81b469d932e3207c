"""``swarmgail bag info``: what a bag holds and what is wrong with it.

``problems`` make a bag unfit for training (not closed, truncated, damaged chunks,
no session, missing required topics, a different mission than asked for, and signs
of a second system in the domain or an overloaded recorder: ``/clock`` going back or
skipping ahead, a gap in the recording of ``/clock``, messages recorded more than
:data:`LATE_LIMIT` after their header stamps); ``warnings`` are worth a look but do not
(gaps in another periodic topic, topics that start late or stop early). Times are
seconds relative to the bag's first message.

The return is the sum of ``/swarm/reward``; when the session gives the episode
(``episode_start`` and ``duration``), only over the episode's steps: the rewards
logged from half a control period after the start to half a period after its end
(the reward of the initial state, published at the start, is not a step's), as
the rollouts of :mod:`swarm_bags.trajectories` count it.
"""
from __future__ import annotations

import shlex
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarm_interface import topics as T

from .reader import Bag, read_bag
from .session import EPISODE_START_KEY

EVENT_TOPICS = (T.SESSION, T.COMMAND, T.BEACONS, T.COMMAND_STATUS)
"""Topics published on events, not periodically (no gap check)."""
GAP_FACTOR = 3.0
"""A gap is an interval longer than this many times the topic's median interval ..."""
MIN_GAP = 0.3
"""... and longer than this many seconds."""
LATE_LIMIT = 1.0
"""Seconds after its header stamp beyond which a message counts as recorded late."""
STAMPED_TYPES = frozenset({"geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry", "sensor_msgs/msg/LaserScan",
                           "geometry_msgs/msg/TwistStamped", "rosgraph_msgs/msg/Clock"})
"""Types whose CDR data starts with a builtin_interfaces/Time (a header stamp, or the clock itself)."""


@dataclass(frozen=True)
class TopicSummary:
    name: str
    type: str
    count: int
    rate_hz: float | None
    first_s: float | None
    last_s: float | None


@dataclass
class BagInfo:
    """Summary of one bag; ``return_`` is the sum of /swarm/reward (None without reward messages)."""

    path: Path
    file_name: str
    size: int
    closed: bool
    indexed: bool
    has_metadata: bool
    message_count: int
    duration_s: float
    session_text: str
    mission: str | None
    n_robots: int | None
    seed: int | None
    clock: str | None
    return_: float | None
    reward_count: int
    topics: list[TopicSummary] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    recoverable: bool = False
    """The file is not a complete, closed bag but holds messages: ``swarmgail bag recover`` rewrites it
    with its ``message_count`` messages over ``duration_s`` (every message read here)."""


def _gaps(name: str, times: np.ndarray, start: float, end: float) -> list[str]:
    out = []
    if len(times) < 5:
        return out
    dt = np.diff(times)
    threshold = max(GAP_FACTOR * float(np.median(dt)), MIN_GAP)
    for i in np.flatnonzero(dt > threshold)[:3]:
        out.append(f"gap of {dt[i]:.2f} s in {name} after {times[i] - start:.2f} s")
    if (dt > threshold).sum() > 3:
        out.append(f"{int((dt > threshold).sum()) - 3} more gaps in {name}")
    if times[0] - start > threshold:
        out.append(f"{name} starts {times[0] - start:.2f} s after the bag")
    if end - times[-1] > threshold:
        out.append(f"{name} stops {end - times[-1]:.2f} s before the end of the bag")
    return out


def leading_stamp(data: bytes) -> int:
    """The builtin_interfaces/Time (ns) a message of :data:`STAMPED_TYPES` starts with, from its CDR bytes."""
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)  # 0x0001: little-endian CDR
    return sec * 1_000_000_000 + nanosec


def _clock_problems(values: np.ndarray, times: np.ndarray, start: float) -> list[str]:
    """/clock values (s) in recording order that go back or skip ahead; ``times`` are their log times (s)."""
    out = []
    if len(values) < 2:
        return out
    step = np.diff(values)
    back = np.flatnonzero(step < 0)
    if len(back):
        i = back[0]
        out.append(f"/clock went back {len(back)} time(s), first from {values[i]:.2f} s to {values[i + 1]:.2f} s "
                   f"at {times[i + 1] - start:.2f} s: a second simulator in the domain")
    forward = step[step > 0]
    if len(forward) >= 5:
        threshold = max(GAP_FACTOR * float(np.median(forward)), MIN_GAP)
        skips = np.flatnonzero(step > threshold)
        if len(skips):
            i = skips[0]
            out.append(f"/clock skipped ahead {len(skips)} time(s), first from {values[i]:.2f} s to "
                       f"{values[i + 1]:.2f} s at {times[i + 1] - start:.2f} s")
    return out


def _late(bag: Bag, types: dict[str, str]) -> list[str]:
    """Messages logged more than :data:`LATE_LIMIT` after (or before) their header stamps, when the stamps
    share the bag's time base (sim clock, or wall stamps within an hour of the log times)."""
    lags: dict[str, np.ndarray] = {}
    stamped = {t for t, ty in types.items() if ty in STAMPED_TYPES and t != T.CLOCK}
    by_topic: dict[str, list[tuple[int, int]]] = {t: [] for t in stamped}
    for m in bag.messages:
        if m.topic in by_topic and len(m.data) >= 12:
            by_topic[m.topic].append((m.log_time, leading_stamp(m.data)))
    for topic, pairs in by_topic.items():
        if pairs:
            arr = np.asarray(pairs, dtype=np.int64)
            lags[topic] = (arr[:, 0] - arr[:, 1]) * 1e-9
    if not lags:
        return []
    every = np.concatenate(list(lags.values()))
    if abs(float(np.median(every))) > 3600.0:
        return []  # e.g. sim-stamped messages recorded with --clock wall: no common time base
    late = {t: lag[np.abs(lag) > LATE_LIMIT] for t, lag in lags.items()}
    count = sum(len(v) for v in late.values())
    if not count:
        return []
    worst_topic = max((t for t in late if len(late[t])), key=lambda t: np.abs(late[t]).max())
    worst = late[worst_topic][np.argmax(np.abs(late[worst_topic]))]
    return [f"{count} of {len(every)} stamped messages recorded more than {LATE_LIMIT:g} s from their header "
            f"stamps (worst {worst:+.2f} s on {worst_topic})"]


def summarize(bag: Bag, *, mission: str | None = None) -> BagInfo:
    """:class:`BagInfo` of a bag already read; ``mission`` adds a check that the bag records it."""
    counts = bag.counts()
    types = bag.topics()
    times: dict[str, list[float]] = {name: [] for name in counts}
    for m in bag.messages:
        times[m.topic].append(m.time)
    start = bag.messages[0].time if bag.messages else 0.0
    end = bag.messages[-1].time if bag.messages else 0.0
    session = bag.session
    rewards = [m for m in bag.messages if m.topic == T.REWARD]
    if session is not None and session.duration is not None and EPISODE_START_KEY in session.extra:
        t0 = float(session.extra[EPISODE_START_KEY])
        half = session.control_period / 2
        rewards = [m for m in rewards if t0 + half < m.time <= t0 + session.duration + half]
    info = BagInfo(
        path=bag.path, file_name=bag.file_path.name, size=bag.scan.size, closed=bag.scan.closed,
        indexed=bag.scan.indexed, has_metadata=bag.metadata is not None, message_count=len(bag.messages),
        duration_s=end - start, session_text=session.to_json() if session else "",
        mission=session.mission if session else None, n_robots=session.n_robots if session else None,
        seed=session.seed if session else None, clock=session.clock if session else None,
        return_=float(sum(float(m.decode().data) for m in rewards)) if rewards else None,
        reward_count=len(rewards), problems=list(bag.problems),
        recoverable=bool(bag.problems) and bool(bag.scan.channels),
    )
    for name in sorted(counts):
        ts = np.asarray(times[name])
        rate = (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 and ts[-1] > ts[0] else None
        info.topics.append(TopicSummary(name=name, type=types.get(name, ""), count=counts[name], rate_hz=rate,
                                        first_s=ts[0] - start if len(ts) else None,
                                        last_s=ts[-1] - start if len(ts) else None))
        if name == T.CLOCK:
            info.problems.extend(_gaps(name, ts, start, end))
        elif name not in EVENT_TOPICS:
            info.warnings.extend(_gaps(name, ts, start, end))
    clock = [m for m in bag.messages if m.topic == T.CLOCK and len(m.data) >= 12]
    info.problems.extend(_clock_problems(np.array([leading_stamp(m.data) * 1e-9 for m in clock]),
                                         np.array([m.time for m in clock]), start))
    info.problems.extend(_late(bag, types))
    if session is None:
        info.problems.append(f"no session: {bag.session_error}")
    else:
        missing = [t for t in T.required_topics(session.n_robots) if counts.get(t, 0) == 0]
        if missing:
            shown = ", ".join(missing[:6]) + (f" and {len(missing) - 6} more" if len(missing) > 6 else "")
            info.problems.append(f"missing topics: {shown}")
    if mission is not None and session is not None and session.mission != mission:
        info.problems.append(f"recorded mission is {session.mission!r}, not {mission!r}")
    return info


def bag_info(path: str | Path, *, mission: str | None = None) -> BagInfo:
    """Read the bag at ``path`` and summarise it (raises BagError only if it is not a bag at all)."""
    return summarize(read_bag(path), mission=mission)


def format_size(n: int) -> str:
    """``12.3 kB`` or ``1.23 MB``."""
    return f"{n / 1e6:.2f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


TRAINING_STEPS = 51
"""Control periods of the trainer's default episode (51 s of 1 s), the horizon its returns cover."""


def format_info(info: BagInfo) -> str:
    """Human-readable report, one topic per line."""
    state = ("closed and indexed" if info.closed and info.indexed else "closed, no index" if info.closed
             else "NOT closed")
    lines = [f"bag:       {info.path}  ({info.file_name}, {format_size(info.size)}, {state}"
             f"{'' if info.has_metadata else ', no metadata.yaml'})"]
    if info.mission is not None:
        lines.append(f"mission:   {info.mission}   robots: {info.n_robots}   seed: {info.seed}   clock: {info.clock}")
    else:
        lines.append("mission:   unknown (no session)")
    lines.append(f"duration:  {info.duration_s:.2f} s   messages: {info.message_count}")
    if info.return_ is not None:
        lines.append(f"return:    {info.return_:.4g}   (sum of {info.reward_count} /swarm/reward messages, "
                     f"one a control period)")
        if info.reward_count != TRAINING_STEPS:
            lines.append(f"           not comparable with a training episode's ({TRAINING_STEPS} control periods): "
                         f"`swarmgail train gail` re-executes or cuts the bag to its horizon")
    else:
        lines.append("return:    unknown (no /swarm/reward messages)")
    lines.append("topics:")
    width = max([len(t.name) for t in info.topics] + [5])
    twidth = max([len(t.type) for t in info.topics] + [4])
    for t in info.topics:
        rate = f"{t.rate_hz:7.2f} Hz" if t.rate_hz else "          "
        lines.append(f"  {t.name:<{width}}  {t.type:<{twidth}}  {t.count:7d}  {rate}")
    lines.append("problems:" + ("" if info.problems else " none"))
    lines.extend(f"  - {p}" for p in info.problems)
    if info.recoverable:
        lines.append(f"recover:   `swarmgail bag recover {shlex.quote(str(info.path))}` restores "
                     f"{info.message_count} messages ({info.duration_s:.2f} s) into a closed, indexed bag "
                     "with metadata.yaml")
    if info.warnings:
        lines.append("warnings:")
        lines.extend(f"  - {w}" for w in info.warnings)
    return "\n".join(lines)
