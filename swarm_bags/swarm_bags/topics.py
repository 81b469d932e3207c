"""The interface topics a demonstration bag holds, their message types and classes.

Topic names follow the project's topic interface (DESIGN.md): ``/robot_i/...`` per
robot, ``/vicon/robot_i/robot_i`` poses, ``/swarm/...`` for the swarm, ``/clock``.
Message types are ROS 2 names (``geometry_msgs/msg/Twist``).
"""
from __future__ import annotations

import importlib
import re
from typing import Any

CLOCK = "/clock"
SESSION = "/swarm/session"
COMMAND = "/swarm/command"
BEACONS = "/swarm/beacons"
COMMAND_STATUS = "/swarm/command_status"
FEATURES = "/swarm/features"
REWARD = "/swarm/reward"

STRING = "std_msgs/msg/String"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"

SWARM_TOPICS = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    COMMAND: STRING,
    BEACONS: STRING,
    COMMAND_STATUS: STRING,
    FEATURES: "std_msgs/msg/Float32MultiArray",
    REWARD: "std_msgs/msg/Float32",
}
"""Swarm-level topics recorded by default, name -> message type."""

ROBOT_KINDS = ("cmd_vel", "odom", "pose", "bumper", "ground_color", "scan")
ROBOT_TYPES = {
    "cmd_vel": TWIST,
    "odom": "nav_msgs/msg/Odometry",
    "pose": "geometry_msgs/msg/PoseStamped",
    "bumper": "std_msgs/msg/Bool",
    "ground_color": "std_msgs/msg/UInt8",
    "scan": "sensor_msgs/msg/LaserScan",
}
ALTERNATIVE_TYPES = {"cmd_vel": (TWIST_STAMPED,)}
"""Types a robot topic may carry instead of the default (TwistStamped for Jazzy TurtleBot 4s)."""

REQUIRED_ROBOT_KINDS = ("cmd_vel", "odom", "pose", "bumper", "ground_color")
"""Per-robot topics a bag needs to become trajectories."""
REQUIRED_SWARM = (CLOCK, FEATURES, REWARD)
"""Swarm topics a bag needs to become trajectories (commands may legitimately be absent)."""


def robot_name(i: int) -> str:
    return f"robot_{i}"


def robot_topic(i: int, kind: str) -> str:
    """Topic of robot ``i``'s ``kind`` (one of ``ROBOT_KINDS``)."""
    if kind == "pose":
        return f"/vicon/{robot_name(i)}/{robot_name(i)}"
    if kind not in ROBOT_TYPES:
        raise ValueError(f"unknown robot topic kind {kind!r}; expected one of {ROBOT_KINDS}")
    return f"/{robot_name(i)}/{kind}"


def interface_topics(n_robots: int, *, scan: bool = False) -> dict[str, str]:
    """Every topic recorded for ``n_robots`` robots, name -> type, swarm topics first.

    ``/swarm/session`` is not listed: the recorder writes it itself.
    """
    if n_robots < 1:
        raise ValueError(f"n_robots must be >= 1, got {n_robots}")
    topics = dict(SWARM_TOPICS)
    for i in range(n_robots):
        for kind in ROBOT_KINDS:
            if kind != "scan" or scan:
                topics[robot_topic(i, kind)] = ROBOT_TYPES[kind]
    return topics


def required_topics(n_robots: int) -> tuple[str, ...]:
    """Topics without which a bag of ``n_robots`` robots cannot be replayed into trajectories."""
    return (*REQUIRED_SWARM, *(robot_topic(i, k) for i in range(n_robots) for k in REQUIRED_ROBOT_KINDS))


_ROBOT_TOPIC = re.compile(r"^/robot_(\d+)/(cmd_vel|odom|bumper|ground_color|scan)$")
_POSE_TOPIC = re.compile(r"^/vicon/robot_(\d+)/robot_(\d+)$")


def parse_robot_topic(topic: str) -> tuple[int, str] | None:
    """(robot index, kind) of a per-robot interface topic, or None for any other topic."""
    if m := _ROBOT_TOPIC.match(topic):
        return int(m[1]), m[2]
    if (m := _POSE_TOPIC.match(topic)) and m[1] == m[2]:
        return int(m[1]), "pose"
    return None


def accepted_types(topic: str) -> tuple[str, ...]:
    """Message types acceptable on ``topic`` (default first); empty for a non-interface topic."""
    if topic in SWARM_TOPICS:
        return (SWARM_TOPICS[topic],)
    if topic == SESSION:
        return (STRING,)
    if parsed := parse_robot_topic(topic):
        kind = parsed[1]
        return (ROBOT_TYPES[kind], *ALTERNATIVE_TYPES.get(kind, ()))
    return ()


def message_class(msgtype: str) -> Any:
    """The rclpy message class of a type name such as ``nav_msgs/msg/Odometry``."""
    try:
        package, kind, name = msgtype.split("/")
        if kind != "msg":
            raise ValueError
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"unknown message type {msgtype!r}") from None
