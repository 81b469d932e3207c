"""QoS profiles and event handling shared by the nodes.

Commands: :data:`COMMAND_QOS` (reliable, keep-all) is the profile of ``/swarm/command``,
``/swarm/beacons`` and ``/swarm/command_status`` on the behaviours node's side and in the
project's clients: no queued command is overwritten by the next one in a burst, and a
full reader history makes the writer wait instead of dropping. :func:`take_queued` lets a
callback handle every message already queued on its subscription, in order, instead of
one per executor spin (a spin costs tens of milliseconds in a node with hundreds of
entities).

Events: rclpy gives every publisher and subscription two default event handlers (incompatible
QoS, incompatible type), and the executor rebuilds its wait set from all of them every
spin: with 100 robots and five topics each that is over a thousand entities and tens of
milliseconds per spin. The per-robot topics of one kind all meet the same peers, so only
robot 0's keep the default handlers (their warnings still name a misconfigured driver);
the others get none.
"""
from __future__ import annotations

from collections.abc import Iterator

try:
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
except ImportError:  # Humble: the same classes in rclpy.qos_event (deprecated since Iron)
    from rclpy.qos_event import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from swarm_interface.topics import SENSOR_DEPTH

COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
"""Reliable, keep-all: the command, beacon and command-status topics (depth is unused with keep-all)."""
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""The behaviours node's ``/swarm/command_status`` writer, and a client that waits for its own answer.

Reliable, and transient local with the last 100 answers: a client (``swarmgail teleop``)
publishes once it sees the node's endpoints, but the node's writer may not have seen the
client's reader yet when it answers; a volatile answer was then never delivered, and the
client said "no reply" for a command the node had carried out (seen under load). Answers
carry the command's id, so a client reading the history takes only its own. Subscribers
with :data:`COMMAND_QOS` (volatile) still match and get only new answers."""
TAKE_LIMIT = 1000
"""Most queued messages :func:`take_queued` returns at once (so a flood cannot starve the node's timers)."""


def take_queued(subscription, limit: int = TAKE_LIMIT) -> Iterator:
    """Take the messages already waiting on ``subscription`` (oldest first, at most ``limit``)."""
    for _ in range(limit):
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return
        yield taken[0]


def publisher_events(i: int) -> PublisherEventCallbacks:
    """Event callbacks for robot ``i``'s publisher: rclpy's defaults for robot 0 only."""
    return PublisherEventCallbacks(use_default_callbacks=i == 0)


def subscription_events(i: int) -> SubscriptionEventCallbacks:
    """Event callbacks for robot ``i``'s subscription: rclpy's defaults for robot 0 only."""
    return SubscriptionEventCallbacks(use_default_callbacks=i == 0)


SENSOR_QOS = {"sensor_data": qos_profile_sensor_data,
              "reliable": QoSProfile(depth=SENSOR_DEPTH, reliability=ReliabilityPolicy.RELIABLE)}
"""QoS of robot sensor subscriptions by name (a ``sensor_qos`` parameter): ``sensor_data`` (best effort: matches
best-effort drivers such as the Create 3's and reliable publishers alike) or ``reliable``."""
