"""An SB3 ``VecEnv`` over a :class:`SwarmTask`: every (env, robot) pair is one agent slot.

``num_envs = E * N`` slots, ordered env-major (slot ``e * N + i`` is robot ``i`` of
env ``e``). All slots act with the same policy, as the paper's round-robin control
of every robot by one policy does. Each slot observes its joint observation
(34 + K float32: 10 local values, the 23 features of its env, the episode time, the K extras of the
task's observation set; see :mod:`gail_trainer.spaces`), acts in the normalised box ``[-1, 1]^2`` and receives
the mission reward of its env (shared by the env's robots).

Episodes end for every slot at once after ``task.episode_steps`` steps; they are
time limits (``TimeLimit.truncated``), and, as SB3 vectorised envs do, the returned
observation is already the next episode's first one, the last one being in
``infos[k]["terminal_observation"]``. The info of robot 0 of each env also carries
``{"episode": {"r": mission return, "l": steps}}`` so SB3 logs one return per env.
Episode ``j`` of a run is reset from ``episode_seed(seed, j)``.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from feature_aggregator.joint_obs import joint_obs

from .sim_backend import episode_seed
from .spaces import action_space, observation_space, to_physical
from .swarm_task import SwarmTask


class SwarmVecEnv(VecEnv):
    """E x N agent slots of a swarm task.

    Args:
        task: the mission task over its simulator backend.
        seed: run seed; episode j resets from ``episode_seed(seed, j)``.
    """

    render_mode = None

    def __init__(self, task: SwarmTask, *, seed: int = 0):
        self.task = task
        self.n_envs, self.n_robots = task.n_envs, task.n_robots
        self._seed = int(seed)
        self.episodes = 0
        """Episodes started so far (the next reset uses ``episode_seed(seed, episodes)``)."""
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.n_envs)
        self.completed_returns: list[float] = []
        """Mission returns of every env's finished episodes since the last :meth:`pop_returns`."""
        super().__init__(self.n_envs * self.n_robots, observation_space(task.observation), action_space())

    # ------------------------------------------------------------- VecEnv API

    def reset(self):
        if self._seeds[0] is not None:
            self._seed, self.episodes = int(self._seeds[0]), 0
        self._reset_seeds()
        return self._start_episode()

    def _start_episode(self) -> np.ndarray:
        local, feats = self.task.reset(episode_seed(self._seed, self.episodes))
        self.episodes += 1
        self._returns[:] = 0.0
        return self._flat(local, feats)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait without step_async")
        cmd = to_physical(self._actions.reshape(self.n_envs, self.n_robots, 2))
        self._actions = None
        local, feats, rewards = self.task.step(cmd)
        self._returns += rewards
        obs = self._flat(local, feats)
        slot_rewards = np.repeat(rewards, self.n_robots).astype(np.float32)
        if not self.task.done:
            return obs, slot_rewards, np.zeros(self.num_envs, dtype=bool), [{} for _ in range(self.num_envs)]
        infos: list[dict[str, Any]] = [{"terminal_observation": o, "TimeLimit.truncated": True} for o in obs]
        steps = self.task.episode_steps
        for e, ret in enumerate(self._returns):
            infos[e * self.n_robots]["episode"] = {"r": float(ret), "l": steps}
        self.completed_returns.extend(self._returns.tolist())
        return self._start_episode(), slot_rewards, np.ones(self.num_envs, dtype=bool), infos

    def close(self) -> None:
        self.task.backend.close()

    # ------------------------------------------------------------ attributes

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    # --------------------------------------------------------------- helpers

    def run_state(self) -> dict[str, int]:
        """Where the run is: its seed and the episode in progress, which must have just started.

        A resumed run (:meth:`set_run_state`, then SB3's reset) restarts that episode
        from its seed, which re-creates exactly the state the uninterrupted run had:
        a reset is a function of its seed alone.
        """
        if self.task.t != 0 or self.episodes == 0:
            raise RuntimeError(f"the run state is defined between episodes only (step {self.task.t} of episode "
                               f"{self.episodes - 1})")
        return {"seed": self._seed, "episode": self.episodes - 1}

    def set_run_state(self, state: dict[str, int]) -> None:
        """Continue at ``state`` (from :meth:`run_state`): the next reset restarts its episode.

        Clears a seed SB3 set (``seed()`` when it loads a model), which would restart
        the episode count at 0.
        """
        self._seed, self.episodes = int(state["seed"]), int(state["episode"])
        self._reset_seeds()

    def pop_returns(self) -> list[float]:
        """Mission returns of the episodes finished since the last call (one per env and episode)."""
        out, self.completed_returns = self.completed_returns, []
        return out

    def _flat(self, local: np.ndarray, feats: np.ndarray) -> np.ndarray:
        return joint_obs(local, feats, self.task.t * self.task.dt).reshape(self.num_envs, -1)
