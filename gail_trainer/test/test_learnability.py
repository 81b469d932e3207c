"""Learnability of the foraging demonstration: held-out behaviour cloning per observation set (tiny budgets)."""
from __future__ import annotations

import numpy as np
import pytest
import torch as th

from gail_trainer.bc_policy import BCRegressor, load_into_sb3, save_runtime
from gail_trainer.learnability import (
    demonstration_rollout,
    markdown_table,
    measure_all,
    perturbed_dataset,
    rollout_dataset,
)
from swarm_robot.observation_sets import observation_labels
from turtlebot_controller.policy_runtime import load_policy

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_heading_and_patch_memory_explain_more_held_out_action_variance_than_the_paper_observation():
    paper, patch = measure_all(("paper", "heading_patch"), train_seeds=range(40), test_seeds=range(100, 110),
                               eval_seeds=(100,), epochs=60, seed=0)
    for r in (paper, patch):
        assert (r.n_train, r.n_test) == (40 * 3 * 51, 10 * 3 * 51)
        assert r.mse_v < r.trivial_mse_v and r.mse_w < r.trivial_mse_w
        assert 0.3 < r.explained < 0.9 and 0.3 < r.explained_after_start < 0.95
        assert np.isclose(r.explained, 1 - (r.mse_v + r.mse_w) / (r.trivial_mse_v + r.trivial_mse_w))
        assert len(r.bc_returns) == 1 and r.demo_return_mean > 150
    assert (paper.n_inputs, patch.n_inputs) == (10, 14)
    assert (paper.trivial_mse_v, paper.trivial_mse_w) == (patch.trivial_mse_v, patch.trivial_mse_w)  # same actions
    assert patch.explained > paper.explained + 0.01, (patch.explained, paper.explained)
    assert patch.explained_after_start > paper.explained_after_start + 0.01
    table = markdown_table([paper, patch])
    assert table.count("\n") == 3 and "| heading_patch |" in table


def test_off_the_demonstrators_path_the_heading_and_the_patch_memory_each_tell_more_of_its_correction():
    paper, heading, patch = measure_all(("paper", "heading", "heading_patch"), states=("perturbed",),
                                        train_seeds=range(10), test_seeds=range(100, 110), eval_seeds=(100,), epochs=60)
    assert all(r.states == "perturbed" and r.n_train == 10 * 3 * 51 for r in (paper, heading, patch))
    assert paper.explained + 0.05 < heading.explained < patch.explained - 0.03, (paper, heading, patch)
    assert paper.explained_after_start + 0.05 < heading.explained_after_start < patch.explained_after_start - 0.03


def test_perturbed_states_are_the_experts_own_where_it_drives_and_labelled_by_its_lookahead():
    x, y, env, step = perturbed_dataset(range(7, 9), "heading_patch", beta=1.0)
    dx, dy, denv, dstep = rollout_dataset(demonstration_rollout(range(7, 9)), "heading_patch")
    # the same samples in another order: (step, env, robot) against (env, robot, step)
    order = np.lexsort((np.tile(np.arange(3), 2 * 51), env, step))
    dorder = np.lexsort((np.repeat(np.tile(np.arange(3), 2), 51), denv, dstep))
    assert np.array_equal(x[order], dx[dorder]) and np.array_equal(y[order], dy[dorder])


def test_the_dataset_is_the_trainers_demonstration_path_sliced_to_what_the_policy_reads():
    rollout = demonstration_rollout(range(3, 5))
    x, y, env, step = rollout_dataset(rollout, "heading_patch")
    assert x.shape == (2 * 3 * 51, 14) and y.shape == (2 * 3 * 51, 2)
    k = 4  # env 1, robot 1
    sel = slice(k * 51, (k + 1) * 51)
    assert np.array_equal(x[sel, :10], rollout.obs[:-1, 1, 1])
    assert np.allclose(x[sel, 10], np.cos(rollout.theta[:-1, 1, 1]), atol=1e-6)
    assert np.array_equal(env[sel], np.ones(51)) and np.array_equal(step[sel], np.arange(51))
    assert np.allclose(y[sel, 0], 2 * rollout.acts[:, 1, 1, 0] / 0.31 - 1, atol=1e-5)


def test_the_cloned_actor_is_an_exported_policy_and_an_sb3_actor(tmp_path):
    from gail_trainer.config import TrainConfig
    from gail_trainer.export import runtime_policy
    from gail_trainer.training import make_env, make_ppo

    rng = np.random.default_rng(0)
    x = rng.normal([0.2, 1, 1, 1, 1, 1, 0.5, 0.2, 0.2, 0.1, 0, 0, 0.3, 0.3], 0.5, size=(300, 14)).astype(np.float32)
    y = np.tanh(x[:, :2] - x[:, 10:12]).astype(np.float32)
    bc = BCRegressor(14, seed=3)
    first = bc.fit(x, y, epochs=1)
    last = bc.fit(x, y, epochs=30)
    assert last < first and bc.epochs == 31
    policy = bc.runtime("heading_patch")
    assert policy.obs_labels == observation_labels("heading_patch")
    assert np.allclose(np.clip(policy.normalized(x), -1, 1), bc.predict(x), atol=1e-9)
    assert np.allclose(policy.normalized(x), bc.net(th.from_numpy((x - bc.mean) / bc.std)).detach().numpy(), atol=1e-5)
    loaded = load_policy(save_runtime(policy, tmp_path / "bc"))
    assert np.allclose(loaded(x), policy(x), atol=1e-5)

    cfg = TrainConfig(algo="ppo", mission="foraging", observation="heading_patch", envs=1, out=str(tmp_path / "run"))
    env = make_env(cfg)
    model = make_ppo(cfg, env)
    load_into_sb3(policy, model.policy)
    copied = runtime_policy(model.policy)
    assert np.allclose(copied(x), policy(x), atol=1e-5)
    joint = np.concatenate((x[:, :10], np.zeros((len(x), 24), np.float32), x[:, 10:]), axis=1)
    actions, _ = model.predict(joint, deterministic=True)
    assert np.allclose(actions, np.clip(policy.normalized(x), -1, 1), atol=1e-5)
    env.close()
