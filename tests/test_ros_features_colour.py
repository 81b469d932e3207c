"""The aggregator's default colour source: the robots' ``ground_color`` topic (over DDS, its own nodes)."""
import json

import pytest
from ros_system import AGGREGATOR, SIM, Probe, running_nodes, wait_until
from std_msgs.msg import Float32, UInt8
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros
ROBOTS = 3



def test_by_default_the_colours_come_from_the_colour_topic_not_the_arena(tmp_path):
    """``ground_color_source`` defaults to ``topic``: colours are what the robots report, whatever the arena file says.

    The simulator's arena is one black patch over the whole floor; the aggregator's arena
    file (same mission, foraging) has no patches, so a lookup would give gray everywhere.
    With the colour topic every robot stands on the source at the first tick of an episode:
    each picks up an item (+10), then, loaded and never on the nest, scores nothing; with
    the arena's colours nobody would ever score.
    """
    black = tmp_path / "all_black.json"
    black.write_text(json.dumps({"version": 1, "mission": "foraging", "patches": [
        {"color": "black", "shape": "rectangle", "center": [0.0, 0.0], "size": [4.0, 4.0]}]}))
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({"version": 1, "mission": "foraging"}))
    params = {"swarm_sim": {"robots": ROBOTS, "arena_file": str(black), "rate_factor": 4.0},
              "feature_aggregator": {"robots": ROBOTS, "arena_file": str(bare), "use_sim_time": True}}
    with running_nodes([SIM, AGGREGATOR], params, tmp_path / "logs"):
        probe = Probe("colour_probe")
        try:
            probe.record("/swarm/reward", Float32, convert=lambda m: float(m.data))
            for i in range(ROBOTS):
                probe.record(f"/robot_{i}/ground_color", UInt8, convert=lambda m: m.data)
            wait_until(lambda: all(len(probe.received(f"/robot_{i}/ground_color")) >= 10 for i in range(ROBOTS)),
                       120, "the robots' colours")
            wait_until(lambda: len(probe.received("/swarm/reward")) >= 2, 120, "rewards")
            # the first episode may start before the first colour message (its first ticks then read
            # gray), so the episode judged is one started after colours have been arriving
            for _ in range(2):
                before = len(probe.received("/swarm/reward"))
                assert probe.call("/feature_aggregator/reset", Trigger, timeout=120).success
                wait_until(lambda before=before: 10.0 * ROBOTS in probe.received("/swarm/reward")[before:], 120,
                           "the pick-ups of the new episode")
                picked = before + probe.received("/swarm/reward")[before:].index(10.0 * ROBOTS)
                wait_until(lambda picked=picked: len(probe.received("/swarm/reward")) >= picked + 4, 120,
                           "3 more rewards")
            rewards = probe.received("/swarm/reward")[before:]
        finally:
            probe.close()
    assert {c for i in range(ROBOTS) for c in probe.messages[f"/robot_{i}/ground_color"]} == {2}
    # loaded since the previous episode's first tick, nobody scores until the reset empties their hands
    assert sorted(rewards) == [0.0] * (len(rewards) - 1) + [10.0 * ROBOTS], rewards
