"""Completeness and lateness of a bag's stamped robot topics, judged by the messages' own header stamps.

The simulator stamps every robot's odometry and pose with the simulated clock, one
message per topic every publish period. A complete recording holds, on each such
topic, every stamp between the first and last stamp the recording covers; the lag of
a message is how much later the bag logged it than its header stamp says it was
made (for a sim-clock bag: the ``/clock`` time the recorder had seen when it wrote it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_interface import topics as T
from swarm_interface.ros_messages import header_stamp_from_cdr

from .reader import Bag, BagMessage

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
        max_lag, mean_lag: log time minus header stamp (s) over every stamped message (NaN for a
            wall-clock bag).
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


def header_stamp_ns(data: bytes, msg: BagMessage | None = None) -> int:
    """The header stamp (ns) of a serialised message that starts with a std_msgs/Header.

    Read from the CDR bytes; a message in another encoding is decoded (``msg`` given).
    """
    stamp = header_stamp_from_cdr(data)
    if stamp is None:
        if msg is None:
            raise ValueError("not a little-endian CDR message with a header")
        s = msg.decode().header.stamp
        stamp = s.sec * 1_000_000_000 + s.nanosec
    return stamp


def stamp_report(bag: Bag, *, kinds: tuple[str, ...] = STAMPED_KINDS) -> StampReport:
    """Count missing messages and measure the lag on ``kinds`` of every robot of ``bag``'s session.

    The window runs from the latest first stamp to the earliest last stamp of the topics
    that have messages (from the earliest to the latest if those do not overlap); a topic
    without any misses the whole window. Lags are NaN unless the bag has the sim clock
    (wall-clock log times are not comparable with simulated stamps).
    """
    if bag.session is None:
        raise ValueError(f"{bag.path}: no session, so the robots are unknown")
    wanted = {T.robot_topic(k, i) for i in range(bag.session.n_robots) for k in kinds}
    stamps: dict[str, list[int]] = {t: [] for t in wanted}
    lags = []
    for m in bag.messages:
        if m.topic in stamps:
            s = header_stamp_ns(m.data, m)
            stamps[m.topic].append(s)
            lags.append(m.log_time - s)
    arrays = {t: np.unique(s) for t, s in stamps.items() if s}
    if not arrays:
        raise ValueError(f"{bag.path}: no messages on any of the {len(wanted)} stamped robot topics")
    steps = np.concatenate([np.diff(a) for a in arrays.values()])
    values, counts = np.unique(steps, return_counts=True)
    period = int(values[np.argmax(counts)]) if len(values) else 1
    first = max(int(a[0]) for a in arrays.values())
    last = min(int(a[-1]) for a in arrays.values())
    if first > last:  # topics that do not even overlap: judge the whole span
        first, last = min(int(a[0]) for a in arrays.values()), max(int(a[-1]) for a in arrays.values())
    expected = max(0, (last - first) // period + 1)
    grid = first + period * np.arange(expected, dtype=np.int64)
    missing = sum(int(np.count_nonzero(~np.isin(grid, a))) for a in arrays.values())
    missing += expected * (len(wanted) - len(arrays))  # topics without a single message
    duplicates = sum(len(s) - len(arrays[t]) for t, s in stamps.items() if s)
    lag = np.asarray(lags, dtype=np.float64) * 1e-9 if bag.session.clock == "sim" else np.full(1, np.nan)
    return StampReport(topics=len(wanted), period=period * 1e-9, window=(first * 1e-9, last * 1e-9),
                       expected=expected * len(wanted), missing=missing, duplicates=duplicates,
                       max_lag=float(lag.max()), mean_lag=float(lag.mean()))
