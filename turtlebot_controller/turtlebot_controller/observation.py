"""The 10-value local observation of one robot, rebuilt from TurtleBot 4 topics.

|v| from odometry, the 5 lidar sectors from the LaserScan (``sectors_from_scan``, the
same function the simulator's scan is checked against), the ground colour from the
``ground_color`` topic or, on a real robot without ground sensors, a virtual sensor
(the arena's patches under the Vicon pose), and the bumper latched since the last
observation.
"""
from __future__ import annotations

import numpy as np

from swarm_sim_node.arena import Arena
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.robot_model import BLACK, GRAY, LIDAR_RANGE, N_SECTORS, OBS_DIM, WHITE
from swarm_sim_node.scan import sectors_from_scan


class LocalObservation:
    """Latest sensor readings of one robot, assembled into the policy's observation.

    Args:
        arena: when given, the ground colour is looked up from the pose (virtual sensor).
    """

    def __init__(self, *, arena: Arena | None = None):
        self._ground = SwarmSim(arena, n_envs=1, n_robots=1) if arena is not None else None
        self.speed = 0.0
        self.sectors = np.full(N_SECTORS, LIDAR_RANGE, dtype=np.float32)
        self.color = GRAY
        self.bumper = False
        self.pose: tuple[float, float, float] | None = None
        self.scan_seen = False

    def set_speed(self, v: float) -> None:
        """Forward speed (m/s) from odometry; non-finite readings are ignored."""
        if np.isfinite(v):
            self.speed = abs(float(v))

    def set_scan(self, ranges, angle_min: float, angle_increment: float, range_max: float, range_min: float = 0.0):
        self.sectors = sectors_from_scan(np.asarray(ranges), angle_min, angle_increment, range_max, range_min=range_min)
        self.scan_seen = True

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        """World pose (m, m, rad); drives the virtual ground sensor when an arena is set."""
        if not all(np.isfinite((x, y, yaw))):
            return
        self.pose = (x, y, yaw)
        if self._ground is not None:
            self.color = int(self._ground.ground_color(np.array([[x, y]]))[0])

    def set_color(self, code: int) -> None:
        self.color = int(code) if int(code) in (GRAY, WHITE, BLACK) else GRAY

    def hit(self) -> None:
        """Latch a bumper contact until the next :meth:`read`."""
        self.bumper = True

    def read(self) -> np.ndarray:
        """The observation (10,) float32; clears the bumper latch."""
        obs = np.zeros(OBS_DIM, dtype=np.float32)
        obs[0] = self.speed
        obs[1:6] = self.sectors
        obs[6 + self.color] = 1.0
        obs[9] = float(self.bumper)
        self.bumper = False
        return obs
