"""The aggregator node's features and reward equal the in-process cores' on the same seed, exactly.

What "equal" means over real-time DDS: the aggregator samples its inputs by message
*stamp* (the latest pose and odometry stamped at or before each control tick), so its
output depends only on which states the simulator published, never on delivery timing.
The test makes that state sequence known: with the simulator paused it starts the
aggregator's episode at the stamp the respawn will have (so no message of the old state
counts, however late it comes, and every message of the new one arrives after the
aggregator's reset), respawns the robots from a seed and gives every robot a constant
command (the watchdog is disabled for the module), then resumes. The same seed and commands in
an in-process :class:`SwarmSim` with :class:`SwarmFeatures` and :class:`MissionReward`
must give bit-identical features (as float32, the wire type) and rewards, whether the
aggregator reads the per-robot pose topics or the simulator's ``/swarm/poses`` array.
"""
import re

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from rclpy.duration import Duration
from ros_system import AGGREGATOR, SIM, Probe, arena_path, running_nodes, wait_until
from std_msgs.msg import Float32, Float32MultiArray
from std_srvs.srv import Trigger

from feature_aggregator.features import FEATURE_LABELS, SwarmFeatures
from feature_aggregator.rewards import MissionReward
from swarm_robot.arena import load_arena
from swarm_sim_node.engine import SwarmSim

pytestmark = pytest.mark.ros
ROBOTS = 3
MISSION = "foraging"
SEED = 21
TICKS = 15
PHYSICS_DT = 0.1
PAUSED_AT = re.compile(r"paused at t=([\d.]+) s")
RESET_AT = re.compile(r"respawned with seed \d+ in arena .* at t=([\d.]+) s")
COMMANDS = np.array([[0.25, -0.43], [0.3, 0.21], [0.3, -0.53]])
"""Constant (v, w) per robot: arcs over several coverage cells, one of them over the black source twice."""


@pytest.fixture(scope="module", params=["", "/swarm/poses"], ids=["pose-topics", "pose-array"])
def system(request, tmp_path_factory):
    """The aggregator reading every robot's pose topic, or the simulator's one PoseArray of all."""
    log_dir = tmp_path_factory.mktemp("features")
    common = {"robots": ROBOTS, "arena_file": arena_path(MISSION)}
    params = {"swarm_sim": {**common, "physics_dt": PHYSICS_DT, "rate_factor": 4.0, "cmd_timeout": 1e6},
              "feature_aggregator": {**common, "mission": MISSION, "use_sim_time": True,
                                     "ground_color_source": "arena", "pose_array_topic": request.param}}
    with running_nodes([SIM, AGGREGATOR], params, log_dir):
        probe = Probe()
        try:
            probe.record("/swarm/features", Float32MultiArray,
                         convert=lambda m: (m.layout.dim[0].label, m.layout.dim[0].size, np.array(m.data)))
            probe.record("/swarm/reward", Float32, convert=lambda m: np.float32(m.data))
            wait_until(lambda: len(probe.received("/swarm/reward")) > 0, 30, "the first reward")
            yield probe
        finally:
            probe.close()


def in_process(ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """Features (ticks, 23) and rewards (ticks,) of the same episode computed in-process."""
    arena = load_arena(arena_path(MISSION))
    sim = SwarmSim(arena, n_envs=1, n_robots=ROBOTS, physics_dt=PHYSICS_DT, seed=SEED)
    features = SwarmFeatures(n_envs=1, n_robots=ROBOTS, bounds=arena.bounds)
    reward = MissionReward(mission=MISSION, n_envs=1, n_robots=ROBOTS)
    sim.set_command(COMMANDS[None])
    out_f, out_r = [], []
    for t in range(ticks):
        if t:
            sim.step()
        colors = sim.ground_color()
        f = features.update(positions=sim.pos, speeds=sim.speed, colors=colors, dt=1.0 if t else 0.0)
        out_f.append(f[0])
        out_r.append(reward.step(features=f, positions=sim.pos, colors=colors)[0])
    return np.array(out_f), np.array(out_r)


def test_features_on_the_topic_equal_the_in_process_core_on_the_same_seed(system):
    probe = system
    paused = probe.call("/swarm_sim/pause", Trigger)
    assert paused.success
    # a reset takes one physics step of clock time: the respawned state's stamp is known before the
    # respawn, so the aggregator's episode starts first and every message of the new state comes after it
    start_ms = round(float(PAUSED_AT.search(paused.message).group(1)) * 1000) + round(PHYSICS_DT * 1000)
    assert probe.set_parameters("swarm_sim", {"seed": SEED})[0].successful
    assert probe.set_parameters("feature_aggregator", {"episode_start": start_ms / 1000})[0].successful
    assert probe.call("/feature_aggregator/reset", Trigger).success
    # the old episode's features were published before the reset's reply; the new episode's need the respawn
    probe.clear("/swarm/features")
    probe.clear("/swarm/reward")
    reply = probe.call("/swarm_sim/reset", Trigger)
    assert reply.success
    assert round(float(RESET_AT.search(reply.message).group(1)) * 1000) == start_ms
    pubs = [probe.publisher(f"/robot_{i}/cmd_vel", Twist) for i in range(ROBOTS)]
    for pub, (v, w) in zip(pubs, COMMANDS):
        msg = Twist()
        msg.linear.x, msg.angular.z = float(v), float(w)
        pub.publish(msg)
    for pub in pubs:  # every command is in the simulator's queue, so handled before the resume request
        assert pub.wait_for_all_acked(Duration(seconds=60))
    assert probe.call("/swarm_sim/resume", Trigger).success
    wait_until(lambda: len(probe.received("/swarm/reward")) >= TICKS, 60, f"{TICKS} feature vectors")

    got = probe.received("/swarm/features")[:TICKS]
    assert all(label == ",".join(FEATURE_LABELS) and size == 23 for label, size, _ in got)
    got_f = np.stack([data for _, _, data in got])
    got_r = np.array(probe.received("/swarm/reward")[:TICKS])
    want_f, want_r = in_process(TICKS)
    assert np.array_equal(got_f, want_f.astype(np.float32))
    assert np.array_equal(got_r, want_r.astype(np.float32))
    # the episode exercised every kind of feature and the foraging reward
    assert want_f[-1, 0] > 0.2 and np.ptp(want_f[:, 1]) > 0.05 and want_f[-1, 2:18].max() >= TICKS - 1
    assert want_f[-1, 18:22].sum() > 0 and want_f[-1, 22] > 0 and want_r.sum() > 0


def test_a_reset_takes_the_episode_start_once(system):
    probe = system
    assert probe.set_parameters("feature_aggregator", {"episode_start": 2.5})[0].successful
    assert probe.call("/feature_aggregator/reset", Trigger).message.endswith("messages from 2.5 s")
    # consumed: the next reset starts with the next complete set again
    assert probe.call("/feature_aggregator/reset", Trigger).message.endswith("messages")
