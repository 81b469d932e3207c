"""The simulator node: one :class:`SwarmSim` arena stepped in (scaled) real time behind the robot topics.

Run: ``python -m swarm_sim_node.node --ros-args -p robots:=3 -p arena_file:=ros2_ws/config/arenas/foraging.json``.

Publishes, per robot i (names in :mod:`swarm_interface.topics`), at ``publish_rate`` Hz
of simulated time: ``/robot_i/odom`` (nav_msgs/Odometry: world-frame pose, twist =
achieved forward speed and turn rate), ``/robot_i/scan`` (sensor_msgs/LaserScan of the
other robots, :func:`swarm_sim_node.scan.cast_scan`), ``/robot_i/bumper`` (std_msgs/Bool,
contact since the previous message), ``/robot_i/ground_color`` (std_msgs/UInt8) and
``/vicon/robot_i/robot_i`` (geometry_msgs/PoseStamped, frame ``world``); all robots'
poses in one ``/swarm/poses`` (geometry_msgs/PoseArray, same stamp, :data:`topics.POSES`); and
``/clock`` after every physics step. Scans are cast and published only while some
robot's scan topic has a subscriber (the lidar of 100 robots is a third of the node's
time). Messages are published as prebuilt CDR bytes
(:class:`~swarm_interface.cdr_cache.SerializedMessages`), which halves the cost of a
publish. Every stamp is the simulated clock, which counts physics steps since the node
started and never runs backwards (a reset restarts the episode, not the clock).

Subscribes ``/robot_i/cmd_vel`` (geometry_msgs/Twist, or TwistStamped with
``cmd_vel_stamped``), taking every queued command at the start of each physics step
(:class:`~swarm_interface.tap.Tap`: at 100 robots the executor's handling of 1,000 commands a
second cost more than the physics). The engine clamps commands to the robot's limits and turns a
non-finite one into a stop; the node logs a warning naming the robot (at most one per
robot every ``warn_period`` wall seconds). A robot whose last command is older than
``cmd_timeout`` simulated seconds stops, like a Create 3 base (the boundary, in physics
steps: :mod:`swarm_sim_node.watchdog`).

Services: ``~/reset`` (std_srvs/Trigger) respawns the robots from the ``seed``
parameter if it was changed since the last spawn, else from the next seed, in the
arena read again from ``arena_file``; the ``seed`` parameter then holds the seed in
use. A reset takes one physics step of clock time without physics, and the new
state is published at once with that fresh stamp (so no stamp names two states).
``~/pause`` and ``~/resume`` (Trigger) stop and restart the physics and the clock. With
``paused`` the node starts paused; while paused it republishes the clock and the
(unchanged) sensors every second, so nodes that join meanwhile see the world they
will start in.

Parameters (``ros2_ws/config/swarm_sim.yaml``): ``robots``, ``arena_file`` ("" = the
empty 4 m x 4 m arena), ``seed``, ``physics_dt`` (s), ``rate_factor`` (simulated seconds
per wall second; 0 = as fast as possible; may be changed while running),
``publish_rate`` (Hz), ``cmd_timeout`` (s), ``cmd_vel_stamped``, ``scan_beams``,
``scan_range_max`` (m), ``warn_period`` (s), ``scan_walls`` (the scan also sees the
arena's bounds and walls, as a real lidar does; default false, the reference tool's
robots-only scan) and ``protection`` (every robot behind the real robots' hardware
protection layer, :mod:`swarm_robot.protection`).
"""
from __future__ import annotations

import array
import math
import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseArray, PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, UInt8
from std_srvs.srv import Trigger

from swarm_interface import topics
from swarm_interface.cdr_cache import Field, SerializedMessages, attribute_setter
from swarm_interface.qos import publisher_events
from swarm_interface.ros_messages import pose_array_cdr, seconds_to_ns, split_ns, yaw_to_quaternion
from swarm_interface.spin import run_node
from swarm_interface.tap import Tap
from swarm_robot.arena import Arena, ArenaError, load_arena
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import V_MAX, W_MAX
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.scan import SCAN_BEAMS, SCAN_RANGE_MAX, arena_segments, beam_angles, cast_scan, cast_walls
from swarm_sim_node.watchdog import CommandWatchdog

NODE_NAME = "swarm_sim"
DEFAULT_ARENA = Arena(mission="standing_still", name="empty")
MAX_SEED = 2 ** 32 - 1
READ_ONLY = ParameterDescriptor(read_only=True)


class SwarmSimNode(Node):
    """Steps one arena of ``robots`` robots and publishes their sensors; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = self._declare_parameters()
        if self.get_parameter("use_sim_time").value:
            raise ValueError("use_sim_time must be false: this node publishes the simulated /clock")
        self.n_robots = p["robots"]
        self.physics_dt = p["physics_dt"]
        self._dt_ns = seconds_to_ns(self.physics_dt)
        self._publish_every = max(1, round(1.0 / (p["publish_rate"] * self.physics_dt)))
        self._warn_period = p["warn_period"]
        self._beams = p["scan_beams"]
        self._range_max = p["scan_range_max"]
        self._scan_walls = bool(p["scan_walls"])
        self._protection = bool(p["protection"])

        self._arena_file = p["arena_file"]
        self._seed = p["seed"]
        self.sim = self._make_sim(self._load_arena(self._arena_file), self._seed)
        self.steps = 0
        """Physics steps since the node started; the clock is ``steps * physics_dt``."""
        self.paused = bool(p["paused"])
        self._watchdog = CommandWatchdog(n_robots=self.n_robots, physics_dt=self.physics_dt,
                                         timeout=p["cmd_timeout"])
        self._last_warning = np.full((self.n_robots, 2), -math.inf)

        self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, topics.SENSOR_DEPTH)
        self._clock_msg = ClockMsg()
        self._stamp = Time()
        self._make_robot_io(p["cmd_vel_stamped"])
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/resume", self._on_resume)
        self._timer = None
        self._start_timer(p["rate_factor"])
        self.create_timer(1.0, self._while_paused)
        self.add_on_set_parameters_callback(self._check_parameters)
        self._publish_sensors()
        self.get_logger().info(
            f"{self.n_robots} robots in arena {self._arena_file or DEFAULT_ARENA.name!r} (seed {self._seed}), "
            f"physics {self.physics_dt:g} s, sensors every {self._publish_every} steps, "
            f"rate factor {p['rate_factor'] or 'unbounded'}")

    # ------------------------------------------------------------ setup

    def _declare_parameters(self) -> dict:
        values = {}
        for name, default, read_only in (
            ("robots", 3, True), ("arena_file", "", False), ("seed", 0, False), ("physics_dt", 0.1, True),
            ("rate_factor", 1.0, False), ("publish_rate", 10.0, True), ("cmd_timeout", 0.5, False),
            ("cmd_vel_stamped", False, True), ("scan_beams", SCAN_BEAMS, True),
            ("scan_range_max", SCAN_RANGE_MAX, True), ("warn_period", 5.0, False), ("scan_walls", False, True),
            ("protection", False, True), ("paused", False, True),
        ):
            values[name] = self.declare_parameter(name, default, READ_ONLY if read_only else None).value
        problems = [self._parameter_problem(name, value) for name, value in values.items()]
        problems = [p for p in problems if p]
        if problems:
            raise ValueError("; ".join(problems))
        return values

    @staticmethod
    def _parameter_problem(name: str, value) -> str | None:
        """Why ``value`` is not acceptable for parameter ``name`` (None if it is)."""
        if name == "robots" and not (isinstance(value, int) and 1 <= value <= 1000):
            return f"robots must be an integer in [1, 1000], got {value!r}"
        if name == "seed" and not (isinstance(value, int) and 0 <= value <= MAX_SEED):
            return f"seed must be an integer in [0, {MAX_SEED}], got {value!r}"
        if name == "scan_beams" and not (isinstance(value, int) and 3 <= value <= 10000):
            return f"scan_beams must be an integer in [3, 10000], got {value!r}"
        if name == "rate_factor" and not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            return f"rate_factor must be a finite number >= 0 (0 = as fast as possible), got {value!r}"
        if name in ("physics_dt", "publish_rate", "cmd_timeout", "scan_range_max", "warn_period") and not (
                isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            return f"{name} must be a positive number, got {value!r}"
        if name == "arena_file" and not isinstance(value, str):
            return f"arena_file must be a string, got {value!r}"
        return None

    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        problems = [self._parameter_problem(p.name, p.value) for p in params]
        problems = [p for p in problems if p]
        if problems:
            return SetParametersResult(successful=False, reason="; ".join(problems))
        for p in params:
            if p.name == "rate_factor":
                self._start_timer(float(p.value))
            elif p.name == "cmd_timeout":
                self._watchdog.timeout = float(p.value)
            elif p.name == "warn_period":
                self._warn_period = float(p.value)
        return SetParametersResult(successful=True)

    def _make_sim(self, arena: Arena, seed: int) -> SwarmSim:
        guard = HardwareProtection(shape=(1, self.n_robots)) if self._protection else None
        return SwarmSim(arena, n_envs=1, n_robots=self.n_robots, physics_dt=self.physics_dt, seed=seed,
                        protection=guard)

    def _load_arena(self, path: str) -> Arena:
        return load_arena(path, self.n_robots) if path else DEFAULT_ARENA

    def _make_robot_io(self, stamped: bool) -> None:
        n, depth = self.n_robots, topics.SENSOR_DEPTH
        def pubs(msg_type, pattern):
            return [self.create_publisher(msg_type, topics.robot_topic(pattern, i), depth,
                                          event_callbacks=publisher_events(i)) for i in range(n)]
        self._odom_pubs = pubs(Odometry, topics.ODOM)
        self._scan_pubs = pubs(LaserScan, topics.SCAN)
        self._bumper_pubs = pubs(Bool, topics.BUMPER)
        self._color_pubs = pubs(UInt8, topics.GROUND_COLOR)
        self._pose_pubs = pubs(PoseStamped, topics.POSE)
        self._poses_pub = self.create_publisher(PoseArray, topics.POSES, depth)
        self._poses = np.zeros((n, 7))
        self._poses[:, 6] = 1.0
        angle_min, increment = beam_angles(self._beams)
        odoms, scans, poses = [], [], []
        for i in range(n):
            odom = Odometry()
            odom.header.frame_id = topics.WORLD_FRAME
            odom.child_frame_id = topics.robot_topic(topics.BASE_FRAME, i)
            odoms.append(odom)
            scan = LaserScan()
            scan.header.frame_id = topics.robot_topic(topics.LASER_FRAME, i)
            scan.angle_min, scan.angle_increment = angle_min, increment
            scan.angle_max = angle_min + increment * (self._beams - 1)
            scan.scan_time = self._publish_every * self.physics_dt
            scan.range_min, scan.range_max = 0.0, float(self._range_max)
            scan.ranges = array.array("f", bytes(4 * self._beams))
            scans.append(scan)
            pose = PoseStamped()
            pose.header.frame_id = topics.WORLD_FRAME
            poses.append(pose)
        stamp = {"sec": Field(attribute_setter("header.stamp.sec"), "<i4"),
                 "nanosec": Field(attribute_setter("header.stamp.nanosec"), "<u4")}
        def pose_fields(prefix: str) -> dict[str, Field]:
            return {name: Field(attribute_setter(f"{prefix}.{path}"), "<f8") for name, path in (
                ("x", "position.x"), ("y", "position.y"), ("qz", "orientation.z"), ("qw", "orientation.w"))}
        self._odom_data = SerializedMessages(odoms, {
            **stamp, **pose_fields("pose.pose"),
            "v": Field(attribute_setter("twist.twist.linear.x"), "<f8"),
            "w": Field(attribute_setter("twist.twist.angular.z"), "<f8")})
        self._pose_data = SerializedMessages(poses, {**stamp, **pose_fields("pose")})
        self._scan_data = SerializedMessages(scans, {**stamp, "ranges": Field(_set_ranges, "<f4", self._beams)})
        self._bool_data = tuple(serialize_message(Bool(data=b)) for b in (False, True))
        self._color_data = tuple(serialize_message(UInt8(data=c)) for c in range(256))
        msg_type = TwistStamped if stamped else Twist
        self._commands = Tap(self)
        """The robots' cmd_vel subscriptions, taken at the start of every physics step (:meth:`_on_step`)."""
        def twist_of(data: bytes) -> Twist:
            msg = deserialize_message(data, msg_type)
            return msg.twist if stamped else msg

        for i in range(n):
            self._commands.subscribe(msg_type, topics.robot_topic(topics.CMD_VEL, i),
                                     lambda data, i=i: self._on_cmd_vel(i, twist_of(data)), depth,
                                     check_qos=i == 0)

    def _start_timer(self, rate_factor: float) -> None:
        """(Re)start the stepping timer: one physics step per ``physics_dt / rate_factor`` wall seconds."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
        period = self.physics_dt / rate_factor if rate_factor > 0 else 0.0
        self._timer = self.create_timer(period, self._on_step)

    # ------------------------------------------------------------ stepping

    @property
    def clock_ns(self) -> int:
        """The simulated clock (ns): physics steps since start times ``physics_dt``."""
        return self.steps * self._dt_ns

    def _on_cmd_vel(self, i: int, twist: Twist) -> None:
        v, w = twist.linear.x, twist.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self._warn(i, 0, f"non-finite cmd_vel (v={v}, w={w}): robot stopped")
        elif not (0.0 <= v <= V_MAX and -W_MAX <= w <= W_MAX):
            self._warn(i, 1, f"cmd_vel (v={v:g}, w={w:g}) outside v in [0, {V_MAX}] m/s, |w| <= {W_MAX} rad/s: clamped")
        self._watchdog.receive(i, v, w, step=self.steps)

    def _warn(self, i: int, kind: int, text: str) -> None:
        """Log ``text`` for robot ``i`` unless a warning of the same ``kind`` was logged within ``warn_period``."""
        now = time.monotonic()
        if now - self._last_warning[i, kind] >= self._warn_period:
            self._last_warning[i, kind] = now
            self.get_logger().warning(f"robot_{i}: {text}")

    def destroy_node(self) -> None:
        self._commands.destroy()
        super().destroy_node()

    def _on_step(self) -> None:
        self._commands.drain()
        if self.paused:
            return
        self.sim.set_command(self._watchdog.commands(self.steps)[None])
        self.sim.physics_step()
        self._tick_clock()
        if self.steps % self._publish_every == 0:
            self._publish_sensors()

    def _while_paused(self) -> None:
        if self.paused:
            self._clock_pub.publish(self._clock_msg)
            self._publish_sensors()

    def _tick_clock(self) -> None:
        """Advance the clock by one physics step and publish it."""
        self.steps += 1
        sec, nanosec = split_ns(self.clock_ns)
        self._stamp.sec, self._stamp.nanosec = sec, nanosec
        self._clock_msg.clock = self._stamp
        self._clock_pub.publish(self._clock_msg)

    def _publish_sensors(self) -> None:
        """Publish every robot's odom, scan, bumper, ground colour and pose, stamped with the clock."""
        sim = self.sim
        sec, nanosec = split_ns(self.clock_ns)
        pos = sim.pos[0]
        bumper = sim.read_bumper()[0].tolist()
        color = sim.ground_color()[0].tolist()
        scans = any(pub.get_subscription_count() for pub in self._scan_pubs)
        if scans:
            ranges = cast_scan(sim.pos, sim.theta, beams=self._beams, range_max=self._range_max)[0]
            if self._scan_walls:
                ranges = np.minimum(ranges, cast_walls(sim.pos, sim.theta, arena_segments(sim.arena),
                                                       beams=self._beams, range_max=self._range_max)[0])
            self._scan_data.set("ranges", ranges)
        for data in (self._odom_data, self._pose_data, self._scan_data):
            data.set("sec", sec)
            data.set("nanosec", nanosec)
        qz, qw = yaw_to_quaternion(sim.theta[0])
        for data in (self._odom_data, self._pose_data):
            data.set("x", pos[:, 0])
            data.set("y", pos[:, 1])
            data.set("qz", qz)
            data.set("qw", qw)
        self._odom_data.set("v", sim.speed[0])
        self._odom_data.set("w", sim.applied[0, :, 1])
        for i in range(self.n_robots):
            self._odom_pubs[i].publish(self._odom_data.data(i))
            if scans:
                self._scan_pubs[i].publish(self._scan_data.data(i))
            self._bumper_pubs[i].publish(self._bool_data[bumper[i]])
            self._color_pubs[i].publish(self._color_data[color[i]])
            self._pose_pubs[i].publish(self._pose_data.data(i))
        self._poses[:, :2] = pos
        self._poses[:, 5] = qz
        self._poses[:, 6] = qw
        self._poses_pub.publish(pose_array_cdr(self.clock_ns, topics.WORLD_FRAME, self._poses))

    # ------------------------------------------------------------ services

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._commands.drain()  # commands sent before the reset are forgotten with the old episode
        path = self.get_parameter("arena_file").value
        seed = self.get_parameter("seed").value
        if seed == self._seed:
            seed = (self._seed + 1) % (MAX_SEED + 1)
        try:
            arena = self._load_arena(path)
        except ArenaError as exc:
            response.success, response.message = False, f"reset refused, arena_file {path!r}: {exc}"
            self.get_logger().error(response.message)
            return response
        self.sim = self._make_sim(arena, seed)
        self._seed, self._arena_file = seed, path
        self.set_parameters([Parameter("seed", value=seed)])
        self._watchdog.clear()
        self._tick_clock()
        self._publish_sensors()
        response.success = True
        response.message = (f"respawned with seed {seed} in arena {path or DEFAULT_ARENA.name!r} "
                            f"at t={self.clock_ns / 1e9:.3f} s")
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.paused = True
        response.success, response.message = True, f"paused at t={self.clock_ns / 1e9:.3f} s"
        return response

    def _on_resume(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.paused = False
        response.success, response.message = True, f"running from t={self.clock_ns / 1e9:.3f} s"
        return response


def _set_ranges(scan: LaserScan, values) -> None:
    scan.ranges = array.array("f", np.asarray(values, dtype=np.float32).tobytes())


def main(args=None) -> int:
    return run_node(SwarmSimNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
