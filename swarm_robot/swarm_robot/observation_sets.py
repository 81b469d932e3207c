"""Local observation sets: the paper's 10 values and, beyond the paper, extras a TurtleBot 4 can sense.

A policy observes one of :data:`OBSERVATIONS`: the 10 values of
:data:`~swarm_robot.robot_model.OBS_LABELS`, followed by the extras of its set, in order:

``paper``
    no extras (the paper's observation).
``heading``
    ``heading_cos``, ``heading_sin``: the robot's heading in the arena frame (rad), as the
    odometry of a robot started facing the arena's +x reports it, or the motion-capture
    yaw the controller already reads for its virtual sensors.
``heading_patch``
    the heading, then ``last_white``, ``last_black``: a one-patch memory, the one-hot of
    the last coloured patch the robot stood on (both 0 before the first), from the ground
    sensor's history alone.

The paper suspected that the 10 values lack the structure to navigate in Foraging (the
nest and the source lie in fixed directions of the arena; whether an item is carried is
not observed); these sets add exactly that, and nothing a robot could not sense itself.

:class:`LocalExtras` is the batched (E, N) core the trainer's task and the robot's
controller (E = N = 1) both use; :func:`extend_observations` applies it to a recorded
episode.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .robot_model import BLACK, GRAY, OBS_DIM, OBS_LABELS, WHITE

HEADING_LABELS = ("heading_cos", "heading_sin")
PATCH_LABELS = ("last_white", "last_black")
OBSERVATIONS: dict[str, tuple[str, ...]] = {
    "paper": (),
    "heading": HEADING_LABELS,
    "heading_patch": (*HEADING_LABELS, *PATCH_LABELS),
}
"""Extra labels of each observation set, after the 10 of ``OBS_LABELS``."""
_COLOR = slice(OBS_LABELS.index("ground_gray"), OBS_LABELS.index("ground_black") + 1)


def check_observation(name: str) -> str:
    """``name`` if it is an observation set, else a ValueError listing them."""
    if name not in OBSERVATIONS:
        raise ValueError(f"observation: unknown set {name!r}; expected one of {', '.join(OBSERVATIONS)}")
    return name


def observation_labels(name: str) -> tuple[str, ...]:
    """Every value of set ``name``, in order: the 10 of ``OBS_LABELS``, then its extras."""
    return (*OBS_LABELS, *OBSERVATIONS[check_observation(name)])


def observation_of_labels(labels: Sequence[str]) -> str:
    """The set whose values are ``labels`` (an exported policy's ``obs_labels``); ValueError if none."""
    labels = tuple(labels)
    for name in OBSERVATIONS:
        if observation_labels(name) == labels:
            return name
    raise ValueError(f"obs_labels: {', '.join(labels)} is no observation set ({', '.join(OBSERVATIONS)}: "
                     f"{', '.join(OBS_LABELS)} then the set's extras)")


def needs_heading(name: str) -> bool:
    """Whether set ``name`` reads the robot's heading."""
    return HEADING_LABELS[0] in OBSERVATIONS[check_observation(name)]


class LocalExtras:
    """The extras of one observation set for (E, N) robots; holds the patch memory.

    Args:
        observation: a name of :data:`OBSERVATIONS`.
        shape: (E, N) robots.
    """

    def __init__(self, observation: str, shape: tuple[int, int]):
        self.observation = check_observation(observation)
        self.labels = OBSERVATIONS[observation]
        self.shape = tuple(int(s) for s in shape)
        self.needs_heading = needs_heading(observation)
        self._patch = PATCH_LABELS[0] in self.labels
        self.last_patch = np.full(self.shape, GRAY, dtype=np.uint8)
        """Colour code (E, N) of the last coloured patch each robot stood on (GRAY: none yet)."""

    @property
    def size(self) -> int:
        """Extra values per robot."""
        return len(self.labels)

    def reset(self) -> None:
        """Forget every robot's last patch (a new episode)."""
        self.last_patch[...] = GRAY

    def update(self, theta: np.ndarray, color: np.ndarray) -> np.ndarray:
        """Extras (E, N, K) float32 after the robots' headings (E, N) rad and ground colours (E, N) were read."""
        color = np.asarray(color)
        if color.shape != self.shape:
            raise ValueError(f"color: need shape {self.shape}, got {color.shape}")
        self.last_patch = np.where(color != GRAY, color, self.last_patch).astype(np.uint8)
        parts = []
        if self.needs_heading:
            theta = np.asarray(theta, dtype=np.float64)
            if theta.shape != self.shape:
                raise ValueError(f"theta: need shape {self.shape}, got {theta.shape}")
            parts += [np.cos(theta), np.sin(theta)]
        if self._patch:
            parts += [self.last_patch == WHITE, self.last_patch == BLACK]
        if not parts:
            return np.zeros((*self.shape, 0), dtype=np.float32)
        return np.stack(parts, axis=-1).astype(np.float32)


def colors_of(obs: np.ndarray) -> np.ndarray:
    """Ground colour codes (...) uint8 from local observations (..., >= 10) (their one-hot)."""
    return np.asarray(obs)[..., _COLOR].argmax(-1).astype(np.uint8)


def extend_observations(observation: str, obs: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """An episode's observations in set ``observation``: (T, E, N, 10) float32 and headings (T, E, N) rad,
    step 0 the episode's first, -> (T, E, N, 10 + K) float32 (the extras as :class:`LocalExtras` gives them)."""
    obs = np.asarray(obs, dtype=np.float32)
    theta = np.asarray(theta, dtype=np.float64)
    if obs.ndim != 4 or obs.shape[-1] != OBS_DIM or theta.shape != obs.shape[:3]:
        raise ValueError(f"need obs (T, E, N, {OBS_DIM}) and theta (T, E, N), got {obs.shape} and {theta.shape}")
    extras = LocalExtras(observation, obs.shape[1:3])
    if not extras.size:
        return obs
    colors = colors_of(obs)
    return np.concatenate((obs, np.stack([extras.update(theta[t], colors[t]) for t in range(len(obs))])), axis=-1)
