"""The controller node: an exported SwarmGAIL policy driving one TurtleBot 4 (real or simulated).

Run on robot i (``turtlebot_controller`` is the console script of a colcon install;
``python -m turtlebot_controller.node`` in a venv)::

    turtlebot_controller --ros-args -r __ns:=/robot_0 -p robot:=0 -p robots:="[0, 1, 2]" \\
        -p policy:=runs/NAME/policy [-p use_sim_time:=true]

The node is a thin shell around :class:`~turtlebot_controller.core.ControllerCore`:
every ``1 / control_rate`` s (node clock) it publishes the core's command on
``cmd_vel``, and on ``~/status`` (std_msgs/String, JSON: ``robot``, ``driving``,
``missing``, ``protecting``, ``events``, ``problem``, ``newest_age`` (s from the newest
input's header stamp to the step), ``stamp``) once a second and on
every change; while no control step runs (a paused simulator's clock stands still) it
reports ``"idle": true`` with the inputs still missing once a wall second. A stale or missing input stops the robot and is logged once (and once
again when the robot drives on); a zero command is published on shutdown.

Parameters (defaults in brackets; ``{i}`` in a topic is the robot id):

``robot`` [0], ``robots`` [[robot]]
    this robot's id and the ids of the swarm (for the lidar from poses).
``policy`` (required)
    an exported policy (``.npz``/``.json`` stem or run directory).
``control_rate`` [10.0]
    Hz; the paper ran 10 Hz on the real robots.
``namespace`` ["/robot_{i}"]
    prefix of the robot's own topics ``cmd_vel``, ``odom``, ``scan``, ``hazard_detection``,
    ``bumper``, ``ground_color`` (e.g. ``/tb4_{i}``; "" = relative names, resolved in the
    node's namespace as set by ``-r __ns:=``).
``pose_topic`` ["/vicon/robot_{i}/robot_{i}"]
    geometry_msgs/PoseStamped of robot i in the world frame; ros2-vicon-receiver publishes
    ``/vicon/NAME/NAME``, vrpn_mocap ``/vrpn_mocap/NAME/pose``.
``lidar_source`` ["auto"]
    "poses" (other robots from their poses: what the policy was trained on), "scan", or
    "auto" = poses when ``robots`` names other robots, else scan.
``bumper_source`` ["auto"]
    "hazard_detection" (irobot_create_msgs/HazardDetectionVector, BUMP entries), "bumper"
    (std_msgs/Bool), or "auto" = hazard_detection when irobot_create_msgs is installed.
``cmd_vel_stamped`` [false]
    geometry_msgs/TwistStamped (TurtleBot 4 on Jazzy) instead of Twist (Humble).
``sensor_qos`` ["sensor_data"]
    QoS of the sensor subscriptions: "sensor_data" (best effort: matches best-effort
    drivers and reliable publishers alike) or "reliable".
``arena_file`` [""]
    with an arena, the ground colour comes from the own pose (virtual sensor), else from
    ``ground_color``.
``protection`` [true], ``input_timeout`` [0.5 s], ``scan_yaw`` [0.0 rad]
    the hardware protection layer; the age at which an input is stale; the yaw of the
    laser frame in the base frame.
"""
from __future__ import annotations

import json
import math

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String, UInt8

from swarm_sim_node import topics
from swarm_sim_node.arena import load_arena
from swarm_sim_node.protection import HardwareProtection
from swarm_sim_node.ros_messages import quaternion_to_yaw, stamp_to_ns
from swarm_sim_node.spin import run_node
from turtlebot_controller.core import ControllerCore, Decision
from turtlebot_controller.hazards import bumped, hazard_vector_type
from turtlebot_controller.policy_runtime import load_policy

NODE_NAME = "turtlebot_controller"
DEFAULT_NAMESPACE = "/robot_{i}"
SENSOR_QOS = {"sensor_data": qos_profile_sensor_data,
              "reliable": QoSProfile(depth=topics.SENSOR_DEPTH, reliability=ReliabilityPolicy.RELIABLE)}
STATUS_PERIOD_NS = 1_000_000_000
ACK_TIMEOUT = 1.0
"""Seconds to wait on shutdown for the subscribers to acknowledge the final stop."""


def robot_topics(namespace: str, robot: int) -> dict[str, str]:
    """The robot's own topic names under ``namespace`` (a pattern with ``{i}``; "" = relative names)."""
    prefix = topics.robot_topic(namespace, robot).rstrip("/")
    return {name: f"{prefix}/{name}" if prefix else name
            for name in ("cmd_vel", "odom", "scan", "hazard_detection", "bumper", "ground_color")}


class ControllerNode(Node):
    """Runs the policy for robot ``robot`` at ``control_rate`` Hz; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        robot = int(self.declare_parameter("robot", 0).value)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ("robots", [robot]), ("policy", ""), ("control_rate", 10.0), ("namespace", DEFAULT_NAMESPACE),
            ("pose_topic", topics.POSE), ("lidar_source", "auto"), ("bumper_source", "auto"),
            ("cmd_vel_stamped", False), ("sensor_qos", "sensor_data"), ("arena_file", ""), ("protection", True),
            ("input_timeout", 0.5), ("scan_yaw", 0.0))}
        if not p["policy"]:
            raise ValueError("parameter policy: the path of an exported policy is required")
        rate = float(p["control_rate"])
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"parameter control_rate: must be positive, got {rate}")
        if p["sensor_qos"] not in SENSOR_QOS:
            raise ValueError(f"parameter sensor_qos: must be one of {sorted(SENSOR_QOS)}, got {p['sensor_qos']!r}")
        robots = [int(r) for r in p["robots"]]
        lidar = p["lidar_source"]
        if lidar == "auto":
            lidar = "poses" if len(set(robots) - {robot}) > 0 and p["pose_topic"] else "scan"
        hazards = hazard_vector_type()
        bumper_source = p["bumper_source"]
        if bumper_source == "auto":
            bumper_source = "hazard_detection" if hazards is not None else "bumper"
        if bumper_source not in ("hazard_detection", "bumper"):
            raise ValueError(f"parameter bumper_source: must be auto, hazard_detection or bumper, got {bumper_source!r}")
        if bumper_source == "hazard_detection" and hazards is None:
            raise ValueError("parameter bumper_source: hazard_detection needs irobot_create_msgs, which is not "
                             "installed (apt install ros-$ROS_DISTRO-irobot-create-msgs), or use bumper")
        self.robot = robot
        policy = load_policy(p["policy"])
        self.core = ControllerCore(
            policy=policy, observation=policy.observation, robots=robots, robot=robot, lidar_source=lidar,
            arena=load_arena(p["arena_file"]) if p["arena_file"] else None,
            protection=HardwareProtection() if p["protection"] else None,
            input_timeout=float(p["input_timeout"]), scan_yaw=float(p["scan_yaw"]))

        names = robot_topics(p["namespace"], robot)
        qos = SENSOR_QOS[p["sensor_qos"]]
        now = self._now
        self.create_subscription(Odometry, names["odom"], lambda m: self.core.on_odom(
            m.twist.twist.linear.x, now(), _stamp(m)), qos)
        if "scan" in self.core.needed:
            self.create_subscription(LaserScan, names["scan"], self._on_scan, qos)
        if bumper_source == "hazard_detection":
            self.create_subscription(hazards, names["hazard_detection"], self._on_hazards, qos)
        else:
            self.create_subscription(Bool, names["bumper"], lambda m: m.data and self.core.on_bump(), qos)
        pose_of = robots if lidar == "poses" else [robot] if p["arena_file"] else []
        for r in pose_of:
            self.create_subscription(PoseStamped, topics.robot_topic(p["pose_topic"], r),
                                     lambda m, r=r: self._on_pose(r, m), qos)
        if not p["arena_file"]:
            self.create_subscription(UInt8, names["ground_color"], lambda m: self.core.on_color(m.data, now()), qos)
        self._stamped = bool(p["cmd_vel_stamped"])
        self._cmd_pub = self.create_publisher(TwistStamped if self._stamped else Twist, names["cmd_vel"], 10)
        self._status_pub = self.create_publisher(String, "~/status", 10)
        self._last: Decision | None = None
        self._status_ns = -STATUS_PERIOD_NS
        self._steps = 0
        self.create_timer(1.0 / rate, self._control)
        self._steady_steps = -1
        self.create_timer(1.0, self._idle_status, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"robot {robot}: policy {p['policy']} at {rate:g} Hz on {names['cmd_vel']} "
            f"({'TwistStamped' if self._stamped else 'Twist'}); lidar from {lidar}, bumper from {bumper_source}, "
            f"protection {'on' if p['protection'] else 'off'}, inputs stale after {p['input_timeout']:g} s")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            self.core.on_scan(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                              self._now(), _stamp(msg))
        except ValueError as exc:
            self.get_logger().warning(f"ignoring a malformed scan: {exc}", throttle_duration_sec=5.0)

    def _on_hazards(self, msg) -> None:
        if bumped(d.type for d in msg.detections):
            self.core.on_bump()

    def _on_pose(self, robot: int, msg: PoseStamped) -> None:
        q = msg.pose.orientation
        self.core.on_pose(robot, msg.pose.position.x, msg.pose.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w),
                          self._now(), _stamp(msg))

    def _idle_status(self) -> None:
        """While no control step runs (the clock stands still, e.g. a paused simulator), report the inputs."""
        if self._steps == self._steady_steps:
            now = self._now()
            self._status_pub.publish(String(data=json.dumps({
                "robot": self.robot, "driving": False, "missing": list(self.core.missing(now)), "protecting": False,
                "events": 0 if self.core.protection is None else int(self.core.protection.events),
                "problem": None, "newest_age": None, "stamp": now / 1e9, "idle": True})))
        self._steady_steps = self._steps

    def _control(self) -> None:
        self._steps += 1
        now = self._now()
        decision = self.core.step(now)
        self._send(decision.cmd)
        self._report(decision, now)

    def _send(self, cmd: np.ndarray) -> None:
        v, w = float(cmd[0]), float(cmd[1])
        if self._stamped:
            msg = TwistStamped()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = "base_link"
            msg.twist.linear.x, msg.twist.angular.z = v, w
        else:
            msg = Twist()
            msg.linear.x, msg.angular.z = v, w
        self._cmd_pub.publish(msg)

    def _report(self, d: Decision, now: int) -> None:
        """Log state changes once; publish the status on change and every second."""
        last, log = self._last, self.get_logger()
        changed = last is None or (d.missing, d.protecting, d.problem) != (last.missing, last.protecting, last.problem)
        if d.missing and last is None:
            log.info(f"robot {self.robot}: standing still until it has {', '.join(d.missing)}")
        elif d.missing and last.driving:
            log.warning(f"robot {self.robot} stopped: stale or no {', '.join(d.missing)} "
                        f"(timeout {self.core.timeout_ns / 1e9:g} s)")
        elif d.driving and (last is None or not last.driving):
            log.info(f"robot {self.robot}: inputs fresh, driving")
        if d.problem and (last is None or d.problem != last.problem):
            log.warning(f"robot {self.robot}: {d.problem}")
        self._last = d
        if changed or now - self._status_ns >= STATUS_PERIOD_NS:
            self._status_ns = now
            guard = self.core.protection
            self._status_pub.publish(String(data=json.dumps({
                "robot": self.robot, "driving": d.driving, "missing": list(d.missing), "protecting": d.protecting,
                "events": int(guard.events) if guard is not None else 0, "problem": d.problem,
                "newest_age": d.newest_age, "stamp": now / 1e9})))

    def destroy_node(self) -> None:
        """Stop the robot before leaving: a zero command, acknowledged by the subscribers (up to 1 s)."""
        self._send(np.zeros(2))
        self._cmd_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        super().destroy_node()


def _stamp(msg) -> int:
    """The header stamp (ns) of a message."""
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def main(args=None) -> int:
    return run_node(ControllerNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
