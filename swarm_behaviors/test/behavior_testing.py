"""Helpers shared by the behaviour tests: shipped arenas and a physics-step driver."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarm_behaviors.controller import SwarmBehaviors
from swarm_robot.arena import Arena, load_arena, parse_arena
from swarm_sim_node.engine import SwarmSim

REPO = Path(__file__).resolve().parents[2]
ARENA_DIR = REPO / "ros2_ws" / "config" / "arenas"
MISSION_DIR = REPO / "ros2_ws" / "config" / "missions"
DT = 0.1


def shipped_arena(mission: str) -> Arena:
    """The mission arena of ``ros2_ws/config/arenas``."""
    return load_arena(ARENA_DIR / f"{mission}.json")


def open_arena(**fields) -> Arena:
    """An empty 4 m x 4 m arena with ``fields`` overriding keys."""
    return parse_arena({"version": 1, "mission": "test", **fields})


@dataclass
class Log:
    """Per physics step: positions (K, E, N, 2), headings (K, E, N), commands (K, E, N, 2),
    achieved speeds (K, E, N), bumper (K, E, N), behaviour codes (K, E, N) after the step's act."""

    pos: np.ndarray
    theta: np.ndarray
    cmd: np.ndarray
    speed: np.ndarray
    bumper: np.ndarray
    behavior: np.ndarray


def scene(arena: Arena, pos, theta, *, seed: int = 0) -> tuple[SwarmSim, SwarmBehaviors]:
    """A simulator with robots placed at ``pos`` (E, N, 2) / ``theta`` (E, N) and a fresh controller."""
    pos = np.asarray(pos, dtype=float)
    e, n = pos.shape[:2]
    sim = SwarmSim(arena, n_envs=e, n_robots=n, physics_dt=DT, seed=seed)
    sim.set_state(pos, np.asarray(theta, dtype=float))
    return sim, SwarmBehaviors(n_envs=e, n_robots=n, arena=arena, seed=seed)


def drive(sim: SwarmSim, ctl: SwarmBehaviors, seconds: float) -> Log:
    """Run ``seconds`` of physics steps with the controller acting every step, as the rollout does."""
    rows = []
    contact = np.zeros((sim.n_envs, sim.n_robots), dtype=bool)
    for _ in range(int(round(seconds / DT))):
        cmd = ctl.act(pos=sim.pos, theta=sim.theta, bumper=contact, dt=DT)
        behavior = ctl.behavior.copy()
        sim.set_command(cmd)
        sim.physics_step()
        contact = sim.read_bumper()
        rows.append((sim.pos.copy(), sim.theta.copy(), sim.cmd.copy(), sim.speed.copy(), contact, behavior))
    return Log(*(np.stack(col) for col in zip(*rows)))
