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
  Beyond the paper it may also see the change of the features over the step
  (``next_obs[..., SWARM] - obs[..., SWARM]``) and the episode time (``obs[..., TIME]``),
  as discriminators over transitions do (GAIfO, Torabi et al. 2018; AMP, Peng et al. 2021).

Beyond the paper, :class:`SwarmCriticPolicy` keeps the actor local but gives the value
function the swarm features and the episode time as well (a centralised critic, as in
MAPPO, Yu et al. 2022): the GAIL reward is a function of the swarm's state and time, which
one robot's 10 values cannot predict. Deployment is unchanged: only the actor is exported.
"""
from __future__ import annotations

from collections import OrderedDict

import gymnasium as gym
import torch as th
from imitation.rewards.reward_nets import RewardNet
from imitation.util.networks import RunningNorm, build_mlp
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn

from feature_aggregator.features import FEATURE_GROUPS, N_FEATURES
from feature_aggregator.joint_obs import EXTRAS_START, LOCAL, SWARM, TIME
from swarm_robot.observation_sets import OBSERVATIONS, check_observation, observation_labels

POLICY_HIDDEN = (64, 64)
"""Hidden layers of the policy and value MLPs (paper)."""
DISCRIMINATOR_HIDDEN = (32, 32)
"""Hidden layers of the discriminator MLP (paper)."""


class LocalObsExtractor(BaseFeaturesExtractor):
    """SB3 features extractor passing on the local values of the joint observation: the 10, then the extras.

    Args:
        observation_space: the joint observation space (34 + K,).
        observation: the observation set (:mod:`swarm_robot.observation_sets`) with those K extras.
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


class SwarmCriticExtractor(BaseFeaturesExtractor):
    """Features of the centralised critic: RunningNorm([local values and extras, 23 swarm features, episode time]).

    The statistics update only in training mode (SB3's PPO update), not while collecting.

    Args:
        observation_space: the joint observation space (34 + K,).
    """

    def __init__(self, observation_space: gym.spaces.Box):
        n = int(observation_space.shape[0])
        super().__init__(observation_space, features_dim=n)
        self.normalize_input = RunningNorm(n)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.normalize_input(observations)


class SplitMlpExtractor(MlpExtractor):
    """SB3's ``MlpExtractor`` with inputs of different widths for the actor and the critic."""

    def __init__(self, pi_dim: int, vf_dim: int, net_arch: dict, activation_fn: type[nn.Module]):
        super().__init__(pi_dim, net_arch=net_arch, activation_fn=activation_fn, device="cpu")
        layers, last = [], vf_dim
        for width in net_arch.get("vf", []):
            layers += [nn.Linear(last, width), activation_fn()]
            last = width
        self.value_net = nn.Sequential(*layers)
        self.latent_dim_vf = last


class SwarmCriticPolicy(ActorCriticPolicy):
    """The SwarmGAIL actor (local values only) with a centralised critic (:class:`SwarmCriticExtractor`)."""

    def __init__(self, *args, **kwargs):
        kwargs["share_features_extractor"] = False
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.vf_features_extractor = SwarmCriticExtractor(self.observation_space)
        self.mlp_extractor = SplitMlpExtractor(self.features_dim, self.vf_features_extractor.features_dim,
                                               self.net_arch, self.activation_fn)


def policy_class(critic: str = "local") -> str | type[ActorCriticPolicy]:
    """SB3's policy argument for a critic of :data:`gail_trainer.config.CRITICS`."""
    return SwarmCriticPolicy if critic == "swarm" else "MlpPolicy"


def policy_kwargs(hidden: tuple[int, ...] = POLICY_HIDDEN, *, log_std_init: float = 0.0,
                  observation: str = "paper") -> dict:
    """``policy_kwargs`` of SB3 PPO's ``MlpPolicy`` (or :class:`SwarmCriticPolicy`) for the decentralised
    SwarmGAIL policy (tanh MLPs) reading the local values of observation set ``observation``."""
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

    ``forward(state (B, 34 + K), action (B, 2), next_state, done) -> (B,)``; by default only
    ``state[:, SWARM]`` (the features of ``features``) and ``action`` are read; with
    ``transition`` also ``next_state[:, SWARM] - state[:, SWARM]`` (same features), with
    ``time`` also ``state[:, TIME]``. Larger logits mean "expert".

    Args:
        observation_space: the joint observation space (34 + K,).
        action_space: the (normalised) action space (2,).
        hidden: hidden layer sizes of the MLP.
        features: indices of the swarm features it sees (default: all 23; see :func:`kept_features`).
        spectral_norm: spectrally normalise every linear layer.
        input_noise: std of the noise added to the normalised inputs while training.
        transition: also see the change of the features over the step.
        time: also see the episode time.
        action: see the focal robot's action (the paper); without it the discriminator judges states only.
    """

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box, *,
                 hidden: tuple[int, ...] = DISCRIMINATOR_HIDDEN, features: tuple[int, ...] | None = None,
                 spectral_norm: bool = False, input_noise: float = 0.0, transition: bool = False,
                 time: bool = False, action: bool = True):
        super().__init__(observation_space, action_space, normalize_images=False)
        self.features = tuple(range(SWARM.stop - SWARM.start)) if features is None else tuple(features)
        self.register_buffer("columns", th.as_tensor([SWARM.start + i for i in self.features], dtype=th.long),
                             persistent=False)
        self.transition, self.time, self.action = bool(transition), bool(time), bool(action)
        n_in = len(self.features) * (2 if transition else 1) + int(time) + (int(action_space.shape[0]) if action else 0)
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

    def inputs(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor) -> th.Tensor:
        """The unnormalised input (B, n_in) the MLP sees."""
        feats = state.index_select(1, self.columns)
        parts = [feats]
        if self.transition:
            parts.append(next_state.index_select(1, self.columns) - feats)
        if self.time:
            parts.append(state[:, TIME])
        if self.action:
            parts.append(th.flatten(action, 1))
        return th.cat(parts, dim=1)

    def normalized_logits(self, x: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(logits (B,), normalised input (B, n_in) as a leaf that requires grad): for a gradient penalty."""
        xn = self.mlp.normalize_input(x).detach().requires_grad_(True)
        out = xn
        for name, module in self.mlp.named_children():
            if name != "normalize_input":
                out = module(out)
        return out, xn

    def forward(self, state: th.Tensor, action: th.Tensor, next_state: th.Tensor, done: th.Tensor) -> th.Tensor:
        return self.mlp(self.inputs(state, action, next_state))


def discriminator(cfg, observation_space: gym.spaces.Box, action_space: gym.spaces.Box) -> SwarmDiscriminator:
    """The discriminator of a :class:`~gail_trainer.config.TrainConfig`."""
    return SwarmDiscriminator(observation_space, action_space, hidden=cfg.disc_hidden,
                              features=kept_features(cfg.disc_drop), spectral_norm=cfg.disc_spectral_norm,
                              input_noise=cfg.disc_input_noise, transition=cfg.disc_transition, time=cfg.disc_time,
                              action=cfg.disc_action)
