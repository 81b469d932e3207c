"""Policy episodes in-process, as a :class:`~swarm_bags.rollout.Rollout`.

:func:`run_policy` runs a *policy*, any ``act(local (E, N, 10 + K), features (E, 23)) -> cmd
(E, N, 2)`` (v m/s, w rad/s), through the training task (:class:`~.swarm_task.SwarmTask`),
the command held for each control period: :func:`runtime_actor` wraps an exported numpy
policy (which reads only ``local``), :func:`sb3_actor` an SB3 model acting on the joint
observation. A script's episode is :func:`swarm_bags.rollout.rollout_script`.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from feature_aggregator.joint_obs import joint_obs
from swarm_bags.rollout import Rollout
from swarm_robot.arena import Arena
from swarm_robot.robot_model import clamp_action

from .sim_backend import LocalSim
from .spaces import to_physical
from .swarm_task import EPISODE_SECONDS, SwarmTask

Actor = Callable[[np.ndarray, np.ndarray], np.ndarray]


def runtime_actor(policy: Callable[[np.ndarray], np.ndarray]) -> Actor:
    """An actor from a local-observation policy such as ``turtlebot_controller.policy_runtime.MlpPolicy``."""
    return lambda local, features: policy(local)


def sb3_actor(model, *, deterministic: bool = True) -> Actor:
    """An actor from an SB3 model of :class:`~gail_trainer.swarm_vec_env.SwarmVecEnv` (normalised actions).

    Its policy reads only the local values, so the joint observation's episode time is left at 0."""
    def act(local: np.ndarray, features: np.ndarray) -> np.ndarray:
        e, n = local.shape[:2]
        actions, _ = model.predict(joint_obs(local, features, 0.0).reshape(e * n, -1), deterministic=deterministic)
        return to_physical(actions).reshape(e, n, 2)
    return act


def run_policy(act: Actor, *, arena: Arena, seeds: Sequence[int], n_robots: int = 3,
               episode_seconds: float = EPISODE_SECONDS, control_period: float = 1.0,
               physics_dt: float = 0.1, protection: bool = False, observation: str = "paper") -> Rollout:
    """Run one episode per seed with ``act``; env e spawns from ``seeds[e]`` as ``rollout_script`` does.

    ``act`` sees the local values of observation set ``observation`` (an exported policy's
    :attr:`~turtlebot_controller.policy_runtime.MlpPolicy.observation`). With ``protection``
    the real robots' hardware protection layer filters the commands every physics step
    (``acts`` stay the policy's commands)."""
    seeds = tuple(int(s) for s in seeds)
    backend = LocalSim(arena, shards=(len(seeds),), n_robots=n_robots, physics_dt=physics_dt,
                       control_period=control_period, protection=protection)
    task = SwarmTask(mission=arena.mission, backend=backend, episode_seconds=episode_seconds, bounds=arena.bounds,
                     observation=observation)
    local, feats = task.reset(env_seeds=seeds)
    p, th = backend.poses()
    obs_l, feat_l, act_l, rew_l, pos_l, theta_l = [local], [feats], [], [], [p], [th]
    for _ in range(task.episode_steps):
        cmd = clamp_action(act(local, feats))
        local, feats, rewards = task.step(cmd)
        p, th = backend.poses()
        for lst, v in ((obs_l, local), (feat_l, feats), (act_l, cmd), (rew_l, rewards), (pos_l, p), (theta_l, th)):
            lst.append(v)
    return Rollout(obs=np.stack(obs_l), features=np.stack(feat_l), acts=np.stack(act_l), rewards=np.stack(rew_l),
                   pos=np.stack(pos_l), theta=np.stack(theta_l), seeds=seeds, mission=arena.mission,
                   control_period=control_period)
