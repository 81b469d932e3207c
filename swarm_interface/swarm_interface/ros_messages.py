"""Conversions between ROS message fields and the numpy state of the cores.

Pure functions on plain numbers and arrays (no rclpy import), shared by the
simulator, behaviours and aggregator nodes and the robot controller. Angles in
radians, times in integer nanoseconds or float seconds, lengths in metres.
"""
from __future__ import annotations

import math
import struct

import numpy as np

NS_PER_S = 1_000_000_000


def yaw_to_quaternion(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quaternion (z, w) components of rotations by ``yaw`` (...) about the z axis (x = y = 0)."""
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    return np.sin(half), np.cos(half)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad, [-pi, pi]) of an orientation quaternion: its rotation about the world z axis.

    A non-unit quaternion is fine (the ratio is what counts); an all-zero or
    non-finite one gives NaN.
    """
    if not all(map(math.isfinite, (x, y, z, w))) or not (x or y or z or w):
        return math.nan
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def split_ns(ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a non-negative time in nanoseconds (builtin_interfaces/Time)."""
    return ns // NS_PER_S, ns % NS_PER_S


def stamp_to_ns(sec: int, nanosec: int) -> int:
    """Nanoseconds of a builtin_interfaces/Time ``(sec, nanosec)``."""
    return sec * NS_PER_S + nanosec


def seconds_to_ns(seconds: float) -> int:
    """Nearest integer nanoseconds of a duration in seconds."""
    return int(round(seconds * NS_PER_S))


_HEADER = struct.Struct("<iII")
_STAMP = struct.Struct("<iI")
_POSE = struct.Struct("<7d")
CDR_LE = b"\x00\x01"
"""Encapsulation of plain little-endian CDR (XCDR1), what FastDDS sends on these machines."""


def header_stamp_from_cdr(data: bytes) -> int | None:
    """Header stamp (ns) of a serialised message that starts with a std_msgs/Header, or None
    for any other encoding or a short buffer (then deserialise)."""
    if len(data) < 12 or data[:2] != CDR_LE:
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * NS_PER_S + nanosec


def pose_stamped_from_cdr(data: bytes) -> tuple[int, float, float, float, float, float, float, float] | None:
    """``(stamp ns, x, y, z, qx, qy, qz, qw)`` of a serialised geometry_msgs/PoseStamped, or None.

    Reads the CDR bytes of a ``raw=True`` subscription directly (about 30 times faster than
    ``rclpy.serialization.deserialize_message``): header stamp, frame_id string, then the 7
    doubles aligned to 8 bytes from the start of the payload. None for any other encoding
    or a short buffer, so a caller can fall back to deserialising.
    """
    if len(data) < 16 or data[:2] != CDR_LE:
        return None
    sec, nanosec, length = _HEADER.unpack_from(data, 4)
    offset = 16 + length
    offset += (-(offset - 4)) % 8
    if len(data) < offset + _POSE.size:
        return None
    return (sec * NS_PER_S + nanosec, *_POSE.unpack_from(data, offset))


def pose_stamped_of(data: bytes) -> tuple[int, float, float, float, float, float, float, float]:
    """``(stamp ns, x, y, z, qx, qy, qz, qw)`` of a serialised geometry_msgs/PoseStamped in any encoding:
    :func:`pose_stamped_from_cdr`, deserialising only what it cannot read."""
    pose = pose_stamped_from_cdr(data)
    if pose is not None:
        return pose
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(data, PoseStamped)
    p, q = msg.pose.position, msg.pose.orientation
    return (stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec), p.x, p.y, p.z, q.x, q.y, q.z, q.w)


_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_ODOM_TWIST_FROM_POSE = (7 + 36) * 8
"""Bytes from an Odometry's pose (7 doubles) past its 36 covariances to ``twist.twist.linear.x``."""


def odometry_speed_from_cdr(data: bytes) -> tuple[int, float] | None:
    """``(stamp ns, twist.twist.linear.x in m/s)`` of a serialised nav_msgs/Odometry, or None.

    Reads the CDR bytes of a ``raw=True`` subscription directly, like
    :func:`pose_stamped_from_cdr`: header stamp and frame_id, child_frame_id (4-aligned),
    then pose and its covariance (8-aligned doubles), then the twist. None for any other
    encoding or a short buffer.
    """
    if len(data) < 16 or data[:2] != CDR_LE:
        return None
    sec, nanosec, length = _HEADER.unpack_from(data, 4)
    offset = 16 + length
    offset += (-(offset - 4)) % 4
    if len(data) < offset + 4:
        return None
    offset += 4 + _U32.unpack_from(data, offset)[0]
    offset += (-(offset - 4)) % 8
    offset += _ODOM_TWIST_FROM_POSE
    if len(data) < offset + 8:
        return None
    return sec * NS_PER_S + nanosec, _F64.unpack_from(data, offset)[0]


def odometry_speed_of(data: bytes) -> tuple[int, float]:
    """``(stamp ns, twist.twist.linear.x)`` of a serialised nav_msgs/Odometry in any encoding:
    :func:`odometry_speed_from_cdr`, deserialising only what it cannot read."""
    out = odometry_speed_from_cdr(data)
    if out is not None:
        return out
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(data, Odometry)
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec), msg.twist.twist.linear.x


def _align(offset: int, to: int) -> int:
    """``offset`` (bytes from the buffer's start) moved on to a multiple of ``to`` from the CDR payload (byte 4)."""
    return offset + (-(offset - 4)) % to


def pose_array_cdr(stamp_ns: int, frame_id: str, poses: np.ndarray) -> bytes:
    """The little-endian CDR bytes of a geometry_msgs/PoseArray (what ``serialize_message`` gives).

    ``poses``: (N, 7) float ``x, y, z, qx, qy, qz, qw`` (m, unit quaternion), one row per pose.
    """
    sec, nanosec = split_ns(stamp_ns)
    frame = frame_id.encode() + b"\0"
    head = CDR_LE + b"\x00\x00" + _HEADER.pack(sec, nanosec, len(frame)) + frame
    head += bytes(_align(len(head), 4) - len(head))
    head += _U32.pack(len(poses))
    head += bytes(_align(len(head), 8) - len(head)) if len(poses) else b""
    return head + np.ascontiguousarray(poses, dtype="<f8").tobytes()


def pose_array_from_cdr(data: bytes) -> tuple[int, np.ndarray] | None:
    """``(stamp ns, poses (N, 7))`` of a serialised geometry_msgs/PoseArray, or None for any other
    encoding or a short buffer. Rows are ``x, y, z, qx, qy, qz, qw``; a read-only view of ``data``."""
    if len(data) < 16 or data[:2] != CDR_LE:
        return None
    sec, nanosec, length = _HEADER.unpack_from(data, 4)
    offset = _align(16 + length, 4)
    if len(data) < offset + 4:
        return None
    count = _U32.unpack_from(data, offset)[0]
    offset = _align(offset + 4, 8) if count else offset + 4
    if len(data) < offset + count * _POSE.size:
        return None
    poses = np.frombuffer(data, dtype="<f8", count=7 * count, offset=offset).reshape(count, 7)
    return sec * NS_PER_S + nanosec, poses


def pose_array_of(data: bytes) -> tuple[int, np.ndarray]:
    """``(stamp ns, poses (N, 7))`` of a serialised geometry_msgs/PoseArray in any encoding:
    :func:`pose_array_from_cdr`, deserialising only what it cannot read."""
    out = pose_array_from_cdr(data)
    if out is not None:
        return out
    from geometry_msgs.msg import PoseArray
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(data, PoseArray)
    poses = np.array([(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
                       p.orientation.z, p.orientation.w) for p in msg.poses], dtype=float).reshape(-1, 7)
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec), poses


def yaw_of_quaternions(q: np.ndarray) -> np.ndarray:
    """Heading (rad) of (..., 4) quaternions ``qx, qy, qz, qw``: :func:`quaternion_to_yaw` of each
    (NaN for an all-zero or non-finite one)."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = np.moveaxis(q, -1, 0)
    with np.errstate(invalid="ignore"):
        yaw = np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
    return np.where(np.isfinite(q).all(-1) & q.any(-1), yaw, np.nan)


def robot_poses_of(data: bytes, n_robots: int) -> tuple[int, np.ndarray, np.ndarray]:
    """``(stamp ns, positions (N, 2) m, headings (N,) rad)`` of a serialised PoseArray of ``n_robots``
    robots (``poses[i]`` is robot i); ValueError naming both counts for an array of another size."""
    stamp_ns, poses = pose_array_of(data)
    if len(poses) != n_robots:
        raise ValueError(f"a pose array of {len(poses)} poses (robots: {n_robots})")
    return stamp_ns, poses[:, :2], yaw_of_quaternions(poses[:, 3:])
