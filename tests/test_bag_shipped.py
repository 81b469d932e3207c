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

import numpy as np
import pytest

from swarm_sim_node.missions import MISSIONS
from swarm_behaviors.missions import demo_script
from swarm_bags.rollout import rollout_script
from swarm_sim_node.workspace import BAG_DIR
from swarm_bags import topics as T
from swarm_bags.info import bag_info
from swarm_bags.reader import read_bag
from swarm_bags.trajectories import bag_rollout, bag_rollouts, bag_script, recorded_rollout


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
    assert T.robot_topic(0, "scan") not in bag.topics()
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
    assert all(t.obs.shape == (52, 33) and t.acts.shape == (51, 2) and t.terminal for t in trajs)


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
