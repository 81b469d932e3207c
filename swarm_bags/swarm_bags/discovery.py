"""How the recorder subscribes to a topic it discovered: the message type and the QoS, as ``ros2 bag record`` does.

Pure (no rclpy): the input is what a graph query (``get_publishers_info_by_topic``) found,
each publisher's type and offered QoS profile in rosbag2's layout
(:func:`swarm_bags.metadata.qos_to_dict`).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from swarm_interface import topics as T

from .stamps import HEADER_TYPES

ANSWER_TOPICS = frozenset({T.COMMAND_STATUS})
"""Topics offered transient local so that a client finds its own late answer, but recorded volatile: the
bag holds the answers to what was sent while it recorded, not those of earlier commands."""


@dataclass(frozen=True)
class TopicPlan:
    """How to record one topic.

    Attributes:
        msgtype: the type recorded, e.g. ``nav_msgs/msg/Odometry``.
        offered: the offered QoS profiles of the publishers of that type (rosbag2 layout), stored in the
            bag as the topic's ``offered_qos_profiles``.
        best_effort: subscribe best effort (some publisher is best effort); reliable otherwise.
        latched: subscribe transient local (every publisher is, and the topic is not one of
            :data:`ANSWER_TOPICS`), so latched messages are replayed to the recorder; volatile otherwise.
    """

    msgtype: str
    offered: list[dict[str, Any]]
    best_effort: bool
    latched: bool

    @property
    def stamped(self) -> bool:
        """Whether the messages start with a std_msgs/Header (their stamps mark simulated time)."""
        return self.msgtype in HEADER_TYPES


def plan_subscription(topic: str, publishers: Iterable[tuple[str, dict[str, Any]]], *,
                      default_type: str) -> TopicPlan:
    """The type and QoS to record ``topic`` with, given its publishers as (type, offered QoS profile).

    The type is the first of the topic's accepted types (:func:`swarm_interface.topics.accepted_types`,
    ``(default_type,)`` for a topic outside the interface) that some publisher offers; only the
    publishers of that type count for the QoS, which matches every one of them.
    Raises ValueError, naming the offered and expected types, when no publisher offers an accepted type.
    """
    publishers = list(publishers)
    offered = {msgtype for msgtype, _ in publishers}
    accepted = T.accepted_types(topic) or (default_type,)
    msgtype = next((t for t in accepted if t in offered), None)
    if msgtype is None:
        raise ValueError(f"published as {', '.join(sorted(offered))}, expected {accepted[0]}")
    profiles = [qos for t, qos in publishers if t == msgtype]
    return TopicPlan(msgtype=msgtype, offered=profiles,
                     best_effort=any(p["reliability"] == "best_effort" for p in profiles),
                     latched=topic not in ANSWER_TOPICS and all(p["durability"] == "transient_local"
                                                                for p in profiles))
