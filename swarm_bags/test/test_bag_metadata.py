"""rosbag2 metadata without a bag: QoS profiles in rosbag2's layout, their YAML form, metadata.yaml.

Publishers' QoS is given as ``rclpy.qos.QoSProfile`` objects (plain Python objects, no DDS).
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest
import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from swarm_bags.errors import BagError
from swarm_bags.metadata import (
    INFINITE,
    TopicRecord,
    build_metadata,
    parse_qos_yaml,
    qos_duration,
    qos_profile,
    qos_to_dict,
    qos_yaml,
    read_metadata,
    write_metadata,
)


def test_a_publishers_qos_profile_in_rosbag2s_layout():
    profile = QoSProfile(depth=7, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
                         deadline=Duration(seconds=1, nanoseconds=500), lifespan=Duration(nanoseconds=2**63 - 1))
    assert qos_to_dict(profile) == {
        "history": "keep_last", "depth": 7, "reliability": "best_effort", "durability": "transient_local",
        "deadline": {"sec": 1, "nsec": 500}, "lifespan": INFINITE, "liveliness": "manual_by_topic",
        "liveliness_lease_duration": {"sec": 0, "nsec": 0}, "avoid_ros_namespace_conventions": False,
    }


def test_the_default_profile_matches_the_one_the_writer_stores():
    default = qos_to_dict(QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                     durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                                     deadline=Duration(nanoseconds=-1), lifespan=Duration(nanoseconds=-1),
                                     liveliness_lease_duration=Duration(nanoseconds=-1)))
    assert default == qos_profile()


def test_unknown_policy_values_and_infinite_durations():
    odd = SimpleNamespace(history=9, depth=0, reliability=4, durability=0, liveliness=2,
                          deadline=SimpleNamespace(nanoseconds=2**64), lifespan=SimpleNamespace(nanoseconds=-5),
                          liveliness_lease_duration=SimpleNamespace(nanoseconds=3 * 10**9 + 1),
                          avoid_ros_namespace_conventions=1)
    d = qos_to_dict(odd)
    assert (d["history"], d["reliability"], d["durability"], d["liveliness"]) == (
        "unknown", "best_available", "system_default", "unknown")
    assert d["deadline"] == d["lifespan"] == INFINITE and d["deadline"] is not INFINITE
    assert d["liveliness_lease_duration"] == {"sec": 3, "nsec": 1} == qos_duration(3 * 10**9 + 1)
    assert d["avoid_ros_namespace_conventions"] is True


def test_qos_yaml_round_trips_and_unreadable_text_gives_no_profiles():
    profiles = [qos_profile(), qos_profile(reliability="best_effort", depth=1)]
    assert parse_qos_yaml(qos_yaml(profiles)) == profiles
    assert qos_yaml([]) == "" and parse_qos_yaml("") == []
    for text, parsed in {"[unclosed": [], "just text": [], "{a: 1}": [], "- 1\n- {depth: 3}\n": [{"depth": 3}]}.items():
        assert parse_qos_yaml(text) == parsed, text


def test_metadata_is_written_atomically_and_read_back(tmp_path):
    topics = [TopicRecord("/clock", "rosgraph_msgs/msg/Clock", count=3, qos_profiles=[qos_profile()])]
    info = build_metadata(file_name="b_0.mcap", topics=topics, start_ns=5, end_ns=25, custom_data={"k": "v"})
    assert info["message_count"] == 3 and info["duration"] == {"nanoseconds": 20}
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"] == [qos_profile()]
    path = write_metadata(tmp_path, info)
    assert path.name == "metadata.yaml" and not (tmp_path / "metadata.yaml.tmp").exists()
    assert read_metadata(tmp_path) == info
    assert yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]["storage_identifier"] == "mcap"
    empty = build_metadata(file_name="e_0.mcap", topics=[], start_ns=5, end_ns=25)
    assert empty["starting_time"] == {"nanoseconds_since_epoch": 0} and empty["duration"] == {"nanoseconds": 0}


@pytest.mark.parametrize("text,words", [
    ("rosbag2_bagfile_information: [unclosed\n", "unreadable metadata"),
    ("other: 1\n", "not rosbag2 metadata"),
    ("rosbag2_bagfile_information: {version: 9}\n", "lacks 'storage_identifier'"),
    ("rosbag2_bagfile_information: {version: 9, storage_identifier: sqlite3, relative_file_paths: [], "
     "topics_with_message_count: []}\n", "only mcap"),
])
def test_bad_metadata_is_refused_in_one_line(tmp_path, text, words):
    (tmp_path / "metadata.yaml").write_text(text)
    with pytest.raises(BagError, match=words):
        read_metadata(tmp_path)
    assert read_metadata(tmp_path / "nothing_here") is None
