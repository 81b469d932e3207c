"""Physics invariants under random driving, and the collision response on hand-built scenes."""
from __future__ import annotations

import numpy as np
import pytest
from sim_testing import crosses, min_pair_distance, open_arena, shipped_arena, wall_distance

from swarm_robot.robot_model import RADIUS, V_MAX, W_MAX
from swarm_sim_node.engine import SwarmSim


def random_commands(rng: np.random.Generator, sim: SwarmSim) -> np.ndarray:
    """Commands (E,N,2): over-limit and reverse values, NaN/inf, and robots steering into the crowd."""
    e, n = sim.n_envs, sim.n_robots
    cmd = rng.uniform((-0.2, -2 * W_MAX), (2 * V_MAX, 2 * W_MAX), size=(e, n, 2))
    # a third of the robots head for their env's centroid at full speed, which builds jams
    seek = rng.random((e, n)) < 0.35
    pos, theta = sim.pos, sim.theta
    to_c = pos.mean(axis=1, keepdims=True) - pos
    err = np.arctan2(to_c[..., 1], to_c[..., 0]) - theta
    cmd[..., 0] = np.where(seek, V_MAX, cmd[..., 0])
    cmd[..., 1] = np.where(seek, 3.0 * np.sin(err), cmd[..., 1])
    bad = rng.random((e, n, 2)) < 0.03
    cmd[bad] = rng.choice([np.nan, np.inf, -np.inf], size=int(bad.sum()))
    return cmd


def drive_randomly(arena, *, n_envs: int, n_robots: int, steps: int, seed: int) -> dict[str, int]:
    """Run ``steps`` physics steps of random commands, checking every invariant after each step.

    Returns counters of the events the run went through, so a caller can tell the run
    actually exercised contacts (robots, outer walls, interior walls) and bad commands.
    """
    sim = SwarmSim(arena, n_envs=n_envs, n_robots=n_robots, seed=seed)
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = arena.bounds
    lo, hi = np.array([x0, y0]) + RADIUS - 1e-9, np.array([x1, y1]) - RADIUS + 1e-9
    seen = dict(robot_contacts=0, bound_contacts=0, wall_contacts=0, bad_commands=0, bumps=0, resets=0)
    resample = 0
    for t in range(steps):
        if t == resample:
            if rng.random() < 0.05:
                sim.reset(env_mask=rng.random(n_envs) < 0.5)
                seen["resets"] += 1
            cmd = random_commands(rng, sim)
            seen["bad_commands"] += int((~np.isfinite(cmd)).any(-1).sum())
            sim.set_command(cmd)
            assert np.all(sim.cmd[..., 0] >= 0) and np.all(sim.cmd[..., 0] <= V_MAX)
            assert np.all(np.abs(sim.cmd[..., 1]) <= W_MAX)
            resample = t + int(rng.integers(1, 15))
        old = sim.pos.copy()
        sim.physics_step()
        pos = sim.pos
        assert np.isfinite(pos).all() and np.isfinite(sim.theta).all(), f"step {t}: non-finite state"
        gap = min_pair_distance(pos)
        assert gap.min() >= 2 * RADIUS - 1e-6, f"step {t}: robots overlap (centre distance {gap.min()})"
        assert np.all(pos >= lo) and np.all(pos <= hi), f"step {t}: a robot left the arena"
        for wall in arena.walls:
            dist = wall_distance(pos, wall.start, wall.end)
            assert dist.min() >= RADIUS - 1e-6, f"step {t}: a robot penetrates {wall}"
            assert not crosses(old, pos, wall.start, wall.end).any(), f"step {t}: a robot crossed {wall}"
            seen["wall_contacts"] += int((dist < RADIUS + 1e-6).sum())
        speed = sim.speed
        assert np.all(speed >= 0) and np.all(speed <= V_MAX), f"step {t}: speed {speed.min()}..{speed.max()}"
        moved = np.hypot(*(pos - old).transpose(2, 0, 1))
        assert np.all(speed <= moved / sim.physics_dt + 1e-6), f"step {t}: speed above the distance covered"
        seen["robot_contacts"] += int((gap < 2 * RADIUS + 1e-6).sum())
        seen["bound_contacts"] += int(((pos <= lo + 1e-6) | (pos >= hi - 1e-6)).any(-1).sum())
        seen["bumps"] += int(sim.read_bumper().sum())
    return seen


def check_random_driving(arena_name: str, *, n_envs: int, steps: int) -> None:
    arena = open_arena() if arena_name == "empty" else shipped_arena("walls_demo")
    seen = drive_randomly(arena, n_envs=n_envs, n_robots=9, steps=steps, seed=11)
    assert seen["robot_contacts"] > 100 and seen["bound_contacts"] > 100 and seen["bumps"] > 100
    assert seen["bad_commands"] > 100 and seen["resets"] > 0
    if arena.walls:
        assert seen["wall_contacts"] > 100


@pytest.mark.parametrize("arena_name", ["empty", "walls_demo"])
def test_random_driving_keeps_every_invariant(arena_name):
    """10,000 env-steps: 10 envs x 1,000 physics steps, every invariant checked after each step."""
    check_random_driving(arena_name, n_envs=10, steps=1_000)


@pytest.mark.slow
@pytest.mark.parametrize("arena_name", ["empty", "walls_demo"])
def test_long_random_driving_keeps_every_invariant(arena_name):
    """10,000 consecutive physics steps in each of 6 envs."""
    check_random_driving(arena_name, n_envs=6, steps=10_000)


def test_a_jam_stops_only_the_robots_in_it():
    """Three robots pressing on a fourth cannot all be resolved; a free robot elsewhere still drives."""
    sim = SwarmSim(open_arena(), n_envs=1, n_robots=5, seed=0)
    d = 2 * RADIUS + 1e-6
    angles = np.array([0.1, 2.2, 4.3])
    pos = np.array([[0.0, 0.0], *(d * np.c_[np.cos(angles), np.sin(angles)]), [-1.5, -1.8]])
    theta = np.r_[0.0, angles + np.pi, 0.0]
    sim.set_state(pos[None], theta[None])
    sim.set_command(np.array([[[0.0, 0.0]] + [[V_MAX, 0.0]] * 4]))
    for _ in range(20):
        sim.physics_step()
        assert sim.speed[0, 4] == pytest.approx(V_MAX)
        assert min_pair_distance(sim.pos)[0] >= 2 * RADIUS - 1e-6
    assert sim.pos[0, 4, 0] == pytest.approx(-1.5 + 20 * V_MAX * sim.physics_dt)
    assert np.hypot(*sim.pos[0, 0]) < 0.05


def test_head_on_pair_ends_touching_not_overlapping():
    sim = SwarmSim(open_arena(), n_envs=1, n_robots=2, seed=0)
    sim.set_state(np.array([[[-0.5, 0.0], [0.5, 0.0]]]), np.array([[0.0, np.pi]]))
    sim.set_command(np.array([[[V_MAX, 0.0], [V_MAX, 0.0]]]))
    for _ in range(40):
        sim.physics_step()
    gap = np.hypot(*(sim.pos[0, 1] - sim.pos[0, 0]))
    assert 2 * RADIUS - 1e-9 <= gap <= 2 * RADIUS + 1e-6
    # head-on pushing is an unstable balance; float32 headings leave only a tiny sideways drift
    assert sim.pos[0, :, 1] == pytest.approx([0.0, 0.0], abs=1e-4)
    assert sim.speed[0] == pytest.approx([0.0, 0.0], abs=1e-4)
    assert sim.pos[0, :, 0] == pytest.approx([-RADIUS, RADIUS], abs=1e-4)


def test_wall_blocks_and_robot_slides_along_it():
    wall = {"start": [0.5, -1.0], "end": [0.5, 1.0]}
    sim = SwarmSim(open_arena(walls=[wall]), n_envs=1, n_robots=1, seed=0)
    sim.set_state(np.array([[[0.5 - RADIUS - 0.05, 0.0]]]), np.array([[np.pi / 4]]))
    sim.set_command(np.array([[[V_MAX, 0.0]]]))
    for _ in range(30):
        old = sim.pos.copy()
        sim.physics_step()
        assert wall_distance(sim.pos[0, 0], wall["start"], wall["end"]) >= RADIUS - 1e-9
        assert not crosses(old, sim.pos, wall["start"], wall["end"]).any()
    # pressed against the wall, it keeps the tangential part of its motion
    assert sim.pos[0, 0, 0] == pytest.approx(0.5 - RADIUS, abs=1e-6)
    assert sim.speed[0, 0] == pytest.approx(V_MAX / 2, rel=1e-6)


def test_wall_end_can_be_driven_around_but_not_through():
    wall = {"start": [0.0, -0.3], "end": [0.0, 0.3]}
    sim = SwarmSim(open_arena(walls=[wall]), n_envs=1, n_robots=1, seed=0)
    sim.set_state(np.array([[[-1.0, 0.0]]]), np.array([[0.0]]))
    sim.set_command(np.array([[[V_MAX, 0.0]]]))
    for _ in range(60):
        sim.physics_step()
    assert sim.pos[0, 0] == pytest.approx([-RADIUS, 0.0], abs=1e-6)
    sim.set_state(np.array([[[-1.0, 0.3 + RADIUS + 1e-3]]]), np.array([[0.0]]))
    for _ in range(60):
        sim.physics_step()
    assert sim.pos[0, 0, 0] > 0.5


def test_physics_dt_that_could_tunnel_is_refused():
    with pytest.raises(ValueError, match="physics_dt"):
        SwarmSim(open_arena(), n_envs=1, n_robots=1, physics_dt=1.2, control_period=1.2)
    SwarmSim(open_arena(), n_envs=1, n_robots=1, physics_dt=1.0, control_period=1.0)


def test_step_runs_the_control_period_in_substeps():
    sim = SwarmSim(open_arena(), n_envs=2, n_robots=1, physics_dt=0.1, control_period=1.0, seed=0)
    sim.set_state(np.array([[[0.0, 0.0]], [[0.0, 0.0]]]), np.array([[0.0], [np.pi / 2]]))
    sim.step(np.array([[[0.2, 0.0]], [[0.1, 0.0]]]))
    assert sim.substeps == 10 and sim.time == pytest.approx(1.0)
    assert sim.pos[:, 0] == pytest.approx(np.array([[0.2, 0.0], [0.0, 0.1]]), abs=1e-6)
    sim.step()  # holds the command
    assert sim.pos[:, 0] == pytest.approx(np.array([[0.4, 0.0], [0.0, 0.2]]), abs=1e-6)


def test_turning_is_semi_implicit_euler():
    """Each physics step turns first, then drives dt * v along the new heading."""
    sim = SwarmSim(open_arena(), n_envs=1, n_robots=1, physics_dt=0.1, seed=0)
    sim.set_state(np.zeros((1, 1, 2)), np.zeros((1, 1)))
    sim.set_command(np.array([[[0.3, 1.0]]]))
    sim.physics_step()
    assert sim.theta[0, 0] == pytest.approx(0.1)
    assert sim.pos[0, 0] == pytest.approx([0.03 * np.cos(0.1), 0.03 * np.sin(0.1)], abs=1e-8)
    for _ in range(62):  # more than a full turn: the heading stays wrapped into [-pi, pi)
        sim.physics_step()
    assert -np.pi <= sim.theta[0, 0] < np.pi
    assert sim.theta[0, 0] == pytest.approx(6.3 - 2 * np.pi, abs=1e-6)
