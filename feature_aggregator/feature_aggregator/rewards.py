"""Mission rewards per control step, batched over envs.

Inputs are the feature vectors of :class:`feature_aggregator.features.SwarmFeatures`
(``(E, 23)``; mean speed and grouping are read from them, never recomputed) and, for
foraging, the robots' ground colours ``(E, N)``. Rewards are ``(E,)`` float64.

================== ====================================================================
mission            reward per control step
================== ====================================================================
standing_still     ``-v``  (v = average speed feature, m/s)
full_speed         ``v``
controlled_speed   ``-|target_speed - v|``, ``target_speed`` = 0.1 m/s by default
                   (the paper drops the minus; it is a penalty)
aggregation        ``1 / max(g, grouping_floor)``  (g = grouping feature, m)
dispersion         ``-1 / max(g, grouping_floor)``
foraging           ``item_reward`` (10) x (pick-ups + deliveries in this step)
================== ====================================================================

``grouping_floor`` defaults to the robot radius, 0.17 m: two robots cannot be closer
than two radii, so a mean distance to the centroid below one radius only arises from
degenerate input (e.g. every robot at the same point) and would make the reward
explode; with the floor the aggregation reward is at most 1 / 0.17 ~ 5.9.

Foraging (classic foraging: pick up at the source, deliver to the nest). The nest is
the white patch and the source the black patch; a robot's zone is the ground colour it
stands on at the step. Every robot carries at most one (virtual) item, and nobody
carries one after a reset. At each step an empty robot on the source picks up an item
(+10) and a loaded robot on the nest delivers it (+10); a loaded robot on the source
and an empty robot on the nest do nothing. So a robot that stays on the source picks
up once, and must visit the nest before it can score again. A robot that starts an
episode on the source picks up at the first step. (The paper's text says items are
collected from the nest and deposited at the source; only the names differ, the swap
is a keyword: ``nest_color`` / ``source_color``.)
"""
from __future__ import annotations

import numpy as np

from swarm_robot.batch import env_mask_array
from swarm_robot.missions import MISSIONS
from swarm_robot.robot_model import BLACK, RADIUS, WHITE

from .features import AVERAGE_SPEED, GROUPING

REWARD_FORMULAS = {
    "standing_still": "-mean_v",
    "full_speed": "mean_v",
    "controlled_speed": "-abs(target_speed - mean_v)",
    "aggregation": "1 / max(grouping, grouping_floor)",
    "dispersion": "-1 / max(grouping, grouping_floor)",
    "foraging": "item_reward * (pick_ups + deliveries)",
}
"""Human-readable reward of each mission (for logs, plots and the README)."""

TARGET_SPEED = 0.1
"""Default target speed of controlled_speed (m/s)."""
GROUPING_FLOOR = RADIUS
"""Default floor of the grouping in aggregation/dispersion (m): the robot radius."""
ITEM_REWARD = 10.0
"""Reward per item picked up or delivered in foraging."""


def _check_mission(mission: str) -> str:
    if mission not in MISSIONS:
        raise ValueError(f"unknown mission {mission!r}; expected one of {MISSIONS}")
    return mission


def feature_reward(
    mission: str,
    features: np.ndarray,
    *,
    target_speed: float = TARGET_SPEED,
    grouping_floor: float = GROUPING_FLOOR,
) -> np.ndarray:
    """Reward of a stateless mission (all but foraging) from features ``(..., 23)`` -> ``(...,)``.

    Pure; usable on recorded features (e.g. a whole trajectory at once).
    """
    _check_mission(mission)
    f = np.asarray(features, dtype=np.float64)
    v = f[..., AVERAGE_SPEED]
    if mission == "standing_still":
        return -v
    if mission == "full_speed":
        return v.copy()
    if mission == "controlled_speed":
        return -np.abs(target_speed - v)
    g = np.maximum(f[..., GROUPING], grouping_floor)
    if mission == "aggregation":
        return 1.0 / g
    if mission == "dispersion":
        return -1.0 / g
    raise ValueError("foraging has state; use MissionReward")


class MissionReward:
    """Per-step reward of one mission for E envs of N robots.

    ``step`` returns the ``(E,)`` reward of the step just taken. Foraging state:
    ``carrying`` (E, N) bool, and the cumulative ``picked_up`` / ``delivered``
    (E,) int64 counts of the episode; all reset by :meth:`reset`.
    """

    def __init__(
        self,
        *,
        mission: str,
        n_envs: int,
        n_robots: int,
        target_speed: float = TARGET_SPEED,
        grouping_floor: float = GROUPING_FLOOR,
        nest_color: int = WHITE,
        source_color: int = BLACK,
        item_reward: float = ITEM_REWARD,
    ) -> None:
        self.mission = _check_mission(mission)
        self.n_envs = int(n_envs)
        self.n_robots = int(n_robots)
        if self.n_envs < 1 or self.n_robots < 1:
            raise ValueError("n_envs and n_robots must be >= 1")
        if grouping_floor <= 0:
            raise ValueError("grouping_floor must be > 0")
        if nest_color == source_color:
            raise ValueError("nest and source must have different colours")
        self.target_speed = float(target_speed)
        self.grouping_floor = float(grouping_floor)
        self.nest_color = int(nest_color)
        self.source_color = int(source_color)
        self.item_reward = float(item_reward)
        self.carrying = np.zeros((self.n_envs, self.n_robots), dtype=bool)
        self.picked_up = np.zeros(self.n_envs, dtype=np.int64)
        self.delivered = np.zeros(self.n_envs, dtype=np.int64)

    def reset(self, env_mask=None) -> None:
        """Start a new episode in the selected envs ((E,) bool or indices; all if None)."""
        m = env_mask_array(env_mask, self.n_envs)
        self.carrying[m] = False
        self.picked_up[m] = 0
        self.delivered[m] = 0

    def step(self, *, features: np.ndarray, positions: np.ndarray | None = None,
             colors: np.ndarray | None = None) -> np.ndarray:
        """Reward of this control step, ``(E,)`` float64.

        features: (E, 23) from ``SwarmFeatures.update`` of this step; positions:
        (E, N, 2) m, accepted for a uniform call but unused by the six missions;
        colors: (E, N) ground colour codes, required for foraging.
        """
        f = np.asarray(features, dtype=np.float64)
        if f.ndim != 2 or f.shape[0] != self.n_envs:
            raise ValueError(f"features must be shaped ({self.n_envs}, n_features), got {f.shape}")
        if self.mission != "foraging":
            return feature_reward(
                self.mission, f, target_speed=self.target_speed, grouping_floor=self.grouping_floor
            )
        if colors is None:
            raise ValueError("foraging needs the robots' ground colours")
        col = np.asarray(colors)
        if col.shape != (self.n_envs, self.n_robots):
            raise ValueError(f"colors must be shaped ({self.n_envs}, {self.n_robots}), got {col.shape}")
        pick = ~self.carrying & (col == self.source_color)
        deliver = self.carrying & (col == self.nest_color)
        self.carrying = (self.carrying | pick) & ~deliver
        n_pick = pick.sum(axis=1)
        n_deliver = deliver.sum(axis=1)
        self.picked_up += n_pick
        self.delivered += n_deliver
        return self.item_reward * (n_pick + n_deliver).astype(np.float64)
