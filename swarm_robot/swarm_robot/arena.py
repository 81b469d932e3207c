"""The arena: bounds, interior walls, ground patches, spawn zones, beacons and its mission.

Arenas are JSON files (format documented in this package's README, ``version`` 1).
``load_arena``/``save_arena`` round-trip; ``parse_arena`` validates a decoded dict and
raises :class:`ArenaError` naming the offending field (``patches[1].radius``).
Lengths are metres in the world frame, x and y in ``bounds``.
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Set
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm_robot.robot_model import ARENA_HALF, BLACK, RADIUS, V_MAX, WHITE

FORMAT_VERSION = 1
COLOR_CODES = {"white": WHITE, "black": BLACK}
SHAPES = ("circle", "rectangle")
SPAWN_SPACING = 2.0 * RADIUS * 1.05
"""Lattice pitch (m) used to decide how many robots a spawn zone can hold."""


class ArenaError(ValueError):
    """An arena file or dict is invalid; the message starts with the field path."""

    def __init__(self, field_path: str, problem: str):
        super().__init__(f"{field_path}: {problem}")
        self.field = field_path


@dataclass(frozen=True)
class Shape:
    """A circle (``radius``) or an axis-aligned rectangle (``size`` = width, height), metres."""

    shape: str
    center: tuple[float, float]
    radius: float = 0.0
    size: tuple[float, float] = (0.0, 0.0)

    def extent(self) -> tuple[float, float, float, float]:
        """Bounding box (xmin, ymin, xmax, ymax)."""
        cx, cy = self.center
        hx, hy = (self.radius, self.radius) if self.shape == "circle" else (self.size[0] / 2, self.size[1] / 2)
        return cx - hx, cy - hy, cx + hx, cy + hy

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Boolean mask (...) of points (..., 2) inside the shape shrunk by ``margin``."""
        d = points - np.asarray(self.center)
        if self.shape == "circle":
            return np.hypot(d[..., 0], d[..., 1]) <= self.radius - margin
        return (np.abs(d[..., 0]) <= self.size[0] / 2 - margin) & (np.abs(d[..., 1]) <= self.size[1] / 2 - margin)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"shape": self.shape, "center": list(self.center)}
        if self.shape == "circle":
            out["radius"] = self.radius
        else:
            out["size"] = list(self.size)
        return out


@dataclass(frozen=True)
class Patch(Shape):
    """A white or black ground patch; later patches paint over earlier ones."""

    color: str = "white"

    def to_dict(self) -> dict[str, Any]:
        return {"color": self.color, **super().to_dict()}


@dataclass(frozen=True)
class Wall:
    """An interior wall: a line segment from ``start`` to ``end`` (metres) robots cannot cross."""

    start: tuple[float, float]
    end: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {"start": list(self.start), "end": list(self.end)}


@dataclass(frozen=True)
class Arena:
    """A validated arena. ``beacons`` are kept as dicts; ``swarm_behaviors`` gives them meaning."""

    mission: str
    bounds: tuple[float, float, float, float] = (-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF)
    walls: tuple[Wall, ...] = ()
    patches: tuple[Patch, ...] = ()
    spawn_zones: tuple[Shape, ...] = (Shape("rectangle", (0.0, 0.0), size=(1.2, 1.2)),)
    beacons: tuple[dict[str, Any], ...] = field(default_factory=tuple)
    name: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": FORMAT_VERSION,
            "name": self.name,
            "mission": self.mission,
            "bounds": list(self.bounds),
            "walls": [w.to_dict() for w in self.walls],
            "patches": [p.to_dict() for p in self.patches],
            "spawn_zones": [z.to_dict() for z in self.spawn_zones],
            "beacons": [dict(b) for b in self.beacons],
        }

    def spawn_points(self) -> np.ndarray:
        """Lattice points (K, 2) of all spawn zones, minus any within a body of an earlier one.

        Overlapping zones share space, so a point of a later zone that is closer than
        ``SPAWN_SPACING`` to a kept point is dropped; any subset is a valid spawn.
        """
        pts = np.concatenate([spawn_lattice(z, self) for z in self.spawn_zones])
        keep = np.ones(len(pts), dtype=bool)
        for k in range(1, len(pts)):
            d = pts[:k][keep[:k]] - pts[k]
            keep[k] = not (np.hypot(d[:, 0], d[:, 1]) < SPAWN_SPACING - 1e-9).any()
        return pts[keep]

    def spawn_capacity(self) -> int:
        """How many robots fit the spawn zones: the number of :meth:`spawn_points`."""
        return len(self.spawn_points())

    def check_capacity(self, n_robots: int) -> None:
        """Raise :class:`ArenaError` if the spawn zones cannot hold ``n_robots`` robots."""
        cap = self.spawn_capacity()
        if n_robots > cap:
            raise ArenaError("spawn_zones", f"too small for {n_robots} robots (they hold at most {cap})")

    def patch_arrays(self) -> dict[str, np.ndarray]:
        """Patches as arrays for batched lookup: centers (P,2), half sizes (P,2), radius (P,), is_circle (P,),
        code (P,)."""
        p = self.patches
        return {
            "center": np.array([q.center for q in p], dtype=float).reshape(-1, 2),
            "half": np.array([(q.size[0] / 2, q.size[1] / 2) for q in p], dtype=float).reshape(-1, 2),
            "radius": np.array([q.radius for q in p], dtype=float),
            "is_circle": np.array([q.shape == "circle" for q in p], dtype=bool),
            "code": np.array([COLOR_CODES[q.color] for q in p], dtype=np.uint8),
        }


def spawn_lattice(zone: Shape, arena: Arena) -> np.ndarray:
    """Lattice points (K, 2) in ``zone`` where a robot body fits inside the zone, the arena and off walls."""
    xmin, ymin, xmax, ymax = zone.extent()
    xs = np.arange(xmin + RADIUS, xmax - RADIUS + 1e-9, SPAWN_SPACING)
    ys = np.arange(ymin + RADIUS, ymax - RADIUS + 1e-9, SPAWN_SPACING)
    if len(xs) == 0 or len(ys) == 0:
        return np.zeros((0, 2))
    # centre the lattice in the zone
    xs = xs + (xmax - RADIUS - xs[-1]) / 2
    ys = ys + (ymax - RADIUS - ys[-1]) / 2
    pts = np.stack(np.meshgrid(xs, ys, indexing="xy"), axis=-1).reshape(-1, 2)
    return pts[spawn_ok(pts, zone, arena)]


def spawn_ok(points: np.ndarray, zone: Shape, arena: Arena) -> np.ndarray:
    """Mask (...) of robot centres (..., 2) whose body lies in ``zone`` and the arena, clear of walls."""
    bx0, by0, bx1, by1 = arena.bounds
    ok = zone.contains(points, margin=RADIUS - 1e-9)
    ok &= (points[..., 0] >= bx0 + RADIUS) & (points[..., 0] <= bx1 - RADIUS)
    ok &= (points[..., 1] >= by0 + RADIUS) & (points[..., 1] <= by1 - RADIUS)
    for w in arena.walls:
        ok &= segment_distance(points, np.asarray(w.start), np.asarray(w.end)) > RADIUS
    return ok


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (...) from points (..., 2) to the segment a-b (metres)."""
    ab = b - a
    denom = float(ab @ ab)
    t = np.clip(((points - a) @ ab) / denom, 0.0, 1.0) if denom > 0 else np.zeros(points.shape[:-1])
    d = points - (a + t[..., None] * ab)
    return np.hypot(d[..., 0], d[..., 1])


# ---------------------------------------------------------------- validation

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_finite(v: Any) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer too large for a float
        return False


def _point(value: Any, path: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(_is_number(v) for v in value):
        raise ArenaError(path, f"must be a pair of numbers [x, y], got {value!r}")
    if not all(_is_finite(v) for v in value):
        raise ArenaError(path, f"must be finite, got {value!r}")
    return float(value[0]), float(value[1])


def _number(value: Any, path: str, *, positive: bool = False) -> float:
    if not _is_number(value) or not _is_finite(value):
        raise ArenaError(path, f"must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ArenaError(path, f"must be positive, got {value!r}")
    return float(value)


def _within(point: tuple[float, float], bounds: tuple[float, float, float, float], path: str) -> None:
    if not (bounds[0] <= point[0] <= bounds[2] and bounds[1] <= point[1] <= bounds[3]):
        raise ArenaError(path, f"lies outside the arena bounds {list(bounds)}")


def _keys(obj: Any, path: str, required: Set[str], optional: Set[str] = frozenset()) -> dict:
    if not isinstance(obj, dict):
        raise ArenaError(path or "arena", f"must be an object, got {type(obj).__name__}")
    unknown = set(obj) - required - set(optional)
    if unknown:
        raise ArenaError(f"{path}.{sorted(unknown)[0]}" if path else sorted(unknown)[0], "unknown key")
    missing = required - set(obj)
    if missing:
        raise ArenaError(f"{path}.{sorted(missing)[0]}" if path else sorted(missing)[0], "missing")
    return obj


def _list(obj: dict, key: str) -> list:
    value = obj.get(key, [])
    if not isinstance(value, list):
        raise ArenaError(key, f"must be a list, got {type(value).__name__}")
    return value


def _shape(obj: Any, path: str, extra: Set[str] = frozenset()) -> dict[str, Any]:
    if isinstance(obj, dict) and obj.get("shape") == "circle":
        _keys(obj, path, {"shape", "center", "radius"} | set(extra))
        return {"shape": "circle", "center": _point(obj["center"], f"{path}.center"),
                "radius": _number(obj["radius"], f"{path}.radius", positive=True)}
    if isinstance(obj, dict) and obj.get("shape") == "rectangle":
        _keys(obj, path, {"shape", "center", "size"} | set(extra))
        size = _point(obj["size"], f"{path}.size")
        for v in size:
            if v <= 0:
                raise ArenaError(f"{path}.size", f"must be positive, got {list(size)}")
        return {"shape": "rectangle", "center": _point(obj["center"], f"{path}.center"), "size": size}
    if not isinstance(obj, dict):
        raise ArenaError(path, f"must be an object, got {type(obj).__name__}")
    raise ArenaError(f"{path}.shape", f"must be one of {SHAPES}, got {obj.get('shape')!r}")


def _inside(shape: Shape, bounds: tuple[float, float, float, float], path: str) -> None:
    x0, y0, x1, y1 = shape.extent()
    bx0, by0, bx1, by1 = bounds
    if x0 < bx0 - 1e-9 or y0 < by0 - 1e-9 or x1 > bx1 + 1e-9 or y1 > by1 + 1e-9:
        raise ArenaError(path, f"lies outside the arena bounds {list(bounds)}")


def parse_arena(data: Any) -> Arena:
    """Validate a decoded arena dict and build an :class:`Arena`."""
    _keys(data, "", {"version", "mission"}, {"name", "bounds", "walls", "patches", "spawn_zones", "beacons"})
    if isinstance(data["version"], bool) or data["version"] != FORMAT_VERSION:
        raise ArenaError("version", f"unsupported version {data['version']!r} (this reader knows {FORMAT_VERSION})")
    if not isinstance(data["mission"], str) or not data["mission"]:
        raise ArenaError("mission", f"must be a non-empty string, got {data['mission']!r}")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ArenaError("name", "must be a string")
    bounds = data.get("bounds", [-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF])
    if (not isinstance(bounds, (list, tuple)) or len(bounds) != 4
            or not all(_is_number(v) and _is_finite(v) for v in bounds)):
        raise ArenaError("bounds", f"must be [xmin, ymin, xmax, ymax] (finite numbers), got {bounds!r}")
    if bounds[2] - bounds[0] <= 2 * RADIUS or bounds[3] - bounds[1] <= 2 * RADIUS:
        raise ArenaError("bounds", f"must be larger than a robot, got {list(bounds)}")
    bounds = tuple(float(v) for v in bounds)

    walls = []
    for i, w in enumerate(_list(data, "walls")):
        path = f"walls[{i}]"
        _keys(w, path, {"start", "end"})
        wall = Wall(_point(w["start"], f"{path}.start"), _point(w["end"], f"{path}.end"))
        if wall.start == wall.end:
            raise ArenaError(path, "has zero length")
        _within(wall.start, bounds, f"{path}.start")
        _within(wall.end, bounds, f"{path}.end")
        walls.append(wall)

    patches = []
    for i, p in enumerate(_list(data, "patches")):
        path = f"patches[{i}]"
        if isinstance(p, dict) and "color" not in p:
            raise ArenaError(f"{path}.color", "missing")
        if isinstance(p, dict) and not (isinstance(p["color"], str) and p["color"] in COLOR_CODES):
            raise ArenaError(f"{path}.color", f"must be one of {sorted(COLOR_CODES)}, got {p['color']!r}")
        shape = _shape(p, path, {"color"})
        patch = Patch(**shape, color=p["color"])
        _inside(patch, bounds, path)
        patches.append(patch)

    zones = []
    for i, z in enumerate(_list(data, "spawn_zones") if "spawn_zones" in data else [Arena.spawn_zones[0].to_dict()]):
        path = f"spawn_zones[{i}]"
        zone = Shape(**_shape(z, path))
        _inside(zone, bounds, path)
        zones.append(zone)
    if not zones:
        raise ArenaError("spawn_zones", "must hold at least one zone")

    beacons = []
    for i, b in enumerate(_list(data, "beacons")):
        path = f"beacons[{i}]"
        _keys(b, path, {"center", "radius", "behavior"}, {"target", "id", "max_speed"})
        _within(_point(b["center"], f"{path}.center"), bounds, f"{path}.center")
        _number(b["radius"], f"{path}.radius", positive=True)
        if not isinstance(b["behavior"], str) or not b["behavior"]:
            raise ArenaError(f"{path}.behavior", f"must be a non-empty string, got {b['behavior']!r}")
        # optional keys may be null, as in the /swarm/beacons schema
        if b.get("target") is not None:
            _within(_point(b["target"], f"{path}.target"), bounds, f"{path}.target")
        if b.get("id") is not None and not isinstance(b["id"], str):
            raise ArenaError(f"{path}.id", f"must be a string, got {b['id']!r}")
        if b.get("max_speed") is not None and _number(b["max_speed"], f"{path}.max_speed", positive=True) > V_MAX:
            raise ArenaError(f"{path}.max_speed", f"must be at most {V_MAX} m/s, got {b['max_speed']!r}")
        beacons.append(dict(b))

    arena = Arena(mission=data["mission"], bounds=bounds, walls=tuple(walls), patches=tuple(patches),
                  spawn_zones=tuple(zones), beacons=tuple(beacons), name=name)
    for i, zone in enumerate(zones):
        if len(spawn_lattice(zone, arena)) == 0:
            raise ArenaError(f"spawn_zones[{i}]", "too small to hold a single robot (or blocked by walls)")
    return arena


def load_arena(path: str | Path, n_robots: int | None = None) -> Arena:
    """Read and validate an arena JSON file; with ``n_robots``, also check the spawn capacity."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ArenaError("file", f"cannot read {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ArenaError("file", f"{path} is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ArenaError("file",
                         f"{path} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    arena = parse_arena(data)
    if n_robots is not None:
        arena.check_capacity(n_robots)
    return arena


_NUMBER_LIST = re.compile(r"\[\n\s*(-?[0-9][0-9.eE+-]*(?:,\n\s*-?[0-9][0-9.eE+-]*)*)\n\s*\]")
"""A list of numbers as ``json.dumps(indent=...)`` lays it out (JSON strings hold no raw newline)."""


def arena_to_json(arena: Arena) -> str:
    """``arena`` as JSON text: indented, stable key order, each point or size on one line."""
    text = json.dumps(arena.to_dict(), indent=2)
    return _NUMBER_LIST.sub(lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text) + "\n"


def save_arena(arena: Arena, path: str | Path) -> None:
    """Write ``arena`` as JSON (:func:`arena_to_json`)."""
    Path(path).write_text(arena_to_json(arena))


def arena_from_json(text: str) -> Arena:
    """Parse arena JSON text (as stored in a bag) into a validated :class:`Arena`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ArenaError("file", f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    return parse_arena(data)
