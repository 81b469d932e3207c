"""Entry point of a training run: load the demonstrations, pick the simulator backend, train.

Used by ``swarmgail train`` and by the ``gail_trainer`` ROS node's ``main``.
"""
from __future__ import annotations

import contextlib
from pathlib import Path

from .config import TrainConfig
from .demonstrations import Demonstrations, load_demonstrations
from .gail import train_gail
from .ppo import train_ppo


@contextlib.contextmanager
def ros_backend(cfg: TrainConfig):
    """The ``gail_trainer`` node driving ``cfg.sim_nodes`` (initialises rclpy if needed)."""
    import rclpy

    from .ros_node import GailTrainerNode

    owns = not rclpy.ok()
    if owns:
        rclpy.init()
    try:
        node = GailTrainerNode(sim_nodes=cfg.sim_nodes, n_robots=cfg.robots, control_period=cfg.control_period,
                               physics_dt=cfg.physics_dt, mission=cfg.mission, timeout=cfg.ros_timeout)
        try:
            yield node
        finally:
            node.close()
    finally:
        if owns and rclpy.ok():
            rclpy.shutdown()


def train(cfg: TrainConfig, *, demonstrations: Demonstrations | None = None, overwrite: bool = False,
          progress: bool = True) -> Path:
    """Train ``cfg`` (GAIL from ``cfg.demos`` unless ``demonstrations`` are given, or PPO); the final policy."""
    if cfg.algo == "gail" and demonstrations is None:
        demonstrations = load_demonstrations(cfg)
    with contextlib.ExitStack() as stack:
        backend = stack.enter_context(ros_backend(cfg)) if cfg.sim == "ros" else None
        if cfg.algo == "gail":
            return train_gail(cfg, demonstrations, backend=backend, overwrite=overwrite, progress=progress)
        return train_ppo(cfg, backend=backend, overwrite=overwrite, progress=progress)
