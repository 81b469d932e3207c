"""Determinism: seeds, partial resets, and bit-identical results whatever the batch size."""
from __future__ import annotations

import numpy as np
import pytest
from sim_testing import open_arena, shipped_arena

from swarm_robot.robot_model import RADIUS, V_MAX, W_MAX
from swarm_robot.sensors import LARGE_BATCH
from swarm_sim_node.engine import SwarmSim


def trajectory(sim: SwarmSim, *, steps: int, seed: int) -> list[np.ndarray]:
    """Positions, headings, speeds and observations after each of ``steps`` control steps of random commands."""
    rng = np.random.default_rng(seed)
    out = [sim.pos.copy(), sim.theta.copy()]
    for _ in range(steps):
        sim.step(rng.uniform((0.0, -W_MAX), (V_MAX, W_MAX), size=(sim.n_envs, sim.n_robots, 2)))
        out += [sim.pos.copy(), sim.theta.copy(), sim.speed.copy(), sim.observe()]
    return out


def test_same_seed_same_trajectory():
    arena = shipped_arena("walls_demo")
    a = trajectory(SwarmSim(arena, n_envs=4, n_robots=5, seed=3), steps=30, seed=1)
    b = trajectory(SwarmSim(arena, n_envs=4, n_robots=5, seed=3), steps=30, seed=1)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_different_seed_different_spawn():
    arena = shipped_arena("foraging")
    a, b = SwarmSim(arena, n_envs=4, n_robots=3, seed=3), SwarmSim(arena, n_envs=4, n_robots=3, seed=4)
    assert not np.array_equal(a.pos, b.pos)
    assert not np.array_equal(a.theta, b.theta)


def test_reset_with_a_seed_replays_the_spawn():
    sim = SwarmSim(shipped_arena("foraging"), n_envs=3, n_robots=3, seed=8)
    first = sim.pos.copy(), sim.theta.copy()
    sim.step(np.full((3, 3, 2), 0.2))
    sim.reset(seed=8)
    assert np.array_equal(sim.pos, first[0]) and np.array_equal(sim.theta, first[1])
    assert sim.time == 0.0 and not sim.cmd.any() and not sim.speed.any() and not sim.bumper.any()


def test_an_episode_after_a_full_reset_does_not_depend_on_the_earlier_ones():
    """What a resumed training run relies on: episode k started by reset(seed) in a used simulator is bit for bit
    episode k in a fresh one (the internal heading re-wrap happens every 16 physics steps counted from the reset)."""
    arena = shipped_arena("foraging")
    used = SwarmSim(arena, n_envs=3, n_robots=3, seed=1)
    trajectory(used, steps=7, seed=2)  # 70 physics steps: not a multiple of the re-wrap period
    used.reset(seed=5)
    fresh = SwarmSim(arena, n_envs=3, n_robots=3, seed=5)
    a, b = trajectory(used, steps=40, seed=3), trajectory(fresh, steps=40, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


@pytest.mark.parametrize("as_indices", [False, True])
def test_reset_with_env_mask_respawns_only_those_envs(as_indices):
    sim = SwarmSim(shipped_arena("aggregation"), n_envs=5, n_robots=3, seed=2)
    sim.set_command(np.full((5, 3, 2), [0.2, 0.4]))
    sim.step()
    sim.set_command(np.full((5, 3, 2), [0.1, -0.3]))
    before = [sim.pos.copy(), sim.theta.copy(), sim.cmd.copy(), sim.speed.copy(), sim.bumper.copy()]
    mask = np.array([False, True, False, True, False])
    sim.reset(env_mask=np.flatnonzero(mask) if as_indices else mask)
    after = [sim.pos, sim.theta, sim.cmd, sim.speed, sim.bumper]
    for old, new in zip(before, after):
        assert np.array_equal(old[~mask], new[~mask])
    assert not np.array_equal(before[0][mask], after[0][mask])
    assert not sim.cmd[mask].any() and not sim.speed[mask].any()
    assert sim.time == pytest.approx(1.0)  # a partial reset keeps the shared clock


def test_reset_rejects_a_malformed_mask():
    sim = SwarmSim(open_arena(), n_envs=3, n_robots=2, seed=0)
    with pytest.raises(ValueError, match="env_mask"):
        sim.reset(env_mask=np.array([True, False]))
    with pytest.raises(ValueError, match="env_mask"):
        sim.reset(env_mask=[0, 3])
    sim.reset(env_mask=np.zeros(3, dtype=bool))  # nothing selected: nothing changes


def paired(arena, pos, theta, n_big: int):
    """A one-env sim and an ``n_big``-env sim whose env 0 holds the same state ``pos`` (1,N,2), ``theta`` (1,N)."""
    n = pos.shape[1]
    small = SwarmSim(arena, n_envs=1, n_robots=n, seed=0)
    big = SwarmSim(arena, n_envs=n_big, n_robots=n, seed=0)
    small.set_state(pos[:1], theta[:1])
    big.set_state(pos, theta)
    return small, big


@pytest.mark.parametrize("arena_name", ["dense", "walls_demo"])
def test_env_zero_is_bit_identical_with_one_or_300_envs(arena_name):
    """300 envs take the large-batch code paths; env 0 must not notice."""
    if arena_name == "dense":  # 12 robots on 1.6 m x 1.6 m: contacts in most envs every step
        arena = open_arena(bounds=[-0.8, -0.8, 0.8, 0.8],
                           spawn_zones=[{"shape": "rectangle", "center": [0, 0], "size": [1.6, 1.6]}])
        ref = SwarmSim(arena, n_envs=300, n_robots=12, seed=5)
    else:
        arena = shipped_arena("walls_demo")
        ref = SwarmSim(arena, n_envs=300, n_robots=9, seed=5)
    pos, theta = ref.pos.copy(), ref.theta.copy()
    rng = np.random.default_rng(5)
    assert 300 >= LARGE_BATCH
    small, big = paired(arena, pos, theta, 300)
    for t in range(30):
        cmd = rng.uniform((0.0, -W_MAX), (V_MAX, W_MAX), size=(300, pos.shape[1], 2))
        small.step(cmd[:1])
        big.step(cmd)
        for name in ("pos", "theta", "speed", "bumper", "cmd"):
            assert np.array_equal(getattr(small, name)[0], getattr(big, name)[0]), f"control step {t}: {name}"
        assert np.array_equal(small.lidar()[0], big.lidar()[0]), f"control step {t}: lidar"
        assert np.array_equal(small.observe()[0], big.observe()[0]), f"control step {t}: observe"


def test_multi_contact_push_is_bit_identical_with_one_or_300_envs():
    """A robot pressed by three neighbours sums three pushes; the sum order must not depend on E.

    With 9 or more robots numpy sums a middle axis pairwise when E == 1 but in order when
    E > 1, which once made single-env runs drift from batched ones by an ulp.
    """
    rng = np.random.default_rng(0)
    n = 12
    far = np.stack(np.meshgrid(np.linspace(-1.7, 1.7, 4), [-1.7, 1.7]), -1).reshape(-1, 2)
    small = SwarmSim(open_arena(), n_envs=1, n_robots=n, seed=0)
    big = SwarmSim(open_arena(), n_envs=300, n_robots=n, seed=0)
    moved = 0
    for _ in range(40):
        pos = np.zeros((n, 2))
        pos[4:] = far
        for j, angle, overlap in zip((1, 2, 3), rng.uniform(0, 2 * np.pi, 3), 10 ** rng.uniform(-8, -3, 3)):
            pos[j] = (2 * RADIUS - overlap) * np.array([np.cos(angle), np.sin(angle)])
        small.set_state(pos[None], np.zeros((1, n)))
        big.set_state(np.repeat(pos[None], 300, 0), np.zeros((300, n)))  # every env busy with the same jam
        small.physics_step()
        big.physics_step()
        assert np.array_equal(small.pos[0], big.pos[0])
        moved += not np.array_equal(small.pos[0, 0], pos[0])
    assert moved > 10  # the push was accepted (not reverted) in most scenes
