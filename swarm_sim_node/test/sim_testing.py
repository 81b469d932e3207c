"""Helpers shared by the simulator tests: shipped arena paths and hand-built scenes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from swarm_robot.arena import Arena, load_arena, parse_arena
from swarm_robot.robot_model import RADIUS

ARENA_DIR = Path(__file__).resolve().parents[2] / "ros2_ws" / "config" / "arenas"
MISSION_ARENAS = ("standing_still", "full_speed", "controlled_speed", "aggregation", "dispersion", "foraging")


def shipped_arena(name: str) -> Arena:
    """One of the arena files in ``ros2_ws/config/arenas`` by stem (``"walls_demo"``)."""
    return load_arena(ARENA_DIR / f"{name}.json")


def open_arena(**fields) -> Arena:
    """An empty 4 m x 4 m arena whose spawn zone is the whole floor, with ``fields`` overriding keys."""
    data = {"version": 1, "mission": "test",
            "spawn_zones": [{"shape": "rectangle", "center": [0.0, 0.0], "size": [4.0, 4.0]}]}
    data.update(fields)
    return parse_arena(data)


def min_pair_distance(pos: np.ndarray) -> np.ndarray:
    """Smallest centre distance (E,) between two robots of each env; ``pos`` (E,N,2); inf for N = 1."""
    d = pos[:, :, None, :] - pos[:, None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    n = pos.shape[1]
    dist[:, np.arange(n), np.arange(n)] = np.inf
    return dist.min(axis=(1, 2))


def wall_distance(pos: np.ndarray, start, end) -> np.ndarray:
    """Distance (...) from robot centres ``pos`` (..., 2) to the segment start-end (metres)."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    ab = b - a
    t = np.clip(((pos - a) @ ab) / (ab @ ab), 0.0, 1.0)
    d = pos - (a + t[..., None] * ab)
    return np.hypot(d[..., 0], d[..., 1])


def crosses(p: np.ndarray, q: np.ndarray, start, end) -> np.ndarray:
    """Mask (...) of moves p -> q ((..., 2) each) that properly intersect the segment start-end."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)

    def orient(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    return (orient(a, b, p) * orient(a, b, q) < 0) & (orient(p, q, a) * orient(p, q, b) < 0)


def ring_scene(n_robots: int, center, neighbours: dict[int, tuple[float, float]], far: np.ndarray) -> np.ndarray:
    """Positions (N, 2): robot 0 at ``center``, robot j at (angle rad, centre distance m) from it, the rest at
    ``far``."""
    pos = np.zeros((n_robots, 2))
    rest = [i for i in range(1, n_robots) if i not in neighbours]
    pos[rest] = far[: len(rest)]
    pos[0] = center
    for j, (angle, dist) in neighbours.items():
        pos[j] = np.asarray(center) + dist * np.array([np.cos(angle), np.sin(angle)])
    return pos


def touching(distance_gap: float = 1e-6) -> float:
    """Centre distance (m) of two bodies ``distance_gap`` apart."""
    return 2 * RADIUS + distance_gap
