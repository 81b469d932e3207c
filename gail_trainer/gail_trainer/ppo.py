"""The PPO baseline: the SwarmGAIL policy trained on the mission reward (paper section IV-C).

Schulman et al. (2017), "Proximal Policy Optimization Algorithms", through SB3's
``PPO`` with the same decentralised policy as GAIL (local observation only,
MLP 64-64). The reward of every robot is its env's mission reward. After
training, the final (deterministic) policy is rolled out ``cfg.eval_episodes``
times; each rollout is written as a demonstration bag ``demos/rollout_K`` that
``train gail`` takes exactly like a recorded demonstration (one rollout per bag).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import torch as th
from stable_baselines3 import PPO

from swarm_bags.rollout_bag import write_rollout_bag
from turtlebot_controller.policy_runtime import load_policy

from .config import TrainConfig
from .rollouts import run_policy, runtime_actor
from .run_files import RunFiles, open_run
from .sim_backend import SimBackend, episode_seed
from .swarm_task import mission_arena
from .training import RoundRunner, make_env, make_ppo

PPO_COLUMNS = ["policy_std"]
ROLLOUT_SEED_OFFSET = 7_000_000
"""Added to the run seed for the spawn seeds of the recorded rollouts (disjoint from training's)."""


def train_ppo(cfg: TrainConfig, *, backend: SimBackend | None = None, overwrite: bool = False,
              progress: bool = True) -> Path:
    """Run (or resume) a PPO run, then record its rollouts; returns the exported final policy."""
    if cfg.algo != "ppo":
        raise ValueError(f"algo: train_ppo needs a ppo configuration, got {cfg.algo!r}")
    th.set_num_threads(cfg.torch_threads)
    files = open_run(cfg, overwrite=overwrite)
    env = make_env(cfg, backend)
    runner = RoundRunner(cfg=cfg, files=files, model=make_ppo(cfg, env), env=env, columns=PPO_COLUMNS,
                         progress=progress)
    runner.restore(lambda path: PPO.load(path, env=env, device="cpu"))

    def train_round() -> dict:
        runner.model.learn(cfg.round_timesteps, reset_num_timesteps=False)
        return {"policy_std": float(th.exp(runner.model.policy.log_std.detach()).mean())}

    try:
        policy = runner.run(train_round)
    finally:
        env.close()
    record_rollouts(cfg, files)
    return policy


def rollout_seeds(cfg: TrainConfig) -> tuple[int, ...]:
    """Spawn seeds of the recorded rollouts of a PPO run."""
    return tuple(episode_seed(cfg.seed + ROLLOUT_SEED_OFFSET, k) for k in range(cfg.eval_episodes))


def record_rollouts(cfg: TrainConfig, files: RunFiles) -> list[Path]:
    """Roll out the exported final policy ``cfg.eval_episodes`` times as bags ``demos/rollout_K``; their paths."""
    arena = mission_arena(cfg.mission, cfg.arena or None)
    policy = load_policy(files.policy)
    rollout = run_policy(runtime_actor(policy), arena=arena, seeds=rollout_seeds(cfg), n_robots=cfg.robots,
                         episode_seconds=cfg.episode_seconds, control_period=cfg.control_period,
                         physics_dt=cfg.physics_dt, protection=cfg.protection, observation=policy.observation)
    out = files.root / "demos"
    shutil.rmtree(out, ignore_errors=True)
    extra = {"run": str(cfg.out), "policy": str(files.policy)}
    return [write_rollout_bag(out / f"rollout_{k}", rollout, k, arena=arena, control_period=cfg.control_period,
                              physics_dt=cfg.physics_dt, source="ppo", extra=extra)
            for k in range(len(rollout.seeds))]
