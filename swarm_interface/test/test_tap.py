"""A Tap takes every queued message of its subscriptions in order, with or without message info, and
names a publisher whose QoS cannot serve a checked subscription."""
import time

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import UInt32

from swarm_interface.tap import Tap

pytestmark = pytest.mark.ros
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def owner():
    """A node in a context of its own, shut down after the test."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield Node("tap_owner", context=context)
    finally:
        rclpy.try_shutdown(context=context)


def matched(publishers) -> float:
    """Wait until every publisher has a subscriber; returns a deadline 30 s from the call."""
    deadline = time.monotonic() + 30
    while not all(p.get_subscription_count() for p in publishers):
        assert time.monotonic() < deadline, "the tap's subscriptions did not match"
        time.sleep(0.01)
    return deadline


def test_a_drain_takes_every_queued_message_in_order_and_stops_at_shutdown(owner):
    tap = Tap(owner)
    got, infos = {"a": [], "b": []}, []
    tap.subscribe(UInt32, "/tap_test/a", lambda data: got["a"].append(deserialize_message(data, UInt32).data), QOS)
    tap.subscribe(UInt32, "/tap_test/b", lambda data, info: (got["b"].append(deserialize_message(data, UInt32).data),
                                                              infos.append(info)), QOS, with_info=True)
    pubs = {k: owner.create_publisher(UInt32, f"/tap_test/{k}", QOS) for k in got}
    deadline = matched(pubs.values())
    for k in range(200):
        pubs["a"].publish(UInt32(data=k))
        pubs["b"].publish(UInt32(data=1000 + k))
    while len(got["a"]) < 200 or len(got["b"]) < 200:
        assert time.monotonic() < deadline, {k: len(v) for k, v in got.items()}
        tap.drain(0.05)
    assert got == {"a": list(range(200)), "b": list(range(1000, 1200))}
    assert all(info["received_timestamp"] > 0 for info in infos)
    assert tap.drain(0.0) == 0
    rclpy.shutdown(context=owner.context)
    with pytest.raises(ExternalShutdownException):
        tap.drain(0.0)
    tap.destroy()
    owner.destroy_node()


def test_a_checked_subscription_names_each_incompatible_publisher_once(owner):
    tap = Tap(owner)
    tap.subscribe(UInt32, "/tap_test/checked", lambda data: None, QOS, check_qos=True)
    tap.subscribe(UInt32, "/tap_test/unchecked", lambda data: None, QOS)
    best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    owner.create_publisher(UInt32, "/tap_test/checked", QOS)
    owner.create_publisher(UInt32, "/tap_test/checked", best_effort)
    owner.create_publisher(UInt32, "/tap_test/unchecked", best_effort)
    deadline = time.monotonic() + 30
    while len(tap.node.get_publishers_info_by_topic("/tap_test/checked")) < 2:
        assert time.monotonic() < deadline, "the publishers were not discovered"
        time.sleep(0.01)
    warnings = tap.check_qos()
    assert len(warnings) == 1 and "'/tap_test/checked', offering incompatible QoS" in warnings[0], warnings
    assert warnings[0].endswith("from it: Best effort publisher and reliable subscription"), warnings
    assert tap.check_qos() == []
    tap.destroy()
    owner.destroy_node()


def test_subscriptions_beyond_a_participants_share_go_to_new_participants_and_are_all_drained(owner):
    tap = Tap(owner, readers_per_participant=2)
    tap.reserve(5)
    assert tap.participants == 3 and tap.drain(0.0) == 0  # reserved participants without subscriptions
    got = {k: [] for k in "abcde"}
    for k in got:
        tap.subscribe(UInt32, f"/tap_share/{k}",
                      lambda data, k=k: got[k].append(deserialize_message(data, UInt32).data), QOS)
    assert tap.participants == 3
    contexts = {id(p.context) for p in tap._participants}
    assert len(contexts) == 3 and tap.node.context is owner.context
    pubs = {k: owner.create_publisher(UInt32, f"/tap_share/{k}", QOS) for k in got}
    deadline = matched(pubs.values())
    for n in range(50):
        for pub in pubs.values():
            pub.publish(UInt32(data=n))
    while any(len(v) < 50 for v in got.values()):
        assert time.monotonic() < deadline, {k: len(v) for k, v in got.items()}
        tap.drain(0.01)
    assert got == {k: list(range(50)) for k in got}
    extra = [p.context for p in tap._participants[1:]]
    tap.destroy()
    assert not any(c.ok() for c in extra) and owner.context.ok()
