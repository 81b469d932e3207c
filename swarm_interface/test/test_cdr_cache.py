"""The simulator's prebuilt serialized messages decode to exactly the messages they stand for."""
import array

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import LaserScan

from swarm_interface.cdr_cache import Field, SerializedMessages, attribute_setter


def odometry(i: int) -> Odometry:
    m = Odometry()
    m.header.frame_id = "world"
    m.child_frame_id = f"robot_{i}/base_link"  # names of 1, 2 and 3 digits: three layouts
    return m


FIELDS = {"sec": Field(attribute_setter("header.stamp.sec"), "<i4"),
          "nanosec": Field(attribute_setter("header.stamp.nanosec"), "<u4"),
          "x": Field(attribute_setter("pose.pose.position.x"), "<f8"),
          "w": Field(attribute_setter("twist.twist.angular.z"), "<f8")}


def test_rewritten_fields_serialize_exactly_as_rclpy_does():
    robots = [0, 7, 12, 99, 100, 101]
    data = SerializedMessages([odometry(i) for i in robots], FIELDS)
    rng = np.random.default_rng(0)
    for step in range(3):
        x, w = rng.normal(size=len(robots)), rng.normal(size=len(robots))
        data.set("sec", 17 + step)
        data.set("nanosec", 300_000_000)
        data.set("x", x)
        data.set("w", w)
        for k, i in enumerate(robots):
            expected = odometry(i)
            expected.header.stamp.sec, expected.header.stamp.nanosec = 17 + step, 300_000_000
            expected.pose.pose.position.x, expected.twist.twist.angular.z = float(x[k]), float(w[k])
            got = data.data(k)
            assert len(got) == len(serialize_message(expected))  # (CDR padding bytes are arbitrary)
            assert deserialize_message(got, Odometry) == expected


def _set_ranges(scan: LaserScan, values) -> None:
    scan.ranges = array.array("f", np.asarray(values, dtype=np.float32).tobytes())


def test_array_field_of_a_scan():
    scans = []
    for i in range(3):
        s = LaserScan()
        s.header.frame_id = f"robot_{i}/laser"
        s.ranges = array.array("f", bytes(4 * 8))
        scans.append(s)
    data = SerializedMessages(scans, {"ranges": Field(_set_ranges, "<f4", 8)})
    ranges = np.arange(24, dtype=np.float32).reshape(3, 8)
    ranges[1, 2] = np.inf
    data.set("ranges", ranges)
    for i in range(3):
        np.testing.assert_array_equal(np.array(deserialize_message(data.data(i), LaserScan).ranges), ranges[i])


def test_a_field_that_cannot_be_located_is_refused():
    with pytest.raises(ValueError, match="'x'"):
        SerializedMessages([odometry(0)], {"x": Field(lambda m, v: None, "<f8")})


@pytest.mark.parametrize("stamped", [False, True])
def test_cmd_vel_twists_plain_and_stamped(stamped):
    from geometry_msgs.msg import Twist, TwistStamped

    msgs = [TwistStamped() if stamped else Twist() for _ in range(3)]
    prefix = "twist." if stamped else ""
    fields = {"v": Field(attribute_setter(prefix + "linear.x"), "<f8"),
              "w": Field(attribute_setter(prefix + "angular.z"), "<f8")}
    if stamped:
        msgs[2].header.frame_id = "robot_2/base_link"
        fields["sec"] = Field(attribute_setter("header.stamp.sec"), "<i4")
    data = SerializedMessages(msgs, fields)
    data.set("v", [0.1, 0.0, 0.31])
    data.set("w", np.array([-1.9, 0.5, 0.0]))
    if stamped:
        data.set("sec", 17)
    for i, (v, w) in enumerate([(0.1, -1.9), (0.0, 0.5), (0.31, 0.0)]):
        got = deserialize_message(data.data(i), TwistStamped if stamped else Twist)
        twist = got.twist if stamped else got
        assert (twist.linear.x, twist.angular.z, twist.linear.y, twist.angular.x) == (v, w, 0.0, 0.0)
        if stamped:
            assert got.header.stamp.sec == 17 and got.header.frame_id == ("robot_2/base_link" if i == 2 else "")
