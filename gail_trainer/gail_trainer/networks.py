"""The two networks of SwarmGAIL and what each may see of the joint observation.

Paper, section III-D (Kraus & Kuckling): one decentralised policy (MLP 64-64,
trained by PPO) acts from the focal robot's 10 local values only; the
discriminator (MLP 32-32) classifies swarm-feature/action pairs and never sees a
local observation. The paper zeroed the unused parts of a joint vector; here each
network slices its part out of the joint observation instead:

* :class:`LocalObsExtractor` is the SB3 features extractor of the policy (and, as
  SB3 shares it by default, of the value function): ``obs[..., LOCAL]``, followed by the
  local extras of a beyond-paper observation set (``obs[..., EXTRAS_START:]``).
* :class:`SwarmDiscriminator` is an ``imitation`` reward net whose logit is
  ``MLP(RunningNorm([obs[..., SWARM], action]))``. The features are recorded
  unnormalised (seconds, counts, metres); the input :class:`RunningNorm` layer
  normalises them, updating its statistics only while the discriminator trains.
"""
from __future__ import annotations

from collections import OrderedDict

import gymnasium as gym
import torch as th
from imitation.rewards.reward_nets import RewardNet
from imitation.util.networks import RunningNorm, build_mlp
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from feature_aggregator.features import FEATURE_GROUPS, N_FEATURES
from feature_aggregator.joint_obs import EXTRAS_START, LOCAL, SWARM
from swarm_sim_node.observation_sets import OBSERVATIONS, check_observation, observation_labels

POLICY_HIDDEN = (64, 64)
"""Hidden layers of the policy and value MLPs (paper)."""
DISCRIMINATOR_HIDDEN = (32, 32)
"""Hidden layers of the discriminator MLP (paper)."""


class LocalObsExtractor(BaseFeaturesExtractor):
    """SB3 features extractor passing on the local values of the joint observation: the 10, then the extras.

    Args:
        observation_space: the joint observation space (33 + K,).
        observation: the observation set (:mod:`swarm_sim_node.observation_sets`) with those K extras.
    """

    def __init__(self, observation_space: gym.spaces.Box, observation: str = "paper"):
        n_extra = len(OBSERVATIONS[check_observation(observation)])
        if observation_space.shape != (EXTRAS_START + n_extra,):
            raise ValueError(f"observation: set {observation!r} needs a joint observation of {EXTRAS_START + n_extra} "
                             f"values, the space has {observation_space.shape}")
        super().__init__(observation_space, features_dim=LOCAL.stop - LOCAL.start + n_extra)
        self.observation = observation
        self.labels = observation_labels(observation)
        """Names of the values the policy reads, in order."""
        self._n_extra = n_extra

    def forward(self, observations: th.Tensor) -> th.Tensor:
        if not self._n_extra:
            return observations[..., LOCAL]
        return th.cat((observations[..., LOCAL], observations[..., EXTRAS_START:]), dim=-1)


def policy_kwargs(hidden: tuple[int, ...] = POLICY_HIDDEN, *, log_std_init: float = 0.0,
                  observation: str = "paper") -> dict:
    """``policy_kwargs`` of SB3 PPO's ``MlpPolicy`` for the decentralised SwarmGAIL policy (tanh MLPs)
    reading the local values of observation set ``observation``."""
    out = {"features_extractor_class": LocalObsExtractor, "net_arch": {"pi": list(hidden), "vf": list(hidden)},
           "activation_fn": nn.Tanh, "log_std_init": log_std_init}
    if observation != "paper":
        out["features_extractor_kwargs"] = {"observation": observation}
    return out


class InputNoise(nn.Module):
    """Adds N(0, std^2) noise to its input in training mode only (the generator's reward is noise-free)."""

    def __init__(self, std: float):
        super().__init__()
        self.std = float(std)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return x + self.std * th.randn_like(x) if self.training and self.std > 0 else x


def kept_features(drop: tuple[str, ...] = ()) -> tuple[int, ...]:
    """Indices (into the 23 features) of the features outside the dropped groups of :data:`FEATURE_GROUPS`."""
    dropped = {i for g in drop for i in FEATURE_GROUPS[g]}
    return tuple(i for i in range(N_FEATURES) if i not in dropped)


class SwarmDiscriminator(RewardNet):
    """GAIL discriminator logit from the swarm features of the state and the focal robot's action.

    ``forward(state (B, 33 + K), action (B, 2), next_state, done) -> (B,)``; only
    ``state[:, SWARM]`` (the features of ``features``) and ``action`` are read. Larger
    logits mean "expert".

    Args:
        observation_space: the joint observation space (33 + K,).
        action_space: the (normalised) action space (2,).
        hidden: hidden layer sizes of the MLP.
        features: indices of the swarm features it sees (default: all 23; see :func:`kept_features`).
        spectral_norm: spectrally normalise every linear layer.
        input_noise: std of the noise added to the normalised inputs while training.
    """

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box, *,
                 hidden: tuple[int, ...] = DISCRIMINATOR_HIDDEN, features: tuple[int, ...] | None = None,
                 spectral_norm: bool = False, input_noise: float = 0.0):
        super().__init__(observation_space, action_space, normalize_images=False)
        self.features = tuple(range(SWARM.stop - SWARM.start)) if features is None else tuple(features)
        self.register_buffer("columns", th.as_tensor([SWARM.start + i for i in self.features], dtype=th.long),
                             persistent=False)
        n_in = len(self.features) + int(action_space.shape[0])
        mlp = build_mlp(in_size=n_in, hid_sizes=hidden, out_size=1, squeeze_output=True,
                        normalize_input_layer=RunningNorm, activation=nn.ReLU)
        layers = []
        for name, module in mlp.named_children():
            if spectral_norm and isinstance(module, nn.Linear):
                module = nn.utils.parametrizations.spectral_norm(module)
            layers.append((name, module))
            if name == "normalize_input" and input_noise > 0:
                layers.append(("input_noise", InputNoise(input_noise)))
        self.mlp = nn.Sequential(OrderedDict(layers))

    def forward(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor, done: th.Tensor) -> th.Tensor:
        return self.mlp(th.cat((state.index_select(1, self.columns), th.flatten(action, 1)), dim=1))


def discriminator(cfg, observation_space: gym.spaces.Box, action_space: gym.spaces.Box) -> SwarmDiscriminator:
    """The discriminator of a :class:`~gail_trainer.config.TrainConfig`."""
    return SwarmDiscriminator(observation_space, action_space, hidden=cfg.disc_hidden,
                              features=kept_features(cfg.disc_drop), spectral_norm=cfg.disc_spectral_norm,
                              input_noise=cfg.disc_input_noise)
