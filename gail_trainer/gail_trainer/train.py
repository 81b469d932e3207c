"""Entry point of a training run: load the demonstrations, pick the simulator backend, train.

Used by ``swarmgail train`` and by the ``gail_trainer`` console script (:mod:`.ros_node`).
"""
from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from .config import TrainConfig
from .demonstrations import Demonstrations, load_demonstrations
from .gail import train_gail
from .ppo import train_ppo


def train(cfg: TrainConfig, *, demonstrations: Demonstrations | None = None, overwrite: bool = False,
          progress: bool = True) -> Path:
    """Train ``cfg`` (GAIL from ``cfg.demos`` unless ``demonstrations`` are given, or PPO); the final policy."""
    if cfg.algo == "gail" and demonstrations is None:
        demonstrations = load_demonstrations(cfg)
        for note in demonstrations.notes:
            print(f"demonstrations: {note}", file=sys.stderr)
    with contextlib.ExitStack() as stack:
        backend = None
        if cfg.sim == "ros":
            from .lockstep_client import ros_backend  # rclpy only for --sim ros
            backend = stack.enter_context(ros_backend(cfg))
        if cfg.algo == "gail":
            return train_gail(cfg, demonstrations, backend=backend, overwrite=overwrite, progress=progress)
        return train_ppo(cfg, backend=backend, overwrite=overwrite, progress=progress)
