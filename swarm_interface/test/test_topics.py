"""The topic registry: one argument order, patterns and kinds name the same topics, parsing inverts naming."""
from __future__ import annotations

import pytest

from swarm_interface import topics as T


@pytest.mark.parametrize("kind", T.ROBOT_KINDS)
def test_a_kind_and_its_pattern_name_the_same_topic_and_parse_back(kind):
    name = T.robot_topic(kind, 12)
    assert name == T.robot_topic(T.ROBOT_PATTERNS[kind], 12)
    assert T.parse_robot_topic(name) == (12, kind)
    assert T.accepted_types(name)[0] == T.ROBOT_TYPES[kind]


def test_names_follow_the_design():
    assert T.robot_topic(T.CMD_VEL, 2) == "/robot_2/cmd_vel"
    assert T.robot_topic("pose", 3) == "/vicon/robot_3/robot_3"
    assert T.robot_topic(T.BASE_FRAME, 0) == "robot_0/base_link"


def test_foreign_topics_are_not_robot_topics():
    for topic in ("/vicon/robot_1/robot_2", "/robot_1/cmd_vel/extra", "/robot_x/odom", "/swarm/features"):
        assert T.parse_robot_topic(topic) is None
    assert T.accepted_types("/tf") == ()
    assert T.accepted_types(T.SESSION) == (T.STRING,)


def test_a_pattern_with_another_field_is_named():
    with pytest.raises(ValueError, match="robot_{n}"):
        T.robot_topic("/robot_{n}/cmd_vel", 1)


def test_the_recorded_topics_of_a_swarm():
    topics = T.interface_topics(2)
    assert list(topics)[:len(T.SWARM_TOPICS)] == list(T.SWARM_TOPICS)
    assert "/robot_1/odom" in topics and "/robot_0/scan" not in topics
    assert "/robot_0/scan" in T.interface_topics(2, scan=True)
    assert set(T.required_topics(2)) <= set(topics)
    with pytest.raises(ValueError):
        T.interface_topics(0)
