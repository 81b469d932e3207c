"""The feature aggregator node: the 23 swarm features and the mission reward from the robot topics.

Run: ``python -m feature_aggregator.node --ros-args -p robots:=3 -p arena_file:=... -p use_sim_time:=true``.

Subscribes, per robot i: the pose (``pose_topic``, geometry_msgs/PoseStamped, default
``/vicon/robot_{i}/robot_{i}``, published by the simulator or the Vicon bridge; with
``pose_array_topic`` set, e.g. to the simulator's ``/swarm/poses``, every robot's pose from
that one geometry_msgs/PoseArray instead), the
odometry (``odom_topic``, nav_msgs/Odometry, default ``/robot_{i}/odom``), whose
``twist.linear.x`` is the robot's speed (the simulator's achieved speed, a Create 3's
wheel odometry; chosen over differentiating poses because it is the speed the
in-process core uses, not a chord over the period), and, with
``ground_color_source: topic``, the ground colour (``ground_color_topic``,
std_msgs/UInt8). With ``ground_color_source: arena`` the colour is looked up from the
arena file at the sampled pose instead: the simulator computes its colour topic the
same way, so in simulation both give the same colours, but only the lookup is tied
to the pose's stamp (a UInt8 has none; in ``topic`` mode a tick uses the latest
colour received, which can lag the pose by a message at a patch border).

Every ``control_period`` seconds of message-stamp time it samples the latest pose and
odometry of each robot stamped at or before the tick
(:class:`~feature_aggregator.sampling.StampedSampler`: the result depends on the
stamps, not on DDS timing), updates
:class:`~feature_aggregator.features.SwarmFeatures` and
:class:`~feature_aggregator.rewards.MissionReward`, and publishes ``/swarm/features``
(std_msgs/Float32MultiArray, 23 values; ``layout.dim[0].label`` is the comma-joined
feature labels, ``size`` 23) and ``/swarm/reward`` (std_msgs/Float32). The first tick is
the robots' initial state (``dt = 0``). A tick waits at most ``max_latency`` seconds of
node time for a lagging stream before using the values it holds.

Service ``~/reset`` (std_srvs/Trigger) starts a new episode: features, reward state and
tick schedule start over with the next complete set of messages. If the ``episode_start``
parameter (s of stamp time) was set to a value >= 0 before the call, the new episode's
ticks lie on ``episode_start + k * control_period`` and messages stamped earlier are
ignored, however late they arrive (a recording that knows its episode start gets the same
ticks on a loaded machine); the reset consumes the value (it returns to -1). If the ``arena_file``
parameter was changed since the last (re)load, the arena is read again first (bounds of
the coverage grid, patches of the colour lookup; the mission stays); a file that does
not load refuses the reset and keeps the old arena.

Parameters (``ros2_ws/config/feature_aggregator.yaml``): ``robots``, ``arena_file``
("" = the empty 4 m x 4 m arena), ``mission`` ("" = the arena's), ``control_period``
(s), ``max_latency`` (s), ``pose_topic``, ``odom_topic``, ``ground_color_topic``,
``ground_color_source`` (topic | arena), ``reliable`` (false: best-effort
subscriptions, for drivers publishing sensor-data QoS), ``target_speed`` (m/s,
controlled speed), ``episode_start`` (s, -1 = none; see the reset), ``pose_array_topic``
("" = the per-robot ``pose_topic``s). Only ``arena_file``
and ``episode_start`` may be changed while running (they take effect at the next reset).
"""
from __future__ import annotations

import array
import sys

import numpy as np
from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float32, Float32MultiArray, MultiArrayDimension, UInt8
from std_srvs.srv import Trigger

from feature_aggregator.features import SwarmFeatures
from feature_aggregator.rewards import TARGET_SPEED, MissionReward
from feature_aggregator.sampling import StampedSampler
from swarm_interface import topics
from swarm_interface.qos import subscription_events
from swarm_interface.ros_messages import odometry_speed_of, pose_stamped_of, robot_poses_of, seconds_to_ns
from swarm_interface.spin import run_node
from swarm_robot.arena import Arena, ArenaError, load_arena
from swarm_robot.missions import MISSIONS
from swarm_robot.sensors import GroundSensor

NODE_NAME = "feature_aggregator"
COLOR_SOURCES = ("topic", "arena")
READ_ONLY = ParameterDescriptor(read_only=True)
RESET_PARAMETERS = ("arena_file", "episode_start")
"""The parameters that may change while running; they take effect at the next ``~/reset``."""
POSE, SPEED = range(2)
"""Stream kinds; stream ``kind * robots + i`` is robot i's."""


class FeatureAggregatorNode(Node):
    """Publishes the swarm features and mission reward every control period; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = {name: self.declare_parameter(name, default, None if name in RESET_PARAMETERS else READ_ONLY).value
             for name, default in (
            ("robots", 3), ("arena_file", ""), ("mission", ""), ("control_period", 1.0), ("max_latency", 0.5),
            ("pose_topic", topics.POSE), ("odom_topic", topics.ODOM), ("ground_color_topic", topics.GROUND_COLOR),
            ("ground_color_source", "topic"), ("reliable", True), ("target_speed", TARGET_SPEED),
            ("episode_start", -1.0), ("pose_array_topic", ""))}
        n = p["robots"]
        if not 1 <= n <= 1000:
            raise ValueError(f"robots must be in [1, 1000], got {n}")
        if not p["control_period"] > 0 or not p["max_latency"] >= 0:
            raise ValueError(f"control_period must be > 0 and max_latency >= 0, got {p['control_period']}, "
                             f"{p['max_latency']}")
        if p["ground_color_source"] not in COLOR_SOURCES:
            raise ValueError(f"ground_color_source must be one of {COLOR_SOURCES}, got {p['ground_color_source']!r}")
        self.n_robots = n
        self._arena_file = p["arena_file"]
        arena = _load(self._arena_file)
        self.mission = p["mission"] or arena.mission
        if self.mission not in MISSIONS:
            raise ValueError(f"mission must be one of {MISSIONS}, got {self.mission!r}")
        self.control_period = p["control_period"]
        self._target_speed = p["target_speed"]
        self._lookup_colors = p["ground_color_source"] == "arena"
        self._use_arena(arena)
        self._colors = np.zeros((1, n), dtype=np.uint8)
        self.sampler = StampedSampler(n_streams=2 * n, period_ns=seconds_to_ns(self.control_period),
                                      latency_ns=seconds_to_ns(p["max_latency"]))
        self._last_tick: int | None = None

        qos = QoSProfile(depth=topics.INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE if p["reliable"]
                         else ReliabilityPolicy.BEST_EFFORT)
        if p["pose_array_topic"]:
            self.create_subscription(PoseArray, p["pose_array_topic"], self._add_pose_array, qos, raw=True)
        for i in range(n):  # raw: the few fields needed are read from the CDR bytes (ros_messages)
            if not p["pose_array_topic"]:
                self.create_subscription(PoseStamped, topics.robot_topic(p["pose_topic"], i),
                                         lambda data, s=POSE * n + i: self._add_pose(s, data), qos, raw=True,
                                         event_callbacks=subscription_events(i))
            self.create_subscription(Odometry, topics.robot_topic(p["odom_topic"], i),
                                     lambda data, s=SPEED * n + i: self._add(s, *odometry_speed_of(data)), qos,
                                     raw=True, event_callbacks=subscription_events(i))
        if self._color_lookup is None:
            for i in range(n):
                self.create_subscription(UInt8, topics.robot_topic(p["ground_color_topic"], i),
                                         lambda m, i=i: self._colors.__setitem__((0, i), m.data), qos,
                                         event_callbacks=subscription_events(i))
        self._features_pub = self.create_publisher(Float32MultiArray, topics.FEATURES, 10)
        self._reward_pub = self.create_publisher(Float32, topics.REWARD, 10)
        self._features_msg = Float32MultiArray()
        self._features_msg.layout.dim = [MultiArrayDimension(
            label=",".join(self.features.labels), size=self.features.n_features, stride=self.features.n_features)]
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_timer(min(self.control_period, 0.1), self._on_timer)
        self.get_logger().info(f"{n} robots, mission {self.mission}, every {self.control_period:g} s, "
                               f"colour from {p['ground_color_source']}")

    def _use_arena(self, arena: Arena) -> None:
        """Build the feature, reward and colour-lookup cores for ``arena``."""
        n = self.n_robots
        self.features = SwarmFeatures(n_envs=1, n_robots=n, bounds=arena.bounds)
        self.reward = MissionReward(mission=self.mission, n_envs=1, n_robots=n, target_speed=self._target_speed)
        self._color_lookup = GroundSensor(arena) if self._lookup_colors else None

    def _add_pose(self, stream: int, data: bytes) -> None:
        stamp_ns, x, y = pose_stamped_of(data)[:3]
        self._add(stream, stamp_ns, (x, y))

    def _add_pose_array(self, data: bytes) -> None:
        try:
            stamp_ns, xy, _ = robot_poses_of(data, self.n_robots)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring {exc}", throttle_duration_sec=5.0)
            return
        for i, (x, y) in enumerate(xy.tolist()):
            self._add(POSE * self.n_robots + i, stamp_ns, (x, y))

    def _add(self, stream: int, stamp_ns: int, value) -> None:
        self.sampler.add(stream, stamp_ns, value)
        if self.sampler.complete:
            for tick_ns, values in self.sampler.take():
                self._publish(tick_ns, values)

    def _on_timer(self) -> None:
        for tick_ns, values in self.sampler.take(self.get_clock().now().nanoseconds):
            self._publish(tick_ns, values)

    def _publish(self, tick_ns: int, values: list) -> None:
        n = self.n_robots
        pos = np.array(values[:n], dtype=np.float64)[None]
        speed = np.array(values[n:2 * n], dtype=np.float64)[None]
        colors = self._color_lookup(pos[..., 0], pos[..., 1]) if self._color_lookup is not None else self._colors.copy()
        dt = 0.0 if self._last_tick is None else (tick_ns - self._last_tick) / 1e9
        self._last_tick = tick_ns
        f = self.features.update(positions=pos, speeds=speed, colors=colors, dt=dt)
        r = self.reward.step(features=f, positions=pos, colors=colors)
        self._features_msg.data = array.array("f", f[0].astype(np.float32).tobytes())
        self._features_pub.publish(self._features_msg)
        self._reward_pub.publish(Float32(data=float(r[0])))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        path = self.get_parameter("arena_file").value
        if path != self._arena_file:
            try:
                self._use_arena(_load(path))
            except ArenaError as exc:
                response.success, response.message = False, f"reset refused, arena_file {path!r}: {exc}"
                self.get_logger().error(response.message)
                return response
            self._arena_file = path
        start = float(self.get_parameter("episode_start").value)
        self.sampler.reset(start_ns=seconds_to_ns(start) if start >= 0 else None)
        if start >= 0:
            self.set_parameters([Parameter("episode_start", Parameter.Type.DOUBLE, -1.0)])
        self.features.reset()
        self.reward.reset()
        self._last_tick = None
        response.success, response.message = True, ("features and reward restart with the next complete set of "
                                                     "messages" + (f" from {start:g} s" if start >= 0 else ""))
        return response


def _load(path: str) -> Arena:
    return load_arena(path) if path else Arena(mission="standing_still", name="empty")


def main(args=None) -> int:
    return run_node(FeatureAggregatorNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
