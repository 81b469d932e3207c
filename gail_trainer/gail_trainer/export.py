"""Export the actor of an SB3 policy to the numpy runtime format of the controller.

The exported network is the deterministic path of
:class:`stable_baselines3.common.policies.ActorCriticPolicy` with the
:class:`~gail_trainer.networks.LocalObsExtractor`: local values (the 10 and the extras of the
policy's observation set, named in ``obs_labels``) -> ``mlp_extractor.policy_net``
(Linear + activation per hidden layer) -> ``action_net`` (Linear) = mean normalised
action, which :mod:`turtlebot_controller.policy_runtime` clips and rescales to
(v m/s, w rad/s) exactly as :func:`gail_trainer.spaces.to_physical` does in training.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW
from turtlebot_controller.policy_runtime import MlpPolicy, save_policy

from .networks import LocalObsExtractor

_ACTIVATIONS = {nn.Tanh: "tanh", nn.ReLU: "relu"}


def actor_layers(policy: ActorCriticPolicy) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """Weights (out, in), biases and activation name of the policy's deterministic actor."""
    if not isinstance(policy.pi_features_extractor, LocalObsExtractor):
        raise TypeError("only policies reading the local observation through LocalObsExtractor can be exported")
    linears, activations = [], set()
    for module in policy.mlp_extractor.policy_net:
        if isinstance(module, nn.Linear):
            linears.append(module)
        elif type(module) in _ACTIVATIONS:
            activations.add(_ACTIVATIONS[type(module)])
        else:
            raise TypeError(f"cannot export a policy layer of type {type(module).__name__}")
    linears.append(policy.action_net)
    if len(activations) > 1:
        raise TypeError(f"mixed activations {activations} cannot be exported")
    weights = [m.weight.detach().cpu().numpy().copy() for m in linears]
    biases = [m.bias.detach().cpu().numpy().copy() for m in linears]
    return weights, biases, activations.pop() if activations else "tanh"


def runtime_policy(policy: ActorCriticPolicy, metadata: Mapping | None = None) -> MlpPolicy:
    """The numpy runtime equivalent of ``policy``'s deterministic actor (without writing files)."""
    weights, biases, activation = actor_layers(policy)
    return MlpPolicy(weights=weights, biases=biases, activation=activation,
                     obs_labels=policy.pi_features_extractor.labels, action_low=ACTION_LOW, action_high=ACTION_HIGH,
                     metadata=metadata)


def export_policy(policy: ActorCriticPolicy, path: str | Path, metadata: Mapping | None = None) -> Path:
    """Write ``<path>.npz`` + ``<path>.json`` loadable by ``turtlebot_controller.policy_runtime.load_policy``."""
    weights, biases, activation = actor_layers(policy)
    return save_policy(path, weights=weights, biases=biases, activation=activation,
                       obs_labels=policy.pi_features_extractor.labels,
                       action_low=ACTION_LOW, action_high=ACTION_HIGH, metadata=metadata)
