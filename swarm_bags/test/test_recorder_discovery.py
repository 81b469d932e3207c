"""The type and QoS the recorder subscribes to a discovered topic with, from its publishers (no DDS)."""
from __future__ import annotations

import pytest

from swarm_bags.discovery import ANSWER_TOPICS, plan_subscription
from swarm_bags.metadata import qos_profile
from swarm_interface import topics as T

RELIABLE = qos_profile()
BEST_EFFORT = qos_profile(reliability="best_effort")
LATCHED = qos_profile(durability="transient_local", depth=1)


def test_the_qos_matches_every_publisher():
    odom = T.robot_topic("odom", 0)
    plan = plan_subscription(odom, [(T.ROBOT_TYPES["odom"], RELIABLE)], default_type="unused/msg/Type")
    assert (plan.msgtype, plan.best_effort, plan.latched, plan.stamped) == (T.ROBOT_TYPES["odom"], False, False, True)
    plan = plan_subscription(odom, [(T.ROBOT_TYPES["odom"], RELIABLE), (T.ROBOT_TYPES["odom"], BEST_EFFORT)],
                             default_type="unused/msg/Type")
    assert plan.best_effort and plan.offered == [RELIABLE, BEST_EFFORT]


def test_latched_only_when_every_publisher_is_and_never_for_answers():
    plan = plan_subscription(T.SESSION, [(T.STRING, LATCHED), (T.STRING, LATCHED)], default_type=T.STRING)
    assert plan.latched and not plan.best_effort and not plan.stamped
    assert not plan_subscription(T.SESSION, [(T.STRING, LATCHED), (T.STRING, RELIABLE)],
                                 default_type=T.STRING).latched
    assert T.COMMAND_STATUS in ANSWER_TOPICS
    assert not plan_subscription(T.COMMAND_STATUS, [(T.STRING, LATCHED)], default_type=T.STRING).latched


def test_the_first_accepted_type_offered_is_recorded_and_only_its_publishers_count():
    cmd_vel = T.robot_topic("cmd_vel", 1)
    plan = plan_subscription(cmd_vel, [(T.TWIST_STAMPED, BEST_EFFORT), (T.TWIST, RELIABLE)], default_type=T.TWIST)
    assert plan.msgtype == T.TWIST and plan.offered == [RELIABLE] and not plan.best_effort
    plan = plan_subscription(cmd_vel, [(T.TWIST_STAMPED, BEST_EFFORT)], default_type=T.TWIST)
    assert plan.msgtype == T.TWIST_STAMPED and plan.best_effort and plan.stamped


def test_a_topic_outside_the_interface_takes_its_given_type():
    plan = plan_subscription("/extra", [("std_msgs/msg/Bool", RELIABLE)], default_type="std_msgs/msg/Bool")
    assert plan.msgtype == "std_msgs/msg/Bool"


def test_no_accepted_type_offered_names_both():
    with pytest.raises(ValueError, match=r"published as std_msgs/msg/String, std_msgs/msg/UInt8, "
                                         r"expected nav_msgs/msg/Odometry"):
        plan_subscription(T.robot_topic("odom", 0), [("std_msgs/msg/UInt8", RELIABLE), (T.STRING, RELIABLE)],
                          default_type="unused/msg/Type")
