"""The bumper from a Create 3 base: ``irobot_create_msgs/HazardDetectionVector`` on ``hazard_detection``.

A TurtleBot 4's Create 3 base reports hazards as a vector of
``irobot_create_msgs/HazardDetection`` (``std_msgs/Header header``, ``uint8 type``: 0
BACKUP_LIMIT, 1 BUMP, 2 CLIFF, 3 STALL, 4 WHEEL_DROP, 5 OBJECT_PROXIMITY). The policy's
bumper value is 1 when any BUMP entry was reported since the previous observation;
the other hazards are left to the base's own safety reflexes.

``irobot_create_msgs`` is installed on a TurtleBot 4 (apt) but not on the package
index, so it is imported only when present (:func:`hazard_vector_type`).
"""
from __future__ import annotations

from collections.abc import Iterable

BUMP = 1
"""``irobot_create_msgs/HazardDetection.BUMP``."""


def bumped(types: Iterable[int]) -> bool:
    """Whether a hazard vector with detections of these ``type`` codes holds a bump."""
    return any(int(t) == BUMP for t in types)


def hazard_vector_type():
    """``irobot_create_msgs.msg.HazardDetectionVector``, or None when the package is not installed."""
    try:
        from irobot_create_msgs.msg import HazardDetectionVector
    except ImportError:
        return None
    return HazardDetectionVector
