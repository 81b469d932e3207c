"""The options beyond the paper: what the discriminator and the critic see, the gradient penalty, AIRL, presets."""
import argparse

import numpy as np
import pytest
import torch as th

from feature_aggregator.joint_obs import LOCAL, SWARM, TIME
from gail_trainer.config import PAPER_OPTIONS, TrainConfig, add_config_arguments, config_from_args, preset_config
from gail_trainer.export import runtime_policy
from gail_trainer.networks import SwarmCriticPolicy, SwarmDiscriminator
from gail_trainer.spaces import action_space, observation_space, to_physical
from gail_trainer.train import train
from gail_trainer.training import make_env, make_ppo
from swarm_interface.workspace import BAG_DIR


def joint_batch(rng, n=128):
    obs = np.zeros((n, 34), dtype=np.float32)
    obs[:, LOCAL] = rng.uniform(0, 2, (n, 10))
    obs[:, SWARM] = rng.uniform(0, 50, (n, 23))
    obs[:, TIME] = rng.uniform(0, 51, (n, 1))
    return th.as_tensor(obs)


def fitted(net, obs, acts, nxt):
    """Evaluate ``net`` after fitting its input normalisation once."""
    with th.no_grad():
        net.train()
        net(obs, acts, nxt, None)
        net.eval()
        return lambda o, a, n: net(o, a, n, None)


def test_transition_discriminator_sees_the_change_and_the_time_and_without_action_ignores_it():
    rng = np.random.default_rng(0)
    obs, nxt = joint_batch(rng), joint_batch(rng)
    acts = th.as_tensor(rng.uniform(-1, 1, (len(obs), 2)), dtype=th.float32)
    net = SwarmDiscriminator(observation_space(), action_space(), transition=True, time=True, action=False)
    logit = fitted(net, obs, acts, nxt)
    with th.no_grad():
        base = logit(obs, acts, nxt)
        assert th.equal(logit(obs, -acts, nxt), base)  # states only
        other_local = nxt.clone()
        other_local[:, LOCAL] += 1.0
        assert th.equal(logit(obs, acts, other_local), base)  # never a local value
        later = nxt.clone()
        later[:, SWARM] += 5.0
        assert not th.allclose(logit(obs, acts, later), base)  # the change of the features
        older = obs.clone()
        older[:, TIME] += 10.0
        assert not th.allclose(logit(older, acts, nxt), base)  # the time
    paper = SwarmDiscriminator(observation_space(), action_space())
    paper_logit = fitted(paper, obs, acts, nxt)
    with th.no_grad():
        assert th.equal(paper_logit(obs, acts, later), paper_logit(obs, acts, nxt))
        assert th.equal(paper_logit(older, acts, nxt), paper_logit(obs, acts, nxt))


def test_normalized_logits_are_the_forward_pass_with_a_gradient_to_the_inputs():
    rng = np.random.default_rng(1)
    obs, nxt = joint_batch(rng), joint_batch(rng)
    acts = th.as_tensor(rng.uniform(-1, 1, (len(obs), 2)), dtype=th.float32)
    net = SwarmDiscriminator(observation_space(), action_space(), transition=True, time=True)
    fitted(net, obs, acts, nxt)
    logits, xn = net.normalized_logits(net.inputs(obs, acts, nxt))
    assert th.allclose(logits, net(obs, acts, nxt, None)) and xn.shape == (len(obs), 23 * 2 + 1 + 2)
    grad, = th.autograd.grad(logits.sum(), xn)
    assert grad.abs().sum() > 0


def test_the_centralised_critic_reads_the_swarm_the_actor_does_not_and_exports_as_before():
    cfg = TrainConfig(algo="ppo", mission="aggregation", out="unused", envs=2, critic="swarm")
    model = make_ppo(cfg, make_env(cfg))
    assert isinstance(model.policy, SwarmCriticPolicy)
    rng = np.random.default_rng(2)
    obs = joint_batch(rng)
    model.policy.set_training_mode(True)
    with th.no_grad():
        model.policy.predict_values(obs)  # fit the critic's input normalisation
    model.policy.set_training_mode(False)
    other_swarm = obs.clone()
    other_swarm[:, SWARM] += 7.0
    other_time = obs.clone()
    other_time[:, TIME] += 20.0
    with th.no_grad():
        v = model.policy.predict_values(obs)
        assert not th.allclose(model.policy.predict_values(other_swarm), v)
        assert not th.allclose(model.policy.predict_values(other_time), v)
        act = model.policy._predict(obs, deterministic=True)
        assert th.equal(model.policy._predict(other_swarm, deterministic=True), act)
        assert th.equal(model.policy._predict(other_time, deterministic=True), act)
    runtime = runtime_policy(model.policy)
    assert runtime.obs_dim == 10
    assert np.allclose(runtime(obs[:, LOCAL].numpy()), to_physical(model.predict(obs.numpy(), deterministic=True)[0]),
                       atol=1e-5)


@pytest.mark.parametrize("options", [
    {"disc_transition": True, "disc_time": True, "disc_action": False, "disc_grad_penalty": 10.0, "critic": "swarm"},
    {"adversary": "airl", "disc_grad_penalty": 1.0},
])
def test_a_short_run_with_the_options_trains(tmp_path, options):
    cfg = TrainConfig(algo="gail", mission="aggregation", out=str(tmp_path / "run"),
                      demos=(str(BAG_DIR / "aggregation" / "demo"),), envs=2, timesteps=2 * 3 * 51 * 3, snapshots=3,
                      demo_rollouts=2, demo_batch_size=64, **options)
    train(cfg, progress=False)
    rounds = (tmp_path / "run" / "rounds.csv").read_text().splitlines()
    assert len(rounds) == 4
    assert all(np.isfinite(float(x)) for line in rounds[1:] for x in line.split(",")[5:])


def test_presets_start_from_the_paper_or_the_default_and_explicit_options_win():
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, algo="gail")
    common = ["--mission", "aggregation", "--out", "runs/x", "--demos", "a"]
    paper = config_from_args(parser.parse_args([*common, "--preset", "paper"]))
    assert {k: getattr(paper, k) for k in PAPER_OPTIONS} == PAPER_OPTIONS
    default = config_from_args(parser.parse_args(common))
    assert default == TrainConfig(algo="gail", mission="aggregation", out="runs/x", demos=("a",))
    mixed = config_from_args(parser.parse_args([*common, "--preset", "paper", "--critic", "swarm"]))
    assert mixed.critic == "swarm" and mixed.disc_transition is False
    with pytest.raises(ValueError, match="preset: must be one of default, paper"):
        preset_config("best")
    with pytest.raises(ValueError, match="critic: must be one of"):
        TrainConfig(algo="ppo", critic="global")
