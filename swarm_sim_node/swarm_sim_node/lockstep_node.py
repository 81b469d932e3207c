"""The lock-step simulator node: a batch of E arenas stepped only when a trainer asks.

Run: ``python -m swarm_sim_node.lockstep_node --ros-args -p envs:=64 -p robots:=3
-p arena_file:=ros2_ws/config/arenas/aggregation.json`` (several on one or more hosts:
give each its own node name, ``-r __node:=lockstep_1``, or namespace).

Unlike the real-time simulator node it publishes no robot topics and has no clock:
each request is one whole batched step of :class:`~swarm_sim_node.lockstep.LockstepSim`
(wire format in :mod:`swarm_sim_node.lockstep`), so a trainer runs E x N robots in
lock-step with one message each way per control step. Topics (private to the node,
e.g. ``/lockstep/request``):

* ``~/request`` (std_msgs/Float64MultiArray, subscribed): ``[seq, op, seed, cmd...]``
* ``~/reply`` (std_msgs/Float64MultiArray): ``[seq, status, E, N, obs..., pos..., speed...]``
* ``~/info`` (std_msgs/String, JSON, transient local): ``{"envs", "robots", "mission",
  "arena", "physics_dt", "control_period"}`` so a trainer can check it drives what it expects.

A malformed request is answered with an error reply (status 1) and logged with the
reason; the simulation state is unchanged and the node keeps serving.

Parameters: ``envs`` (E), ``robots`` (N), ``arena_file`` ("" = the empty 4 m x 4 m
arena), ``physics_dt`` (s), ``control_period`` (s), ``protection`` (model the real
robots' hardware protection layer, :mod:`swarm_robot.protection`).
"""
from __future__ import annotations

import array
import json

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, String

from swarm_interface.spin import run_node
from swarm_robot.arena import Arena, load_arena
from swarm_sim_node.lockstep import LockstepError, LockstepSim

NODE_NAME = "lockstep"
STREAM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
INFO_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def to_float64_array(values: np.ndarray) -> array.array:
    """A float64 ``array.array`` for a message's ``data`` (assigning numpy arrays is ~100x slower)."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


class LockstepNode(Node):
    """Serves lock-step requests on ``~/request`` with replies on ``~/reply``."""

    def __init__(self):
        super().__init__(NODE_NAME)
        envs = self.declare_parameter("envs", 64).value
        robots = self.declare_parameter("robots", 3).value
        arena_file = self.declare_parameter("arena_file", "").value
        physics_dt = self.declare_parameter("physics_dt", 0.1).value
        control_period = self.declare_parameter("control_period", 1.0).value
        protection = bool(self.declare_parameter("protection", False).value)
        if envs < 1 or robots < 1:
            raise ValueError(f"envs and robots must be >= 1, got {envs} and {robots}")
        arena = load_arena(arena_file) if arena_file else Arena(mission="standing_still", name="empty")
        self.core = LockstepSim(arena, n_envs=envs, n_robots=robots, physics_dt=physics_dt,
                                control_period=control_period, protection=protection)
        self._reply = self.create_publisher(Float64MultiArray, "~/reply", STREAM_QOS)
        info = self.create_publisher(String, "~/info", INFO_QOS)
        self.create_subscription(Float64MultiArray, "~/request", self._on_request, STREAM_QOS)
        info.publish(String(data=json.dumps({"envs": envs, "robots": robots, "mission": arena.mission,
                                             "arena": arena.name or arena_file, "physics_dt": physics_dt,
                                             "control_period": control_period, "protection": protection})))
        self._info = info
        self.get_logger().info(f"lock-step simulator: {envs} envs x {robots} robots of {arena.mission!r}, "
                               f"requests on {self.resolve_topic_name('~/request')}")

    def _on_request(self, msg: Float64MultiArray) -> None:
        request = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
        try:
            reply = self.core.handle(request)
        except LockstepError as exc:
            self.get_logger().error(f"rejected request: {exc}")
            reply = self.core.error_reply(request)
        self._reply.publish(Float64MultiArray(data=to_float64_array(reply)))


def main(args=None) -> int:
    return run_node(LockstepNode, name=NODE_NAME, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
