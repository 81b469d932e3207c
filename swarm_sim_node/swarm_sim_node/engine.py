"""The batched swarm simulator: differential drive, collisions, sensors.

Every public array is batched over environments first: positions ``(envs, robots, 2)``
in metres, headings ``(envs, robots)`` in radians, commands ``(envs, robots, 2)`` as
(v m/s, w rad/s). Internally the state is stored robots-first with environments as
the contiguous last axis (``x`` is (N, E), pairwise arrays (N, N, E)), which keeps
every numpy operation a contiguous SIMD loop; the public attributes are views. One
:class:`SwarmSim` holds ``n_envs`` independent copies of one arena with ``n_robots``
robots each; all copies share the simulated clock.

Physics: each ``physics_step`` integrates the held command for ``physics_dt`` seconds
(semi-implicit Euler: turn, then drive along the new heading), then projects bodies out
of the outer walls, interior wall segments and each other. Robots still overlapping, or
having crossed a wall, after the projection iterations keep their previous (valid)
positions for that step (and so does any robot that would then overlap them; after a
few rounds, the whole env), so bodies never overlap and never cross a wall. A robot
whose proposed move penetrated anything gets its bumper latched until the next reading.
Results do not depend on the batch size: env 0 of a 300-env batch is bit-identical to
a 1-env run from the same state.

With ``protection`` (a :class:`~swarm_robot.protection.HardwareProtection` of shape
(E, N)), the real robots' protection layer stands between the held command and the
wheels: before every physics step it looks at a scan of robots and walls
(:func:`~swarm_sim_node.scan.cast_protection_scan`) and at the previous step's contact,
and may replace the command by a turn in place (:attr:`SwarmSim.applied`). The
controller node runs the same layer at its 10 Hz control rate; the default physics
step of 0.1 s gives the simulator the same rate.
"""
from __future__ import annotations

import numpy as np

from swarm_robot.arena import Arena, spawn_ok
from swarm_robot.batch import env_mask_array
from swarm_robot.protection import HardwareProtection
from swarm_robot.robot_model import BLACK, GRAY, RADIUS, V_MAX, WHITE, clamp_action
from swarm_robot.sensors import GroundSensor, SectorLidar, pairwise_offsets
from swarm_sim_node.scan import arena_segments, cast_protection_scan

PROJECTION_ITERATIONS = 4
REVERT_ROUNDS = 3
"""Rounds of sending invalid robots back before a whole env keeps its previous positions."""
OVERLAP_TOLERANCE = 1e-9
"""Penetration (m) below which bodies count as touching, not overlapping."""
TWO_PI = 2.0 * np.pi
WRAP_EVERY = 16
"""Physics steps between re-wrappings of the internal headings (|w dt| <= 0.19 rad a step)."""


class SwarmSim:
    """A batch of ``n_envs`` arenas with ``n_robots`` TurtleBot 4-like robots each.

    Args:
        arena: the validated arena (walls, patches, spawn zones).
        n_envs: number of independent environments E.
        n_robots: robots per environment N.
        physics_dt: integration step (s).
        control_period: seconds one :meth:`step` advances (holding the command).
        seed: seed of the spawn placement; same seed, same trajectory.
        v_max: cap on the linear velocity (m/s), at most the robot's 0.31.
        protection: the hardware protection layer, shaped (n_envs, n_robots); None = none.
    """

    def __init__(self, arena: Arena, *, n_envs: int = 1, n_robots: int = 3, physics_dt: float = 0.1,
                 control_period: float = 1.0, seed: int | None = None, v_max: float = V_MAX,
                 protection: HardwareProtection | None = None):
        if n_envs < 1 or n_robots < 1:
            raise ValueError(f"n_envs and n_robots must be >= 1, got {n_envs}, {n_robots}")
        if not physics_dt > 0 or not control_period >= physics_dt:
            raise ValueError(f"need 0 < physics_dt <= control_period, got {physics_dt}, {control_period}")
        if not v_max > 0:
            raise ValueError(f"v_max must be positive, got {v_max}")
        if min(v_max, V_MAX) * physics_dt >= 2 * RADIUS:
            raise ValueError(f"physics_dt {physics_dt} s is too long: a robot would move a body diameter "
                             f"({2 * RADIUS} m) in one step and could tunnel through walls and robots")
        if protection is not None and protection.shape != (n_envs, n_robots):
            raise ValueError(f"protection must be shaped ({n_envs}, {n_robots}), got {protection.shape}")
        arena.check_capacity(n_robots)
        self.arena = arena
        self.protection = protection
        self._segments = arena_segments(arena)
        self._spawn_points = arena.spawn_points()
        self.n_envs, self.n_robots = n_envs, n_robots
        self.physics_dt = float(physics_dt)
        self.control_period = float(control_period)
        self.substeps = max(1, int(round(control_period / physics_dt)))
        self.v_max = float(min(v_max, V_MAX))
        e, n = n_envs, n_robots
        self._xy = np.zeros((2, n, e))
        self._theta = np.zeros((n, e))
        self._cos = self._sin = self._cos32 = self._sin32 = np.zeros((n, e))
        self._cmd = np.zeros((2, n, e))
        self._speed = np.zeros((n, e))
        self._bumper = np.zeros((n, e), dtype=bool)
        self._contact = np.zeros((n, e), dtype=bool)
        self._applied = self._cmd
        self._pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._steps = 0
        self.time = 0.0
        """Simulated time (s) since the last full reset."""
        self._diag_inf = np.where(np.eye(n, dtype=bool), np.inf, 0.0)[:, :, None]
        self._lo = np.array(arena.bounds[:2]) + RADIUS
        self._hi = np.array(arena.bounds[2:]) - RADIUS
        self._walls_a = np.array([w.start for w in arena.walls], dtype=float).reshape(-1, 2)
        self._walls_ab = np.array([w.end for w in arena.walls], dtype=float).reshape(-1, 2) - self._walls_a
        self._walls_len2 = (self._walls_ab ** 2).sum(-1)
        self._ground = GroundSensor(arena)
        self._sector_lidar = SectorLidar()
        self._color_ids = np.array([GRAY, WHITE, BLACK], dtype=np.uint8).reshape(-1, 1, 1)
        self.rng = np.random.default_rng(seed)
        self.reset(seed)

    # ------------------------------------------------------------------ state

    @property
    def pos(self) -> np.ndarray:
        """Robot positions (E,N,2), metres (a view of the internal state)."""
        return self._xy.transpose(2, 1, 0)

    @property
    def theta(self) -> np.ndarray:
        """Headings (E,N), radians in [-pi, pi)."""
        return (self._theta - TWO_PI * np.floor((self._theta + np.pi) / TWO_PI)).T

    @property
    def cmd(self) -> np.ndarray:
        """Held commands (E,N,2) = (v m/s, w rad/s), already clamped."""
        return self._cmd.transpose(2, 1, 0)

    @property
    def applied(self) -> np.ndarray:
        """Commands (E,N,2) the last physics step integrated: the held ones, or the protection layer's."""
        return self._applied.transpose(2, 1, 0)

    @property
    def speed(self) -> np.ndarray:
        """Achieved forward speed (E,N) over the last physics step, m/s in [0, v_max]."""
        return self._speed.T

    @property
    def bumper(self) -> np.ndarray:
        """Contact (E,N) latched since the last :meth:`read_bumper`."""
        return self._bumper.T

    def reset(self, seed: int | None = None, env_mask: np.ndarray | None = None) -> None:
        """Respawn robots (all envs, or those where ``env_mask`` (E,) is true), commands zeroed.

        A full reset with a seed leaves no trace of earlier episodes (time and the heading
        re-wrap count restart), so what follows depends on the seed alone.
        """
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        envs = np.arange(self.n_envs) if env_mask is None else np.flatnonzero(env_mask_array(env_mask, self.n_envs))
        pos, theta = self.spawn(len(envs))
        self._xy[:, :, envs] = pos.transpose(2, 1, 0)
        self._set_theta(envs, theta.T)
        self._cmd[:, :, envs] = 0.0
        self._speed[:, envs] = 0.0
        self._bumper[:, envs] = False
        self._contact[:, envs] = False
        if self.protection is not None:
            mask = np.zeros(self.n_envs, dtype=bool)
            mask[envs] = True
            self.protection.reset(np.broadcast_to(mask[:, None], self.protection.shape))
        self._pairs = None
        if env_mask is None:
            self.time = 0.0
            self._steps = 0

    def _set_theta(self, envs, theta: np.ndarray) -> None:
        self._theta[:, envs] = theta
        self._cos32 = np.cos(self._theta.astype(np.float32))
        self._sin32 = np.sin(self._theta.astype(np.float32))
        self._cos, self._sin = self._cos32.astype(np.float64), self._sin32.astype(np.float64)

    def spawn(self, n_envs: int, tries: int = 64) -> tuple[np.ndarray, np.ndarray]:
        """Random non-overlapping positions (n_envs, N, 2) in the spawn zones and headings (n_envs, N).

        Robots are placed one at a time with rejection sampling, vectorised over envs;
        an env that finds no free spot falls back to a shuffled lattice of the zones.
        """
        n, rng, zones = self.n_robots, self.rng, self.arena.spawn_zones
        areas = np.array([np.prod(np.subtract(z.extent()[2:], z.extent()[:2])) for z in zones])
        pos = np.full((n_envs, n, 2), np.nan)
        failed = np.zeros(n_envs, dtype=bool)
        for i in range(n):
            zone_idx = rng.choice(len(zones), size=(n_envs, tries), p=areas / areas.sum())
            cand = np.empty((n_envs, tries, 2))
            ok = np.zeros((n_envs, tries), dtype=bool)
            for k, z in enumerate(zones):
                lo, hi = np.array(z.extent()[:2]), np.array(z.extent()[2:])
                pts = rng.uniform(lo, hi, size=(n_envs, tries, 2))
                sel = zone_idx == k
                cand[sel] = pts[sel]
                ok |= sel & spawn_ok(pts, z, self.arena)
            if i:
                d = cand[:, :, None, :] - pos[:, None, :i, :]
                ok &= (np.hypot(d[..., 0], d[..., 1]) > 2 * RADIUS + 1e-6).all(-1)
            first = ok.argmax(1)
            failed |= ~ok.any(1)
            pos[:, i] = cand[np.arange(n_envs), first]
        if failed.any():
            lattice = self._spawn_points
            for e in np.flatnonzero(failed):
                pos[e] = lattice[rng.permutation(len(lattice))[:n]]
        theta = rng.uniform(-np.pi, np.pi, size=(n_envs, n))
        return pos, theta

    def set_state(self, pos: np.ndarray, theta: np.ndarray, *, speed: np.ndarray | None = None,
                  bumper: np.ndarray | None = None) -> None:
        """Place robots by hand: ``pos`` (E,N,2) m, ``theta`` (E,N) rad. For tests and replays.

        No overlap check: the next physics step resolves overlaps it can (a robot it cannot
        free keeps the given position). The achieved speed becomes ``speed`` (E,N) m/s
        (default 0); the bumper latch becomes ``bumper`` (E,N) (default: kept), so that
        :meth:`observe` rebuilds a recorded observation.
        """
        pos, theta = np.asarray(pos, dtype=float), np.asarray(theta, dtype=float)
        e, n = self.n_envs, self.n_robots
        if pos.shape != (e, n, 2) or theta.shape != (e, n):
            raise ValueError(f"set_state needs pos ({e}, {n}, 2) and theta ({e}, {n}), got {pos.shape}, {theta.shape}")
        if not (np.isfinite(pos).all() and np.isfinite(theta).all()):
            raise ValueError("set_state: positions and headings must be finite")
        self._xy[...] = pos.transpose(2, 1, 0)
        self._set_theta(slice(None), theta.T)
        self._speed = np.zeros((n, e)) if speed is None else np.array(np.broadcast_to(speed, (e, n)), dtype=float).T
        if bumper is not None:
            self._bumper[...] = np.broadcast_to(bumper, (e, n)).T
        self._pairs = None

    def set_command(self, cmd: np.ndarray) -> None:
        """Hold commands (E,N,2) = (v, w); clamped to the limits, non-finite ones become a stop."""
        self._cmd[...] = clamp_action(cmd, self.v_max).transpose(2, 1, 0)

    # ---------------------------------------------------------------- physics

    def step(self, cmd: np.ndarray | None = None) -> None:
        """Advance one control period, holding ``cmd`` (E,N,2) if given, else the held command."""
        if cmd is not None:
            self.set_command(cmd)
        for _ in range(self.substeps):
            self.physics_step()

    def physics_step(self) -> None:
        """Integrate the held command for ``physics_dt`` and resolve collisions."""
        dt = self.physics_dt
        cmd = self._cmd if self.protection is None else self._protect()
        self._applied = cmd
        theta = self._theta + dt * cmd[1]
        self._steps += 1
        if self._steps % WRAP_EVERY == 0:
            theta -= TWO_PI * np.floor((theta + np.pi) * (1.0 / TWO_PI))
        self._theta = theta
        theta32 = theta.astype(np.float32)
        self._cos32 = c32 = np.cos(theta32)
        self._sin32 = s32 = np.sin(theta32)
        self._cos = c = c32.astype(np.float64)
        self._sin = s = s32.astype(np.float64)
        step = dt * cmd[0]
        old = self._xy
        x, y, contact = self._resolve(old[0] + step * c, old[1] + step * s, old)
        self._speed = np.minimum(np.maximum(((x - old[0]) * c + (y - old[1]) * s) * (1.0 / dt), 0.0), self.v_max)
        old[0], old[1] = x, y
        self._bumper |= contact
        self._contact = contact
        self.time += dt

    def _protect(self) -> np.ndarray:
        """The command (2,N,E) the protection layer lets through for the current state."""
        guard = self.protection
        assert guard is not None, "_protect runs only with a protection layer"
        ranges, angle_min, inc = cast_protection_scan(self.pos, self.theta, self._segments,
                                                      half_angle=guard.front_half_angle, range_max=guard.reach)
        blocked, turn = guard.detect(ranges, angle_min, inc)
        return guard.filter(self.cmd, bumper=self._contact.T, blocked=blocked, turn=turn).transpose(2, 1, 0)

    def _pairwise(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """dx, dy (N,N,E) = position of i minus position of j, and squared distance (inf on the diagonal)."""
        return pairwise_offsets(x, y, self._diag_inf)

    def _resolve(self, x: np.ndarray, y: np.ndarray, old: np.ndarray):
        """Project proposed positions (N,E) out of walls and each other; returns x, y, contact (N,E).

        One pass over all envs finds those with a contact; only those are iterated.
        Robots still invalid after the iterations go back to ``old`` (see :meth:`_keep_valid`).
        """
        self._pairs = None
        x, y, contact, on_wall = self._project(x, y)
        if self.n_robots > 1:
            dx, dy, d2 = self._pairwise(x, y)
            touching = d2 < (2 * RADIUS - OVERLAP_TOLERANCE) ** 2
            busy = touching.any(0).any(0) if touching.any() else None
        else:
            busy = None
        # a clamp into the outer bounds alone leaves a valid position; an interior wall may not
        if on_wall is not None and on_wall.any():
            busy = on_wall.any(0) if busy is None else busy | on_wall.any(0)
        if busy is None:
            if self.n_robots > 1:
                self._pairs = (dx, dy, d2)
            return x, y, contact
        envs = np.flatnonzero(busy)
        # np.take keeps the subset C-contiguous (x[:, envs] would come out transposed)
        sx, sy, sc = (np.take(a, envs, axis=1) for a in (x, y, contact))
        for _ in range(PROJECTION_ITERATIONS):
            sx, sy, pushed = self._push_apart(sx, sy)
            sc |= pushed
            sx, sy, hit, _ = self._project(sx, sy)
            sc |= hit
            if not (pushed.any() or hit.any()):
                break
        sx, sy = self._keep_valid(sx, sy, np.take(old[0], envs, axis=1), np.take(old[1], envs, axis=1))
        x, y = x.copy(), y.copy()
        x[:, envs], y[:, envs], contact[:, envs] = sx, sy, sc
        if self.n_robots > 1:
            sdx, sdy, sd2 = self._pairwise(sx, sy)
            dx[:, :, envs], dy[:, :, envs], d2[:, :, envs] = sdx, sdy, sd2
            self._pairs = (dx, dy, d2)
        return x, y, contact

    def _project(self, x: np.ndarray, y: np.ndarray):
        """Clamp (N,E) positions into the arena and push them off interior walls.

        Returns x, y, contact (N,E) and the mask (N,E) of robots that met an interior wall
        (None in an arena without walls).
        """
        lo, hi = self._lo, self._hi
        xc = np.minimum(np.maximum(x, lo[0]), hi[0])
        yc = np.minimum(np.maximum(y, lo[1]), hi[1])
        hit = (xc != x) | (yc != y)
        wall_hit = None
        if self._walls_a.size:
            px, py, wall_hit = self._wall_push(xc, yc)
            xc, yc = np.minimum(np.maximum(xc + px, lo[0]), hi[0]), np.minimum(np.maximum(yc + py, lo[1]), hi[1])
            hit |= wall_hit
        return xc, yc, hit, wall_hit

    def _push_apart(self, x: np.ndarray, y: np.ndarray):
        """Move overlapping robot pairs (N,E) apart symmetrically; returns x, y and the robots moved."""
        dx, dy, d2 = self._pairwise(x, y)
        touching = d2 < (2 * RADIUS - OVERLAP_TOLERANCE) ** 2
        if not touching.any():
            return x, y, np.zeros(x.shape, dtype=bool)
        dist = np.sqrt(d2)
        coincident = touching & (dist < 1e-12)
        amount = touching * ((RADIUS + 0.5 * OVERLAP_TOLERANCE) / np.maximum(dist, 1e-12) - 0.5)
        amount[coincident] = 0.0
        # coincident centres: the lower index moves +x, the higher -x
        order = np.sign(np.arange(self.n_robots)[None, :] - np.arange(self.n_robots)[:, None])[:, :, None]
        # amount is symmetric and dx antisymmetric, so summing over the first axis (j, i) with
        # the sign flipped is the same push; numpy adds along it in order for any number of
        # envs, while a sum over the middle axis turns pairwise (reordered) when E == 1
        x = x - (amount * dx).sum(0) + (coincident * order * RADIUS).sum(0)
        y = y - (amount * dy).sum(0)
        return x, y, touching.any(0)

    def _wall_push(self, x: np.ndarray, y: np.ndarray):
        """Push-out (N,E) x and y from interior wall segments, and the mask (N,E) of robots touching one."""
        px, py = np.zeros_like(x), np.zeros_like(y)
        hit = np.zeros(x.shape, dtype=bool)
        for (ax, ay), (bx, by), l2 in zip(self._walls_a, self._walls_ab, self._walls_len2):
            rx, ry = x - ax, y - ay
            t = np.minimum(np.maximum((rx * bx + ry * by) * (1.0 / l2), 0.0), 1.0)
            dx, dy = rx - t * bx, ry - t * by
            dist = np.sqrt(dx * dx + dy * dy)
            touching = dist < RADIUS - OVERLAP_TOLERANCE
            if touching.any():
                scale = np.where(touching, (RADIUS + OVERLAP_TOLERANCE) / np.maximum(dist, 1e-12) - 1.0, 0.0)
                px += scale * dx
                py += scale * dy
                hit |= touching
        return px, py, hit

    def _keep_valid(self, x: np.ndarray, y: np.ndarray, ox: np.ndarray, oy: np.ndarray):
        """Send robots (N,E) that are still invalid back to their previous positions ``ox, oy``.

        ``x, y`` come out of :meth:`_project`, so they are inside the bounds. A reverted robot
        can overlap a neighbour that moved into its old place, so the overlap test repeats for
        ``REVERT_ROUNDS``; an env still invalid after them keeps all of its old positions.
        Only the robots involved stop; the rest of the env moves on.
        """
        bad = self._overlapping(x, y) | self._wall_violations(x, y, ox, oy)
        for _ in range(REVERT_ROUNDS):
            if not bad.any():
                return x, y
            x, y = np.where(bad, ox, x), np.where(bad, oy, y)
            # kept robots passed the wall test and reverted ones are back at valid positions,
            # so only an overlap between the two can remain
            bad = self._overlapping(x, y)
        stuck = bad.any(0)
        return np.where(stuck, ox, x), np.where(stuck, oy, y)

    def _overlapping(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask (N,E) of robots whose body overlaps another one."""
        if self.n_robots == 1:
            return np.zeros(x.shape, dtype=bool)
        return np.asarray((self._pairwise(x, y)[2] < (2 * RADIUS - 2 * OVERLAP_TOLERANCE) ** 2).any(0))

    def _wall_violations(self, x: np.ndarray, y: np.ndarray, ox: np.ndarray, oy: np.ndarray) -> np.ndarray:
        """Mask (N,E) of robots at x, y that penetrate an interior wall or crossed one moving from ``ox, oy``."""
        bad = np.zeros(x.shape, dtype=bool)
        limit2 = (RADIUS - 2 * OVERLAP_TOLERANCE) ** 2
        for (ax, ay), (bx, by), l2 in zip(self._walls_a, self._walls_ab, self._walls_len2):
            rx, ry = x - ax, y - ay
            t = np.minimum(np.maximum((rx * bx + ry * by) * (1.0 / l2), 0.0), 1.0)
            dx, dy = rx - t * bx, ry - t * by
            bad |= dx * dx + dy * dy < limit2
            qx, qy = ox - ax, oy - ay
            switched = (bx * ry - by * rx) * (bx * qy - by * qx) < 0  # ends on the other side of the wall's line
            if switched.any():
                mx, my = x - ox, y - oy  # and the wall's ends lie on either side of the move
                bad |= switched & ((my * qx - mx * qy) * (my * (qx - bx) - mx * (qy - by)) < 0)
        return bad

    # ---------------------------------------------------------------- sensors

    def ground_color(self, pos: np.ndarray | None = None) -> np.ndarray:
        """Ground colour code (E,N) uint8 under each robot centre (GRAY, WHITE or BLACK); ``pos`` (...,2) optional."""
        if pos is not None:
            return self._ground_color(pos[..., 0], pos[..., 1])
        return self._ground_color(self._xy[0], self._xy[1]).T

    def _ground_color(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self._ground(x, y)

    def lidar(self) -> np.ndarray:
        """Nearest-robot distance per sector (E,N,5), metres to the other body's surface, capped at 2 m.

        Sector k holds bearings [k, k+1) * 72 deg counter-clockwise from the heading:
        front-left, left, back, right, front-right.
        """
        return self._lidar().transpose(2, 1, 0)

    def _lidar(self) -> np.ndarray:
        """Sector readings (5, N, E) float32 (:class:`~swarm_robot.sensors.SectorLidar`)."""
        if self._pairs is None:
            self._pairs = self._pairwise(self._xy[0], self._xy[1])
        return self._sector_lidar.from_pairs(*self._pairs, self._cos, self._sin)

    def read_bumper(self) -> np.ndarray:
        """Bumper (E,N) bool: contact since the previous reading; clears the latch."""
        out = self._bumper.T.copy()
        self._bumper[...] = False
        return out

    def observe(self) -> np.ndarray:
        """Local observations (E,N,10) float32: |v|, 5 lidar sectors, ground one-hot, bumper. Reads the bumper."""
        color = self._ground_color(self._xy[0], self._xy[1])
        obs = np.concatenate((self._speed[None], self._lidar(), color[None] == self._color_ids, self._bumper[None]),
                             axis=0, dtype=np.float32)
        self._bumper[...] = False
        return np.ascontiguousarray(obs.transpose(2, 1, 0))
