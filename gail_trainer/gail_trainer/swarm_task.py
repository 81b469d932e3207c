"""A mission as a batched episodic task: simulator backend + swarm features + mission reward.

One :meth:`SwarmTask.step` is one control step of every env: the backend holds the
commands for one control period (1 s of 0.1 s physics substeps by default), then
the swarm features are updated with ``dt = control_period`` and the mission reward
of the step is computed from them. The local observation is the simulator's 10 values
followed by the extras of the task's observation set
(:mod:`swarm_robot.observation_sets`). An episode is ``episode_steps`` control steps
(51 s / 1 s = 51 by default); all envs reset together.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from feature_aggregator.features import BOUNDS, SwarmFeatures
from feature_aggregator.rewards import MissionReward
from swarm_robot.arena import Arena, ArenaError, load_arena
from swarm_robot.missions import MISSIONS
from swarm_robot.observation_sets import LocalExtras

from .sim_backend import SimBackend

EPISODE_SECONDS = 51.0
"""Episode length of the paper's protocol (s)."""


def default_arena_path(mission: str) -> Path:
    """The shipped arena of ``mission``: ``ros2_ws/config/arenas/<mission>.json``."""
    if mission not in MISSIONS:
        raise ValueError(f"mission: unknown {mission!r}; expected one of {', '.join(MISSIONS)}")
    from swarm_interface.workspace import ARENA_DIR
    return ARENA_DIR / f"{mission}.json"


def mission_arena(mission: str, arena: str | Path | None = None) -> Arena:
    """Load the arena ``arena`` (default: the mission's shipped arena) and check its mission.

    ``arena`` is an arena file, or a demonstration bag (directory or ``.mcap`` file) whose
    session's arena is meant (as ``swarmgail train`` records when it takes the arena from
    the bags). Every error names the path.
    """
    path = Path(arena) if arena else default_arena_path(mission)
    if is_bag(path):
        return _bag_arena(path, mission)
    if not path.is_file():
        raise FileNotFoundError(f"arena: no arena file {path} for mission {mission!r}")
    try:
        loaded = load_arena(path)
    except ArenaError as exc:
        raise ArenaError("arena", str(exc) if str(path) in str(exc) else f"{path}: {exc}") from None
    if loaded.mission != mission:
        raise ValueError(f"arena: {path} is an arena for mission {loaded.mission!r}, not {mission!r}")
    return loaded


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a bag (a directory with ``metadata.yaml`` or an ``.mcap`` file) rather than an arena file."""
    path = Path(path)
    return (path / "metadata.yaml").is_file() or (path.suffix == ".mcap" and path.is_file())


def _bag_arena(path: Path, mission: str) -> Arena:
    from swarm_bags.errors import BagError
    from swarm_bags.trajectories import load_demonstration

    try:
        return load_demonstration(path, mission=mission).session.arena_object()
    except BagError as exc:
        raise ArenaError("arena", str(exc)) from None


def episode_steps(episode_seconds: float, control_period: float) -> int:
    """Control steps of an episode; the length must be a whole number of control periods."""
    steps = episode_seconds / control_period
    if steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise ValueError(f"episode_seconds: {episode_seconds} s is not a whole number of "
                         f"{control_period} s control periods")
    return int(round(steps))


class SwarmTask:
    """E envs of one mission with their features and rewards.

    Args:
        mission: one of :data:`feature_aggregator.rewards.MISSIONS`.
        backend: the simulator (in-process shards or lock-step nodes).
        episode_seconds: episode length (s), a whole number of control periods.
        bounds: the arena's (xmin, ymin, xmax, ymax) (m), for the coverage grid.
        observation: the robots' observation set (default: the paper's 10 values).
    """

    def __init__(self, *, mission: str, backend: SimBackend, episode_seconds: float = EPISODE_SECONDS,
                 bounds: tuple[float, float, float, float] = BOUNDS, observation: str = "paper"):
        self.mission = mission
        self.backend = backend
        self.n_envs, self.n_robots = backend.n_envs, backend.n_robots
        self.dt = backend.control_period
        self.episode_steps = episode_steps(episode_seconds, self.dt)
        self.features = SwarmFeatures(n_envs=self.n_envs, n_robots=self.n_robots, bounds=bounds)
        self.reward = MissionReward(mission=mission, n_envs=self.n_envs, n_robots=self.n_robots)
        self.extras = LocalExtras(observation, (self.n_envs, self.n_robots))
        self.t = 0
        """Control steps taken in the current episode."""

    def reset(self, seed: int | None = None, *, env_seeds: Sequence[int] | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Start an episode in every env -> local obs (E, N, 10 + K) float32, features (E, 23) float64.

        ``seed`` respawns the backend's shards from one seed; ``env_seeds`` (E,) instead
        respawns each env from its own seed (in-process backends only).
        """
        if (seed is None) == (env_seeds is None):
            raise ValueError("reset needs exactly one of seed and env_seeds")
        state = self.backend.reset(seed) if env_seeds is None else self.backend.reset_envs(env_seeds)
        self.features.reset()
        self.reward.reset()
        self.extras.reset()
        self.t = 0
        feats = self.features.update(positions=state.pos, speeds=state.speed, colors=state.color, dt=0.0)
        return self._local(state), feats

    def step(self, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control step holding ``cmd`` (E, N, 2) (v m/s, w rad/s).

        Returns local obs (E, N, 10 + K) float32 and features (E, 23) after the step,
        and the step's mission reward (E,).
        """
        if self.t >= self.episode_steps:
            raise RuntimeError("the episode is over; call reset first")
        state = self.backend.step(cmd)
        feats = self.features.update(positions=state.pos, speeds=state.speed, colors=state.color, dt=self.dt)
        rewards = self.reward.step(features=feats, positions=state.pos, colors=state.color)
        self.t += 1
        return self._local(state), feats, rewards

    def _local(self, state) -> np.ndarray:
        if not self.extras.size:
            return state.obs
        return np.concatenate((state.obs, self.extras.update(state.theta, state.color)), axis=-1)

    @property
    def observation(self) -> str:
        """The robots' observation set."""
        return self.extras.observation

    @property
    def done(self) -> bool:
        """Whether the current episode has reached its last step."""
        return self.t >= self.episode_steps
