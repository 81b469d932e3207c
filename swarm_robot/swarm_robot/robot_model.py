"""The simplified TurtleBot 4 model of the paper (Table I) and the local observation layout.

Units: metres, seconds, radians. The arena is 4 m x 4 m with x, y in [-2, 2].
"""
from __future__ import annotations

import numpy as np

V_MAX = 0.31
"""Maximum linear velocity (m/s); the robot never reverses, so v is in [0, V_MAX]."""
W_MAX = 1.9
"""Maximum angular velocity magnitude (rad/s); w is in [-W_MAX, W_MAX]."""
RADIUS = 0.17
"""Body radius (m)."""
ARENA_HALF = 2.0
"""Half side of the square arena (m): x, y in [-ARENA_HALF, ARENA_HALF]."""
LIDAR_RANGE = 2.0
"""Sector reading when no robot is in the sector (m)."""
N_SECTORS = 5
SECTOR_WIDTH = 2.0 * np.pi / N_SECTORS
"""Sector width (rad); sector k covers bearings [k, k+1) * 72 deg, counter-clockwise from the heading."""
SECTOR_NAMES = ("front_left", "left", "back", "right", "front_right")

GRAY, WHITE, BLACK = 0, 1, 2
"""Ground colour codes, as published on /robot_i/ground_color (std_msgs/UInt8)."""
COLOR_NAMES = ("gray", "white", "black")

OBS_LABELS = (
    "speed",
    *(f"lidar_{name}" for name in SECTOR_NAMES),
    *(f"ground_{name}" for name in COLOR_NAMES),
    "bumper",
)
"""The 10 local observation values in order: |v| (m/s), 5 lidar sectors (m), colour one-hot, bumper."""
OBS_DIM = len(OBS_LABELS)
ACT_DIM = 2
"""Action: (v, w) in m/s and rad/s."""

ACTION_LOW = np.array([0.0, -W_MAX])
ACTION_HIGH = np.array([V_MAX, W_MAX])


def clamp_action(action: np.ndarray, v_max: float = V_MAX) -> np.ndarray:
    """Clamp (..., 2) commands (v, w) to the robot's limits; non-finite entries become 0.

    A NaN or infinite component is never integrated: the whole command of that robot
    becomes a stop (v = 0, w = 0).
    """
    action = np.asarray(action, dtype=np.float64)
    bad = ~np.isfinite(action).all(axis=-1, keepdims=True)
    out = np.clip(np.where(bad, 0.0, action), ACTION_LOW, (min(v_max, V_MAX), W_MAX))
    return out
