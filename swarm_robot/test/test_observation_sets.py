"""The local observation sets beyond the paper's 10 values: labels, heading, patch memory."""
from __future__ import annotations

import numpy as np
import pytest

from swarm_robot.observation_sets import (
    OBSERVATIONS,
    LocalExtras,
    extend_observations,
    needs_heading,
    observation_labels,
    observation_of_labels,
)
from swarm_robot.robot_model import BLACK, GRAY, OBS_DIM, OBS_LABELS, WHITE


def test_every_set_is_the_papers_ten_values_then_its_extras_and_is_found_by_its_labels():
    assert observation_labels("paper") == OBS_LABELS
    assert observation_labels("heading_patch") == (*OBS_LABELS, "heading_cos", "heading_sin", "last_white",
                                                   "last_black")
    for name in OBSERVATIONS:
        assert observation_of_labels(observation_labels(name)) == name
    assert needs_heading("heading") and needs_heading("heading_patch") and not needs_heading("paper")
    with pytest.raises(ValueError, match="no observation set"):
        observation_of_labels((*OBS_LABELS, "heading_sin", "heading_cos"))
    with pytest.raises(ValueError, match="observation: unknown set 'compass'"):
        LocalExtras("compass", (1, 1))


def test_the_patch_memory_keeps_the_last_coloured_patch_until_reset():
    extras = LocalExtras("heading_patch", (1, 2))
    theta = np.array([[0.0, np.pi / 2]])
    seen = [extras.update(theta, np.array([[c0, c1]])) for c0, c1 in
            ((GRAY, GRAY), (WHITE, GRAY), (GRAY, BLACK), (GRAY, GRAY), (BLACK, WHITE))]
    assert [s[0, 0, 2:].tolist() for s in seen] == [[0, 0], [1, 0], [1, 0], [1, 0], [0, 1]]
    assert [s[0, 1, 2:].tolist() for s in seen] == [[0, 0], [0, 0], [0, 1], [0, 1], [1, 0]]
    assert np.allclose(seen[0][0, :, :2], [[1.0, 0.0], [0.0, 1.0]], atol=1e-7)
    extras.reset()
    assert extras.update(theta, np.array([[GRAY, GRAY]]))[0, :, 2:].tolist() == [[0, 0], [0, 0]]
    assert LocalExtras("paper", (3, 4)).update(np.zeros((3, 4)), np.zeros((3, 4))).shape == (3, 4, 0)
    with pytest.raises(ValueError, match="color: need shape"):
        extras.update(theta, np.zeros((2, 1)))


def test_an_episodes_observations_are_extended_as_the_stepwise_core_gives_them():
    rng = np.random.default_rng(3)
    t, e, n = 6, 2, 3
    obs = rng.uniform(0, 2, (t, e, n, OBS_DIM)).astype(np.float32)
    colors = rng.integers(0, 3, (t, e, n))
    obs[..., 6:9] = np.eye(3)[colors]
    theta = rng.uniform(-np.pi, np.pi, (t, e, n))
    out = extend_observations("heading_patch", obs, theta)
    assert out.shape == (t, e, n, OBS_DIM + 4) and np.array_equal(out[..., :OBS_DIM], obs)
    core = LocalExtras("heading_patch", (e, n))
    for k in range(t):
        assert np.array_equal(out[k, ..., OBS_DIM:], core.update(theta[k], colors[k]))
    assert np.array_equal(extend_observations("paper", obs, theta), obs)
    with pytest.raises(ValueError, match="need obs"):
        extend_observations("heading", obs, theta[:, :, :1])
