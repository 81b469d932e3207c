"""The behaviours node: selection and beacon control of the swarm over the robot topics.

Run: ``python -m swarm_behaviors.node --ros-args -p robots:=3 -p arena_file:=... -p use_sim_time:=true``.

Subscribes ``/swarm/command`` and ``/swarm/beacons`` (std_msgs/String, JSON, schema in
:mod:`swarm_behaviors.commands`), every robot's pose (``pose_topic``,
geometry_msgs/PoseStamped, default ``/vicon/robot_{i}/robot_{i}``; with ``pose_array_topic``
set, e.g. to the simulator's ``/swarm/poses``, all of them from that one
geometry_msgs/PoseArray instead) and bumper
(``bumper_topic``, std_msgs/Bool, default ``/robot_{i}/bumper``); nothing else, so it
drives real robots as it drives the simulator. Every ``1 / rate`` seconds it runs
:meth:`SwarmBehaviors.act` on the latest poses and the bumper contacts received since
the previous step (taken then, from a :class:`~swarm_interface.tap.Tap`), and publishes
each robot's command on ``cmd_vel_topic`` (geometry_msgs/Twist, or TwistStamped with
``cmd_vel_stamped``). Until every robot has reported a pose it commands everyone to stand
still; a robot whose pose is older
than ``pose_timeout`` seconds is commanded to stand still (with a warning). Poses are
read from their CDR bytes (:func:`~swarm_interface.ros_messages.pose_stamped_of`, about
30 times cheaper than deserialising a PoseStamped).

A robot whose ``cmd_vel`` topic has another publisher (a controller node running a
policy on it, or a person's ``ros2 topic pub``) is *released*: the node stops
publishing its commands, so that no two publishers fight over one ``cmd_vel``, and
logs it once. It checks the graph every ``release_period`` seconds; a released robot
whose other publisher is gone is taken back standing still (behaviour stop).

Every command and beacon set is answered on ``/swarm/command_status`` (std_msgs/String):
``{"status": "accepted" | "rejected", "kind": "command" | "beacons", "id": ...,
"reason": "field: problem"}`` (``id`` is the command's or beacon set's, when it could be
read). No message, however malformed, stops the node, and none that reaches it is lost:
the three topics are reliable and keep-all (:data:`swarm_interface.qos.COMMAND_QOS`), and
each callback handles every message queued on its topic, in arrival order, before the
next control tick.

It also publishes ``/swarm/behavior_state`` (std_msgs/String, JSON, latched:
reliable, transient local, depth 1) whenever a behaviour, target or the beacon set
changes, and at least every ``state_period`` seconds: ``{"stamp": ns, "behaviors":
["stop", ...], "targets": [[x, y] | null, ...], "beacons": [beacon objects]}`` (one
entry per robot; the node clock's stamp). Viewers such as the browser tool show it;
no controller reads it.

Service ``~/reset`` (std_srvs/Trigger): every robot back to stop, the arena's beacons
restored, random draws re-seeded from ``seed``. If the ``arena_file`` parameter was
changed since the last (re)load, the arena is read again first (for the bounds and
beacons); a file that does not load refuses the reset and keeps the old arena.

Parameters (``ros2_ws/config/swarm_behaviors.yaml``): ``robots``, ``arena_file`` ("" =
the empty 4 m x 4 m arena), ``seed``, ``rate`` (Hz), ``pose_timeout`` (s),
``pose_topic``, ``bumper_topic``, ``cmd_vel_topic``, ``cmd_vel_stamped``, ``reliable``,
``state_period`` (s), ``release_period`` (s), ``pose_array_topic`` ("" = the per-robot
``pose_topic``s). Only ``arena_file`` may be changed while
running (it takes effect at the next reset).
"""
from __future__ import annotations

import json
import math
import sys
import time
import traceback

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped, Twist, TwistStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from swarm_behaviors.commands import Command, CommandError, parse_beacons, parse_command, request_id
from swarm_behaviors.controller import SwarmBehaviors
from swarm_interface import topics
from swarm_interface.cdr_cache import Field, SerializedMessages, attribute_setter
from swarm_interface.qos import COMMAND_QOS, STATUS_QOS, publisher_events, subscription_events, take_queued
from swarm_interface.ros_messages import pose_stamped_of, quaternion_to_yaw, robot_poses_of
from swarm_interface.spin import run_node
from swarm_interface.tap import Tap
from swarm_robot.arena import Arena, ArenaError, load_arena

NODE_NAME = "swarm_behaviors"
READ_ONLY = ParameterDescriptor(read_only=True)
WARN_PERIOD = 5.0
"""Wall seconds between repeated warnings about the same robot."""
STATE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of the latched ``/swarm/behavior_state``."""
EMPTY_ARENA = Arena(mission="standing_still", name="empty")


class SwarmBehaviorsNode(Node):
    """Runs :class:`SwarmBehaviors` (one env) on topic data; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = {name: self.declare_parameter(name, default, None if name == "arena_file" else READ_ONLY).value
             for name, default in (
            ("robots", 3), ("arena_file", ""), ("seed", 0), ("rate", 10.0), ("pose_timeout", 1.0),
            ("pose_topic", topics.POSE), ("bumper_topic", topics.BUMPER), ("cmd_vel_topic", topics.CMD_VEL),
            ("cmd_vel_stamped", False), ("reliable", True), ("state_period", 1.0), ("release_period", 1.0),
            ("pose_array_topic", ""))}
        n = p["robots"]
        if not 1 <= n <= 1000:
            raise ValueError(f"robots must be in [1, 1000], got {n}")
        if not (math.isfinite(p["rate"]) and p["rate"] > 0 and p["pose_timeout"] > 0 and p["release_period"] > 0):
            raise ValueError(f"rate, pose_timeout and release_period must be positive, got {p['rate']}, "
                             f"{p['pose_timeout']}, {p['release_period']}")
        self.n_robots = n
        self._arena_file = p["arena_file"]
        self.arena = load_arena(self._arena_file) if self._arena_file else EMPTY_ARENA
        self._seed = p["seed"]
        self.behaviors = SwarmBehaviors(n_envs=1, n_robots=n, arena=self.arena, seed=self._seed)
        self._period = 1.0 / p["rate"]
        self._pose_timeout_ns = int(p["pose_timeout"] * 1e9)
        self._pos = np.zeros((1, n, 2))
        self._theta = np.zeros((1, n))
        self._pose_ns = np.full(n, -1, dtype=np.int64)
        """Node-clock time (ns) each robot's pose last arrived, -1 before the first."""
        self._bumper = np.zeros((1, n), dtype=bool)
        self._last_act_ns: int | None = None
        self._last_warning = np.full(n, -math.inf)

        qos = QoSProfile(depth=topics.INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE if p["reliable"]
                         else ReliabilityPolicy.BEST_EFFORT)
        if p["pose_array_topic"]:
            self.create_subscription(PoseArray, p["pose_array_topic"], self._on_pose_array, qos, raw=True)
        for i in range(n):
            if not p["pose_array_topic"]:
                self.create_subscription(PoseStamped, topics.robot_topic(p["pose_topic"], i),
                                         lambda m, i=i: self._on_pose(i, m), qos,
                                         event_callbacks=subscription_events(i), raw=True)
        self._bumpers = Tap(self)
        """The robots' bumper subscriptions, taken at each control step (:meth:`_on_timer`)."""
        for i in range(n):
            self._bumpers.subscribe(Bool, topics.robot_topic(p["bumper_topic"], i),
                                    lambda data, i=i: self._on_bumper(i, deserialize_message(data, Bool)), qos,
                                    check_qos=i == 0)
        self._command_sub = self.create_subscription(String, topics.COMMAND, self._on_command, COMMAND_QOS)
        self._beacons_sub = self.create_subscription(String, topics.BEACONS, self._on_beacons, COMMAND_QOS)
        self._status_pub = self.create_publisher(String, topics.COMMAND_STATUS, STATUS_QOS)
        self._stamped = p["cmd_vel_stamped"]
        msg_type = TwistStamped if self._stamped else Twist
        self._cmd_pubs = [self.create_publisher(msg_type, topics.robot_topic(p["cmd_vel_topic"], i), 10,
                                                event_callbacks=publisher_events(i)) for i in range(n)]
        templates = [msg_type() for _ in range(n)]
        self._cmd_topics = [topics.robot_topic(p["cmd_vel_topic"], i) for i in range(n)]
        self.released = np.zeros(n, dtype=bool)
        """Robots whose cmd_vel another node publishes: this node sends them nothing."""
        if self._stamped:
            for i, m in enumerate(templates):
                m.header.frame_id = topics.robot_topic(topics.BASE_FRAME, i)
        twist = "twist." if self._stamped else ""
        fields = {"v": Field(attribute_setter(twist + "linear.x"), "<f8"),
                  "w": Field(attribute_setter(twist + "angular.z"), "<f8")}
        if self._stamped:
            fields |= {"sec": Field(attribute_setter("header.stamp.sec"), "<i4"),
                       "nanosec": Field(attribute_setter("header.stamp.nanosec"), "<u4")}
        self._cmd_data = SerializedMessages(templates, fields)
        """Every robot's serialized command, rewritten in place each tick (a publish of ready bytes)."""
        self._state_pub = self.create_publisher(String, topics.BEHAVIOR_STATE, STATE_QOS)
        self._state_period_ns = int(p["state_period"] * 1e9)
        self._state_key = None
        self._state_ns: int | None = None
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_timer(self._period, self._on_timer)
        self.create_timer(float(p["release_period"]), self._check_releases)
        self.get_logger().info(f"{n} robots, arena {p['arena_file'] or 'empty'!r}, commands at {p['rate']:g} Hz")

    # ------------------------------------------------------------ inputs

    def _on_pose(self, i: int, data: bytes) -> None:
        _, x, y, _, qx, qy, qz, qw = pose_stamped_of(data)
        yaw = quaternion_to_yaw(qx, qy, qz, qw)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            self._warn(i, f"ignoring a pose with a non-finite position or orientation ({x}, {y}, yaw {yaw})")
            return
        self._pos[0, i] = x, y
        self._theta[0, i] = yaw
        self._pose_ns[i] = self.get_clock().now().nanoseconds

    def _on_pose_array(self, data: bytes) -> None:
        try:
            _, xy, yaw = robot_poses_of(data, self.n_robots)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring {exc}", throttle_duration_sec=5.0)
            return
        good = np.isfinite(xy).all(1) & np.isfinite(yaw)
        for i in np.flatnonzero(~good):
            self._warn(i, f"ignoring a pose with a non-finite position or orientation ({xy[i, 0]}, "
                          f"{xy[i, 1]}, yaw {yaw[i]})")
        self._pos[0, good] = xy[good]
        self._theta[0, good] = yaw[good]
        self._pose_ns[good] = self.get_clock().now().nanoseconds

    def _on_bumper(self, i: int, msg: Bool) -> None:
        if msg.data:
            self._bumper[0, i] = True

    def _on_command(self, msg: String) -> None:
        self._handle("command", msg.data)
        for queued in take_queued(self._command_sub):
            self._handle("command", queued.data)

    def _on_beacons(self, msg: String) -> None:
        self._handle("beacons", msg.data)
        for queued in take_queued(self._beacons_sub):
            self._handle("beacons", queued.data)

    def _handle(self, kind: str, data: str) -> None:
        """Parse and apply one command or beacon set; always answer on the status topic."""
        status = {"status": "accepted", "kind": kind, "id": request_id(data)}
        try:
            if kind == "command":
                command = parse_command(data, n_robots=self.n_robots, bounds=self.arena.bounds)
                self.behaviors.apply(command)
            else:
                self.behaviors.set_beacons(parse_beacons(data, bounds=self.arena.bounds))
        except CommandError as exc:
            status.update(status="rejected", reason=str(exc))
        except Exception as exc:  # a bug must cost one command, never the node
            self.get_logger().error(f"{kind} failed: {traceback.format_exc()}")
            status.update(status="rejected", reason=f"internal: {type(exc).__name__}: {exc}")
        if status["status"] == "rejected":
            self.get_logger().warning(f"rejected {kind}: {status['reason']}")
        self._status_pub.publish(String(data=json.dumps(status)))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        path = self.get_parameter("arena_file").value
        if path != self._arena_file:
            try:
                arena = load_arena(path) if path else EMPTY_ARENA
            except ArenaError as exc:
                response.success, response.message = False, f"reset refused, arena_file {path!r}: {exc}"
                self.get_logger().error(response.message)
                return response
            self.arena, self._arena_file = arena, path
            self.behaviors = SwarmBehaviors(n_envs=1, n_robots=self.n_robots, arena=arena, seed=self._seed)
        self.behaviors.reset(seed=self._seed)
        self._bumper[...] = False
        self._last_act_ns = None
        response.success, response.message = True, "every robot stopped, arena beacons restored"
        return response

    # ------------------------------------------------------------ acting

    def destroy_node(self) -> None:
        self._bumpers.destroy()
        super().destroy_node()

    def _on_timer(self) -> None:
        self._bumpers.drain()
        now = self.get_clock().now().nanoseconds
        n = self.n_robots
        if (self._pose_ns < 0).any():
            cmd = np.zeros((1, n, 2))
        else:
            dt = self._period if self._last_act_ns is None else (now - self._last_act_ns) / 1e9
            if not dt > 0:
                return
            self._last_act_ns = now
            bumper = self._bumper.copy()
            self._bumper[...] = False
            cmd = self.behaviors.act(pos=self._pos, theta=self._theta, bumper=bumper, dt=dt)
            stale = now - self._pose_ns > self._pose_timeout_ns
            if stale.any():
                cmd[0, stale] = 0.0
                for i in np.flatnonzero(stale):
                    self._warn(i, f"no pose for {(now - self._pose_ns[i]) / 1e9:.1f} s: commanded to stand still")
        self._publish(cmd[0], now)
        self._publish_state(now)

    def _publish_state(self, now_ns: int) -> None:
        """Publish ``/swarm/behavior_state`` if it changed or ``state_period`` has passed."""
        b = self.behaviors
        key = (b.behavior.tobytes(), np.nan_to_num(b.target, nan=1e9).tobytes(), b.beacons)
        if key == self._state_key and self._state_ns is not None and now_ns - self._state_ns < self._state_period_ns:
            return
        self._state_key, self._state_ns = key, now_ns
        targets = [None if np.isnan(t[0]) else [round(float(t[0]), 4), round(float(t[1]), 4)] for t in b.target[0]]
        state = {"stamp": now_ns, "behaviors": b.behavior_names()[0].tolist(), "targets": targets,
                 "beacons": [beacon.to_dict() for beacon in b.beacons]}
        self._state_pub.publish(String(data=json.dumps(state)))

    def _check_releases(self) -> None:
        """Release the robots whose cmd_vel has another publisher; take back those it left."""
        others = np.array([self.count_publishers(t) > 1 for t in self._cmd_topics])
        taken_back = np.flatnonzero(self.released & ~others)
        for i in np.flatnonzero(others & ~self.released):
            self.get_logger().info(f"robot_{i}: released, {self._cmd_topics[i]} has another publisher")
        if taken_back.size:
            self.behaviors.apply(Command("stop", robots=tuple(int(i) for i in taken_back)))
            self.get_logger().info(f"robots {taken_back.tolist()}: taken back (standing still), their cmd_vel "
                                   f"has no other publisher")
        self.released = others

    def _publish(self, cmd: np.ndarray, now_ns: int) -> None:
        data = self._cmd_data
        data.set("v", cmd[:, 0])
        data.set("w", cmd[:, 1])
        if self._stamped:
            sec, nanosec = divmod(now_ns, 1_000_000_000)
            data.set("sec", sec)
            data.set("nanosec", nanosec)
        for i, pub in enumerate(self._cmd_pubs):
            if not self.released[i]:
                pub.publish(data.data(i))

    def _warn(self, i: int, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warning[i] >= WARN_PERIOD:
            self._last_warning[i] = now
            self.get_logger().warning(f"robot_{i}: {text}")


def main(args=None) -> int:
    return run_node(SwarmBehaviorsNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
