"""The demo player: a thin rclpy shell that sends a script's events and drives the nodes' services.

It follows the simulated clock (``/clock``), publishes events on ``/swarm/command`` and
``/swarm/beacons``, collects the behaviours node's answers on
``/swarm/command_status``, and calls the simulator's ``~/pause``, ``~/resume`` and
``rate_factor`` parameter, the aggregator's ``episode_start`` parameter, and the
behaviours' and aggregator's ``~/reset`` (std_srvs/Trigger). The timeline logic lives in :mod:`swarmgail.demo_cmd`.
"""
from __future__ import annotations

import json

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from swarm_behaviors.script import ScriptEvent
from swarm_interface import topics as T
from swarm_interface.qos import COMMAND_QOS


class ScriptPlayer(Node):
    """Publishes script events and calls the swarm nodes' services.

    Args:
        sim, behaviors, aggregator: node names of the simulator, behaviours and aggregator.
    """

    def __init__(self, *, sim: str = "swarm_sim", behaviors: str = "swarm_behaviors",
                 aggregator: str = "feature_aggregator", **kwargs):
        super().__init__("swarmgail_demo_player", **kwargs)
        self.clock_ns: int | None = None
        """Latest simulated time (ns) received on /clock."""
        self.statuses: list[dict] = []
        """Every /swarm/command_status answer received, in order."""
        self.cmd_vel_count = 0
        """cmd_vel messages of robot 0 received (the behaviours node is acting)."""
        self.create_subscription(Clock, T.CLOCK, self._on_clock, 100)
        self.create_subscription(String, T.COMMAND_STATUS, self._on_status, COMMAND_QOS)
        self.create_subscription(T.message_class(T.TWIST), T.robot_topic("cmd_vel", 0), self._on_cmd_vel, 10)
        self._event_pubs = {"command": self.create_publisher(String, T.COMMAND, COMMAND_QOS),
                            "beacons": self.create_publisher(String, T.BEACONS, COMMAND_QOS)}
        self.triggers = {
            "pause": self.create_client(Trigger, f"/{sim}/pause"),
            "resume": self.create_client(Trigger, f"/{sim}/resume"),
            "reset_behaviors": self.create_client(Trigger, f"/{behaviors}/reset"),
            "reset_features": self.create_client(Trigger, f"/{aggregator}/reset"),
        }
        self._sim_params = AsyncParameterClient(self, sim)
        self._aggregator_params = AsyncParameterClient(self, aggregator)

    def _on_clock(self, msg: Clock) -> None:
        self.clock_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            status = {"status": "unreadable", "raw": msg.data}
        self.statuses.append(status if isinstance(status, dict) else {"status": "unreadable", "raw": msg.data})

    def _on_cmd_vel(self, msg) -> None:
        self.cmd_vel_count += 1

    def ready(self) -> bool:
        """Clock received, every service up, the behaviours node acting, and listeners on both event topics."""
        return (self.clock_ns is not None and all(c.service_is_ready() for c in self.triggers.values())
                and self._sim_params.services_are_ready() and self._aggregator_params.services_are_ready()
                and self.cmd_vel_count > 0
                and all(p.get_subscription_count() > 0 for p in self._event_pubs.values()))

    def call(self, name: str):
        """Call one of :attr:`triggers`; returns the future of its Trigger response."""
        return self.triggers[name].call_async(Trigger.Request())

    def set_rate_factor(self, value: float):
        """Set the simulator's ``rate_factor`` (simulated s per wall s); returns the future."""
        return self._sim_params.set_parameters([Parameter("rate_factor", Parameter.Type.DOUBLE, float(value))])

    def set_episode_start(self, start_ns: int):
        """Fix the aggregator's next episode to start at ``start_ns`` of stamp time (its ``episode_start``
        parameter, consumed by its next ``~/reset``); returns the future."""
        return self._aggregator_params.set_parameters(
            [Parameter("episode_start", Parameter.Type.DOUBLE, start_ns * 1e-9)])

    def send(self, event: ScriptEvent) -> None:
        """Publish one script event on its topic."""
        self._event_pubs[event.kind].publish(String(data=event.message()))
