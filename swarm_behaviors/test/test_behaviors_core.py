"""The five behaviours, selection and beacon control, driven through the real simulator."""
import numpy as np
import pytest
from behavior_testing import DT, drive, open_arena, scene, shipped_arena

from swarm_behaviors.commands import Beacon, Command, CommandError
from swarm_behaviors.controller import (
    ARRIVE_RADIUS,
    COME,
    DEPLOY,
    DEPLOY_TOLERANCE,
    HEADING_GAIN,
    LEAVE,
    RANDOM,
    SLOW_RADIUS,
    STOP,
    TURN_TIME,
    VEER_ANGLE,
    SwarmBehaviors,
)
from swarm_behaviors.voronoi import voronoi_centroids
from swarm_robot.robot_model import RADIUS, V_MAX, W_MAX

ARENA = open_arena()


def dist(a, b):
    return np.hypot(*(np.asarray(a) - np.asarray(b)).T)


def test_stop_stands_still():
    sim, ctl = scene(ARENA, [[[0.0, 0.0], [1.0, 1.0]]], [[0.3, -2.0]])
    ctl.apply(Command(behavior="random"))
    drive(sim, ctl, 2.0)
    ctl.apply(Command(behavior="stop"))
    log = drive(sim, ctl, 2.0)
    assert (log.cmd == 0).all() and (log.speed[1:] == 0).all()
    assert (log.behavior == STOP).all()


def test_come_drives_full_speed_then_slows_and_stops_within_20_cm():
    target = (1.0, 1.2)
    sim, ctl = scene(ARENA, [[[-1.5, -1.5]]], [[np.pi]])  # facing away: turns in place first
    ctl.apply(Command(behavior="come", robots=(0,), target=target))
    log = drive(sim, ctl, 25.0)
    d = dist(log.pos[:, 0, 0], target)
    far = d > SLOW_RADIUS + 0.2
    straight = far & (np.abs(log.cmd[:, 0, 0, 1]) < 0.05)
    assert straight.sum() > 50 and np.allclose(log.cmd[straight, 0, 0, 0], V_MAX, atol=1e-3)
    near = (d < SLOW_RADIUS - 0.05) & (log.cmd[:, 0, 0, 0] > 0)
    assert near.any() and (log.cmd[near, 0, 0, 0] < V_MAX * 0.95).all()
    assert np.all(np.diff(log.cmd[near, 0, 0, 0]) <= 1e-9)  # progressively slower
    assert d[-1] < ARRIVE_RADIUS
    assert log.speed[-1, 0, 0] == 0.0 and (log.cmd[-20:] == 0).all()
    assert ctl.settled[0, 0]


def test_come_robots_on_one_target_cluster_and_all_stop():
    target = (0.5, 0.5)
    sim, ctl = scene(ARENA, [[[-1.5, -1.5], [1.5, -1.4], [-1.4, 1.6], [1.6, 1.5]]], [[0.0, 2.0, -1.0, 3.0]])
    ctl.apply(Command(behavior="come", target=target))
    log = drive(sim, ctl, 30.0)
    d = dist(log.pos[-1, 0], target)
    assert d.min() < ARRIVE_RADIUS
    assert d.max() < ARRIVE_RADIUS + 2 * 2 * RADIUS + 0.1  # a compact cluster around the target
    assert ctl.settled.all()
    assert (log.cmd[-10:] == 0).all() and (log.speed[-1] == 0).all()  # nobody keeps pushing


def test_come_target_in_a_corner_is_reached_as_near_as_the_body_allows():
    sim, ctl = scene(ARENA, [[[0.0, 0.0]]], [[0.0]])
    ctl.apply(Command(behavior="come", target=(2.0, 2.0)))
    log = drive(sim, ctl, 20.0)
    assert ctl.settled[0, 0] and (log.cmd[-10:] == 0).all()
    assert dist(log.pos[-1, 0, 0], (2 - RADIUS, 2 - RADIUS)) < ARRIVE_RADIUS


def test_two_come_robots_meeting_head_on_get_past_each_other():
    sim, ctl = scene(ARENA, [[[-1.0, 0.0], [1.0, 0.0]]], [[0.0, np.pi]])
    ctl.apply(Command(behavior="come", robots=(0,), target=(1.5, 0.0)))
    ctl.apply(Command(behavior="come", robots=(1,), target=(-1.5, 0.0)))
    log = drive(sim, ctl, 20.0)
    assert dist(log.pos[-1, 0, 0], (1.5, 0.0)) < ARRIVE_RADIUS
    assert dist(log.pos[-1, 0, 1], (-1.5, 0.0)) < ARRIVE_RADIUS


def test_leave_increases_distance_then_switches_to_random_on_contact():
    target = (0.2, 0.1)
    sim, ctl = scene(ARENA, [[[0.5, 0.4]]], [[2.5]])
    ctl.apply(Command(behavior="leave", target=target))
    log = drive(sim, ctl, 15.0)
    first_hit = int(np.argmax(log.bumper[:, 0, 0]))
    assert log.bumper[:, 0, 0].any() and first_hit > 20
    d = dist(log.pos[: first_hit + 1, 0, 0], target)
    assert np.all(np.diff(d) >= -1e-9) and d[-1] > 1.5
    assert (log.behavior[: first_hit + 1, 0, 0] == LEAVE).all()
    assert (log.behavior[first_hit + 1:, 0, 0] == RANDOM).all()
    assert log.cmd[first_hit + 1, 0, 0, 0] == 0.0 and abs(log.cmd[first_hit + 1, 0, 0, 1]) == W_MAX


def test_random_is_ballistic_straight_at_full_speed_and_turns_in_place_after_contact():
    sim, ctl = scene(ARENA, [[[0.0, 0.3]]], [[0.0]])
    ctl.apply(Command(behavior="random"))
    log = drive(sim, ctl, 30.0)
    v, w = log.cmd[:, 0, 0, 0], log.cmd[:, 0, 0, 1]
    hits = np.flatnonzero(log.bumper[:, 0, 0])
    assert len(hits) >= 2
    first = hits[0]
    # before the first contact: straight along x at full speed
    assert np.allclose(v[:first + 1], V_MAX) and np.allclose(w[:first + 1], 0.0)
    assert np.allclose(log.theta[:first + 1, 0, 0], 0.0) and np.allclose(log.pos[:first + 1, 0, 0, 1], 0.3)
    assert log.pos[first, 0, 0, 0] == pytest.approx(2.0 - RADIUS)
    # every motion segment is either straight at full speed or turning in place at full rate
    turning = v == 0.0
    assert np.all(np.isclose(v, V_MAX) | turning)
    assert np.all(np.abs(w[turning]) == W_MAX) and np.all(w[~turning] == 0.0)
    # turns start right after a contact and last TURN_TIME
    starts = np.flatnonzero(turning[1:] & ~turning[:-1]) + 1
    assert set(starts) <= set(hits + 1)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, turning.astype(int), 0])))[::2] * DT
    if turning[-1]:
        runs = runs[:-1]  # cut off by the end of the log
    assert len(runs) >= 2
    assert np.all(runs >= TURN_TIME[0] - 1e-9) and np.all(runs <= TURN_TIME[1] + DT + 1e-9)


def test_deploy_spreads_three_robots_to_their_voronoi_centroids():
    sim, ctl = scene(ARENA, [[[0.0, 0.0], [0.36, 0.0], [0.0, 0.36]]], [[0.0, 1.0, 2.0]])
    ctl.apply(Command(behavior="deploy"))
    log = drive(sim, ctl, 40.0)
    p = log.pos[-1]
    pair = [dist(p[0, i], p[0, j]) for i, j in ((0, 1), (0, 2), (1, 2))]
    assert min(pair) > 1.5  # started 0.36 m apart
    assert dist(voronoi_centroids(p, ARENA.bounds)[0], p[0]).max() < DEPLOY_TOLERANCE + 0.05
    assert (log.speed[-1] == 0).all()
    cells = [(x > 0, y > 0) for x, y in p[0]]
    assert len(set(cells)) == 3  # distinct quadrants


def test_deploy_veers_right_on_robot_contact():
    pos = np.array([[[-1.0, -1.0], [0.0, 1.2], [1.2, -0.5]]])
    goal = voronoi_centroids(pos, ARENA.bounds)[0, 0]
    heading = np.arctan2(*(goal - pos[0, 0])[::-1])
    # a robot touching robot 0 from behind: driving on is free, so only the veer changes the command
    behind = pos[0, 0] - (2 * RADIUS + 0.005) * np.array([np.cos(heading), np.sin(heading)])
    pos2 = pos.copy()
    pos2[0, 1] = behind
    goal2 = voronoi_centroids(pos2, ARENA.bounds)[0, 0]
    heading2 = np.arctan2(*(goal2 - pos2[0, 0])[::-1])
    theta = np.array([[heading2, 0.0, 0.0]])
    out = {}
    for contact in (False, True):
        ctl = SwarmBehaviors(n_envs=1, n_robots=3, arena=ARENA, seed=0)
        ctl.apply(Command(behavior="deploy", robots=(0,)))
        bumper = np.array([[contact, contact, False]])
        out[contact] = ctl.act(pos=pos2, theta=theta, bumper=bumper, dt=DT)[0, 0]
    assert out[False][1] == pytest.approx(0.0, abs=1e-9) and out[False][0] > 0.3
    assert out[True][1] == pytest.approx(-HEADING_GAIN * VEER_ANGLE)  # turning clockwise
    assert 0 < out[True][0] < out[False][0]


def test_max_speed_caps_every_behaviour():
    sim, ctl = scene(ARENA, [[[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0]]], [[0.0, 1.0, 2.0]])
    ctl.apply(Command(behavior="random", robots=(0,), max_speed=0.1))
    ctl.apply(Command(behavior="come", robots=(1,), target=(-1.5, 1.5), max_speed=0.15))
    ctl.apply(Command(behavior="leave", robots=(2,), target=(0.0, 0.0), max_speed=0.05))
    log = drive(sim, ctl, 20.0)
    assert log.cmd[:, 0, 0, 0].max() == pytest.approx(0.1)
    assert log.cmd[:, 0, 1, 0].max() == pytest.approx(0.15)
    assert log.cmd[:, 0, 2, 0].max() == pytest.approx(0.05)
    assert (log.speed[:, 0] <= np.array([0.1, 0.15, 0.05]) + 1e-6).all()
    ctl.apply(Command(behavior="random", robots=(0,)))  # a new command without max_speed lifts the cap
    assert ctl.max_speed[0, 0] == V_MAX


def test_command_for_a_subset_leaves_the_others_unchanged():
    sim, ctl = scene(ARENA, [[[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0]]] * 2, [[0.0, 1.0, 2.0]] * 2)
    ctl.apply(Command(behavior="random"))
    drive(sim, ctl, 3.0)
    before = {k: getattr(ctl, k).copy() for k in ("behavior", "target", "max_speed", "turning")}
    ctl.apply(Command(behavior="come", robots=(1,), target=(0.0, 0.0), max_speed=0.2), env_mask=np.array([False, True]))
    changed = np.zeros((2, 3), dtype=bool)
    changed[1, 1] = True
    for key, old in before.items():
        new = getattr(ctl, key)
        assert np.array_equal(new[~changed], old[~changed], equal_nan=True), key
    assert ctl.behavior[1, 1] == COME and tuple(ctl.target[1, 1]) == (0.0, 0.0) and ctl.max_speed[1, 1] == 0.2


def test_invalid_command_for_the_controller_changes_nothing():
    ctl = SwarmBehaviors(n_envs=1, n_robots=3, arena=ARENA, seed=0)
    with pytest.raises(CommandError) as err:
        ctl.apply(Command(behavior="stop", robots=(5,)))
    assert err.value.field == "robots[0]"
    with pytest.raises(CommandError) as err:
        ctl.apply(Command(behavior="come", target=(9.0, 0.0)))
    assert err.value.field == "target"
    with pytest.raises(CommandError) as err:
        ctl.apply(Command(behavior="leave"))
    assert err.value.field == "target"
    with pytest.raises(CommandError) as err:
        ctl.apply(Command(behavior="random", max_speed=0.0))
    assert err.value.field == "max_speed"
    with pytest.raises(CommandError) as err:
        ctl.set_beacons([Beacon(id="b", center=(0.0, 9.0), radius=0.3, behavior="stop")])
    assert err.value.field == "beacons[0].center"
    with pytest.raises(CommandError) as err:
        ctl.set_beacons([Beacon(id="b", center=(0.0, 0.0), radius=0.3, behavior="come")])
    assert err.value.field == "beacons[0].target"
    assert (ctl.behavior == STOP).all() and ctl.beacons == ()


def test_beacon_switches_exactly_the_robots_that_enter_it():
    beacon = Beacon(id="halt", center=(0.0, 0.0), radius=0.3, behavior="stop")
    # robot 0 crosses the beacon, robot 1 drives past it, robot 2 stands outside
    sim, ctl = scene(ARENA, [[[-1.5, 0.0], [-1.5, 1.0], [1.5, -1.5]]], [[0.0, 0.0, 0.0]])
    ctl.apply(Command(behavior="come", robots=(0,), target=(1.5, 0.0)))
    ctl.apply(Command(behavior="come", robots=(1,), target=(1.5, 1.0)))
    ctl.set_beacons([beacon])
    log = drive(sim, ctl, 15.0)
    inside0 = beacon.contains(log.pos[:, 0, 0])
    assert inside0.any()
    entered = int(np.argmax(inside0))
    assert (log.behavior[: entered + 1, 0, 0] == COME).all()  # switched at the next act after entering
    assert (log.behavior[entered + 1:, 0, 0] == STOP).all()
    assert beacon.contains(log.pos[-1, 0, 0]) and log.speed[-1, 0, 0] == 0
    assert not beacon.contains(log.pos[:, 0, 1]).any() and (log.behavior[:, 0, 1] == COME).all()
    assert dist(log.pos[-1, 0, 1], (1.5, 1.0)) < ARRIVE_RADIUS
    assert (log.behavior[:, 0, 2] == STOP).all()


def test_beacon_with_target_and_speed_and_selection_overrides_until_next_entry():
    beacon = Beacon(id="go", center=(0.0, 0.0), radius=0.3, behavior="come", target=(0.0, 1.5), max_speed=0.2)
    sim, ctl = scene(ARENA, [[[-1.0, 0.0]]], [[0.0]])
    ctl.set_beacons([beacon])
    ctl.apply(Command(behavior="come", target=(1.5, 0.0)))
    drive(sim, ctl, 5.0)
    assert ctl.behavior[0, 0] == COME and tuple(ctl.target[0, 0]) == (0.0, 1.5) and ctl.max_speed[0, 0] == 0.2
    ctl.apply(Command(behavior="stop"))  # selection wins while the robot stays inside
    drive(sim, ctl, 1.0)
    assert ctl.behavior[0, 0] == STOP


def test_robots_inside_a_new_beacon_switch_but_an_unchanged_beacon_does_not_retrigger():
    b0 = Beacon(id="b0", center=(0.0, 0.0), radius=0.5, behavior="stop")
    sim, ctl = scene(ARENA, [[[0.0, 0.0], [1.5, 1.5]]], [[0.0, 0.0]])
    ctl.apply(Command(behavior="random", robots=(1,)))
    ctl.set_beacons([b0])
    drive(sim, ctl, DT)
    assert ctl.behavior[0, 0] == STOP and ctl.behavior[0, 1] == RANDOM
    ctl.apply(Command(behavior="deploy", robots=(0,)))
    ctl.set_beacons([b0, Beacon(id="b1", center=(-1.5, -1.5), radius=0.2, behavior="stop")])  # b0 kept
    drive(sim, ctl, DT)
    assert ctl.behavior[0, 0] == DEPLOY
    ctl.set_beacons([])
    assert ctl.beacons == ()



def test_arena_beacons_are_the_initial_set_and_reset_restores_them():
    arena = open_arena(beacons=[{"id": "home", "center": [0.0, 0.0], "radius": 0.5, "behavior": "stop"}])
    ctl = SwarmBehaviors(n_envs=1, n_robots=1, arena=arena, seed=0)
    assert [b.id for b in ctl.beacons] == ["home"]
    ctl.set_beacons([])
    ctl.apply(Command(behavior="random"))
    ctl.reset()
    assert [b.id for b in ctl.beacons] == ["home"] and ctl.behavior[0, 0] == STOP


def test_random_draws_are_deterministic_per_seed_and_per_env():
    arena = shipped_arena("full_speed")
    start = [[[-0.4, -0.4], [0.4, 0.0], [0.0, 0.4]]]

    def turns(seed, n_envs=1, env=0):
        sim, ctl = scene(arena, start * n_envs, [[0.5, 2.0, -2.0]] * n_envs)
        ctl.reset(seed=seed)
        ctl.apply(Command(behavior="random"))
        return drive(sim, ctl, 30.0).pos[:, env]

    a, b, c = turns(1), turns(1), turns(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # env 1 of a batch seeded [2, 1] is the same as a lone env seeded 1
    assert np.array_equal(turns([2, 1], n_envs=2, env=1), a)


def test_act_checks_shapes_and_dt():
    ctl = SwarmBehaviors(n_envs=2, n_robots=3, arena=ARENA, seed=0)
    with pytest.raises(ValueError, match="pos"):
        ctl.act(pos=np.zeros((2, 2, 2)), theta=np.zeros((2, 3)), bumper=np.zeros((2, 3), bool), dt=0.1)
    with pytest.raises(ValueError, match="dt"):
        ctl.act(pos=np.zeros((2, 3, 2)), theta=np.zeros((2, 3)), bumper=np.zeros((2, 3), bool), dt=0.0)
    out = ctl.act(pos=np.zeros((2, 3, 2)), theta=np.zeros((2, 3)), bumper=np.zeros((2, 3), bool), dt=0.1)
    assert out.shape == (2, 3, 2) and (out == 0).all()
