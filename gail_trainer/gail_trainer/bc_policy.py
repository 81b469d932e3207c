"""Behaviour cloning of a SwarmGAIL actor, shared by the learnability measure and DAgger.

:class:`BCRegressor` regresses the demonstrated (period-mean, normalised) action on the local
values the policy reads (``obs[..., 0:10]`` and the extras ``obs[..., 34:]`` of the joint
observation, :func:`local_inputs`) with the policy's architecture, an MLP 64-64 tanh with a
linear output; inputs are standardised in training and the standardisation is folded into the
first layer, so the result is an exported SwarmGAIL actor (:meth:`BCRegressor.runtime`) that
:func:`load_into_sb3` can copy into an SB3 policy.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch as th
from torch import nn

from feature_aggregator.joint_obs import EXTRAS_START, LOCAL
from swarm_robot.observation_sets import OBSERVATIONS, observation_labels
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW

HIDDEN = (64, 64)
"""The policy's hidden layers (paper: MLP 64-64, tanh)."""


def local_inputs(joint: np.ndarray) -> np.ndarray:
    """The values the policy reads from joint observations (..., 34 + K): ``obs[..., 0:10]`` and ``obs[..., 34:]``."""
    joint = np.asarray(joint, dtype=np.float32)
    return np.concatenate((joint[..., LOCAL], joint[..., EXTRAS_START:]), axis=-1)


class BCRegressor:
    """Behaviour cloning of a deterministic SwarmGAIL actor: MLP (tanh) -> mean normalised action, MSE loss.

    Args:
        n_in: input values (10 + K).
        hidden: hidden layer widths.
        seed: torch seed of the initial weights and of the minibatch order.
        lr: Adam learning rate.
        batch_size: minibatch size.
        weight_decay: Adam's L2 penalty.
    """

    def __init__(self, n_in: int, *, hidden: Sequence[int] = HIDDEN, seed: int = 0, lr: float = 1e-3,
                 batch_size: int = 256, weight_decay: float = 0.0):
        gen = th.Generator().manual_seed(int(seed))
        layers, last = [], n_in
        for width in hidden:
            layers += [nn.Linear(last, width), nn.Tanh()]
            last = width
        layers.append(nn.Linear(last, 2))
        self.net = nn.Sequential(*layers)
        with th.no_grad():
            for m in self.net:
                if isinstance(m, nn.Linear):
                    bound = 1.0 / np.sqrt(m.in_features)
                    m.weight.copy_(th.rand(m.weight.shape, generator=gen) * 2 * bound - bound)
                    m.bias.copy_(th.rand(m.bias.shape, generator=gen) * 2 * bound - bound)
        self.gen = gen
        self.opt = th.optim.Adam(self.net.parameters(), lr=lr, weight_decay=weight_decay)
        self.batch_size = int(batch_size)
        self.n_in = int(n_in)
        self.mean: np.ndarray | None = None
        self.std: np.ndarray | None = None
        self.epochs = 0

    def fit(self, x: np.ndarray, y: np.ndarray, *, epochs: int) -> float:
        """``epochs`` more passes over (x (M, n_in), y (M, 2) normalised); the first call fixes the input
        standardisation. Returns the last epoch's mean training loss."""
        x = np.asarray(x, dtype=np.float32)
        y = np.asarray(y, dtype=np.float32)
        if self.mean is None:
            self.mean = x.mean(0)
            self.std = np.where(x.std(0) > 1e-6, x.std(0), 1.0).astype(np.float32)
        xt = th.from_numpy((x - self.mean) / self.std)
        yt = th.from_numpy(y)
        loss_sum = 0.0
        for _ in range(int(epochs)):
            order = th.randperm(len(xt), generator=self.gen)
            loss_sum = 0.0
            for start in range(0, len(xt), self.batch_size):
                idx = order[start:start + self.batch_size]
                loss = ((self.net(xt[idx]) - yt[idx]) ** 2).mean()
                self.opt.zero_grad()
                loss.backward()
                self.opt.step()
                loss_sum += float(loss.detach()) * len(idx)
            self.epochs += 1
        return loss_sum / max(len(xt), 1)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Mean normalised action (M, 2), clipped to [-1, 1] as the policy acts (through :meth:`runtime`)."""
        observation = next(name for name in OBSERVATIONS if len(observation_labels(name)) == self.n_in)
        return np.clip(self.runtime(observation).normalized(x), -1.0, 1.0)

    def layers(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Weights (out, in) and biases of the actor reading raw inputs (the standardisation folded in)."""
        linears = [m for m in self.net if isinstance(m, nn.Linear)]
        weights = [m.weight.detach().numpy().astype(np.float64) for m in linears]
        biases = [m.bias.detach().numpy().astype(np.float64) for m in linears]
        mean, std = self.mean.astype(np.float64), self.std.astype(np.float64)
        w0 = weights[0] / std[None, :]
        biases[0] = biases[0] - w0 @ mean
        weights[0] = w0
        return weights, biases

    def runtime(self, observation: str, metadata: dict | None = None):
        """The cloned actor as the controller's numpy policy (``policy(local) -> (v, w)``)."""
        from turtlebot_controller.policy_runtime import MlpPolicy

        weights, biases = self.layers()
        return MlpPolicy(weights=weights, biases=biases, activation="tanh", obs_labels=observation_labels(observation),
                         action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata=metadata)


def save_runtime(policy, path: str | Path) -> Path:
    """Write a runtime :class:`~turtlebot_controller.policy_runtime.MlpPolicy` in the project's exported format."""
    from turtlebot_controller.policy_runtime import save_policy

    return save_policy(path, weights=policy.weights, biases=policy.biases, activation=policy.activation,
                       obs_labels=policy.obs_labels, action_low=policy.action_low, action_high=policy.action_high,
                       metadata=policy.metadata)


def load_into_sb3(policy, sb3_policy) -> None:
    """Copy a runtime MLP (hidden layers + linear output) into an SB3 ``ActorCriticPolicy``'s actor
    (``mlp_extractor.policy_net`` then ``action_net``; the same layout :mod:`gail_trainer.export` reads back)."""
    linears = [m for m in sb3_policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)] + [sb3_policy.action_net]
    if len(linears) != len(policy.weights):
        raise ValueError(f"the SB3 actor has {len(linears)} layers, the policy {len(policy.weights)}")
    with th.no_grad():
        for m, w, b in zip(linears, policy.weights, policy.biases):
            if tuple(m.weight.shape) != w.shape:
                raise ValueError(f"layer shape {tuple(m.weight.shape)} != {w.shape}")
            m.weight.copy_(th.as_tensor(w, dtype=m.weight.dtype))
            m.bias.copy_(th.as_tensor(b, dtype=m.bias.dtype))


def policy_returns(policy, seeds: Sequence[int], observation: str, mission: str = "foraging") -> np.ndarray:
    """Mission returns (E,) of a runtime policy run from ``seeds`` (one episode each, deterministic)."""
    from .rollouts import run_policy, runtime_actor
    from .swarm_task import mission_arena

    return run_policy(runtime_actor(policy), arena=mission_arena(mission), seeds=tuple(seeds),
                      observation=observation).returns
