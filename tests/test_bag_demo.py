"""``swarmgail demo`` end to end: the real nodes over DDS, recorded, then replayed both ways.

The recorded-topic path is checked against what the nodes published: the lidar
rebuilt from the poses with the engine's sensor code against the simulator's own
``/robot_i/scan`` (recorded with ``--scan``), the features and rewards recomputed by
the feature core from the rebuilt positions, speeds and colours against the
aggregator's ``/swarm/features`` and ``/swarm/reward``. The re-execution path must
equal the mission script run in-process with the bag's seed, bit for bit.
"""
from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from feature_aggregator.features import SwarmFeatures
from feature_aggregator.rewards import MissionReward
from swarm_bags.reader import read_bag
from swarm_bags.rollout import rollout_script
from swarm_bags.trajectories import bag_rollout, bag_script, episode_start_ns, recorded_rollout
from swarm_behaviors.missions import demo_script
from swarm_interface import topics as T
from swarm_robot.robot_model import LIDAR_RANGE, OBS_LABELS, RADIUS, SECTOR_WIDTH
from swarm_robot.sensors import sectors_from_scan

pytestmark = pytest.mark.ros
LIDAR = slice(OBS_LABELS.index("lidar_front_left"), OBS_LABELS.index("lidar_front_right") + 1)
COLOR = slice(OBS_LABELS.index("ground_gray"), OBS_LABELS.index("ground_black") + 1)
DURATION = 10.0


@pytest.fixture(scope="module")
def foraging_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "foraging"
    result = subprocess.run([sys.executable, "-m", "swarmgail.cli", "demo", "--mission", "foraging", "--out", str(out),
                             "--seed", "4", "--duration", str(DURATION), "--scan", "--rate-factor", "2",
                             "--progress-period", "1"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "wrote" in result.stdout
    assert re.search(r"^swarmgail demo: episode \d+\.\d / 10 s; [\d.]+ s, \d+ messages, [\d.]+ (kB|MB)$",
                     result.stdout, re.M), result.stdout
    return out


def test_demo_bag_is_complete_and_self_describing(foraging_bag):
    bag = read_bag(foraging_bag)
    assert bag.complete, bag.problems
    s = bag.session
    assert (s.mission, s.n_robots, s.seed, s.source, s.duration) == ("foraging", 3, 4, "demo", DURATION)
    assert bag.messages[0].topic == T.SESSION
    assert s.extra["script"] == demo_script("foraging").to_dict()
    assert all(bag.counts()[t] > 0 for t in T.required_topics(3))
    assert bag.counts()[T.robot_topic("scan", 0)] > 0


def test_re_execution_equals_the_script_in_process(foraging_bag):
    bag = read_bag(foraging_bag)
    script, dropped = bag_script(bag)
    assert dropped == 0
    assert [(e.time, e.command, e.beacons) for e in script.events] == \
        [(e.time, e.command, e.beacons) for e in demo_script("foraging").events]
    direct = rollout_script(demo_script("foraging"), arena=bag.session.arena_object(), n_envs=3, n_robots=3,
                            seeds=4, duration=DURATION)
    again = bag_rollout(bag, n_rollouts=3)
    for name in ("obs", "features", "acts", "rewards", "pos", "theta"):
        np.testing.assert_array_equal(getattr(again, name), getattr(direct, name), err_msg=name)


def test_recorded_topics_match_what_the_nodes_published(foraging_bag):
    bag = read_bag(foraging_bag)
    rec = recorded_rollout(bag)
    steps = int(DURATION)
    assert rec.obs.shape == (steps + 1, 1, 3, 10) and rec.acts.shape == (steps, 1, 3, 2)

    # the episode starts from the seed's spawn, exactly as in-process
    direct = rollout_script(demo_script("foraging"), arena=bag.session.arena_object(), n_envs=1, n_robots=3,
                            seeds=4, duration=DURATION)
    np.testing.assert_array_equal(rec.pos[0], direct.pos[0])
    np.testing.assert_array_equal(rec.obs[0], direct.obs[0])

    # lidar rebuilt from the poses == the simulator's scan reduced to sectors, within the 1 deg beam
    # spacing (1 cm), sector by sector. Two cases are geometry, not error, and are decided from the
    # recorded poses: a robot whose bearing lies within a beam spacing of a sector border may be
    # filed in the neighbouring sector, and a robot partly hidden behind a nearer one that lies in
    # another sector may show no nearest beam of its own. In those sectors only the distances seen
    # are compared; every other sector exactly, so what is checked never depends on how the run went.
    t0, cp = episode_start_ns(bag), int(bag.session.control_period * 1e9)
    exact = total = 0
    for i in range(3):
        scans = {}
        for m in bag.on(T.robot_topic("scan", i)):
            scan = m.decode()
            scans[scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec] = scan
        for k in range(steps + 1):
            scan = scans[t0 + k * cp]
            sectors = sectors_from_scan(np.array(scan.ranges), scan.angle_min, scan.angle_increment, scan.range_max)
            rebuilt = rec.obs[k, 0, i, LIDAR]
            offset = np.delete(rec.pos[k, 0] - rec.pos[k, 0, i], i, axis=0)
            dist = np.linalg.norm(offset, axis=1)
            surface = dist - RADIUS
            bearing = (np.arctan2(offset[:, 1], offset[:, 0]) - rec.theta[k, 0, i]) % (2 * np.pi)
            sector = np.minimum((bearing // SECTOR_WIDTH).astype(int), 4)
            seen = surface < LIDAR_RANGE
            ambiguous = np.zeros(5, dtype=bool)
            nearest_border = np.round(bearing / SECTOR_WIDTH).astype(int) % 5
            near_border = seen & (np.abs(bearing - np.round(bearing / SECTOR_WIDTH) * SECTOR_WIDTH)
                                  < abs(scan.angle_increment))
            ambiguous[nearest_border[near_border]] = ambiguous[(nearest_border[near_border] - 1) % 5] = True
            half = np.arcsin(np.minimum(RADIUS / dist, 1.0)) + abs(scan.angle_increment)
            for a in np.flatnonzero(seen):
                for b in np.flatnonzero(seen):
                    apart = abs((bearing[a] - bearing[b] + np.pi) % (2 * np.pi) - np.pi)
                    if surface[b] < surface[a] and sector[b] != sector[a] and apart < half[a] + half[b]:
                        ambiguous[[sector[a], sector[b]]] = True  # a is partly hidden behind b
            clear = ~ambiguous
            np.testing.assert_allclose(rebuilt[clear], sectors[clear], atol=0.01, err_msg=f"robot {i} step {k}")
            exact, total = exact + clear.sum(), total + 5
            for reading in (rebuilt[ambiguous], sectors[ambiguous]):
                near = reading[reading < LIDAR_RANGE]
                assert (np.abs(near[:, None] - surface[None]).min(1) <= 0.01).all(), (i, k, reading, surface)
    assert exact / total > 0.5, (exact, total)  # each robot in range blurs at most 2 of 5 sectors, rarely

    # the feature core on the rebuilt positions, speeds and colours == the aggregator's messages
    features = SwarmFeatures(n_envs=1, n_robots=3, bounds=bag.session.arena_object().bounds)
    reward = MissionReward(mission="foraging", n_envs=1, n_robots=3)
    colors = rec.obs[:, :, :, COLOR].argmax(-1)
    for k in range(steps + 1):
        f = features.update(positions=rec.pos[k], speeds=rec.obs[k, :, :, 0], colors=colors[k],
                            dt=0.0 if k == 0 else bag.session.control_period)
        np.testing.assert_allclose(rec.features[k], f, rtol=1e-5, atol=1e-5, err_msg=f"features at step {k}")
        r = reward.step(features=f, positions=rec.pos[k], colors=colors[k])
        if k:
            np.testing.assert_allclose(rec.rewards[k - 1], r, atol=1e-5)

    # actions are the commands the simulator held: inside the robot's limits, and they moved the robots
    assert (rec.acts[..., 0] >= 0).all() and (rec.acts[..., 0] <= 0.31 + 1e-9).all()
    assert rec.acts[..., 0].mean() > 0.1
