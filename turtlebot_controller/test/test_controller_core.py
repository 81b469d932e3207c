"""The controller core against the simulator core: same observation, same protection, safe outputs."""
import numpy as np
import pytest

from swarm_robot.arena import Arena, Patch
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import V_MAX, W_MAX
from swarm_robot.sensors import sectors_from_scan
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.scan import arena_segments, beam_angles, cast_scan, cast_walls
from turtlebot_controller.core import ControllerCore
from turtlebot_controller.observation import PoseLidar

ARENA = Arena(mission="foraging", name="patch", patches=(Patch("circle", (0.5, 0.5), radius=0.6, color="white"),))
NS = 1_000_000_000
# a scene where no robot's body straddles a sector boundary of another's lidar
POS = np.array([[0.0, 0.0], [0.9, 0.3], [-0.6, 0.8], [0.2, -1.1]])
THETA = np.array([1.9, 2.5, 0.6, 1.4])


def feed(core: ControllerCore, sim: SwarmSim, e: int, i: int, now: int, *, walls: bool = True) -> None:
    """Give ``core`` (robot i of env e) what its topics would carry: odom, a full scan, every pose."""
    pos, theta = sim.pos[e:e + 1], sim.theta[e:e + 1]
    ranges = cast_scan(pos, theta, range_max=3.0)[0, i]
    if walls:
        ranges = np.minimum(ranges, cast_walls(pos, theta, arena_segments(sim.arena), range_max=3.0)[0, i])
    core.on_odom(float(sim.speed[e, i]), now)
    angle_min, inc = beam_angles()
    core.on_scan(ranges, angle_min, inc, 0.0, 3.0, now)
    for r in core.robots:
        core.on_pose(r, *sim.pos[e, r], sim.theta[e, r], now)


def test_observation_from_poses_equals_the_one_from_the_simulators_scan():
    lidar = PoseLidar(n_robots=4).sectors(POS, THETA)
    np.testing.assert_array_equal(lidar, SwarmSim_lidar(POS, THETA))  # the trained lidar itself
    ranges = cast_scan(POS[None], THETA[None], range_max=3.0)[0]
    from_scan = sectors_from_scan(ranges, *beam_angles(), 3.0)
    # 360 beams: the nearest beam is <= 0.5 deg off a body's centre, < 1 mm at these ranges
    np.testing.assert_allclose(lidar, from_scan, atol=1e-3)
    # the core builds the same observation (ground colour from the pose and the arena)
    sim = SwarmSim(ARENA, n_envs=1, n_robots=4)
    sim.set_state(POS[None], THETA[None])
    core = ControllerCore(policy=lambda o: np.zeros(2), robots=[0, 1, 2, 3], robot=1, arena=ARENA)
    feed(core, sim, 0, 1, 0)
    decision = core.step(0)
    np.testing.assert_array_equal(decision.obs, sim.observe()[0, 1])


def SwarmSim_lidar(pos, theta):
    sim = SwarmSim(Arena(mission="standing_still"), n_envs=1, n_robots=len(pos))
    sim.set_state(pos[None], theta[None])
    return sim.lidar()[0]


def test_a_robot_without_pose_is_seen_by_nobody():
    lidar = PoseLidar(n_robots=4)
    known = np.array([True, False, True, True])
    np.testing.assert_array_equal(lidar.sectors(POS, THETA, known)[[0, 2, 3]], SwarmSim_lidar(POS[known], THETA[known]))


def test_simulator_protection_and_controller_protection_give_the_same_command():
    """Robot 0 of a simulator with protection against a controller core fed with its sensors."""
    policy_cmd = np.array([V_MAX, 0.4])
    rng = np.random.default_rng(2)
    sim = SwarmSim(ARENA, n_envs=3, n_robots=3, protection=HardwareProtection(shape=(3, 3)), seed=5)
    sim.set_state(rng.uniform(-1.6, 1.6, (3, 3, 2)), rng.uniform(-np.pi, np.pi, (3, 3)))
    cores = [ControllerCore(policy=lambda o: policy_cmd, robots=[0, 1, 2], robot=0, arena=ARENA,
                            protection=HardwareProtection()) for _ in range(3)]
    steps_protected = 0
    for k in range(150):
        now = k * NS // 10
        sent = []
        for e, core in enumerate(cores):
            feed(core, sim, e, 0, now)
            d = core.step(now)
            assert d.driving
            sent.append(d.cmd)
            steps_protected += d.protecting
        sim.set_command(np.broadcast_to(policy_cmd, (3, 3, 2)))
        sim.physics_step()
        np.testing.assert_array_equal(sim.applied[:, 0], np.array(sent), err_msg=f"step {k}")
        for e, contact in enumerate(sim.read_bumper()[:, 0]):
            if contact:
                cores[e].on_bump()
    assert steps_protected > 10, "the scene must make the layer act"


def test_stale_input_stops_the_robot_once_the_timeout_passes():
    scan = (np.full(360, np.inf), 0.0, 2 * np.pi / 360, 0.0, 3.0)
    core = ControllerCore(policy=lambda o: np.array([V_MAX, 0.0]), robots=[0], robot=0, lidar_source="scan",
                          input_timeout=0.5)
    assert core.step(0).missing == ("odom", "scan", "ground_color")  # nothing yet: stop
    core.on_odom(0.1, 0)
    core.on_scan(*scan, 0)
    core.on_color(0, 0)
    core.on_scan(*scan, 4 * NS // 10)
    core.on_color(0, 4 * NS // 10)
    d = core.step(NS // 2)  # odom exactly 0.5 s old: still fresh
    assert d.driving
    np.testing.assert_array_equal(d.cmd, [V_MAX, 0.0])
    d = core.step(NS // 2 + 1)
    assert d.missing == ("odom",) and not d.driving
    np.testing.assert_array_equal(d.cmd, [0.0, 0.0])
    core.on_odom(0.1, 6 * NS // 10)
    assert core.step(6 * NS // 10).driving


@pytest.mark.parametrize("output, sent, problem", [
    ((np.nan, 0.1), (0.0, 0.0), "not a finite"),
    ((np.inf, 0.0), (0.0, 0.0), "not a finite"),
    ((0.5, -3.0), (V_MAX, -W_MAX), "clamped"),
    ((-0.1, 0.2), (0.0, 0.2), "clamped"),
    ((0.2, 0.1), (0.2, 0.1), None),
])
def test_non_finite_or_out_of_limit_policy_output_is_never_sent(output, sent, problem):
    core = ControllerCore(policy=lambda o: np.array(output), robots=[0], robot=0, lidar_source="scan")
    core.on_odom(0.0, 0)
    core.on_scan(np.full(360, np.inf), 0.0, 2 * np.pi / 360, 0.0, 3.0, 0)
    core.on_color(0, 0)
    d = core.step(0)
    np.testing.assert_array_equal(d.cmd, sent)
    assert (d.problem is None) if problem is None else (problem in d.problem)


def test_bad_configuration_is_refused_naming_the_parameter():
    with pytest.raises(ValueError, match="robots: must include"):
        ControllerCore(policy=lambda o: o, robots=[1, 2], robot=0)
    with pytest.raises(ValueError, match="lidar_source"):
        ControllerCore(policy=lambda o: o, robots=[0], robot=0, lidar_source="camera")
    with pytest.raises(ValueError, match="input_timeout"):
        ControllerCore(policy=lambda o: o, robots=[0], robot=0, input_timeout=0.0)


def test_a_turtlebot_4_scan_reads_right_with_the_default_lidar_mounting():
    """The RPLIDAR of a TurtleBot 4 is yawed +90 deg: its beam 0 points to the robot's left. With the
    default ``scan_yaw`` the sectors are the robot's, as from a laser aligned with the base."""
    from turtlebot_controller.turtlebot4 import LIDAR_YAW

    aligned = cast_scan(POS[None], THETA[None], range_max=3.0)[0]
    mounted = cast_scan(POS[None], THETA[None] + LIDAR_YAW, range_max=3.0)[0]  # beams in the laser's frame
    angle_min, inc = beam_angles()
    for i in range(len(POS)):
        expected = sectors_from_scan(aligned[i], angle_min, inc, 3.0)
        core = ControllerCore(policy=lambda o: np.zeros(2), robots=[0], robot=0, lidar_source="scan",
                              scan_yaw=LIDAR_YAW)
        core.on_scan(mounted[i], angle_min, inc, 0.0, 3.0, 0)
        np.testing.assert_allclose(core.obs.sectors, expected, atol=2e-3)
        unmounted = ControllerCore(policy=lambda o: np.zeros(2), robots=[0], robot=0, lidar_source="scan",
                                   scan_yaw=0.0)
        unmounted.on_scan(mounted[i], angle_min, inc, 0.0, 3.0, 0)
        if (expected < 2.0).any():
            assert not np.allclose(unmounted.obs.sectors, expected, atol=2e-3)  # the wrong mounting misreads
