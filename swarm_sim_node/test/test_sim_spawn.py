"""Spawning: robots start apart, inside their zones and the arena, clear of walls; capacity is checked."""
from __future__ import annotations

import numpy as np
import pytest
from sim_testing import ARENA_DIR, min_pair_distance, open_arena, shipped_arena, wall_distance

from swarm_robot.arena import SPAWN_SPACING, ArenaError, load_arena, parse_arena
from swarm_robot.robot_model import RADIUS
from swarm_sim_node.engine import SwarmSim

TWO_ZONES = dict(
    walls=[{"start": [-1.0, -2.0], "end": [-1.0, 0.5]}],
    spawn_zones=[{"shape": "circle", "center": [-1.4, -1.2], "radius": 0.5},
                 {"shape": "rectangle", "center": [1.0, 1.0], "size": [1.0, 1.4]}],
)


def check_spawn(sim: SwarmSim) -> None:
    """Every robot body lies in one of the zones and the arena, off the walls, apart from the others."""
    arena, pos = sim.arena, sim.pos
    assert np.isfinite(pos).all()
    assert min_pair_distance(pos).min() > 2 * RADIUS
    x0, y0, x1, y1 = arena.bounds
    assert np.all(pos >= np.array([x0, y0]) + RADIUS - 1e-9) and np.all(pos <= np.array([x1, y1]) - RADIUS + 1e-9)
    in_zone = np.zeros(pos.shape[:2], dtype=bool)
    for zone in arena.spawn_zones:
        in_zone |= zone.contains(pos, margin=RADIUS - 1e-9)
    assert in_zone.all()
    for wall in arena.walls:
        assert wall_distance(pos, wall.start, wall.end).min() > RADIUS
    assert np.all(np.abs(sim.theta) <= np.pi)


@pytest.mark.parametrize("n_robots", [1, 3, 6, 9])
def test_mission_spawn_is_valid(n_robots):
    sim = SwarmSim(shipped_arena("foraging"), n_envs=200, n_robots=n_robots, seed=n_robots)
    check_spawn(sim)
    zone = sim.arena.spawn_zones[0]
    assert zone.center == (0.0, 0.0) and zone.size == (1.2, 1.2)
    for seed in range(5):
        sim.reset(seed=seed)
        check_spawn(sim)


def test_spawn_at_capacity_uses_the_lattice_and_stays_valid():
    arena = shipped_arena("dispersion")
    cap = arena.spawn_capacity()
    assert cap == 9
    sim = SwarmSim(arena, n_envs=100, n_robots=cap, seed=1)
    check_spawn(sim)
    lattice = arena.spawn_points()
    on_lattice = (np.abs(sim.pos[:, :, None] - lattice[None, None]).max(-1) < 1e-12).any(-1).all(-1)
    assert on_lattice.any()
    assert len(np.unique(sim.pos.round(6), axis=0)) > 1  # envs get different assignments


def test_spawn_in_several_zones_and_around_walls():
    arena = open_arena(**TWO_ZONES)
    sim = SwarmSim(arena, n_envs=300, n_robots=5, seed=4)
    check_spawn(sim)
    both = [zone.contains(sim.pos, margin=RADIUS - 1e-9).any() for zone in arena.spawn_zones]
    assert all(both)
    full = SwarmSim(arena, n_envs=50, n_robots=arena.spawn_capacity(), seed=2)
    check_spawn(full)


def test_overlapping_zones_do_not_count_space_twice():
    zone = {"shape": "rectangle", "center": [0.0, 0.0], "size": [1.2, 1.2]}
    single = open_arena(spawn_zones=[zone])
    doubled = open_arena(spawn_zones=[zone, dict(zone, center=[0.1, 0.0])])
    assert doubled.spawn_capacity() < 2 * single.spawn_capacity()
    pts = doubled.spawn_points()
    d = pts[:, None] - pts[None]
    dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(len(pts)) * 9
    assert dist.min() >= SPAWN_SPACING - 1e-9
    sim = SwarmSim(doubled, n_envs=50, n_robots=doubled.spawn_capacity(), seed=0)
    check_spawn(sim)


def test_too_many_robots_is_an_arena_error_naming_spawn_zones():
    arena = shipped_arena("foraging")
    with pytest.raises(ArenaError, match=r"^spawn_zones: too small for 10 robots \(they hold at most 9\)") as info:
        SwarmSim(arena, n_envs=1, n_robots=10)
    assert info.value.field == "spawn_zones"
    with pytest.raises(ArenaError, match="^spawn_zones:"):
        load_arena(ARENA_DIR / "foraging.json", n_robots=10)
    assert load_arena(ARENA_DIR / "foraging.json", n_robots=9) == arena


def test_zone_blocked_by_a_wall_is_rejected():
    data = {"version": 1, "mission": "test",
            "walls": [{"start": [-1.0, 0.0], "end": [1.0, 0.0]}],
            "spawn_zones": [{"shape": "rectangle", "center": [0.0, 0.0], "size": [0.5, 0.5]}]}
    with pytest.raises(ArenaError, match=r"^spawn_zones\[0\]: too small"):
        parse_arena(data)


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="n_envs and n_robots"):
        SwarmSim(open_arena(), n_envs=0, n_robots=3)
    with pytest.raises(ValueError, match="physics_dt"):
        SwarmSim(open_arena(), n_envs=1, n_robots=3, physics_dt=0.5, control_period=0.1)
    with pytest.raises(ValueError, match="set_state"):
        SwarmSim(open_arena(), n_envs=2, n_robots=3).set_state(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        SwarmSim(open_arena(), n_envs=1, n_robots=1).set_state(np.full((1, 1, 2), np.nan), np.zeros((1, 1)))
