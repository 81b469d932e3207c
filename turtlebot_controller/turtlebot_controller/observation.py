"""The 10-value local observation of one robot, rebuilt from TurtleBot 4 topics.

|v| from odometry; the 5 lidar sectors either from every robot's motion-capture pose
(:class:`PoseLidar`: the simulator's own lidar, which sees only robots, exactly what
the policy was trained on) or from the LaserScan (``sectors_from_scan``, which on a
real robot also sees walls, people and cables); the ground colour from the
``ground_color`` topic or, on a real robot without ground sensors, a virtual sensor
(the arena's patches under the pose); and the bumper latched since the last
observation. A beyond-paper observation set appends its extras
(:class:`swarm_robot.observation_sets.LocalExtras`: the heading of the pose, the
last coloured patch) to the 10 values.
"""
from __future__ import annotations

import math
from array import array

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.observation_sets import LocalExtras
from swarm_robot.robot_model import BLACK, GRAY, LIDAR_RANGE, N_SECTORS, OBS_DIM, RADIUS, SECTOR_WIDTH, WHITE
from swarm_robot.sensors import CAP32, GroundSensor, SectorLidar, sectors_from_scan

FAR = 1.0e4
"""Distance (m) at which robots without a pose are parked, beyond every sector."""


class PoseLidar:
    """The lidar sectors of robots from their world poses: the simulator's lidar
    (:class:`~swarm_robot.sensors.SectorLidar`) on those poses.

    Args:
        n_robots: robots in the swarm (the focal robot included).
    """

    def __init__(self, *, n_robots: int):
        self.n_robots = int(n_robots)
        self._lidar = SectorLidar()
        self._parked = np.stack((FAR * (1.0 + np.arange(self.n_robots)), np.full(self.n_robots, FAR)), axis=-1)
        bounds = np.arange(1, N_SECTORS) * SECTOR_WIDTH  # SectorLidar's half-plane tests, for one robot
        self._bound_cos, self._bound_sin = np.cos(bounds).tolist(), np.sin(bounds).tolist()
        self._cap = float(CAP32)

    def sectors(self, pos: np.ndarray, theta: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
        """Sector readings (N, 5) float32 m of every robot from positions (N, 2) m and headings (N,) rad;
        robots not ``known`` (N,) are seen by nobody."""
        pos, theta = np.asarray(pos, dtype=float), np.asarray(theta, dtype=float)
        if known is not None:
            pos = np.where(np.asarray(known)[:, None], pos, self._parked)
            theta = np.where(known, theta, 0.0)
        return self._lidar.of_poses(pos, theta)

    def sectors_of(self, i: int, pos, theta) -> np.ndarray:
        """Robot ``i``'s row of :meth:`sectors` (5,) float32 m (every robot known; ``pos`` (N, 2) and ``theta``
        (N,) as arrays or lists): the same arithmetic on robot i's pairs only, in float64 scalars (a control
        step needs only its own robot's, and for a few robots numpy's per-call cost is most of the work).

        Bit-identical to :class:`~swarm_robot.sensors.SectorLidar`: the same float64 operations in the same
        order, the ranges rounded to float32 as it rounds them, and each sector's minimum over the robots in
        it (SectorLidar adds ``HIDE`` to the others' ranges, which puts them beyond the cap)."""
        if self.n_robots == 1:
            return np.full(N_SECTORS, LIDAR_RANGE, dtype=np.float32)
        theta32 = np.asarray(theta, dtype=np.float32)
        c, s = float(np.cos(theta32)[i]), float(np.sin(theta32)[i])
        xy = pos.tolist() if isinstance(pos, np.ndarray) else pos
        xi, yi = xy[i]
        bc, bs = self._bound_cos, self._bound_sin
        ranges, sectors = [], []
        for j, (xj, yj) in enumerate(xy):
            if j == i:
                continue
            dx, dy = xi - xj, yi - yj
            ranges.append(math.sqrt(dx * dx + dy * dy) - RADIUS)
            behind, right = dx * c + dy * s, dy * c - dx * s
            if right <= 0:
                sectors.append((right * bc[0] <= behind * bs[0]) + (right * bc[1] <= behind * bs[1]))
            else:
                sectors.append((right * bc[2] <= behind * bs[2]) + (right * bc[3] <= behind * bs[3]) + 2)
        out = [self._cap] * N_SECTORS
        for r, k in zip(array("f", ranges), sectors):  # array("f"): float32, rounded as numpy rounds
            if r < out[k]:
                out[k] = r
        return np.array(out, dtype=np.float32)


class LocalObservation:
    """Latest sensor readings of one robot, assembled into the policy's observation.

    Args:
        arena: when given, the ground colour is looked up from the pose (virtual sensor).
        observation: the observation set (:mod:`swarm_robot.observation_sets`); its heading is the pose's yaw.
    """

    def __init__(self, *, arena: Arena | None = None, observation: str = "paper"):
        self._ground = GroundSensor(arena) if arena is not None else None
        self.speed = 0.0
        self.sectors = np.full(N_SECTORS, LIDAR_RANGE, dtype=np.float32)
        self.color = GRAY
        self.bumper = False
        self.pose: tuple[float, float, float] | None = None
        self.scan_seen = False
        self.extras = LocalExtras(observation, (1, 1))

    def set_speed(self, v: float) -> None:
        """Forward speed (m/s) from odometry; non-finite readings are ignored."""
        if math.isfinite(v):
            self.speed = abs(float(v))

    def set_scan(self, ranges, angle_min: float, angle_increment: float, range_max: float, range_min: float = 0.0):
        """Sectors from a scan (beam k at ``angle_min + k * angle_increment`` rad from the heading)."""
        self.sectors = sectors_from_scan(np.asarray(ranges), angle_min, angle_increment, range_max, range_min=range_min)
        self.scan_seen = True

    def set_sectors(self, sectors: np.ndarray) -> None:
        """Sectors (5,) m computed elsewhere (:class:`PoseLidar`)."""
        self.sectors = np.minimum(np.asarray(sectors, dtype=np.float32), np.float32(LIDAR_RANGE))
        self.scan_seen = True

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        """World pose (m, m, rad); drives the virtual ground sensor when an arena is set."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            return
        self.pose = (x, y, yaw)
        if self._ground is not None:
            self.color = int(self._ground(np.float64(x), np.float64(y)))

    def set_color(self, code: int) -> None:
        self.color = int(code) if int(code) in (GRAY, WHITE, BLACK) else GRAY

    def hit(self) -> None:
        """Latch a bumper contact until the next :meth:`read`."""
        self.bumper = True

    def read(self) -> np.ndarray:
        """The observation (10 + K,) float32; clears the bumper latch and updates the patch memory.
        ValueError if the set reads the heading and no pose has arrived."""
        if self.extras.needs_heading and self.pose is None:
            raise ValueError("observation: the policy reads the heading, but no pose of this robot has arrived")
        obs = np.zeros(OBS_DIM + self.extras.size, dtype=np.float32)
        obs[0] = self.speed
        obs[1:6] = self.sectors
        obs[6 + self.color] = 1.0
        obs[9] = float(self.bumper)
        if self.extras.size:
            yaw = self.pose[2] if self.pose is not None else 0.0  # unread unless the set needs the heading
            obs[OBS_DIM:] = self.extras.update(np.array([[yaw]]), np.array([[self.color]]))[0, 0]
        self.bumper = False
        return obs
