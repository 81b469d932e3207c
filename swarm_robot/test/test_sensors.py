"""The robot's sensor model on hand-placed robots: sector bearings and boundaries, the range cap, the
ground colour of patches (the simulator's tests run the same code through the engine)."""
from __future__ import annotations

import numpy as np
import pytest

from swarm_robot.arena import parse_arena
from swarm_robot.robot_model import BLACK, GRAY, LIDAR_RANGE, RADIUS, WHITE
from swarm_robot.sensors import LARGE_BATCH, GroundSensor, SectorLidar, pairwise_offsets


@pytest.mark.parametrize("bearing_deg,sector", [(0.0, 0), (30.0, 0), (72.0, 1), (100.0, 1), (180.0, 2),
                                                (250.0, 3), (300.0, 4), (359.0, 4)])
def test_a_robot_shows_in_the_sector_of_its_bearing_at_its_surface_distance(bearing_deg, sector):
    heading = 0.4
    b = heading + np.radians(bearing_deg)
    pos = np.array([[0.0, 0.0], [1.0 * np.cos(b), 1.0 * np.sin(b)]])
    got = SectorLidar().of_poses(pos, np.array([heading, 0.0]))
    expected = np.full(5, LIDAR_RANGE, dtype=np.float32)
    expected[sector] = np.float32(1.0 - RADIUS)
    np.testing.assert_allclose(got[0], expected, atol=1e-6)


def test_ranges_are_capped_and_a_single_robot_reads_the_cap_everywhere():
    lidar = SectorLidar()
    far = lidar.of_poses(np.array([[0.0, 0.0], [3.0, 0.0]]), np.zeros(2))
    assert (far == np.float32(LIDAR_RANGE)).all()
    alone = lidar.of_poses(np.array([[0.0, 0.0]]), np.zeros(1))
    assert alone.shape == (1, 5) and (alone == np.float32(LIDAR_RANGE)).all()


def test_large_batches_read_what_small_ones_do():
    rng = np.random.default_rng(0)
    n, e = 4, LARGE_BATCH + 3
    x, y = rng.uniform(-2, 2, (n, e)), rng.uniform(-2, 2, (n, e))
    theta32 = rng.uniform(-np.pi, np.pi, (n, e)).astype(np.float32)
    cos, sin = np.cos(theta32).astype(float), np.sin(theta32).astype(float)
    diag_inf = np.where(np.eye(n, dtype=bool), np.inf, 0.0)[:, :, None]
    lidar = SectorLidar()
    big = lidar.from_pairs(*pairwise_offsets(x, y, diag_inf), cos, sin)
    small = np.concatenate([lidar.from_pairs(*pairwise_offsets(x[:, k:k + 1], y[:, k:k + 1], diag_inf),
                                             cos[:, k:k + 1], sin[:, k:k + 1]) for k in range(e)], axis=2)
    np.testing.assert_array_equal(big, small)


def test_the_ground_sensor_paints_later_patches_over_earlier_ones_edges_inclusive():
    arena = parse_arena({"version": 1, "mission": "test", "patches": [
        {"color": "white", "shape": "rectangle", "center": [0.0, 0.0], "size": [2.0, 2.0]},
        {"color": "black", "shape": "circle", "center": [1.0, 0.0], "radius": 0.5}]})
    ground = GroundSensor(arena)
    x = np.array([0.0, 1.0, 1.5, -1.0, 1.8, -1.5])
    y = np.array([0.0, 0.0, 0.0, 1.0, 0.9, -1.5])
    np.testing.assert_array_equal(ground(x, y), [WHITE, BLACK, BLACK, WHITE, GRAY, GRAY])
    assert ground(np.float64(1.0), np.float64(0.0)) == BLACK
