"""SwarmGAIL: GAIL with a swarm-level discriminator (paper section III-D).

Ho & Ermon (2016), "Generative Adversarial Imitation Learning", through
``imitation.algorithms.adversarial.gail.GAIL``. The generator is one PPO policy
shared by every robot, reading only its local observation
(:class:`~gail_trainer.networks.LocalObsExtractor`); the discriminator
(:class:`~gail_trainer.networks.SwarmDiscriminator`) classifies demonstration vs.
generated agent steps by what the configuration lets it see: (swarm features, focal
action) in the paper; by default the swarm's transitions and the episode time, with a
gradient penalty (:class:`PenalisedDiscriminator`). ``cfg.adversary`` picks GAIL or AIRL
(Fu et al. 2018) around the same reward net. Each round: PPO
collects ``cfg.rollout_episodes`` episodes of every env rewarded by
``-log(1 - D)``, updates, then the discriminator takes ``cfg.disc_updates``
steps on ``cfg.demo_batch_size`` expert and as many generated samples. The expert
batches come from :class:`ExpertBatches` (checkpointed, so a resumed run draws the
same ones).
"""
from __future__ import annotations

import copy
import json
import warnings
from pathlib import Path

import numpy as np
import torch as th
import torch.nn.functional as F
from imitation.algorithms.adversarial.airl import AIRL
from imitation.algorithms.adversarial.common import compute_train_stats
from imitation.algorithms.adversarial.gail import GAIL
from imitation.data.rollout import flatten_trajectories
from imitation.util import logger as imit_logger
from imitation.util.networks import training
from stable_baselines3 import PPO

from swarm_interface.atomic import atomic_write_text

from .config import TrainConfig
from .demonstrations import Demonstrations
from .networks import discriminator
from .run_files import RunFiles, open_run
from .sim_backend import SimBackend
from .training import RoundRunner, make_env, make_ppo

EXPERT_STREAM = 2_000_003
"""Second word of the expert sampler's seed sequence (after the run seed)."""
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
    width = demonstrations.trajectories[0].obs.shape[-1]
    if width != env.observation_space.shape[0]:
        raise ValueError(f"observation: the demonstrations hold {width} values per observation, observation set "
                         f"{cfg.observation!r} has {env.observation_space.shape[0]} (build them with "
                         f"from_rollout(..., observation={cfg.observation!r}))")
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
    logger = imit_logger.configure(str(files.tensorboard / "imitation"), ["tensorboard"])
    trainer = ADVERSARIES[cfg.adversary]
    gail = trainer(demonstrations=list(demonstrations.trajectories), demo_batch_size=batch, venv=env,
                   gen_algo=runner.model, reward_net=net, n_disc_updates_per_round=cfg.disc_updates,
                   gen_train_timesteps=cfg.round_timesteps, disc_opt_kwargs={"lr": cfg.disc_lr}, custom_logger=logger,
                   allow_variable_horizon=False, init_tensorboard=False)
    gail.grad_penalty = cfg.disc_grad_penalty
    expert = ExpertBatches(demonstrations.trajectories, batch_size=batch, seed=cfg.seed)
    gail._endless_expert_iterator = expert  # imitation's DataLoader iterator cannot be checkpointed
    if extra:
        net.load_state_dict(extra["disc"])
        gail._disc_opt.load_state_dict(extra["disc_opt"])
        gail._disc_step, gail._global_step = extra["disc_step"], extra["global_step"]
        if "expert" in extra:
            expert.set_state(extra["expert"])
    runner.extra_state = lambda: {"disc": net.state_dict(), "disc_opt": gail._disc_opt.state_dict(),
                                  "disc_step": gail._disc_step, "global_step": gail._global_step,
                                  "expert": expert.state()}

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


class PenalisedDiscriminator:
    """Mixin of an ``imitation`` adversarial trainer: the discriminator's loss gains a gradient penalty.

    ``grad_penalty / 2 * mean over expert samples of ||d logit / d x||^2`` where x is the
    discriminator's normalised input (R1, Mescheder et al. 2018, as AMP uses it). With
    ``grad_penalty == 0`` the update is ``imitation``'s own.
    """

    grad_penalty = 0.0

    def train_disc(self, *, expert_samples=None, gen_samples=None):
        if not self.grad_penalty:
            return super().train_disc(expert_samples=expert_samples, gen_samples=gen_samples)
        net = self._reward_net
        with self.logger.accumulate_means("disc"):
            self._disc_opt.zero_grad()
            for batch in self._make_disc_train_batches(gen_samples=gen_samples, expert_samples=expert_samples):
                raw, xn = net.normalized_logits(net.inputs(batch["state"], batch["action"], batch["next_state"]))
                logits = self.logits_of_reward(raw, batch["log_policy_act_prob"])
                labels = batch["labels_expert_is_one"].float()
                loss = F.binary_cross_entropy_with_logits(logits, labels)
                expert = labels > 0.5
                grad, = th.autograd.grad(raw[expert].sum(), xn, create_graph=True)
                loss = loss + 0.5 * self.grad_penalty * grad[expert].pow(2).sum(dim=1).mean()
                loss = loss * self.demo_minibatch_size / self.demo_batch_size
                loss.backward()
            self._disc_opt.step()
            self._disc_step += 1
            with th.no_grad():
                train_stats = compute_train_stats(logits, batch["labels_expert_is_one"], loss)
            self.logger.record("global_step", self._global_step)
            for k, v in train_stats.items():
                self.logger.record(k, v)
            self.logger.dump(self._disc_step)
        return train_stats


    def logits_of_reward(self, raw: th.Tensor, log_policy_act_prob: th.Tensor | None) -> th.Tensor:
        """The discriminator's logits from the reward net's output (GAIL: the output itself)."""
        return raw


class SwarmGAIL(PenalisedDiscriminator, GAIL):
    """``imitation``'s GAIL with the optional gradient penalty."""


class SwarmAIRL(PenalisedDiscriminator, AIRL):
    """``imitation``'s AIRL (Fu et al. 2018) with the optional gradient penalty; the reward net is unshaped."""

    def logits_of_reward(self, raw: th.Tensor, log_policy_act_prob: th.Tensor | None) -> th.Tensor:
        return raw - log_policy_act_prob


ADVERSARIES = {"gail": SwarmGAIL, "airl": SwarmAIRL}
"""TrainConfig.adversary -> trainer class."""


class ExpertBatches:
    """Endless batches of expert transitions in shuffled epochs, with a state to checkpoint.

    What imitation's demonstration ``DataLoader(shuffle=True, drop_last=True)`` yields
    (``obs``, ``acts``, ``next_obs``, ``dones`` of ``batch_size`` transitions), drawn
    from its own generator: each epoch is a permutation of all transitions, cut into
    whole batches (the remainder is dropped).

    Args:
        trajectories: the expert trajectories.
        batch_size: transitions per batch (at most their number).
        seed: the run seed (the generator is ``SeedSequence([seed, EXPERT_STREAM])``).
    """

    def __init__(self, trajectories, *, batch_size: int, seed: int):
        flat = flatten_trajectories(list(trajectories))
        self._data = {"obs": flat.obs, "acts": flat.acts, "next_obs": flat.next_obs, "dones": flat.dones}
        if not 1 <= batch_size <= len(flat):
            raise ValueError(f"demo_batch_size: {batch_size} is not in [1, {len(flat)} expert transitions]")
        self.batch_size = int(batch_size)
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), EXPERT_STREAM]))
        self._order = np.zeros(0, dtype=np.int64)
        self._next = 0

    def __iter__(self):
        return self

    def __next__(self) -> dict[str, np.ndarray]:
        if self._next + self.batch_size > len(self._order):
            self._order = self._rng.permutation(len(self._data["obs"]))
            self._next = 0
        idx = self._order[self._next:self._next + self.batch_size]
        self._next += self.batch_size
        return {k: v[idx] for k, v in self._data.items()}

    def state(self) -> dict:
        """The generator's state, the current epoch's order and the position in it."""
        return {"rng": copy.deepcopy(self._rng.bit_generator.state), "order": self._order.copy(), "next": self._next}

    def set_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state["rng"]
        self._order, self._next = np.asarray(state["order"], dtype=np.int64), int(state["next"])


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
    info = {"source": demos.source, "names": list(demos.names), "returns": list(demos.returns),
            "seeds": list(demos.seeds), "rollouts": len(demos.returns), "transitions": demos.n_transitions,
            "horizon_seconds": demos.horizon, "horizon_notes": list(demos.notes)}
    atomic_write_text(files.demonstrations, json.dumps(info, indent=2) + "\n")
