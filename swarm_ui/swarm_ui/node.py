"""The browser tool's node: a thin rclpy shell between the interface topics and the web page.

Run: ``python -m swarm_ui.node --ros-args -p robots:=3 -p arena_file:=ros2_ws/config/arenas/foraging.json -p port:=8765``
(``swarmgail sim`` starts it and prints its URL).

Subscribes every robot's pose (``/vicon/robot_i/robot_i``), ``/clock``,
``/swarm/features``, ``/swarm/reward``, ``/swarm/behavior_state``,
``/swarm/command_status`` and ``/swarm/session``, and writes each message into a
:class:`~swarm_ui.scene.SceneState`; the web server (:mod:`swarm_ui.server`, its own
thread) pushes a frame of it to every page ``scene_rate`` times a second over one
WebSocket. A page's actions (:mod:`swarm_ui.actions`) become exactly one message on
``/swarm/command`` or ``/swarm/beacons``, a service call or parameter change of the
simulator (``~/pause``, ``~/resume``, ``~/reset``, ``seed``, ``rate_factor``,
``arena_file``), or start and stop the project's bag recorder
(:class:`BagRecorder`, a second node in this process's executor). It publishes the
scene for rviz2 and Foxglove as ``visualization_msgs/MarkerArray`` on
``/swarm/markers`` (:mod:`swarm_ui.markers`).

Parameters: ``robots``, ``arena_file`` ("" = the empty arena), ``host`` (default
127.0.0.1), ``port`` (0 = any free port; the URL is logged), ``scene_rate`` (Hz),
``marker_rate`` (Hz, 0 = no markers), ``rate_factor`` (the simulator's at start, shown
on the page), ``bag_dir`` (where page recordings go),
``arena_dir`` (where applied arenas are written; "" = a temporary directory),
``sim_node``, ``behaviors_node``, ``aggregator_node`` (names of the nodes it drives),
``pose_array_topic`` ("" = every robot's pose topic; else one geometry_msgs/PoseArray of all
robots, such as the simulator's ``/swarm/poses``).
"""
from __future__ import annotations

import json
import math
import queue
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from geometry_msgs.msg import PoseArray, PoseStamped
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32, Float32MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from feature_aggregator.features import FEATURE_LABELS
from swarm_behaviors.commands import BEHAVIORS
from swarm_behaviors.node import STATE_QOS
from swarm_sim_node import topics
from swarm_sim_node.arena import Arena, load_arena
from swarm_sim_node.qos import COMMAND_QOS, subscription_events
from swarm_sim_node.ros_messages import pose_stamped_of, quaternion_to_yaw, robot_poses_of, stamp_to_ns
from swarm_sim_node.spin import run_node
from swarm_bags.errors import BagError
from swarm_bags.recorder_node import DRAIN_PERIOD, SESSION_QOS, BagRecorder
from swarm_bags.session import Session
from swarm_bags.topics import SESSION

from swarm_ui import actions
from swarm_ui.actions import ActionError
from swarm_ui.markers import BEHAVIOR_COLORS, MARKER_TOPIC, PATCH_COLORS, scene_markers
from swarm_ui.scene import SceneState
from swarm_ui.server import UiServer

NODE_NAME = "swarm_ui"
EMPTY_ARENA = Arena(mission="standing_still", name="empty")
SERVICE_TIMEOUT = 10.0
"""Wall seconds to wait for a service of the simulator nodes."""
RECORD_GRACE = 0.3
"""Wall seconds the recorder keeps taking messages in flight after a stop request."""
STATUS_LOG = 20
"""Command-status answers repeated to a page that connects."""


class SwarmUiNode(Node):
    """Scene state, page actions and the recorder; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = {name: self.declare_parameter(name, default).value for name, default in (
            ("robots", 3), ("arena_file", ""), ("host", "127.0.0.1"), ("port", 8765), ("scene_rate", 15.0),
            ("marker_rate", 2.0), ("rate_factor", 1.0), ("bag_dir", "bags"), ("arena_dir", ""), ("sim_node", "swarm_sim"),
            ("behaviors_node", "swarm_behaviors"), ("aggregator_node", "feature_aggregator"),
            ("pose_array_topic", ""))}
        n = p["robots"]
        if not 1 <= n <= 1000:
            raise ValueError(f"robots must be in [1, 1000], got {n}")
        if not (math.isfinite(p["scene_rate"]) and p["scene_rate"] > 0):
            raise ValueError(f"scene_rate must be positive, got {p['scene_rate']}")
        self.n_robots = n
        self._lock = threading.Lock()
        self.scene = SceneState(n_robots=n)
        self.arena = load_arena(p["arena_file"]) if p["arena_file"] else EMPTY_ARENA
        self._arena_file = p["arena_file"]
        self._arena_dir = Path(p["arena_dir"] or tempfile.mkdtemp(prefix="swarm_ui-arenas-"))
        self._bag_dir = Path(p["bag_dir"])
        self._nodes = {"sim": p["sim_node"], "behaviors": p["behaviors_node"], "aggregator": p["aggregator_node"]}
        self.session: Session | None = None
        self.seed: int | None = None
        self.paused = False
        self.rate_factor = float(p["rate_factor"])
        """The simulator's rate factor as last set (the ``rate_factor`` parameter says the initial one)."""
        self.recorder: BagRecorder | None = None
        self._recording: dict[str, Any] | None = None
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
        self.create_subscription(String, SESSION, self._on_session, SESSION_QOS)
        self._command_pub = self.create_publisher(String, topics.COMMAND, COMMAND_QOS)
        self._beacons_pub = self.create_publisher(String, topics.BEACONS, COMMAND_QOS)
        self._marker_pub = self.create_publisher(MarkerArray, MARKER_TOPIC, 10)
        self._wake = self.create_guard_condition(self._drain_actions)
        """Triggered by the web thread for each queued action: no polling while nothing happens."""
        self.create_timer(0.5, self._check_recorder)
        if p["marker_rate"] > 0:
            self.create_timer(1.0 / p["marker_rate"], self._publish_markers)

        self.server = UiServer(host=p["host"], port=p["port"], frame=self._frame, on_action=self._queue_action,
                               on_connect=self._hello, scene_rate=p["scene_rate"])
        self.get_logger().info(f"{n} robots; the page is at {self.server.url}")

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
            frame["recording"] = self._recording
        return frame

    def _hello(self, client: int) -> list[dict[str, Any]]:
        with self._lock:
            statuses = list(self._statuses)
        hello = {"type": "hello", "client": client, "robots": self.n_robots, "behaviors": list(BEHAVIORS),
                 "feature_labels": list(FEATURE_LABELS), "colors": BEHAVIOR_COLORS, "patch_colors": PATCH_COLORS,
                 "url": self.server.url}
        return [hello, self._arena_message(), *statuses]

    def _arena_message(self) -> dict[str, Any]:
        session = self.session
        return {"type": "arena", "arena": self.arena.to_dict(), "arena_file": self._arena_file,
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

    def _reply(self, client: int, message: dict[str, Any], ok: bool, text: str, **extra: Any) -> None:
        self.server.send(client, {"type": "reply", "req": message.get("req"), "action": message.get("type"),
                                  "ok": ok, "message": text, **extra})

    async def _act(self, client: int, message: dict[str, Any]) -> None:
        kind = message.get("type")
        try:
            if kind not in actions.ACTIONS:
                raise ActionError("type", f"unknown action {kind!r} (one of {', '.join(actions.ACTIONS)})")
            result = await getattr(self, f"_do_{kind}")(message)
            text, extra = result if isinstance(result, tuple) else (result, {})
            self._reply(client, message, True, text, **extra)
        except ActionError as exc:
            self._reply(client, message, False, str(exc), field=exc.field)
        except Exception as exc:  # a bug costs one action, never the node
            self.get_logger().error(f"action {kind} failed: {type(exc).__name__}: {exc}")
            self._reply(client, message, False, f"internal error: {type(exc).__name__}: {exc}")

    async def _do_command(self, message: dict[str, Any]):
        command = message.get("command")
        if not isinstance(command, dict):
            raise ActionError("command", "must be a /swarm/command object")
        text = json.dumps(command)
        self._command_pub.publish(String(data=text))
        return f"sent {text}", {"sent": text}

    async def _do_beacons(self, message: dict[str, Any]):
        beacons = message.get("beacons")
        if not isinstance(beacons, list):
            raise ActionError("beacons", "must be a list of beacon objects")
        text = json.dumps({"beacons": beacons})
        self._beacons_pub.publish(String(data=text))
        return f"sent {text}", {"sent": text}

    async def _do_pause(self, message: dict[str, Any]) -> str:
        text = await self._trigger("sim", "pause")
        self.paused = True
        return text

    async def _do_resume(self, message: dict[str, Any]) -> str:
        text = await self._trigger("sim", "resume")
        self.paused = False
        return text

    async def _do_rate(self, message: dict[str, Any]) -> str:
        value = actions.rate_factor(message.get("rate_factor"))
        await self._set_parameters("sim", {"rate_factor": value})
        self.rate_factor = value
        return f"rate factor {value:g}" + (" (as fast as possible)" if value == 0 else "")

    async def _do_reset(self, message: dict[str, Any]) -> str:
        seed = actions.seed(message.get("seed"))
        if seed is not None:
            await self._set_parameters("sim", {"seed": seed})
        return await self._reset_all()

    async def _reset_all(self) -> str:
        """Reset the simulator, then the behaviours and the aggregator: a new episode."""
        text = await self._trigger("sim", "reset")
        for node in ("behaviors", "aggregator"):
            await self._trigger(node, "reset")
        with self._lock:
            self.scene.new_episode()
        seed = text.split("seed ", 1)[1].split(" ", 1)[0] if "seed " in text else None
        if seed is not None and seed.isdigit():
            self.seed = int(seed)
        self.server.broadcast(self._arena_message())
        return text

    async def _do_arena_check(self, message: dict[str, Any]):
        arena = actions.check_arena(message.get("arena"), self.n_robots)
        return f"arena {arena.name or '(unnamed)'} is valid", {"arena": arena.to_dict()}

    async def _do_arena_apply(self, message: dict[str, Any]):
        arena = actions.check_arena(message.get("arena"), self.n_robots)
        path = str(actions.write_arena(arena, self._arena_dir))
        old = self._arena_file
        await self._set_parameters("sim", {"arena_file": path})
        try:
            text = await self._trigger("sim", "reset")
        except ActionError:
            await self._set_parameters("sim", {"arena_file": old})
            raise
        for node in ("behaviors", "aggregator"):
            await self._set_parameters(node, {"arena_file": path})
            await self._trigger(node, "reset")
        self.arena, self._arena_file = arena, path
        with self._lock:
            self.scene.new_episode()
        self.server.broadcast(self._arena_message())
        return f"applied: {text}", {"arena_file": path}

    async def _do_record_start(self, message: dict[str, Any]):
        if self.recorder is not None:
            raise ActionError("name", f"already recording into {self.recorder.out}")
        out = actions.bag_path(self._bag_dir, message.get("name"))
        self.recorder = BagRecorder(out=out, session=self._recording_session(), context=self.context,
                                    node_name="swarm_ui_recorder")
        self.executor.add_node(self.recorder)
        self._drain_timer = self.create_timer(DRAIN_PERIOD, lambda: self.recorder and self.recorder.drain())
        self._recording = {"name": message["name"], "path": str(out), "state": "starting"}
        return f"recording into {out}", {"path": str(out)}

    def _recording_session(self) -> Session:
        """The session a page recording describes: the orchestrator's, with the arena and seed in use now."""
        arena = self.arena.to_dict()
        if self.session is not None:
            return self.session.merged(arena=arena, seed=self.seed, source="ui", mission=self.session.mission)
        return Session(mission=self.arena.mission, arena=arena, n_robots=self.n_robots, seed=self.seed,
                       clock="sim", source="ui")

    async def _do_record_stop(self, message: dict[str, Any]):
        recorder = self.recorder
        if recorder is None:
            raise ActionError("recording", "nothing is being recorded")
        end = time.monotonic() + RECORD_GRACE
        while recorder.started and time.monotonic() < end:
            await _sleep(self, 0.05)
        info = self._close_recorder()
        if info is None:
            raise ActionError("recording", "stopped before the recording started (no clock yet): nothing written")
        count = info["message_count"]
        return f"wrote {recorder.out}: {count} messages", {"path": str(recorder.out), "messages": count}

    def _check_recorder(self) -> None:
        recorder = self.recorder
        if recorder is None:
            return
        if recorder.finished and recorder.error:
            self.get_logger().error(f"recorder failed: {recorder.error}")
            self._close_recorder()
            self.server.broadcast({"type": "reply", "action": "record_stop", "ok": False,
                                   "message": f"recording failed: {recorder.error}"})
        elif recorder.started and self._recording is not None and self._recording["state"] != "recording":
            self._recording = {**self._recording, "state": "recording"}

    def _close_recorder(self) -> dict[str, Any] | None:
        recorder, self.recorder = self.recorder, None
        self._recording = None
        if recorder is None:
            return None
        self.destroy_timer(self._drain_timer)
        try:
            recorder.drain()
            return recorder.close()
        finally:
            self.executor.remove_node(recorder)
            recorder.destroy_node()

    # ------------------------------------------------------------ services and parameters

    async def _trigger(self, node: str, service: str) -> str:
        """Call ``/<node>/<service>`` (Trigger); its message, or ActionError with it."""
        name = f"/{self._nodes[node]}/{service}"
        response = await self._call(name, Trigger, Trigger.Request())
        if not response.success:
            raise ActionError(service, response.message)
        return response.message

    async def _set_parameters(self, node: str, values: dict[str, Any]) -> None:
        name = f"/{self._nodes[node]}/set_parameters"
        request = SetParameters.Request(parameters=[
            ParameterMsg(name=k, value=Parameter(k, value=v).get_parameter_value()) for k, v in values.items()])
        response = await self._call(name, SetParameters, request)
        for key, result in zip(values, response.results):
            if not result.successful:
                raise ActionError(key, result.reason or f"{self._nodes[node]} refused {key}")

    async def _call(self, name: str, srv_type, request):
        client = self.create_client(srv_type, name)
        try:
            deadline = time.monotonic() + SERVICE_TIMEOUT
            while not client.service_is_ready():
                if time.monotonic() > deadline:
                    raise ActionError(name, f"service not available within {SERVICE_TIMEOUT:g} s")
                await _sleep(self, 0.05)
            future = client.call_async(request)
            while not future.done():
                if time.monotonic() > deadline:
                    raise ActionError(name, f"no answer within {SERVICE_TIMEOUT:g} s")
                await _sleep(self, 0.02)
            return future.result()
        finally:
            self.destroy_client(client)

    # ------------------------------------------------------------ markers

    def _publish_markers(self) -> None:
        with self._lock:
            msg = scene_markers(self.scene, self.arena, stamp_ns=self.scene.sim_ns or 0)
        self._marker_pub.publish(msg)

    def destroy_node(self) -> None:
        server = getattr(self, "server", None)  # None: the constructor failed (rclpy still destroys the node)
        if server is not None:
            server.close()
        if getattr(self, "recorder", None) is not None:
            self._close_recorder()
        super().destroy_node()


async def _sleep(node: Node, seconds: float) -> None:
    """Yield to the executor for about ``seconds`` (wall) inside a task."""
    from rclpy.task import Future

    future = Future()
    timer = node.create_timer(seconds, lambda: future.done() or future.set_result(None))
    try:
        await future
    finally:
        node.destroy_timer(timer)


def main(args=None) -> int:
    return run_node(SwarmUiNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    sys.exit(main())
