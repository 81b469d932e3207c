"""Shared timing protocol of the benchmarks: warm-up, then several timed repeats.

A repeat runs whole chunks of work until at least ``seconds`` of wall time have passed
and returns a rate (work units per second). The reported figure is the BEST repeat: on
a shared machine, noise from other processes only ever slows a run down, so the
fastest repeat is the closest to the code's own speed.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Protocol:
    """How long to warm up and time one benchmark case."""

    repeats: int = 5
    """Timed repeats; the best one is reported."""
    seconds: float = 0.5
    """Minimum wall time (s) of one repeat."""
    warmup: float = 0.3
    """Untimed wall time (s) before the first repeat."""

    @property
    def statistic(self) -> str:
        """How the value was obtained, for the record params."""
        return f"best of {self.repeats} repeats of >= {self.seconds:g} s"


FULL = Protocol()
QUICK = Protocol(repeats=2, seconds=0.1, warmup=0.05)


def rate(chunk: Callable[[], float], seconds: float) -> float:
    """Run ``chunk`` (which returns the work units it did) until ``seconds`` pass; units per second."""
    units = 0.0
    start = time.perf_counter()
    while True:
        units += chunk()
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return units / elapsed


def best_rate(chunk: Callable[[], float], protocol: Protocol) -> float:
    """Warm up, then the best of ``protocol.repeats`` :func:`rate` measurements."""
    rate(chunk, protocol.warmup)
    return max(rate(chunk, protocol.seconds) for _ in range(protocol.repeats))
