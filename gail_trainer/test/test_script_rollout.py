"""Replaying a script in-process: alignment, timing, seeds and the recorded arrays."""
import numpy as np
import pytest

from feature_aggregator.features import N_FEATURES, SwarmFeatures
from feature_aggregator.rewards import feature_reward
from gail_trainer.rollouts import run_policy
from gail_trainer.swarm_task import mission_arena
from swarm_bags.rollout import rollout_script
from swarm_behaviors.commands import Command, CommandError
from swarm_behaviors.controller import SwarmBehaviors
from swarm_behaviors.missions import demo_script
from swarm_behaviors.script import DemoScript, ScriptEvent
from swarm_robot.robot_model import OBS_DIM, V_MAX
from swarm_sim_node.engine import SwarmSim

RANDOM_ALL = DemoScript(events=(ScriptEvent(0.0, Command(behavior="random")),))
ARENA = mission_arena("full_speed")


def test_shapes_dtypes_and_alignment():
    r = rollout_script(RANDOM_ALL, arena=ARENA, n_envs=2, n_robots=3, seeds=[0, 1], duration=10.0)
    assert r.obs.shape == (11, 2, 3, OBS_DIM) and r.obs.dtype == np.float32
    assert r.features.shape == (11, 2, N_FEATURES)
    assert r.acts.shape == (10, 2, 3, 2) and r.rewards.shape == (10, 2)
    assert r.pos.shape == (11, 2, 3, 2) and r.theta.shape == (11, 2, 3)
    assert r.seeds == (0, 1) and r.mission == "full_speed" and r.n_steps == 10
    assert np.array_equal(r.returns, r.rewards.sum(0))
    assert np.allclose(r.rewards, feature_reward("full_speed", r.features[1:]))
    assert np.allclose(r.features[:, :, 0], r.obs[..., 0].mean(-1))  # average speed = mean of the |v| observations
    assert (r.features[0, :, 2:18] == 0).all()  # the reset state is registered with dt = 0


def test_rollout_matches_a_step_by_step_replay():
    seed = 7
    r = rollout_script(RANDOM_ALL, arena=ARENA, n_envs=1, n_robots=3, seeds=[seed], duration=6.0)
    sim = SwarmSim(ARENA, n_envs=1, n_robots=3, seed=seed)
    sim.rng = np.random.default_rng(seed)
    sim.set_state(*sim.spawn(1))
    assert np.array_equal(r.pos[0], sim.pos)  # env 0 spawns from default_rng(seed)
    ctl = SwarmBehaviors(n_envs=1, n_robots=3, arena=ARENA, seed=[seed])
    ctl.apply(RANDOM_ALL.events[0].command)
    pos, cmd, bumper = [], [], []
    contact = np.zeros((1, 3), dtype=bool)
    for _ in range(60):
        sim.set_command(ctl.act(pos=sim.pos, theta=sim.theta, bumper=contact, dt=0.1))
        cmd.append(sim.cmd.copy())
        sim.physics_step()
        contact = sim.read_bumper()
        pos.append(sim.pos.copy())
        bumper.append(contact)
    pos, cmd, bumper = np.stack(pos), np.stack(cmd), np.stack(bumper)
    assert np.allclose(r.pos[1:, 0], pos[9::10, 0])
    assert np.allclose(r.acts[:, 0], cmd[:, 0].reshape(6, 10, 3, 2).mean(1))
    bumped = bumper[:, 0].reshape(6, 10, 3).any(1)
    assert bumped.any() and np.array_equal(r.obs[1:, 0, :, -1] == 1, bumped)


def test_event_applies_at_its_time_mid_period():
    script = DemoScript(events=(ScriptEvent(2.5, Command(behavior="random")),))
    r = rollout_script(script, arena=ARENA, n_envs=1, n_robots=3, seeds=0, duration=5.0)
    assert (r.acts[:2] == 0).all()
    assert np.allclose(r.acts[2, 0, :, 0], V_MAX / 2, atol=0.01)  # 5 of 10 physics steps driving
    assert (r.features[:3, 0, 0] == 0).all() and r.features[3, 0, 0] > 0


def test_events_after_the_duration_never_apply():
    script = DemoScript(events=(ScriptEvent(0.0, Command(behavior="random")),
                                ScriptEvent(60.0, Command(behavior="stop"))))
    r = rollout_script(script, arena=ARENA, n_envs=1, n_robots=3, seeds=0, duration=3.0)
    assert (r.acts[:, :, :, 0] > 0).any()


def test_seeds_give_independent_reproducible_rollouts():
    a = rollout_script(RANDOM_ALL, arena=ARENA, n_envs=3, n_robots=3, seeds=5, duration=20.0)
    b = rollout_script(RANDOM_ALL, arena=ARENA, n_envs=3, n_robots=3, seeds=[5, 6, 7], duration=20.0)
    lone = rollout_script(RANDOM_ALL, arena=ARENA, n_envs=1, n_robots=3, seeds=[6], duration=20.0)
    assert np.array_equal(a.obs, b.obs) and np.array_equal(a.pos, b.pos) and np.array_equal(a.acts, b.acts)
    assert np.array_equal(lone.pos[:, 0], a.pos[:, 1]) and np.array_equal(lone.acts[:, 0], a.acts[:, 1])
    assert not np.allclose(a.pos[0, 0], a.pos[0, 1])  # different spawns
    assert not np.allclose(a.features[:, 0], a.features[:, 1])


def test_script_is_checked_against_the_swarm_before_running():
    script = DemoScript(events=(ScriptEvent(0.0, Command(behavior="stop", robots=(3,))),))
    with pytest.raises(CommandError) as err:
        rollout_script(script, arena=ARENA, n_envs=1, n_robots=3, seeds=0)
    assert err.value.field == "events[0].command.robots[0]"
    with pytest.raises(ValueError, match="multiple of the control period"):
        rollout_script(RANDOM_ALL, arena=ARENA, n_envs=1, n_robots=3, seeds=0, duration=10.5)
    with pytest.raises(ValueError, match="one seed per env"):
        rollout_script(RANDOM_ALL, arena=ARENA, n_envs=2, n_robots=3, seeds=[1])


def test_run_policy_holds_the_clamped_action_for_the_period():
    seen = []

    def act(local, features):
        seen.append(local.copy())
        return np.broadcast_to([1.0, 0.5], (*local.shape[:2], 2))

    r = run_policy(act, arena=ARENA, seeds=[0, 1], episode_seconds=4.0)
    assert len(seen) == 4 and np.array_equal(seen[0], r.obs[0]) and np.array_equal(seen[3], r.obs[3])
    assert np.allclose(r.acts[..., 0], V_MAX) and np.allclose(r.acts[..., 1], 0.5)
    assert np.array_equal(r.pos[0], rollout_script(RANDOM_ALL, arena=ARENA, n_envs=2, n_robots=3,
                                                   seeds=[0, 1], duration=1.0).pos[0])

def test_foraging_features_and_rewards_come_from_the_shared_cores():
    arena = mission_arena("foraging")
    r = rollout_script(demo_script("foraging"), arena=arena, n_envs=1, n_robots=3, seeds=[0])
    feats = SwarmFeatures(n_envs=1, n_robots=3)
    sim = SwarmSim(arena, n_envs=1, n_robots=3)
    expected = [feats.update(positions=r.pos[0], speeds=r.obs[0, ..., 0], colors=sim.ground_color(r.pos[0]), dt=0.0)]
    for t in range(1, r.n_steps + 1):
        expected.append(feats.update(positions=r.pos[t], speeds=r.obs[t, ..., 0], colors=sim.ground_color(r.pos[t]),
                                     dt=1.0))
    assert np.allclose(np.stack(expected), r.features, atol=1e-6)
    assert r.features[-1, 0, 18:22].sum() > 0 and r.returns[0] > 0
