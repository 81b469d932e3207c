"""A reward-free measure of imitation: how far a policy's swarm features are from the demonstrations'.

For each of the 23 swarm features, the values over every control step after the
reset (steps 1..T) of every rollout are pooled into one 1-D sample; the distance of
a policy to the demonstrations is the mean over features of the 1-D Wasserstein-1
distance between its sample and the demonstrations', each divided by the spread of
the demonstrations' sample (its standard deviation). A feature the demonstrations
hold constant (standing still: speed 0) would divide by zero, so the scale is
floored at :data:`SCALE_FLOOR` times the feature's spread over all rollouts the
caller compares (``reference``), and a feature constant everywhere is left out.
0 means the same per-feature distributions; 1 means, on average, one demonstration
standard deviation of transport.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import wasserstein_distance

SCALE_FLOOR = 0.1
"""Floor of a feature's scale, as a fraction of its spread over all compared rollouts."""


def pooled(features: np.ndarray) -> np.ndarray:
    """Feature samples (S, F) from rollout features (T+1, E, F): steps 1..T of every env, flattened."""
    f = np.asarray(features, dtype=np.float64)
    if f.ndim != 3 or f.shape[0] < 2:
        raise ValueError(f"features: need (T+1, E, F) with T >= 1, got shape {f.shape}")
    return f[1:].reshape(-1, f.shape[-1])


def wasserstein_1d(a: np.ndarray, b: np.ndarray) -> float:
    """Wasserstein-1 distance between the empirical distributions of samples ``a`` and ``b`` (1-D)."""
    if np.size(a) == 0 or np.size(b) == 0:
        raise ValueError("wasserstein_1d: empty sample")
    return float(wasserstein_distance(np.ravel(a), np.ravel(b)))


def feature_scales(demo: np.ndarray, reference: Sequence[np.ndarray] = ()) -> np.ndarray:
    """Per-feature scale (F,): the demonstrations' std, floored at SCALE_FLOOR x the std of all samples.

    Args:
        demo: demonstration samples (S, F) (:func:`pooled`).
        reference: further samples (S_k, F) pooled with ``demo`` for the floor.
    """
    everything = np.concatenate([demo, *reference], axis=0)
    return np.maximum(demo.std(axis=0), SCALE_FLOOR * everything.std(axis=0))


def feature_distances(policy: np.ndarray, demo: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """Per-feature scaled distances (F,) of policy samples (S, F) to demonstration samples (S', F); NaN where
    scale 0."""
    out = np.full(demo.shape[1], np.nan)
    for k in range(demo.shape[1]):
        if scales[k] > 0:
            out[k] = wasserstein_1d(policy[:, k], demo[:, k]) / scales[k]
    return out


def feature_distance(policy: np.ndarray, demo: np.ndarray, scales: np.ndarray,
                     columns: Sequence[int] | None = None) -> float:
    """The mean scaled distance over features (``columns``, default all) with a non-zero scale."""
    d = feature_distances(policy, demo, scales)
    if columns is not None:
        d = d[list(columns)]
    d = d[np.isfinite(d)]
    return float(d.mean()) if d.size else 0.0
