"""The hardware protection layer modelled in the simulator core."""
import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import RADIUS, V_MAX
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.scan import arena_segments, cast_protection_scan, cast_walls

ARENA = Arena(mission="full_speed", name="empty")


def drive_forward(sim: SwarmSim, seconds: float) -> np.ndarray:
    """Hold full speed ahead; the bumper contacts (E, N) of the whole run."""
    contact = np.zeros((sim.n_envs, sim.n_robots), dtype=bool)
    for _ in range(int(round(seconds / sim.physics_dt))):
        sim.set_command(np.broadcast_to([V_MAX, 0.0], (sim.n_envs, sim.n_robots, 2)))
        sim.physics_step()
        contact |= sim.read_bumper()
    return contact


def scene(protection: bool) -> SwarmSim:
    """Env 0: a robot heading at the wall x = 2; env 1: two robots head-on."""
    guard = HardwareProtection(shape=(2, 2)) if protection else None
    sim = SwarmSim(ARENA, n_envs=2, n_robots=2, protection=guard)
    sim.set_state(np.array([[[1.0, 0.0], [-1.5, -1.5]], [[-0.8, 0.3], [0.8, 0.3]]]),
                  np.array([[0.0, -2.4], [0.0, np.pi]]))
    return sim


def test_a_scene_that_collides_without_protection_does_not_with_it():
    unprotected = drive_forward(scene(False), 12.0)
    assert unprotected[0, 0] and unprotected[1].all(), "the scene must collide without protection"
    sim = scene(True)
    contact = drive_forward(sim, 12.0)
    assert not contact[0, 0] and not contact[1].any()
    assert sim.protection.events[0, 0] >= 1 and (sim.protection.events[1] >= 1).all()
    # it stopped in front of the wall and turned, within the clearance it keeps
    assert sim.pos[0, 0, 0] < 2.0 - RADIUS


def test_protection_leaves_free_driving_alone_and_is_batch_independent():
    free = SwarmSim(ARENA, n_envs=1, n_robots=1, protection=HardwareProtection(shape=(1, 1)))
    free.set_state(np.array([[[-1.5, 0.0]]]), np.array([[0.0]]))
    drive_forward(free, 5.0)
    np.testing.assert_allclose(free.pos[0, 0], [-1.5 + 5.0 * V_MAX, 0.0], atol=1e-9)
    assert free.protection.events.sum() == 0
    # env 1 of a batch moves exactly as the same scene alone
    batch, alone = scene(True), SwarmSim(ARENA, n_envs=1, n_robots=2, protection=HardwareProtection(shape=(1, 2)))
    alone.set_state(np.array([[[-0.8, 0.3], [0.8, 0.3]]]), np.array([[0.0, np.pi]]))
    drive_forward(batch, 6.0)
    drive_forward(alone, 6.0)
    np.testing.assert_array_equal(batch.pos[1], alone.pos[0])


def test_protection_scan_sees_walls_and_robots_in_the_front_cone():
    pos = np.array([[[1.7, 0.0], [1.0, 0.0]]])  # robot 0 faces the wall x = 2, 0.3 m from its centre
    theta = np.array([[0.0, 0.0]])
    ranges, angle_min, inc = cast_protection_scan(pos, theta, arena_segments(ARENA), half_angle=np.deg2rad(50),
                                                  range_max=1.0)
    ahead = int(round(-angle_min / inc))
    np.testing.assert_allclose(ranges[0, 0, ahead], 0.3, atol=1e-6)
    np.testing.assert_allclose(ranges[0, 1, ahead], 0.7 - RADIUS, atol=1e-6)  # robot 1 sees robot 0's back
    full = cast_walls(pos, theta, arena_segments(ARENA), beams=360, range_max=10.0)
    np.testing.assert_allclose(full[0, 0, [0, 90, 180, 270]], [0.3, 2.0, 3.7, 2.0], atol=1e-5)
