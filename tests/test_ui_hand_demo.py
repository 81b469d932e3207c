"""A hand-style demonstration of Aggregation, recorded through the real browser tool.

``swarmgail sim --mission aggregation --robots 3`` (rate factor 3) with its page in headless
chromium, driven as a person would (:func:`ui_browser.record_hand_aggregation`, the same code
that recorded ``bags/aggregation/hand``): name the bag, Record, ``a`` (select all), ``c``
(Come), click the arena centre, Stop after 55 s of simulated time. The bag is judged with the
project's reader and by re-executing it against standing still on the same seeds.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from ui_browser import HAND_SECONDS, HAND_TARGET, record_hand_aggregation

from swarm_bags.reader import read_bag
from swarm_bags.rollout import rollout_script
from swarm_bags.trajectories import bag_rollout
from swarm_behaviors.commands import Command
from swarm_behaviors.script import DemoScript, ScriptEvent

pytestmark = pytest.mark.ros
ROBOTS = 3
EPISODE = 51.0
ROLLOUTS = 5


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    root = tmp_path_factory.mktemp("hand")
    return record_hand_aggregation(root / "bags", "hand_aggregation", robots=ROBOTS, rate_factor=3.0,
                                   log_dir=root / "logs")


def test_the_page_sent_come_to_the_centre_for_all_robots(hand):
    assert hand.answer["what"].startswith("come all"), hand.answer
    command = hand.command
    assert command["behavior"] == "come" and command["robots"] == "all", command
    assert np.abs(np.array(command["target"]) - HAND_TARGET).max() <= 0.02, command
    assert hand.sim_stop - hand.sim_start >= HAND_SECONDS - 1e-6  # 66.6 - 11.6 < 55.0 in floats


def test_the_bag_holds_the_session_and_the_page_command(hand):
    bag = read_bag(hand.path)
    assert not bag.problems, bag.problems
    assert bag.session.mission == "aggregation" and bag.session.n_robots == ROBOTS, bag.session
    assert bag.session.source == "ui"
    commands = [json.loads(m.decode().data) for m in bag.on("/swarm/command")]
    ours = [c for c in commands if c.get("id") == hand.command["id"]]
    assert ours == [hand.command], commands
    assert ours[0]["behavior"] == "come" and ours[0]["robots"] == "all"
    assert np.abs(np.array(ours[0]["target"]) - HAND_TARGET).max() <= 0.02, ours
    statuses = [json.loads(m.decode().data) for m in bag.on("/swarm/command_status")]
    assert {"status": "accepted", "kind": "command", "id": hand.command["id"]} in statuses, statuses
    duration = (bag.end_time() - bag.start_time()) * 1e-9
    assert HAND_SECONDS - 1e-6 <= duration, duration
    # the bag lies within the page's own session: after the Record click, before the stop's answer (in simulated
    # time, however long the round trips took on a busy machine)
    assert bag.start_time() * 1e-9 >= hand.sim_clicked - 1e-6 and bag.end_time() * 1e-9 <= hand.sim_stopped, (
        bag.start_time() * 1e-9, bag.end_time() * 1e-9, hand.sim_clicked, hand.sim_stopped)
    assert len(bag.on("/vicon/robot_0/robot_0")) >= 10 * HAND_SECONDS  # 10 Hz, none lost


def test_re_executing_the_bag_beats_standing_still_on_the_same_seeds(hand):
    demo = bag_rollout(hand.path, n_rollouts=ROLLOUTS, duration=EPISODE)
    session = read_bag(hand.path).session
    stop = DemoScript(events=(ScriptEvent(0.0, Command(behavior="stop", robots=None)),), mission="aggregation",
                      duration=EPISODE)
    still = rollout_script(stop, arena=session.arena_object(), n_envs=ROLLOUTS, n_robots=ROBOTS,
                           seeds=list(demo.seeds), duration=EPISODE, control_period=session.control_period,
                           physics_dt=session.physics_dt)
    assert demo.n_steps == still.n_steps == int(EPISODE / session.control_period)
    # standing still keeps the spawn's grouping (~140 on these seeds); coming together reaches ~220
    assert demo.returns.mean() > 1.3 * still.returns.mean(), (demo.returns, still.returns)
    assert (demo.returns > still.returns).all(), (demo.returns, still.returns)
