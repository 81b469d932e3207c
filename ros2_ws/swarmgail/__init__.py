"""The SwarmGAIL workspace: Python orchestrator (no launch files) and the `swarmgail` CLI."""
from pathlib import Path

WORKSPACE = Path(__file__).resolve().parent.parent
"""The ros2_ws directory."""
CONFIG_DIR = WORKSPACE / "config"
ARENA_DIR = CONFIG_DIR / "arenas"
MISSION_DIR = CONFIG_DIR / "missions"
REPO_ROOT = WORKSPACE.parent
BAG_DIR = REPO_ROOT / "bags"
