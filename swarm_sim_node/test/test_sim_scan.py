"""The simulated laser scan (ray casting against robot bodies) and the sector rebuild from a scan."""
import numpy as np
import pytest

from swarm_robot.arena import Arena, Shape
from swarm_robot.robot_model import LIDAR_RANGE, RADIUS, SECTOR_WIDTH
from swarm_robot.sensors import sectors_from_scan
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.scan import SCAN_RANGE_MAX, cast_scan

WIDE = Arena(mission="standing_still", spawn_zones=(Shape("rectangle", (0.0, 0.0), size=(4.0, 4.0)),))
INC = 2 * np.pi / 360


def brute_force_scan(pos, theta, beams=360, range_max=SCAN_RANGE_MAX):
    """Every beam against every other robot's circle, one at a time."""
    e, n, _ = pos.shape
    out = np.full((e, n, beams), np.inf)
    for env in range(e):
        for i in range(n):
            angles = theta[env, i] + np.arange(beams) * 2 * np.pi / beams
            u = np.stack([np.cos(angles), np.sin(angles)], -1)
            for j in range(n):
                if i == j:
                    continue
                c = pos[env, j] - pos[env, i]
                b = u @ c
                disc = b * b - (c @ c - RADIUS ** 2)
                t = b - np.sqrt(np.maximum(disc, 0.0))
                hit = (disc >= 0) & (t > 0) & (t <= range_max)
                out[env, i] = np.where(hit, np.minimum(out[env, i], t), out[env, i])
    return out


def test_cast_scan_equals_brute_force_ray_casting():
    sim = SwarmSim(WIDE, n_envs=3, n_robots=12, seed=4)
    got = cast_scan(sim.pos, sim.theta)
    want = brute_force_scan(sim.pos, sim.theta)
    assert got.shape == (3, 12, 360) and got.dtype == np.float32
    assert np.array_equal(np.isfinite(got), np.isfinite(want))
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=2e-5)


def test_a_beam_through_a_robot_centre_reads_its_surface_distance():
    pos = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, -0.5]]])
    theta = np.array([[0.0, np.pi / 2, 0.0]])
    scan = cast_scan(pos, theta)[0]
    assert scan[0, 0] == pytest.approx(1.0 - RADIUS, abs=1e-6)  # beam 0 = straight ahead
    assert scan[0, 270] == pytest.approx(0.5 - RADIUS, abs=1e-6)  # 270 deg ccw = right
    assert scan[1, 90] == pytest.approx(1.0 - RADIUS, abs=1e-6)  # robot 1 faces +y: robot 0 on its left
    assert np.isinf(scan[0, 90])
    alone = cast_scan(pos[:, :1], theta[:, :1])
    assert alone.shape == (1, 1, 360) and np.isinf(alone).all()


CROWD = Arena(mission="standing_still", spawn_zones=(Shape("rectangle", (0.0, 0.0), size=(2.4, 2.4)),))
"""8 robots in a 2.4 m square: most sectors see a robot within the 2 m cap."""


def test_sectors_from_a_simulated_scan_match_the_simulator_lidar():
    """Equal within 1 mm, except where the beams hitting a robot straddle a sector border.

    ``SwarmSim.lidar()`` files a robot under the sector of its centre; the scan sees a
    run of consecutive beams hitting bodies (one robot, or several whose bodies overlap
    in bearing) and files the run under one sector. So a reading may differ only where
    the run holding the robot it shows crosses the border, and every reading of
    either is some robot's surface distance (or the cap).
    """
    sim = SwarmSim(CROWD, n_envs=200, n_robots=8, seed=1)
    got = sectors_from_scan(cast_scan(sim.pos, sim.theta), 0.0, INC, SCAN_RANGE_MAX)
    want = sim.lidar()
    assert (want == LIDAR_RANGE).mean() < 0.45  # the comparison is about distances, not caps
    close = np.abs(got - want) < 1e-3
    assert close.mean() > 0.97

    offset = sim.pos[:, None, :, :] - sim.pos[:, :, None, :]  # (E, i, j, 2): j seen from i
    dist = np.linalg.norm(offset, axis=-1)
    surface = dist - RADIUS
    bearing = np.arctan2(offset[..., 1], offset[..., 0]) - sim.theta[:, :, None]
    half_width = np.arcsin(np.minimum(RADIUS / np.where(dist > 0, dist, np.inf), 1.0)) + INC
    for e, i, k in np.argwhere(~close):
        others = (np.arange(sim.n_robots) != i) & (surface[e, i] < SCAN_RANGE_MAX)
        readings = [r for r in (got[e, i, k], want[e, i, k]) if r < LIDAR_RANGE]
        seen = others & (np.abs(surface[e, i, :, None] - readings) < 1e-3).any(-1)
        assert len(readings) == sum((np.abs(surface[e, i, others] - r) < 1e-3).any() for r in readings), (e, i, k)
        # the run of bodies overlapping in bearing that holds the robots seen, as an angle interval
        centre = bearing[e, i, np.flatnonzero(seen)[0]]
        rel = (bearing[e, i] - centre + np.pi) % (2 * np.pi) - np.pi
        lo, hi = (rel - half_width[e, i])[seen].min(), (rel + half_width[e, i])[seen].max()
        grown = True
        while grown:
            joins = others & (rel - half_width[e, i] <= hi) & (rel + half_width[e, i] >= lo)
            new_lo, new_hi = (rel - half_width[e, i])[joins].min(), (rel + half_width[e, i])[joins].max()
            grown = (new_lo, new_hi) != (lo, hi)
            lo, hi = new_lo, new_hi
        borders = (np.array([k, k + 1]) * SECTOR_WIDTH - centre + np.pi) % (2 * np.pi) - np.pi
        assert ((lo <= borders) & (borders <= hi)).any(), \
            f"env {e} robot {i} sector {k}: scan {got[e, i, k]} vs lidar {want[e, i, k]}, no border crossed"


def test_sectors_ignore_invalid_returns_and_cap_at_the_lidar_range():
    ranges = np.full(360, np.inf, dtype=np.float32)
    ranges[10] = 0.5        # front-left
    ranges[100] = np.nan    # left: not a return
    ranges[180] = 0.0       # back: a real lidar's "no return"
    ranges[250] = 2.7       # right: beyond the sector cap
    ranges[300] = 4.0       # front-right: beyond range_max
    out = sectors_from_scan(ranges, 0.0, INC, 3.0)
    assert out.tolist() == [0.5, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE]


def test_sectors_follow_angle_min_and_count_a_straddling_robot_once():
    # a real TurtleBot 4 scan starts at -pi: the same world seen from the same heading
    pos = np.array([[[0.0, 0.0], [0.6 * np.cos(1.2), 0.6 * np.sin(1.2)]]])  # robot 1 at 68.8 deg: sector 0 near 1
    theta = np.zeros((1, 2))
    scan = cast_scan(pos, theta)[0, 0]
    rolled = np.roll(scan, 180)  # beam k now at -pi + k deg
    a = sectors_from_scan(scan, 0.0, INC, SCAN_RANGE_MAX)
    b = sectors_from_scan(rolled, -np.pi, INC, SCAN_RANGE_MAX)
    assert np.array_equal(a, b)
    assert a[0] == pytest.approx(0.6 - RADIUS, abs=1e-3) and a[1] == LIDAR_RANGE  # its body spans both sectors


def test_a_partial_scan_does_not_wrap_around():
    # 20 beams from -10 deg to 9 deg: the first is in sector 4 (front-right), the last in sector 0
    ranges = np.full(20, 2.5, dtype=np.float32)
    ranges[0], ranges[1] = 0.5, 0.6
    ranges[18], ranges[19] = 0.45, 0.4
    out = sectors_from_scan(ranges, np.deg2rad(-10.0), np.deg2rad(1.0), 3.0)
    assert out[4] == pytest.approx(0.5) and out[0] == pytest.approx(0.4)


def test_bad_shapes_and_angles_are_refused():
    with pytest.raises(ValueError, match="positions must be"):
        cast_scan(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="increment"):
        sectors_from_scan(np.ones(10), 0.0, 0.0, 3.0)
