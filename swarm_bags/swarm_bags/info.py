"""``swarmgail bag info``: what a bag holds and what is wrong with it.

``problems`` make a bag unfit for training (not closed, truncated, damaged chunks,
no session, missing required topics, a different mission than asked for);
``warnings`` are worth a look but do not (gaps in a periodic topic, topics that
start late or stop early). Times are seconds relative to the bag's first message.

The return is the sum of ``/swarm/reward``; when the session gives the episode
(``episode_start`` and ``duration``), only over the episode's steps: the rewards
logged from half a control period after the start to half a period after its end
(the reward of the initial state, published at the start, is not a step's), as
the rollouts of :mod:`swarm_bags.trajectories` count it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import topics as T
from .reader import Bag, read_bag
from .session import EPISODE_START_KEY

EVENT_TOPICS = (T.SESSION, T.COMMAND, T.BEACONS, T.COMMAND_STATUS)
"""Topics published on events, not periodically (no gap check)."""
GAP_FACTOR = 3.0
"""A gap is an interval longer than this many times the topic's median interval ..."""
MIN_GAP = 0.3
"""... and longer than this many seconds."""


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
    )
    for name in sorted(counts):
        ts = np.asarray(times[name])
        rate = (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 and ts[-1] > ts[0] else None
        info.topics.append(TopicSummary(name=name, type=types.get(name, ""), count=counts[name], rate_hz=rate,
                                        first_s=ts[0] - start if len(ts) else None,
                                        last_s=ts[-1] - start if len(ts) else None))
        if name not in EVENT_TOPICS:
            info.warnings.extend(_gaps(name, ts, start, end))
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


def _size(n: int) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


def format_info(info: BagInfo) -> str:
    """Human-readable report, one topic per line."""
    state = "closed and indexed" if info.closed and info.indexed else "closed, no index" if info.closed else "NOT closed"
    lines = [f"bag:       {info.path}  ({info.file_name}, {_size(info.size)}, {state}"
             f"{'' if info.has_metadata else ', no metadata.yaml'})"]
    if info.mission is not None:
        lines.append(f"mission:   {info.mission}   robots: {info.n_robots}   seed: {info.seed}   clock: {info.clock}")
    else:
        lines.append("mission:   unknown (no session)")
    lines.append(f"duration:  {info.duration_s:.2f} s   messages: {info.message_count}")
    if info.return_ is not None:
        lines.append(f"return:    {info.return_:.4g}   (sum of {info.reward_count} /swarm/reward messages)")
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
    if info.warnings:
        lines.append("warnings:")
        lines.extend(f"  - {w}" for w in info.warnings)
    return "\n".join(lines)
