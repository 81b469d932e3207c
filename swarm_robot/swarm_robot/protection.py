"""The hardware protection layer of a real TurtleBot 4 (paper, section IV-B), batched over (envs, robots).

Once a (potential) collision is detected, the layer inhibits the policy's output and
turns the robot in place until the obstacle is cleared, then for ``hold_steps - 1``
more steps. Unlike the policy's lidar sectors (which see only robots), it looks at
every return of the raw scan, walls included, and at the bumper.

One implementation serves both sides of the reality gap: the controller node
(``turtlebot_controller``, one robot, shape ``()``, on the real ``scan`` at its
control rate) and the simulator core (:class:`~swarm_sim_node.engine.SwarmSim` with
``protection=``, shape ``(E, N)``, every physics step, on a scan of robots and walls
cast by :func:`~swarm_sim_node.scan.cast_protection_scan`), so that a policy can be
trained and evaluated with the layer the real robots have.
"""
from __future__ import annotations

import numpy as np

from swarm_robot.robot_model import RADIUS, W_MAX

TWO_PI = 2.0 * np.pi


class HardwareProtection:
    """Inhibit-and-turn guard in front of the policy, for an array of robots of shape ``shape``.

    Args:
        shape: the batch shape of the guarded robots: ``()`` for one robot, ``(E, N)`` in the simulator.
        clearance: free space (m, from the body surface) the robot needs ahead.
        front_half_angle: half-width (rad) of the cone ahead that must be clear.
        turn_rate: angular velocity (rad/s) of the evasive turn in place.
        hold_steps: steps the turn lasts counting the last blocked one (>= 1).
    """

    def __init__(self, *, shape: tuple[int, ...] = (), clearance: float = 0.12,
                 front_half_angle: float = float(np.deg2rad(50.0)), turn_rate: float = 0.6 * W_MAX,
                 hold_steps: int = 3):
        if not (clearance >= 0 and 0 < front_half_angle <= np.pi and 0 < turn_rate <= W_MAX and hold_steps >= 1):
            raise ValueError(f"protection: need clearance >= 0, 0 < front_half_angle <= pi, 0 < turn_rate <= {W_MAX}, "
                             f"hold_steps >= 1; got {clearance}, {front_half_angle}, {turn_rate}, {hold_steps}")
        self.shape = tuple(shape)
        self.clearance = float(clearance)
        self.front_half_angle = float(front_half_angle)
        self.turn_rate = float(turn_rate)
        self.hold_steps = int(hold_steps)
        self.active = np.zeros(self.shape, dtype=bool)
        """Whether the layer overrides the policy (per robot) after the last :meth:`filter`."""
        self.events = np.zeros(self.shape, dtype=np.int64)
        """Interventions started so far (an inactive robot becoming active), per robot."""
        self._hold = np.zeros(self.shape, dtype=np.int64)
        self._direction = np.ones(self.shape)

    @property
    def reach(self) -> float:
        """Range (m, from the robot's centre) under which a return in the front cone blocks."""
        return RADIUS + self.clearance

    def detect(self, ranges: np.ndarray, angle_min: float, angle_increment: float,
               range_min: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Obstacles in scans ``ranges`` (..., beams) m, beam k at ``angle_min + k * angle_increment``
        rad counter-clockwise from the heading -> (blocked (...) bool, turn (...) +-1).

        ``turn`` is the side to turn to: away from the nearest blocking return (+1, left, if it
        is on the right or dead ahead). Non-finite returns and those at or below
        ``range_min`` are no obstacle. Pure: the state is untouched.
        """
        r = np.asarray(ranges, dtype=np.float64)
        if r.ndim < 1:
            raise ValueError(f"ranges must be shaped (..., beams), got {r.shape}")
        bearing = np.remainder(angle_min + angle_increment * np.arange(r.shape[-1]) + np.pi, TWO_PI) - np.pi
        with np.errstate(invalid="ignore"):
            near = np.isfinite(r) & (r > range_min) & (r < self.reach)
        near &= np.abs(bearing) <= self.front_half_angle
        blocked = np.asarray(near.any(axis=-1))
        nearest = np.where(near, r, np.inf).argmin(axis=-1)
        turn = np.where(bearing[nearest] > 0, -1.0, 1.0)
        return blocked, turn

    def filter(self, cmd: np.ndarray, *, bumper: np.ndarray, blocked: np.ndarray,
               turn: np.ndarray | None = None) -> np.ndarray:
        """The commands to send (*shape, 2) = (v m/s, w rad/s): the policy's ``cmd``, or a turn in place.

        ``bumper`` and ``blocked`` (*shape) bool trigger the layer; ``turn`` (*shape) is the
        turn side found by :meth:`detect` (kept from the last obstacle where not blocked).
        """
        cmd = np.asarray(cmd, dtype=np.float64)
        trigger = np.asarray(bumper, dtype=bool) | np.asarray(blocked, dtype=bool)
        if turn is not None:
            self._direction = np.where(blocked, turn, self._direction)
        self.events += trigger & ~self.active
        self._hold = np.where(trigger, self.hold_steps, np.where(self.active, self._hold - 1, 0))
        self.active = self._hold > 0
        evasive = np.stack((np.zeros(self.shape), self._direction * self.turn_rate), axis=-1)
        return np.where(self.active[..., None], evasive, cmd)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Forget the state of every robot (or of those where ``mask`` (*shape) is true); events are kept."""
        m = np.ones(self.shape, dtype=bool) if mask is None else np.broadcast_to(mask, self.shape)
        self.active = np.where(m, False, self.active)
        self._hold = np.where(m, 0, self._hold)
        self._direction = np.where(m, 1.0, self._direction)
