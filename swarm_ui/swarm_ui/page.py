"""What a page is told when it connects: the ``hello`` message, everything the page would otherwise hard-code.

Pure (no rclpy). The page draws and checks nothing from constants of its own: the robot
radius, the behaviour names (by code) and which of them take a target, the speed cap, the
colours, the feature labels and the units of a scene all come from :func:`hello`, the
first message on every WebSocket, so a change here (or in :mod:`swarm_robot.robot_model`,
:mod:`swarm_behaviors.commands`) reaches the page without touching its JavaScript.
"""
from __future__ import annotations

from typing import Any

from feature_aggregator.features import FEATURE_LABELS
from swarm_behaviors.commands import BEHAVIORS, TARGETED
from swarm_robot.robot_model import RADIUS, V_MAX
from swarm_ui.scene import MILLI

BEHAVIOR_COLORS = {"stop": "#d62728", "random": "#1f77b4", "come": "#2ca02c", "leave": "#ff7f0e",
                   "deploy": "#9467bd", "unknown": "#7f7f7f"}
"""Colour (hex RGB) of each behaviour, for robots and beacons (the page and the markers)."""
PATCH_COLORS = {"white": "#f4f4f4", "black": "#222222"}
"""Colour (hex RGB) of each patch colour an arena may use (the page's builder offers these)."""


def hello(*, client: int, n_robots: int, url: str) -> dict[str, Any]:
    """The first message a page receives.

    Fields: ``type`` ("hello"), ``client`` (this page's id, in its command ids), ``url``,
    ``robots`` (N), ``robot_radius`` (m, drawn and used to pick robots by click),
    ``max_speed`` (m/s, the largest ``max_speed`` of a command), ``behaviors`` (names; a
    scene's ``b`` codes index it), ``targeted`` (behaviours that need a clicked target),
    ``colors`` (by behaviour name, plus ``unknown``), ``patch_colors`` (by patch colour),
    ``feature_labels`` (the 23 names of a scene's ``features``), ``scene_scale`` (a scene's
    ``x``, ``y``, ``tx``, ``ty``, ``trail`` are in 1/scene_scale m and ``th`` in 1/scene_scale rad).
    """
    return {"type": "hello", "client": client, "url": url, "robots": n_robots, "robot_radius": RADIUS,
            "max_speed": V_MAX, "behaviors": list(BEHAVIORS), "targeted": [b for b in BEHAVIORS if b in TARGETED],
            "colors": dict(BEHAVIOR_COLORS), "patch_colors": dict(PATCH_COLORS),
            "feature_labels": list(FEATURE_LABELS), "scene_scale": int(MILLI)}
