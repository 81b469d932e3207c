"""Centroids of bounded Voronoi cells, batched: the geometry of the Deploy behaviour.

Each robot's cell is the set of arena points closer to it than to any other robot of
its environment (sites = robot positions), clipped to the rectangular arena. Cells
are built exactly by clipping the arena rectangle with the N - 1 bisector half-planes
(Sutherland-Hodgman on convex polygons), vectorised over environments and robots.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def voronoi_cells(sites: np.ndarray, bounds: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Bounded Voronoi cells of ``sites`` (E, N, 2) m in ``bounds`` = (xmin, ymin, xmax, ymax).

    Returns ``vertices`` (E, N, V, 2) (counter-clockwise, the first ``count`` valid) and
    ``count`` (E, N) int. Coincident sites share the same cell.
    """
    p = np.asarray(sites, dtype=np.float64)
    e, n = p.shape[:2]
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    cap = 4 + n + 1  # a convex cell gains at most one vertex per clip; one spare for round-off
    verts = np.zeros((e, n, cap, 2))
    verts[:, :, :4] = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    count = np.full((e, n), 4, dtype=np.int64)
    for shift in range(1, n):
        other = np.roll(p, -shift, axis=1)  # robot (i + shift) % n for every i
        normal = other - p
        offset = (normal * (p + other)).sum(-1) * 0.5  # keep points x with normal . x <= offset
        verts, count = _clip(verts, count, normal, offset)
    return verts, count


def _clip(verts: np.ndarray, count: np.ndarray, normal: np.ndarray, offset: np.ndarray):
    """Clip convex polygons (E, N, V, 2) with ``count`` valid vertices by ``normal . x <= offset``."""
    cap = verts.shape[2]
    k = np.arange(cap)
    valid = k < count[..., None]
    prev_idx = np.where(k == 0, count[..., None] - 1, k - 1)
    prev = np.take_along_axis(verts, prev_idx[..., None], axis=2)
    s = (verts * normal[:, :, None]).sum(-1) - offset[..., None]
    s_prev = np.take_along_axis(s, prev_idx, axis=2)
    inside = s <= 0.0
    prev_inside = s_prev <= 0.0
    cross = valid & (inside != prev_inside)
    denom = np.where(cross, s_prev - s, 1.0)
    point = prev + (verts - prev) * (s_prev / denom)[..., None]
    # each old vertex emits [crossing point if its incoming edge crosses, itself if inside]
    slots = np.stack((point, verts), axis=3).reshape(*verts.shape[:2], 2 * cap, 2)
    keep = np.stack((cross, valid & inside), axis=3).reshape(*verts.shape[:2], 2 * cap)
    order = np.argsort(~keep, axis=2, kind="stable")[..., :cap]
    new = np.take_along_axis(slots, order[..., None], axis=2)
    new_count = np.minimum(keep.sum(-1), cap)
    return new, new_count


def polygon_centroids(verts: np.ndarray, count: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Area centroids (..., 2) of polygons (..., V, 2) with ``count`` valid vertices.

    Degenerate polygons (area ~ 0) get ``fallback`` (..., 2).
    """
    cap = verts.shape[-2]
    k = np.arange(cap)
    valid = k < count[..., None]
    nxt = np.where(k + 1 < count[..., None], k + 1, 0)
    q = np.take_along_axis(verts, nxt[..., None], axis=-2)
    cross = np.where(valid, verts[..., 0] * q[..., 1] - q[..., 0] * verts[..., 1], 0.0)
    area2 = cross.sum(-1)
    cx = ((verts[..., 0] + q[..., 0]) * cross).sum(-1)
    cy = ((verts[..., 1] + q[..., 1]) * cross).sum(-1)
    ok = np.abs(area2) > 1e-12
    safe = np.where(ok, 3.0 * area2, 1.0)
    centroid = np.stack((cx / safe, cy / safe), axis=-1)
    return np.where(ok[..., None], centroid, fallback)


def voronoi_centroids(sites: np.ndarray, bounds: Sequence[float]) -> np.ndarray:
    """Centroid (E, N, 2) m of each robot's bounded Voronoi cell; sites (E, N, 2) m."""
    p = np.asarray(sites, dtype=np.float64)
    verts, count = voronoi_cells(p, bounds)
    return polygon_centroids(verts, count, p)
