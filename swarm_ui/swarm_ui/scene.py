"""The scene core: the swarm as the interface topics last reported it, and the compact frame sent to pages.

Pure numpy, no rclpy: the UI node writes each message into a :class:`SceneState` and
the web server asks it for a :meth:`SceneState.frame` at the page rate. All robots
travel in one batch per frame (arrays over robots as integer millimetres and
milliradians: JSON encodes integers several times faster than floats), and the trails
only when a point was added, so a frame costs a few list conversions for 3 or 100 robots.

Units: metres, radians, seconds of simulated time (``/clock``) unless noted; arrays
are shaped (robots, ...).
"""
from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from feature_aggregator.features import FEATURE_LABELS
from swarm_behaviors.commands import BEHAVIORS

TRAIL_LENGTH = 20
"""Positions kept per robot for its trail."""
TRAIL_PERIOD = 0.25
"""Simulated seconds between two trail points."""
RTF_WINDOW = 3.0
"""Wall seconds over which the real-time factor is measured."""
MILLI = 1000.0
"""Positions are sent as integer millimetres, headings as integer milliradians."""


class SceneState:
    """Latest robot poses, clock, features, reward, behaviours and beacons of one swarm.

    Args:
        n_robots: robots N (``robot_0 .. robot_{N-1}``).
        trail_length: points per trail.
        trail_period: simulated seconds between trail points.
        rtf_window: wall seconds of the real-time factor's window.

    Public state: ``pos`` (N, 2) m (NaN before a robot's first pose), ``theta`` (N,) rad,
    ``pose_ns`` (N,) int64 stamp of each robot's latest pose (-1 before the first),
    ``behavior`` (N,) int8 codes of :data:`BEHAVIORS` (-1 unknown), ``target`` (N, 2)
    (NaN if none), ``beacons`` list of beacon objects, ``sim_ns`` latest ``/clock``
    (None before the first), ``features`` (23,) float64 (NaN before the first),
    ``reward`` and ``episode_return`` (sum of the rewards since the last :meth:`new_episode`).
    """

    def __init__(self, *, n_robots: int, trail_length: int = TRAIL_LENGTH, trail_period: float = TRAIL_PERIOD,
                 rtf_window: float = RTF_WINDOW):
        if n_robots < 1:
            raise ValueError(f"n_robots must be >= 1, got {n_robots}")
        if trail_length < 1 or not trail_period > 0:
            raise ValueError(f"trail_length must be >= 1 and trail_period > 0, got {trail_length}, {trail_period}")
        self.n_robots = n = int(n_robots)
        self.pos = np.full((n, 2), np.nan)
        self.theta = np.zeros(n)
        self.pose_ns = np.full(n, -1, dtype=np.int64)
        self.behavior = np.full(n, -1, dtype=np.int8)
        self.target = np.full((n, 2), np.nan)
        self.beacons: list[dict[str, Any]] = []
        self.sim_ns: int | None = None
        self.features = np.full(len(FEATURE_LABELS), np.nan)
        self.reward: float | None = None
        self.episode_return = 0.0
        self.rewards = 0
        self._trail = np.full((trail_length, n, 2), np.nan)
        self._trail_next = 0
        """Ring index of the next trail point."""
        self._trail_period_ns = int(round(trail_period * 1e9))
        self._trail_due_ns: int | None = None
        self._trail_changed = True
        self._rtf_window = rtf_window
        self._rtf_samples: deque[tuple[float, int]] = deque()

    # ------------------------------------------------------------ inputs

    def set_pose(self, i: int, stamp_ns: int, x: float, y: float, yaw: float) -> None:
        """Robot ``i``'s pose stamped ``stamp_ns``; older or non-finite poses are ignored."""
        if stamp_ns < self.pose_ns[i] or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            return
        self.pos[i] = x, y
        self.theta[i] = yaw
        self.pose_ns[i] = stamp_ns

    def set_clock(self, sim_ns: int, wall: float) -> None:
        """A ``/clock`` message (ns) received at ``wall`` (monotonic s)."""
        self.sim_ns = sim_ns if self.sim_ns is None else max(self.sim_ns, sim_ns)
        samples = self._rtf_samples
        samples.append((wall, self.sim_ns))
        while len(samples) > 2 and wall - samples[1][0] >= self._rtf_window:
            samples.popleft()

    def real_time_factor(self, wall: float) -> float | None:
        """Simulated seconds per wall second over the window; 0 if the clock stalled; None until measurable."""
        samples = self._rtf_samples
        if len(samples) < 2:
            return None
        if wall - samples[-1][0] > self._rtf_window:
            return 0.0
        (w0, s0), (w1, s1) = samples[0], samples[-1]
        if w1 - w0 < 0.2:
            return None
        return (s1 - s0) / 1e9 / (w1 - w0)

    def set_features(self, values) -> None:
        """A ``/swarm/features`` vector (23 values in ``FEATURE_LABELS`` order); other sizes raise."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != self.features.shape:
            raise ValueError(f"features must hold {len(FEATURE_LABELS)} values, got shape {values.shape}")
        self.features = values

    def add_reward(self, reward: float) -> None:
        """A ``/swarm/reward`` value: the latest reward, added to the episode's return."""
        self.reward = float(reward)
        self.episode_return += self.reward
        self.rewards += 1

    def set_behavior_state(self, state: dict[str, Any]) -> None:
        """A ``/swarm/behavior_state`` object; ValueError naming the bad field (the state is kept)."""
        names, targets, beacons = state.get("behaviors"), state.get("targets"), state.get("beacons")
        if not isinstance(names, list) or len(names) != self.n_robots:
            raise ValueError(f"behaviors: must list {self.n_robots} behaviour names")
        if not isinstance(targets, list) or len(targets) != self.n_robots:
            raise ValueError(f"targets: must list {self.n_robots} targets or nulls")
        if not isinstance(beacons, list):
            raise ValueError("beacons: must be a list")
        codes = np.array([BEHAVIORS.index(b) if b in BEHAVIORS else -1 for b in names], dtype=np.int8)
        target = np.array([t if isinstance(t, list) and len(t) == 2 else (np.nan, np.nan) for t in targets],
                          dtype=np.float64).reshape(self.n_robots, 2)
        self.behavior, self.target, self.beacons = codes, target, beacons

    def new_episode(self) -> None:
        """A reset: clear the trails (the robots jump) and the return."""
        self._trail[...] = np.nan
        self._trail_due_ns = None
        self._trail_changed = True
        self.reward = None
        self.episode_return = 0.0
        self.rewards = 0

    # ------------------------------------------------------------ output

    def _advance_trail(self) -> None:
        """Add the current positions to the trails once per ``trail_period`` of simulated time."""
        if self.sim_ns is None:
            return
        if self._trail_due_ns is None or self.sim_ns >= self._trail_due_ns:
            self._trail[self._trail_next] = self.pos
            self._trail_next = (self._trail_next + 1) % len(self._trail)
            self._trail_due_ns = self.sim_ns + self._trail_period_ns
            self._trail_changed = True

    def trails(self) -> np.ndarray:
        """(N, T, 2) trail points, oldest first (NaN where not yet filled)."""
        order = np.roll(np.arange(len(self._trail)), -self._trail_next)
        return self._trail[order].transpose(1, 0, 2)

    def frame(self, wall: float) -> dict[str, Any]:
        """The compact scene for pages: plain lists, one per quantity, over all robots.

        ``{"t": sim s | None, "rtf": float | None, "x", "y": [N] mm, "th": [N] mrad
        (null before a robot's first pose), "b": [N] behaviour codes (-1 unknown),
        "tx", "ty": [N] targets mm (null), "trail": [N] flat [x0, y0, x1, y1, ...] mm,
        oldest first (present only when a point was added since the previous frame),
        "features": [23], "reward", "return", "rewards", "beacons": [...]}``.
        """
        self._advance_trail()
        rtf = self.real_time_factor(wall)
        frame = {
            "t": None if self.sim_ns is None else self.sim_ns / 1e9,
            "rtf": None if rtf is None else round(rtf, 3),
            "x": _milli(self.pos[:, 0]), "y": _milli(self.pos[:, 1]), "th": _milli(self.theta),
            "b": self.behavior.tolist(),
            "tx": _milli(self.target[:, 0]), "ty": _milli(self.target[:, 1]),
            "features": [None if v != v else v for v in np.round(self.features, 4).tolist()],
            "reward": self.reward, "return": round(self.episode_return, 4), "rewards": self.rewards,
            "beacons": self.beacons,
        }
        if self._trail_changed:
            self._trail_changed = False
            trail = self.trails().reshape(self.n_robots, -1)
            seen = ~np.isnan(trail)
            mm = np.where(seen, np.round(np.nan_to_num(trail) * MILLI), 0).astype(np.int64).tolist()
            frame["trail"] = [[v for v, ok in zip(row, keep) if ok] for row, keep in zip(mm, seen.tolist())]
        return frame


def _milli(values: np.ndarray) -> list:
    """Values times 1000 as a list of integers, NaN as None (JSON null)."""
    seen = ~np.isnan(values)
    out = np.where(seen, np.round(np.nan_to_num(values) * MILLI), 0).astype(np.int64).tolist()
    return [v if ok else None for v, ok in zip(out, seen.tolist())]
