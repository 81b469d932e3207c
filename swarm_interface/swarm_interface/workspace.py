"""Where the shipped configuration and data live: ``ros2_ws/config`` (arenas, mission scripts, node
parameters) and ``bags/`` (shipped demonstrations).

Every package finds them here, so none needs the orchestrator to locate a file. The
paths follow this source checkout (``pip install -e`` or ``colcon build
--symlink-install``); ``SWARMGAIL_WORKSPACE`` points them at another ``ros2_ws``.
"""
from __future__ import annotations

import os
from pathlib import Path

WORKSPACE = Path(os.environ.get("SWARMGAIL_WORKSPACE") or Path(__file__).resolve().parents[2] / "ros2_ws")
"""The ros2_ws directory."""
CONFIG_DIR = WORKSPACE / "config"
"""Node parameter files ``<node>.yaml``."""
ARENA_DIR = CONFIG_DIR / "arenas"
"""Arena files ``<mission>.json`` (and others)."""
MISSION_DIR = CONFIG_DIR / "missions"
"""Mission demonstration scripts ``<mission>.demo.json`` and per-mission parameter overrides."""
REPO_ROOT = WORKSPACE.parent
BAG_DIR = REPO_ROOT / "bags"
"""Shipped demonstration bags."""
