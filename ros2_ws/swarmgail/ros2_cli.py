"""Send a JSON String from the command line (``teleop``, ``beacon``), or print the ``ros2 topic pub --once``
line that does it, for users with a full ROS install."""
from __future__ import annotations

import json
import os
import sys
import time

from swarm_behaviors.command_client import EXIT_ACCEPTED, send
from swarmgail.ros_env import apply_ros_defaults


def generated_id(prefix: str) -> str:
    """A request id unique enough to match its answer: ``<prefix>-<pid>-<ms>``."""
    return f"{prefix}-{os.getpid()}-{int(time.time() * 1000) % 10**9}"


def ros2_pub_line(topic: str, json_text: str) -> str:
    """``ros2 topic pub --once <topic> std_msgs/msg/String "{data: '<json>'}"``, quoted for a POSIX shell."""
    yaml_value = json_text.replace("'", "''")  # YAML single-quoted scalar
    shell = yaml_value.replace("\\", "\\\\").replace('"', '\\"').replace("$", "\\$").replace("`", "\\`")
    return f"ros2 topic pub --once {topic} std_msgs/msg/String \"{{data: '{shell}'}}\""


def publish_message(topic: str, message: dict, *, kind: str, command_id: str, timeout: float,
                    dry_run: bool = False) -> int:
    """Send a checked ``message`` on ``topic`` and print the behaviours node's answer; the exit status.

    With ``dry_run``, print the JSON and the equivalent ``ros2 topic pub --once`` line instead.
    """
    text = json.dumps(message)
    if dry_run:
        print(text)
        print(ros2_pub_line(topic, text))
        return EXIT_ACCEPTED
    apply_ros_defaults()
    reply = send(topic, text, kind=kind, command_id=command_id, timeout=timeout)
    print(reply.text(), file=sys.stdout if reply.exit_code == EXIT_ACCEPTED else sys.stderr)
    return reply.exit_code
