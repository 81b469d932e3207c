"""The 23 swarm-level features of the paper, computed incrementally and batched.

Units: metres, seconds, m/s. Arrays are shaped ``(envs, robots, ...)``: E parallel
environments of N robots each. Everything is plain numpy and vectorised over envs
and robots (no Python loops), so the trainer can run thousands of envs in-process
and the ROS node runs the same code with E = 1.

Feature vector (``FEATURE_LABELS``, float64, not normalised):

====== ========================= ==================================================
index  label                     meaning
====== ========================= ==================================================
0      ``average_speed``         mean over robots of ``|v_i|`` (m/s)
1      ``grouping``              mean Euclidean distance of the robots to the swarm
                                 centroid (m), see :func:`grouping`
2..17  ``coverage_c{col}_r{row}`` seconds since a robot centre was last in cell
                                 (col, row), see :func:`cell_index`
18     ``visits_white_white``    cumulative count of patch entries by
19     ``visits_white_black``    (previous patch colour, new patch colour),
20     ``visits_black_white``    summed over robots
21     ``visits_black_black``
22     ``color_travel_time``     mean time (s) between leaving a patch and entering
                                 the next one, over all completed transitions
====== ========================= ==================================================

Coverage grid: the arena ``bounds = (xmin, ymin, xmax, ymax)`` (default
``(-2, -2, 2, 2)``) is cut into ``grid = (cols, rows)`` cells (default 4 x 4 of 1 m).
Column ``col`` comes from x, row ``row`` from y; with the defaults cell
``(col, row)`` covers ``x in [-2 + col, -1 + col)``, ``y in [-2 + row, -1 + row)``
(the last column/row also includes x = 2 / y = 2). The cell's index, and its
position in the coverage block of the feature vector, is ``row * cols + col``; so
``coverage_c0_r0`` is the cell at the lower-left corner (x, y in [-2, -1)),
``coverage_c3_r0`` the lower-right one and ``coverage_c0_r1`` the cell above
``coverage_c0_r0``. Positions outside the bounds count in the nearest edge cell;
non-finite positions occupy no cell.

Exact semantics of :class:`SwarmFeatures` (time = sum of the ``dt`` passed to
``update`` since the env's last reset; "at an update" means the samples of that
call; nothing happens between updates):

* Coverage: at reset every cell is 0. Each update first adds ``dt`` to every cell
  and then sets the cells holding a robot centre to 0. The first update after a
  reset adds its ``dt`` too (``dt = 0`` is allowed, e.g. for the reset state).
* Patches are the white and black ground colours; gray and any unknown code are
  "no patch". The first update after a reset is the robots' initial state: a robot
  that starts on a patch has *not* entered it, but that patch is its last patch
  (and leaving it later starts a travel). A robot starting on gray has no last
  patch.
* A robot *enters* a patch at an update when its colour there is white/black and
  differs from its colour at the previous update (gray -> white enters white;
  white -> black directly enters black). If the robot has a last patch, the entry
  increments counter (last patch colour, new colour) and completes one transition;
  the first patch a robot enters with no last patch is not counted. The robot's
  last patch becomes the new colour. Counters are cumulative over the episode.
* A robot *leaves* a patch at the first update at which its colour differs from the
  patch colour it had at the previous update; that update's time is the leave
  time. The travel time of a transition is (entry time - leave time), so a direct
  white -> black change travels 0 s. ``color_travel_time`` is the sum of travel
  times of all completed transitions of the env's robots divided by their number
  (= the sum of the four counters), and 0 while no transition has completed.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm_robot.batch import env_mask_array
from swarm_robot.robot_model import ARENA_HALF, BLACK, GRAY, WHITE

BOUNDS = (-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF)
"""Default coverage bounds ``(xmin, ymin, xmax, ymax)`` in metres: the arena."""
GRID = (4, 4)
"""Default coverage grid ``(cols, rows)``: 4 x 4 cells of 1 m."""

PATCH_COLORS = (WHITE, BLACK)
"""Ground colour codes that are patches; gray (and any other code) is not."""
COLOR_PAIRS = ((WHITE, WHITE), (WHITE, BLACK), (BLACK, WHITE), (BLACK, BLACK))
"""(previous patch, new patch) of the four visit counters, in feature order."""
_PATCH_NAMES = {WHITE: "white", BLACK: "black"}


def coverage_labels(grid: Sequence[int] = GRID) -> tuple[str, ...]:
    """Labels ``coverage_c{col}_r{row}`` of the coverage cells, in cell-index order ``row * cols + col``."""
    cols, rows = (int(g) for g in grid)
    return tuple(f"coverage_c{col}_r{row}" for row in range(rows) for col in range(cols))


def feature_labels(grid: Sequence[int] = GRID) -> tuple[str, ...]:
    """Labels of the feature vector for a coverage grid ``(cols, rows)``; 23 for the default 4 x 4."""
    visits = tuple(f"visits_{_PATCH_NAMES[a]}_{_PATCH_NAMES[b]}" for a, b in COLOR_PAIRS)
    return ("average_speed", "grouping", *coverage_labels(grid), *visits, "color_travel_time")


FEATURE_LABELS = feature_labels(GRID)
"""The 23 feature names in order (default 4 x 4 grid)."""
N_FEATURES = len(FEATURE_LABELS)
assert N_FEATURES == 23

# Indices into the (default-grid) feature vector.
AVERAGE_SPEED = 0
GROUPING = 1
COVERAGE = slice(2, 2 + GRID[0] * GRID[1])
"""Slice of the 16 coverage cells (cell index = position in this block)."""
VISITS = slice(COVERAGE.stop, COVERAGE.stop + 4)
"""Slice of the four visit counters, in ``COLOR_PAIRS`` order."""
VISITS_WHITE_WHITE, VISITS_WHITE_BLACK, VISITS_BLACK_WHITE, VISITS_BLACK_BLACK = range(VISITS.start, VISITS.stop)
COLOR_TRAVEL_TIME = VISITS.stop
assert COLOR_TRAVEL_TIME == N_FEATURES - 1
assert FEATURE_LABELS[VISITS_BLACK_WHITE] == "visits_black_white"
FEATURE_GROUPS = {"speed": (AVERAGE_SPEED,), "grouping": (GROUPING,),
                  "coverage": tuple(range(COVERAGE.start, COVERAGE.stop)),
                  "visits": tuple(range(VISITS.start, VISITS.stop)), "travel": (COLOR_TRAVEL_TIME,)}
"""Feature indices of each group of the paper's features (for ablations and per-group distances)."""

_NONE = -1  # "no colour": before the first update / no last patch


def cell_index(
    positions: np.ndarray,
    *,
    bounds: Sequence[float] = BOUNDS,
    grid: Sequence[int] = GRID,
) -> np.ndarray:
    """Coverage cell of each position: ``(..., 2)`` metres -> ``(...,)`` int64.

    The index is ``row * cols + col`` with ``col = floor((x - xmin) / cell_width)``
    and ``row = floor((y - ymin) / cell_height)``, clipped to the grid (so x = xmax
    is in the last column and points outside the bounds count in the nearest edge
    cell). Non-finite positions give -1 (no cell).
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.shape[-1:] != (2,):
        raise ValueError(f"positions must be shaped (..., 2), got {p.shape}")
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    cols, rows = (int(g) for g in grid)
    finite = np.isfinite(p).all(axis=-1)
    x = np.where(finite, p[..., 0], xmin)
    y = np.where(finite, p[..., 1], ymin)
    col = np.clip(np.floor((x - xmin) / ((xmax - xmin) / cols)), 0, cols - 1).astype(np.int64)
    row = np.clip(np.floor((y - ymin) / ((ymax - ymin) / rows)), 0, rows - 1).astype(np.int64)
    return np.where(finite, row * cols + col, -1)


def grouping(positions: np.ndarray) -> np.ndarray:
    """Mean Euclidean distance (m) of the robots to their centroid: ``(..., N, 2)`` -> ``(...,)``."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim < 2 or p.shape[-1] != 2:
        raise ValueError(f"positions must be shaped (..., N, 2), got {p.shape}")
    centroid = p.mean(axis=-2, keepdims=True)
    return np.linalg.norm(p - centroid, axis=-1).mean(axis=-1)


def average_speed(speeds: np.ndarray) -> np.ndarray:
    """Mean of ``|v_i|`` (m/s) over robots: ``(..., N)`` -> ``(...,)``."""
    return np.abs(np.asarray(speeds, dtype=np.float64)).mean(axis=-1)


class SwarmFeatures:
    """Incremental, batched computer of the swarm-level features.

    Call :meth:`update` once per control step with the current state of every env;
    it returns the ``(E, n_features)`` float64 features after that step (23 with the
    default grid). The exact semantics are in the module docstring.

    Public state (read-only by convention; all reset per env by :meth:`reset`):

    * ``time`` (E,) s: sum of dts since the env's reset;
    * ``coverage`` (E, cols * rows) s: seconds since each cell was last occupied;
    * ``visits`` (E, 4) int64: entry counters in ``COLOR_PAIRS`` order;
    * ``travel_time_sum`` (E,) s: summed travel time of completed transitions;
    * ``last_patch`` (E, N) int16: colour of each robot's last patch, -1 for none;
    * ``features`` (E, n_features): the result of the last update (zeros after reset).
    """

    def __init__(
        self,
        *,
        n_envs: int,
        n_robots: int,
        bounds: Sequence[float] = BOUNDS,
        grid: Sequence[int] = GRID,
    ) -> None:
        self.n_envs = int(n_envs)
        self.n_robots = int(n_robots)
        if self.n_envs < 1 or self.n_robots < 1:
            raise ValueError("n_envs and n_robots must be >= 1")
        self.bounds = tuple(float(b) for b in bounds)
        if len(self.bounds) != 4 or not (self.bounds[2] > self.bounds[0] and self.bounds[3] > self.bounds[1]):
            raise ValueError(f"bounds must be (xmin, ymin, xmax, ymax) with max > min, got {bounds}")
        self.grid = tuple(int(g) for g in grid)
        if len(self.grid) != 2 or min(self.grid) < 1:
            raise ValueError(f"grid must be (cols, rows) >= 1, got {grid}")
        self.n_cells = self.grid[0] * self.grid[1]
        self.labels = feature_labels(self.grid)
        self.n_features = len(self.labels)

        e, n = self.n_envs, self.n_robots
        self.time = np.zeros(e)
        self.coverage = np.zeros((e, self.n_cells))
        self.visits = np.zeros((e, 4), dtype=np.int64)
        self.travel_time_sum = np.zeros(e)
        self.last_patch = np.full((e, n), _NONE, dtype=np.int16)
        self._prev_color = np.full((e, n), _NONE, dtype=np.int16)  # colour at the previous update
        self._leave_time = np.zeros((e, n))  # time the robot last left a patch
        self.features = np.zeros((e, self.n_features))
        self._env_rows = np.arange(e)[:, None]

    def reset(self, env_mask=None) -> None:
        """Start a new episode in the selected envs (all if ``env_mask`` is None).

        ``env_mask``: (E,) bool or env indices. Coverage cells, counters and time
        become 0; the next update of those envs is their robots' initial colour state.
        """
        m = env_mask_array(env_mask, self.n_envs)
        self.time[m] = 0.0
        self.coverage[m] = 0.0
        self.visits[m] = 0
        self.travel_time_sum[m] = 0.0
        self.last_patch[m] = _NONE
        self._prev_color[m] = _NONE
        self._leave_time[m] = 0.0
        self.features[m] = 0.0

    def update(self, *, positions: np.ndarray, speeds: np.ndarray, colors: np.ndarray, dt) -> np.ndarray:
        """Advance every env by one step and return its features.

        positions: (E, N, 2) m; speeds: (E, N) m/s (sign ignored); colors: (E, N)
        ground colour codes (GRAY, WHITE, BLACK; other codes count as gray);
        dt: seconds since the previous update, a float or (E,) (>= 0; 0 is allowed).
        Returns a new (E, n_features) float64 array (also kept as ``self.features``).
        """
        e, n = self.n_envs, self.n_robots
        pos = np.asarray(positions, dtype=np.float64)
        spd = np.asarray(speeds, dtype=np.float64)
        col = np.asarray(colors)
        if pos.shape != (e, n, 2):
            raise ValueError(f"positions must be shaped ({e}, {n}, 2), got {pos.shape}")
        if spd.shape != (e, n) or col.shape != (e, n):
            raise ValueError(f"speeds and colors must be shaped ({e}, {n}), got {spd.shape} and {col.shape}")
        dt = np.broadcast_to(np.asarray(dt, dtype=np.float64), (e,))
        if not (np.isfinite(dt).all() and (dt >= 0).all()):
            raise ValueError("dt must be finite and >= 0")

        self.time += dt
        now = self.time[:, None]

        # Coverage: age every cell, then clear the occupied ones.
        self.coverage += dt[:, None]
        cells = cell_index(pos, bounds=self.bounds, grid=self.grid)
        inside = cells >= 0
        self.coverage[np.broadcast_to(self._env_rows, (e, n))[inside], cells[inside]] = 0.0

        # Colour patches.
        col = col.astype(np.int16)
        on_patch = (col == WHITE) | (col == BLACK)
        col = np.where(on_patch, col, np.int16(GRAY))
        prev = self._prev_color
        changed = (prev != _NONE) & (col != prev)
        left = changed & ((prev == WHITE) | (prev == BLACK))
        self._leave_time = np.where(left, now, self._leave_time)
        counted = changed & on_patch & (self.last_patch != _NONE)
        if counted.any():
            pair = (self.last_patch == BLACK) * 2 + (col == BLACK)
            flat = (self._env_rows * 4 + pair)[counted]
            self.visits += np.bincount(flat, minlength=e * 4).reshape(e, 4)
            self.travel_time_sum += np.where(counted, now - self._leave_time, 0.0).sum(axis=1)
        self.last_patch = np.where(on_patch, col, self.last_patch)
        self._prev_color = col

        n_transitions = self.visits.sum(axis=1)
        out = np.empty((e, self.n_features))
        out[:, AVERAGE_SPEED] = average_speed(spd)
        out[:, GROUPING] = grouping(pos)
        out[:, 2 : 2 + self.n_cells] = self.coverage
        out[:, 2 + self.n_cells : 6 + self.n_cells] = self.visits
        out[:, -1] = np.divide(
            self.travel_time_sum, n_transitions, out=np.zeros(e), where=n_transitions > 0
        )
        self.features = out
        return out
