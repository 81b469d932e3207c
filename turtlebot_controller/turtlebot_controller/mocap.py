"""Motion-capture poses a controller can trust: occluded, frozen and mis-scaled poses count as stale.

A motion-capture receiver does not say when it loses a subject: ros2-vicon-receiver publishes an
occluded subject as all zeros, other receivers repeat the last pose with fresh stamps, and older
receivers publish millimetres. Each passes a check on the header stamp alone. :class:`PoseCheck`
judges each pose of one robot: it *refreshes* the robot's pose (resets its staleness clock) only
when it is finite, not all zeros, within ``max_coordinate`` metres of the origin, and, with
``freeze_timeout`` > 0, not bit-identical to the poses of the last ``freeze_timeout`` seconds (a
real motion-capture system always has sub-millimetre noise, so a pose that stays exactly the
same is a receiver repeating itself; the simulator's poses of a standing robot are exact, so
controllers against the simulator run with ``freeze_timeout`` 0).

:class:`PoseRelayCore` is the base station's relay: every robot's latest trusted pose in one
``geometry_msgs/PoseArray`` (``poses[k]`` of ``robots[k]``, NaN for a robot whose pose is stale),
so N controllers read one stream each instead of N.

Times are nanoseconds of the node's clock.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

POSE_TYPE = "geometry_msgs/msg/PoseStamped"
POSE_ARRAY_TYPE = "geometry_msgs/msg/PoseArray"
MAX_COORDINATE = 50.0
"""Metres from the origin beyond which a pose is taken for millimetres (or garbage), not a lab position."""
FREEZE_TIMEOUT = 1.0
"""Seconds a real robot's pose may stay bit-identical before it counts as frozen."""
NS = 1_000_000_000


@dataclass(frozen=True)
class Verdict:
    """What one pose message means for its robot."""

    fresh: bool
    """The pose refreshes the robot's pose (it is used and resets the staleness clock)."""
    problem: str | None = None
    """Why not, for the log and the status (None for a fresh pose and a pose merely repeated so far)."""


class PoseCheck:
    """Judges the successive poses of one robot (position x, y, z in metres; yaw in rad).

    Args:
        name: the robot or topic, for the messages.
        freeze_timeout: seconds after which an unchanged pose counts as frozen; 0 never.
        max_coordinate: metres; a larger |x| or |y| is refused as not metres.
    """

    def __init__(self, name: str, *, freeze_timeout: float = FREEZE_TIMEOUT, max_coordinate: float = MAX_COORDINATE):
        if not (np.isfinite(freeze_timeout) and freeze_timeout >= 0):
            raise ValueError(f"freeze_timeout: must be >= 0 seconds, got {freeze_timeout}")
        self.name = name
        self.freeze_ns = int(freeze_timeout * NS)
        self.max_coordinate = float(max_coordinate)
        self._last: tuple[float, ...] | None = None
        self._since = 0

    def check(self, x: float, y: float, z: float, yaw: float, now_ns: int, quaternion_norm: float = 1.0) -> Verdict:
        """Judge a pose at ``now_ns``: position (``x``, ``y``, ``z``) m, heading ``yaw`` rad, and the norm of
        the orientation quaternion as received (0 for the all-zero quaternion of an occluded subject)."""
        values = (float(x), float(y), float(z), float(yaw))
        if not (all(map(math.isfinite, values)) and math.isfinite(quaternion_norm)):
            return Verdict(False, f"{self.name}: non-finite pose {values}")
        if quaternion_norm < 1e-6 or not any(values):
            return Verdict(False, f"{self.name}: all-zero pose (the receiver's way of saying occluded)")
        if max(abs(values[0]), abs(values[1])) > self.max_coordinate:
            return Verdict(False, f"{self.name}: pose ({values[0]:g}, {values[1]:g}) is more than "
                                  f"{self.max_coordinate:g} m from the origin: millimetres, not metres?")
        if values != self._last:
            self._last, self._since = values, now_ns
            return Verdict(True)
        if self.freeze_ns and now_ns - self._since > self.freeze_ns:
            return Verdict(False, f"{self.name}: pose unchanged for more than {self.freeze_ns / NS:g} s "
                                  f"(the receiver repeats its last pose: subject lost?)")
        return Verdict(True)  # unchanged, but not yet for longer than freeze_timeout


def pose_type_problem(topic: str, types: Sequence[str], expected: str = POSE_TYPE) -> str | None:
    """A message naming ``topic``'s publishers of another type than ``expected`` (None if all match or none)."""
    wrong = sorted(set(types) - {expected})
    if not wrong:
        return None
    hint = (" (an older ros2-vicon-receiver: its Position message is in millimetres)"
            if any(t.startswith("vicon_receiver/") for t in wrong) else "")
    return (f"{topic} carries {', '.join(wrong)}, not {expected}{hint}: no pose is read from it; use a receiver "
            f"that publishes {expected} in metres, or relay its poses (turtlebot_controller.pose_relay)")


class PoseRelayCore:
    """The latest trusted pose of each of ``robots``, as rows of a PoseArray.

    Args:
        robots: robot ids, in the order of the array's poses.
        timeout: seconds after which a robot's pose is stale (published as NaN).
        freeze_timeout: see :class:`PoseCheck`.
    """

    def __init__(self, robots: Sequence[int], *, timeout: float = 0.5, freeze_timeout: float = FREEZE_TIMEOUT):
        self.robots = tuple(int(r) for r in robots)
        if len(set(self.robots)) != len(self.robots) or not self.robots:
            raise ValueError(f"robots: need unique ids, got {list(robots)}")
        if not (np.isfinite(timeout) and timeout > 0):
            raise ValueError(f"timeout: must be a positive number of seconds, got {timeout}")
        self.timeout_ns = int(timeout * NS)
        self.checks = {r: PoseCheck(f"robot {r}", freeze_timeout=freeze_timeout) for r in self.robots}
        self.poses = np.full((len(self.robots), 7), np.nan)
        """(N, 7): x, y, z, qx, qy, qz, qw of each robot's latest fresh pose."""
        self.fresh_ns = np.full(len(self.robots), -1, dtype=np.int64)
        self.stamp_ns = 0
        """The newest header stamp among the fresh poses (the array's stamp)."""

    def on_pose(self, robot: int, position: Sequence[float], orientation: Sequence[float], yaw: float, now_ns: int,
                stamp_ns: int) -> Verdict:
        """Take robot ``robot``'s pose (position (3,) m, orientation quaternion (x, y, z, w), its ``yaw`` rad);
        returns the verdict (unknown robots: not fresh, no problem)."""
        if robot not in self.checks:
            return Verdict(False)
        verdict = self.checks[robot].check(*position, yaw, now_ns, float(np.linalg.norm(orientation)))
        if verdict.fresh:
            k = self.robots.index(robot)
            self.poses[k] = (*position, *orientation)
            self.fresh_ns[k] = now_ns
            self.stamp_ns = max(self.stamp_ns, int(stamp_ns))
        return verdict

    def rows(self, now_ns: int) -> np.ndarray:
        """(N, 7) poses to publish at ``now_ns``: NaN for robots never fresh or stale."""
        stale = (self.fresh_ns < 0) | (now_ns - self.fresh_ns > self.timeout_ns)
        return np.where(stale[:, None], np.nan, self.poses)
