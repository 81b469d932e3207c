"""The swarm's ROS 2 topic interface (DESIGN.md, "Topic interface"): names, frames, message types.

The one registry of topic names: the simulator, the behaviours, the aggregator, the recorder,
the bag reader and the controller all take their names from here. Simulated and real robots
look the same on these topics. Per-robot names are patterns with ``{i}`` for the robot index;
:func:`robot_topic` fills one in (``robot_topic(CMD_VEL, 2)`` is ``/robot_2/cmd_vel``), and
the ``kind`` names of :data:`ROBOT_PATTERNS` (``"cmd_vel"``, ``"pose"``, ...) name the same
patterns where code iterates over them. Message types are ROS 2 names
(``geometry_msgs/msg/Twist``).
"""
from __future__ import annotations

import importlib
import re
from typing import Any

ROBOT = "robot_{i}"
CMD_VEL = "/robot_{i}/cmd_vel"
"""geometry_msgs/Twist (or TwistStamped): commanded (v m/s, w rad/s)."""
ODOM = "/robot_{i}/odom"
"""nav_msgs/Odometry: pose in the world frame, twist = achieved (v, w)."""
SCAN = "/robot_{i}/scan"
"""sensor_msgs/LaserScan of the other robots."""
BUMPER = "/robot_{i}/bumper"
"""std_msgs/Bool: contact since the previous message."""
GROUND_COLOR = "/robot_{i}/ground_color"
"""std_msgs/UInt8: 0 gray, 1 white, 2 black."""
POSE = "/vicon/robot_{i}/robot_{i}"
"""geometry_msgs/PoseStamped in ``WORLD_FRAME`` (the ros2-vicon-receiver name and type)."""
POSES = "/swarm/poses"
"""geometry_msgs/PoseArray in ``WORLD_FRAME``: every robot's pose in one message, ``poses[i]`` of robot i,
stamped as the robots' own pose messages. The simulator publishes it beside them so that nodes
reading every robot (behaviours, aggregator, browser tool) take one message a tick instead of N;
no real-robot driver does, so those nodes read it only when their ``pose_array_topic`` says so."""

CLOCK = "/clock"
SESSION = "/swarm/session"
"""std_msgs/String, JSON, latched: who runs the session (mission, robots, arena, seed); written by the recorder
and the orchestrators."""
COMMAND = "/swarm/command"
BEACONS = "/swarm/beacons"
COMMAND_STATUS = "/swarm/command_status"
BEHAVIOR_STATE = "/swarm/behavior_state"
"""std_msgs/String, JSON, latched: every robot's behaviour and target and the beacon set (behaviours node)."""
FEATURES = "/swarm/features"
REWARD = "/swarm/reward"

WORLD_FRAME = "world"
BASE_FRAME = "robot_{i}/base_link"
LASER_FRAME = "robot_{i}/laser"

SENSOR_DEPTH = 40
"""History depth of the simulator's publishers: 4 s of sensor messages at 10 Hz, long enough for a
reliable writer to repair a sample lost while a busy subscriber was descheduled (the measurements
that chose it are in ``benchmarks/README.md``, "Publisher history depth")."""
INPUT_DEPTH = 100
"""History depth of subscriptions that must not drop data when their node lags behind."""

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
"""Swarm-level topics a demonstration bag records by default, name -> message type."""

ROBOT_PATTERNS = {
    "cmd_vel": CMD_VEL,
    "odom": ODOM,
    "pose": POSE,
    "bumper": BUMPER,
    "ground_color": GROUND_COLOR,
    "scan": SCAN,
}
"""Per-robot topics by kind, kind -> name pattern."""
ROBOT_KINDS = tuple(ROBOT_PATTERNS)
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


def robot_topic(pattern: str, i: int) -> str:
    """Robot ``i``'s name from a pattern with ``{i}`` or a kind of :data:`ROBOT_PATTERNS`.

    ValueError names a pattern that uses another field.
    """
    pattern = ROBOT_PATTERNS.get(pattern, pattern)
    try:
        return pattern.format(i=i)
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"topic pattern {pattern!r} must use only the field {{i}} ({exc})") from None


def robot_name(i: int) -> str:
    return ROBOT.format(i=i)


def interface_topics(n_robots: int, *, scan: bool = False) -> dict[str, str]:
    """Every topic a bag of ``n_robots`` robots records, name -> type, swarm topics first.

    ``/swarm/session`` is not listed: the recorder writes it itself.
    """
    if n_robots < 1:
        raise ValueError(f"n_robots must be >= 1, got {n_robots}")
    topics = dict(SWARM_TOPICS)
    for i in range(n_robots):
        for kind in ROBOT_KINDS:
            if kind != "scan" or scan:
                topics[robot_topic(kind, i)] = ROBOT_TYPES[kind]
    return topics


def required_topics(n_robots: int) -> tuple[str, ...]:
    """Topics without which a bag of ``n_robots`` robots cannot be replayed into trajectories."""
    return (*REQUIRED_SWARM, *(robot_topic(k, i) for i in range(n_robots) for k in REQUIRED_ROBOT_KINDS))


def _pattern_regex(pattern: str) -> re.Pattern:
    return re.compile("^" + re.escape(pattern).replace(re.escape("{i}"), r"(\d+)") + "$")


_ROBOT_REGEXES = {kind: _pattern_regex(p) for kind, p in ROBOT_PATTERNS.items()}


def parse_robot_topic(topic: str) -> tuple[int, str] | None:
    """(robot index, kind) of a per-robot interface topic, or None for any other topic."""
    for kind, regex in _ROBOT_REGEXES.items():
        if (m := regex.match(topic)) and len(set(m.groups())) == 1:
            return int(m[1]), kind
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
