"""A simulated 2-D laser scan that sees the other robots (and, by choice, the walls).

:func:`cast_scan` is what the simulator node publishes on ``/robot_i/scan``: beams
from each robot's centre, ``angle_min + k * angle_increment`` counter-clockwise from
its heading, hitting the other robots' bodies (circles of radius ``RADIUS``). As in
the reference tool, walls are invisible. A beam that hits nothing within
``range_max`` reads ``+inf`` (REP 117). :func:`cast_walls` casts the same beams at the
arena's outer bounds and interior walls, which a real lidar sees: the simulator node
adds them to its scan with ``scan_walls``, and :func:`cast_protection_scan` (robots and
walls, the front cone only) is what the protection layer modelled in the simulator
looks at.

:func:`swarm_robot.sensors.sectors_from_scan` turns such a scan (or a real TurtleBot 4's)
into the 5 sector readings of the local observation. On a simulated scan it matches
``SwarmSim.lidar()`` up to the beam spacing: a beam through the other robot's centre
reads exactly its surface distance; with 360 beams the nearest beam is at most 0.5 deg
off, which reads at most ``d (1 - cos 0.5 deg) + R (1 - cos(asin(d sin 0.5 deg / R)))``
(< 1 mm at 1 m) more. A robot whose body straddles a sector boundary shows in both
sectors of the scan but only in its centre's sector in ``SwarmSim.lidar()``.
"""
from __future__ import annotations

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.robot_model import LIDAR_RANGE, RADIUS

TWO_PI = 2.0 * np.pi
SCAN_BEAMS = 360
"""Default number of beams over the full circle (1 deg apart)."""
SCAN_RANGE_MAX = LIDAR_RANGE + 1.0
"""Default ``range_max`` of the simulated scan (m): beyond the 2 m sector cap so that
the cap, not the scan, decides the sector reading."""


def beam_angles(beams: int = SCAN_BEAMS, angle_min: float = 0.0) -> tuple[float, float]:
    """``(angle_min, angle_increment)`` (rad) of a full-circle scan of ``beams`` beams."""
    return float(angle_min), TWO_PI / beams


def cast_scan(
    positions: np.ndarray,
    headings: np.ndarray,
    *,
    beams: int = SCAN_BEAMS,
    angle_min: float = 0.0,
    range_max: float = SCAN_RANGE_MAX,
    radius: float = RADIUS,
) -> np.ndarray:
    """Ranges (E, N, beams) float32 (m, ``inf`` = no return) of every robot's scan.

    positions: (E, N, 2) m; headings: (E, N) rad. Beam k of robot i points at
    ``heading_i + angle_min + k * 2 pi / beams``; its range is the distance from robot
    i's centre to the nearest point where it enters another robot's circle.

    Vectorised over all robot pairs at once: a robot j at centre distance d covers the
    bearings within ``asin(radius / d)`` of its centre, so only those beams are
    evaluated (about 2 asin(R/d) / increment of them per pair, not ``beams``).
    """
    pos = np.asarray(positions, dtype=np.float64)
    theta = np.asarray(headings, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[-1] != 2 or theta.shape != pos.shape[:2]:
        raise ValueError(f"positions must be (E, N, 2) and headings (E, N), got {pos.shape} and {theta.shape}")
    e, n, _ = pos.shape
    inc = TWO_PI / beams
    out = np.full(e * n * beams, np.inf, dtype=np.float32)
    if n < 2:
        return out.reshape(e, n, beams)
    d = pos[:, None, :, :] - pos[:, :, None, :]  # (E, i, j, 2): j relative to i
    dist = np.hypot(d[..., 0], d[..., 1])
    near = (dist - radius <= range_max) & (dist > 0.0)
    near[:, np.arange(n), np.arange(n)] = False
    env, i, j = np.nonzero(near)
    dist = dist[env, i, j]
    bearing = np.arctan2(d[env, i, j, 1], d[env, i, j, 0]) - theta[env, i] - angle_min
    bearing -= TWO_PI * np.floor(bearing / TWO_PI)  # [0, 2 pi) from beam 0
    half = np.arcsin(np.minimum(radius / dist, 1.0))
    first = np.ceil((bearing - half) / inc).astype(np.int64)
    count = np.clip(np.floor((bearing + half) / inc).astype(np.int64) - first + 1, 0, beams)
    hit = count > 0
    if not hit.any():
        return out.reshape(e, n, beams)
    first, count, dist, bearing = first[hit], count[hit], dist[hit], bearing[hit]
    base = ((env * n + i)[hit] * beams).astype(np.int32)
    # beam indices of all pairs, concatenated: k runs from first to first + count - 1 per pair
    total = int(count.sum())
    starts = np.cumsum(count) - count
    jumps = np.ones(total, dtype=np.int32)
    jumps[0] = first[0]
    jumps[starts[1:]] = first[1:] - (first[:-1] + count[:-1] - 1)
    k = np.cumsum(jumps, dtype=np.int32)
    delta = k.astype(np.float32)
    delta *= np.float32(inc)
    delta -= np.repeat(bearing.astype(np.float32), count)
    dp = np.repeat(dist.astype(np.float32), count)
    sin_d = np.sin(delta)
    across = dp * sin_d
    sin_d *= sin_d
    cos_d = np.sqrt(np.maximum(np.float32(1.0) - sin_d, np.float32(0.0)), out=sin_d)  # |delta| <= 90 deg
    across *= across
    ranges = dp * cos_d - np.sqrt(np.maximum(np.float32(radius * radius) - across, np.float32(0.0)))
    np.maximum(ranges, np.float32(0.0), out=ranges)
    k[k < 0] += beams
    k[k >= beams] -= beams
    flat = np.repeat(base, count)
    flat += k
    keep = ranges <= range_max
    np.minimum.at(out, flat[keep], ranges[keep])
    return out.reshape(e, n, beams)


def arena_segments(arena: Arena) -> np.ndarray:
    """The arena's obstacles a lidar sees as segments (W, 2, 2) m: the 4 sides of the bounds, then the walls."""
    x0, y0, x1, y1 = arena.bounds
    sides = [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]
    return np.array(sides + [(w.start, w.end) for w in arena.walls], dtype=np.float64)


def cast_walls(
    positions: np.ndarray,
    headings: np.ndarray,
    segments: np.ndarray,
    *,
    beams: int = SCAN_BEAMS,
    angle_min: float = 0.0,
    angle_increment: float | None = None,
    range_max: float = SCAN_RANGE_MAX,
) -> np.ndarray:
    """Ranges (E, N, beams) float32 (m, ``inf`` = no return) of beams from each robot's centre to ``segments``.

    positions: (E, N, 2) m; headings: (E, N) rad; segments: (W, 2, 2) (start, end) m.
    Beam k points at ``heading + angle_min + k * angle_increment`` (default increment
    ``2 pi / beams``, a full circle); its range is the distance to the first segment it
    crosses, if within ``range_max``.
    """
    pos = np.asarray(positions, dtype=np.float64)
    theta = np.asarray(headings, dtype=np.float64)
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    inc = TWO_PI / beams if angle_increment is None else float(angle_increment)
    angle = theta[..., None] + angle_min + inc * np.arange(beams)  # (E, N, B)
    dx, dy = np.cos(angle)[..., None], np.sin(angle)[..., None]  # (E, N, B, 1)
    a, e = seg[:, 0], seg[:, 1] - seg[:, 0]  # (W, 2)
    ox, oy = (a[:, 0] - pos[..., 0, None])[:, :, None], (a[:, 1] - pos[..., 1, None])[:, :, None]  # (E, N, 1, W)
    denom = dx * e[:, 1] - dy * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ox * e[:, 1] - oy * e[:, 0]) / denom
        s = (ox * dy - oy * dx) / denom
        hit = (denom != 0) & (t >= 0) & (s >= 0) & (s <= 1) & (t <= range_max)
    return np.where(hit, t, np.inf).min(axis=-1, initial=np.inf).astype(np.float32)


def cast_protection_scan(positions: np.ndarray, headings: np.ndarray, segments: np.ndarray, *,
                         half_angle: float, range_max: float,
                         beams: int = SCAN_BEAMS) -> tuple[np.ndarray, float, float]:
    """What the protection layer sees in the simulator: the beams (of a ``beams``-beam full-circle
    scan) within ``half_angle`` of the heading, at robots and walls, up to ``range_max``.

    Returns (ranges (E, N, K) float32 m, angle_min, angle_increment) rad.
    """
    inc = TWO_PI / beams
    k = int(np.floor(half_angle / inc + 1e-9))
    robots = cast_scan(positions, headings, beams=beams, range_max=range_max)
    cone = np.concatenate((robots[..., beams - k:], robots[..., :k + 1]), axis=-1)
    walls = cast_walls(positions, headings, segments, beams=2 * k + 1, angle_min=-k * inc, angle_increment=inc,
                       range_max=range_max)
    return np.minimum(cone, walls), -k * inc, inc
