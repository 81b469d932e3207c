"""The shipped demonstrations: one bag per mission in ``bags/<mission>/demo``, made with ``swarmgail demo``.

Each was recorded from the real nodes over DDS. Checked here without ROS: the bag is
complete and self-describing; its commands are the mission script at the script's
times, so re-executing it with the session's seed equals running the script
in-process bit for bit; and the run as recorded starts from that seed's spawn and
its rewards, as the aggregator published them, are the mission's reward recomputed
here from the recorded poses, odometry speeds and the arena's colours by the test's
own implementation of the DESIGN.md table (not the project's ``MissionReward``).
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_bags.info import bag_info
from swarm_bags.reader import read_bag
from swarm_bags.rollout import rollout_script
from swarm_bags.trajectories import bag_rollout, bag_rollouts, bag_script, episode_start_ns, recorded_rollout
from swarm_behaviors.missions import demo_script
from swarm_interface import topics as T
from swarm_interface.ros_messages import quaternion_to_yaw
from swarm_interface.workspace import BAG_DIR
from swarm_robot.missions import MISSIONS
from swarm_sim_node.engine import SwarmSim


@pytest.fixture(scope="module", params=MISSIONS)
def shipped(request):
    path = BAG_DIR / request.param / "demo"
    assert (path / "metadata.yaml").exists(), f"no shipped demonstration at {path}"
    return request.param, read_bag(path)


def test_shipped_bag_is_complete_small_and_of_its_mission(shipped):
    mission, bag = shipped
    assert bag.complete, bag.problems
    s = bag.session
    assert (s.mission, s.source, s.duration, s.control_period) == (mission, "demo", 51.0, 1.0)
    assert bag.metadata["custom_data"]["swarmgail.session"] == s.to_json()
    assert T.robot_topic("scan", 0) not in bag.topics()
    assert bag.scan.size < 2_000_000
    info = bag_info(bag.path, mission=mission)
    assert info.problems == [] and info.mission == mission


def test_shipped_bag_commands_are_the_mission_script(shipped):
    mission, bag = shipped
    script, dropped = bag_script(bag)
    expected = demo_script(mission, n_robots=bag.session.n_robots)
    assert dropped == 0
    assert [(e.time, e.command, e.beacons) for e in script.events] == \
        [(e.time, e.command, e.beacons) for e in expected.events]


def test_re_executing_a_shipped_bag_equals_the_script_in_process(shipped):
    mission, bag = shipped
    s = bag.session
    direct = rollout_script(demo_script(mission, n_robots=s.n_robots), arena=s.arena_object(), n_envs=5,
                            n_robots=s.n_robots, seeds=s.seed, duration=51.0)
    again = bag_rollout(bag, n_rollouts=5)
    for name in ("obs", "features", "acts", "rewards", "pos", "theta"):
        np.testing.assert_array_equal(getattr(again, name), getattr(direct, name), err_msg=name)
    trajs = bag_rollouts(bag, n_rollouts=5)
    assert len(trajs) == 5 * s.n_robots
    assert all(t.obs.shape == (52, 34) and t.acts.shape == (51, 2) and t.terminal for t in trajs)


def colour_at(arena, xy: np.ndarray) -> np.ndarray:
    """Ground colour (0 gray, 1 white, 2 black) under points ``xy`` (..., 2): the last patch containing them."""
    out = np.zeros(xy.shape[:-1], dtype=int)
    for patch in arena.patches:
        d = xy - np.asarray(patch.center)
        if patch.shape == "circle":
            inside = np.hypot(d[..., 0], d[..., 1]) <= patch.radius
        else:
            inside = (np.abs(d[..., 0]) <= patch.size[0] / 2) & (np.abs(d[..., 1]) <= patch.size[1] / 2)
        out[inside] = {"white": 1, "black": 2}[patch.color]
    return out


def mission_rewards(mission: str, pos: np.ndarray, speed: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """Reward of each step (T,) from the states after it: pos (T, N, 2) m, speed (T, N) m/s, colour (T, N).

    DESIGN.md's table: mean speed v, grouping g = mean distance to the centroid floored
    at the robot radius (0.17 m); foraging +10 when an empty robot stands on the black
    source (picks up) or a loaded one on the white nest (delivers), nobody loaded at the start.
    """
    v = speed.mean(axis=1)
    g = np.maximum(np.linalg.norm(pos - pos.mean(axis=1, keepdims=True), axis=2).mean(axis=1), 0.17)
    if mission != "foraging":
        return {"standing_still": -v, "full_speed": v, "controlled_speed": -np.abs(0.1 - v),
                "aggregation": 1 / g, "dispersion": -1 / g}[mission]
    loaded = np.zeros(pos.shape[1], dtype=bool)
    out = []
    for c in colour:
        scores = (~loaded & (c == 2)) | (loaded & (c == 1))
        loaded ^= scores
        out.append(10.0 * scores.sum())
    return np.array(out)


def test_recorded_run_starts_at_the_seeds_spawn_and_matches_its_rewards(shipped):
    mission, bag = shipped
    s = bag.session
    rec = recorded_rollout(bag)
    again = bag_rollout(bag, n_rollouts=1)
    assert rec.obs.shape == again.obs.shape == (52, 1, s.n_robots, 10)
    np.testing.assert_array_equal(rec.pos[0], again.pos[0])
    np.testing.assert_array_equal(rec.obs[0], again.obs[0])
    np.testing.assert_allclose(rec.features[0], again.features[0], rtol=1e-6, atol=1e-6)
    # the aggregator's /swarm/reward (float32) == the reward recomputed from the poses and odometry
    pos, speed = rec.pos[1:, 0], rec.obs[1:, 0, :, 0]
    want = mission_rewards(mission, pos, speed, colour_at(s.arena_object(), pos))
    np.testing.assert_allclose(rec.rewards[:, 0], want, rtol=1e-6, atol=1e-6)
    if mission == "foraging":
        assert want.sum() >= 50  # items were picked up and delivered: the state machine was exercised
    assert bag_info(bag.path).return_ == pytest.approx(float(want.sum()), rel=1e-5, abs=1e-4)
    if mission == "standing_still":  # nobody moves: the DDS run is the in-process run
        np.testing.assert_array_equal(rec.pos, again.pos)
        np.testing.assert_allclose(rec.features, again.features, rtol=1e-6, atol=1e-5)


def recorded_physics(bag):
    """Poses (S+1, N, 3) stamped at every physics step of the episode, and each robot's cmd_vel (log ns, (v, w))."""
    s = bag.session
    dt, t0 = int(round(s.physics_dt * 1e9)), episode_start_ns(bag)
    steps = int(round(s.duration / s.physics_dt))
    poses = np.full((steps + 1, s.n_robots, 3), np.nan)
    cmds = []
    for i in range(s.n_robots):
        for m in bag.on(T.robot_topic("pose", i)):
            p = m.decode()
            k, off = divmod(p.header.stamp.sec * 10**9 + p.header.stamp.nanosec - t0, dt)
            if off == 0 and 0 <= k <= steps:
                q = p.pose.orientation
                poses[k, i] = p.pose.position.x, p.pose.position.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)
        msgs = bag.on(T.robot_topic("cmd_vel", i))
        cmds.append((np.array([m.log_time for m in msgs]), np.array([(c.linear.x, c.angular.z)
                                                                    for c in (m.decode() for m in msgs)])))
    assert not np.isnan(poses).any()
    return poses, cmds


def test_the_recorded_run_is_the_engine_driven_by_the_commands_the_simulator_received(shipped):
    """Where recorded run and re-execution part, and why: the commands in force, not the physics.

    (1) One engine step from the recorded poses of physics step s, with each robot holding
    the last cmd_vel the recorder logged by the clock of step s - lag (lag 0, 1 or 2 steps),
    reproduces the recorded poses of step s + 1 within 1 micrometre (the engine's float32
    heading trigonometry: the wrapped yaw of a quaternion and the engine's unwrapped heading
    round differently) in at least 90 % of the steps (the counts measured on the shipped bags
    are in benchmarks/README.md). (2) Positions agree bit for bit up to
    the first control step whose mean command differs, and differ from the next one on:
    the run departs from its re-execution only where the commands did (the behaviours node
    acted on a pose or bumper one physics step old, or the simulator stepped before a
    command arrived), never through pose rounding or clock sampling.
    """
    mission, bag = shipped
    s = bag.session
    poses, cmds = recorded_physics(bag)
    dt, t0 = int(round(s.physics_dt * 1e9)), episode_start_ns(bag)
    sim = SwarmSim(s.arena_object(), n_envs=1, n_robots=s.n_robots, physics_dt=s.physics_dt)

    def held(i: int, clock: int) -> np.ndarray:
        times, values = cmds[i]
        j = np.searchsorted(times, clock, side="right") - 1
        return values[j] if j >= 0 else np.zeros(2)

    explained = 0
    for k in range(len(poses) - 1):
        for lags in sorted(itertools.product((0, 1, 2), repeat=s.n_robots), key=sum):
            sim.set_state(poses[k][None, :, :2], poses[k][None, :, 2])
            sim.set_command(np.array([[held(i, t0 + (k - lag) * dt) for i, lag in enumerate(lags)]]))
            sim.physics_step()
            if np.abs(sim.pos[0] - poses[k + 1, :, :2]).max() < 1e-6:
                explained += 1
                break
    assert explained >= 0.9 * (len(poses) - 1), f"{explained} of {len(poses) - 1} physics steps"

    rec, again = recorded_rollout(bag), bag_rollout(bag, n_rollouts=1)
    differs = np.flatnonzero(np.abs(rec.acts - again.acts).max(axis=(1, 2, 3)) > 1e-9)
    moved = np.flatnonzero(np.abs(rec.pos - again.pos).max(axis=(1, 2, 3)) > 0)
    if mission == "standing_still":
        assert differs.size == moved.size == 0
    else:
        assert differs.size and moved[0] == differs[0] + 1, (differs[:3], moved[:3])


def test_the_recorded_return_is_near_its_re_execution(shipped):
    """Within 3 % of the largest step reward per step (the measured returns, and a model of where
    they part, are in benchmarks/README.md). Training uses the re-execution (bags/README.md)."""
    mission, bag = shipped
    rec, again = recorded_rollout(bag), bag_rollout(bag, n_rollouts=1)
    scale = np.abs(np.concatenate([rec.rewards, again.rewards])).max()
    assert abs(rec.returns[0] - again.returns[0]) <= 0.03 * scale * rec.n_steps + 1e-9
