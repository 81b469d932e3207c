"""The SwarmGAIL workspace: Python orchestrator (no launch files) and the `swarmgail` CLI.

The orchestrator is on top of every other package and nothing imports it; its
configuration paths come from :mod:`swarm_interface.workspace`.
"""
from swarm_interface.workspace import ARENA_DIR, BAG_DIR, CONFIG_DIR, MISSION_DIR, REPO_ROOT, WORKSPACE

__all__ = ["ARENA_DIR", "BAG_DIR", "CONFIG_DIR", "MISSION_DIR", "REPO_ROOT", "WORKSPACE"]
