"""Sensors on hand-built scenes: lidar sectors, ground colour, bumper latch, achieved speed, observe()."""
from __future__ import annotations

import numpy as np
import pytest
from sim_testing import open_arena

from swarm_robot.robot_model import (
    BLACK,
    GRAY,
    LIDAR_RANGE,
    N_SECTORS,
    OBS_DIM,
    OBS_LABELS,
    RADIUS,
    SECTOR_NAMES,
    SECTOR_WIDTH,
    V_MAX,
    WHITE,
)
from swarm_sim_node.engine import SwarmSim

DEG = np.pi / 180
# the engine tests sector boundaries against these directions; a robot placed exactly on
# one (at a power-of-two distance, so the products are exact) is on the boundary in floats too
BOUNDARY_DIRS = np.c_[np.cos(np.arange(1, N_SECTORS) * SECTOR_WIDTH), np.sin(np.arange(1, N_SECTORS) * SECTOR_WIDTH)]


def scene(pos, theta, *, n_envs: int = 1, arena=None) -> SwarmSim:
    """A sim whose every env holds the robots at ``pos`` (N, 2) with headings ``theta`` (N,)."""
    pos, theta = np.asarray(pos, dtype=float), np.asarray(theta, dtype=float)
    sim = SwarmSim(arena or open_arena(), n_envs=n_envs, n_robots=len(pos), seed=0)
    sim.set_state(np.repeat(pos[None], n_envs, 0), np.repeat(theta[None], n_envs, 0))
    return sim


def expected_sectors(sector: int, reading: float) -> list[float]:
    out = [LIDAR_RANGE] * N_SECTORS
    out[sector] = reading
    return out


# ------------------------------------------------------------------ lidar

def test_sector_layout_constants():
    assert SECTOR_NAMES == ("front_left", "left", "back", "right", "front_right")
    assert SECTOR_WIDTH == pytest.approx(72 * DEG)
    assert OBS_LABELS == ("speed", "lidar_front_left", "lidar_left", "lidar_back", "lidar_right",
                          "lidar_front_right", "ground_gray", "ground_white", "ground_black", "bumper")
    assert OBS_DIM == 10


@pytest.mark.parametrize("n_envs", [1, 300])  # both lidar code paths (the engine switches at 256 envs)
@pytest.mark.parametrize(("bearing_deg", "sector"), [
    (0.0, 0), (36.0, 0), (71.99, 0), (72.01, 1), (108.0, 1), (143.99, 1), (144.01, 2), (180.0, 2),
    (215.99, 2), (216.01, 3), (252.0, 3), (287.99, 3), (288.01, 4), (324.0, 4), (359.99, 4), (-0.01, 4),
])
def test_bearing_selects_sector(n_envs, bearing_deg, sector):
    b = bearing_deg * DEG
    sim = scene([[0.0, 0.0], [np.cos(b), np.sin(b)]], [0.0, 0.0], n_envs=n_envs)
    lidar = sim.lidar()
    assert lidar.shape == (n_envs, 2, N_SECTORS) and lidar.dtype == np.float32
    assert np.all(lidar == lidar[:1])
    assert lidar[0, 0].tolist() == pytest.approx(expected_sectors(sector, 1.0 - RADIUS), abs=1e-6)


@pytest.mark.parametrize("n_envs", [1, 300])
@pytest.mark.parametrize("boundary", [1, 2, 3, 4])
def test_exact_boundary_belongs_to_the_sector_it_opens(n_envs, boundary):
    """Sector k holds [72k, 72(k+1)) deg: a robot exactly at 72k deg is in sector k."""
    sim = scene([[0.0, 0.0], BOUNDARY_DIRS[boundary - 1]], [0.0, 0.0], n_envs=n_envs)
    assert sim.lidar()[0, 0].tolist() == pytest.approx(expected_sectors(boundary, 1.0 - RADIUS), abs=1e-6)
    for side, sector in ((-1e-6, boundary - 1), (1e-6, boundary)):
        b = boundary * SECTOR_WIDTH + side
        sim = scene([[0.0, 0.0], [np.cos(b), np.sin(b)]], [0.0, 0.0], n_envs=n_envs)
        assert sim.lidar()[0, 0].tolist() == pytest.approx(expected_sectors(sector, 1.0 - RADIUS), abs=1e-6)


@pytest.mark.parametrize("heading", [0.7, -2.0, np.pi, 5.5, -7.0])
def test_sectors_turn_with_the_heading(heading):
    for sector in range(N_SECTORS):
        b = heading + (sector + 0.5) * SECTOR_WIDTH
        sim = scene([[0.2, -0.1], [0.2 + 0.8 * np.cos(b), -0.1 + 0.8 * np.sin(b)]], [heading, 0.0])
        assert sim.lidar()[0, 0].tolist() == pytest.approx(expected_sectors(sector, 0.8 - RADIUS), abs=1e-6)


def test_both_robots_see_each_other():
    sim = scene([[-0.5, 0.0], [0.5, 0.0]], [0.0, 0.0])
    lidar = sim.lidar()[0]
    assert lidar[0].tolist() == pytest.approx(expected_sectors(0, 1.0 - RADIUS), abs=1e-6)  # straight ahead
    assert lidar[1].tolist() == pytest.approx(expected_sectors(2, 1.0 - RADIUS), abs=1e-6)  # straight behind


@pytest.mark.parametrize(("surface", "seen"), [(1.9, True), (1.99, True), (2.1, False), (3.0, False)])
def test_lidar_range_is_capped_at_two_metres(surface, seen):
    """Readings are from the sensing robot's centre to the other body's surface."""
    sim = scene([[-1.8, 0.0], [-1.8 + RADIUS + surface, 0.0]], [0.0, 0.0])
    expected = expected_sectors(0, surface) if seen else [LIDAR_RANGE] * N_SECTORS
    assert sim.lidar()[0, 0].tolist() == pytest.approx(expected, abs=1e-6)


def test_nearest_of_several_robots_in_one_sector():
    near, far = 0.6, 1.1
    pos = [[0.0, 0.0], [far * np.cos(0.3), far * np.sin(0.3)], [near * np.cos(1.0), near * np.sin(1.0)],
           [0.9 * np.cos(0.6), 0.9 * np.sin(0.6)], [0.0, -1.5]]
    sim = scene(pos, [0.0] * 5)
    reading = sim.lidar()[0, 0]
    assert reading[0] == pytest.approx(near - RADIUS, abs=1e-6)
    assert reading[3] == pytest.approx(1.5 - RADIUS, abs=1e-6)  # right, 270 deg
    assert reading[[1, 2, 4]].tolist() == [LIDAR_RANGE] * 3


def test_single_robot_sees_nothing():
    sim = SwarmSim(open_arena(), n_envs=3, n_robots=1, seed=0)
    assert sim.lidar().shape == (3, 1, N_SECTORS)
    assert np.all(sim.lidar() == LIDAR_RANGE)
    assert sim.observe()[..., 1:6].tolist() == [[[LIDAR_RANGE] * 5]] * 3


def test_lidar_follows_motion():
    sim = scene([[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0])
    sim.set_command(np.array([[[V_MAX, 0.0], [0.0, 0.0]]]))
    sim.step()
    assert sim.lidar()[0, 0, 0] == pytest.approx(1.0 - V_MAX - RADIUS, abs=1e-6)


# ------------------------------------------------------------------ ground colour

PATCHES = [
    {"color": "white", "shape": "circle", "center": [-1.0, 0.0], "radius": 0.5},
    {"color": "black", "shape": "rectangle", "center": [0.5, 0.0], "size": [1.0, 0.5]},
    {"color": "white", "shape": "rectangle", "center": [0.0, 1.25], "size": [1.0, 0.5]},
    {"color": "black", "shape": "circle", "center": [0.25, 1.25], "radius": 0.25},
]


def colours_at(points, patches=PATCHES) -> list[int]:
    pts = np.asarray(points, dtype=float)
    sim = SwarmSim(open_arena(patches=patches), n_envs=len(pts), n_robots=1, seed=0)
    sim.set_state(pts[:, None, :], np.zeros((len(pts), 1)))
    colour = sim.ground_color()
    assert colour.shape == (len(pts), 1) and colour.dtype == np.uint8
    onehot = sim.observe()[:, 0, 6:9]
    assert np.array_equal(onehot.argmax(-1), colour[:, 0]) and np.all(onehot.sum(-1) == 1)
    assert np.array_equal(sim.ground_color(pts), colour[:, 0])
    return colour[:, 0].tolist()


def test_circle_and_rectangle_patches():
    assert colours_at([[-1.0, 0.0], [-1.2, 0.3], [0.5, 0.0], [0.9, -0.2], [0.0, -1.5], [-1.0, 0.6]]) == \
        [WHITE, WHITE, BLACK, BLACK, GRAY, GRAY]


def test_patch_edges_are_inside():
    on_edge = [[-0.5, 0.0], [-1.0, -0.5], [1.0, 0.0], [0.0, 0.25], [1.0, -0.25], [0.0, -0.25]]
    assert colours_at(on_edge) == [WHITE, WHITE, BLACK, BLACK, BLACK, BLACK]
    just_out = [[-0.5 + 1e-9, 0.0], [-1.0, -0.5 - 1e-9], [1.0 + 1e-9, 0.0], [0.5, 0.25 + 1e-9], [0.5, -0.25 - 1e-9]]
    assert colours_at(just_out) == [GRAY] * 5


def test_later_patch_paints_over_earlier():
    points = [[0.25, 1.25], [0.1, 1.25], [-0.3, 1.25]]
    assert colours_at(points) == [BLACK, BLACK, WHITE]
    swapped = PATCHES[:2] + [PATCHES[3], PATCHES[2]]
    assert colours_at(points, swapped) == [WHITE, WHITE, WHITE]


def test_no_patches_is_all_gray():
    assert colours_at([[0.0, 0.0], [1.5, 1.5]], []) == [GRAY, GRAY]


# ------------------------------------------------------------------ bumper

def test_wall_contact_latches_the_bumper_until_read():
    sim = scene([[-2.0 + RADIUS + 0.01, 0.0]], [np.pi])
    assert not sim.bumper.any()
    sim.set_command(np.array([[[V_MAX, 0.0]]]))
    sim.physics_step()  # drives 0.031 m into the outer wall 0.01 m away
    assert sim.bumper.tolist() == [[True]]
    sim.set_command(np.array([[[0.0, 0.0]]]))
    for _ in range(5):  # no more contact, the latch stays
        sim.physics_step()
        assert sim.bumper.tolist() == [[True]]
    assert sim.read_bumper().tolist() == [[True]]
    assert sim.read_bumper().tolist() == [[False]]
    sim.physics_step()  # resting against the wall is no new contact
    assert sim.read_bumper().tolist() == [[False]]


def test_robot_contact_latches_both_bumpers():
    sim = scene([[0.0, 0.0], [2 * RADIUS + 0.01, 0.0], [-1.0, -1.0]], [0.0, 0.0, 0.0])
    sim.set_command(np.array([[[V_MAX, 0.0], [0.0, 0.0], [V_MAX, 0.0]]]))
    sim.physics_step()
    assert sim.read_bumper().tolist() == [[True, True, False]]


def test_interior_wall_contact_latches():
    walls = [{"start": [0.0, -1.0], "end": [0.0, 1.0]}]
    sim = scene([[-RADIUS - 0.02, 0.0]], [0.0], arena=open_arena(walls=walls))
    sim.set_command(np.array([[[V_MAX, 0.0]]]))
    sim.physics_step()
    assert sim.read_bumper().tolist() == [[True]]
    assert sim.pos[0, 0, 0] == pytest.approx(-RADIUS, abs=1e-6)


def test_observe_reads_and_clears_the_bumper():
    sim = scene([[-2.0 + RADIUS + 0.01, 0.0]], [np.pi])
    sim.step(np.array([[[V_MAX, 0.0]]]))
    obs = sim.observe()
    assert obs.shape == (1, 1, OBS_DIM) and obs.dtype == np.float32
    assert obs[0, 0, 9] == 1.0
    assert not sim.bumper.any()
    sim.step(np.array([[[0.0, 0.0]]]))
    assert sim.observe()[0, 0, 9] == 0.0


# ------------------------------------------------------------------ speed

def test_speed_is_the_achieved_forward_speed():
    sim = scene([[0.0, 0.0], [1.0, 1.0]], [0.3, -1.0])
    assert sim.speed.tolist() == [[0.0, 0.0]]
    sim.set_command(np.array([[[0.2, 0.0], [0.1, 1.5]]]))
    sim.physics_step()
    assert sim.speed[0] == pytest.approx([0.2, 0.1], rel=1e-6)
    assert sim.observe()[0, :, 0] == pytest.approx([0.2, 0.1], rel=1e-6)


def test_speed_is_zero_when_blocked_by_a_wall():
    walls = [{"start": [0.0, -1.0], "end": [0.0, 1.0]}]
    sim = scene([[-RADIUS - 1e-9, 0.0], [2.0 - RADIUS, 0.0]], [0.0, 0.0], arena=open_arena(walls=walls))
    sim.set_command(np.array([[[V_MAX, 0.0], [V_MAX, 0.0]]]))
    for _ in range(3):
        sim.physics_step()
        assert sim.speed[0] == pytest.approx([0.0, 0.0], abs=1e-6)  # interior wall, outer wall
        assert sim.observe()[0, :, 0] == pytest.approx([0.0, 0.0], abs=1e-6)


def test_speed_is_zero_when_pushed_backwards():
    sim = scene([[0.0, 0.0], [2 * RADIUS + 0.001, 0.0]], [0.0, 0.0])
    sim.set_command(np.array([[[V_MAX, 0.0], [0.0, 0.0]]]))
    sim.physics_step()
    assert sim.speed[0, 0] == pytest.approx(V_MAX / 2, rel=0.05)  # robot 0 pushes, moving half its stride
    assert sim.speed[0, 1] == pytest.approx(V_MAX / 2, rel=0.05)  # robot 1 is pushed forwards along its heading
    sim.set_state(sim.pos.copy(), np.array([[0.0, np.pi]]))
    sim.set_command(np.array([[[V_MAX, 0.0], [0.0, 0.0]]]))
    sim.physics_step()
    assert sim.speed[0, 1] == 0.0  # pushed backwards: no forward speed


def test_set_state_clears_the_speed():
    sim = scene([[0.0, 0.0]], [0.0])
    sim.step(np.array([[[0.2, 0.0]]]))
    assert sim.speed[0, 0] > 0
    sim.set_state(sim.pos.copy(), sim.theta.copy())
    assert sim.speed[0, 0] == 0.0


def test_set_state_with_speed_and_bumper_rebuilds_a_recorded_observation():
    sim = SwarmSim(open_arena(), n_envs=2, n_robots=2, seed=0)
    pos = np.array([[[-1.0, 0.0], [1.0, 0.0]], [[0.0, -1.0], [0.0, 1.0]]])
    speed = np.array([[0.1, 0.2], [0.3, 0.0]])
    bumper = np.array([[True, False], [False, True]])
    sim.set_state(pos, np.zeros((2, 2)), speed=speed, bumper=bumper)
    obs = sim.observe()
    assert np.allclose(obs[..., OBS_LABELS.index("speed")], speed)
    assert np.array_equal(obs[..., OBS_LABELS.index("bumper")] == 1, bumper)
    sim.set_state(pos, np.zeros((2, 2)))  # defaults: standing still, latch kept (observe cleared it)
    obs = sim.observe()
    assert (obs[..., OBS_LABELS.index("speed")] == 0).all() and (obs[..., OBS_LABELS.index("bumper")] == 0).all()
