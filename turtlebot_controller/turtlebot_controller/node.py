"""The controller node: an exported SwarmGAIL policy driving one TurtleBot 4 (real or simulated).

Run on robot i (``turtlebot_controller`` is the console script of a colcon install;
``python -m turtlebot_controller.node`` in a venv)::

    turtlebot_controller --ros-args -r __ns:=/robot_0 -p robot:=0 -p robots:="[0, 1, 2]" \\
        -p policy:=runs/NAME/policy [-p use_sim_time:=true]

The node is a thin shell around :class:`~turtlebot_controller.core.ControllerCore`:
every ``1 / control_rate`` s (node clock) it publishes the core's command on
``cmd_vel``, and on ``~/status`` (std_msgs/String, JSON: ``robot``, ``driving``,
``missing``, ``protecting``, ``events``, ``problem``, ``newest_age`` (s from the newest
input's header stamp to the step), ``warnings``, ``stamp``) once a second and on every change;
while no control step runs (a paused simulator's clock stands still) it reports
``"idle": true`` with the inputs still missing once a wall second. A stale or missing input
stops the robot and is logged once (and once again when the robot drives on); a zero command
is published on shutdown.

Defaults are a TurtleBot 4's (:mod:`turtlebot_controller.turtlebot4`); ``swarmgail controller``
passes the simulator's (``scan_yaw`` 0, ``pose_freeze_timeout`` 0).

Every ``graph_check_period`` s (wall clock) the node looks at the ROS graph: the type of
``cmd_vel``'s subscribers (the node does not report driving until one hears the type it
publishes), the publishers of the pose topics (another type, e.g. an older Vicon receiver's
millimetre message, is named), a missing ``hazard_detection`` publisher (with the TurtleBot 4
republisher setting that enables it), and the Create 3's reflexes (``motion_control``'s
parameters, when that node is up). What it finds is logged once and listed in the status's
``warnings``.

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
``pose_array_topic`` [""]
    instead of ``pose_topic``: one geometry_msgs/PoseArray with every robot's pose, ``poses[i]``
    of robot i (NaN: unknown), as the simulator's ``/swarm/poses`` and the base station's
    :mod:`~turtlebot_controller.pose_relay` publish it; one stream per robot instead of N.
``pose_freeze_timeout`` [1.0]
    s after which a bit-identical pose counts as frozen (stale); 0 never (the simulator's exact
    poses). All-zero, non-finite and millimetre-sized poses never count.
``lidar_source`` ["auto"]
    "poses" (other robots from their poses: what the policy was trained on), "scan", or
    "auto" = poses when ``robots`` names other robots, else scan.
``bumper_source`` ["auto"]
    "hazard_detection" (irobot_create_msgs/HazardDetectionVector, BUMP entries), "bumper"
    (std_msgs/Bool), or "auto" = hazard_detection when irobot_create_msgs is installed.
``cmd_vel_type`` ["auto"]
    "auto" follows ``cmd_vel``'s subscriber (TwistStamped on a Jazzy TurtleBot 4, Twist on Humble);
    "twist" or "twist_stamped" fix it.
``sensor_qos`` ["sensor_data"]
    QoS of the sensor subscriptions: "sensor_data" (best effort: matches best-effort
    drivers and reliable publishers alike) or "reliable".
``arena_file`` [""]
    with an arena, the ground colour comes from the own pose (virtual sensor), else from
    ``ground_color``.
``protection`` [true], ``input_timeout`` [0.5 s], ``scan_yaw`` [pi/2 rad]
    the hardware protection layer; the age at which an input is stale; the yaw of the
    laser frame in the base frame (a TurtleBot 4's RPLIDAR is mounted at +90 deg).
``graph_check_period`` [1.0 s]
    wall seconds between looks at the ROS graph (above).
"""
from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String, UInt8

from swarm_interface import topics
from swarm_interface.ros_messages import quaternion_to_yaw, stamp_to_ns
from swarm_interface.spin import run_node
from swarm_robot.arena import load_arena
from swarm_robot.protection import HardwareProtection
from turtlebot_controller.core import ControllerCore, Decision
from turtlebot_controller.hazards import bumped, hazard_vector_type
from turtlebot_controller.mocap import FREEZE_TIMEOUT, POSE_ARRAY_TYPE, POSE_TYPE, pose_type_problem
from turtlebot_controller.policy_runtime import load_policy
from turtlebot_controller.turtlebot4 import (
    HAZARD_HINT,
    LIDAR_YAW,
    REFLEX_PARAMETERS,
    TWIST_STAMPED,
    cmd_vel_choice,
    reflex_warning,
)

NODE_NAME = "turtlebot_controller"
DEFAULT_NAMESPACE = "/robot_{i}"
SENSOR_QOS = {"sensor_data": qos_profile_sensor_data,
              "reliable": QoSProfile(depth=topics.SENSOR_DEPTH, reliability=ReliabilityPolicy.RELIABLE)}
STATUS_PERIOD_NS = 1_000_000_000
ACK_TIMEOUT = 1.0
"""Seconds to wait on shutdown for the subscribers to acknowledge the final stop."""
HAZARD_GRACE = 3
"""Graph checks without a hazard_detection publisher before it is reported (discovery takes a few s)."""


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
            ("pose_topic", topics.POSE), ("pose_array_topic", ""), ("pose_freeze_timeout", FREEZE_TIMEOUT),
            ("lidar_source", "auto"), ("bumper_source", "auto"), ("cmd_vel_type", "auto"),
            ("sensor_qos", "sensor_data"), ("arena_file", ""), ("protection", True), ("input_timeout", 0.5),
            ("scan_yaw", LIDAR_YAW), ("graph_check_period", 1.0))}
        if not p["policy"]:
            raise ValueError("parameter policy: the path of an exported policy is required")
        rate = float(p["control_rate"])
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"parameter control_rate: must be positive, got {rate}")
        cmd_vel_choice(p["cmd_vel_type"], ())  # ValueError names a bad value
        check_period = float(p["graph_check_period"])
        if not (math.isfinite(check_period) and check_period > 0):
            raise ValueError(f"parameter graph_check_period: must be positive, got {check_period}")
        if p["sensor_qos"] not in SENSOR_QOS:
            raise ValueError(f"parameter sensor_qos: must be one of {sorted(SENSOR_QOS)}, got {p['sensor_qos']!r}")
        robots = [int(r) for r in p["robots"]]
        lidar = p["lidar_source"]
        if lidar == "auto":
            lidar = "poses" if len(set(robots) - {robot}) > 0 and (p["pose_topic"] or p["pose_array_topic"]) else "scan"
        hazards = hazard_vector_type()
        bumper_source = p["bumper_source"]
        if bumper_source == "auto":
            bumper_source = "hazard_detection" if hazards is not None else "bumper"
        if bumper_source not in ("hazard_detection", "bumper"):
            raise ValueError(f"parameter bumper_source: must be auto, hazard_detection or bumper, "
                             f"got {bumper_source!r}")
        if bumper_source == "hazard_detection" and hazards is None:
            raise ValueError("parameter bumper_source: hazard_detection needs irobot_create_msgs, which is not "
                             "installed (apt install ros-$ROS_DISTRO-irobot-create-msgs), or use bumper")
        self.robot = robot
        policy = load_policy(p["policy"])
        self.core = ControllerCore(
            policy=policy, observation=policy.observation, robots=robots, robot=robot, lidar_source=lidar,
            arena=load_arena(p["arena_file"]) if p["arena_file"] else None,
            protection=HardwareProtection() if p["protection"] else None,
            input_timeout=float(p["input_timeout"]), scan_yaw=float(p["scan_yaw"]),
            pose_freeze_timeout=float(p["pose_freeze_timeout"]))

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
        pose_of = robots if lidar == "poses" else [robot] if any("pose of" in n for n in self.core.needed) else []
        self._pose_topics: dict[str, str] = {}
        """Pose topic -> the message type read from it (checked against its publishers)."""
        if pose_of and p["pose_array_topic"]:
            self._pose_topics[p["pose_array_topic"]] = POSE_ARRAY_TYPE
            self.create_subscription(PoseArray, p["pose_array_topic"],
                                     lambda m, rs=tuple(pose_of): self._on_pose_array(rs, m), qos)
        for r in pose_of if not p["pose_array_topic"] else ():
            name = topics.robot_topic(p["pose_topic"], r)
            self._pose_topics[name] = POSE_TYPE
            self.create_subscription(PoseStamped, name, lambda m, r=r: self._on_pose(r, m), qos)
        if not p["arena_file"]:
            self.create_subscription(UInt8, names["ground_color"], lambda m: self.core.on_color(m.data, now()), qos)
        self._names = names
        self._cmd_vel_type = p["cmd_vel_type"]
        self._cmd_pub = None
        self._cmd_type: str | None = None
        self._link_problem: str | None = "the ROS graph not checked yet"
        self._link_checks = 0
        self._graph: dict[str, str] = {}
        """Graph findings by subject (hazard_detection, pose topics, reflexes), for the status's warnings."""
        self._hazard_checks = 0 if bumper_source == "hazard_detection" else None
        self._reflexes_asked = False
        self._status_pub = self.create_publisher(String, "~/status", 10)
        self._last: Decision | None = None
        self._status_ns = -STATUS_PERIOD_NS
        self._steps = 0
        self.create_timer(1.0 / rate, self._control)
        self._steady_steps = -1
        self.create_timer(1.0, self._idle_status, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(check_period, self._check_graph, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._check_graph()
        self.get_logger().info(
            f"robot {robot}: policy {p['policy']} at {rate:g} Hz on {names['cmd_vel']} "
            f"(cmd_vel_type {self._cmd_vel_type}); lidar from {lidar} (scan_yaw {float(p['scan_yaw']):.3f} rad), "
            f"bumper from {bumper_source}, protection {'on' if p['protection'] else 'off'}, "
            f"inputs stale after {p['input_timeout']:g} s")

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
        self._take_pose(robot, msg.pose, self._now(), _stamp(msg))

    def _on_pose_array(self, robots: tuple[int, ...], msg: PoseArray) -> None:
        now, stamp = self._now(), _stamp(msg)
        for r in robots:
            if r < len(msg.poses):
                self._take_pose(r, msg.poses[r], now, stamp)

    def _take_pose(self, robot: int, pose, now: int, stamp: int) -> None:
        q, x = pose.orientation, pose.position
        self.core.on_pose(robot, x.x, x.y, quaternion_to_yaw(q.x, q.y, q.z, q.w), now, stamp, z=x.z,
                          quaternion_norm=math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w))

    # ------------------------------------------------------------------ the ROS graph

    def _check_graph(self) -> None:
        """Follow cmd_vel's subscriber type; name wrong pose types, a missing hazard publisher, reflexes."""
        subscribers = [i.topic_type for i in self.get_subscriptions_info_by_topic(self._names["cmd_vel"])]
        chosen, problem = cmd_vel_choice(self._cmd_vel_type, subscribers)
        if chosen is not None and chosen != self._cmd_type:
            if self._cmd_pub is not None:
                self.destroy_publisher(self._cmd_pub)
            self._cmd_pub = self.create_publisher(TwistStamped if chosen == TWIST_STAMPED else Twist,
                                                  self._names["cmd_vel"], 10)
            self._cmd_type = chosen
            self.get_logger().info(f"robot {self.robot}: publishing {chosen} on {self._names['cmd_vel']}")
        self._link_checks = self._link_checks + 1 if problem else 0
        if problem and (problem != self._link_problem or self._link_checks == HAZARD_GRACE) and (
                chosen is not None and self._cmd_vel_type != "auto" and "does not hear" in problem
                or self._link_checks >= HAZARD_GRACE):
            self.get_logger().warning(f"robot {self.robot}: not driving: {problem}")
        self._link_problem = problem
        for topic, wanted in self._pose_topics.items():
            self._note(topic, pose_type_problem(topic, [i.topic_type for i in self.get_publishers_info_by_topic(topic)],
                                                wanted))
        if self._hazard_checks is not None:
            topic = self._names["hazard_detection"]
            self._hazard_checks = 0 if self.count_publishers(topic) else self._hazard_checks + 1
            self._note("hazard_detection", f"no publisher on {topic}: bumps go unnoticed; {HAZARD_HINT}"
                       if self._hazard_checks >= HAZARD_GRACE else None)
        self._ask_reflexes()

    def _note(self, subject: str, problem: str | None) -> None:
        """Record a graph finding; log it when it appears or changes."""
        if problem is None:
            self._graph.pop(subject, None)
        elif self._graph.get(subject) != problem:
            self._graph[subject] = problem
            self.get_logger().warning(f"robot {self.robot}: {problem}")

    def _ask_reflexes(self) -> None:
        """Once a Create 3's motion_control node is up in the robot's namespace, read its reflex parameters."""
        if self._reflexes_asked:
            return
        prefix = self._names["cmd_vel"].rsplit("/", 1)[0] or self.get_namespace()
        prefix = "/" + prefix.strip("/") if prefix.strip("/") else ""
        if ("motion_control", prefix or "/") not in self.get_node_names_and_namespaces():
            return
        self._reflexes_asked = True
        client = self.create_client(GetParameters, f"{prefix}/motion_control/get_parameters")
        future = client.call_async(GetParameters.Request(names=list(REFLEX_PARAMETERS)))

        def answered(done) -> None:
            values = {}
            for name, value in zip(REFLEX_PARAMETERS, done.result().values if done.result() else ()):
                if value.type == 1:  # rcl_interfaces/ParameterType.PARAMETER_BOOL
                    values[name] = value.bool_value
            self._note("reflexes", reflex_warning(values))
            self.destroy_client(client)

        future.add_done_callback(answered)

    @property
    def warnings(self) -> list[str]:
        """The status's warnings: untrusted inputs and what the graph checks found."""
        return [*self.core.warnings, *(self._graph[k] for k in sorted(self._graph))]

    def _idle_status(self) -> None:
        """While no control step runs (the clock stands still, e.g. a paused simulator), report the inputs."""
        if self._steps == self._steady_steps:
            now = self._now()
            self._status_pub.publish(String(data=json.dumps({
                "robot": self.robot, "driving": False, "missing": [*self.core.missing(now), *self._link_missing()],
                "protecting": False, "events": 0 if self.core.protection is None else int(self.core.protection.events),
                "problem": None, "newest_age": None, "warnings": self.warnings, "stamp": now / 1e9, "idle": True})))
        self._steady_steps = self._steps

    def _control(self) -> None:
        self._steps += 1
        now = self._now()
        decision = self.core.step(now)
        self._send(decision.cmd)
        self._report(decision, now)

    def _link_missing(self) -> list[str]:
        return [f"a cmd_vel subscriber ({self._link_problem})"] if self._link_problem else []

    def _send(self, cmd: np.ndarray) -> None:
        if self._cmd_pub is None:
            return
        v, w = float(cmd[0]), float(cmd[1])
        if self._cmd_type == TWIST_STAMPED:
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
        if self._link_problem:
            d = replace(d, missing=(*d.missing, *self._link_missing()))
        changed = last is None or (d.missing, d.protecting, d.problem, d.warnings) != (
            last.missing, last.protecting, last.problem, last.warnings)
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
                "newest_age": d.newest_age, "warnings": self.warnings, "stamp": now / 1e9})))

    def destroy_node(self) -> None:
        """Stop the robot before leaving: a zero command, acknowledged by the subscribers (up to 1 s)."""
        self._send(np.zeros(2))
        if self._cmd_pub is not None:
            self._cmd_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        super().destroy_node()


def _stamp(msg) -> int:
    """The header stamp (ns) of a message."""
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def main(args=None) -> int:
    return run_node(ControllerNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
