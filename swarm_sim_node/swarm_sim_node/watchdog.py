"""The cmd_vel watchdog of the simulator node: a robot whose last command is too old stops, like a Create 3 base.

Time is simulated and counted in physics steps, so the boundary is exact: a command
received while the clock reads step ``s`` (``s * physics_dt`` s) drives the physics
steps starting at ``s, s + 1, ..., s + K`` with ``K = floor(timeout / physics_dt)``
(its age at their start is at most ``timeout``) and from step ``s + K + 1`` on, unless a
newer command arrived, the robot is commanded to stand still. With the defaults
(``timeout`` 0.5 s, ``physics_dt`` 0.1 s) one command moves a robot for 6 physics steps.
"""
from __future__ import annotations

import math

import numpy as np

STEP_TOLERANCE = 1e-9
"""A timeout within this many physics steps below a whole number of steps counts as that number."""


class CommandWatchdog:
    """Each robot's last (v m/s, w rad/s) command and the physics step it arrived at.

    Args:
        n_robots: robots N.
        physics_dt: physics step (s).
        timeout: the age (s) up to which a command is held.
    """

    def __init__(self, *, n_robots: int, physics_dt: float, timeout: float):
        if not (physics_dt > 0 and math.isfinite(physics_dt)):
            raise ValueError(f"physics_dt must be a positive number, got {physics_dt!r}")
        self.physics_dt = float(physics_dt)
        self.timeout = timeout
        self._cmd = np.zeros((n_robots, 2))
        self._step = np.full(n_robots, np.iinfo(np.int64).min // 2, dtype=np.int64)

    @property
    def timeout(self) -> float:
        """Age (s) up to which a command is held."""
        return self._timeout

    @timeout.setter
    def timeout(self, value: float) -> None:
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"cmd_timeout must be a positive number, got {value!r}")
        self._timeout = float(value)
        self.hold_steps = int(math.floor(value / self.physics_dt + STEP_TOLERANCE))
        """K: physics steps after the arrival step that a command still drives."""

    def receive(self, robot: int, v: float, w: float, *, step: int) -> None:
        """Robot ``robot``'s command (any values; the engine clamps them) arrived while the clock read ``step``."""
        self._cmd[robot] = v, w
        self._step[robot] = step

    def commands(self, step: int) -> np.ndarray:
        """(N, 2) commands in force for the physics step starting at clock step ``step``: held or 0."""
        age = step - self._step
        fresh = ((age >= 0) & (age <= self.hold_steps))[:, None]
        return np.where(fresh, self._cmd, 0.0)

    def clear(self) -> None:
        """Forget every command (after a reset): everyone stands still until commanded again."""
        self._cmd[...] = 0.0
        self._step[...] = np.iinfo(np.int64).min // 2
