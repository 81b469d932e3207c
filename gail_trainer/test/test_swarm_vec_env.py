"""The agent-slot VecEnv over the in-process simulator: layout, episodes, rewards, seeds."""
import numpy as np
import pytest

from feature_aggregator.joint_obs import LOCAL, SWARM
from feature_aggregator.rewards import feature_reward
from gail_trainer.rollouts import run_policy
from gail_trainer.sim_backend import LocalSim
from gail_trainer.spaces import to_normalized, to_physical
from gail_trainer.swarm_task import SwarmTask, mission_arena
from gail_trainer.swarm_vec_env import SwarmVecEnv
from swarm_bags.rollout import rollout_script
from swarm_behaviors.script import parse_script


def make_env(mission="full_speed", envs=4, robots=3, seconds=6.0, seed=3, shards=None):
    arena = mission_arena(mission)
    backend = LocalSim(arena, shards=shards or (envs,), n_robots=robots)
    return SwarmVecEnv(SwarmTask(mission=mission, backend=backend, episode_seconds=seconds,
                                 bounds=arena.bounds), seed=seed)


def test_action_scaling_round_trips_and_clips():
    phys = np.array([[0.0, -1.9], [0.31, 1.9], [0.155, 0.0]])
    assert np.allclose(to_physical(to_normalized(phys)), phys, atol=1e-6)
    assert np.allclose(to_physical(np.array([[-3.0, 5.0]])), [[0.0, 1.9]])
    assert np.allclose(to_normalized(np.array([[0.155, 0.95]])), [[0.0, 0.5]])


def test_slots_are_env_major_and_share_the_env_reward_and_features():
    env = make_env(envs=4, robots=3)
    obs = env.reset()
    assert obs.shape == (12, 34) and obs.dtype == np.float32
    rng = np.random.default_rng(0)
    obs, rew, done, infos = env.step(rng.uniform(-1, 1, (12, 2)).astype(np.float32))
    feats = obs[:, SWARM].reshape(4, 3, 23)
    assert np.array_equal(feats[:, 0], feats[:, 1]) and np.array_equal(feats[:, 0], feats[:, 2])
    # the reward of every robot is its env's mission reward, computed from the env's features
    assert np.allclose(rew.reshape(4, 3), feature_reward("full_speed", feats[:, 0])[:, None], atol=1e-6)
    assert not done.any() and infos == [{}] * 12
    # the average-speed feature is the mean of the robots' local |v|
    assert np.allclose(obs[:, LOCAL][:, 0].reshape(4, 3).mean(1), feats[:, 0, 0], atol=1e-6)


def test_episodes_end_together_with_terminal_observation_and_return():
    env = make_env(envs=2, robots=3, seconds=5.0)
    env.reset()
    acts = np.ones((6, 2), dtype=np.float32)
    total = np.zeros(2)
    for t in range(5):
        obs, rew, done, infos = env.step(acts)
        total += rew.reshape(2, 3)[:, 0]
        assert done.all() == (t == 4)
    assert all(info["TimeLimit.truncated"] and info["terminal_observation"].shape == (34,) for info in infos)
    assert [i for i, info in enumerate(infos) if "episode" in info] == [0, 3]
    assert np.allclose([infos[0]["episode"]["r"], infos[3]["episode"]["r"]], total, atol=1e-5)
    assert np.allclose(env.pop_returns(), total, atol=1e-5) and env.pop_returns() == []
    # the returned observation is the next episode's first: coverage ages restart at 0
    assert np.all(obs[:, SWARM][:, 2:18] == 0.0)
    assert env.episodes == 2


def test_same_seed_same_trajectories_and_seed_resets_the_sequence():
    def trajectory(env, n=8):
        rng = np.random.default_rng(1)
        out = [env.reset()]
        for _ in range(n):
            out.append(env.step(rng.uniform(-1, 1, (env.num_envs, 2)).astype(np.float32))[0])
        return np.stack(out)

    a, b = make_env(seed=5), make_env(seed=5)
    assert np.array_equal(trajectory(a), trajectory(b))
    c = make_env(seed=6)
    assert not np.array_equal(trajectory(make_env(seed=5))[0], trajectory(c)[0])
    c.seed(5)
    assert np.array_equal(trajectory(c), trajectory(make_env(seed=5)))


def test_policy_rollout_matches_the_demonstration_pipeline():
    """A policy that stops everything sees what a scripted Stop demonstration records, seed for seed."""
    arena = mission_arena("standing_still")
    script = parse_script({"version": 1, "mission": "standing_still", "duration": 6.0,
                           "events": [{"time": 0.0, "command": {"behavior": "stop", "robots": "all"}}]})
    seeds = (11, 12, 13)
    demo = rollout_script(script, arena=arena, n_envs=3, n_robots=3, seeds=seeds, duration=6.0)
    ours = run_policy(lambda local, feats: np.zeros(local.shape[:2] + (2,)), arena=arena, seeds=seeds,
                      episode_seconds=6.0)
    for name in ("obs", "features", "acts", "rewards", "pos", "theta"):
        assert np.allclose(getattr(ours, name), getattr(demo, name), atol=1e-9), name


def test_shards_split_the_envs_and_step_like_one_sim():
    env = make_env(envs=4, shards=(1, 3), seed=2)
    obs = env.reset()
    assert obs.shape == (12, 34)
    obs2 = env.step(np.zeros((12, 2), dtype=np.float32))[0]
    assert np.isfinite(obs2).all()
    with pytest.raises(ValueError, match="cmd must be shaped"):
        env.task.backend.step(np.zeros((3, 3, 2)))
