"""SwarmGAIL: GAIL with a swarm-level discriminator (paper section III-D).

Ho & Ermon (2016), "Generative Adversarial Imitation Learning", through
``imitation.algorithms.adversarial.gail.GAIL``. The generator is one PPO policy
shared by every robot, reading only its local observation
(:class:`~gail_trainer.networks.LocalObsExtractor`); the discriminator
(:class:`~gail_trainer.networks.SwarmDiscriminator`) classifies (swarm features,
focal action) pairs of demonstration vs. generated agent steps. Each round: PPO
collects ``cfg.rollout_episodes`` episodes of every env rewarded by
``-log(1 - D)``, updates, then the discriminator takes ``cfg.disc_updates``
steps on ``cfg.demo_batch_size`` expert and as many generated samples.
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import torch as th
from imitation.algorithms.adversarial.gail import GAIL
from imitation.util import logger as imit_logger
from imitation.util.networks import training
from stable_baselines3 import PPO

from .config import TrainConfig
from .demonstrations import Demonstrations
from .networks import discriminator
from .run_files import RunFiles, open_run
from .sim_backend import SimBackend
from .training import RoundRunner, make_env, make_ppo

DISC_COLUMNS = ["disc_loss", "disc_acc", "disc_acc_expert", "disc_acc_gen", "disc_entropy", "gen_disc_reward"]


def train_gail(cfg: TrainConfig, demonstrations: Demonstrations, *, backend: SimBackend | None = None,
               overwrite: bool = False, progress: bool = True) -> Path:
    """Run (or resume) a GAIL run; returns the exported final policy ``cfg.out/policy.npz``.

    Args:
        cfg: the configuration (``cfg.algo == "gail"``).
        demonstrations: the expert trajectories (normalised actions).
        backend: the simulator (default: in-process).
        overwrite: delete an existing run in ``cfg.out`` with a different configuration.
        progress: show a progress bar.
    """
    if cfg.algo != "gail":
        raise ValueError(f"algo: train_gail needs a gail configuration, got {cfg.algo!r}")
    th.set_num_threads(cfg.torch_threads)
    files = open_run(cfg, overwrite=overwrite)
    write_demonstration_info(files, demonstrations)
    env = make_env(cfg, backend)
    model = make_ppo(cfg, env)
    net = discriminator(cfg, env.observation_space, env.action_space)
    batch = cfg.demo_batch_size
    if demonstrations.n_transitions < batch:
        warnings.warn(f"demo_batch_size {batch} exceeds the {demonstrations.n_transitions} demonstration "
                      f"transitions; using {demonstrations.n_transitions}", stacklevel=2)
        batch = demonstrations.n_transitions
    if cfg.round_timesteps < batch:
        raise ValueError(f"demo_batch_size: a round collects {cfg.round_timesteps} generator samples, fewer than "
                         f"{batch}")

    runner = RoundRunner(cfg=cfg, files=files, model=model, env=env, columns=DISC_COLUMNS, progress=progress)
    extra = runner.restore(lambda path: PPO.load(path, env=env, device="cpu"))
    if extra:
        net.load_state_dict(extra["disc"])
    logger = imit_logger.configure(str(files.tensorboard / "imitation"), ["tensorboard"])
    gail = GAIL(demonstrations=list(demonstrations.trajectories), demo_batch_size=batch, venv=env,
                gen_algo=runner.model, reward_net=net, n_disc_updates_per_round=cfg.disc_updates,
                gen_train_timesteps=cfg.round_timesteps, disc_opt_kwargs={"lr": cfg.disc_lr}, custom_logger=logger,
                allow_variable_horizon=False, init_tensorboard=False)
    if extra:
        gail._disc_opt.load_state_dict(extra["disc_opt"])
        gail._disc_step, gail._global_step = extra["disc_step"], extra["global_step"]
    runner.extra_state = lambda: {"disc": net.state_dict(), "disc_opt": gail._disc_opt.state_dict(),
                                  "disc_step": gail._disc_step, "global_step": gail._global_step}

    def train_round() -> dict:
        gail.train_gen(cfg.round_timesteps)
        stats = []
        with training(gail.reward_train):
            for _ in range(cfg.disc_updates):
                stats.append(gail.train_disc())
        rewards = list(gail.venv_wrapped.episode_rewards)
        gail.venv_wrapped.episode_rewards.clear()
        out = {k: float(np.mean([s[k] for s in stats])) for k in DISC_COLUMNS[:-1]}
        out["gen_disc_reward"] = float(np.mean(rewards)) if rewards else None
        return out

    def warm_start() -> None:
        behaviour_cloning(cfg, runner.model, demonstrations, logger)

    try:
        return runner.run(train_round, warm_start=warm_start if cfg.bc_epochs else None)
    finally:
        env.close()


def behaviour_cloning(cfg: TrainConfig, model: PPO, demonstrations: Demonstrations, logger) -> None:
    """Beyond the paper: ``cfg.bc_epochs`` epochs of behaviour cloning of the demonstrations into ``model.policy``.

    ``imitation``'s BC (negative log-likelihood of the demonstrated, normalised actions
    under the policy's Gaussian, from the local observation the policy reads).
    """
    from imitation.algorithms import bc
    from imitation.data import rollout as imitation_rollout

    transitions = imitation_rollout.flatten_trajectories(list(demonstrations.trajectories))
    trainer = bc.BC(observation_space=model.observation_space, action_space=model.action_space,
                    demonstrations=transitions, policy=model.policy, rng=np.random.default_rng(cfg.seed),
                    batch_size=min(cfg.demo_batch_size, len(transitions)), device="cpu", custom_logger=logger)
    trainer.train(n_epochs=cfg.bc_epochs, progress_bar=False, log_interval=10**9)


def write_demonstration_info(files: RunFiles, demos: Demonstrations) -> None:
    """Record the demonstrations' source, names and rollout returns next to the run (for evaluation)."""
    info = {"source": demos.source, "names": list(demos.names), "returns": list(demos.returns), "seeds": list(demos.seeds),
            "rollouts": len(demos.returns), "transitions": demos.n_transitions}
    files.demonstrations.write_text(json.dumps(info, indent=2) + "\n")
