"""Lock-step stepping of a batched simulator from flat arrays: the core of the lock-step node.

A trainer drives a :class:`LockstepSim` one control step at a time. On ROS the
request and the reply are each ONE ``std_msgs/Float64MultiArray`` (float64 so the
positions and commands cross the wire bit-exactly: the same seed gives the same
trajectory in-process and over ROS). Wire format (flat float64 arrays):

request ``[seq, op, seed, cmd...]``
    ``seq``: the trainer's step counter, echoed in the reply; ``op``: ``OP_RESET``
    (respawn every env from ``seed``, an integer in [0, 2**31); ``cmd`` is empty)
    or ``OP_STEP`` (hold ``cmd`` = (E, N, 2) (v m/s, w rad/s), row-major, for one
    control period; ``seed`` is ignored).
reply ``[seq, status, n_envs, n_robots, obs..., pos..., speed..., theta...]``
    ``status`` ``STATUS_OK``; ``obs`` (E, N, 10) local observations after the step
    (or reset), ``pos`` (E, N, 2) m, ``speed`` (E, N) achieved forward speed m/s,
    ``theta`` (E, N) headings rad.
    A rejected request is answered ``[seq, STATUS_ERROR, n_envs, n_robots]`` and
    the reason is logged by the node; the simulator state is unchanged.

The ground colour of each robot is the one-hot of its observation, so it is not sent.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.observation_sets import colors_of
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import OBS_DIM
from swarm_sim_node.engine import SwarmSim

OP_RESET, OP_STEP = 0, 1
STATUS_OK, STATUS_ERROR = 0, 1
REQUEST_HEADER = 3
REPLY_HEADER = 4
MAX_SEED = 2 ** 31
_FIELDS = ("obs", "pos", "speed", "theta")


class LockstepError(ValueError):
    """A lock-step request or reply is malformed; the message names the problem."""


@dataclass(frozen=True)
class SimState:
    """What a trainer needs of the simulator after a step or reset, batched (E, N, ...)."""

    obs: np.ndarray
    """Local observations (E, N, 10) float32."""
    pos: np.ndarray
    """Positions (E, N, 2) float64, m."""
    speed: np.ndarray
    """Achieved forward speed (E, N) float64, m/s, over the last physics step."""
    theta: np.ndarray
    """Headings (E, N) float64, rad."""

    @property
    def color(self) -> np.ndarray:
        """Ground colour codes (E, N) uint8 (GRAY, WHITE, BLACK), from the observation's one-hot."""
        return colors_of(self.obs)

    @staticmethod
    def concat(states: list[SimState]) -> SimState:
        """Join the states of several simulators along the env axis."""
        if len(states) == 1:
            return states[0]
        return SimState(*(np.concatenate([getattr(s, f) for s in states]) for f in _FIELDS))

    def split(self, sizes: list[int]) -> list[SimState]:
        """The inverse of :meth:`concat` for shards of ``sizes`` envs."""
        cuts = np.cumsum(sizes)[:-1]
        parts = zip(*(np.split(getattr(self, f), cuts) for f in _FIELDS))
        return [SimState(*p) for p in parts]


class LockstepSim:
    """A :class:`SwarmSim` of ``n_envs`` x ``n_robots`` stepped one control period per call.

    Args:
        arena: the arena every env copies.
        n_envs: environments E.
        n_robots: robots per env N.
        physics_dt: integration step (s).
        control_period: seconds one :meth:`step` advances.
        protection: model the real robots' hardware protection layer (default settings).
    """

    def __init__(self, arena: Arena, *, n_envs: int, n_robots: int, physics_dt: float = 0.1,
                 control_period: float = 1.0, protection: bool = False):
        guard = HardwareProtection(shape=(n_envs, n_robots)) if protection else None
        self.sim = SwarmSim(arena, n_envs=n_envs, n_robots=n_robots, physics_dt=physics_dt,
                            control_period=control_period, seed=0, protection=guard)
        self.n_envs, self.n_robots = n_envs, n_robots

    def state(self) -> SimState:
        """Read the sensors (clears the bumper latch) and the positions."""
        sim = self.sim
        return SimState(obs=sim.observe(), pos=sim.pos.copy(), speed=sim.speed.copy(), theta=sim.theta.copy())

    def reset(self, seed: int) -> SimState:
        """Respawn every env from ``seed``; returns the initial state."""
        self.sim.reset(seed=int(seed))
        return self.state()

    def reset_envs(self, seeds) -> SimState:
        """Respawn env e from ``numpy.random.default_rng(seeds[e])`` alone (the per-env seeding of
        ``swarm_bags.rollout.rollout_script``, so both start from the same positions)."""
        sim = self.sim
        if len(seeds) != self.n_envs:
            raise ValueError(f"need one seed per env ({self.n_envs}), got {len(seeds)}")
        starts = []
        for s in seeds:
            sim.rng = np.random.default_rng(int(s))
            starts.append(sim.spawn(1))
        sim.reset()
        sim.set_state(np.concatenate([p for p, _ in starts]), np.concatenate([t for _, t in starts]))
        return self.state()

    def step(self, cmd: np.ndarray) -> SimState:
        """Hold ``cmd`` (E, N, 2) (v m/s, w rad/s) for one control period; returns the new state."""
        self.sim.step(cmd)
        return self.state()

    def handle(self, request: np.ndarray) -> np.ndarray:
        """Serve one wire request (see the module docstring); raises :class:`LockstepError` if malformed."""
        seq, op, seed, cmd = decode_request(request, n_envs=self.n_envs, n_robots=self.n_robots)
        state = self.reset(seed) if op == OP_RESET else self.step(cmd)
        return encode_reply(seq, state)

    def error_reply(self, request: np.ndarray) -> np.ndarray:
        """The reply to a rejected request (its seq if readable, else -1)."""
        seq = float(request[0]) if len(request) and np.isfinite(request[0]) else -1.0
        return np.array([seq, STATUS_ERROR, self.n_envs, self.n_robots], dtype=np.float64)


def encode_request(seq: int, op: int, *, seed: int = 0, cmd: np.ndarray | None = None) -> np.ndarray:
    """A wire request: reset from ``seed`` (``OP_RESET``) or step holding ``cmd`` (E, N, 2) (``OP_STEP``)."""
    body = np.zeros(0) if cmd is None else np.asarray(cmd, dtype=np.float64).ravel()
    return np.concatenate(([float(seq), float(op), float(seed)], body))


def decode_request(data, *, n_envs: int, n_robots: int) -> tuple[int, int, int, np.ndarray | None]:
    """Parse a wire request for an (n_envs, n_robots) simulator -> (seq, op, seed, cmd (E, N, 2) or None)."""
    a = np.asarray(data, dtype=np.float64)
    if a.ndim != 1 or len(a) < REQUEST_HEADER:
        raise LockstepError(f"request: need at least {REQUEST_HEADER} values [seq, op, seed], got {a.shape}")
    seq, op, seed = a[:REQUEST_HEADER]
    if not np.isfinite(seq):
        raise LockstepError("seq: not a finite number")
    if op == OP_RESET:
        if not (np.isfinite(seed) and seed == int(seed) and 0 <= seed < MAX_SEED):
            raise LockstepError(f"seed: must be an integer in [0, 2**31), got {seed}")
        if len(a) != REQUEST_HEADER:
            raise LockstepError(f"reset: takes no command, got {len(a) - REQUEST_HEADER} extra values")
        return int(seq), OP_RESET, int(seed), None
    if op == OP_STEP:
        want = n_envs * n_robots * 2
        if len(a) - REQUEST_HEADER != want:
            raise LockstepError(f"cmd: this simulator has {n_envs} envs x {n_robots} robots, so a step needs "
                                f"{want} command values, got {len(a) - REQUEST_HEADER}")
        return int(seq), OP_STEP, 0, a[REQUEST_HEADER:].reshape(n_envs, n_robots, 2)
    raise LockstepError(f"op: must be {OP_RESET} (reset) or {OP_STEP} (step), got {op}")


def encode_reply(seq: int, state: SimState) -> np.ndarray:
    """A wire reply holding ``state`` (float64, bit-exact for the float32 observations)."""
    e, n = state.speed.shape
    return np.concatenate(([float(seq), STATUS_OK, e, n], state.obs.ravel(), state.pos.ravel(), state.speed.ravel(),
                           state.theta.ravel()), dtype=np.float64)


def decode_reply(data) -> tuple[int, SimState]:
    """Parse a wire reply -> (seq, state); raises :class:`LockstepError` on an error reply or a bad size."""
    a = np.asarray(data, dtype=np.float64)
    if a.ndim != 1 or len(a) < REPLY_HEADER:
        raise LockstepError(f"reply: need at least {REPLY_HEADER} values, got {a.shape}")
    seq, status, e, n = (int(v) for v in a[:REPLY_HEADER])
    if status != STATUS_OK:
        raise LockstepError(f"reply {seq}: the simulator rejected the request (see its log)")
    sizes = (e * n * OBS_DIM, e * n * 2, e * n, e * n)
    if len(a) != REPLY_HEADER + sum(sizes):
        raise LockstepError(f"reply {seq}: {len(a)} values do not fit {e} envs x {n} robots")
    obs, pos, speed, theta = np.split(a[REPLY_HEADER:], np.cumsum(sizes)[:-1])
    return seq, SimState(obs=obs.reshape(e, n, OBS_DIM).astype(np.float32), pos=pos.reshape(e, n, 2),
                         speed=speed.reshape(e, n), theta=theta.reshape(e, n))
