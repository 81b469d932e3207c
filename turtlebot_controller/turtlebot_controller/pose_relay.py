"""The base station's pose relay: every robot's motion-capture pose in one ``geometry_msgs/PoseArray``.

Run on the base station (``swarmgail real`` starts it)::

    python -m turtlebot_controller.pose_relay --ros-args -p robots:="[0, 1, 2]" \\
        -p pose_topic:=/vicon/tb4_{i}/tb4_{i} [-p output_topic:=/swarm/poses]

Each controller reading ``pose_array_topic`` then takes one stream instead of N (N robots: N
streams over the lab's Wi-Fi instead of N^2). The relay is a thin shell over
:class:`~turtlebot_controller.mocap.PoseRelayCore`: it publishes, ``rate`` times a second
(wall clock), ``poses[i]`` of robot i (ids as in ``robots``; NaN for ids it does not relay and
for robots whose pose is stale, occluded, frozen or not in metres), stamped with the newest
trusted pose's stamp, in the motion-capture frame. It names a pose topic of another message
type, and each robot whose poses it stops trusting, once in its log.

Parameters: ``robots`` [[0]], ``pose_topic`` ["/vicon/robot_{i}/robot_{i}"], ``output_topic``
["/swarm/poses"], ``rate`` [10.0 Hz], ``timeout`` [0.5 s], ``freeze_timeout`` [1.0 s],
``frame_id`` ["world"], ``sensor_qos`` ["sensor_data"] (best effort, matching any receiver).
"""
from __future__ import annotations

import math

from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from swarm_interface import topics
from swarm_interface.qos import SENSOR_QOS
from swarm_interface.ros_messages import quaternion_to_yaw, stamp_to_ns
from swarm_interface.spin import run_node
from turtlebot_controller.mocap import FREEZE_TIMEOUT, POSE_TYPE, PoseRelayCore, pose_type_problem

NODE_NAME = "pose_relay"
NS = 1_000_000_000


class PoseRelayNode(Node):
    """Relays ``robots``' pose topics into one PoseArray; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ("robots", [0]), ("pose_topic", topics.POSE), ("output_topic", topics.POSES), ("rate", 10.0),
            ("timeout", 0.5), ("freeze_timeout", FREEZE_TIMEOUT), ("frame_id", topics.WORLD_FRAME),
            ("sensor_qos", "sensor_data"))}
        rate = float(p["rate"])
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"parameter rate: must be positive, got {rate}")
        if p["sensor_qos"] not in SENSOR_QOS:
            raise ValueError(f"parameter sensor_qos: must be one of {sorted(SENSOR_QOS)}, got {p['sensor_qos']!r}")
        robots = [int(r) for r in p["robots"]]
        if min(robots, default=0) < 0:
            raise ValueError(f"parameter robots: ids must be >= 0, got {robots}")
        self.core = PoseRelayCore(robots, timeout=float(p["timeout"]), freeze_timeout=float(p["freeze_timeout"]))
        self._frame = p["frame_id"]
        self._size = max(robots) + 1
        self._topics = {r: topics.robot_topic(p["pose_topic"], r) for r in robots}
        self._said: dict[str, str | None] = {}
        for r, name in self._topics.items():
            self.create_subscription(PoseStamped, name, lambda m, r=r: self._on_pose(r, m), SENSOR_QOS[p["sensor_qos"]])
        self._pub = self.create_publisher(PoseArray, p["output_topic"], 10)
        self.create_timer(1.0 / rate, self._publish, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(1.0, self._check_types, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"relaying {len(robots)} robots' poses from {p['pose_topic']} to {p['output_topic']} "
                               f"at {rate:g} Hz")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _say(self, subject: str, problem: str | None) -> None:
        if problem and self._said.get(subject) != problem:
            self.get_logger().warning(problem)
        self._said[subject] = problem

    def _on_pose(self, robot: int, msg: PoseStamped) -> None:
        q, x = msg.pose.orientation, msg.pose.position
        verdict = self.core.on_pose(robot, (x.x, x.y, x.z), (q.x, q.y, q.z, q.w), quaternion_to_yaw(q.x, q.y, q.z, q.w),
                                    self._now(), stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))
        self._say(f"robot {robot}", verdict.problem)

    def _check_types(self) -> None:
        for topic in self._topics.values():
            types = [i.topic_type for i in self.get_publishers_info_by_topic(topic)]
            self._say(topic, pose_type_problem(topic, types, POSE_TYPE))

    def _publish(self) -> None:
        rows = self.core.rows(self._now())
        msg = PoseArray()
        msg.header.frame_id = self._frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.core.stamp_ns, NS)
        nan = float("nan")
        poses = []
        for r in range(self._size):
            pose = Pose()
            k = self.core.robots.index(r) if r in self._topics else None
            values = rows[k] if k is not None else (nan,) * 7
            (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x, pose.orientation.y,
             pose.orientation.z, pose.orientation.w) = (float(v) for v in values)
            poses.append(pose)
        msg.poses = poses
        self._pub.publish(msg)


def main(args=None) -> int:
    return run_node(PoseRelayNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
