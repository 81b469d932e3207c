"""Layout of the joint observation of one robot: its local values, then its swarm's features.

The vector has 33 values: the robot's 10 local observations
(:data:`swarm_sim_node.robot_model.OBS_LABELS`: |v|, 5 lidar sectors, ground
one-hot, bumper) followed by the 23 swarm-level features of its environment
(:data:`feature_aggregator.features.FEATURE_LABELS`), then the K local extras of a
beyond-paper observation set (:mod:`swarm_sim_node.observation_sets`; K = 0 for the
paper's), from ``EXTRAS_START`` on. The policy reads only ``LOCAL`` and the extras, the
GAIL discriminator only ``SWARM`` (plus the action).
"""
from __future__ import annotations

import numpy as np

from feature_aggregator.features import FEATURE_LABELS
from swarm_sim_node.robot_model import OBS_LABELS

JOINT_LABELS = (*OBS_LABELS, *FEATURE_LABELS)
"""The 33 labels of the joint observation, in order."""
LOCAL = slice(0, len(OBS_LABELS))
"""The robot's 10 local values."""
SWARM = slice(len(OBS_LABELS), len(JOINT_LABELS))
"""The 23 swarm features."""
EXTRAS_START = SWARM.stop
"""Where the local extras of an observation set begin."""
assert (LOCAL, SWARM) == (slice(0, 10), slice(10, 33))


def joint_obs(local: np.ndarray, features: np.ndarray) -> np.ndarray:
    """Joint observations (..., E, N, 33 + K) float32 from local (..., E, N, 10 + K) (the 10 values, then
    K extras) and features (..., E, 23)."""
    local = np.asarray(local, dtype=np.float32)
    feats = np.asarray(features, dtype=np.float32)
    if local.shape[-1] < LOCAL.stop or feats.shape[-1] != SWARM.stop - SWARM.start:
        raise ValueError(f"need local (..., {LOCAL.stop} or more) and features (..., {SWARM.stop - SWARM.start}), "
                         f"got {local.shape} and {feats.shape}")
    if local.shape[:-2] != feats.shape[:-1]:
        raise ValueError(f"local {local.shape} and features {feats.shape} disagree on the leading axes")
    swarm = np.broadcast_to(feats[..., None, :], (*local.shape[:-1], feats.shape[-1]))
    return np.concatenate((local[..., LOCAL], swarm, local[..., LOCAL.stop:]), axis=-1)
