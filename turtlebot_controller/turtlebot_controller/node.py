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

The node runs its own loop (:meth:`ControllerNode.serve`, :func:`main`), not an executor's: one
reused wait set on its inputs (held by a :class:`~swarm_interface.tap.Tap`, which no executor
spins) and the time source's ``/clock``, each message taken as it arrives and read from its CDR
bytes, the command published as CDR bytes, the control step when the node clock reaches it (the
schedule of a ROS timer, :class:`Schedule`), and the executor turned only for what it serves
(parameter services and clients, waited on every 0.1 s; QoS events every 5 s). On simulated time
a step waits (at most 10 ms of wall time) until the inputs stamped with its time are in, and
while they keep coming the ``/clock`` (published just before them) is taken with them instead of
waking the loop by itself. Rclpy's executor spent on each message and timer several times the
step's own cost: at 10 Hz the node took 0.08 cores of this 2-core machine
(``benchmarks/README.md``, ``controller``).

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
import struct
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import GetParameters
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String, UInt8

from swarm_interface import topics
from swarm_interface.qos import SENSOR_QOS
from swarm_interface.ros_messages import (
    CDR_LE,
    odometry_speed_of,
    pose_array_of,
    pose_stamped_of,
    quaternion_to_yaw,
    split_ns,
    stamp_to_ns,
)
from swarm_interface.spin import SPIN_TIMEOUT, run_node
from swarm_interface.tap import Tap
from swarm_robot.arena import load_arena
from swarm_robot.protection import HardwareProtection
from turtlebot_controller.core import ControllerCore, Decision
from turtlebot_controller.hazards import bumped, hazard_vector_type
from turtlebot_controller.mocap import FREEZE_TIMEOUT, POSE_ARRAY_TYPE, POSE_TYPE, pose_type_problem
from turtlebot_controller.policy_runtime import load_policy
from turtlebot_controller.shared_files import arena_path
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
STATUS_PERIOD_NS = 1_000_000_000
ACK_TIMEOUT = 1.0
"""Seconds to wait on shutdown for the subscribers to acknowledge the final stop."""
HAZARD_GRACE = 3
"""Graph checks without a hazard_detection publisher before it is reported (discovery takes a few s)."""
IDLE_PERIOD_NS = 1_000_000_000
"""Wall time between idle reports (while no control step runs)."""
EXECUTOR_PERIOD_NS = 5_000_000_000
"""Wall time between turns of the executor that nothing of its own asked for (QoS events)."""
SERVICE_PERIOD_NS = 100_000_000
"""Wall time after which the loop's next wait includes the executor's entities (services, clients, timers); as
the wait lasts at most ``SPIN_TIMEOUT``, a parameter request waits at most the two together."""
STEP_GRACE_NS = 10_000_000
"""Wall time a step on simulated time waits at most for the inputs stamped with its time."""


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
            arena=load_arena(arena_path(p["arena_file"])) if p["arena_file"] else None,
            protection=HardwareProtection() if p["protection"] else None,
            input_timeout=float(p["input_timeout"]), scan_yaw=float(p["scan_yaw"]),
            pose_freeze_timeout=float(p["pose_freeze_timeout"]))

        names = robot_topics(p["namespace"], robot)
        qos = SENSOR_QOS[p["sensor_qos"]]
        self._tap = Tap(self)
        """The input subscriptions, taken by :meth:`serve` (raw CDR bytes)."""
        self._inputs: dict[int, tuple] = {}
        """By subscription handle pointer, in subscription order: (handle, message type, callback(bytes))."""
        self._arrival = 0
        """Node clock (ns) of the messages being taken (their arrival: the loop's wake)."""
        self._clock_ns: int | None = None
        """The node clock (ns) as the last ``/clock`` the loop handed to the time source set it (None: ask it)."""
        self._listen(Odometry, names["odom"], self._on_odom, qos)
        if "scan" in self.core.needed:
            self._listen(LaserScan, names["scan"], self._on_scan, qos)
        if bumper_source == "hazard_detection":
            self._listen(hazards, names["hazard_detection"],
                         lambda data: self._on_hazards(deserialize_message(data, hazards)), qos)
        else:
            self._listen(Bool, names["bumper"], lambda data: _byte_of(data, Bool) and self.core.on_bump(), qos)
        pose_of = robots if lidar == "poses" else [robot] if any("pose of" in n for n in self.core.needed) else []
        self._pose_topics: dict[str, str] = {}
        """Pose topic -> the message type read from it (checked against its publishers)."""
        if pose_of and p["pose_array_topic"]:
            self._pose_topics[p["pose_array_topic"]] = POSE_ARRAY_TYPE
            self._listen(PoseArray, p["pose_array_topic"],
                         lambda data, rs=tuple(pose_of): self._on_pose_array(rs, data), qos)
        for r in pose_of if not p["pose_array_topic"] else ():
            name = topics.robot_topic(p["pose_topic"], r)
            self._pose_topics[name] = POSE_TYPE
            self._listen(PoseStamped, name, lambda data, r=r: self._on_pose(r, data), qos)
        if not p["arena_file"]:
            self._listen(UInt8, names["ground_color"],
                         lambda data: self.core.on_color(_byte_of(data, UInt8), self._arrival), qos)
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
        self._step_timer = Schedule(int(1.0 / rate * 1e9), self._now())
        """The control step's timer on the node clock (simulated time against the simulator)."""
        self._steady_steps = -1
        steady = time.monotonic_ns()
        self._idle_timer = Schedule(IDLE_PERIOD_NS, steady)
        self._graph_timer = Schedule(int(check_period * 1e9), steady)
        self._executor_timer = Schedule(EXECUTOR_PERIOD_NS, steady)
        self._pending: int | None = None
        """Wall deadline (ns, steady) of a step that is due and waits for its inputs (simulated time)."""
        self._pending_clock = 0
        self._complete_ticks = 0
        """Consecutive steps on simulated time whose inputs were all in: from 2 on, the inputs' arrival wakes the
        loop and the ``/clock`` is taken then (it comes first), one wake a period fewer."""
        self._service_timer = Schedule(SERVICE_PERIOD_NS, steady)
        self._wait_sets: dict[tuple[bool, int], object] = {}
        self._wait_counts: tuple[int, ...] = ()
        self._entities: tuple | None = None
        """Handles the loop waits on (None: to be listed again, after anything that may change them)."""
        self._own: list = []
        self._check_graph()
        self.get_logger().info(
            f"robot {robot}: policy {p['policy']} at {rate:g} Hz on {names['cmd_vel']} "
            f"(cmd_vel_type {self._cmd_vel_type}); lidar from {lidar} (scan_yaw {float(p['scan_yaw']):.3f} rad), "
            f"bumper from {bumper_source}, protection {'on' if p['protection'] else 'off'}, "
            f"inputs stale after {p['input_timeout']:g} s")

    def _now(self) -> int:
        """The node clock (ns): on simulated time the ``/clock`` the loop took last (what the time source set)."""
        if self._clock_ns is not None:
            return self._clock_ns
        return self.get_clock().now().nanoseconds

    def _listen(self, msg_type, topic: str, callback: Callable[[bytes], None], qos) -> None:
        """Subscribe ``callback`` (the message's CDR bytes) to ``topic`` on the tap; :meth:`serve` takes them."""
        sub = self._tap.subscribe(msg_type, topic, callback, qos, check_qos=True)
        self._inputs[sub.handle.pointer] = (sub.handle, sub.msg_type, callback)

    def _on_odom(self, data: bytes) -> None:
        stamp, v = odometry_speed_of(data)
        self.core.on_odom(v, self._arrival, stamp)

    def _on_scan(self, data: bytes) -> None:
        stamp, ranges, angle_min, angle_increment, range_min, range_max = _laser_scan_of(data)
        try:
            self.core.on_scan(ranges, angle_min, angle_increment, range_min, range_max, self._arrival, stamp)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring a malformed scan: {exc}", throttle_duration_sec=5.0)

    def _on_hazards(self, msg) -> None:
        if bumped(d.type for d in msg.detections):
            self.core.on_bump()

    def _on_pose(self, robot: int, data: bytes) -> None:
        stamp, *pose = pose_stamped_of(data)
        self._take_pose(robot, pose, self._arrival, stamp)

    def _on_pose_array(self, robots: tuple[int, ...], data: bytes) -> None:
        stamp, poses = pose_array_of(data)
        rows = poses.tolist()
        for r in robots:
            if r < len(rows):
                self._take_pose(r, rows[r], self._arrival, stamp)

    def _take_pose(self, robot: int, pose, now: int, stamp: int) -> None:
        """``pose`` = (x, y, z, qx, qy, qz, qw) in metres."""
        x, y, z, qx, qy, qz, qw = pose
        self.core.on_pose(robot, x, y, quaternion_to_yaw(qx, qy, qz, qw), now, stamp, z=z,
                          quaternion_norm=math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw))

    # ------------------------------------------------------------------ the loop

    def serve(self, executor, timeout: float) -> None:
        """One turn of the node's loop: wait up to ``timeout`` s (less when the step is due on wall time) for its
        inputs and the ``/clock`` (and, every :data:`SERVICE_PERIOD_NS`, the executor's entities); take the
        ready messages, one per subscription (the node's own, i.e. the time source's ``/clock``, first, as
        the executor would); run the control step, the idle report and the graph check when their timers are
        due (the last two at the first wake after, at most ``timeout`` late); and turn ``executor`` (which
        holds this node) once for each of its ready timers and services, twice for each ready client (the
        answer, then its future's callbacks), and every :data:`EXECUTOR_PERIOD_NS`.

        On simulated time a step waits until every input it needs carries the step's stamp (the simulator
        publishes them just after the clock), for at most :data:`STEP_GRACE_NS` of wall time."""
        sim_time = self.get_clock().ros_time_is_active
        if not sim_time:
            self._clock_ns = None
        wait_ns = int(timeout * 1e9)  # the once-a-second duties wait for the next wake (at most ``timeout``)
        if self._pending is not None:
            wait_ns = min(wait_ns, self._pending - time.monotonic_ns())
        elif not sim_time:  # the clock moves by itself: the step is a deadline
            wait_ns = min(wait_ns, self._step_timer.until(self._now()))
        everything = self._service_timer.due(time.monotonic_ns())
        with_clock = everything or self._complete_ticks < 2
        subs, timers, clients, services = self._wait(max(wait_ns, 0), everything, with_clock)
        for sub in self._own:  # the time source's /clock (taken whenever there, waited on or not)
            if (not with_clock or sub.handle.pointer in subs) and (
                    taken := sub.handle.take_message(sub.msg_type, sub.raw)):
                sub.callback(taken[0])
                if sim_time and sub.msg_type is ClockMsg and sub.topic_name == topics.CLOCK:
                    self._clock_ns = stamp_to_ns(taken[0].clock.sec, taken[0].clock.nanosec)
        now = self._arrival = self._now()
        for pointer in subs:  # one message each: a subscription with more is ready again at once
            if (reader := self._inputs.get(pointer)) is not None and (taken := reader[0].take_message(
                    reader[1], True)) is not None:
                reader[2](taken[0])
        steady = time.monotonic_ns()
        self._run_steps(now, steady, sim_time)
        if self._idle_timer.due(steady):
            self._idle_status()
        if self._graph_timer.due(steady):
            self._check_graph()
            self._entities = None
        turns = len(timers) + 2 * len(clients) + len(services) + self._executor_timer.due(steady)
        for _ in range(turns):
            executor.spin_once(timeout_sec=0.0)
        if turns:  # the executor's callbacks may have made or destroyed entities, or set the clock
            self._entities = self._clock_ns = None

    def _run_steps(self, now: int, steady: int, sim_time: bool) -> None:
        """The control steps due at ``now`` (node clock; ``steady``: wall), see :meth:`serve`."""
        while True:
            if self._pending is None:
                if not self._step_timer.due(now):
                    return
                complete = not sim_time or self.core.inputs_since(now)
                if not complete:
                    self._pending, self._pending_clock = steady + STEP_GRACE_NS, now
                    return
            else:
                complete = self.core.inputs_since(now)
                if steady < self._pending and now == self._pending_clock and not complete:
                    return
            self._pending = None
            self._complete_ticks = self._complete_ticks + 1 if sim_time and complete else 0
            self._control(now)

    def _wait(self, timeout_ns: int, everything: bool, with_clock: bool) -> tuple:
        """Handle pointers of the ready (subscriptions, timers, clients, services) after waiting up to
        ``timeout_ns`` for one: the inputs, with ``with_clock`` the node's subscriptions (the time source's),
        and with ``everything`` also the executor's entities (each an rmw wait costs by the entity)."""
        if self._entities is None:
            self._own = list(self.subscriptions)
            handles = ([s.handle for s in self._own], [reader[0] for reader in self._inputs.values()],
                       [t.handle for t in self.timers], [c.handle for c in self.clients],
                       [s.handle for s in self.services])
            counts = tuple(len(h) for h in handles)
            if counts != self._wait_counts:
                self._wait_sets = {}
            self._entities, self._wait_counts = handles, counts
        own, inputs, timers, clients, services = self._entities
        subs = own + inputs if with_clock or everything else inputs
        if not everything:
            timers = clients = services = ()
        if not self.context.ok():
            raise ExternalShutdownException()
        with self.context.handle:
            if (ws := self._wait_sets.get((everything, len(subs)))) is None:
                ws = self._wait_sets[everything, len(subs)] = _rclpy.WaitSet(
                    len(subs), 0, len(timers), len(clients), len(services), 0, self.context.handle)
            ws.clear_entities()
            for handle in subs:
                ws.add_subscription(handle)
            for handle in timers:
                ws.add_timer(handle)
            for handle in clients:
                ws.add_client(handle)
            for handle in services:
                ws.add_service(handle)
            ws.wait(timeout_ns)
            ready = (ws.get_ready_entities("subscription"), ws.get_ready_entities("timer") if timers else (),
                     ws.get_ready_entities("client") if clients else (),
                     ws.get_ready_entities("service") if services else ())
        if not self.context.ok():
            raise ExternalShutdownException()
        return ready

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

    def _control(self, now: int) -> None:
        self._steps += 1
        decision = self.core.step(now)
        self._send(decision.cmd, now)
        self._report(decision, now)

    def _link_missing(self) -> list[str]:
        if self._link_problem and self._cmd_pub is not None and self._cmd_pub.get_subscription_count() > 0:
            self._link_problem = None  # matched: a subscriber of the published type hears it (before the graph check)
        return [f"a cmd_vel subscriber ({self._link_problem})"] if self._link_problem else []

    def _send(self, cmd: np.ndarray, now: int) -> None:
        """Publish (v, w) as the CDR bytes of the Twist or TwistStamped (frame ``base_link``, stamped ``now``)."""
        if self._cmd_pub is None:
            return
        v, w = float(cmd[0]), float(cmd[1])
        if self._cmd_type == TWIST_STAMPED:
            self._cmd_pub.publish(_twist_stamped_cdr(now, v, w))
        else:
            self._cmd_pub.publish(_TWIST.pack(*CDR_HEADER, v, 0.0, 0.0, 0.0, 0.0, w))

    def _report(self, d: Decision, now: int) -> None:
        """Log state changes once; publish the status on change and every second."""
        last, log = self._last, self.get_logger()
        if self._link_problem and (link := self._link_missing()):
            d = replace(d, missing=(*d.missing, *link))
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
        self._send(np.zeros(2), self._now())
        if self._cmd_pub is not None:
            self._cmd_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        self._tap.destroy()
        super().destroy_node()


class Schedule:
    """A timer's schedule as rcl keeps it (``rcl_timer_call``): due every ``period_ns`` from ``start_ns``;
    a call that is late by whole periods skips them (and may be due again at once, as rcl's is), and a
    clock that jumps back before the last call restarts the period (rcl's jump handling)."""

    def __init__(self, period_ns: int, start_ns: int):
        self.period_ns = int(period_ns)
        self.last_ns = int(start_ns)
        self.next_ns = self.last_ns + self.period_ns

    def until(self, now_ns: int) -> int:
        """Nanoseconds until the schedule is due (<= 0: due)."""
        return self.next_ns - now_ns

    def due(self, now_ns: int) -> bool:
        """Whether a call is due at ``now_ns``; if so, the call is counted (the schedule moves on)."""
        if now_ns < self.last_ns:
            self.last_ns, self.next_ns = now_ns, now_ns + self.period_ns
        if self.next_ns > now_ns:
            return False
        self.last_ns = now_ns
        self.next_ns += self.period_ns
        if self.next_ns < now_ns:
            self.next_ns += (1 + (now_ns - self.next_ns - 1) // self.period_ns) * self.period_ns
        return True


def _stamp(msg) -> int:
    """The header stamp (ns) of a message."""
    return stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


_HEADER = struct.Struct("<iII")
_SCAN = struct.Struct("<7fI")
"""angle_min, angle_max, angle_increment, time_increment, scan_time, range_min, range_max, len(ranges)."""
CDR = (CDR_LE, b"\x00\x00")
"""Plain CDR, little- and big-endian: a one-byte message's payload is its byte either way."""


CDR_HEADER = (0, 1, 0, 0)
"""The encapsulation bytes of little-endian CDR (:data:`~swarm_interface.ros_messages.CDR_LE` and options)."""
_TWIST = struct.Struct("<4B6d")
_BASE_LINK = b"base_link\0"
_TWIST_STAMPED = struct.Struct(f"<4BiII{len(_BASE_LINK)}s{(-(12 + len(_BASE_LINK))) % 8}x6d")


def _twist_stamped_cdr(stamp_ns: int, v: float, w: float) -> bytes:
    """The CDR bytes of a geometry_msgs/TwistStamped in ``base_link`` stamped ``stamp_ns`` (what
    ``serialize_message`` gives, padding aside)."""
    sec, nanosec = split_ns(stamp_ns)
    return _TWIST_STAMPED.pack(*CDR_HEADER, sec, nanosec, len(_BASE_LINK), _BASE_LINK, v, 0.0, 0.0, 0.0, 0.0, w)


def _laser_scan_of(data: bytes) -> tuple:
    """``(stamp ns, ranges (float32), angle_min, angle_increment, range_min, range_max)`` of a serialised
    sensor_msgs/LaserScan: read from little-endian CDR (the ranges a read-only view of ``data``),
    deserialised from anything else."""
    if len(data) >= 16 and data[:2] == CDR_LE:
        sec, nanosec, length = _HEADER.unpack_from(data, 4)
        offset = 16 + length
        offset += (-(offset - 4)) % 4
        if len(data) >= offset + _SCAN.size:
            angle_min, _, angle_increment, _, _, range_min, range_max, count = _SCAN.unpack_from(data, offset)
            if len(data) >= offset + _SCAN.size + 4 * count:
                ranges = np.frombuffer(data, dtype="<f4", count=count, offset=offset + _SCAN.size)
                return stamp_to_ns(sec, nanosec), ranges, angle_min, angle_increment, range_min, range_max
    msg = deserialize_message(data, LaserScan)
    return _stamp(msg), msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max


def _byte_of(data: bytes, msg_type) -> int:
    """The value of a serialised one-byte message (std_msgs/Bool, UInt8)."""
    if len(data) >= 5 and data[:2] in CDR:
        return data[4]
    return int(deserialize_message(data, msg_type).data)


def main(args=None) -> int:
    """Run the node until SIGINT or SIGTERM (:func:`swarm_interface.spin.run_node`) with its own loop
    (:meth:`ControllerNode.serve`) instead of the executor's."""
    return run_node(ControllerNode, name=NODE_NAME, args=args,
                    turn=lambda node, executor: node.serve(executor, SPIN_TIMEOUT))


if __name__ == "__main__":
    raise SystemExit(main())
