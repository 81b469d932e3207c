"""The hardware protection layer of a real TurtleBot 4 (paper, section IV-B).

Once a (potential) collision is detected, the layer inhibits the policy's output and
turns the robot in place until the obstacle is cleared. Unlike the policy's lidar
sectors (which see only robots), it uses every return of the raw scan, walls included,
and the bumper.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_sim_node.robot_model import RADIUS, W_MAX


@dataclass
class HardwareProtection:
    """Inhibit-and-turn guard in front of the policy.

    Args:
        clearance: free space (m, from the body surface) the robot needs ahead.
        front_half_angle: half-width (rad) of the cone ahead that must be clear.
        turn_rate: angular velocity (rad/s) of the evasive turn in place.
        hold_steps: control steps the turn goes on after the obstacle is cleared.
    """

    clearance: float = 0.12
    front_half_angle: float = np.deg2rad(50.0)
    turn_rate: float = 0.6 * W_MAX
    hold_steps: int = 3
    active: bool = False
    _hold: int = 0
    _direction: float = 1.0

    def blocked(self, ranges: np.ndarray, angle_min: float, angle_increment: float, range_min: float = 0.0) -> bool:
        """True if a scan return (m, beams counter-clockwise from the heading) lies in the front cone too close."""
        r = np.asarray(ranges, dtype=np.float64)
        if r.size == 0:
            return False
        bearing = np.remainder(angle_min + angle_increment * np.arange(r.size) + np.pi, 2 * np.pi) - np.pi
        valid = np.isfinite(r) & (r > range_min)
        near = valid & (np.abs(bearing) <= self.front_half_angle) & (r < RADIUS + self.clearance)
        if near.any():
            # turn away from the side with the nearest return
            self._direction = -1.0 if bearing[near][np.argmin(r[near])] > 0 else 1.0
            return True
        return False

    def filter(self, cmd: np.ndarray, *, bumper: bool, obstacle: bool) -> np.ndarray:
        """The command (2,) = (v m/s, w rad/s) to send: the policy's, or an evasive turn in place."""
        if bumper or obstacle:
            self.active, self._hold = True, self.hold_steps
        elif self.active:
            self._hold -= 1
            self.active = self._hold > 0
        if self.active:
            return np.array([0.0, self._direction * self.turn_rate])
        return np.asarray(cmd, dtype=np.float64)
