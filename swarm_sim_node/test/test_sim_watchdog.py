"""The cmd_vel watchdog's boundary, in simulated time (physics steps), without DDS."""
from fractions import Fraction

import numpy as np
import pytest

from swarm_robot.arena import Arena
from swarm_sim_node.engine import SwarmSim
from swarm_sim_node.watchdog import CommandWatchdog


def held_steps(timeout: str, dt: str) -> int:
    """Physics steps after the arrival step that still start with the command at most ``timeout`` old (exact)."""
    return int(Fraction(timeout) // Fraction(dt))


@pytest.mark.parametrize("timeout, dt", [("0.5", "0.1"), ("0.25", "0.1"), ("0.3", "0.1"), ("0.05", "0.1"),
                                         ("1.0", "0.02"), ("0.7", "0.1")])
def test_a_command_drives_exactly_the_steps_it_is_at_most_timeout_old_at(timeout, dt):
    k = held_steps(timeout, dt)
    dog = CommandWatchdog(n_robots=2, physics_dt=float(dt), timeout=float(timeout))
    assert dog.hold_steps == k
    for arrival in range(0, 5000, 13):  # late clocks too: no drift of a float clock decides the boundary
        dog.receive(1, 0.2, -1.0, step=arrival)
        driven = [s for s in range(arrival - 3, arrival + k + 5) if dog.commands(s)[1].any()]
        assert driven == list(range(arrival, arrival + k + 1)), arrival
        assert not dog.commands(arrival)[0].any()  # robot 0 never commanded
        assert dog.commands(arrival + k).tolist()[1] == [0.2, -1.0]


def test_a_newer_command_restarts_the_age_and_a_reset_forgets_every_command():
    dog = CommandWatchdog(n_robots=1, physics_dt=0.1, timeout=0.5)
    dog.receive(0, 0.1, 0.0, step=10)
    dog.receive(0, 0.3, 0.5, step=14)
    assert dog.commands(19).tolist() == [[0.3, 0.5]] and not dog.commands(20).any()
    dog.timeout = 0.2  # a parameter change applies to the command already held
    assert dog.commands(16).any() and not dog.commands(17).any()
    dog.clear()
    assert not dog.commands(14).any()
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="cmd_timeout must be a positive number"):
            dog.timeout = bad


def test_one_command_moves_a_simulated_robot_for_the_timeout_then_it_stands():
    dt, timeout, v = 0.1, 0.5, 0.2
    sim = SwarmSim(Arena(mission="standing_still", name="empty"), n_envs=1, n_robots=1, physics_dt=dt)
    sim.set_state(np.zeros((1, 1, 2)), np.zeros((1, 1)))
    dog = CommandWatchdog(n_robots=1, physics_dt=dt, timeout=timeout)
    xs = []
    for step in range(20):
        if step == 3:
            dog.receive(0, v, 0.0, step=step)
        sim.set_command(dog.commands(step)[None])
        sim.physics_step()
        xs.append(sim.pos[0, 0, 0])
    moved = np.flatnonzero(np.diff(np.concatenate(([0.0], xs))) > 0)
    assert moved.tolist() == [3, 4, 5, 6, 7, 8]  # the arrival step and 5 more: 0.6 s of driving
    assert xs[-1] == pytest.approx(6 * v * dt, abs=1e-12)
