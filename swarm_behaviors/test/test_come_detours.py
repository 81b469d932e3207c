"""Come never stalls against standing robots: a stalled come robot detours round them (issue 10, item 8).

Deterministic and in-process: the simulator and the behaviours core stepped together,
as the rollouts and the nodes do.
"""
import numpy as np
import pytest
from behavior_testing import ARENA_DIR, DT, drive, scene, shipped_arena

from swarm_behaviors.commands import Command
from swarm_behaviors.controller import ARRIVE_RADIUS, COME, CONTACT_GAP, SwarmBehaviors
from swarm_robot.arena import load_arena
from swarm_robot.robot_model import RADIUS
from swarm_sim_node.engine import SwarmSim

CLUSTER_RADIUS = ARRIVE_RADIUS + 2 * RADIUS + CONTACT_GAP
"""Where a come robot blocked by a standing robot next to its target settles (m)."""


def spawned(arena_name: str, n: int, seed: int) -> tuple[SwarmSim, SwarmBehaviors]:
    """The swarm ``swarmgail sim --seed SEED`` spawns (every robot stopped), with its controller."""
    arena = load_arena(ARENA_DIR / f"{arena_name}.json", n)
    sim = SwarmSim(arena, n_envs=1, n_robots=n, seed=seed)
    return sim, SwarmBehaviors(n_envs=1, n_robots=n, arena=arena, seed=seed)


def test_come_past_two_stopped_robots_reaches_its_target():
    """The issue's scene: robot 0 starts in the pocket between stopped robots 3 and 4, which
    used to hold it 0.97 m from the target for ever (pushing at 1.5 mm/s)."""
    sim, ctl = spawned("aggregation", 5, seed=0)
    target = np.array([1.0, -0.5])
    ctl.apply(Command(behavior="come", robots=(0, 2), target=tuple(target)))
    log = drive(sim, ctl, 40.0)
    dist = np.hypot(*(log.pos[:, 0, [0, 2]] - target).T).T  # (K, 2)
    # robot 2 gets there first; robot 0 settles in the cluster round it, touching it
    assert dist[-1, 1] < ARRIVE_RADIUS
    assert dist[-1, 0] < CLUSTER_RADIUS
    arrived = int(np.argmax((dist < CLUSTER_RADIUS).all(1)))
    assert 0 < arrived * DT < 30.0
    assert ctl.settled[0, [0, 2]].all()
    np.testing.assert_array_equal(log.cmd[-10:, 0, [0, 2]], 0.0)  # nobody pushes any more
    np.testing.assert_array_equal(log.pos[-1, 0, [1, 3, 4]].round(1), log.pos[0, 0, [1, 3, 4]].round(1))


def test_come_alone_round_a_wall_of_stopped_robots_reaches_within_the_arrival_radius():
    arena = shipped_arena("aggregation")
    wall = [(0.0, y) for y in np.arange(-0.7, 0.71, 0.35)]  # five touching stopped robots
    pos = [[(-0.6, 0.0), *wall]]
    sim, ctl = scene(arena, pos, [[0.0] * 6])
    ctl.apply(Command(behavior="come", robots=(0,), target=(0.8, 0.0)))
    log = drive(sim, ctl, 40.0)
    dist = np.hypot(*(log.pos[:, 0, 0] - (0.8, 0.0)).T)
    assert dist[-1] < ARRIVE_RADIUS and ctl.settled[0, 0]
    np.testing.assert_allclose(log.pos[-1, 0, 1:], np.array(wall), atol=0.02)


def test_a_robot_boxed_in_by_stopped_robots_stands_still_instead_of_pushing():
    arena = shipped_arena("aggregation")
    ring = [(0.36 * np.cos(a), 0.36 * np.sin(a)) for a in np.arange(8) * np.pi / 4]
    ring = [(x * (1.0 if i % 2 == 0 else 1.42), y * (1.0 if i % 2 == 0 else 1.42)) for i, (x, y) in enumerate(ring)]
    sim, ctl = scene(arena, [[(0.0, 0.0), *ring]], [[0.3] * 9])
    ctl.apply(Command(behavior="come", robots=(0,), target=(1.5, 1.0)))
    log = drive(sim, ctl, 15.0)
    assert ctl.settled[0, 0]
    np.testing.assert_array_equal(log.cmd[-20:, 0, 0], 0.0)


SCENES = [(arena, n, seed) for arena in ("aggregation", "crowd") for n in (5, 9) for seed in range(3)]


@pytest.mark.parametrize("arena_name,n,seed", SCENES)
def test_come_never_stalls_against_stopped_robots(arena_name, n, seed):
    """1 to 3 robots come to a random point while the others stand: after 60 s every come
    robot has settled (at its target, in the cluster round it, or boxed in) and commands (0, 0)."""
    rng = np.random.default_rng(1000 + seed)
    sim, ctl = spawned(arena_name, n, seed)
    come = tuple(sorted(rng.choice(n, size=int(rng.integers(1, 4)), replace=False).tolist()))
    lo, hi = np.array(ctl.bounds[:2]) + 0.4, np.array(ctl.bounds[2:]) - 0.4
    target = tuple(rng.uniform(lo, hi).round(2).tolist())
    ctl.apply(Command(behavior="come", robots=come, target=target))
    log = drive(sim, ctl, 60.0)
    assert (log.behavior[-1, 0, list(come)] == COME).all()
    assert ctl.settled[0, list(come)].all(), (come, target, log.pos[-1, 0, list(come)])
    np.testing.assert_array_equal(log.cmd[-10:, 0, list(come)], 0.0)
    # one settled away from the target stands in contact (in the cluster round it, or boxed in)
    pos = log.pos[-1, 0]
    for i in come:
        if np.hypot(*(pos[i] - target)) >= ARRIVE_RADIUS:
            gaps = np.hypot(*(pos - pos[i]).T)
            assert np.sort(gaps)[1] < 2 * RADIUS + CONTACT_GAP, (i, come, target)
