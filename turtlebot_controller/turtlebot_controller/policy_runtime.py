"""Run an exported SwarmGAIL policy with numpy only (no torch, no stable-baselines3).

An exported policy is two files with the same stem:

``<stem>.npz``
    the actor MLP's parameters ``weight_0, bias_0, ..., weight_K, bias_K``
    (float32; ``weight_k`` is (out, in) as in torch); hidden layers use
    ``activation``, the last layer is linear and gives the *mean* normalised action.
``<stem>.json``
    the layout: ``format`` = ``"swarmgail-policy"``, ``version``, ``obs_labels``
    (the local observation values the policy reads, in order: the 10 of the paper, then
    the extras of its observation set, :mod:`swarm_robot.observation_sets`), ``action_labels``
    (``["v", "w"]``), ``activation`` (``"tanh"`` or ``"relu"``), ``action_low`` /
    ``action_high`` (physical limits), and free-form ``metadata`` (mission, run,
    snapshot, ...).

The policy maps a local observation ``(..., obs_dim)`` (|v| m/s, 5 lidar sectors m,
ground one-hot gray/white/black, bumper, then any extras) to the deterministic (mean) command:
the network's output is clipped to ``[-1, 1]`` and mapped affinely to
``[action_low, action_high]``, giving ``(..., 2)`` = (v m/s, w rad/s).
"""
from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from swarm_interface.atomic import AtomicFiles
from swarm_robot.observation_sets import observation_of_labels

FORMAT = "swarmgail-policy"
VERSION = 1
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}


class PolicyFormatError(ValueError):
    """An exported policy is missing or malformed; the message names the file and the problem."""


class MlpPolicy:
    """A deterministic MLP policy: ``policy(obs (..., obs_dim)) -> (..., 2)`` = (v m/s, w rad/s).

    Args:
        weights: per layer, (out, in) matrices.
        biases: per layer, (out,) vectors.
        activation: name of the hidden-layer activation.
        obs_labels: names of the observation values the policy reads.
        action_low: physical action at normalised -1, (2,).
        action_high: physical action at normalised +1, (2,).
        metadata: free-form information about the policy.
    """

    def __init__(self, *, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], activation: str,
                 obs_labels: Sequence[str], action_low: Sequence[float], action_high: Sequence[float],
                 metadata: Mapping | None = None):
        if activation not in ACTIVATIONS:
            raise PolicyFormatError(f"activation: unknown {activation!r}; expected one of {sorted(ACTIVATIONS)}")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        self.activation = activation
        self.obs_labels = tuple(obs_labels)
        self.action_low = np.asarray(action_low, dtype=np.float64)
        self.action_high = np.asarray(action_high, dtype=np.float64)
        self.metadata = dict(metadata or {})
        n_in = len(self.obs_labels)
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 2 or b.shape != (w.shape[0],) or w.shape[1] != n_in:
                raise PolicyFormatError(f"layer {k}: weight {w.shape} and bias {b.shape} do not chain "
                                        f"from {n_in} inputs")
            n_in = w.shape[0]
        if not self.weights or n_in != 2 or self.action_low.shape != (2,) or self.action_high.shape != (2,):
            raise PolicyFormatError(f"the network must end in 2 outputs with 2 action limits, got {n_in}")
        self._act = ACTIVATIONS[activation]
        self._layers = [(w.T, b) for w, b in zip(self.weights, self.biases)]
        """(weight transposed (a view: in-place changes of ``weights`` show), bias) per layer."""
        try:
            observation_of_labels(self.obs_labels)
        except ValueError as exc:
            raise PolicyFormatError(str(exc)) from None

    @property
    def obs_dim(self) -> int:
        return len(self.obs_labels)

    @property
    def observation(self) -> str:
        """The observation set of ``obs_labels`` (:mod:`swarm_robot.observation_sets`)."""
        return observation_of_labels(self.obs_labels)

    def normalized(self, obs: np.ndarray) -> np.ndarray:
        """The mean normalised action (..., 2), unclipped, for observations (..., obs_dim)."""
        x = np.asarray(obs, dtype=np.float64)
        if x.shape[-1:] != (self.obs_dim,):
            raise ValueError(f"obs must be shaped (..., {self.obs_dim}) ({', '.join(self.obs_labels)}), got {x.shape}")
        *hidden, (w_last, b_last) = self._layers
        for w_t, b in hidden:
            x = self._act(x @ w_t + b)
        return x @ w_last + b_last

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic command (..., 2) = (v m/s, w rad/s) for local observations (..., obs_dim)."""
        a = np.clip(self.normalized(obs), -1.0, 1.0)
        return self.action_low + (a + 1.0) * 0.5 * (self.action_high - self.action_low)


def policy_files(path: str | Path) -> tuple[Path, Path]:
    """The (.npz, .json) pair of an exported policy given either file, their stem, or a run directory."""
    p = Path(path)
    if p.is_dir():
        p = p / "policy.npz"
    stem = p.with_suffix("") if p.suffix in (".npz", ".json") else p
    return stem.with_suffix(".npz"), stem.with_suffix(".json")


def save_policy(path: str | Path, *, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], activation: str,
                obs_labels: Sequence[str], action_low: Sequence[float], action_high: Sequence[float],
                metadata: Mapping | None = None) -> Path:
    """Write an exported policy (``<stem>.npz`` + ``<stem>.json``); returns the .npz path.

    Atomically (:class:`swarm_interface.atomic.AtomicFiles`): both files are written in full first, then the
    .json and last the .npz replace the old ones; a failed write leaves the old pair (or no .npz)."""
    policy = MlpPolicy(weights=weights, biases=biases, activation=activation, obs_labels=obs_labels,
                       action_low=action_low, action_high=action_high, metadata=metadata)
    npz, meta = policy_files(path)
    npz.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for k, (w, b) in enumerate(zip(policy.weights, policy.biases)):
        arrays[f"weight_{k}"], arrays[f"bias_{k}"] = w.astype(np.float32), b.astype(np.float32)
    layout = {"format": FORMAT, "version": VERSION, "obs_labels": list(policy.obs_labels), "action_labels": ["v", "w"],
              "activation": activation, "n_layers": len(policy.weights),
              "action_low": policy.action_low.tolist(), "action_high": policy.action_high.tolist(),
              "metadata": dict(metadata or {})}
    with AtomicFiles() as files:  # the .npz, which readers look for, last
        files.write_text(meta, json.dumps(layout, indent=2) + "\n")
        with files.open(npz, "wb") as fh:
            np.savez(fh, **arrays)
    return npz


def load_policy(path: str | Path) -> MlpPolicy:
    """Load an exported policy (see the module docstring) -> ``callable(obs_local (..., 10)) -> (..., 2)``."""
    npz, meta = policy_files(path)
    for f in (npz, meta):
        if not f.is_file():
            raise PolicyFormatError(f"{f}: no such file (an exported policy is a .npz and a .json with the same stem)")
    try:
        layout = json.loads(meta.read_text())
    except json.JSONDecodeError as exc:
        raise PolicyFormatError(f"{meta}: not JSON ({exc})") from exc
    if not isinstance(layout, dict) or layout.get("format") != FORMAT:
        raise PolicyFormatError(f"{meta}: format: expected {FORMAT!r}")
    if layout.get("version") != VERSION:
        raise PolicyFormatError(f"{meta}: version: expected {VERSION}, got {layout.get('version')!r}")
    missing = [k for k in ("obs_labels", "activation", "n_layers", "action_low", "action_high") if k not in layout]
    if missing:
        raise PolicyFormatError(f"{meta}: missing fields {missing}")
    with np.load(npz) as data:
        n = int(layout["n_layers"])
        absent = [k for i in range(n) for k in (f"weight_{i}", f"bias_{i}") if k not in data]
        if absent:
            raise PolicyFormatError(f"{npz}: missing arrays {absent}")
        weights = [data[f"weight_{i}"] for i in range(n)]
        biases = [data[f"bias_{i}"] for i in range(n)]
    try:
        return MlpPolicy(weights=weights, biases=biases, activation=layout["activation"],
                         obs_labels=layout["obs_labels"], action_low=layout["action_low"],
                         action_high=layout["action_high"], metadata=layout.get("metadata"))
    except PolicyFormatError as exc:
        raise PolicyFormatError(f"{npz}: {exc}") from exc
