"""DAgger with the scripted foraging demonstrator as an interactive expert (tiny budgets)."""
from __future__ import annotations

import numpy as np
import pytest

from gail_trainer.bc_policy import BCRegressor, save_runtime
from gail_trainer.dagger import LABELS, Demonstrator, collect, dagger, finetune_ppo
from gail_trainer.learnability import demonstration_rollout
from gail_trainer.rollouts import run_policy, runtime_actor
from gail_trainer.swarm_task import mission_arena
from swarm_robot.observation_sets import extend_observations
from turtlebot_controller.policy_runtime import load_policy

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def demo() -> Demonstrator:
    return Demonstrator.from_bag()


@pytest.fixture(scope="module")
def learner(demo):
    """A rough learner: 20 epochs of behaviour cloning of 3 scripted episodes."""
    x, y = collect(demo, seeds=range(3), beta=1.0).dataset()
    bc = BCRegressor(x.shape[1], seed=0)
    bc.fit(x, y, epochs=20)
    return bc.runtime("heading_patch")


@pytest.mark.parametrize("label", LABELS)
def test_with_beta_one_the_expert_labels_are_the_scripted_rollouts_actions(demo, label):
    seeds = range(4, 7)
    col = collect(demo, seeds=seeds, beta=1.0, observation="heading_patch", label=label)
    scripted = demonstration_rollout(seeds)  # bags/foraging/demo re-executed by bag_demonstrations
    assert col.expert_mask.all()
    assert np.array_equal(col.labels, scripted.acts)
    assert np.array_equal(col.rollout.acts, scripted.acts)
    assert np.array_equal(col.rollout.obs, extend_observations("heading_patch", scripted.obs, scripted.theta))
    assert np.array_equal(col.rollout.returns, scripted.returns) and scripted.returns.min() > 150


def test_with_beta_zero_the_learner_drives_as_in_run_policy_and_the_expert_only_labels(demo, learner):
    seeds = (20, 21)
    col = collect(demo, seeds=seeds, beta=0.0, policy=learner, observation="heading_patch")
    ref = run_policy(runtime_actor(learner), arena=mission_arena("foraging"), seeds=seeds, observation="heading_patch")
    assert not col.expert_mask.any()
    assert np.array_equal(col.rollout.obs, ref.obs) and np.array_equal(col.rollout.returns, ref.returns)
    assert np.allclose(col.rollout.acts, ref.acts, atol=1e-12)
    assert np.abs(col.labels - col.rollout.acts).max() > 0.5  # the expert would have done otherwise


def test_in_a_mixture_the_robots_the_expert_drives_execute_exactly_its_labels(demo, learner):
    col = collect(demo, seeds=(30, 31), beta=0.5, policy=learner, rng=np.random.default_rng(1))
    mask = col.expert_mask
    assert 0.3 < mask.mean() < 0.7
    assert np.array_equal(col.rollout.acts[mask], col.labels[mask])
    # a learner period holds one command for the whole period
    assert np.allclose(col.rollout.acts[~mask], learner(col.rollout.obs[:-1][~mask]), atol=1e-12)
    again = collect(demo, seeds=(30, 31), beta=0.5, policy=learner, rng=np.random.default_rng(1))
    assert np.array_equal(again.labels, col.labels) and np.array_equal(again.expert_mask, mask)


def test_two_dagger_iterations_aggregate_and_export(tmp_path):
    res = dagger(iterations=2, envs=2, epochs_first=10, epochs=5, eval_seeds=(100,), test_seeds=(200,), seed=0)
    first, second = res.iterations
    assert (first.beta, second.beta) == (1.0, 0.5)
    assert (first.samples, second.samples) == (2 * 3 * 51, 2 * 2 * 3 * 51)
    assert np.isnan(first.learner_agreement_mse) and second.learner_agreement_mse > 0
    assert res.data[0].shape == (second.samples, 14) and res.data[1].shape == (second.samples, 2)
    assert np.abs(res.data[1]).max() <= 1.0
    assert res.best_iteration in (0, 1) and len(res.test_returns) == 1
    assert res.regressor.epochs == 15
    loaded = load_policy(save_runtime(res.policy, tmp_path / "dagger"))
    assert loaded.observation == "heading_patch"
    x = res.data[0][:50]
    assert np.allclose(loaded(x), res.policy(x), atol=1e-5)


def test_ppo_fine_tuning_starts_from_the_given_actor(learner):
    res = finetune_ppo(learner, timesteps=2 * 306, envs=2, critic_rounds=1, eval_seeds=(100,), seed=0)
    assert len(res.returns_initial) == len(res.returns_final) == 1
    assert [t for t, _ in res.history] == [306, 3 * 306]
    x = np.random.default_rng(0).normal(0.5, 0.5, size=(20, 14))
    # the SB3 actor starts as the learner, and the critic warm-up leaves it unchanged
    assert np.allclose(res.warm_policy(x), learner(x), atol=1e-5)
    assert not np.allclose(res.policy.weights[0], learner.weights[0], atol=1e-6)  # PPO moved it afterwards
