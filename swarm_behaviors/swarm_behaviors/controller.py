"""The five behaviours of the paper (section III-C, after Kolling et al.), batched over envs and robots.

:class:`SwarmBehaviors` keeps each robot's behaviour, target and speed cap, changed by
selection control (:meth:`~SwarmBehaviors.apply`) and beacon control
(:meth:`~SwarmBehaviors.set_beacons`), and turns poses and bumpers into velocity
commands every physics step (:meth:`~SwarmBehaviors.act`). Arrays are ``(E, N, ...)``:
positions in metres, headings in radians, commands ``(v m/s, w rad/s)``.

Behaviours (``cap`` = the robot's speed cap, 0.31 m/s unless a command's ``max_speed``
lowers it; steering is ``w = clip(HEADING_GAIN * e, +-1.9)`` for heading error ``e``,
with ``v`` scaled by ``max(cos e, 0)`` so a robot facing away turns in place first):

* **stop**: ``(0, 0)``.
* **random**: ballistic motion. Straight at ``cap`` until the bumper reports a contact
  (wall or robot), then turn in place at full rate (1.9 rad/s, random direction) for a
  random time uniform in ``TURN_TIME`` seconds, then straight again. Contacts during a
  turn are ignored. Switching to random does not turn the robot.
* **come** (target): towards the target at ``cap``, slowed progressively inside
  ``SLOW_RADIUS`` (``v = cap * clip(d / SLOW_RADIUS, MIN_SPEED_FRACTION, 1)``). The
  robot is *settled* (commands ``(0, 0)``) while (a) within ``ARRIVE_RADIUS`` (0.2 m)
  of its target, or (b) blocked by a standing robot (a settled come robot or a stop
  robot) while within ``ARRIVE_RADIUS + 2 * RADIUS + CONTACT_GAP`` of the target, or
  (c) blocked by a settled come robot with the same target, at any distance. So a
  cluster grows around the target instead of pushing forever, and two moving robots
  never settle each other. Robot j *blocks* robot i when they touch and j lies ahead
  of i, on the side of i's target (a robot touched from behind keeps going). Settling is re-evaluated
  every step: a robot pushed out of its place, or whose neighbour left, resumes.
  "Touching" means centre distance below ``2 * RADIUS + CONTACT_GAP``. A moving come
  robot that bumps into a robot veers right as deploy does (our addition: without it
  two robots meeting head-on, or three in a row, push each other forever). A come robot
  that has not got ``PROGRESS`` (2 cm) closer to its target for ``STALL_TIME`` (3 s),
  e.g. one in the pocket between two standing robots, *detours*: it heads for the free
  direction nearest its target's bearing, turning clockwise (the other robots within
  ``DETOUR_RANGE`` block the headings towards their bodies), so it follows the boundary
  of the robots in its way until it gets closer to the target than ever before; a
  detour without progress for ``DETOUR_TIME`` (20 s) switches to the other side. A
  detouring robot boxed in (no free heading at all) stands still, settled, until a way opens.
* **leave** (target): straight away from the target at ``cap``; on a bumper contact it
  switches to random (and starts a random turn).
* **deploy**: towards the centroid of its own Voronoi cell (sites = the robots of its
  env, cells clipped to the arena bounds) at ``cap``, slowing as for come and holding
  still within ``DEPLOY_TOLERANCE`` of the centroid. On a bumper contact while touching
  a robot it veers right: for ``VEER_TIME`` s its desired heading is turned
  ``VEER_ANGLE`` clockwise (and it does not hold still).

Beacons: a robot *enters* a beacon when it is inside the circle at an ``act`` and was
not at the previous one; it then switches to the beacon's behaviour, target and cap
(if it enters several at once, the last in the set wins). A beacon that is new in a
set (by id, centre and radius) counts every robot as outside, so robots already
inside it switch at the next ``act``; a beacon kept unchanged across sets keeps its
memory. Selection commands act at once and override beacons until the robot next
enters one.

Randomness (turn times and directions) is counter-based: each env has its own key
derived from the seed and each robot its own draw counter, so an env's trajectory
depends only on its own seed, not on the other envs of the batch.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm_robot.arena import Arena
from swarm_robot.robot_model import RADIUS, V_MAX, W_MAX

from .commands import BEHAVIORS, TARGETED, Beacon, Command, CommandError, parse_beacon_list
from .voronoi import voronoi_centroids

STOP, RANDOM, COME, LEAVE, DEPLOY = (BEHAVIORS.index(b) for b in ("stop", "random", "come", "leave", "deploy"))
"""Behaviour codes (index into :data:`~swarm_behaviors.commands.BEHAVIORS`)."""

HEADING_GAIN = 3.0
"""Angular velocity per radian of heading error (1/s), saturated at W_MAX."""
ARRIVE_RADIUS = 0.2
"""Come stops within this distance (m) of its target (paper: 20 cm)."""
SLOW_RADIUS = 0.5
"""Come and deploy slow down linearly inside this distance (m) of their goal."""
MIN_SPEED_FRACTION = 0.25
"""Slowest approach speed, as a fraction of the cap."""
CONTACT_GAP = 0.02
"""Robots whose bodies are closer than this (m) count as touching."""
TURN_TIME = (0.8, 1.7)
"""Range (s) of the uniform random turning time of random (at 1.9 rad/s: about 90 to 185 deg)."""
DEPLOY_TOLERANCE = 0.1
"""Deploy holds still within this distance (m) of its cell centroid."""
VEER_ANGLE = 0.6
"""Clockwise offset (rad) of deploy's desired heading after touching a robot."""
VEER_TIME = 1.0
"""How long (s) deploy and come veer after a contact with a robot."""
PROGRESS = 0.02
"""Come counts as progressing when it gets this much (m) closer to its target than at its last mark."""
STALL_TIME = 3.0
"""Seconds without progress after which an unsettled come robot starts a detour."""
DETOUR_TIME = 20.0
"""Seconds a detour may go without progress before it switches to the other side."""
DETOUR_RANGE = 2 * RADIUS + CONTACT_GAP + 0.15
"""Robots whose centres are within this distance (m) shape a detouring robot's heading."""

_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix(z: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser on uint64 arrays (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def env_keys(seed: int | Sequence[int] | None, n_envs: int) -> np.ndarray:
    """Per-env random keys (E,) uint64: an int seeds the batch, a sequence seeds each env."""
    if seed is None:
        return np.random.SeedSequence().generate_state(n_envs, np.uint64)
    if isinstance(seed, (int, np.integer)):
        return np.random.SeedSequence(int(seed)).generate_state(n_envs, np.uint64)
    seeds = [int(s) for s in seed]
    if len(seeds) != n_envs:
        raise ValueError(f"need one seed per env ({n_envs}), got {len(seeds)}")
    return np.array([np.random.SeedSequence(s).generate_state(1, np.uint64)[0] for s in seeds], dtype=np.uint64)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


class SwarmBehaviors:
    """Selection and beacon control of ``n_envs`` swarms of ``n_robots`` robots.

    Args:
        n_envs: environments E (all share the beacon set).
        n_robots: robots per environment N.
        arena: the arena; its bounds bound targets and beacons, its ``beacons`` are the
            initial beacon set (restored by :meth:`reset`).
        seed: int (whole batch), sequence of E ints (one per env) or None (fresh entropy).

    Public state (read-only; ``(E, N)`` unless noted): ``behavior`` int8 codes,
    ``target`` (E, N, 2) m (NaN if none), ``max_speed`` m/s, ``settled`` bool (come
    robots at their target), ``turning`` s of random turn left.
    """

    def __init__(self, *, n_envs: int, n_robots: int, arena: Arena,
                 seed: int | Sequence[int] | None = None):
        if n_envs < 1 or n_robots < 1:
            raise ValueError(f"n_envs and n_robots must be >= 1, got {n_envs}, {n_robots}")
        self.n_envs, self.n_robots = int(n_envs), int(n_robots)
        self.arena = arena
        self.bounds = tuple(float(b) for b in arena.bounds)
        self._reach_lo = np.array(self.bounds[:2]) + RADIUS
        self._reach_hi = np.array(self.bounds[2:]) - RADIUS
        self._initial_beacons = tuple(parse_beacon_list(list(arena.beacons), bounds=self.bounds))
        e, n = self.n_envs, self.n_robots
        self.behavior = np.zeros((e, n), dtype=np.int8)
        self.target = np.full((e, n, 2), np.nan)
        self.max_speed = np.full((e, n), V_MAX)
        self.settled = np.zeros((e, n), dtype=bool)
        self.turning = np.zeros((e, n))
        self._turn_rate = np.zeros((e, n))
        self._veer = np.zeros((e, n))
        self._mark = np.full((e, n), np.inf)
        self._stall = np.zeros((e, n))
        self._detour = np.zeros((e, n), dtype=np.int8)
        self._keys = np.zeros(e, dtype=np.uint64)
        self._draws = np.zeros((e, n), dtype=np.uint64)
        self._robot_salt = _mix(np.arange(n, dtype=np.uint64) * _GOLDEN + _GOLDEN)[None, :]
        self._beacons: tuple[Beacon, ...] = ()
        self._inside = np.zeros((e, n, 0), dtype=bool)
        self._seed = seed
        self.reset(seed)

    # ------------------------------------------------------------- control

    def reset(self, seed: int | Sequence[int] | None = None, env_mask: np.ndarray | None = None) -> None:
        """Every robot (of the envs in ``env_mask`` (E,) bool, or all) back to stop.

        A full reset also restores the arena's beacons; ``seed`` re-seeds the random
        draws (of the masked envs, when a mask is given). Without a seed, a full reset
        reuses the constructor's seed, so repeated episodes replay identically.
        """
        m = np.ones(self.n_envs, dtype=bool) if env_mask is None else np.asarray(env_mask, dtype=bool)
        if m.shape != (self.n_envs,):
            raise ValueError(f"env_mask must be shaped ({self.n_envs},), got {m.shape}")
        if seed is not None or env_mask is None:
            keys = env_keys(self._seed if seed is None else seed, self.n_envs)
            if seed is not None and env_mask is None:
                self._seed = seed
            self._keys[m] = keys[m]
            self._draws[m] = 0
        self.behavior[m] = STOP
        self.target[m] = np.nan
        self.max_speed[m] = V_MAX
        self.settled[m] = False
        self.turning[m] = 0.0
        self._turn_rate[m] = 0.0
        self._veer[m] = 0.0
        self._mark[m] = np.inf
        self._stall[m] = 0.0
        self._detour[m] = 0
        if env_mask is None:
            self._beacons = ()
            self._inside = np.zeros((self.n_envs, self.n_robots, 0), dtype=bool)
            self.set_beacons(self._initial_beacons)
        else:
            self._inside[m] = False

    def apply(self, command: Command, env_mask: np.ndarray | None = None) -> None:
        """Selection control: give ``command``'s robots (in the envs of ``env_mask``) its behaviour.

        Raises :class:`CommandError` if a robot id is out of range, the target is
        missing or lies outside the arena, or the speed cap is invalid; nothing changes then.
        """
        robots = command.robot_mask(self.n_robots)
        self._check_goal(command.behavior, command.target, command.max_speed, "")
        envs = np.ones(self.n_envs, dtype=bool) if env_mask is None else np.asarray(env_mask, dtype=bool)
        if envs.shape != (self.n_envs,):
            raise ValueError(f"env_mask must be shaped ({self.n_envs},), got {envs.shape}")
        self._assign(envs[:, None] & robots[None, :], command.behavior, command.target, command.max_speed)

    def set_beacons(self, beacons: Sequence[Beacon]) -> None:
        """Beacon control: replace the beacon set (an empty sequence clears it)."""
        beacons = tuple(beacons)
        for i, b in enumerate(beacons):
            self._check_goal(b.behavior, b.target, b.max_speed, f"beacons[{i}].")
            self._check_point(b.center, f"beacons[{i}].center")
        old = {(b.id, b.center, b.radius): k for k, b in enumerate(self._beacons)}
        inside = np.zeros((self.n_envs, self.n_robots, len(beacons)), dtype=bool)
        for k, b in enumerate(beacons):
            j = old.get((b.id, b.center, b.radius))
            if j is not None:
                inside[:, :, k] = self._inside[:, :, j]
        self._beacons, self._inside = beacons, inside
        self._beacon_center = np.array([b.center for b in beacons], dtype=float).reshape(-1, 2)
        self._beacon_r2 = np.array([b.radius ** 2 for b in beacons], dtype=float)

    @property
    def beacons(self) -> tuple[Beacon, ...]:
        """The current beacon set."""
        return self._beacons

    def behavior_names(self) -> np.ndarray:
        """(E, N) array of behaviour names."""
        return np.array(BEHAVIORS, dtype=object)[self.behavior]

    def _check_goal(self, behavior: str, target, max_speed, prefix: str) -> None:
        if behavior not in BEHAVIORS:
            raise CommandError(f"{prefix}behavior", f"unknown behaviour {behavior!r}")
        if max_speed is not None and not 0.0 < max_speed <= V_MAX:
            raise CommandError(f"{prefix}max_speed", f"must be in (0, {V_MAX}] m/s, got {max_speed!r}")
        if target is None:
            if behavior in TARGETED:
                raise CommandError(f"{prefix}target", f"missing: {behavior} needs a target")
            return
        self._check_point(target, f"{prefix}target")

    def _check_point(self, point, field: str) -> None:
        x, y = point
        xmin, ymin, xmax, ymax = self.bounds
        if not (np.isfinite(x) and np.isfinite(y) and xmin <= x <= xmax and ymin <= y <= ymax):
            raise CommandError(field, f"[{x:g}, {y:g}] lies outside the arena {list(self.bounds)}")

    def _assign(self, mask: np.ndarray, behavior: str, target, max_speed) -> None:
        if not mask.any():
            return
        self.behavior[mask] = BEHAVIORS.index(behavior)
        self.target[mask] = np.nan if target is None else np.asarray(target, dtype=float)
        self.max_speed[mask] = V_MAX if max_speed is None else float(max_speed)
        self.settled[mask] = False
        self.turning[mask] = 0.0
        self._turn_rate[mask] = 0.0
        self._veer[mask] = 0.0
        self._mark[mask] = np.inf
        self._stall[mask] = 0.0
        self._detour[mask] = 0

    # ------------------------------------------------------------- acting

    def act(self, *, pos: np.ndarray, theta: np.ndarray, bumper: np.ndarray, dt: float) -> np.ndarray:
        """Velocity commands (E, N, 2) = (v m/s, w rad/s) for the next ``dt`` seconds.

        pos: (E, N, 2) m; theta: (E, N) rad; bumper: (E, N) bool, contact since the
        previous call (the last physics step). Call once per physics step.
        """
        e, n = self.n_envs, self.n_robots
        pos = np.asarray(pos, dtype=float)
        theta = np.asarray(theta, dtype=float)
        bumper = np.asarray(bumper, dtype=bool)
        if pos.shape != (e, n, 2) or theta.shape != (e, n) or bumper.shape != (e, n):
            raise ValueError(f"need pos ({e}, {n}, 2), theta and bumper ({e}, {n}); "
                             f"got {pos.shape}, {theta.shape}, {bumper.shape}")
        dt = float(dt)
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")

        self._trigger_beacons(pos)
        b = self.behavior
        leave_hit = (b == LEAVE) & bumper
        if leave_hit.any():
            self.behavior[leave_hit] = RANDOM
        v = np.zeros((e, n))
        w = np.zeros((e, n))
        codes = set(np.unique(b).tolist())

        touching = self._touching(pos) if codes & {COME, DEPLOY} else None
        if RANDOM in codes:
            self._random(b == RANDOM, bumper, dt, v, w)
        if COME in codes:
            self._come(b == COME, pos, theta, bumper, touching, dt, v, w)
        else:
            self.settled[...] = False
        if LEAVE in codes:
            sel = b == LEAVE
            away = pos - self.target
            heading = np.where(np.hypot(away[..., 0], away[..., 1]) > 1e-9,
                               np.arctan2(away[..., 1], away[..., 0]), theta)
            self._drive(sel, theta, heading, self.max_speed, v, w)
        if DEPLOY in codes:
            self._deploy(b == DEPLOY, pos, theta, bumper, touching, dt, v, w)
        return np.stack((v, w), axis=-1)

    def _trigger_beacons(self, pos: np.ndarray) -> None:
        if not self._beacons:
            return
        d = pos[:, :, None, :] - self._beacon_center[None, None]
        inside = (d[..., 0] ** 2 + d[..., 1] ** 2) <= self._beacon_r2
        entered = inside & ~self._inside
        self._inside = inside
        if entered.any():
            for k in np.flatnonzero(entered.any(axis=(0, 1))):
                bc = self._beacons[k]
                self._assign(entered[:, :, k], bc.behavior, bc.target, bc.max_speed)

    def _touching(self, pos: np.ndarray) -> np.ndarray:
        """(E, N, N) bool: robot i's body within CONTACT_GAP of robot j's (False on the diagonal)."""
        d = pos[:, :, None, :] - pos[:, None, :, :]
        d2 = d[..., 0] ** 2 + d[..., 1] ** 2
        out = d2 < (2 * RADIUS + CONTACT_GAP) ** 2
        out[:, np.arange(self.n_robots), np.arange(self.n_robots)] = False
        return out

    def _drive(self, sel, theta, heading, speed, v, w) -> None:
        """Steer the selected robots towards ``heading`` (E, N) at up to ``speed`` (E, N) m/s."""
        err = _wrap(heading - theta)
        v[sel] = (speed * np.maximum(np.cos(err), 0.0))[sel]
        w[sel] = np.clip(HEADING_GAIN * err, -W_MAX, W_MAX)[sel]

    def _approach(self, goal: np.ndarray, pos: np.ndarray):
        """Distance (E, N) and bearing (E, N) to ``goal`` (E, N, 2), and the slowed speed."""
        d = goal - pos
        dist = np.hypot(d[..., 0], d[..., 1])
        bearing = np.arctan2(d[..., 1], d[..., 0])
        speed = self.max_speed * np.clip(dist / SLOW_RADIUS, MIN_SPEED_FRACTION, 1.0)
        return dist, bearing, speed

    def _random(self, sel, bumper, dt, v, w) -> None:
        start = sel & bumper & (self.turning <= 0.0)
        if start.any():
            h = self._draw(start)
            u = (h >> np.uint64(11)).astype(np.float64) * (1.0 / 2.0 ** 53)
            self.turning[start] = TURN_TIME[0] + (TURN_TIME[1] - TURN_TIME[0]) * u
            self._turn_rate[start] = np.where((h & np.uint64(1)) == 1, W_MAX, -W_MAX)
        turn = sel & (self.turning > 0.0)
        straight = sel & ~turn
        v[straight] = self.max_speed[straight]
        w[straight] = 0.0
        v[turn] = 0.0
        w[turn] = self._turn_rate[turn]
        self.turning[turn] -= dt

    def _come(self, sel, pos, theta, bumper, touching, dt, v, w) -> None:
        tgt = np.clip(self.target, self._reach_lo, self._reach_hi)
        dist, bearing, speed = self._approach(tgt, pos)
        settled = sel & (dist < ARRIVE_RADIUS)
        if touching.any():
            # robot j blocks robot i if they touch and j lies ahead of i, on the side of i's target
            ahead = ((pos[:, None, :, :] - pos[:, :, None, :]) * (tgt - pos)[:, :, None, :]).sum(-1) > 0.0
            blocking = touching & ahead & sel[:, :, None]
            near = dist < ARRIVE_RADIUS + 2 * RADIUS + CONTACT_GAP
            same = (np.abs(tgt[:, :, None, :] - tgt[:, None, :, :]) < 1e-6).all(-1)
            by_settled = blocking & (same | near[:, :, None])
            settled |= sel & near & (blocking & (self.behavior == STOP)[:, None, :]).any(-1)
            for _ in range(self.n_robots):
                grown = settled | (by_settled & settled[:, None, :]).any(-1)
                if (grown == settled).all():
                    break
                settled = grown
        self.settled = settled
        moving = sel & ~settled
        detour = self._update_detour(moving, settled, dist, dt)
        heading = self._veer_heading(moving & ~detour, bumper, touching, bearing, dt)
        if detour.any():
            way, boxed = self._detour_heading(detour, pos, bearing)
            heading = np.where(detour, way, heading)
            settled = settled | boxed
            self.settled = settled
            moving &= ~boxed
        heading, free = self._slide(heading, pos, touching)
        self._drive(moving, theta, heading, speed * free, v, w)
        v[settled] = 0.0
        w[settled] = 0.0

    def _update_detour(self, moving, settled, dist, dt) -> np.ndarray:
        """(E, N) bool: the moving come robots that detour this step (stall bookkeeping first).

        A robot progresses when it gets PROGRESS closer than its mark (the mark then
        moves there); one that has not progressed for STALL_TIME s starts a detour
        (clockwise first), one whose detour has not progressed for DETOUR_TIME s
        switches side; progress or settling ends the detour.
        """
        progressed = moving & (dist < self._mark - PROGRESS)
        self._mark[progressed] = dist[progressed]
        self._stall[progressed] = 0.0
        self._detour[progressed | settled] = 0
        self._stall[settled] = 0.0
        waiting = moving & ~progressed
        self._stall[waiting] += dt
        start = waiting & (self._detour == 0) & (self._stall >= STALL_TIME)
        switch = waiting & (self._detour != 0) & (self._stall >= DETOUR_TIME)
        self._detour[start] = -1
        self._detour[switch] = -self._detour[switch]
        self._stall[start | switch] = 0.0
        return moving & (self._detour != 0)

    def _detour_heading(self, detour, pos, bearing) -> tuple[np.ndarray, np.ndarray]:
        """Heading (E, N) of detouring robots, the free direction nearest ``bearing`` on their detour side,
        and (E, N) bool: no free direction (boxed in).

        Every other robot within DETOUR_RANGE blocks the headings within
        ``arcsin(2 RADIUS / d)`` of its direction (d the centre distance: the tangents to
        its body grown by this robot's); the robot turns from the bearing to its target
        clockwise (side -1) or counter-clockwise (+1) until a heading is free, so it
        follows the boundary of the robots in its way, keeping them on its left (right),
        and leaves it where the way to the target opens. Also returns (E, N) bool: the
        detouring robots boxed in (every heading blocked), which stand still until a way opens.
        """
        envs, robots = np.nonzero(detour)
        p = pos[envs, robots]
        rel = pos[envs] - p[:, None, :]
        d = np.hypot(rel[..., 0], rel[..., 1])
        near = (d < DETOUR_RANGE) & (np.arange(self.n_robots)[None, :] != robots[:, None])
        toward = np.arctan2(rel[..., 1], rel[..., 0])
        half = np.where(near, np.arcsin(np.clip(2 * RADIUS / np.maximum(d, 1e-9), 0.0, 1.0)), 0.0)
        side = self._detour[envs, robots].astype(float)[:, None]
        start = bearing[envs, robots][:, None]
        # candidates (robots, 1 + N): the bearing and each near robot's edge on the detour side
        cand = np.concatenate((start, toward + side * half), axis=1)
        turn = np.mod(side * (cand - start), 2.0 * np.pi)
        turn[:, 0] = 0.0
        gap = np.abs(_wrap(cand[:, :, None] - toward[:, None, :]))
        overlap = np.where(near[:, None, :], np.maximum(half[:, None, :] - gap, 0.0), 0.0).max(-1)
        overlap[:, 1:][~near] = np.inf
        free = overlap <= 1e-9
        pick = np.argmin(np.where(free, turn, np.inf), axis=1)
        out = np.array(bearing)
        out[envs, robots] = np.take_along_axis(cand, pick[:, None], axis=1)[:, 0]
        boxed = np.zeros_like(detour)
        boxed[envs, robots] = ~free.any(1)
        return out, boxed

    def _deploy(self, sel, pos, theta, bumper, touching, dt, v, w) -> None:
        envs = np.flatnonzero(sel.any(1))
        goal = np.array(pos)
        goal[envs] = voronoi_centroids(pos[envs], self.bounds)
        dist, bearing, speed = self._approach(goal, pos)
        heading, free = self._slide(self._veer_heading(sel, bumper, touching, bearing, dt), pos, touching)
        hold = sel & (dist < DEPLOY_TOLERANCE) & (self._veer <= 0.0)
        self._drive(sel & ~hold, theta, heading, speed * free, v, w)
        v[hold] = 0.0
        w[hold] = 0.0

    def _veer_heading(self, sel, bumper, touching, bearing, dt) -> np.ndarray:
        """Desired heading (E, N): ``bearing``, turned VEER_ANGLE clockwise for VEER_TIME s after a robot contact."""
        start = sel & bumper & touching.any(-1)
        self._veer[start] = VEER_TIME
        veering = sel & (self._veer > 0.0)
        self._veer[veering] -= dt
        return np.where(veering, bearing - VEER_ANGLE, bearing)

    def _slide(self, heading, pos, touching):
        """Heading (E, N) and speed factor (E, N) in [0, 1] of ``heading`` with the part pushing into touching robots
        removed.

        The desired unit direction loses its component along each contact normal that
        points into the other robot (twice, for robots touching several others); a
        robot wedged so that no part of the desired direction is free moves straight
        away from its contacts at half speed.
        """
        if not touching.any():
            return heading, 1.0
        d = np.stack((np.cos(heading), np.sin(heading)), axis=-1)
        rel = pos[:, :, None, :] - pos[:, None, :, :]
        normal = rel / np.maximum(np.hypot(rel[..., 0], rel[..., 1]), 1e-9)[..., None]
        normal *= touching[..., None]
        for _ in range(2):
            into = np.minimum((d[:, :, None, :] * normal).sum(-1), 0.0)
            d = d - (into[..., None] * normal).sum(2)
        size = np.hypot(d[..., 0], d[..., 1])
        still_into = ((d[:, :, None, :] * normal).sum(-1) < -1e-3 * np.maximum(size, 1e-9)[..., None]).any(-1)
        away = normal.sum(2)
        pinned = ((size < 0.05) | still_into) & touching.any(-1)
        d = np.where(pinned[..., None], away, d)
        size = np.where(pinned, 0.5, np.minimum(size, 1.0))
        return np.arctan2(d[..., 1], d[..., 0]), size

    def _draw(self, mask: np.ndarray) -> np.ndarray:
        """One 64-bit random word per selected robot (count,), advancing their counters."""
        counter = self._draws[mask]
        self._draws[mask] += np.uint64(1)
        salt = np.broadcast_to(self._robot_salt, mask.shape)[mask]
        keys = np.broadcast_to(self._keys[:, None], mask.shape)[mask]
        return _mix(keys ^ _mix(salt + counter * _GOLDEN))
