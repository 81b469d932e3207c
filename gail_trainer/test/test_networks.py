"""What each network may see: the policy only the local values, the discriminator only the swarm features."""
import numpy as np
import pytest
import torch as th

from feature_aggregator.joint_obs import LOCAL, SWARM
from gail_trainer.config import preset_config
from gail_trainer.export import export_policy, runtime_policy
from gail_trainer.networks import SwarmDiscriminator
from gail_trainer.spaces import action_space, observation_space, to_physical
from gail_trainer.training import make_env, make_ppo
from turtlebot_controller.policy_runtime import PolicyFormatError, load_policy


@pytest.fixture(scope="module")
def model():
    cfg = preset_config("paper", algo="ppo", mission="full_speed", out="unused", envs=2, timesteps=10_000)
    m = make_ppo(cfg, make_env(cfg))
    with th.no_grad():  # move the weights away from SB3's tiny initial action layer
        for p in m.policy.parameters():
            p.add_(th.randn_like(p) * 0.3)
    return m


def joint_batch(rng, n=256):
    obs = np.zeros((n, 34), dtype=np.float32)
    obs[:, LOCAL] = rng.uniform(0, 2, (n, 10))
    obs[:, SWARM] = rng.uniform(0, 50, (n, 23))
    return obs


def test_policy_ignores_the_swarm_features_but_not_the_local_values(model):
    rng = np.random.default_rng(0)
    obs = joint_batch(rng)
    other_swarm, other_local = obs.copy(), obs.copy()
    other_swarm[:, SWARM] = rng.uniform(-100, 100, (len(obs), 23))
    other_local[:, LOCAL] = rng.uniform(0, 2, (len(obs), 10))
    act = model.predict(obs, deterministic=True)[0]
    assert np.array_equal(model.predict(other_swarm, deterministic=True)[0], act)
    assert not np.allclose(model.predict(other_local, deterministic=True)[0], act)
    with th.no_grad():  # the paper's value function (shared extractor) too
        v = model.policy.predict_values(th.as_tensor(obs))
        assert th.equal(model.policy.predict_values(th.as_tensor(other_swarm)), v)


def test_discriminator_ignores_the_local_values_but_not_the_swarm_features_or_action():
    rng = np.random.default_rng(1)
    net = SwarmDiscriminator(observation_space(), action_space())
    obs = th.as_tensor(joint_batch(rng))
    acts = th.as_tensor(rng.uniform(-1, 1, (len(obs), 2)), dtype=th.float32)
    with th.no_grad():
        net.train()
        net(obs, acts, obs, th.zeros(len(obs)))  # fit the input RunningNorm once
        net.eval()
        logits = net(obs, acts, obs, th.zeros(len(obs)))
        other_local = obs.clone()
        other_local[:, LOCAL] = th.as_tensor(rng.uniform(0, 2, (len(obs), 10)), dtype=th.float32)
        assert th.equal(net(other_local, acts, other_local, th.zeros(len(obs))), logits)
        other_swarm = obs.clone()
        other_swarm[:, SWARM] += 10.0
        assert not th.allclose(net(other_swarm, acts, other_swarm, th.zeros(len(obs))), logits)
        assert not th.allclose(net(obs, -acts, obs, th.zeros(len(obs))), logits)
    assert logits.shape == (len(obs),)


def test_discriminator_normalises_features_inside_with_running_statistics():
    rng = np.random.default_rng(2)
    net = SwarmDiscriminator(observation_space(), action_space())
    obs = th.as_tensor(joint_batch(rng, 4096))
    acts = th.zeros((len(obs), 2))
    norm = net.mlp.normalize_input
    net.eval()
    net(obs, acts, obs, None)
    assert int(norm.count) == 0  # evaluating (rewarding the generator) does not update the statistics
    net.train()
    net(obs, acts, obs, None)
    assert int(norm.count) == len(obs)
    assert np.allclose(norm.running_mean[:23].numpy(), obs[:, SWARM].mean(0).numpy(), rtol=1e-3)


def test_exported_policy_is_the_deterministic_sb3_policy(model, tmp_path):
    rng = np.random.default_rng(3)
    obs = joint_batch(rng)
    path = export_policy(model.policy, tmp_path / "policy", {"mission": "full_speed"})
    loaded = load_policy(path)
    want = to_physical(model.predict(obs, deterministic=True)[0])
    assert np.allclose(loaded(obs[:, LOCAL]), want, atol=1e-5)
    assert np.allclose(runtime_policy(model.policy)(obs[:, LOCAL]), want, atol=1e-5)
    v, w = loaded(obs[0, LOCAL])  # one robot: a (v, w) pair within the limits
    assert 0.0 <= v <= 0.31 and -1.9 <= w <= 1.9
    assert loaded.metadata["mission"] == "full_speed" and load_policy(tmp_path / "policy.json").obs_dim == 10
    with pytest.raises(ValueError, match=r"shaped \(\.\.\., 10\)"):
        loaded(obs)


def test_policy_loader_names_missing_and_broken_files(tmp_path):
    with pytest.raises(PolicyFormatError, match="no such file"):
        load_policy(tmp_path / "nothing.npz")
    (tmp_path / "p.npz").write_bytes(b"")
    (tmp_path / "p.json").write_text('{"format": "something else"}')
    with pytest.raises(PolicyFormatError, match="format"):
        load_policy(tmp_path / "p.npz")
