"""The trainer's ROS 2 node (``gail_trainer``) as a client of lock-step simulator nodes: ``--sim ros``.

:class:`GailTrainerNode` is a :class:`~gail_trainer.sim_backend.SimBackend`: each
entry of ``sim_nodes`` is the private topic prefix of one running
``swarm_sim_node.lockstep_node`` (e.g. ``lockstep`` for ``/lockstep/request``, or
``host_b/lockstep``), one shard of the trainer's envs. Each control step publishes
one ``Float64MultiArray`` request to every node first, then waits for all their
replies, so the nodes step their batches in parallel (on as many cores or hosts).
Node k is reset from ``shard_seed(seed, k)``, as the in-process backend resets its
shard k: the same seed gives the same trajectories on both backends.

:func:`ros_backend` opens one for a training run; the console script is
:mod:`gail_trainer.ros_node`.
"""
from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Iterator, Sequence

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, String

from swarm_sim_node.lockstep import OP_RESET, OP_STEP, LockstepError, SimState, decode_reply, encode_request
from swarm_sim_node.lockstep_node import INFO_QOS, STREAM_QOS, to_float64_array

from .sim_backend import shard_seed

NODE_NAME = "gail_trainer"


class GailTrainerNode(Node):
    """A lock-step client of the simulator nodes ``sim_nodes`` (a SimBackend of their envs, concatenated).

    Args:
        sim_nodes: private topic prefixes of the lock-step nodes, one shard each.
        n_robots: robots per env every node must simulate.
        control_period: control period (s) every node must use.
        physics_dt: physics step (s) every node must use.
        mission: the mission every node's arena must be for (None: not checked).
        protection: whether every node must model the hardware protection layer.
        timeout: seconds to wait for discovery and for each reply.
    """

    def __init__(self, *, sim_nodes: Sequence[str], n_robots: int, control_period: float, physics_dt: float = 0.1,
                 mission: str | None = None, protection: bool = False, timeout: float = 20.0):
        super().__init__(NODE_NAME)
        if not sim_nodes:
            raise ValueError("sim_nodes: name at least one lock-step node")
        self.prefixes = tuple("/" + p.strip("/") for p in sim_nodes)
        self.timeout = float(timeout)
        self.n_robots = int(n_robots)
        self.control_period = float(control_period)
        self.physics_dt = float(physics_dt)
        self.protection = bool(protection)
        self._closed = False
        self._info: dict[str, dict] = {}
        self._replies: dict[str, np.ndarray] = {}
        self._requests = {}
        for p in self.prefixes:
            self._requests[p] = self.create_publisher(Float64MultiArray, f"{p}/request", STREAM_QOS)
            self.create_subscription(Float64MultiArray, f"{p}/reply", lambda m, p=p: self._on_reply(p, m), STREAM_QOS)
            self.create_subscription(String, f"{p}/info", lambda m, p=p: self._on_info(p, m), INFO_QOS)
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self)
        self._seq = 0
        self._connect(mission)

    # ------------------------------------------------------------- discovery

    def _on_info(self, prefix: str, msg: String) -> None:
        try:
            self._info[prefix] = json.loads(msg.data)
        except json.JSONDecodeError:
            self.get_logger().error(f"{prefix}/info is not JSON: {msg.data[:80]!r}")

    def _on_reply(self, prefix: str, msg: Float64MultiArray) -> None:
        self._replies[prefix] = np.frombuffer(msg.data, dtype=np.float64).copy()

    def _connect(self, mission: str | None) -> None:
        """Wait until every node's info arrived and both directions are matched; check each node's setup."""
        deadline = time.monotonic() + self.timeout
        while True:
            missing = [p for p in self.prefixes if p not in self._info
                       or self._requests[p].get_subscription_count() < 1
                       or self.count_publishers(f"{p}/reply") < 1]
            if not missing:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"sim_nodes: no lock-step node answers at {', '.join(missing)} after "
                                   f"{self.timeout:.0f} s (start them with python -m swarm_sim_node.lockstep_node)")
            self._executor.spin_once(timeout_sec=0.05)
        problems = []
        for p in self.prefixes:
            info = self._info[p]
            if info.get("robots") != self.n_robots:
                problems.append(f"{p} simulates {info.get('robots')} robots per env, not {self.n_robots}")
            if abs(float(info.get("control_period", -1)) - self.control_period) > 1e-9:
                problems.append(f"{p} steps {info.get('control_period')} s, not {self.control_period} s")
            if abs(float(info.get("physics_dt", -1)) - self.physics_dt) > 1e-9:
                problems.append(f"{p} integrates {info.get('physics_dt')} s steps, not {self.physics_dt} s")
            if bool(info.get("protection", False)) != self.protection:
                problems.append(f"{p} runs {'with' if info.get('protection') else 'without'} the protection layer, "
                                f"the configuration {'with' if self.protection else 'without'}")
            if mission is not None and info.get("mission") != mission:
                problems.append(f"{p} simulates an arena for {info.get('mission')!r}, not {mission!r}")
        if problems:
            raise ValueError("sim_nodes: " + "; ".join(problems))
        self.shards = tuple(int(self._info[p]["envs"]) for p in self.prefixes)
        self.n_envs = sum(self.shards)
        self._cuts = np.cumsum(self.shards)[:-1]
        self.get_logger().info(f"driving {len(self.prefixes)} lock-step node(s), {self.n_envs} envs in total")

    # ------------------------------------------------------------ SimBackend

    def reset(self, seed: int) -> SimState:
        self._seq += 1
        return self._exchange([encode_request(self._seq, OP_RESET, seed=shard_seed(seed, k))
                               for k in range(len(self.prefixes))])

    def step(self, cmd: np.ndarray) -> SimState:
        cmd = np.asarray(cmd, dtype=np.float64)
        if cmd.shape != (self.n_envs, self.n_robots, 2):
            raise ValueError(f"cmd must be shaped ({self.n_envs}, {self.n_robots}, 2), got {cmd.shape}")
        self._seq += 1
        return self._exchange([encode_request(self._seq, OP_STEP, cmd=c) for c in np.split(cmd, self._cuts)])

    def _exchange(self, requests: list[np.ndarray]) -> SimState:
        seq = self._seq
        self._replies.clear()
        for p, req in zip(self.prefixes, requests):
            self._requests[p].publish(Float64MultiArray(data=to_float64_array(req)))
        deadline = time.monotonic() + self.timeout
        states: dict[str, SimState] = {}
        while len(states) < len(self.prefixes):
            for p, data in list(self._replies.items()):
                if p in states:
                    continue
                try:
                    got, state = decode_reply(data)
                except LockstepError as exc:
                    raise LockstepError(f"{p}: {exc}") from exc
                if got == seq:
                    states[p] = state
            if len(states) == len(self.prefixes):
                break
            if time.monotonic() > deadline:
                late = [p for p in self.prefixes if p not in states]
                raise TimeoutError(f"sim_nodes: no reply to step {seq} from {', '.join(late)} within "
                                   f"{self.timeout:.0f} s")
            self._executor.spin_once(timeout_sec=self.timeout)
        return SimState.concat([states[p] for p in self.prefixes])

    def close(self) -> None:
        """Leave the graph (idempotent)."""
        if not self._closed:
            self._closed = True
            self._executor.remove_node(self)
            self._executor.shutdown()
            self.destroy_node()


@contextlib.contextmanager
def ros_backend(cfg) -> Iterator[GailTrainerNode]:
    """The ``gail_trainer`` node driving ``cfg.sim_nodes`` of a :class:`~gail_trainer.config.TrainConfig`
    (initialises rclpy if needed)."""
    owns = not rclpy.ok()
    if owns:
        rclpy.init()
    try:
        node = GailTrainerNode(sim_nodes=cfg.sim_nodes, n_robots=cfg.robots, control_period=cfg.control_period,
                               physics_dt=cfg.physics_dt, mission=cfg.mission, protection=cfg.protection,
                               timeout=cfg.ros_timeout)
        try:
            yield node
        finally:
            node.close()
    finally:
        if owns and rclpy.ok():
            rclpy.shutdown()
