"""The controller node: an exported SwarmGAIL policy driving one TurtleBot 4 (real or simulated).

Run on robot i: ``python -m turtlebot_controller.node --ros-args -p robot:=0 -p policy:=runs/NAME/policy``
(``-p use_sim_time:=true`` against the simulator).

Every ``1 / control_rate`` s it builds the robot's 10-value local observation
(:class:`~turtlebot_controller.observation.LocalObservation`) from
``/robot_i/odom`` (|v|), ``/robot_i/scan`` (5 sectors), the ground colour
(``/robot_i/ground_color``, or with ``arena_file`` a virtual sensor from the pose on
``/vicon/robot_i/robot_i``) and ``/robot_i/bumper``, runs the policy
(:func:`~turtlebot_controller.policy_runtime.load_policy`, numpy only), passes the
command through the :class:`~turtlebot_controller.protection.HardwareProtection`
layer and publishes ``/robot_i/cmd_vel`` (Twist, or TwistStamped with
``cmd_vel_stamped`` for a Jazzy TurtleBot 4). Until the first scan arrives it
publishes a stop. Topic names are those of :mod:`swarm_sim_node.topics`; on a real
robot remap them or set ``topic_prefix``-style remaps with ``--ros-args -r``.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, UInt8

from swarm_sim_node import topics
from swarm_sim_node.arena import load_arena
from swarm_sim_node.robot_model import clamp_action
from swarm_sim_node.ros_messages import quaternion_to_yaw
from swarm_sim_node.spin import run_node
from turtlebot_controller.observation import LocalObservation
from turtlebot_controller.policy_runtime import load_policy
from turtlebot_controller.protection import HardwareProtection

NODE_NAME = "turtlebot_controller"


class ControllerNode(Node):
    """Runs the policy for robot ``robot`` at ``control_rate`` Hz; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        robot = self.declare_parameter("robot", 0).value
        policy_path = self.declare_parameter("policy", "").value
        rate = float(self.declare_parameter("control_rate", 10.0).value)
        arena_file = self.declare_parameter("arena_file", "").value
        self._stamped = bool(self.declare_parameter("cmd_vel_stamped", False).value)
        protect = bool(self.declare_parameter("protection", True).value)
        if not policy_path:
            raise ValueError("parameter policy: the path of an exported policy is required")
        if not rate > 0:
            raise ValueError(f"parameter control_rate: must be positive, got {rate}")
        self.policy = load_policy(policy_path)
        self.obs = LocalObservation(arena=load_arena(arena_file) if arena_file else None)
        self.protection = HardwareProtection() if protect else None
        self._obstacle = False
        self._last_scan_stamp = None

        t = lambda pattern: topics.robot_topic(pattern, robot)  # noqa: E731
        self.create_subscription(Odometry, t(topics.ODOM), self._on_odom, 10)
        self.create_subscription(LaserScan, t(topics.SCAN), self._on_scan, 10)
        self.create_subscription(Bool, t(topics.BUMPER), self._on_bumper, 10)
        self.create_subscription(PoseStamped, t(topics.POSE), self._on_pose, 10)
        if not arena_file:
            self.create_subscription(UInt8, t(topics.GROUND_COLOR), lambda m: self.obs.set_color(m.data), 10)
        self._pub = self.create_publisher(TwistStamped if self._stamped else Twist, t(topics.CMD_VEL), 10)
        self.create_timer(1.0 / rate, self._control)
        self.get_logger().info(f"robot {robot}: policy {policy_path} at {rate} Hz, protection {'on' if protect else 'off'}")

    def _on_odom(self, msg: Odometry) -> None:
        self.obs.set_speed(msg.twist.twist.linear.x)

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            self.obs.set_scan(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_max, msg.range_min)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring a malformed scan: {exc}", throttle_duration_sec=5.0)
            return
        if self.protection is not None:
            self._obstacle = self.protection.blocked(np.asarray(msg.ranges), msg.angle_min, msg.angle_increment,
                                                     msg.range_min)

    def _on_bumper(self, msg: Bool) -> None:
        if msg.data:
            self.obs.hit()

    def _on_pose(self, msg: PoseStamped) -> None:
        q = msg.pose.orientation
        self.obs.set_pose(msg.pose.position.x, msg.pose.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))

    def _control(self) -> None:
        if not self.obs.scan_seen:
            cmd = np.zeros(2)
        else:
            bumped = self.obs.bumper
            cmd = self.policy(self.obs.read())
            if self.protection is not None:
                cmd = self.protection.filter(cmd, bumper=bumped, obstacle=self._obstacle)
        v, w = (float(c) for c in clamp_action(cmd))
        if self._stamped:
            msg = TwistStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.twist.linear.x, msg.twist.angular.z = v, w
        else:
            msg = Twist()
            msg.linear.x, msg.angular.z = v, w
        self._pub.publish(msg)


def main(args=None) -> int:
    return run_node(lambda: ControllerNode(), name=NODE_NAME, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
