"""What a page may ask for: the checks, and the table of actions (pure, no rclpy).

A page sends ``{"type": <action>, "req": <int>, ...}``; :func:`perform` looks the type up
in :data:`HANDLERS` (an explicit table: a name not in it, such as a private helper's, is
refused with ``field`` "type") and answers every action with one
``{"type": "reply", "req", "action", "ok": bool, "message": str, ...}``. The handlers only
check the page's fields and call the :class:`Swarm` they are given: the node implements it
with rclpy, the tests with a fake.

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
import json
import math
import re
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any, Protocol

from swarm_robot.arena import Arena, ArenaError, arena_to_json, parse_arena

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


# ------------------------------------------------------------------ the action table

FOLLOWERS = ("behaviors", "aggregator")
"""The nodes reset after the simulator (by their role in :class:`Swarm`)."""
Reply = tuple[str, dict[str, Any]]
"""What a handler returns: the reply's message and its extra fields."""


class Remote(Protocol):
    """The driven nodes, by role: ``"sim"``, ``"behaviors"``, ``"aggregator"``; every failure is an ActionError."""

    async def trigger(self, role: str, service: str) -> str:
        """Call the Trigger service ``/<node>/<service>``; its message (ActionError if it failed)."""
        ...

    async def set_parameters(self, role: str, values: dict[str, Any]) -> None:
        """Set parameters of the node (ActionError naming the first one refused)."""
        ...


class Recording(Protocol):
    """A page's recording (one at a time)."""

    @property
    def out(self) -> Path | None:
        """The bag being recorded, or None."""
        ...

    def start(self, out: Path, name: str) -> None:
        """Start recording a new bag into ``out`` (``name`` as the page gave it)."""
        ...

    async def stop(self) -> dict[str, Any] | None:
        """Stop and close the bag: its info (``message_count``), or None if it had not started."""
        ...


class Swarm(Protocol):
    """What the action handlers may use; :class:`swarm_ui.node.SwarmUiNode` is one, over rclpy."""

    n_robots: int
    arena: Arena
    """The arena the simulator runs (as far as this node applied it)."""
    arena_file: str
    arena_dir: Path
    """Where applied arenas are written."""
    bag_dir: Path
    """Where page recordings go."""
    paused: bool
    rate_factor: float
    remote: Remote
    recording: Recording

    def publish_command(self, text: str) -> None:
        """Publish ``text`` on ``/swarm/command``."""
        ...

    def publish_beacons(self, text: str) -> None:
        """Publish ``text`` on ``/swarm/beacons``."""
        ...

    async def new_episode(self) -> None:
        """After a reset of all three nodes: clear trails and return, learn the seed, tell the pages."""
        ...


async def _command(swarm: Swarm, message: dict[str, Any]) -> Reply:
    command = message.get("command")
    if not isinstance(command, dict):
        raise ActionError("command", "must be a /swarm/command object")
    text = json.dumps(command)
    swarm.publish_command(text)
    return f"sent {text}", {"sent": text}


async def _beacons(swarm: Swarm, message: dict[str, Any]) -> Reply:
    beacons = message.get("beacons")
    if not isinstance(beacons, list):
        raise ActionError("beacons", "must be a list of beacon objects")
    text = json.dumps({"beacons": beacons})
    swarm.publish_beacons(text)
    return f"sent {text}", {"sent": text}


async def _pause(swarm: Swarm, message: dict[str, Any]) -> Reply:
    text = await swarm.remote.trigger("sim", "pause")
    swarm.paused = True
    return text, {}


async def _resume(swarm: Swarm, message: dict[str, Any]) -> Reply:
    text = await swarm.remote.trigger("sim", "resume")
    swarm.paused = False
    return text, {}


async def _rate(swarm: Swarm, message: dict[str, Any]) -> Reply:
    value = rate_factor(message.get("rate_factor"))
    await swarm.remote.set_parameters("sim", {"rate_factor": value})
    swarm.rate_factor = value
    return f"rate factor {value:g}" + (" (as fast as possible)" if value == 0 else ""), {}


async def _reset(swarm: Swarm, message: dict[str, Any]) -> Reply:
    value = seed(message.get("seed"))
    if value is not None:
        await swarm.remote.set_parameters("sim", {"seed": value})
    text = await swarm.remote.trigger("sim", "reset")
    for node in FOLLOWERS:
        await swarm.remote.trigger(node, "reset")
    await swarm.new_episode()
    return text, {}


async def _arena_check(swarm: Swarm, message: dict[str, Any]) -> Reply:
    arena = check_arena(message.get("arena"), swarm.n_robots)
    return f"arena {arena.name or '(unnamed)'} is valid", {"arena": arena.to_dict()}


async def _arena_apply(swarm: Swarm, message: dict[str, Any]) -> Reply:
    arena = check_arena(message.get("arena"), swarm.n_robots)
    path = str(write_arena(arena, swarm.arena_dir))
    old = swarm.arena_file
    await swarm.remote.set_parameters("sim", {"arena_file": path})
    try:
        text = await swarm.remote.trigger("sim", "reset")
    except ActionError:
        await swarm.remote.set_parameters("sim", {"arena_file": old})
        raise
    for node in FOLLOWERS:
        await swarm.remote.set_parameters(node, {"arena_file": path})
        await swarm.remote.trigger(node, "reset")
    swarm.arena, swarm.arena_file = arena, path
    await swarm.new_episode()
    return f"applied: {text}", {"arena_file": path}


async def _record_start(swarm: Swarm, message: dict[str, Any]) -> Reply:
    if swarm.recording.out is not None:
        raise ActionError("name", f"already recording into {swarm.recording.out}")
    out = bag_path(swarm.bag_dir, message.get("name"))
    swarm.recording.start(out, message["name"])
    return f"recording into {out}", {"path": str(out)}


async def _record_stop(swarm: Swarm, message: dict[str, Any]) -> Reply:
    out = swarm.recording.out
    if out is None:
        raise ActionError("recording", "nothing is being recorded")
    info = await swarm.recording.stop()
    if info is None:
        raise ActionError("recording", "stopped before the recording started (no clock yet): nothing written")
    count = info["message_count"]
    return f"wrote {out}: {count} messages", {"path": str(out), "messages": count}


Handler = Callable[[Swarm, dict[str, Any]], Awaitable[Reply]]
HANDLERS: dict[str, Handler] = {
    "command": _command, "beacons": _beacons, "record_start": _record_start, "record_stop": _record_stop,
    "pause": _pause, "resume": _resume, "reset": _reset, "rate": _rate,
    "arena_check": _arena_check, "arena_apply": _arena_apply,
}
"""Every action a page may send, by its ``type``; nothing else is ever called."""
ACTIONS = tuple(HANDLERS)


def reply(message: dict[str, Any], ok: bool, text: str, **extra: Any) -> dict[str, Any]:
    """The ``reply`` message answering the page's ``message``."""
    return {"type": "reply", "req": message.get("req"), "action": message.get("type"), "ok": ok, "message": text,
            **extra}


async def perform(swarm: Swarm, message: dict[str, Any]) -> dict[str, Any]:
    """Carry out one page message with its handler; the reply (ActionError: ``ok`` false with its ``field``).

    Any other exception propagates: it is a bug, which the caller reports.
    """
    kind = message.get("type")
    handler = HANDLERS.get(kind) if isinstance(kind, str) else None
    try:
        if handler is None:
            raise ActionError("type", f"unknown action {kind!r} (one of {', '.join(ACTIONS)})")
        text, extra = await handler(swarm, message)
    except ActionError as exc:
        return reply(message, False, str(exc), field=exc.field)
    return reply(message, True, text, **extra)
