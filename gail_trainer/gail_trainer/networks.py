"""The two networks of SwarmGAIL and what each may see of the joint observation.

Paper, section III-D (Kraus & Kuckling): one decentralised policy (MLP 64-64,
trained by PPO) acts from the focal robot's 10 local values only; the
discriminator (MLP 32-32) classifies swarm-feature/action pairs and never sees a
local observation. The paper zeroed the unused parts of a joint vector; here each
network slices its part out of the joint observation instead:

* :class:`LocalObsExtractor` is the SB3 features extractor of the policy (and, as
  SB3 shares it by default, of the value function): ``obs[..., LOCAL]``.
* :class:`SwarmDiscriminator` is an ``imitation`` reward net whose logit is
  ``MLP(RunningNorm([obs[..., SWARM], action]))``. The features are recorded
  unnormalised (seconds, counts, metres); the input :class:`RunningNorm` layer
  normalises them, updating its statistics only while the discriminator trains.
"""
from __future__ import annotations

import gymnasium as gym
import torch as th
from imitation.rewards.reward_nets import RewardNet
from imitation.util.networks import RunningNorm, build_mlp
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from feature_aggregator.joint_obs import LOCAL, SWARM

POLICY_HIDDEN = (64, 64)
"""Hidden layers of the policy and value MLPs (paper)."""
DISCRIMINATOR_HIDDEN = (32, 32)
"""Hidden layers of the discriminator MLP (paper)."""


class LocalObsExtractor(BaseFeaturesExtractor):
    """SB3 features extractor passing on the 10 local values of the joint observation."""

    def __init__(self, observation_space: gym.spaces.Box):
        super().__init__(observation_space, features_dim=LOCAL.stop - LOCAL.start)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return observations[..., LOCAL]


def policy_kwargs(hidden: tuple[int, ...] = POLICY_HIDDEN, *, log_std_init: float = 0.0) -> dict:
    """``policy_kwargs`` of SB3 PPO's ``MlpPolicy`` for the decentralised SwarmGAIL policy (tanh MLPs)."""
    return {"features_extractor_class": LocalObsExtractor, "net_arch": {"pi": list(hidden), "vf": list(hidden)},
            "activation_fn": nn.Tanh, "log_std_init": log_std_init}


class SwarmDiscriminator(RewardNet):
    """GAIL discriminator logit from the swarm features of the state and the focal robot's action.

    ``forward(state (B, 33), action (B, 2), next_state, done) -> (B,)``; only
    ``state[:, SWARM]`` and ``action`` are read. Larger logits mean "expert".

    Args:
        observation_space: the joint observation space (33,).
        action_space: the (normalised) action space (2,).
        hidden: hidden layer sizes of the MLP.
    """

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box, *,
                 hidden: tuple[int, ...] = DISCRIMINATOR_HIDDEN):
        super().__init__(observation_space, action_space, normalize_images=False)
        n_in = (SWARM.stop - SWARM.start) + int(action_space.shape[0])
        self.mlp = build_mlp(in_size=n_in, hid_sizes=hidden, out_size=1, squeeze_output=True,
                             normalize_input_layer=RunningNorm, activation=nn.ReLU)

    def forward(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor, done: th.Tensor) -> th.Tensor:
        return self.mlp(th.cat((state[:, SWARM], th.flatten(action, 1)), dim=1))
