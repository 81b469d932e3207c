"""Demonstration bags: MCAP rosbag2 recording, reading, recovery, inspection and replay into trajectories.

A bag is a rosbag2 directory (``metadata.yaml`` + one ``.mcap`` file, ``ros2``
profile, ``cdr`` messages, ``ros2msg`` schemas) that ``ros2 bag info/play``,
Foxglove, ``rosbags`` and ``mcap`` open. Its first message is the session on
``/swarm/session`` (mission, arena, robots, control period, seed), so a bag is
self-describing.

Modules: :mod:`.writer` (crash-safe writer), :mod:`.reader` (tolerant reader),
:mod:`.recover` (rebuild a bag whose recorder died), :mod:`.info` (summary and
problems), :mod:`.trajectories` (bag -> ``imitation`` trajectories),
:mod:`.recorder_node` (the rclpy recorder), :mod:`.session`, :mod:`.topics`,
:mod:`.metadata`. Only the recorder imports rclpy's node machinery; reading decodes
with ``rclpy.serialization``.
"""
import importlib

_EXPORTS = {
    "BagError": "errors", "BagInfo": "info", "bag_info": "info", "format_info": "info", "Bag": "reader",
    "BagMessage": "reader", "read_bag": "reader", "RecoveryReport": "recover", "recover_bag": "recover",
    "Session": "session", "BagWriter": "writer", "bag_rollout": "trajectories", "bag_rollouts": "trajectories",
    "bag_script": "trajectories", "bag_trajectories": "trajectories", "load_demonstration": "trajectories",
    "recorded_rollout": "trajectories", "rollout_to_trajectories": "trajectories",
}
"""Public names and their modules; imported on first use (trajectories pull in torch via imitation)."""
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
