"""Command limits: over-limit, reverse, NaN and inf commands never integrate outside (v, w) limits."""
from __future__ import annotations

import numpy as np
import pytest
from sim_testing import open_arena

from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW, V_MAX, W_MAX, clamp_action
from swarm_sim_node.engine import SwarmSim

NAN, INF = np.nan, np.inf


@pytest.mark.parametrize(("command", "expected"), [
    ((0.2, 1.0), (0.2, 1.0)),
    ((1.0, 0.0), (V_MAX, 0.0)),
    ((-0.5, 0.5), (0.0, 0.5)),
    ((0.1, 10.0), (0.1, W_MAX)),
    ((0.1, -10.0), (0.1, -W_MAX)),
    ((NAN, 1.0), (0.0, 0.0)),
    ((0.2, NAN), (0.0, 0.0)),
    ((INF, 0.0), (0.0, 0.0)),
    ((0.2, -INF), (0.0, 0.0)),
    ((-INF, INF), (0.0, 0.0)),
])
def test_clamp_action(command, expected):
    assert clamp_action(np.array(command)).tolist() == pytest.approx(expected)


def test_clamp_action_is_elementwise_and_respects_a_lower_speed_cap():
    cmd = np.array([[[0.3, 0.0], [NAN, 0.0]], [[0.05, 3.0], [0.2, -0.4]]])
    out = clamp_action(cmd, v_max=0.1)
    assert out.shape == (2, 2, 2)
    assert out == pytest.approx(np.array([[[0.1, 0.0], [0.0, 0.0]], [[0.05, W_MAX], [0.1, -0.4]]]))
    assert clamp_action(cmd, v_max=5.0)[0, 0, 0] == pytest.approx(0.3)  # never above the robot's V_MAX
    assert ACTION_LOW.tolist() == [0.0, -W_MAX] and ACTION_HIGH.tolist() == [V_MAX, W_MAX]


def one_step_each(commands: list[tuple[float, float]], **sim_kwargs):
    """Run one physics step with robot e of env e at the origin heading +x holding ``commands[e]``."""
    e = len(commands)
    sim = SwarmSim(open_arena(), n_envs=e, n_robots=1, seed=0, **sim_kwargs)
    sim.set_state(np.zeros((e, 1, 2)), np.zeros((e, 1)))
    sim.set_command(np.array(commands, dtype=float)[:, None, :])
    held = sim.cmd.copy()
    sim.physics_step()
    return sim, held


def test_engine_holds_clamped_commands_and_integrates_within_limits():
    commands = [(1.0, 0.0), (-0.5, 0.0), (0.1, 20.0), (0.1, -20.0), (NAN, 1.0), (0.3, NAN),
                (INF, 0.0), (0.2, INF), (-INF, -INF), (0.2, 0.5)]
    sim, held = one_step_each(commands)
    dt = sim.physics_dt
    assert held[:, 0] == pytest.approx(np.array(
        [[V_MAX, 0.0], [0.0, 0.0], [0.1, W_MAX], [0.1, -W_MAX], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0.2, 0.5]]))
    moved = np.hypot(*sim.pos[:, 0].T)
    assert np.all(moved <= V_MAX * dt + 1e-9)
    assert np.all(np.abs(sim.theta[:, 0]) <= W_MAX * dt + 1e-9)
    assert np.all(sim.speed <= V_MAX) and np.all(sim.speed >= 0)
    assert moved[0] == pytest.approx(V_MAX * dt)
    assert sim.theta[2, 0] == pytest.approx(W_MAX * dt) and sim.theta[3, 0] == pytest.approx(-W_MAX * dt)
    # reverse and non-finite commands: the robot neither moves nor turns
    for e in (1, 4, 5, 6, 7, 8):
        assert sim.pos[e, 0].tolist() == [0.0, 0.0] and sim.theta[e, 0] == 0.0 and sim.speed[e, 0] == 0.0


def test_reverse_command_never_drives_backwards():
    sim, _ = one_step_each([(-0.31, 0.0)])
    for _ in range(20):
        sim.physics_step()
    assert sim.pos[0, 0].tolist() == [0.0, 0.0]


def test_nan_after_motion_stops_the_robot():
    sim, _ = one_step_each([(0.2, 0.3)])
    here, heading = sim.pos.copy(), sim.theta.copy()
    sim.set_command(np.array([[[NAN, 0.3]]]))
    for _ in range(5):
        sim.physics_step()
    assert np.array_equal(sim.pos, here) and np.array_equal(sim.theta, heading)
    assert sim.speed[0, 0] == 0.0


def test_sim_speed_cap():
    sim, held = one_step_each([(0.3, 0.0)], v_max=0.1)
    assert held[0, 0, 0] == pytest.approx(0.1)
    assert sim.pos[0, 0, 0] == pytest.approx(0.1 * sim.physics_dt)
    assert sim.speed[0, 0] == pytest.approx(0.1)
