"""Topic and frame names of the swarm's ROS 2 interface (DESIGN.md, "Topic interface").

Simulated and real robots look the same on these topics. Per-robot names are
patterns with ``{i}`` for the robot index: ``CMD_VEL.format(i=2)`` is
``/robot_2/cmd_vel``.
"""
from __future__ import annotations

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

COMMAND = "/swarm/command"
BEACONS = "/swarm/beacons"
COMMAND_STATUS = "/swarm/command_status"
BEHAVIOR_STATE = "/swarm/behavior_state"
"""std_msgs/String, JSON, latched: every robot's behaviour and target and the beacon set (behaviours node)."""
FEATURES = "/swarm/features"
REWARD = "/swarm/reward"
CLOCK = "/clock"

WORLD_FRAME = "world"
BASE_FRAME = "robot_{i}/base_link"
LASER_FRAME = "robot_{i}/laser"

SENSOR_DEPTH = 40
"""History depth of the simulator's publishers (4 s of sensor messages at 10 Hz).

A reliable writer can resend only what is still in its history, and FastDDS asks for
lost samples after a heartbeat (every 3 s by default, or piggybacked on data more often
the shallower the history): with 10 messages, a sample dropped in transport while a
busy subscriber was descheduled was gone before anyone asked for it (a recorder frozen
for 2.5 s lost 405 of 3,040 stamped messages; 25: 40 lost); with 100, repairs came up
to 3 s late; 40 lost none and repaired within about a second (tests/test_bag_under_load.py)."""
INPUT_DEPTH = 100
"""History depth of subscriptions that must not drop data when their node lags behind."""


def robot_topic(pattern: str, i: int) -> str:
    """The name of robot ``i``'s topic from a pattern with ``{i}`` (ValueError naming a bad pattern)."""
    try:
        return pattern.format(i=i)
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"topic pattern {pattern!r} must use only the field {{i}} ({exc})") from None
