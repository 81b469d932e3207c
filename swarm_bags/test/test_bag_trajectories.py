"""Bags become trajectories: the exact re-execution path and the recorded-topic path.

Re-execution: the accepted commands of a bag, at their times since the episode
start, re-run in-process with a seed must give bit-identical arrays to running the
same script in-process with that seed (rejected commands are dropped, as the
behaviours node dropped them).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from swarm_bags.errors import BagError
from swarm_bags.rollout import rollout_script
from swarm_bags.session import Session, read_arena_file
from swarm_bags.trajectories import bag_rollout, bag_rollouts, bag_script, load_demonstration
from swarm_bags.writer import BagWriter
from swarm_behaviors.commands import Command
from swarm_behaviors.script import DemoScript, ScriptEvent
from swarm_interface import topics as T
from swarm_interface.workspace import ARENA_DIR

SCRIPT = DemoScript(events=(
    ScriptEvent(0.0, Command(behavior="come", robots=None, target=(0.5, 0.5))),
    ScriptEvent(4.3, Command(behavior="random", robots=(0, 2), target=None)),
    ScriptEvent(9.0, Command(behavior="leave", robots=(1,), target=(0.0, 0.0), max_speed=0.2)),
), mission="aggregation", duration=15.0)


def write_command_bag(path, script: DemoScript, *, seed: int, start_ns: int = 7_000_000_000,
                      rejected_at: float | None = None) -> None:
    """A bag as the recorder writes it for ``script`` played from sim time ``start_ns``.

    Each command is logged one physics step (0.1 s) before its script time, when the
    demo player sends it so that the behaviours node applies it at the script time.
    """
    session = Session(mission="aggregation", arena=read_arena_file(ARENA_DIR / "aggregation.json"), n_robots=3,
                      seed=seed, duration=script.duration, source="test", extra={"episode_start": start_ns * 1e-9})
    w = BagWriter(path)
    for topic in (T.SESSION, T.COMMAND, T.BEACONS, T.COMMAND_STATUS):
        w.add_topic(topic, T.STRING)
    w.write(T.SESSION, serialize_message(String(data=session.to_json())), start_ns - 500_000_000)
    sent = [(ev.time, ev.message(), "accepted") for ev in script.events]
    if rejected_at is not None:
        sent.append((rejected_at, json.dumps({"behavior": "come", "robots": [7], "target": [0, 0]}), "rejected"))
    for t, text, status in sorted(sent):
        ns = start_ns + int(round(t * 1e9)) - 100_000_000
        w.write(T.COMMAND, serialize_message(String(data=text)), ns)
        w.write(T.COMMAND_STATUS, serialize_message(String(data=json.dumps({"status": status, "kind": "command"}))),
                ns + 1_000_000)
    w.close()


def assert_same_rollout(a, b) -> None:
    for name in ("obs", "features", "acts", "rewards", "pos", "theta"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.seeds == b.seeds


def test_re_execution_of_a_bag_equals_the_script_run_in_process(tmp_path):
    write_command_bag(tmp_path / "b", SCRIPT, seed=21, rejected_at=2.0)
    bag = load_demonstration(tmp_path / "b", mission="aggregation")
    script, dropped = bag_script(bag)
    assert dropped == 1
    assert [ev.time for ev in script.events] == pytest.approx([0.0, 4.3, 9.0], abs=1e-9)
    assert [ev.command for ev in script.events] == [ev.command for ev in SCRIPT.events]
    arena = bag.session.arena_object()
    direct = rollout_script(SCRIPT, arena=arena, n_envs=5, n_robots=3, seeds=21, duration=15.0)
    assert_same_rollout(bag_rollout(tmp_path / "b", n_rollouts=5), direct)
    other = rollout_script(SCRIPT, arena=arena, n_envs=2, n_robots=3, seeds=100, duration=15.0)
    assert_same_rollout(bag_rollout(tmp_path / "b", n_rollouts=2, seed=100), other)


def test_bag_rollouts_are_one_trajectory_per_robot_per_rollout(tmp_path):
    write_command_bag(tmp_path / "b", SCRIPT, seed=3)
    trajs = bag_rollouts(tmp_path / "b", n_rollouts=5)
    assert len(trajs) == 15
    rollout = bag_rollout(tmp_path / "b", n_rollouts=5)
    for k in range(5):
        for i in range(3):
            tr = trajs[k * 3 + i]
            assert tr.terminal and tr.obs.shape == (16, 34) and tr.acts.shape == (15, 2)
            np.testing.assert_array_equal(tr.obs[:, :10], rollout.obs[:, k, i])
            np.testing.assert_array_equal(tr.obs[:, 10:33], rollout.features[:, k].astype(np.float32))
            np.testing.assert_array_equal(tr.obs[:, 33], np.arange(len(tr.obs)) * rollout.control_period)
            np.testing.assert_array_equal(tr.acts, rollout.acts[:, k, i].astype(np.float32))
            np.testing.assert_array_equal(tr.rews, rollout.rewards[:, k].astype(np.float32))
    assert not np.array_equal(trajs[0].obs, trajs[3].obs)  # new seeds, new rollouts


def test_bags_that_cannot_be_demonstrations_are_refused(tmp_path):
    write_command_bag(tmp_path / "b", SCRIPT, seed=3)
    with pytest.raises(BagError, match="recorded mission is 'aggregation', not 'foraging'"):
        bag_rollouts(tmp_path / "b", mission="foraging")
    with pytest.raises(BagError, match="missing topics: /clock"):
        load_demonstration(tmp_path / "b", topics=True)
    data = (tmp_path / "b" / "b_0.mcap").read_bytes()
    (tmp_path / "b" / "b_0.mcap").write_bytes(data[:-100])
    with pytest.raises(BagError, match="truncated|footer|summary"):
        bag_rollouts(tmp_path / "b")
