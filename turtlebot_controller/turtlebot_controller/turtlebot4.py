"""What a TurtleBot 4 is like, for the controller's defaults and its checks of the ROS graph.

Facts (from ``turtlebot4_description``, ``create3_republisher`` and the Create 3 documentation):

- The RPLIDAR is mounted at +90 deg yaw in ``base_link`` on both models (lite and standard): beam
  angle 0 of ``scan`` points to the robot's left. :data:`LIDAR_YAW` is the controller's default
  ``scan_yaw``; the simulator's laser frame is its base frame (``scan_yaw`` 0).
- On Jazzy the base subscribes ``geometry_msgs/TwistStamped`` on ``cmd_vel``, on Humble ``Twist``.
  A publisher of the other type reaches no one and the robot does not move; the controller
  therefore looks at ``cmd_vel``'s subscribers (:func:`cmd_vel_choice`) and does not report
  driving until one of the type it publishes exists.
- The TurtleBot 4's ``create3_republisher`` relays ``hazard_detection`` only when its
  ``robot_publishers`` list names it (commented out in the shipped ``params.yaml``):
  :data:`HAZARD_HINT`.
- The Create 3's reflexes (``motion_control`` parameters ``reflexes_enabled``,
  ``reflexes.REFLEX_BUMP``, ``reflexes.REFLEX_PROXIMITY_SLOWDOWN``, ...; on by default) override
  commands: after a bump the base backs away and turns, near an obstacle seen by its IR sensors it
  slows down. The policy was trained with the project's protection layer
  (:class:`swarm_robot.protection.HardwareProtection`: turn in place) and without them, so the
  simulator's protection model matches the robot only with the reflexes off: :func:`reflex_warning`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

LIDAR_YAW = math.pi / 2
"""Yaw (rad) of the RPLIDAR's frame in ``base_link`` on a TurtleBot 4 (lite and standard)."""
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
CMD_VEL_TYPES = {"twist": TWIST, "twist_stamped": TWIST_STAMPED}
"""``cmd_vel_type`` parameter values (besides ``auto``) -> message type."""
HAZARD_HINT = ('the TurtleBot 4\'s create3_republisher relays it only when its robot_publishers list names '
               '"hazard_detection", "irobot_create_msgs/msg/HazardDetectionVector" (commented out in its '
               'params.yaml); enable it there, or use bumper_source:=bumper')
REFLEX_PARAMETERS = ("reflexes_enabled", "reflexes.REFLEX_BUMP", "reflexes.REFLEX_PROXIMITY_SLOWDOWN")
"""Parameters of the Create 3's ``motion_control`` node the controller reads."""


def cmd_vel_choice(configured: str, subscriber_types: Sequence[str]) -> tuple[str | None, str | None]:
    """The type to publish on ``cmd_vel`` and, while the robot cannot hear it, why.

    Args:
        configured: ``auto`` or a key of :data:`CMD_VEL_TYPES`.
        subscriber_types: the message types of ``cmd_vel``'s current subscribers.

    Returns:
        (type to publish or None while ``auto`` has no subscriber to follow, problem or None).
    """
    if configured != "auto" and configured not in CMD_VEL_TYPES:
        raise ValueError(f"cmd_vel_type: must be auto, {' or '.join(CMD_VEL_TYPES)}, got {configured!r}")
    heard = [t for t in CMD_VEL_TYPES.values() if t in subscriber_types]
    if configured == "auto":
        if not heard:
            others = sorted(set(subscriber_types))
            return None, ("no subscriber of cmd_vel of type Twist or TwistStamped yet"
                          + (f" (it has {', '.join(others)})" if others else ""))
        return heard[0], None
    wanted = CMD_VEL_TYPES[configured]
    if wanted in subscriber_types:
        return wanted, None
    if heard:
        return wanted, (f"cmd_vel is subscribed as {', '.join(heard)}, but cmd_vel_type:={configured} publishes "
                        f"{wanted}: the robot does not hear it (cmd_vel_type:=auto follows the subscriber)")
    return wanted, f"no subscriber of cmd_vel ({wanted}) yet"


def reflex_warning(values: Mapping[str, object]) -> str | None:
    """A warning when the Create 3's reflexes (``motion_control`` parameters read, name -> value) are on."""
    if values.get("reflexes_enabled") is False:
        return None
    on = [name.removeprefix("reflexes.") for name in REFLEX_PARAMETERS[1:] if values.get(name) is True]
    if values.get("reflexes_enabled") is True and (on or not any(n in values for n in REFLEX_PARAMETERS[1:])):
        which = f" ({', '.join(on)})" if on else ""
        return (f"the Create 3's reflexes are on{which}: the base backs away after a bump and slows near "
                f"obstacles, which the policy never saw in training; set motion_control's reflexes_enabled to "
                f"false (Create 3 web server: Application > ROS 2 Parameters File)")
    return None
