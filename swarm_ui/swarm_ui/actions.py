"""What a page may ask for, checked before anything reaches ROS (pure functions, no rclpy).

A page sends ``{"type": <action>, "req": <int>, ...}``; the node answers every action
with one ``{"type": "reply", "req", "action", "ok": bool, "message": str, ...}``.

========================= ====================================================================
action                    fields, and what the node does
========================= ====================================================================
``command``               ``command``: a ``/swarm/command`` object, published as is (one message);
                          its ``/swarm/command_status`` answer follows as a ``status`` message
``beacons``               ``beacons``: the whole new beacon list, published as
                          ``{"beacons": [...]}`` on ``/swarm/beacons`` (one message)
``record_start``          ``name``: bag directory under the node's ``bag_dir``; starts the
                          project's :class:`BagRecorder` in the UI process
``record_stop``           closes the bag; the reply names its path and message count
``pause``, ``resume``     the simulator's ``~/pause`` / ``~/resume`` services
``reset``                 optional ``seed`` (int): set the simulator's ``seed`` parameter, then
                          reset simulator, behaviours and aggregator (a new episode)
``rate``                  ``rate_factor`` (float >= 0): the simulator's ``rate_factor`` parameter
``arena_check``           ``arena``: validate an arena object (import); the reply carries the
                          canonical object, or the error with its ``field``
``arena_apply``           ``arena``: validate, write it to a file, point every node's
                          ``arena_file`` at it and reset; a refusal restores the old file
========================= ====================================================================
"""
from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path
from typing import Any

from swarm_sim_node.arena import Arena, ArenaError, arena_to_json, parse_arena

ACTIONS = ("command", "beacons", "record_start", "record_stop", "pause", "resume", "reset", "rate",
           "arena_check", "arena_apply")
BAG_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}(/[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}){0,2}$")
"""A bag name: up to three path parts of letters, digits, ``_ . -`` (no ``..``, no leading dot)."""


class ActionError(ValueError):
    """A page's request cannot be carried out; ``field`` names the offending input."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field


def bag_path(bag_dir: str | Path, name: Any) -> Path:
    """The new bag directory ``bag_dir/name``; ActionError if the name is unusable or taken."""
    if not isinstance(name, str) or not BAG_NAME.match(name) or ".." in name:
        raise ActionError("name", f"must be letters, digits, '_', '.', '-' (up to 3 parts split by '/'), got {name!r}")
    path = Path(bag_dir) / name
    if path.exists():
        raise ActionError("name", f"{path} exists already; choose another name")
    return path


def check_arena(data: Any, n_robots: int) -> Arena:
    """The validated arena of a page's arena object, with room for ``n_robots`` robots.

    Raises :class:`ActionError` whose ``field`` is the arena field at fault (``patches[1].radius``).
    """
    try:
        arena = parse_arena(data)
        arena.check_capacity(n_robots)
    except ArenaError as exc:
        raise ActionError(exc.field, str(exc).split(": ", 1)[1]) from None
    return arena


def write_arena(arena: Arena, directory: str | Path) -> Path:
    """Write ``arena`` canonically to ``directory/ui-<name>-<hash>.json`` (same arena, same file)."""
    text = arena_to_json(arena)
    stem = re.sub(r"[^A-Za-z0-9_-]", "_", arena.name)[:40] or "arena"
    path = Path(directory) / f"ui-{stem}-{hashlib.sha256(text.encode()).hexdigest()[:10]}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists():
        path.write_text(text)
    return path


def rate_factor(value: Any) -> float:
    """A rate factor from a page: a finite number >= 0 (0 = as fast as possible)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ActionError("rate_factor", f"must be a finite number >= 0 (0 = as fast as possible), got {value!r}")
    return float(value)


def seed(value: Any) -> int | None:
    """An optional seed from a page: None, or an integer in [0, 2**32)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2 ** 32:
        raise ActionError("seed", f"must be an integer in [0, 2**32), got {value!r}")
    return value
