"""The JSON command and beacon schema shared by the ROS topics, the CLI, the browser tool and scripts.

A *command* (``/swarm/command``) is selection control: it assigns a behaviour (and a
target) to chosen robots. A *beacon set* (``/swarm/beacons``) is beacon control: the
whole current set of trigger zones, replacing the previous one. The schema is
documented with examples in this package's README.

Every parser raises :class:`CommandError` naming the offending field
(``robots[2]: ...``, ``beacons[0].radius: ...``); nothing invalid ever reaches a
controller. Lengths are metres in the world frame, speeds m/s.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_robot.robot_model import ARENA_HALF, V_MAX

BEHAVIORS = ("stop", "random", "come", "leave", "deploy")
"""Behaviour names; their index is the behaviour code used by the controller."""
TARGETED = frozenset({"come", "leave"})
"""Behaviours that need a ``target``; the others accept one and ignore it."""
DEFAULT_BOUNDS = (-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF)
"""Default arena bounds ``(xmin, ymin, xmax, ymax)`` (m) a target or beacon must lie in."""

MAX_MESSAGE_BYTES = 65536
"""Largest accepted JSON text (bytes, UTF-8); larger input is rejected before decoding."""
MAX_ID_LENGTH = 128
"""Longest accepted ``id`` string (characters)."""
MAX_BEACONS = 64
"""Most beacons in one set."""
MAX_INT_DIGITS = 100
"""Longest integer literal (digits) decoded as a number; longer ones are rejected by the field that holds them."""

COMMAND_KEYS = ("behavior", "robots", "target", "max_speed", "id")
BEACON_KEYS = ("id", "center", "radius", "behavior", "target", "max_speed")


class CommandError(ValueError):
    """An invalid command, beacon set or script; ``str()`` is ``"field: problem"``."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


@dataclass(frozen=True)
class HugeInteger:
    """An integer literal of more than :data:`MAX_INT_DIGITS` digits, left unconverted.

    Python refuses to convert integers of more than 4,300 digits (and converting long ones
    is slow), so :func:`decode` keeps their length for the field's parser to reject by name.
    """

    digits: int


def _parse_int(text: str) -> int | HugeInteger:
    digits = len(text.lstrip("-"))
    return int(text) if digits <= MAX_INT_DIGITS else HugeInteger(digits)


@dataclass(frozen=True)
class Command:
    """A selection-control command.

    Attributes:
        behavior: one of :data:`BEHAVIORS`.
        robots: robot ids (0-based, sorted, unique), or ``None`` for every robot ("all").
        target: (x, y) m; required for come and leave, ignored by the others.
        max_speed: cap (m/s, 0 < cap <= 0.31) on the behaviour's linear speed, or None for 0.31.
        id: optional caller tag echoed in ``/swarm/command_status``.
    """

    behavior: str
    robots: tuple[int, ...] | None = None
    target: tuple[float, float] | None = None
    max_speed: float | None = None
    id: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of this command (``robots`` as ``"all"`` or a list)."""
        out: dict[str, Any] = {"behavior": self.behavior,
                               "robots": "all" if self.robots is None else list(self.robots)}
        if self.target is not None:
            out["target"] = list(self.target)
        if self.max_speed is not None:
            out["max_speed"] = self.max_speed
        if self.id is not None:
            out["id"] = self.id
        return out

    def to_json(self) -> str:
        """The JSON text to publish on ``/swarm/command``."""
        return json.dumps(self.to_dict())

    def robot_mask(self, n_robots: int) -> np.ndarray:
        """(n_robots,) bool: the robots this command addresses; ids beyond the swarm raise."""
        mask = np.zeros(n_robots, dtype=bool)
        if self.robots is None:
            mask[:] = True
            return mask
        for i, r in enumerate(self.robots):
            if r >= n_robots:
                raise CommandError(f"robots[{i}]",
                                   f"robot id {r} out of range for {n_robots} robots (0..{n_robots - 1})")
        mask[list(self.robots)] = True
        return mask


@dataclass(frozen=True)
class Beacon:
    """A trigger zone: any robot entering the circle switches to ``behavior`` (and ``target``).

    Attributes:
        id: name, unique within its set (defaults to ``b<index>``).
        center: (x, y) m, inside the arena.
        radius: m, > 0.
        behavior, target, max_speed: as in :class:`Command`.
    """

    id: str
    center: tuple[float, float]
    radius: float
    behavior: str
    target: tuple[float, float] | None = None
    max_speed: float | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "center": list(self.center), "radius": self.radius,
                               "behavior": self.behavior}
        if self.target is not None:
            out["target"] = list(self.target)
        if self.max_speed is not None:
            out["max_speed"] = self.max_speed
        return out

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Mask (...) of points (..., 2) m inside the circle (boundary included)."""
        d = np.asarray(points, dtype=float) - np.asarray(self.center)
        return d[..., 0] ** 2 + d[..., 1] ** 2 <= self.radius ** 2


def beacons_to_dict(beacons: Iterable[Beacon], *, set_id: str | None = None) -> dict[str, Any]:
    """The ``/swarm/beacons`` JSON object of a beacon set (with ``"id": set_id`` when given)."""
    out: dict[str, Any] = {"beacons": [b.to_dict() for b in beacons]}
    if set_id is not None:
        out["id"] = set_id
    return out


def beacons_to_json(beacons: Iterable[Beacon], *, set_id: str | None = None) -> str:
    """The JSON text to publish on ``/swarm/beacons`` (``{"beacons": []}`` clears)."""
    return json.dumps(beacons_to_dict(beacons, set_id=set_id))


# ------------------------------------------------------------------ parsing

def decode(data: Any, field: str = "data", max_bytes: int = MAX_MESSAGE_BYTES) -> dict[str, Any]:
    """Turn a JSON text (str or bytes, at most ``max_bytes``) or a dict into a dict."""
    if isinstance(data, dict):
        return data
    if isinstance(data, str):
        if len(data) > max_bytes or len(data.encode("utf-8", "replace")) > max_bytes:
            raise CommandError(field, f"too large ({len(data.encode('utf-8', 'replace'))} bytes, at most {max_bytes})")
    elif isinstance(data, (bytes, bytearray)):
        if len(data) > max_bytes:
            raise CommandError(field, f"too large ({len(data)} bytes, at most {max_bytes})")
        try:
            data = bytes(data).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise CommandError(field, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    else:
        raise CommandError(field, f"must be JSON text or an object, got {type(data).__name__}")
    try:
        value = json.loads(data, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise CommandError(field, f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise CommandError(field, "JSON nested too deeply") from None
    if not isinstance(value, dict):
        raise CommandError(field, f"must be a JSON object, got {_kind(value)}")
    return value


def _kind(value: Any) -> str:
    if isinstance(value, HugeInteger):
        return f"an integer of {value.digits} digits"
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__)


def _prefix(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _check_keys(obj: dict, path: str, allowed: Sequence[str], required: Sequence[str]) -> None:
    for key in obj:
        if key not in allowed:
            name = key if isinstance(key, str) else repr(key)
            shown = name if len(name) <= 40 else name[:40] + "..."
            raise CommandError(_prefix(path, shown), f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in obj:
            raise CommandError(_prefix(path, key), "missing")


def _number(value: Any, field: str) -> float:
    if isinstance(value, HugeInteger):
        raise CommandError(field, f"must be finite, got {_kind(value)}")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(field, f"must be a number, got {_kind(value)}")
    try:
        out = float(value)
    except OverflowError:
        raise CommandError(field, "must be finite, got a number too large for a float") from None
    if not math.isfinite(out):
        raise CommandError(field, f"must be finite, got {value!r}")
    return out


def _point(value: Any, field: str, bounds: Sequence[float]) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        got = f"a list of {len(value)}" if isinstance(value, (list, tuple)) else _kind(value)
        raise CommandError(field, f"must be a pair [x, y] of numbers, got {got}")
    x, y = _number(value[0], f"{field}[0]"), _number(value[1], f"{field}[1]")
    xmin, ymin, xmax, ymax = bounds
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise CommandError(field, f"[{x:g}, {y:g}] lies outside the arena [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]")
    return x, y


def _behavior(value: Any, field: str) -> str:
    if not isinstance(value, str):
        raise CommandError(field, f"must be a string, one of {', '.join(BEHAVIORS)}; got {_kind(value)}")
    if value not in BEHAVIORS:
        shown = value if len(value) <= 40 else value[:40] + "..."
        raise CommandError(field, f"unknown behaviour {shown!r} (expected one of {', '.join(BEHAVIORS)})")
    return value


def _max_speed(value: Any, field: str) -> float:
    speed = _number(value, field)
    if not 0.0 < speed <= V_MAX:
        raise CommandError(field, f"must be in (0, {V_MAX}] m/s, got {speed:g}")
    return speed


def _id(value: Any, field: str) -> str:
    if not isinstance(value, str):
        raise CommandError(field, f"must be a string, got {_kind(value)}")
    if len(value) > MAX_ID_LENGTH:
        raise CommandError(field, f"too long ({len(value)} characters, at most {MAX_ID_LENGTH})")
    return value


def _robots(value: Any, field: str, n_robots: int | None) -> tuple[int, ...] | None:
    if value == "all":
        return None
    if isinstance(value, str):
        raise CommandError(field, f"must be \"all\" or a list of robot ids, got the string {value[:40]!r}")
    if not isinstance(value, list):
        raise CommandError(field, f"must be \"all\" or a list of robot ids, got {_kind(value)}")
    if not value:
        raise CommandError(field, "must name at least one robot (or be \"all\")")
    if n_robots is not None and len(value) > n_robots:
        raise CommandError(field, f"lists {len(value)} ids but the swarm has {n_robots} robots")
    seen: set[int] = set()
    for i, r in enumerate(value):
        if isinstance(r, bool) or not isinstance(r, int):
            raise CommandError(f"{field}[{i}]", f"must be an integer robot id, got {_kind(r)}")
        if r < 0 or (n_robots is not None and r >= n_robots):
            upper = f" (0..{n_robots - 1})" if n_robots is not None else ""
            raise CommandError(f"{field}[{i}]", f"robot id {r} out of range{upper}")
        if r in seen:
            raise CommandError(f"{field}[{i}]", f"robot id {r} listed twice")
        seen.add(r)
    return tuple(sorted(seen))


def _target(obj: dict, behavior: str, path: str, bounds: Sequence[float]) -> tuple[float, float] | None:
    field = _prefix(path, "target")
    value = obj.get("target")
    if value is None:
        if behavior in TARGETED:
            raise CommandError(field, f"missing: {behavior} needs a target [x, y] in metres")
        return None
    return _point(value, field, bounds)


def _bounds(bounds: Sequence[float]) -> tuple[float, float, float, float]:
    b = tuple(float(v) for v in bounds)
    if len(b) != 4 or not (b[2] > b[0] and b[3] > b[1]):
        raise ValueError(f"bounds must be (xmin, ymin, xmax, ymax) with max > min, got {bounds!r}")
    return b


def parse_command(data: str | bytes | dict, *, n_robots: int | None,
                  bounds: Sequence[float] = DEFAULT_BOUNDS, path: str = "") -> Command:
    """Validate a ``/swarm/command`` message (JSON text or decoded dict) into a :class:`Command`.

    ``n_robots`` bounds the robot ids (None: only checked to be >= 0, e.g. for a script
    that is not yet tied to a swarm); ``bounds`` = (xmin, ymin, xmax, ymax) m bounds the
    target. ``path`` prefixes field names in errors (used for nested documents).
    Raises :class:`CommandError` naming the first offending field.
    """
    bounds = _bounds(bounds)
    obj = decode(data, path or "data")
    _check_keys(obj, path, COMMAND_KEYS, ("behavior", "robots"))
    behavior = _behavior(obj["behavior"], _prefix(path, "behavior"))
    robots = _robots(obj["robots"], _prefix(path, "robots"), n_robots)
    target = _target(obj, behavior, path, bounds)
    max_speed = _max_speed(obj["max_speed"], _prefix(path, "max_speed")) if obj.get("max_speed") is not None else None
    cid = _id(obj["id"], _prefix(path, "id")) if obj.get("id") is not None else None
    return Command(behavior=behavior, robots=robots, target=target, max_speed=max_speed, id=cid)


def parse_beacon(obj: Any, *, index: int = 0, bounds: Sequence[float] = DEFAULT_BOUNDS,
                 path: str = "beacons[0]") -> Beacon:
    """Validate one beacon object; ``index`` gives the default id ``b<index>``."""
    bounds = _bounds(bounds)
    if not isinstance(obj, dict):
        raise CommandError(path, f"must be an object, got {_kind(obj)}")
    _check_keys(obj, path, BEACON_KEYS, ("center", "radius", "behavior"))
    bid = _id(obj["id"], f"{path}.id") if obj.get("id") is not None else f"b{index}"
    center = _point(obj["center"], f"{path}.center", bounds)
    radius = _number(obj["radius"], f"{path}.radius")
    largest = math.hypot(bounds[2] - bounds[0], bounds[3] - bounds[1])
    if not 0.0 < radius <= largest:
        raise CommandError(f"{path}.radius", f"must be in (0, {largest:g}] m, got {radius:g}")
    behavior = _behavior(obj["behavior"], f"{path}.behavior")
    target = _target(obj, behavior, path, bounds)
    max_speed = _max_speed(obj["max_speed"], f"{path}.max_speed") if obj.get("max_speed") is not None else None
    return Beacon(id=bid, center=center, radius=radius, behavior=behavior, target=target, max_speed=max_speed)


def parse_beacon_list(items: Any, *, bounds: Sequence[float] = DEFAULT_BOUNDS, path: str = "beacons") -> list[Beacon]:
    """Validate a list of beacon objects (the value of the ``beacons`` key)."""
    if not isinstance(items, list):
        raise CommandError(path, f"must be a list of beacons, got {_kind(items)}")
    if len(items) > MAX_BEACONS:
        raise CommandError(path, f"holds {len(items)} beacons, at most {MAX_BEACONS}")
    out: list[Beacon] = []
    ids: set[str] = set()
    for i, item in enumerate(items):
        beacon = parse_beacon(item, index=i, bounds=bounds, path=f"{path}[{i}]")
        if beacon.id in ids:
            raise CommandError(f"{path}[{i}].id", f"duplicate beacon id {beacon.id!r}")
        ids.add(beacon.id)
        out.append(beacon)
    return out


def parse_beacons(data: str | bytes | dict, *, bounds: Sequence[float] = DEFAULT_BOUNDS) -> list[Beacon]:
    """Validate a ``/swarm/beacons`` message ``{"beacons": [...], "id": ...}`` into the new beacon set.

    The optional ``id`` (a string, the set's caller tag) is checked and echoed in
    ``/swarm/command_status``; it does not change the set. Raises :class:`CommandError`
    naming the first offending field (``beacons[1].radius``).
    """
    obj = decode(data)
    _check_keys(obj, "", ("beacons", "id"), ("beacons",))
    if obj.get("id") is not None:
        _id(obj["id"], "id")
    return parse_beacon_list(obj["beacons"], bounds=bounds)


def request_id(data: Any) -> str | None:
    """The ``id`` of a command's or beacon set's JSON text if it is a valid id, else None (never raises)."""
    try:
        value = decode(data).get("id")
    except Exception:
        return None
    return value if isinstance(value, str) and len(value) <= MAX_ID_LENGTH else None
