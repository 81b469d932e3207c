"""The robot's sensor model: the 5 lidar sectors and the ground colour of the local observation.

One implementation for the simulator and the real robot. :class:`SectorLidar` reads the sectors
from the other robots' positions (the simulator's lidar, which sees only robots; the controller's
``lidar_source:=mocap`` runs it on motion-capture poses), :func:`sectors_from_scan` from any
``sensor_msgs/LaserScan``, and :class:`GroundSensor` looks up the arena's patch under a point
(the simulator's ground sensor and a real robot's virtual one).

Sector k holds bearings ``[k, k + 1) * 72 deg`` counter-clockwise from the heading: front-left,
left, back, right, front-right; a bearing exactly on a boundary belongs to the sector it opens.
Readings are metres to the nearest other body's surface, capped at ``LIDAR_RANGE`` (2 m).
"""
from __future__ import annotations

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.robot_model import GRAY, LIDAR_RANGE, N_SECTORS, RADIUS, SECTOR_WIDTH

TWO_PI = 2.0 * np.pi
HIDE = np.float32(4 * LIDAR_RANGE)
"""Added to the range of robots outside a sector so they never win its minimum."""
CAP32 = np.float32(LIDAR_RANGE)
LARGE_BATCH = 256
"""From this many environments on, the sector lidar loops over sectors instead of broadcasting them."""


def pairwise_offsets(x: np.ndarray, y: np.ndarray, diag_inf: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """dx, dy (N,N,E) = position of i minus position of j, and squared distance (inf on the diagonal).

    ``x``, ``y`` are (N,E) metres; ``diag_inf`` (N,N,1), inf on the diagonal and 0 elsewhere, is
    added for small batches when given (faster than assigning the diagonal).
    """
    dx = x[:, None] - x[None]
    dy = y[:, None] - y[None]
    d2 = dx * dx
    d2 += dy * dy
    if diag_inf is not None and x.shape[1] < LARGE_BATCH:
        d2 += diag_inf
    else:
        diag = np.arange(x.shape[0])
        d2[diag, diag] = np.inf
    return dx, dy, d2


class SectorLidar:
    """Nearest-robot range per sector from the robots' relative positions (robots-first layout)."""

    def __init__(self) -> None:
        bounds = np.arange(1, N_SECTORS) * SECTOR_WIDTH  # the boundary at 0 deg needs no test
        self._sector_cos = np.cos(bounds).reshape(-1, 1, 1, 1)
        self._sector_sin = np.sin(bounds).reshape(-1, 1, 1, 1)
        self._sector_ids = np.arange(N_SECTORS, dtype=np.int8).reshape(-1, 1, 1, 1)

    def from_pairs(self, dx: np.ndarray, dy: np.ndarray, d2: np.ndarray, cos: np.ndarray, sin: np.ndarray
                   ) -> np.ndarray:
        """Sector readings (5,N,E) float32 m from :func:`pairwise_offsets` (N,N,E) and the headings'
        cosines and sines (N,E); the sector is found from half-plane tests, not atan2."""
        n, _, e = dx.shape
        if n == 1:
            return np.full((N_SECTORS, 1, e), LIDAR_RANGE, dtype=np.float32)
        # float32 from here: min and rounding commute, and observations are float32 anyway
        rng = (np.sqrt(d2) - RADIUS).astype(np.float32)
        c, s = cos[:, None], sin[:, None]
        behind = dx * c + dy * s  # minus robot j's coordinates in robot i's frame
        right = dy * c - dx * s
        # past boundary k (at 72k deg) iff sin(bearing - 72k) >= 0; the loop below is the
        # same arithmetic as the batched form, split so that large batches stay in cache
        if e < LARGE_BATCH:
            past = (right[None] * self._sector_cos <= behind[None] * self._sector_sin).view(np.int8)
            sector = np.where(right <= 0, past[0] + past[1], past[2] + past[3] + 2)
            return np.minimum((rng + (sector[None] != self._sector_ids) * HIDE).min(2), CAP32)
        past = [(right * bc <= behind * bs).view(np.int8)
                for bc, bs in zip(self._sector_cos.flat, self._sector_sin.flat)]
        upper = past[0] + past[1]
        sector = upper + (right > 0).view(np.int8) * (past[2] + past[3] + 2 - upper)
        out = np.empty((N_SECTORS, n, e), dtype=np.float32)
        for k in range(N_SECTORS):
            out[k] = (rng + (sector != k) * HIDE).min(1)
        np.minimum(out, CAP32, out=out)
        return out

    def of_poses(self, pos: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Sector readings (N,5) float32 m of N robots from positions (N,2) m and headings (N,) rad;
        the headings' cosines and sines in float32, as the simulator computes them."""
        pos, theta32 = np.asarray(pos, dtype=float), np.asarray(theta, dtype=np.float32)
        x, y = pos[:, 0, None], pos[:, 1, None]
        cos, sin = np.cos(theta32).astype(float)[:, None], np.sin(theta32).astype(float)[:, None]
        return self.from_pairs(*pairwise_offsets(x, y), cos, sin)[:, :, 0].T


class GroundSensor:
    """The ground colour code under points of ``arena``: the last patch containing a point wins
    (edges inclusive), gray elsewhere."""

    def __init__(self, arena: Arena) -> None:
        self._patches = arena.patch_arrays()
        self._empty = not arena.patches

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Colour codes (same shape as ``x``) uint8 of the points (``x``, ``y``) metres."""
        p = self._patches
        out = np.full(np.shape(x), GRAY, dtype=np.uint8)
        if self._empty:
            return out
        for (cx, cy), (hx, hy), r, circle, code in zip(p["center"], p["half"], p["radius"], p["is_circle"], p["code"]):
            dx, dy = x - cx, y - cy
            inside = (dx * dx + dy * dy <= r * r) if circle else ((np.abs(dx) <= hx) & (np.abs(dy) <= hy))
            out[inside] = code  # later patches paint over earlier ones
        return out


def sectors_from_scan(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_max: float,
    *,
    range_min: float = 0.0,
) -> np.ndarray:
    """The 5 lidar sector readings (..., 5) float32 (m) from scan ranges (..., beams).

    Beam k is at ``angle_min + k * angle_increment`` rad counter-clockwise from the
    heading; sector s holds bearings in ``[s, s + 1) * 72 deg`` (front-left, left,
    back, right, front-right). A return counts if it is finite and in
    ``(range_min, range_max]``; NaN, inf, 0 and out-of-range readings mean "nothing
    seen".

    Each sector reads the nearest *object* whose bearing lies in it, capped at
    ``LIDAR_RANGE`` (2 m, also the reading of a sector with no object). An object's
    bearing is that of its nearest beam, found as a local minimum of the range
    profile (a return no farther than the previous beam and nearer than the next;
    the profile wraps around when the scan covers the full circle). For a round
    robot body the nearest beam is the one closest to its centre, so this is the
    observation of the simulator (``SwarmSim.lidar()``: nearest robot per sector by
    the bearing of its centre), not merely the nearest return per sector: a robot
    straddling a sector boundary counts once, in its centre's sector. Pure; the same
    function serves the simulator's scan and a real robot's.
    """
    r = np.asarray(ranges, dtype=np.float32)
    if r.ndim < 1 or r.shape[-1] < 1:
        raise ValueError(f"ranges must be shaped (..., beams) with beams >= 1, got {r.shape}")
    if not (np.isfinite(angle_min) and np.isfinite(angle_increment) and angle_increment != 0):
        raise ValueError(f"angle_min and angle_increment must be finite and the increment non-zero, "
                         f"got {angle_min}, {angle_increment}")
    beams = r.shape[-1]
    bearing = angle_min + angle_increment * np.arange(beams)
    bearing -= TWO_PI * np.floor(bearing / TWO_PI)
    sector = np.minimum((bearing / SECTOR_WIDTH + 1e-9).astype(np.int64), N_SECTORS - 1)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r > range_min) & (r <= range_max)
    r = np.where(valid, r, np.float32(np.inf))
    full_circle = abs(abs(angle_increment) * beams - TWO_PI) < abs(angle_increment) / 2
    pad = np.full_like(r[..., :1], np.inf)
    prev = np.concatenate((r[..., -1:] if full_circle else pad, r[..., :-1]), axis=-1)
    nxt = np.concatenate((r[..., 1:], r[..., :1] if full_circle else pad), axis=-1)
    r = np.where((r <= prev) & (r < nxt), r, np.float32(np.inf))
    out = np.empty(r.shape[:-1] + (N_SECTORS,), dtype=np.float32)
    for s in range(N_SECTORS):
        cols = sector == s
        out[..., s] = r[..., cols].min(axis=-1) if cols.any() else np.inf
    return np.minimum(out, np.float32(LIDAR_RANGE))
