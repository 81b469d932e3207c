"""The ``ros2 topic pub --once`` line that publishes a JSON String, for users with a full ROS install."""
from __future__ import annotations


def ros2_pub_line(topic: str, json_text: str) -> str:
    """``ros2 topic pub --once <topic> std_msgs/msg/String "{data: '<json>'}"``, quoted for a POSIX shell."""
    yaml_value = json_text.replace("'", "''")  # YAML single-quoted scalar
    shell = yaml_value.replace("\\", "\\\\").replace('"', '\\"').replace("$", "\\$").replace("`", "\\`")
    return f"ros2 topic pub --once {topic} std_msgs/msg/String \"{{data: '{shell}'}}\""
