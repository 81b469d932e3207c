"""Sampling of asynchronous, stamped message streams at a fixed period of their stamps.

The aggregator node computes the features every control period from several streams
per robot (pose, odometry, ground colour) that arrive over DDS in no fixed order.
:class:`StampedSampler` makes the result depend on the message *stamps* only, not on
when messages arrive: the sample of tick ``T`` holds, for every stream, its latest
message stamped at or before ``T`` (sample-and-hold). A tick is taken as soon as every
stream has shown that nothing later can change it (a message stamped exactly ``T``, or
any message stamped after ``T``), so with lossless delivery the same messages always
give the same samples, however late they arrive.

If a stream falls silent (a robot lost by Vicon, a dropped best-effort message) the
others must not stall: once ``now >= T + latency`` and at least one stream has passed
``T``, the tick is taken with the held values. Nothing is taken while every stream is
silent. Times are integer nanoseconds.

The first tick after construction or :meth:`StampedSampler.reset` is the latest of the
streams' first stamps (each stream then holds a value); ticks follow every
``period_ns``. ``reset(start_ns=T0)`` fixes the schedule instead: messages stamped before
``T0`` are dropped (they belong to the previous episode, however late they arrive) and
ticks lie on ``T0 + k * period_ns``, the first one at or after the latest first stamp.
"""
from __future__ import annotations

from collections import deque
from typing import Any


class StampedSampler:
    """Sample-and-hold of ``n_streams`` stamped streams every ``period_ns`` of stamp time.

    Args:
        n_streams: number of streams S (e.g. robots x message kinds).
        period_ns: tick period (ns), > 0.
        latency_ns: how long (ns, node clock) a tick waits for lagging streams.
        max_queue: most messages buffered per stream beyond the pending tick (older
            ones are folded into the held value, as if the sampler had kept up).
    """

    def __init__(self, *, n_streams: int, period_ns: int, latency_ns: int, max_queue: int = 10_000):
        if n_streams < 1 or period_ns <= 0 or latency_ns < 0 or max_queue < 1:
            raise ValueError(f"need n_streams >= 1, period_ns > 0, latency_ns >= 0, max_queue >= 1; "
                             f"got {n_streams}, {period_ns}, {latency_ns}, {max_queue}")
        self.n_streams = n_streams
        self.period_ns = int(period_ns)
        self.latency_ns = int(latency_ns)
        self.max_queue = max_queue
        self.out_of_order = 0
        """Messages dropped because their stamp was older than their stream's previous one."""
        self.reset()

    def reset(self, start_ns: int | None = None) -> None:
        """Forget every message and the tick schedule; the next tick is found as after construction,
        or on the grid ``start_ns + k * period_ns`` if ``start_ns`` is given (earlier messages dropped)."""
        self.start_ns = start_ns
        self.tick_ns: int | None = None
        """The pending tick (ns), None until every stream has delivered a message."""
        self._held: list[tuple[int, Any] | None] = [None] * self.n_streams
        self._queue: list[deque[tuple[int, Any]]] = [deque() for _ in range(self.n_streams)]
        self._last = [-1] * self.n_streams
        self._first_seen = 0
        self._settled = [False] * self.n_streams
        self._n_settled = 0

    @property
    def complete(self) -> bool:
        """Whether the pending tick can be taken without waiting (every stream has passed or reached it)."""
        return self.tick_ns is not None and self._n_settled == self.n_streams

    def add(self, stream: int, stamp_ns: int, value: Any) -> None:
        """Record ``value`` of ``stream`` stamped ``stamp_ns``; stamps of a stream must not decrease."""
        if stamp_ns < self._last[stream]:
            self.out_of_order += 1
            return
        if self.start_ns is not None and stamp_ns < self.start_ns:
            return
        if self._last[stream] < 0:
            self._first_seen += 1
        self._last[stream] = stamp_ns
        tick = self.tick_ns
        if tick is not None and stamp_ns <= tick:
            self._held[stream] = (stamp_ns, value)
            if stamp_ns == tick:
                self._settle(stream)
            return
        queue = self._queue[stream]
        queue.append((stamp_ns, value))
        if len(queue) > self.max_queue:
            self._held[stream] = queue.popleft()
        if tick is not None:
            self._settle(stream)
        elif self._first_seen == self.n_streams:
            first = max(q[0][0] for q in self._queue)
            if self.start_ns is not None:
                first = self.start_ns + -(-(first - self.start_ns) // self.period_ns) * self.period_ns
            self.tick_ns = first
            self._advance_held()

    def take(self, now_ns: int | None = None) -> list[tuple[int, list[Any]]]:
        """Every tick that is due, in order, as ``(tick_ns, [value of each stream])``.

        ``now_ns`` is the node's clock for the latency fallback; without it only
        complete ticks are taken.
        """
        out = []
        while self.tick_ns is not None and (self.complete or (now_ns is not None and self._overdue(now_ns))):
            out.append((self.tick_ns, [h[1] for h in self._held]))
            self.tick_ns += self.period_ns
            self._advance_held()
        return out

    def _settle(self, stream: int) -> None:
        if not self._settled[stream]:
            self._settled[stream] = True
            self._n_settled += 1

    def _advance_held(self) -> None:
        """Move queued messages stamped at or before the pending tick into the held values; recount settled streams."""
        tick = self.tick_ns
        for s, queue in enumerate(self._queue):
            while queue and queue[0][0] <= tick:
                self._held[s] = queue.popleft()
        self._settled = [bool(q) or (h is not None and h[0] == tick) for q, h in zip(self._queue, self._held)]
        self._n_settled = sum(self._settled)

    def _overdue(self, now_ns: int) -> bool:
        """The latency fallback: the tick is late, some stream has passed it, every stream holds a value."""
        return (now_ns >= self.tick_ns + self.latency_ns and any(self._queue)
                and all(h is not None for h in self._held))
