"""Send one command or beacon set to the behaviours node and wait for its answer.

Used by ``swarmgail teleop`` and ``swarmgail beacon`` (and any client of the interface): publish a std_msgs/String on
``/swarm/command`` or ``/swarm/beacons`` once a subscriber is matched, then wait for
the matching reply on ``/swarm/command_status`` (by ``id``, which the message must carry:
the client also reads the node's last answers, :data:`swarm_interface.qos.STATUS_QOS`, in
case the node answered before its writer had matched the client's reader).

Exit statuses of the clients (:attr:`Reply.exit_code`): :data:`EXIT_ACCEPTED` 0,
:data:`EXIT_REJECTED` 1, :data:`EXIT_NO_ANSWER` 3 (nobody answered); 2 stays argparse's
"bad arguments".
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass

EXIT_ACCEPTED, EXIT_REJECTED, EXIT_NO_ANSWER = 0, 1, 3


@dataclass(frozen=True)
class Reply:
    """The outcome of one request: the status object, or None with ``problem`` when nobody answered."""

    status: dict | None
    problem: str = ""

    @property
    def exit_code(self) -> int:
        if self.status is None:
            return EXIT_NO_ANSWER
        return EXIT_ACCEPTED if self.status.get("status") == "accepted" else EXIT_REJECTED

    def text(self) -> str:
        if self.status is None:
            return f"no answer: {self.problem}"
        if self.status.get("status") == "accepted":
            return f"accepted ({self.status.get('kind')}{', id ' + self.status['id'] if self.status.get('id') else ''})"
        return f"rejected: {self.status.get('reason', '(no reason given)')}"


def send(topic: str, data: str, *, kind: str, command_id: str, timeout: float = 10.0) -> Reply:
    """Publish ``data`` (whose ``id`` is ``command_id``) on ``topic`` and return the behaviours node's reply
    (waits up to ``timeout`` s per phase)."""
    if not command_id:
        raise ValueError("command_id: a command sent by the client needs an id to match its answer by")
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from swarm_interface import topics
    from swarm_interface.qos import COMMAND_QOS, STATUS_QOS

    replies: list[dict] = []

    def on_status(msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            return
        if isinstance(status, dict) and status.get("kind") == kind and status.get("id") == command_id:
            replies.append(status)

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Node("swarmgail_teleop")
        pub = node.create_publisher(String, topic, COMMAND_QOS)
        sub = node.create_subscription(String, topics.COMMAND_STATUS, on_status, STATUS_QOS)

        def wait_for(condition, seconds: float) -> bool:
            deadline = time.monotonic() + seconds
            while not condition():
                if time.monotonic() >= deadline:
                    return False
                rclpy.spin_once(node, timeout_sec=0.05)
            return True

        if not wait_for(lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0, timeout):
            return Reply(None, f"no behaviours node subscribed to {topic} and publishing {topics.COMMAND_STATUS} "
                               f"within {timeout:g} s (is `swarmgail sim` running in this ROS_DOMAIN_ID?)")
        pub.publish(String(data=data))
        if not wait_for(lambda: bool(replies), timeout):
            return Reply(None, f"no reply on {topics.COMMAND_STATUS} within {timeout:g} s")
        return Reply(replies[0])
    finally:
        rclpy.try_shutdown()
