"""Pieces shared by the GAIL and PPO runs: env, PPO model, snapshots, checkpoints, the round loop.

Both runs are a sequence of ``cfg.rounds`` rounds; a round collects
``cfg.rollout_episodes`` episodes of every env and updates the policy once (GAIL
also updates its discriminator). :class:`RoundRunner` takes the snapshots on the
schedule of :func:`~gail_trainer.run_files.snapshot_rounds`, writes a checkpoint
with each, and on a restart resumes at the newest checkpoint. Every file is written
atomically (:mod:`swarm_interface.atomic`): a failed write (a full disk) raises a
:class:`~swarm_interface.atomic.WriteError` naming the file and leaves the newest
complete checkpoint as it was, so the same command resumes from it.
"""
from __future__ import annotations

import contextlib
import copy
import json
import random
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3 import PPO
from tqdm import tqdm

from swarm_interface.atomic import atomic_open, atomic_path

from .config import TrainConfig
from .export import export_policy
from .networks import policy_class, policy_kwargs
from .run_files import CHECKPOINT_FORMAT, RoundLog, RunFiles, snapshot_rounds
from .sim_backend import LocalSim, SimBackend
from .swarm_task import SwarmTask, mission_arena
from .swarm_vec_env import SwarmVecEnv


def make_backend(cfg: TrainConfig) -> SimBackend:
    """The in-process backend of ``cfg`` (one shard of ``cfg.envs`` envs)."""
    arena = mission_arena(cfg.mission, cfg.arena or None)
    return LocalSim(arena, shards=(cfg.envs,), n_robots=cfg.robots, physics_dt=cfg.physics_dt,
                    control_period=cfg.control_period, protection=cfg.protection)


def make_env(cfg: TrainConfig, backend: SimBackend | None = None) -> SwarmVecEnv:
    """The agent-slot VecEnv of ``cfg`` over ``backend`` (default: in-process)."""
    backend = backend or make_backend(cfg)
    if (backend.n_envs, backend.n_robots) != (cfg.envs, cfg.robots):
        raise ValueError(f"envs: the simulator backend has {backend.n_envs} envs x {backend.n_robots} robots, "
                         f"the configuration {cfg.envs} x {cfg.robots}")
    if abs(backend.control_period - cfg.control_period) > 1e-9:
        raise ValueError(f"control_period: the simulator steps {backend.control_period} s, "
                         f"the configuration {cfg.control_period} s")
    bounds = mission_arena(cfg.mission, cfg.arena or None).bounds
    task = SwarmTask(mission=cfg.mission, backend=backend, episode_seconds=cfg.episode_seconds, bounds=bounds,
                     observation=cfg.observation)
    return SwarmVecEnv(task, seed=cfg.seed)


def make_ppo(cfg: TrainConfig, env: SwarmVecEnv) -> PPO:
    """SB3 PPO with the decentralised SwarmGAIL policy (local observation only; the critic as ``cfg.critic``)."""
    return PPO(policy_class(cfg.critic), env, n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
               learning_rate=cfg.learning_rate, gamma=cfg.gamma, gae_lambda=cfg.gae_lambda,
               clip_range=cfg.clip_range, ent_coef=cfg.ent_coef, seed=cfg.seed, device="cpu", verbose=0,
               policy_kwargs=policy_kwargs(cfg.policy_hidden, log_std_init=cfg.log_std_init,
                                           observation=cfg.observation))


def snapshot_metadata(cfg: TrainConfig, index: int, round_: int, timesteps: int) -> dict:
    return {"mission": cfg.mission, "algo": cfg.algo, "run": str(cfg.out), "seed": cfg.seed, "snapshot": index,
            "round": round_, "timesteps": timesteps}


def rng_state(model: PPO) -> dict:
    """Every random generator a run draws from: torch, numpy and Python's global ones, and the action space's.

    (SB3 seeds the model's action space; its observation space is never seeded nor drawn from.)
    """
    return {"torch": th.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate(),
            "action_space": copy.deepcopy(model.action_space.np_random.bit_generator.state)}


def set_rng_state(model: PPO, state: Mapping) -> None:
    """Restore what :func:`rng_state` saved."""
    th.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    model.action_space.np_random.bit_generator.state = state["action_space"]


class RoundRunner:
    """Runs rounds ``start..cfg.rounds`` with snapshots, checkpoints, a CSV/TensorBoard log and a progress bar.

    A resumed run continues bit for bit as the uninterrupted one would have: the
    checkpoint (see :mod:`.run_files`) holds the model with its optimiser and SB3
    counters, every random generator (:func:`rng_state`), the env's episode position
    and the ``extra_state`` of the algorithm. The generators and the env are restored
    at the start of :meth:`run`, after everything has been built (building a model
    or a GAIL trainer draws random numbers).

    Args:
        cfg: the run's configuration.
        files: its directory.
        model: the PPO model (the generator).
        env: the agent-slot env the model trains in (the unwrapped :class:`SwarmVecEnv`).
        columns: metric names each round reports.
        extra_state: ``() -> dict`` of additional torch-serialisable state to checkpoint.
        progress: show a tqdm progress bar.
    """

    def __init__(self, *, cfg: TrainConfig, files: RunFiles, model: PPO, env: SwarmVecEnv, columns: list[str],
                 extra_state: Callable[[], dict] = dict, progress: bool = True):
        self.cfg, self.files, self.model, self.env = cfg, files, model, env
        self.extra_state = extra_state
        self.schedule = snapshot_rounds(cfg.rounds, cfg.snapshots)
        self.start_round = 0
        self._resume: dict | None = None
        self.elapsed = 0.0
        self.columns = ["timesteps", "seconds", "mission_return_mean", "mission_return_std", *columns]
        self.progress = progress

    # ------------------------------------------------------------ checkpoints

    def restore(self, model_loader: Callable[[Path], PPO]) -> dict:
        """Load the newest checkpoint's model if there is one; returns its extra state ({} if none).

        The random generators and the env position are restored when :meth:`run` starts.
        """
        latest = self.files.latest_checkpoint()
        if latest is None:
            return {}
        self.start_round, path = latest
        self.model = model_loader(path / "ppo.zip")
        self._resume = th.load(path / "trainer.pt", weights_only=False)
        self.elapsed = float(self._resume["elapsed"])
        return self._resume.get("extra", {})

    def checkpoint(self, round_: int) -> None:
        """Write round ``round_``'s checkpoint (each file atomically), then make it the newest."""
        path = self.files.checkpoint_dir(round_)
        path.mkdir(parents=True, exist_ok=True)
        with atomic_path(path / "ppo.zip") as tmp:
            self.model.save(tmp)
        # to a file object: torch.save to a path reports a failed write as a RuntimeError without errno
        with atomic_open(path / "trainer.pt", "wb") as fh:
            th.save({"format": CHECKPOINT_FORMAT, "round": round_, "elapsed": self.elapsed,
                     "rng": rng_state(self.model), "env": self.env.run_state(), "extra": self.extra_state()}, fh)
        self.files.commit_checkpoint(round_)

    def _continue(self) -> None:
        state = self._resume
        if "rng" in state:
            set_rng_state(self.model, state["rng"])
            self.env.set_run_state(state["env"])
        else:  # a checkpoint of format 1: global torch and numpy generators, the episode in progress
            th.set_rng_state(state["torch_rng"])
            np.random.set_state(state["numpy_rng"])
            self.env.set_run_state({"seed": self.cfg.seed, "episode": int(state["episode"])})

    def snapshot(self, index: int, round_: int) -> Path:
        meta = snapshot_metadata(self.cfg, index, round_, int(self.model.num_timesteps))
        return export_policy(self.model.policy, self.files.snapshot(index), meta)

    # ------------------------------------------------------------------ loop

    def run(self, train_round: Callable[[], Mapping[str, float]], *,
            warm_start: Callable[[], None] | None = None) -> Path:
        """Call ``train_round()`` (-> the round's metrics) for the remaining rounds; export the final policy.

        ``warm_start()`` runs once in a new run, after the initial snapshot (so policy_000
        stays the untrained policy) and before the first round.
        """
        cfg, files = self.cfg, self.files
        if self.start_round == 0:
            self.snapshot(0, 0)
            if warm_start is not None:
                warm_start()
        if self._resume is not None:
            self._continue()
        log = RoundLog(files, columns=self.columns, start_round=self.start_round)
        bar = tqdm(total=cfg.rounds, initial=self.start_round, desc=f"{cfg.algo} {cfg.mission}", unit="round",
                   disable=not self.progress, dynamic_ncols=True)
        try:
            for r in range(self.start_round, cfg.rounds):
                t0 = time.perf_counter()
                self.env.pop_returns()
                metrics = dict(train_round())
                returns = np.asarray(self.env.pop_returns())
                self.elapsed += time.perf_counter() - t0
                metrics.update(timesteps=int(self.model.num_timesteps), seconds=self.elapsed,
                               mission_return_mean=float(returns.mean()) if returns.size else None,
                               mission_return_std=float(returns.std()) if returns.size else None)
                log.write(r, metrics, step=int(self.model.num_timesteps))
                done = r + 1
                if done in self.schedule:
                    self.snapshot(self.schedule.index(done) + 1, done)
                    self.checkpoint(done)
                bar.update(1)
                bar.set_postfix({k: f"{metrics[k]:.3g}" for k in ("mission_return_mean", "disc_acc")
                                 if metrics.get(k) is not None})
        except BaseException:
            bar.close()
            with contextlib.suppress(OSError):  # the error in flight is the one to report
                log.close()
            raise
        bar.close()
        log.close()
        final = self.files.snapshot(len(self.schedule))
        meta = json.loads(final.with_suffix(".json").read_text())["metadata"]
        return export_policy(self.model.policy, files.policy, meta)
