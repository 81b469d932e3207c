"""The scene core: poses, clock, trails, behaviours and the compact frame, without ROS."""
import json
import math

import numpy as np
import pytest

from swarm_ui.scene import SceneState


def state_message(behaviors, targets, beacons=()):
    return {"stamp": 0, "behaviors": list(behaviors), "targets": list(targets), "beacons": list(beacons)}


def test_a_frame_holds_every_robot_in_flat_lists_with_nulls_before_the_first_pose():
    scene = SceneState(n_robots=3)
    scene.set_pose(1, 100, 0.5, -0.25, math.pi / 2)
    frame = scene.frame(0.0)
    assert frame["x"] == [None, 500, None] and frame["y"] == [None, -250, None]  # mm
    assert frame["th"][1] == 1571  # mrad
    assert frame["t"] is None and frame["rtf"] is None
    assert frame["b"] == [-1, -1, -1]
    assert len(frame["features"]) == 23 and all(v is None for v in frame["features"])
    json.dumps(frame, allow_nan=False)  # strict JSON: no NaN reaches a page


def test_older_or_non_finite_poses_are_ignored():
    scene = SceneState(n_robots=1)
    scene.set_pose(0, 200, 1.0, 1.0, 0.0)
    scene.set_pose(0, 100, 2.0, 2.0, 0.0)
    scene.set_pose(0, 300, math.nan, 2.0, 0.0)
    assert scene.pos[0].tolist() == [1.0, 1.0] and scene.pose_ns[0] == 200


def test_trails_take_one_point_per_period_of_simulated_time_and_clear_on_a_new_episode():
    scene = SceneState(n_robots=2, trail_length=4, trail_period=0.5)
    for step in range(20):  # 0.1 s steps, robot 0 moves along x
        t = step * 100_000_000
        scene.set_clock(t, wall=step * 0.1)
        scene.set_pose(0, t, step * 0.1, 0.0, 0.0)
        scene.set_pose(1, t, 0.0, 1.0, 0.0)
        scene.frame(step * 0.1)
    trail = scene.trails()
    assert trail.shape == (2, 4, 2)
    assert trail[0, :, 0] == pytest.approx([0.0, 0.5, 1.0, 1.5])  # oldest first, 0.5 s apart
    assert np.all(trail[1] == [0.0, 1.0])
    scene.new_episode()
    assert np.isnan(scene.trails()).all()
    frame = scene.frame(2.0)
    assert frame["trail"][0] == [1900, 0]  # one fresh point (mm) after the reset
    assert "trail" not in scene.frame(2.0)  # sent again only when a point is added


def test_the_real_time_factor_is_simulated_over_wall_seconds_and_zero_when_the_clock_stalls():
    scene = SceneState(n_robots=1, rtf_window=3.0)
    for k in range(11):
        scene.set_clock(k * 200_000_000, wall=k * 0.1)  # 0.2 s of sim per 0.1 s of wall
    assert scene.real_time_factor(1.0) == pytest.approx(2.0)
    assert scene.real_time_factor(10.0) == 0.0


def test_behaviour_state_sets_codes_targets_and_beacons_and_a_bad_one_is_refused():
    scene = SceneState(n_robots=3)
    beacon = {"id": "b0", "center": [0.0, 0.0], "radius": 0.3, "behavior": "stop"}
    scene.set_behavior_state(state_message(["stop", "come", "deploy"], [None, [1.0, -1.0], None], [beacon]))
    frame = scene.frame(0.0)
    assert frame["b"] == [0, 2, 4] and frame["tx"] == [None, 1000, None] and frame["ty"] == [None, -1000, None]
    assert frame["beacons"] == [beacon]
    with pytest.raises(ValueError, match="behaviors: must list 3"):
        scene.set_behavior_state(state_message(["stop"], [None]))
    assert scene.frame(0.0)["b"] == [0, 2, 4]


def test_rewards_add_up_to_the_return_until_a_new_episode():
    scene = SceneState(n_robots=1)
    for r in (1.0, 2.5, -0.5):
        scene.add_reward(r)
    frame = scene.frame(0.0)
    assert (frame["reward"], frame["return"], frame["rewards"]) == (-0.5, 3.0, 3)
    scene.new_episode()
    assert scene.frame(0.0)["return"] == 0.0


def test_features_must_have_23_values():
    scene = SceneState(n_robots=1)
    scene.set_features(np.arange(23.0))
    assert scene.frame(0.0)["features"][22] == 22.0
    with pytest.raises(ValueError, match="23 values"):
        scene.set_features([1.0, 2.0])


def test_a_frame_for_100_robots_stays_compact():
    scene = SceneState(n_robots=100)
    rng = np.random.default_rng(0)
    for k in range(40):
        scene.set_clock(k * 100_000_000, wall=k * 0.1)
        for i, (x, y) in enumerate(rng.uniform(-2, 2, (100, 2))):
            scene.set_pose(i, k * 100_000_000, x, y, 0.3)
        frame = scene.frame(k * 0.1)
        if "trail" in frame:
            assert len(json.dumps(frame)) < 40_000
    assert len(json.dumps(scene.frame(4.0))) < 8_000  # no trail: none was added since the previous frame
