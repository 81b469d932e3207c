"""The controller's pure parts: the hardware protection layer and the observation builder."""
import numpy as np

from swarm_sim_node.arena import Arena, Patch
from swarm_sim_node.robot_model import LIDAR_RANGE, RADIUS, W_MAX
from turtlebot_controller.observation import LocalObservation
from turtlebot_controller.protection import HardwareProtection

BEAMS = 360
INC = 2 * np.pi / BEAMS


def scan_with(returns: dict[float, float]) -> np.ndarray:
    """A full-circle scan (inf = nothing) with returns {bearing deg: range m}."""
    r = np.full(BEAMS, np.inf)
    for deg, rng in returns.items():
        r[int(round(deg)) % BEAMS] = rng
    return r


def test_obstacle_ahead_inhibits_policy_and_turns_away_until_clear():
    guard = HardwareProtection(hold_steps=2)
    policy_cmd = np.array([0.31, 0.0])
    assert not guard.blocked(scan_with({}), 0.0, INC)
    np.testing.assert_array_equal(guard.filter(policy_cmd, bumper=False, obstacle=False), policy_cmd)

    # a wall 5 cm from the body, 20 deg to the left: turn right (negative w) in place
    assert guard.blocked(scan_with({20: RADIUS + 0.05}), 0.0, INC)
    cmd = guard.filter(policy_cmd, bumper=False, obstacle=True)
    assert cmd[0] == 0.0 and cmd[1] < 0 and abs(cmd[1]) <= W_MAX
    # cleared: the turn goes on for hold_steps - 1 more steps, then the policy is back
    assert guard.filter(policy_cmd, bumper=False, obstacle=False)[0] == 0.0
    np.testing.assert_array_equal(guard.filter(policy_cmd, bumper=False, obstacle=False), policy_cmd)

    # an obstacle on the right makes it turn left
    assert guard.blocked(scan_with({-30: RADIUS + 0.02}), 0.0, INC)
    assert guard.filter(policy_cmd, bumper=False, obstacle=True)[1] > 0


def test_far_or_lateral_returns_and_invalid_readings_do_not_block():
    guard = HardwareProtection()
    assert not guard.blocked(scan_with({0: RADIUS + 0.5}), 0.0, INC)  # far ahead
    assert not guard.blocked(scan_with({90: RADIUS + 0.01, 180: 0.2}), 0.0, INC)  # beside and behind
    assert not guard.blocked(scan_with({0: np.nan, 5: 0.0}), 0.0, INC, range_min=0.05)  # invalid returns


def test_bumper_triggers_protection():
    guard = HardwareProtection()
    assert guard.filter(np.array([0.3, 0.0]), bumper=True, obstacle=False)[0] == 0.0
    assert guard.active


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
    np.testing.assert_allclose(first[1:6], [1.0 - RADIUS, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE, LIDAR_RANGE], atol=1e-6)
    np.testing.assert_array_equal(first[6:9], [0, 0, 1])  # black
    assert first[9] == 1.0
    assert obs.read()[9] == 0.0  # the bumper latch clears on read
    obs.set_pose(0.0, 0.0, np.nan)  # a non-finite pose is ignored
    assert obs.read()[8] == 1.0
