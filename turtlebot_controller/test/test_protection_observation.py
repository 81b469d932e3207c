"""The controller's pure parts: the hardware protection layer, the observation builder, the hazard conversion."""
import numpy as np

from swarm_robot.arena import Arena, Patch
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import LIDAR_RANGE, RADIUS, W_MAX
from turtlebot_controller.hazards import BUMP, bumped
from turtlebot_controller.observation import LocalObservation

BEAMS = 360
INC = 2 * np.pi / BEAMS


def scan_with(returns: dict[float, float]) -> np.ndarray:
    """A full-circle scan (inf = nothing) with returns {bearing deg: range m}."""
    r = np.full(BEAMS, np.inf)
    for deg, rng in returns.items():
        r[int(round(deg)) % BEAMS] = rng
    return r


def step(guard, cmd, *, ranges=None, bumper=False):
    blocked, turn = guard.detect(scan_with({}) if ranges is None else ranges, 0.0, INC)
    return guard.filter(cmd, bumper=bumper, blocked=blocked, turn=turn)


def test_obstacle_ahead_inhibits_policy_and_turns_away_until_clear():
    guard = HardwareProtection(hold_steps=2)
    policy_cmd = np.array([0.31, 0.0])
    assert not guard.detect(scan_with({}), 0.0, INC)[0]
    np.testing.assert_array_equal(step(guard, policy_cmd), policy_cmd)

    # a wall 5 cm from the body, 20 deg to the left: turn right (negative w) in place
    assert guard.detect(scan_with({20: RADIUS + 0.05}), 0.0, INC)[0]
    cmd = step(guard, policy_cmd, ranges=scan_with({20: RADIUS + 0.05}))
    assert cmd[0] == 0.0 and cmd[1] < 0 and abs(cmd[1]) <= W_MAX
    assert guard.events == 1
    # cleared: the turn goes on for hold_steps - 1 more steps, then the policy is back
    assert step(guard, policy_cmd)[0] == 0.0
    np.testing.assert_array_equal(step(guard, policy_cmd), policy_cmd)

    # an obstacle on the right makes it turn left
    assert step(guard, policy_cmd, ranges=scan_with({-30: RADIUS + 0.02}))[1] > 0
    assert guard.events == 2


def test_far_or_lateral_returns_and_invalid_readings_do_not_block():
    guard = HardwareProtection()
    assert not guard.detect(scan_with({0: RADIUS + 0.5}), 0.0, INC)[0]  # far ahead
    assert not guard.detect(scan_with({90: RADIUS + 0.01, 180: 0.2}), 0.0, INC)[0]  # beside and behind
    assert not guard.detect(scan_with({0: np.nan, 5: 0.0}), 0.0, INC, range_min=0.05)[0]  # invalid returns


def test_bumper_triggers_protection():
    guard = HardwareProtection()
    assert step(guard, np.array([0.3, 0.0]), bumper=True)[0] == 0.0
    assert guard.active


def test_batched_layer_equals_one_layer_per_robot():
    """One implementation for the simulator's (E, N) robots and the controller's single one."""
    rng = np.random.default_rng(4)
    batch = HardwareProtection(shape=(3, 2), hold_steps=3)
    singles = [[HardwareProtection(hold_steps=3) for _ in range(2)] for _ in range(3)]
    for _ in range(40):
        ranges = np.where(rng.random((3, 2, BEAMS)) < 0.003, rng.uniform(0.1, 0.6, (3, 2, BEAMS)), np.inf)
        bumper = rng.random((3, 2)) < 0.05
        cmd = rng.uniform([0, -W_MAX], [0.31, W_MAX], (3, 2, 2))
        blocked, turn = batch.detect(ranges, 0.0, INC)
        out = batch.filter(cmd, bumper=bumper, blocked=blocked, turn=turn)
        for e in range(3):
            for i in range(2):
                g = singles[e][i]
                b, t = g.detect(ranges[e, i], 0.0, INC)
                np.testing.assert_array_equal(g.filter(cmd[e, i], bumper=bumper[e, i], blocked=b, turn=t), out[e, i])
    assert batch.events.sum() > 0
    np.testing.assert_array_equal(batch.events, [[g.events for g in row] for row in singles])


def test_hazard_vector_bump_entries_make_the_bumper():
    assert bumped([BUMP])
    assert bumped([2, 1, 3])
    assert not bumped([])
    assert not bumped([0, 2, 3, 4, 5])  # backup limit, cliff, stall, wheel drop, object proximity


def test_observation_from_topics_and_virtual_ground_sensor():
    arena = Arena(mission="foraging", patches=(Patch("circle", (1.3, 0.0), radius=0.5, color="black"),))
    obs = LocalObservation(arena=arena)
    obs.set_speed(-0.2)  # odometry sign is ignored: the observation holds |v|
    ranges = scan_with({36: 1.0 - RADIUS})  # a robot 1 m away, front-left
    obs.set_scan(ranges, 0.0, INC, 3.0)
    obs.set_pose(1.3, 0.1, 0.0)
    obs.hit()
    first = obs.read()
    assert first[0] == np.float32(0.2)
    np.testing.assert_allclose(first[1:6], [1.0 - RADIUS, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE],
                               atol=1e-6)
    np.testing.assert_array_equal(first[6:9], [0, 0, 1])  # black
    assert first[9] == 1.0
    assert obs.read()[9] == 0.0  # the bumper latch clears on read
    obs.set_pose(0.0, 0.0, np.nan)  # a non-finite pose is ignored
    assert obs.read()[8] == 1.0
