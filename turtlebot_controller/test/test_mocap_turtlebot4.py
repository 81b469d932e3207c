"""Motion-capture poses that must not count as fresh, the relay's array, and the TurtleBot 4 graph checks."""
from __future__ import annotations

import numpy as np
import pytest

from turtlebot_controller.core import ControllerCore
from turtlebot_controller.mocap import NS, PoseCheck, PoseRelayCore, pose_type_problem
from turtlebot_controller.turtlebot4 import TWIST, TWIST_STAMPED, cmd_vel_choice, reflex_warning


def test_occluded_non_finite_and_millimetre_poses_are_not_fresh():
    check = PoseCheck("robot 0")
    assert check.check(0.5, 0.2, 0.1, 0.3, 0).fresh
    assert "occluded" in check.check(0.0, 0.0, 0.0, 0.0, NS, quaternion_norm=0.0).problem
    assert "occluded" in check.check(0.5, 0.2, 0.1, 0.3, NS, quaternion_norm=0.0).problem
    assert "non-finite" in check.check(np.nan, 0.2, 0.1, 0.3, NS).problem
    assert "millimetres" in check.check(512.0, 220.0, 95.0, 0.3, NS).problem


def test_a_pose_repeated_bit_for_bit_goes_stale_after_the_freeze_timeout():
    check = PoseCheck("robot 0", freeze_timeout=1.0)
    assert check.check(0.5, 0.2, 0.1, 0.3, 0).fresh
    assert check.check(0.5, 0.2, 0.1, 0.3, NS // 2).fresh  # repeated, but within the timeout
    late = check.check(0.5, 0.2, 0.1, 0.3, 2 * NS)
    assert not late.fresh and "unchanged for more than 1 s" in late.problem
    assert check.check(0.5000001, 0.2, 0.1, 0.3, 2 * NS).fresh  # noise again: the subject is back
    never = PoseCheck("sim", freeze_timeout=0.0)
    assert all(never.check(0.5, 0.2, 0.0, 0.3, k * NS).fresh for k in range(10))


def test_the_core_stops_a_robot_whose_pose_freezes_and_says_why():
    core = ControllerCore(policy=lambda o: np.array([0.2, 0.0]), robots=[0], robot=0, lidar_source="scan",
                          protection=None, input_timeout=0.5, pose_freeze_timeout=1.0,
                          arena=None, observation="heading")
    for k in range(30):  # 3 s at 10 Hz: the same pose over and over, odometry and colour fresh
        now = k * NS // 10
        core.on_odom(0.2, now)
        core.on_scan(np.full(360, np.inf), 0.0, 2 * np.pi / 360, 0.1, 12.0, now)
        core.on_color(0, now)
        core.on_pose(0, 0.5, 0.2, 0.3, now)
        decision = core.step(now)
    assert decision.missing == ("pose of robot 0",) and not decision.driving
    assert any("unchanged" in w for w in decision.warnings), decision.warnings


def test_the_relay_publishes_trusted_poses_and_nan_for_stale_ones():
    relay = PoseRelayCore([0, 2], timeout=0.5, freeze_timeout=0.0)
    assert relay.on_pose(0, (1.0, 2.0, 0.1), (0.0, 0.0, 0.0, 1.0), 0.0, 0, 10).fresh
    assert not relay.on_pose(2, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), 0.0, 0, 11).fresh  # occluded
    assert not relay.on_pose(5, (1.0, 1.0, 0.1), (0.0, 0.0, 0.0, 1.0), 0.0, 0, 12).fresh  # not in the swarm
    rows = relay.rows(NS // 10)
    np.testing.assert_array_equal(rows[0], [1.0, 2.0, 0.1, 0.0, 0.0, 0.0, 1.0])
    assert np.isnan(rows[1]).all() and relay.stamp_ns == 10
    assert np.isnan(relay.rows(NS)).all()  # robot 0's pose is 1 s old: stale


def test_a_pose_topic_of_another_type_is_named_with_its_type():
    assert pose_type_problem("/vicon/tb4_1/tb4_1", ["geometry_msgs/msg/PoseStamped"]) is None
    assert pose_type_problem("/vicon/tb4_1/tb4_1", []) is None
    problem = pose_type_problem("/vicon/tb4_1/tb4_1", ["vicon_receiver/msg/Position"])
    assert "/vicon/tb4_1/tb4_1" in problem and "vicon_receiver/msg/Position" in problem and "millimetres" in problem


@pytest.mark.parametrize("configured,subscribers,chosen,problem", [
    ("auto", [TWIST_STAMPED], TWIST_STAMPED, None),
    ("auto", [TWIST], TWIST, None),
    ("auto", [], None, "no subscriber"),
    ("twist", [TWIST_STAMPED], TWIST, "does not hear it"),
    ("twist_stamped", [TWIST_STAMPED], TWIST_STAMPED, None),
    ("twist_stamped", [], TWIST_STAMPED, "no subscriber"),
])
def test_cmd_vel_follows_its_subscriber_and_names_a_mismatch(configured, subscribers, chosen, problem):
    got, why = cmd_vel_choice(configured, subscribers)
    assert got == chosen
    assert (why is None) if problem is None else (problem in why)


def test_a_bad_cmd_vel_type_is_refused():
    with pytest.raises(ValueError, match="cmd_vel_type"):
        cmd_vel_choice("twisty", [])


def test_reflexes_on_are_reported_and_off_or_unknown_are_not():
    assert "reflexes are on (REFLEX_BUMP)" in reflex_warning({"reflexes_enabled": True, "reflexes.REFLEX_BUMP": True,
                                                                "reflexes.REFLEX_PROXIMITY_SLOWDOWN": False})
    assert reflex_warning({"reflexes_enabled": True}) is not None
    assert reflex_warning({"reflexes_enabled": False, "reflexes.REFLEX_BUMP": True}) is None
    assert reflex_warning({}) is None
