"""Mission rewards on explicit inputs."""
import numpy as np
import pytest

from feature_aggregator.features import AVERAGE_SPEED, GROUPING, N_FEATURES, SwarmFeatures
from feature_aggregator.rewards import REWARD_FORMULAS, MissionReward, feature_reward
from swarm_robot.missions import MISSIONS
from swarm_robot.robot_model import BLACK, GRAY, RADIUS, WHITE

G, W, B = GRAY, WHITE, BLACK


def _features(speeds, groupings):
    f = np.zeros((len(speeds), N_FEATURES))
    f[:, AVERAGE_SPEED] = speeds
    f[:, GROUPING] = groupings
    f[:, 2:] = 7.0  # other features must not matter
    return f


FEATURES = _features([0.0, 0.1, 0.31], [0.5, 2.0, 0.0])


def _reward(mission, features=FEATURES, **kwargs):
    r = MissionReward(mission=mission, n_envs=len(features), n_robots=2, **kwargs)
    out = r.step(features=features, positions=np.zeros((len(features), 2, 2)), colors=np.zeros((len(features), 2)))
    assert out.shape == (len(features),) and out.dtype == np.float64
    return out


def test_missions_listed():
    assert MISSIONS == ("standing_still", "full_speed", "controlled_speed", "aggregation", "dispersion", "foraging")
    assert set(REWARD_FORMULAS) == set(MISSIONS)
    with pytest.raises(ValueError):
        MissionReward(mission="flocking", n_envs=1, n_robots=1)


def test_speed_missions():
    np.testing.assert_allclose(_reward("standing_still"), [0.0, -0.1, -0.31])
    np.testing.assert_allclose(_reward("full_speed"), [0.0, 0.1, 0.31])
    np.testing.assert_allclose(_reward("controlled_speed"), [-0.1, 0.0, -0.21], atol=1e-12)
    np.testing.assert_allclose(_reward("controlled_speed", target_speed=0.2), [-0.2, -0.1, -0.11])


def test_grouping_missions_with_floor():
    # grouping 0.5, 2.0 and 0 (floored to the robot radius 0.17 m)
    assert RADIUS == 0.17
    np.testing.assert_allclose(_reward("aggregation"), [2.0, 0.5, 1 / 0.17])
    np.testing.assert_allclose(_reward("dispersion"), [-2.0, -0.5, -1 / 0.17])
    np.testing.assert_allclose(_reward("aggregation", grouping_floor=1.0), [1.0, 0.5, 1.0])
    # pure function on a whole (T, E, 23) trajectory
    np.testing.assert_allclose(feature_reward("full_speed", np.stack([FEATURES, FEATURES])), [[0.0, 0.1, 0.31]] * 2)


def test_coinciding_robots_keep_reward_finite():
    sf = SwarmFeatures(n_envs=2, n_robots=3)
    pos = np.array([[[0.3, -0.4]] * 3, [[0.0, 0.0], [1.0, 0.0], [0.5, 0.0]]])  # env 0: all at one point
    f = sf.update(positions=pos, speeds=np.zeros((2, 3)), colors=np.zeros((2, 3), np.uint8), dt=1.0)
    assert f[0, GROUPING] < 1e-12  # 0 up to rounding of the centroid
    np.testing.assert_allclose(f[1, GROUPING], 1 / 3)
    for mission, expected in (("aggregation", [1 / 0.17, 3.0]), ("dispersion", [-1 / 0.17, -3.0])):
        r = MissionReward(mission=mission, n_envs=2, n_robots=3).step(features=f, positions=pos)
        assert np.isfinite(r).all()
        np.testing.assert_allclose(r, expected)


# Foraging colours (env, robot, step). Source = black, nest = white.
# env 0: s1 B picks; s2 A picks (B already loaded); s3 nothing; s4 both deliver;
#        s5 nothing (empty on the nest); s6 A picks; s7 B picks (A loaded: no second item)
# env 1: robot A stays on the nest, empty: never scores; robot B alternates B, W, ... then gray
FORAGING = np.array([
    [[G, B, B, W, W, B, B],
     [B, B, G, W, W, G, B]],
    [[W, W, W, W, W, W, W],
     [B, W, B, W, B, W, G]],
], dtype=np.uint8)
EXPECTED = np.array([[10, 10, 0, 20, 0, 10, 10], [10, 10, 10, 10, 10, 10, 0]], dtype=float)
CARRYING = [
    [[False, True], [False, True]],
    [[True, True], [False, False]],
    [[True, True], [False, True]],
    [[False, False], [False, False]],
    [[False, False], [False, True]],
    [[True, False], [False, False]],
    [[True, True], [False, False]],
]


def test_foraging_pick_up_and_delivery():
    r = MissionReward(mission="foraging", n_envs=2, n_robots=2)
    f = np.zeros((2, N_FEATURES))
    for t in range(FORAGING.shape[2]):
        out = r.step(features=f, positions=np.zeros((2, 2, 2)), colors=FORAGING[:, :, t])
        np.testing.assert_array_equal(out, EXPECTED[:, t], err_msg=f"step {t}")
        assert r.carrying.tolist() == CARRYING[t], f"step {t}"
    assert r.picked_up.tolist() == [4, 3] and r.delivered.tolist() == [2, 3]


def test_foraging_reset_mask_drops_items():
    r = MissionReward(mission="foraging", n_envs=2, n_robots=1)
    f = np.zeros((2, N_FEATURES))
    assert r.step(features=f, colors=np.array([[B], [B]])).tolist() == [10, 10]
    r.reset(np.array([True, False]))
    assert r.carrying.tolist() == [[False], [True]]
    assert r.picked_up.tolist() == [0, 1]
    # env 0 lost its item: no delivery on the nest; env 1 delivers
    assert r.step(features=f, colors=np.array([[W], [W]])).tolist() == [0, 10]
    with pytest.raises(ValueError):
        r.step(features=f)  # foraging needs colours


def test_foraging_swapped_zones_and_item_reward():
    r = MissionReward(mission="foraging", n_envs=1, n_robots=1, nest_color=BLACK, source_color=WHITE, item_reward=1.0)
    f = np.zeros((1, N_FEATURES))
    assert [r.step(features=f, colors=np.array([[c]]))[0] for c in (B, W, W, B)] == [0.0, 1.0, 0.0, 1.0]
