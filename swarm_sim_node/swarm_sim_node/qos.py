"""QoS event handling for nodes with a topic per robot.

rclpy gives every publisher and subscription two default event handlers (incompatible
QoS, incompatible type), and the executor rebuilds its wait set from all of them every
spin: with 100 robots and five topics each that is over a thousand entities and tens of
milliseconds per spin. The per-robot topics of one kind all meet the same peers, so only
robot 0's keep the default handlers (their warnings still name a misconfigured driver);
the others get none.
"""
from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks


def publisher_events(i: int) -> PublisherEventCallbacks:
    """Event callbacks for robot ``i``'s publisher: rclpy's defaults for robot 0 only."""
    return PublisherEventCallbacks(use_default_callbacks=i == 0)


def subscription_events(i: int) -> SubscriptionEventCallbacks:
    """Event callbacks for robot ``i``'s subscription: rclpy's defaults for robot 0 only."""
    return SubscriptionEventCallbacks(use_default_callbacks=i == 0)
