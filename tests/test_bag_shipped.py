"""The shipped demonstrations: one bag per mission in ``bags/<mission>/demo``, made with ``swarmgail demo``.

Each was recorded from the real nodes over DDS. Checked here without ROS: the bag is
complete and self-describing; its commands are the mission script at the script's
times, so re-executing it with the session's seed equals running the script
in-process bit for bit; and the run as recorded starts from that seed's spawn and
agrees with the features and rewards the aggregator published.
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


def test_recorded_run_starts_at_the_seeds_spawn_and_matches_its_rewards(shipped):
    mission, bag = shipped
    s = bag.session
    rec = recorded_rollout(bag)
    again = bag_rollout(bag, n_rollouts=1)
    assert rec.obs.shape == again.obs.shape == (52, 1, s.n_robots, 10)
    np.testing.assert_array_equal(rec.pos[0], again.pos[0])
    np.testing.assert_array_equal(rec.obs[0], again.obs[0])
    np.testing.assert_allclose(rec.features[0], again.features[0], rtol=1e-6, atol=1e-6)
    assert bag_info(bag.path).return_ == pytest.approx(float(rec.rewards.sum()), rel=1e-6, abs=1e-5)
    if mission == "standing_still":  # nobody moves: the DDS run is the in-process run
        np.testing.assert_array_equal(rec.pos, again.pos)
        np.testing.assert_allclose(rec.features, again.features, rtol=1e-6, atol=1e-5)
