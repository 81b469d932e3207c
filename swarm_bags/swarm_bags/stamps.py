"""Completeness and lateness of a bag's stamped robot topics, judged by the messages' own header stamps.

The simulator stamps every robot's odometry and pose with the simulated clock, one
message per topic every publish period. A complete recording holds, on each such
topic, every stamp between the first and last stamp the recording covers; the lag of
a message is how much later the bag logged it than its header stamp says it was
made (for a sim-clock bag: the ``/clock`` time the recorder had seen when it wrote it).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from . import topics as T
from .reader import Bag

STAMPED_KINDS = ("odom", "pose")
"""Robot topics whose messages start with a std_msgs/Header."""


@dataclass(frozen=True)
class StampReport:
    """What a bag's stamped robot topics hold over the window every topic covers.

    Attributes:
        topics: stamped topics examined.
        period: publish period (s), the most common stamp step.
        window: (first, last) stamp (s) of the common window.
        expected: messages the window should hold over all topics (one per period each).
        missing: expected messages absent from the bag.
        duplicates: messages whose stamp appears twice on its topic.
        max_lag, mean_lag: log time minus header stamp (s) over every stamped message.
    """

    topics: int
    period: float
    window: tuple[float, float]
    expected: int
    missing: int
    duplicates: int
    max_lag: float
    mean_lag: float


HEADER_TYPES = frozenset({"nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "sensor_msgs/msg/LaserScan",
                          "geometry_msgs/msg/TwistStamped"})
"""Interface message types that start with a std_msgs/Header."""
_STAMP = struct.Struct("<iI")


def header_stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of a little-endian CDR message that starts with a std_msgs/Header."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def stamp_report(bag: Bag, *, kinds: tuple[str, ...] = STAMPED_KINDS) -> StampReport:
    """Count missing messages and measure the lag on ``kinds`` of every robot of ``bag``'s session."""
    if bag.session is None:
        raise ValueError(f"{bag.path}: no session, so the robots are unknown")
    wanted = {T.robot_topic(i, k) for i in range(bag.session.n_robots) for k in kinds}
    stamps: dict[str, list[int]] = {t: [] for t in wanted}
    lags = []
    for m in bag.messages:
        if m.topic in stamps:
            s = header_stamp_ns(m.data)
            stamps[m.topic].append(s)
            lags.append(m.log_time - s)
    empty = sorted(t for t, s in stamps.items() if not s)
    if empty:
        raise ValueError(f"{bag.path}: no messages on {', '.join(empty[:3])}" + (" ..." if len(empty) > 3 else ""))
    arrays = {t: np.unique(s) for t, s in stamps.items()}
    steps = np.concatenate([np.diff(a) for a in arrays.values()])
    values, counts = np.unique(steps, return_counts=True)
    period = int(values[np.argmax(counts)]) if len(values) else 1
    first = max(int(a[0]) for a in arrays.values())
    last = min(int(a[-1]) for a in arrays.values())
    expected = max(0, (last - first) // period + 1)
    grid = first + period * np.arange(expected, dtype=np.int64)
    missing = sum(int(np.count_nonzero(~np.isin(grid, a))) for a in arrays.values())
    duplicates = sum(len(s) - len(arrays[t]) for t, s in stamps.items())
    lag = np.asarray(lags, dtype=np.float64) * 1e-9
    return StampReport(topics=len(wanted), period=period * 1e-9, window=(first * 1e-9, last * 1e-9),
                       expected=expected * len(wanted), missing=missing, duplicates=duplicates,
                       max_lag=float(lag.max()), mean_lag=float(lag.mean()))
