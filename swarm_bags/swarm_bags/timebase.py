"""The recorder's time base: which clock a recording uses, and the simulated-time log stamps of its messages.

Pure (no rclpy, no DDS); every time is an int of nanoseconds. Reception times are the
wall times (Unix ns) at which DDS received a message (``received_timestamp``, taken
before the recording process gets to it); simulated times come from ``/clock``
messages and the header stamps of stamped messages.

:class:`SimTimeStamper` stamps every message with the simulated time that was current
when DDS received it, as ``ros2 bag record --use-sim-time`` does, however late the
recorder takes it; :func:`choose_clock` decides between that ("sim") and the reception
time ("wall") while a recording starts.
"""
from __future__ import annotations

import bisect
from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

CLOCK_MARKS = 10_000
"""Time marks kept to stamp messages taken late by (the newest ones)."""
WAIT_LIMIT = 200_000
"""Messages that may wait for a later time mark; beyond it the oldest is stamped at once."""
PENDING_WAIT = 1.0
"""Seconds (wall, since reception) a message waits for a later time mark before it takes the newest one."""
CLOCK_WAIT = 2.0
"""Seconds (wall) the "auto" clock waits for a first /clock message once the session is known."""
SESSION_CLOCK_WAIT = 30.0
"""Seconds (wall) the "auto" clock waits for the first /clock message when the session is a simulation's."""

Item = TypeVar("Item")


class SimTimeStamper(Generic[Item]):
    """Log stamps in simulated time for messages, from their DDS reception times.

    A *time mark* (reception time, simulated time) is noted for every ``/clock`` message
    (its value, :meth:`note_clock`) and every stamped message (its header stamp,
    :meth:`note_stamp`) in reception order: a mark received before the newest mark is
    ignored, and a mark's simulated time is never below the previous mark's.

    The stamp of a message received at ``r`` is the simulated time of the newest mark
    received at or before ``r`` (before any mark: the first ``/clock`` value, else
    :attr:`start_ns`), but never below the message's own stamp (its header stamp or
    ``/clock`` value) nor below :attr:`start_ns`. A message without a stamp of its own
    received at or after the newest mark cannot be stamped yet (a later mark may be
    received before it): it waits in :meth:`take` until a mark received after it
    (:meth:`note_clock` / :meth:`note_stamp` return it then), or until :meth:`expire`
    / :meth:`release`. Messages come out in the order they are to be written, each as
    ``(item, stamp)``; ``item`` is whatever the caller passes (e.g. topic and data).

    Args:
        marks: marks kept (the oldest are forgotten: messages received before every kept
            mark take the first ``/clock`` value).
        wait_limit: messages that may wait; when one more arrives the oldest is stamped at once.
        wait: seconds (wall) a message waits at most, by :meth:`expire`.
    """

    def __init__(self, *, marks: int = CLOCK_MARKS, wait_limit: int = WAIT_LIMIT, wait: float = PENDING_WAIT):
        self.wait_limit = wait_limit
        self.wait_ns = int(wait * 1e9)
        self._received: deque[int] = deque(maxlen=marks)
        self._clock: deque[int] = deque(maxlen=marks)
        self._waiting: deque[tuple[Item, int]] = deque()
        self.first_clock: int | None = None
        """The first /clock value noted (ns), None before it."""
        self.latest_clock: int | None = None
        """The highest /clock value noted (ns), None before the first."""
        self.start_ns: int | None = None
        """Simulated time (ns) no stamp is below (the recording's start), None for no bound."""

    @property
    def waiting(self) -> int:
        """Messages waiting for a later mark."""
        return len(self._waiting)

    def note_clock(self, received: int, value: int) -> list[tuple[Item, int]]:
        """Note a /clock message of ``value`` received at ``received``; returns the waiting messages it stamps."""
        if self.first_clock is None:
            self.first_clock = value
        self.latest_clock = value if self.latest_clock is None else max(self.latest_clock, value)
        return self.note_stamp(received, value)

    def note_stamp(self, received: int, stamp: int) -> list[tuple[Item, int]]:
        """Note a mark: simulated time ``stamp`` told by a message received at ``received`` (e.g. its
        header stamp); returns the waiting messages received before it, stamped, oldest first."""
        if self._received and received < self._received[-1]:
            return []
        out = self.release(before=received)
        self._received.append(received)
        self._clock.append(max(stamp, self._clock[-1]) if self._clock else stamp)
        return out

    def clock_at(self, received: int) -> int | None:
        """The simulated time known at reception time ``received``: the newest mark's at or before it
        (before every mark: the first /clock value, else :attr:`start_ns`)."""
        marks = self._received
        if marks and received >= marks[-1]:
            return self._clock[-1]
        if len(marks) > 1 and received >= marks[-2]:
            return self._clock[-2]
        k = bisect.bisect_right(marks, received) - 1
        if k < 0:
            return self.first_clock if self.first_clock is not None else self.start_ns
        return self._clock[k]

    def stamp(self, received: int, own: int = 0) -> int:
        """The stamp of a message received at ``received`` with its own stamp ``own`` (0: none), now."""
        return max(v for v in (self.clock_at(received), own, self.start_ns) if v is not None)

    def take(self, item: Item, received: int, own: int | None) -> list[tuple[Item, int]]:
        """A message received at ``received``, with its own stamp ``own`` (None: none, then it may wait);
        returns the messages to write now: it, stamped, unless it waits (and the oldest waiting one
        when too many wait)."""
        if own is None and self._received and received >= self._received[-1]:
            self._waiting.append((item, received))
            if len(self._waiting) > self.wait_limit:
                oldest, at = self._waiting.popleft()
                return [(oldest, self.stamp(at))]
            return []
        return [(item, self.stamp(received, own or 0))]

    def release(self, before: int | None = None) -> list[tuple[Item, int]]:
        """Stamp and return the waiting messages received before ``before`` (None: all), oldest first."""
        out = []
        while self._waiting and (before is None or self._waiting[0][1] < before):
            item, received = self._waiting.popleft()
            out.append((item, self.stamp(received)))
        return out

    def expire(self, now: int) -> list[tuple[Item, int]]:
        """Stamp and return the messages that have waited :attr:`wait_ns` by wall time ``now``."""
        return self.release(before=now - self.wait_ns) if self._waiting else []


def choose_clock(mode: str, *, session_clock: str, session_source: str, clock_seen: bool, waited: float,
                 clock_published: Callable[[], bool]) -> tuple[str | None, str | None]:
    """The time base of a recording that is about to start: ``(clock, None)``, ``(None, None)`` to wait
    longer, or ``(None, error)`` to give up.

    Args:
        mode: "sim", "wall" or "auto" (what the recorder was asked for).
        session_clock, session_source: the session's ``clock`` ("sim" or "wall") and ``source``
            ("record" when the recorder made the session itself, not an orchestrator).
        clock_seen: a /clock message has been received.
        waited: wall seconds since the session became known.
        clock_published: whether the graph knows a /clock publisher (asked only when needed).

    "wall" is chosen when asked for, or for "auto" when an orchestrator's session says wall
    time; "sim" once a /clock message has come (unless "wall" was chosen). Before that, "sim"
    waits for it while a /clock publisher is known (an error after :data:`CLOCK_WAIT` s
    without one); "auto" of an orchestrator's sim-time session waits up to
    :data:`SESSION_CLOCK_WAIT` s (then an error); any other "auto" waits :data:`CLOCK_WAIT` s,
    and longer only while a /clock publisher is known, then takes "wall".
    """
    orchestrated = session_source != "record"
    if mode == "wall" or (mode == "auto" and session_clock == "wall" and orchestrated):
        return "wall", None
    if clock_seen:
        return "sim", None
    waiting = waited < CLOCK_WAIT
    if mode == "sim":
        if not waiting and not clock_published():
            return None, "no /clock is published; record with --clock wall"
        return None, None
    if mode == "auto" and session_clock == "sim" and orchestrated:
        if waited >= SESSION_CLOCK_WAIT:
            return None, (f"the session says simulated time, but no /clock arrived within {SESSION_CLOCK_WAIT:g} s; "
                          "record with --clock wall")
        return None, None
    return (None, None) if waiting or clock_published() else ("wall", None)
