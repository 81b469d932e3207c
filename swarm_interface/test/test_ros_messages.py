"""Reading serialised PoseStamped, PoseArray and Odometry bytes (and writing PoseArray) directly, against rclpy's own
serialiser."""
import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message

from swarm_interface.ros_messages import (
    odometry_speed_from_cdr,
    odometry_speed_of,
    pose_array_cdr,
    pose_array_from_cdr,
    pose_array_of,
    pose_stamped_from_cdr,
    quaternion_to_yaw,
    robot_poses_of,
    yaw_of_quaternions,
)


@pytest.mark.parametrize("frame_id", ["", "w", "world", "odom12", "robot_17/base_link"])
def test_pose_stamped_bytes_decode_to_the_message_fields(frame_id):
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 567_890_123
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = 1.25, -0.5, 0.01
    q.x, q.y, q.z, q.w = 0.0, 0.1, 0.3, 0.95
    out = pose_stamped_from_cdr(serialize_message(msg))
    assert out == (1234_567_890_123, 1.25, -0.5, 0.01, 0.0, 0.1, 0.3, 0.95)


def test_other_encodings_and_short_buffers_give_none():
    data = serialize_message(PoseStamped())
    assert pose_stamped_from_cdr(data[:20]) is None
    assert pose_stamped_from_cdr(b"\x00\x00" + data[2:]) is None  # big-endian CDR


@pytest.mark.parametrize("frame_id", ["", "w", "odom", "robot_17/odom"])
@pytest.mark.parametrize("child", ["", "b", "base_link", "robot_3/base_link"])
def test_odometry_bytes_decode_to_the_stamp_and_speed(frame_id, child):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frame_id, child
    msg.header.stamp.sec, msg.header.stamp.nanosec = 42, 100_000_000
    msg.pose.pose.position.x = 9.0
    msg.pose.covariance = [float(k) for k in range(36)]
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = 0.2875, -3.0, 1.5
    msg.twist.covariance = [-1.0] * 36
    data = serialize_message(msg)
    assert odometry_speed_from_cdr(data) == (42_100_000_000, 0.2875)
    assert odometry_speed_from_cdr(data[:60]) is None
    assert odometry_speed_from_cdr(b"\x00\x00" + data[2:]) is None
    assert odometry_speed_of(data) == (42_100_000_000, 0.2875)


@pytest.mark.parametrize("frame_id", ["", "w", "wor", "world", "robot_17/odom"])
@pytest.mark.parametrize("n", [0, 1, 3, 100])
def test_pose_array_bytes_match_rclpys_serialiser_both_ways(frame_id, n):
    rng = np.random.default_rng(n)
    poses = rng.normal(size=(n, 7))
    msg = PoseArray()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 77, 5_000_001
    for row in poses:
        p = Pose()
        p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, \
            p.orientation.w = map(float, row)
        msg.poses.append(p)
    data = serialize_message(msg)
    ours = pose_array_cdr(77_005_000_001, frame_id, poses)
    assert len(ours) == len(data)  # equal but for padding, which rclpy leaves uninitialised
    assert deserialize_message(ours, PoseArray) == msg
    stamp, got = pose_array_from_cdr(data)
    assert stamp == 77_005_000_001 and np.array_equal(got, poses.reshape(n, 7))
    assert pose_array_from_cdr(data[:-1] if n else data[:10]) is None
    assert pose_array_from_cdr(b"\x00\x00" + data[2:]) is None
    stamp, got = pose_array_of(data)
    assert np.array_equal(got, poses.reshape(n, 7))


def test_vectorised_yaw_matches_the_scalar_one():
    rng = np.random.default_rng(3)
    q = np.vstack([rng.normal(size=(50, 4)), [[0, 0, 0, 0], [np.nan, 0, 0, 1], [0, 0, np.inf, 1]]])
    expected = [quaternion_to_yaw(*row) for row in q]
    np.testing.assert_allclose(yaw_of_quaternions(q), expected, rtol=0, atol=1e-12)


def test_robot_poses_name_an_array_of_the_wrong_size():
    poses = np.array([[1.0, 2.0, 0.0, 0.0, 0.0, np.sin(0.3), np.cos(0.3)]] * 3)
    stamp, xy, yaw = robot_poses_of(pose_array_cdr(5, "world", poses), 3)
    assert stamp == 5 and np.array_equal(xy, poses[:, :2]) and np.allclose(yaw, 0.6)
    with pytest.raises(ValueError, match=r"a pose array of 3 poses \(robots: 4\)"):
        robot_poses_of(pose_array_cdr(5, "world", poses), 4)
