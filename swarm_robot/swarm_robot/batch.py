"""Selecting environments of a batch: the one ``env_mask`` convention of every batched core."""
from __future__ import annotations

import numpy as np


def env_mask_array(env_mask, n_envs: int) -> np.ndarray:
    """``env_mask`` as an ``(n_envs,)`` bool array.

    ``None`` selects every env; a bool array must be shaped ``(n_envs,)``; anything else
    is a sequence of integer env indices in ``[-n_envs, n_envs)``. ValueError otherwise.
    """
    if env_mask is None:
        return np.ones(n_envs, dtype=bool)
    m = np.asarray(env_mask)
    if m.dtype == bool:
        if m.shape != (n_envs,):
            raise ValueError(f"bool env_mask must be shaped ({n_envs},), got {m.shape}")
        return m
    if m.size and (not np.issubdtype(m.dtype, np.integer) or m.min() < -n_envs or m.max() >= n_envs):
        raise ValueError(f"env_mask must be an ({n_envs},) bool mask or env indices, got {env_mask!r}")
    out = np.zeros(n_envs, dtype=bool)
    out[m.astype(np.int64).reshape(-1)] = True
    return out
