"""The controller's pure core: inputs in, one safe command out per control step.

:class:`ControllerCore` holds the latest readings of one robot (odometry, scan,
motion-capture poses of the swarm, ground colour, bumper), each stamped with the time
(ns, the node's clock: simulated time against the simulator) it arrived. Each
:meth:`ControllerCore.step` either

* stops the robot (zero command) while an input it needs has never arrived or is
  older than ``input_timeout`` (``Decision.missing`` names them), or
* runs the policy on its observation (the 10 values, then the extras of its
  observation set), passes the command through the
  hardware protection layer (:class:`swarm_robot.protection.HardwareProtection`,
  the one the simulator models) and sends it, unless it is non-finite (then a stop,
  ``Decision.problem`` says why); a command outside the robot's limits is clamped to
  them (and ``problem`` says so).

A pose refreshes its robot only when :class:`~turtlebot_controller.mocap.PoseCheck` trusts it
(finite, not all zeros, in metres, not frozen); ``Decision.warnings`` names the inputs that
arrive but are not trusted.

Inputs needed: ``odom`` always; ``scan`` with ``lidar_source="scan"`` or protection;
with ``lidar_source="poses"`` the pose of every robot in ``robots``; the own pose
when the ground colour comes from the arena or the observation reads the heading, and
``ground_color`` unless it comes from the arena.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, clamp_action
from turtlebot_controller.mocap import FREEZE_TIMEOUT, PoseCheck, Verdict
from turtlebot_controller.observation import LocalObservation, PoseLidar

LIDAR_SOURCES = ("poses", "scan")
NS = 1_000_000_000


@dataclass(frozen=True)
class Decision:
    """One control step's outcome."""

    cmd: np.ndarray
    """(v m/s, w rad/s) to publish, within the robot's limits."""
    missing: tuple[str, ...] = ()
    """Inputs never received or older than the timeout (then ``cmd`` is a stop)."""
    protecting: bool = False
    """The protection layer replaced the policy's command."""
    problem: str | None = None
    """What was wrong with the policy's output (non-finite: stop; out of limits: clamped)."""
    obs: np.ndarray | None = None
    """The observation (10 + K,) the policy acted on (None when stopped for missing inputs)."""
    newest_age: float | None = None
    """Seconds from the newest input's stamp (the data's time, not its arrival) to this step."""
    warnings: tuple[str, ...] = ()
    """Inputs that arrive but are not trusted (an occluded, frozen or mis-scaled pose), latest reason each."""

    @property
    def driving(self) -> bool:
        return not self.missing


class ControllerCore:
    """One robot's policy, observation, freshness checks and protection layer.

    Args:
        policy: ``policy(obs (10 + K,)) -> (2,)`` (v m/s, w rad/s), e.g. an exported MlpPolicy.
        observation: the policy's observation set (an MlpPolicy's ``observation``; K extras).
        robots: the robot ids of the swarm whose poses feed the lidar (the focal robot included).
        robot: the focal robot's id.
        lidar_source: "poses" (the trained lidar: other robots from their poses) or "scan".
        arena: with an arena, the ground colour is looked up under the own pose.
        protection: the hardware protection layer (shape ()), or None.
        input_timeout: seconds after which an input counts as stale.
        scan_yaw: yaw (rad) of the laser frame in the robot's base frame (added to the beam angles).
        pose_freeze_timeout: seconds after which an unchanged pose counts as frozen (0: never, for the
            simulator's exact poses); see :class:`~turtlebot_controller.mocap.PoseCheck`.
    """

    def __init__(self, *, policy: Callable[[np.ndarray], np.ndarray], robots: Sequence[int], robot: int,
                 observation: str = "paper",
                 lidar_source: str = "poses", arena: Arena | None = None,
                 protection: HardwareProtection | None = None, input_timeout: float = 0.5, scan_yaw: float = 0.0,
                 pose_freeze_timeout: float = FREEZE_TIMEOUT):
        robots = [int(r) for r in robots]
        if robot not in robots:
            raise ValueError(f"robots: must include the controlled robot {robot}, got {robots}")
        if len(set(robots)) != len(robots):
            raise ValueError(f"robots: ids must be unique, got {robots}")
        if lidar_source not in LIDAR_SOURCES:
            raise ValueError(f"lidar_source: must be one of {LIDAR_SOURCES}, got {lidar_source!r}")
        if not (np.isfinite(input_timeout) and input_timeout > 0):
            raise ValueError(f"input_timeout: must be a positive number of seconds, got {input_timeout}")
        if protection is not None and protection.shape != ():
            raise ValueError(f"protection: one robot's layer has shape (), got {protection.shape}")
        self.policy = policy
        self.robots = tuple(robots)
        self.robot = int(robot)
        self._me = self.robots.index(self.robot)
        self.lidar_source = lidar_source
        self.arena = arena
        self.protection = protection
        self.timeout_ns = int(input_timeout * NS)
        self.scan_yaw = float(scan_yaw)
        self.obs = LocalObservation(arena=arena, observation=observation)
        self.pose_lidar = PoseLidar(n_robots=len(robots)) if lidar_source == "poses" else None
        n = len(robots)
        self._pos = [[0.0, 0.0] for _ in range(n)]
        """Latest trusted position (m) of each robot, in ``robots`` order (floats: the lidar reads them as such)."""
        self._theta = [0.0] * n
        self._index = {r: k for k, r in enumerate(self.robots)}
        self._pose_names = {r: f"pose of robot {r}" for r in self.robots}
        self._seen: dict[str, int] = {}
        """Arrival (ns) of the latest (for a pose: the latest trusted) message of each input."""
        self._stamp: dict[str, int] = {}
        """Data stamp (ns) of the latest message of each input, as its header says."""
        self._needed: tuple[bool, tuple[str, ...]] | None = None
        self._blocked, self._turn = False, 1.0
        self._pose_checks = {r: PoseCheck(f"pose of robot {r}", freeze_timeout=pose_freeze_timeout) for r in robots}
        self._warnings: dict[int, str] = {}

    # -------------------------------------------------------------- inputs

    @property
    def needed(self) -> tuple[str, ...]:
        """Names of the inputs a step needs fresh."""
        key = self.protection is not None  # the only setting a caller may change after construction
        if self._needed is None or self._needed[0] != key:
            self._needed = key, self._inputs_needed()
        return self._needed[1]

    def _inputs_needed(self) -> tuple[str, ...]:
        out = ["odom"]
        if self.lidar_source == "scan" or self.protection is not None:
            out.append("scan")
        if self.lidar_source == "poses":
            out += [f"pose of robot {r}" for r in self.robots]
        elif self.arena is not None or self.obs.extras.needs_heading:
            out.append(f"pose of robot {self.robot}")
        if self.arena is None:
            out.append("ground_color")
        return tuple(out)

    def _arrived(self, name: str, now_ns: int, stamp_ns: int | None) -> None:
        self._seen[name] = now_ns
        self._stamp[name] = now_ns if stamp_ns is None else stamp_ns

    def on_odom(self, v: float, now_ns: int, stamp_ns: int | None = None) -> None:
        """Forward speed (m/s) from odometry, arrived at ``now_ns``, stamped ``stamp_ns`` (default: arrival)."""
        self.obs.set_speed(v)
        self._arrived("odom", now_ns, stamp_ns)

    def on_scan(self, ranges, angle_min: float, angle_increment: float, range_min: float, range_max: float,
                now_ns: int, stamp_ns: int | None = None) -> None:
        """A LaserScan (m; beam k at ``angle_min + k * angle_increment`` rad in the laser frame).

        ValueError (the scan is ignored) if its angles are unusable.
        """
        a0 = angle_min + self.scan_yaw
        if self.lidar_source == "scan":
            self.obs.set_scan(ranges, a0, angle_increment, range_max, range_min)
        elif not (math.isfinite(angle_min) and math.isfinite(angle_increment) and angle_increment != 0):
            raise ValueError(f"angle_min {angle_min} and angle_increment {angle_increment} must be finite, "
                             f"the increment non-zero")
        if self.protection is not None:
            r = np.asarray(ranges, dtype=np.float64)
            r = np.where(r <= range_max, r, np.inf)
            blocked, turn = self.protection.detect(r, a0, angle_increment, range_min)
            self._blocked, self._turn = bool(blocked), float(turn)
        self._arrived("scan", now_ns, stamp_ns)

    def on_pose(self, robot: int, x: float, y: float, yaw: float, now_ns: int, stamp_ns: int | None = None, *,
                z: float = 0.0, quaternion_norm: float = 1.0) -> Verdict:
        """World pose (m, m, rad; height ``z`` m; the received quaternion's norm) of robot ``robot``; used only
        if trusted (the returned verdict). Robots not in the swarm are ignored."""
        k = self._index.get(robot)
        if k is None:
            return Verdict(False)
        verdict = self._pose_checks[robot].check(x, y, z, yaw, now_ns, quaternion_norm)
        if not verdict.fresh:
            if verdict.problem:
                self._warnings[robot] = verdict.problem
            return verdict
        if self._warnings:
            self._warnings.pop(robot, None)
        self._pos[k] = [float(x), float(y)]
        self._theta[k] = float(yaw)
        name = self._pose_names[robot]
        self._seen[name] = now_ns
        self._stamp[name] = now_ns if stamp_ns is None else stamp_ns
        if k == self._me:
            self.obs.set_pose(x, y, yaw)
        return verdict

    def on_color(self, code: int, now_ns: int) -> None:
        self.obs.set_color(code)
        self._arrived("ground_color", now_ns, None)

    def on_bump(self) -> None:
        """A bumper contact (latched until the next step)."""
        self.obs.hit()

    # -------------------------------------------------------------- stepping

    def inputs_since(self, stamp_ns: int) -> bool:
        """Whether every needed input has a message (for a pose: a trusted one) stamped ``stamp_ns`` or later."""
        stamps = self._stamp
        for name in self.needed:
            if stamps.get(name, -1) < stamp_ns:
                return False
        return True

    def missing(self, now_ns: int) -> tuple[str, ...]:
        """The needed inputs never received or older than the timeout at ``now_ns``."""
        seen, timeout = self._seen, self.timeout_ns
        return tuple(name for name in self.needed if (t := seen.get(name)) is None or now_ns - t > timeout)

    def step(self, now_ns: int) -> Decision:
        """The command for the control step at ``now_ns`` (see the module docstring)."""
        missing = self.missing(now_ns)
        if missing:
            if self.protection is not None:
                self.protection.reset()
            return Decision(cmd=np.zeros(2), missing=missing, warnings=self.warnings)
        if self.pose_lidar is not None:
            self.obs.set_sectors(self.pose_lidar.sectors_of(self._me, self._pos, self._theta))
        bumped = self.obs.bumper
        obs = self.obs.read()
        raw = np.asarray(self.policy(obs), dtype=np.float64).reshape(-1)
        problem = None
        if raw.shape != (2,) or not np.isfinite(raw).all():
            problem = f"policy output {raw.tolist()} is not a finite (v, w): robot stopped"
            return Decision(cmd=np.zeros(2), problem=problem, obs=obs, warnings=self.warnings)
        cmd = clamp_action(raw)
        if not np.array_equal(cmd, raw):
            problem = (f"policy output (v={raw[0]:g}, w={raw[1]:g}) outside v in [{ACTION_LOW[0]}, {ACTION_HIGH[0]}] "
                       f"m/s, |w| <= {ACTION_HIGH[1]} rad/s: clamped")
        protecting = False
        if self.protection is not None:
            cmd = self.protection.filter(cmd, bumper=bumped, blocked=self._blocked, turn=self._turn)
            protecting = bool(self.protection.active)
        newest = max(self._stamp[name] for name in self.needed if name in self._stamp)
        # only the protection's own command can leave the limits: the policy's is clamped already
        return Decision(cmd=clamp_action(cmd) if protecting else cmd, protecting=protecting, problem=problem,
                        obs=obs, newest_age=(now_ns - newest) / NS, warnings=self.warnings)

    @property
    def warnings(self) -> tuple[str, ...]:
        """Why the untrusted inputs are not used (see :attr:`Decision.warnings`)."""
        return tuple(self._warnings[r] for r in sorted(self._warnings))
