"""The browser tool's node: a thin rclpy shell between the interface topics and the web page.

Run (``swarmgail sim`` starts it and prints its URL)::

    python -m swarm_ui.node --ros-args -p robots:=3 -p arena_file:=ros2_ws/config/arenas/foraging.json -p port:=8765

Subscribes every robot's pose (``/vicon/robot_i/robot_i``), ``/clock``,
``/swarm/features``, ``/swarm/reward``, ``/swarm/behavior_state``,
``/swarm/command_status`` and ``/swarm/session``, and writes each message into a
:class:`~swarm_ui.scene.SceneState`; the web server (:mod:`swarm_ui.server`, its own
thread) pushes a frame of it to every page ``scene_rate`` times a second over one
WebSocket, after the :func:`~swarm_ui.page.hello` that tells the page what it draws. A
page's actions go to the action table (:func:`swarm_ui.actions.perform`), for which this
node is the :class:`~swarm_ui.actions.Swarm`: exactly one message on ``/swarm/command``
or ``/swarm/beacons``, a Trigger service or a parameter of the driven nodes
(:class:`~swarm_ui.remote.RemoteNodes`: ``~/pause``, ``~/resume``, ``~/reset``, ``seed``,
``rate_factor``, ``arena_file``), or the project's bag recorder
(:class:`~swarm_ui.recording.PageRecording`). It publishes the scene for rviz2 and
Foxglove as ``visualization_msgs/MarkerArray`` on ``/swarm/markers`` (:mod:`swarm_ui.markers`).

Parameters: ``robots``, ``arena_file`` ("" = the empty arena), ``host`` (default
127.0.0.1), ``port`` (0 = any free port; the URL is logged), ``scene_rate`` (Hz),
``marker_rate`` (Hz, 0 = no markers), ``rate_factor`` (the simulator's at start, shown
on the page), ``bag_dir`` (where page recordings go),
``arena_dir`` (where applied arenas are written; "" = a temporary directory),
``sim_node``, ``behaviors_node``, ``aggregator_node`` (names of the nodes it drives),
``pose_array_topic`` ("" = every robot's pose topic; else one geometry_msgs/PoseArray of all
robots, such as the simulator's ``/swarm/poses``).

Access (:mod:`swarm_ui.access`): the page's WebSocket needs the run's token, which is the
environment variable ``SWARM_UI_TOKEN`` (``swarmgail sim`` sets it and prints the URL with it)
or else one the node makes, logging the whole URL to open; the token is no ROS parameter, which
any process in the domain could read. A request from a foreign ``Host`` or ``Origin`` is refused.
"""
from __future__ import annotations

import json
import math
import os
import queue
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32, Float32MultiArray, String
from visualization_msgs.msg import MarkerArray

from swarm_bags.errors import BagError
from swarm_bags.recorder_node import SESSION_QOS
from swarm_bags.session import Session
from swarm_behaviors.node import STATE_QOS
from swarm_interface import topics
from swarm_interface.qos import COMMAND_QOS, subscription_events
from swarm_interface.ros_messages import pose_stamped_of, quaternion_to_yaw, robot_poses_of, stamp_to_ns
from swarm_interface.spin import run_node
from swarm_robot.arena import Arena, load_arena
from swarm_ui import actions
from swarm_ui.access import TOKEN_ENV, token_from
from swarm_ui.actions import ActionError
from swarm_ui.markers import MARKER_TOPIC, scene_markers
from swarm_ui.page import hello
from swarm_ui.recording import PageRecording
from swarm_ui.remote import RemoteNodes
from swarm_ui.scene import SceneState
from swarm_ui.server import UiServer

NODE_NAME = "swarm_ui"
EMPTY_ARENA = Arena(mission="standing_still", name="empty")
STATUS_LOG = 20
"""Command-status answers repeated to a page that connects."""
PARAMETERS = (
    ("robots", 3), ("arena_file", ""), ("host", "127.0.0.1"), ("port", 8765), ("scene_rate", 15.0),
    ("marker_rate", 2.0), ("rate_factor", 1.0), ("bag_dir", "bags"), ("arena_dir", ""),
    ("sim_node", "swarm_sim"), ("behaviors_node", "swarm_behaviors"), ("aggregator_node", "feature_aggregator"),
    ("pose_array_topic", ""),
)
"""The node's parameters and their defaults (see the module docstring)."""


class SwarmUiNode(Node):
    """Scene state, page actions and the recorder; see the module docstring.

    It is the :class:`~swarm_ui.actions.Swarm` of the action table: ``arena``, ``arena_file``,
    ``arena_dir``, ``bag_dir``, ``paused``, ``rate_factor``, ``remote`` (the driven nodes),
    ``recording`` (the page's bag), :meth:`publish_command`, :meth:`publish_beacons` and
    :meth:`new_episode`.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in PARAMETERS}
        n = p["robots"]
        if not 1 <= n <= 1000:
            raise ValueError(f"robots must be in [1, 1000], got {n}")
        if not (math.isfinite(p["scene_rate"]) and p["scene_rate"] > 0):
            raise ValueError(f"scene_rate must be positive, got {p['scene_rate']}")
        self.n_robots = n
        self._lock = threading.Lock()
        self.scene = SceneState(n_robots=n)
        self.arena = load_arena(p["arena_file"]) if p["arena_file"] else EMPTY_ARENA
        self.arena_file: str = p["arena_file"]
        self.arena_dir = Path(p["arena_dir"] or tempfile.mkdtemp(prefix="swarm_ui-arenas-"))
        self.bag_dir = Path(p["bag_dir"])
        self.remote = RemoteNodes(self, {"sim": p["sim_node"], "behaviors": p["behaviors_node"],
                                         "aggregator": p["aggregator_node"]})
        self.session: Session | None = None
        self.seed: int | None = None
        self.paused = False
        self.rate_factor = float(p["rate_factor"])
        """The simulator's rate factor as last set (the ``rate_factor`` parameter says the initial one)."""
        self.recording = PageRecording(self, session=self._recording_session)
        self._statuses: list[dict[str, Any]] = []
        self._actions: queue.Queue[tuple[int, dict[str, Any]]] = queue.Queue()

        qos = QoSProfile(depth=topics.INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        if p["pose_array_topic"]:
            self.create_subscription(PoseArray, p["pose_array_topic"], self._on_pose_array, qos, raw=True)
        else:
            for i in range(n):  # raw bytes: decoding a PoseStamped in Python costs more than the rest of a frame
                self.create_subscription(PoseStamped, topics.robot_topic(topics.POSE, i),
                                         lambda data, i=i: self._on_pose(i, data), qos, raw=True,
                                         event_callbacks=subscription_events(i))
        self.create_subscription(Clock, topics.CLOCK, self._on_clock,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(Float32MultiArray, topics.FEATURES, self._on_features, 10)
        self.create_subscription(Float32, topics.REWARD, self._on_reward, 10)
        self.create_subscription(String, topics.BEHAVIOR_STATE, self._on_behavior_state, STATE_QOS)
        self.create_subscription(String, topics.COMMAND_STATUS, self._on_status, COMMAND_QOS)
        self.create_subscription(String, topics.SESSION, self._on_session, SESSION_QOS)
        self._command_pub = self.create_publisher(String, topics.COMMAND, COMMAND_QOS)
        self._beacons_pub = self.create_publisher(String, topics.BEACONS, COMMAND_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, MARKER_TOPIC, 10)
        self._wake = self.create_guard_condition(self._drain_actions)
        """Triggered by the web thread for each queued action: no polling while nothing happens."""
        self.create_timer(0.5, self._check_recording)
        if p["marker_rate"] > 0:
            self.create_timer(1.0 / p["marker_rate"], self._publish_markers)

        given = token_from(os.environ)
        self.server = UiServer(host=p["host"], port=p["port"], frame=self._frame, on_action=self._queue_action,
                               on_connect=self._greet, scene_rate=p["scene_rate"], token=given,
                               log=self.get_logger().warning)
        # a token of our own is shown whole (only this log knows it); one given stays where it came from
        where = self.server.page_url if given is None else f"{self.server.url} (with the token of {TOKEN_ENV})"
        self.get_logger().info(f"{n} robots; the page is at {where}")

    # ------------------------------------------------------------ topics -> scene

    def _on_pose(self, i: int, data: bytes) -> None:
        stamp, x, y, _, qx, qy, qz, qw = pose_stamped_of(data)
        with self._lock:
            self.scene.set_pose(i, stamp, x, y, quaternion_to_yaw(qx, qy, qz, qw))

    def _on_pose_array(self, data: bytes) -> None:
        try:
            stamp, xy, yaw = robot_poses_of(data, self.n_robots)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring {exc}", throttle_duration_sec=5.0)
            return
        with self._lock:
            for i, ((x, y), heading) in enumerate(zip(xy.tolist(), yaw.tolist())):
                self.scene.set_pose(i, stamp, x, y, heading)

    def _on_clock(self, msg: Clock) -> None:
        with self._lock:
            self.scene.set_clock(stamp_to_ns(msg.clock.sec, msg.clock.nanosec), time.monotonic())

    def _on_features(self, msg: Float32MultiArray) -> None:
        try:
            with self._lock:
                self.scene.set_features(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring /swarm/features: {exc}", throttle_duration_sec=5.0)

    def _on_reward(self, msg: Float32) -> None:
        with self._lock:
            self.scene.add_reward(msg.data)

    def _on_behavior_state(self, msg: String) -> None:
        try:
            state = json.loads(msg.data)
            with self._lock:
                self.scene.set_behavior_state(state)
        except (ValueError, AttributeError) as exc:
            self.get_logger().warning(f"ignoring /swarm/behavior_state: {exc}", throttle_duration_sec=5.0)

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if not isinstance(status, dict):
            return
        message = {"type": "status", **status}
        with self._lock:
            self._statuses = [*self._statuses[-(STATUS_LOG - 1):], message]
        self.server.broadcast(message)

    def _on_session(self, msg: String) -> None:
        try:
            session = Session.from_json(msg.data)
        except BagError as exc:
            self.get_logger().warning(f"ignoring /swarm/session: {exc}")
            return
        with self._lock:
            self.session = session if self.session is None else self.session
            if self.seed is None:
                self.seed = session.seed
        self.server.broadcast(self._arena_message())

    # ------------------------------------------------------------ server side (web thread)

    def _frame(self) -> dict[str, Any]:
        with self._lock:
            frame = self.scene.frame(time.monotonic())
            frame["paused"] = self.paused
            frame["recording"] = self.recording.status
        return frame

    def _greet(self, client: int) -> list[dict[str, Any]]:
        """What a new page is sent first: the hello, the arena, the latest command statuses."""
        with self._lock:
            statuses = list(self._statuses)
        return [hello(client=client, n_robots=self.n_robots, url=self.server.url), self._arena_message(), *statuses]

    def _arena_message(self) -> dict[str, Any]:
        session = self.session
        return {"type": "arena", "arena": self.arena.to_dict(), "arena_file": self.arena_file,
                "mission": session.mission if session else self.arena.mission, "seed": self.seed,
                "rate_factor": self.rate_factor}

    def _queue_action(self, client: int, message: dict[str, Any]) -> None:
        self._actions.put((client, message))
        self._wake.trigger()

    # ------------------------------------------------------------ actions (ROS thread)

    def _drain_actions(self) -> None:
        while True:
            try:
                client, message = self._actions.get_nowait()
            except queue.Empty:
                break
            self.executor.create_task(self._act, client, message)

    async def _act(self, client: int, message: dict[str, Any]) -> None:
        try:
            answer = await actions.perform(self, message)
        except Exception as exc:  # a bug costs one action, never the node
            self.get_logger().error(f"action {message.get('type')} failed: {type(exc).__name__}: {exc}")
            answer = actions.reply(message, False, f"internal error: {type(exc).__name__}: {exc}")
        self.server.send(client, answer)

    def publish_command(self, text: str) -> None:
        self._command_pub.publish(String(data=text))

    def publish_beacons(self, text: str) -> None:
        self._beacons_pub.publish(String(data=text))

    async def new_episode(self) -> None:
        """After a reset: clear trails and return, take the simulator's new ``seed``, tell every page."""
        with self._lock:
            self.scene.new_episode()
        try:
            seed = (await self.remote.get_parameters("sim", ["seed"]))["seed"]
        except ActionError as exc:
            self.get_logger().warning(f"the simulator's seed after the reset is unknown: {exc}")
        else:
            if isinstance(seed, int):
                self.seed = seed
        self.server.broadcast(self._arena_message())

    def _recording_session(self) -> Session:
        """The session a page recording describes: the orchestrator's, with the arena and seed in use now."""
        arena = self.arena.to_dict()
        if self.session is not None:
            return self.session.merged(arena=arena, seed=self.seed, source="ui", mission=self.session.mission)
        return Session(mission=self.arena.mission, arena=arena, n_robots=self.n_robots, seed=self.seed,
                       clock="sim", source="ui")

    def _check_recording(self) -> None:
        error = self.recording.check()
        if error is not None:
            self.get_logger().error(f"recorder failed: {error}")
            self.server.broadcast({"type": "reply", "action": "record_stop", "ok": False,
                                   "message": f"recording failed: {error}"})

    # ------------------------------------------------------------ markers

    def _publish_markers(self) -> None:
        with self._lock:
            msg = scene_markers(self.scene, self.arena, stamp_ns=self.scene.sim_ns or 0)
        self._marker_pub.publish(msg)

    def destroy_node(self) -> None:
        server = getattr(self, "server", None)  # None: the constructor failed (rclpy still destroys the node)
        if server is not None:
            server.close()
        recording = getattr(self, "recording", None)
        if recording is not None:
            recording.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(SwarmUiNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
