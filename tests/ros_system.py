"""Helpers of the ROS integration tests: the project's nodes as real processes, and a probe node.

:func:`running_nodes` starts nodes exactly as ``swarmgail sim`` does (one process
each, parameters in one ``--params-file``) with :class:`swarmgail.orchestrator.Supervisor`
and stops them at the end, checking that each stopped cleanly. :class:`Probe` is an
rclpy node in the test process, spun in a background thread, that records messages,
publishes, calls services and sets parameters of the nodes under test.
"""
from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from swarm_interface.spin import BackgroundNode
from swarm_interface.workspace import ARENA_DIR
from swarmgail.node_params import write_params_file
from swarmgail.orchestrator import NodeSpec, Supervisor
from swarmgail.ros_env import apply_ros_defaults

SIM = NodeSpec("swarm_sim", "swarm_sim_node.node")
BEHAVIORS = NodeSpec("swarm_behaviors", "swarm_behaviors.node")
AGGREGATOR = NodeSpec("feature_aggregator", "feature_aggregator.node")


def arena_path(name: str) -> str:
    return str(ARENA_DIR / f"{name}.json")


@contextlib.contextmanager
def running_nodes(specs: list[NodeSpec], params: dict[str, dict[str, Any]], log_dir: Path) -> Iterator[Supervisor]:
    """Start ``specs`` with ``params`` ({node: {name: value}}); on exit stop them and require clean exits."""
    log_dir.mkdir(parents=True, exist_ok=True)
    params_file = write_params_file(params, log_dir / "params.yaml")
    supervisor = Supervisor(specs, params_file=params_file, log_dir=log_dir, env=apply_ros_defaults(dict(os.environ)))
    supervisor.start()
    try:
        yield supervisor
        dead = supervisor.exited()
        assert dead is None, f"{dead.name} exited early: {dead.log_tail()}"
    finally:
        codes = supervisor.stop()
    tails = {p.name: p.log_path.read_text(errors="replace")[-3000:] for p in supervisor.processes if codes[p.name] != 0}
    assert not tails, f"nodes did not stop cleanly: {codes}; their logs end: {tails}"


class Probe(BackgroundNode):
    """A test-side node: message recording, publishing, service calls, parameter changes."""

    def __init__(self, name: str = "test_probe"):
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {}
        super().__init__(name)

    # ---------------------------------------------------------------- topics

    def record(self, topic: str, msg_type, *, qos: QoSProfile | int = 100,
               convert: Callable[[Any], Any] | None = None) -> None:
        """Append every message on ``topic`` (or ``convert(msg)``) to ``self.messages[topic]``."""
        with self.lock:
            self.messages.setdefault(topic, [])

        def on_message(msg):
            item = convert(msg) if convert else msg
            with self.lock:
                self.messages[topic].append(item)
        self.node.create_subscription(msg_type, topic, on_message, qos)

    def received(self, topic: str) -> list:
        """A copy of the messages recorded on ``topic`` so far."""
        with self.lock:
            return list(self.messages[topic])

    def clear(self, topic: str) -> None:
        with self.lock:
            self.messages[topic].clear()

    def publisher(self, topic: str, msg_type, *, qos: QoSProfile | int = 10, wait: float = 15.0):
        """A publisher on ``topic``, returned once a subscriber is matched."""
        pub = self.node.create_publisher(msg_type, topic, qos)
        wait_until(lambda: pub.get_subscription_count() > 0, wait, f"a subscriber of {topic}")
        return pub

    # ---------------------------------------------------------------- services and parameters

    def call(self, service: str, srv_type, request=None, *, timeout: float = 15.0):
        """Call ``service`` and return the response (AssertionError on timeout)."""
        client = self.node.create_client(srv_type, service)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"service {service} not available"
            future = client.call_async(request if request is not None else srv_type.Request())
            wait_until(future.done, timeout, f"a response from {service}")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node: str, values: dict[str, Any]) -> list:
        """Set parameters of ``node``; returns the SetParametersResult list."""
        request = SetParameters.Request(parameters=[
            ParameterMsg(name=k, value=Parameter(k, value=v).get_parameter_value()) for k, v in values.items()])
        return self.call(f"/{node}/set_parameters", SetParameters, request).results


def wait_until(condition: Callable[[], bool], timeout: float, what: str, *, poll: float = 0.02) -> None:
    """Poll ``condition`` until it holds; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out after {timeout:g} s waiting for {what}"
        time.sleep(poll)
