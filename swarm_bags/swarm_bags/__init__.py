"""Demonstration bags: MCAP rosbag2 recording, reading, recovery, inspection and replay into trajectories.

A bag is a rosbag2 directory (``metadata.yaml`` + one ``.mcap`` file, ``ros2``
profile, ``cdr`` messages, ``ros2msg`` schemas) that ``ros2 bag info/play``,
Foxglove, ``rosbags`` and ``mcap`` open. Its first message is the session on
``/swarm/session`` (mission, arena, robots, control period, seed), so a bag is
self-describing.

Modules: :mod:`.writer` (crash-safe writer), :mod:`.reader` (tolerant reader),
:mod:`.recover` (rebuild a bag whose recorder died), :mod:`.info` (summary and
problems), :mod:`.rollout` (the episode type, and a script re-executed in-process),
:mod:`.trajectories` (bag -> rollouts and ``imitation`` trajectories),
:mod:`.rollout_bag` (a rollout written as a bag), :mod:`.session`, :mod:`.metadata`,
:mod:`.stamps` (a bag's stamped topics judged); the recorder's pure parts :mod:`.discovery`
(how a topic is subscribed) and :mod:`.timebase` (its clock and simulated-time stamps);
the nodes :mod:`.recorder_node` (the rclpy recorder) and
:mod:`.script_player_node` with :mod:`.demo_recording` (a scripted demonstration played
through running nodes and recorded). Only the nodes import rclpy's node machinery;
reading decodes with ``rclpy.serialization``.

The package depends on the interface, robot, simulator, behaviours and feature packages only; the
trainer and the ``swarmgail`` command line build on it.
"""
import importlib

_EXPORTS = {
    "BagError": "errors", "BagInfo": "info", "bag_info": "info", "format_info": "info", "Bag": "reader",
    "BagMessage": "reader", "read_bag": "reader", "RecoveryReport": "recover", "recover_bag": "recover",
    "Session": "session", "BagWriter": "writer", "bag_rollout": "trajectories", "bag_rollouts": "trajectories",
    "bag_script": "trajectories", "bag_trajectories": "trajectories", "load_demonstration": "trajectories",
    "recorded_rollout": "trajectories", "rollout_to_trajectories": "trajectories",
    "Rollout": "rollout", "rollout_script": "rollout", "write_rollout_bag": "rollout_bag",
}
"""Public names and their modules; imported on first use (trajectories pull in torch via imitation)."""
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
