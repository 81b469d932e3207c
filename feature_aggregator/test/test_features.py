"""Swarm features against hand-computed values on hand-built trajectories."""
import math

import numpy as np
import pytest

from feature_aggregator.features import (
    AVERAGE_SPEED,
    COLOR_TRAVEL_TIME,
    COVERAGE,
    FEATURE_LABELS,
    GROUPING,
    N_FEATURES,
    VISITS,
    VISITS_BLACK_BLACK,
    VISITS_BLACK_WHITE,
    VISITS_WHITE_BLACK,
    VISITS_WHITE_WHITE,
    SwarmFeatures,
    cell_index,
    grouping,
)
from swarm_robot.robot_model import BLACK, GRAY, WHITE

G, W, B = GRAY, WHITE, BLACK


def test_labels_and_indices():
    assert N_FEATURES == 23 == len(FEATURE_LABELS)
    assert FEATURE_LABELS[:3] == ("average_speed", "grouping", "coverage_c0_r0")
    assert FEATURE_LABELS[2:6] == ("coverage_c0_r0", "coverage_c1_r0", "coverage_c2_r0", "coverage_c3_r0")
    assert FEATURE_LABELS[6] == "coverage_c0_r1"
    assert FEATURE_LABELS[17] == "coverage_c3_r3"
    assert FEATURE_LABELS[18:] == (
        "visits_white_white",
        "visits_white_black",
        "visits_black_white",
        "visits_black_black",
        "color_travel_time",
    )
    assert (AVERAGE_SPEED, GROUPING, COVERAGE, VISITS, COLOR_TRAVEL_TIME) == (0, 1, slice(2, 18), slice(18, 22), 22)
    assert (VISITS_WHITE_WHITE, VISITS_WHITE_BLACK, VISITS_BLACK_WHITE, VISITS_BLACK_BLACK) == (18, 19, 20, 21)


def test_cell_index():
    points = np.array([
        [-2.0, -2.0],   # col 0, row 0
        [-1.5, -1.5],   # col 0, row 0
        [-1.0, -2.0],   # col 1, row 0 (lower edge belongs to the cell)
        [1.99, -2.0],   # col 3, row 0
        [-2.0, -1.0],   # col 0, row 1
        [0.5, 0.5],     # col 2, row 2
        [-0.2, 1.2],    # col 1, row 3
        [2.0, 2.0],     # upper bound is in the last cell
        [2.5, -3.0],    # outside: clipped to col 3, row 0
        [np.nan, 0.0],  # no cell
    ])
    assert cell_index(points).tolist() == [0, 0, 1, 3, 4, 10, 13, 15, 3, -1]
    assert cell_index(points.reshape(2, 5, 2)).shape == (2, 5)


def test_grouping_and_speed_batched():
    pos = np.array([
        [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 0.0]],    # centroid (1, 0): distances 1, 1, 0, 0
        [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]],  # square: all sqrt(2)
    ])
    np.testing.assert_allclose(grouping(pos), [0.5, math.sqrt(2)])
    sf = SwarmFeatures(n_envs=2, n_robots=4)
    speeds = np.array([[0.1, 0.3, 0.0, 0.2], [0.31, 0.31, 0.0, -0.2]])  # sign is ignored
    f = sf.update(positions=pos, speeds=speeds, colors=np.zeros((2, 4), np.uint8), dt=1.0)
    assert f.shape == (2, 23) and f.dtype == np.float64
    np.testing.assert_allclose(f[:, AVERAGE_SPEED], [0.15, 0.205])
    np.testing.assert_allclose(f[:, GROUPING], [0.5, math.sqrt(2)])


def _centre(cell):
    """Centre of a coverage cell (index = row * 4 + col)."""
    row, col = divmod(cell, 4)
    return [-1.5 + col, -1.5 + row]


def test_coverage_sweep_every_cell_two_envs():
    # env 0: one robot sweeps cells 0, 1, ..., 15 with dt = 1 s
    # env 1: one robot sweeps cells 15, 14, ..., 0 with dt = 0.5 s
    sf = SwarmFeatures(n_envs=2, n_robots=1)
    dt = np.array([1.0, 0.5])
    zeros = np.zeros((2, 1))
    for k in range(16):
        pos = np.array([[_centre(k)], [_centre(15 - k)]])
        f = sf.update(positions=pos, speeds=zeros, colors=zeros.astype(np.uint8), dt=dt)
        if k == 0:
            # first update after reset ages by dt too, the occupied cell is 0
            np.testing.assert_array_equal(f[0, COVERAGE], [0.0] + [1.0] * 15)
            np.testing.assert_array_equal(f[1, COVERAGE], [0.5] * 15 + [0.0])
        if k == 1:
            np.testing.assert_array_equal(f[0, COVERAGE], [1.0, 0.0] + [2.0] * 14)
            np.testing.assert_array_equal(f[1, COVERAGE], [1.0] * 14 + [0.0, 0.5])
    # env 0: cell k last visited at update k -> 15 - k seconds ago
    np.testing.assert_array_equal(
        f[0, COVERAGE], [15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0])
    # env 1: cell k last visited at update 15 - k -> 0.5 * k seconds ago
    np.testing.assert_array_equal(
        f[1, COVERAGE], [0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5, 5, 5.5, 6, 6.5, 7, 7.5])
    assert f[0, FEATURE_LABELS.index("coverage_c3_r0")] == 12  # cell 3: x in [1, 2), y in [-2, -1)
    np.testing.assert_array_equal(sf.time, [16.0, 8.0])


def test_coverage_two_robots_dt_zero_and_varying():
    sf = SwarmFeatures(n_envs=1, n_robots=2)
    still = np.zeros((1, 2))
    gray = np.zeros((1, 2), np.uint8)
    pos = np.array([[[-1.5, -1.5], [1.5, 1.5]]])  # cells 0 and 15
    f = sf.update(positions=pos, speeds=still, colors=gray, dt=0.0)
    np.testing.assert_array_equal(f[0, COVERAGE], np.zeros(16))
    f = sf.update(positions=pos, speeds=still, colors=gray, dt=2.0)
    np.testing.assert_array_equal(f[0, COVERAGE], [0] + [2] * 14 + [0])
    pos = np.array([[[0.5, -1.5], [1.5, 1.5]]])  # robot 0 moves to cell 2
    f = sf.update(positions=pos, speeds=still, colors=gray, dt=0.25)
    np.testing.assert_array_equal(f[0, COVERAGE], [0.25, 2.25, 0] + [2.25] * 12 + [0])


# Colour sequences, one column per update.
# env 0, dt = 1 s (times 1..9):
#   robot A: G W G G B B W G W
#     t2 enters W: first patch, not counted; t3 leaves W; t5 enters B: W->B, travel 2;
#     t7 B->W directly: B->W, travel 0; t8 leaves W; t9 enters W: W->W, travel 1
#   robot B: B B G G G B G W W
#     starts on B (initial state, last patch B); t3 leaves; t6 enters B: B->B, travel 3;
#     t7 leaves; t8 enters W: B->W, travel 1
# env 1, dt = 0.5 s (times 0.5..4.5):
#   robot A: W W B G B B B B B
#     starts on W; t1.5 W->B directly, travel 0; t2 leaves; t2.5 enters B: B->B, travel 0.5
#   robot B: G G 7 7 W 7 W W W   (code 7 is not a patch: treated as gray)
#     t2.5 enters W: first patch, not counted; t3 leaves; t3.5 enters W: W->W, travel 0.5
COLORS = np.array([
    [[G, W, G, G, B, B, W, G, W],
     [B, B, G, G, G, B, G, W, W]],
    [[W, W, B, G, B, B, B, B, B],
     [G, G, 7, 7, W, 7, W, W, W]],
], dtype=np.uint8)  # (env, robot, update)
# expected (WW, WB, BW, BB) and travel time after each update
VISITS_0 = [[0, 0, 0, 0]] * 4 + [[0, 1, 0, 0], [0, 1, 0, 1], [0, 1, 1, 1], [0, 1, 2, 1], [1, 1, 2, 1]]
TRAVEL_0 = [0, 0, 0, 0, 2.0, 5 / 2, 5 / 3, 6 / 4, 7 / 5]
VISITS_1 = [[0, 0, 0, 0]] * 2 + [[0, 1, 0, 0]] * 2 + [[0, 1, 0, 1]] * 2 + [[1, 1, 0, 1]] * 3
TRAVEL_1 = [0, 0, 0, 0, 0.25, 0.25, 1 / 3, 1 / 3, 1 / 3]


def _run_colours(sf):
    pos = np.zeros((2, 2, 2))
    for t in range(COLORS.shape[2]):
        f = sf.update(positions=pos, speeds=np.zeros((2, 2)), colors=COLORS[:, :, t], dt=np.array([1.0, 0.5]))
        np.testing.assert_array_equal(f[0, VISITS], VISITS_0[t], err_msg=f"env 0, update {t}")
        np.testing.assert_array_equal(f[1, VISITS], VISITS_1[t], err_msg=f"env 1, update {t}")
        np.testing.assert_allclose(f[:, COLOR_TRAVEL_TIME], [TRAVEL_0[t], TRAVEL_1[t]], err_msg=f"update {t}")
    return f


def test_colour_visits_and_travel_time():
    sf = SwarmFeatures(n_envs=2, n_robots=2)
    f = _run_colours(sf)
    assert f[0, VISITS_WHITE_WHITE] == 1 and f[0, VISITS_WHITE_BLACK] == 1
    assert f[0, VISITS_BLACK_WHITE] == 2 and f[0, VISITS_BLACK_BLACK] == 1
    np.testing.assert_allclose(f[:, COLOR_TRAVEL_TIME], [1.4, 1 / 3])
    np.testing.assert_array_equal(sf.time, [9.0, 4.5])
    assert sf.last_patch.tolist() == [[W, W], [B, W]]


def test_env_mask_reset():
    sf = SwarmFeatures(n_envs=2, n_robots=2)
    before = _run_colours(sf).copy()
    sf.reset(np.array([True, False]))
    assert sf.time.tolist() == [0.0, 4.5]
    assert sf.features[0].tolist() == [0.0] * 23
    # env 0 after reset: robot A on gray (its last patch W is forgotten), robot B on black
    pos = np.array([[[-1.5, -1.5], [-1.5, -1.5]], [[0.0, 0.0], [0.0, 0.0]]])  # env 0: cell 0; env 1: cell 10
    colors = np.array([[G, B], [B, W]], np.uint8)
    f = sf.update(positions=pos, speeds=np.zeros((2, 2)), colors=colors, dt=1.0)
    np.testing.assert_array_equal(f[0, COVERAGE], [0] + [1] * 15)
    np.testing.assert_array_equal(f[0, VISITS], [0, 0, 0, 0])  # initial state: robot B has not entered B
    np.testing.assert_array_equal(f[1, VISITS], VISITS_1[-1])  # env 1 continues, nothing new
    # env 1 coverage continued: its robots sat at (0, 0), cell 10, for 9 updates of 0.5 s
    # (every other cell 4.5 s), and stay there for this update of 1 s
    np.testing.assert_array_equal(f[1, COVERAGE], [5.5] * 10 + [0] + [5.5] * 5)
    # env 0: robot A enters B, its first patch since reset: not counted; robot B stays on B
    f = sf.update(positions=pos, speeds=np.zeros((2, 2)), colors=np.array([[B, B], [B, W]], np.uint8), dt=1.0)
    np.testing.assert_array_equal(f[0, VISITS], [0, 0, 0, 0])
    # robot B of env 0 goes B -> W directly: counted B->W with travel 0 (its last patch is the spawn patch)
    f = sf.update(positions=pos, speeds=np.zeros((2, 2)), colors=np.array([[B, W], [B, W]], np.uint8), dt=1.0)
    np.testing.assert_array_equal(f[0, VISITS], [0, 0, 1, 0])
    assert f[0, COLOR_TRAVEL_TIME] == 0.0
    # reset by indices
    sf.reset([1])
    assert sf.visits.tolist() == [[0, 0, 1, 0], [0, 0, 0, 0]]
    assert before[1, COLOR_TRAVEL_TIME] == pytest.approx(1 / 3)


def test_batched_matches_single_envs():
    rng = np.random.default_rng(0)
    e, n, steps = 4, 3, 30
    batched = SwarmFeatures(n_envs=e, n_robots=n)
    singles = [SwarmFeatures(n_envs=1, n_robots=n) for _ in range(e)]
    dt = rng.uniform(0.0, 1.0, size=e)
    for _ in range(steps):
        pos = rng.uniform(-2.2, 2.2, size=(e, n, 2))
        spd = rng.uniform(0.0, 0.31, size=(e, n))
        col = rng.choice(np.array([G, G, W, B], np.uint8), size=(e, n))
        f = batched.update(positions=pos, speeds=spd, colors=col, dt=dt)
        for i, s in enumerate(singles):
            np.testing.assert_allclose(
                f[i], s.update(positions=pos[i:i + 1], speeds=spd[i:i + 1], colors=col[i:i + 1], dt=dt[i])[0])
    assert batched.visits.sum() > 0


def test_input_validation():
    sf = SwarmFeatures(n_envs=2, n_robots=3)
    ok = dict(positions=np.zeros((2, 3, 2)), speeds=np.zeros((2, 3)), colors=np.zeros((2, 3), np.uint8))
    with pytest.raises(ValueError):
        sf.update(**{**ok, "positions": np.zeros((2, 3))}, dt=1.0)
    with pytest.raises(ValueError):
        sf.update(**{**ok, "colors": np.zeros((3, 2))}, dt=1.0)
    with pytest.raises(ValueError):
        sf.update(**ok, dt=-0.1)
    with pytest.raises(TypeError):
        SwarmFeatures(2, 3)  # keyword-only
    with pytest.raises(ValueError):
        sf.reset(np.array([True]))
