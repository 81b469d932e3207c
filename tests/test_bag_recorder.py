"""The recorder as a real process against a real publisher process, stopped every way it can be.

A publisher process (tests/bag_publisher.py) sends numbered rounds on the interface
topics of 2 robots; ``swarmgail record`` runs as its own process and is then killed
with SIGKILL (every message the bag held on disk before the kill must survive, what is
lost is only the newest rounds, by their numbers and stamps, and ``swarmgail bag
recover`` must make it complete), or stopped with SIGINT / SIGTERM once the bag holds
every message published (the bag must be closed with metadata and hold them all).
Waits are for conditions on the bag's contents, never for an amount of wall time.
The bags are also read with ``rosbags`` and with ``mcap``/``mcap_ros2``, independently of the project's reader.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from bag_testing import ShmGuard, publisher, read_log, stop, swarmgail, wait_for

from swarm_bags.errors import BagError
from swarm_bags.reader import read_bag
from swarmgail.ros_env import LOCALHOST_PROFILE

pytestmark = pytest.mark.ros

ARENA = {"version": 1, "mission": "foraging"}
SESSION = json.dumps({"mission": "foraging", "arena": ARENA, "n_robots": 2, "seed": 11, "source": "test"})
NUMBERED = {
    "/clock": lambda m: round((m.clock.sec + m.clock.nanosec * 1e-9) * 10),
    "/swarm/features": lambda m: round(m.data[0]),
    "/swarm/reward": lambda m: round(m.data),
    "/swarm/command": lambda m: json.loads(m.data)["round"],
    "/swarm/command_status": lambda m: json.loads(m.data)["round"],
    **{f"/robot_{i}/odom": (lambda m: round(m.pose.pose.position.x)) for i in range(2)},
    **{f"/vicon/robot_{i}/robot_{i}": (lambda m: round(m.pose.position.x)) for i in range(2)},
    **{f"/robot_{i}/cmd_vel": (lambda m: round(m.linear.x * 1000)) for i in range(2)},
}
"""Topic -> the round number a message of the test publisher carries."""
COUNTED = [f"/robot_{i}/{k}" for i in range(2) for k in ("bumper", "ground_color")]


def rounds_in(bag) -> dict[str, list[int]]:
    out = {t: [] for t in NUMBERED}
    for m in bag.messages:
        if m.topic in NUMBERED:
            out[m.topic].append(NUMBERED[m.topic](m.decode()))
    return out


@pytest.fixture
def guard():
    g = ShmGuard()
    yield g
    g.cleanup()


def on_disk(bag_dir) -> dict[str, list[int]]:
    """The rounds per numbered topic that the (possibly still open) bag holds on disk now."""
    try:
        return rounds_in(read_bag(bag_dir))
    except BagError:  # not created yet, or still empty
        return {t: [] for t in NUMBERED}


def test_sigkill_keeps_what_was_on_disk_loses_only_the_newest_rounds_and_recover_completes_the_bag(
        tmp_path, guard):
    log, bag_dir = tmp_path / "published.jsonl", tmp_path / "killed"
    pub = publisher(log=log, log_dir=tmp_path, rate=20.0, session=SESSION)
    rec = swarmgail(["record", "--out", str(bag_dir)], log_dir=tmp_path, name="recorder")
    try:
        wait_for(lambda: bag_dir.exists() and min(map(len, on_disk(bag_dir).values())) >= 40, timeout=90,
                 step=0.2, what="40 rounds of every topic flushed to the bag")
        before = on_disk(bag_dir)
        guard.note(rec.pid)
        rec.send_signal(signal.SIGKILL)
        assert rec.wait(10) == -signal.SIGKILL
    finally:
        if rec.poll() is None:
            rec.kill()
        stop(pub, signal.SIGINT)
    published = {r["round"] for r in read_log(log)[0]}

    bag = read_bag(bag_dir)
    assert bag.metadata is None and not bag.scan.closed
    assert any("metadata.yaml" in p for p in bag.problems)
    assert bag.messages[0].topic == "/swarm/session" and bag.session.seed == 11
    got = rounds_in(bag)
    for topic, values in got.items():
        assert set(before[topic]) <= set(values), f"{topic} lost messages that were on disk before the kill"
        assert values == list(range(len(values))), f"{topic}: not every round up to the newest kept, once each"
        assert set(values) <= published
    # by the stamps: the odometry kept is that of rounds 0..K (stamped r * 0.1 s), what is lost is newer
    stamps = [m.decode().header.stamp for m in bag.on("/robot_0/odom")]
    assert [round(st.sec * 10 + st.nanosec * 1e-8) for st in stamps] == got["/robot_0/odom"]
    counts = bag.counts()
    for topic in COUNTED:
        assert counts[topic] >= min(map(len, before.values()))

    # mcap's streaming reader reads every closed chunk of the unfinished file
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    streamed = []
    with open(bag.file_path, "rb") as f:
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                streamed.append((channel.topic, message.log_time, bytes(message.data)))
        except McapError:
            pass  # a chunk cut by the kill ends the stream
    assert sorted(streamed) == sorted((m.topic, m.log_time, m.data) for m in bag.messages)

    result = subprocess.run([sys.executable, "-m", "swarmgail.cli", "bag", "recover", str(bag_dir)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "recovered" in result.stdout
    assert (bag_dir / "metadata.yaml").exists()
    assert (bag_dir / (bag.file_path.name + ".damaged")).exists()
    fixed = read_bag(bag_dir)
    assert fixed.complete, fixed.problems
    assert [(m.topic, m.log_time, m.data) for m in fixed.messages] == [(m.topic, m.log_time, m.data)
                                                                       for m in bag.messages]

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        assert reader.message_count == len(bag.messages)
        odom = [c for c in reader.connections if c.topic == "/robot_0/odom"]
        values = [round(reader.deserialize(raw, c.msgtype).pose.pose.position.x)
                  for c, _, raw in reader.messages(connections=odom)]
    assert values == got["/robot_0/odom"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_closes_the_bag_with_every_message(tmp_path, guard, sig):
    log, bag_dir = tmp_path / "published.jsonl", tmp_path / "stopped"
    pub = publisher(log=log, log_dir=tmp_path, rate=25.0, rounds=50, session=SESSION)
    rec = swarmgail(["record", "--out", str(bag_dir), "--progress-period", "0.5"], log_dir=tmp_path, name="recorder")
    try:
        wait_for(lambda: read_log(log)[1], timeout=90, what="the publisher to finish")
        wait_for(lambda: all(v == list(range(50)) for v in on_disk(bag_dir).values()), timeout=60, step=0.2,
                 what="every published round in the bag")
        guard.note(rec.pid)
        assert stop(rec, sig) == 0, (tmp_path / "recorder.err").read_text()
    finally:
        if rec.poll() is None:
            rec.kill()
        stop(pub, signal.SIGINT)
    out = (tmp_path / "recorder.out").read_text()
    assert "wrote" in out
    assert re.search(r"^recording: \d+\.\d s, \d+ messages, [\d.]+ (kB|MB)$", out, re.M), out
    bag = read_bag(bag_dir)
    assert bag.complete, bag.problems
    assert bag.scan.closed and bag.scan.indexed and bag.metadata["message_count"] == len(bag.messages)
    every = list(range(50))
    for topic, values in rounds_in(bag).items():
        assert values == every, topic
    for topic in COUNTED:
        assert bag.counts()[topic] == 50

    ours = sorted((m.topic, m.log_time, m.data) for m in bag.messages)

    # rosbags, through metadata.yaml and the MCAP index
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        theirs = sorted((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())
        assert {c.topic: c.msgcount for c in reader.connections} == bag.counts()
        rewards = [reader.deserialize(raw, c.msgtype).data for c, _, raw in
                   reader.messages(connections=[c for c in reader.connections if c.topic == "/swarm/reward"])]
    assert theirs == ours
    assert [round(r) for r in rewards] == every

    # mcap with the mcap_ros2 decoder, through the summary
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag.file_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(bag.messages)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert reader.get_header().profile == "ros2"
        decoded = [(c.topic, m.log_time, d) for _, c, m, d in reader.iter_decoded_messages()]
    assert sorted((t, lt) for t, lt, _ in decoded) == sorted((t, lt) for t, lt, _ in ours)
    odom = [round(d.pose.pose.position.x) for t, _, d in decoded if t == "/robot_1/odom"]
    assert odom == every


def test_recorder_without_a_session_exits_3_nobody_answered_and_writes_nothing(tmp_path):
    """Also: like every swarmgail command, in the localhost range over the loopback-only profile by default."""
    bag_dir = tmp_path / "never"
    env = {k: v for k, v in os.environ.items()
           if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_DEFAULT_PROFILES_FILE")}
    result = subprocess.run([sys.executable, "-m", "swarmgail.cli", "record", "--out", str(bag_dir),
                             "--session-timeout", "1"], capture_output=True, text=True, timeout=60, env=env)
    used = re.search(r"in ROS_DOMAIN_ID=(\d+) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
                     r"FASTDDS_DEFAULT_PROFILES_FILE=(\S+);", result.stdout)
    assert used and used[1] == os.environ["ROS_DOMAIN_ID"], result.stdout
    assert Path(used[2]).read_text() == LOCALHOST_PROFILE
    assert result.returncode == 3
    assert result.stderr.strip().splitlines()[-1].startswith("error: no session")
    assert "Traceback" not in result.stderr
    assert not bag_dir.exists()


def test_recorder_refuses_a_system_running_another_mission(tmp_path, guard):
    log, bag_dir = tmp_path / "published.jsonl", tmp_path / "wrong"
    arena = tmp_path / "aggregation.json"
    arena.write_text(json.dumps({"version": 1, "mission": "aggregation"}))
    pub = publisher(log=log, log_dir=tmp_path, rate=10.0, session=SESSION)
    try:
        result = subprocess.run([sys.executable, "-m", "swarmgail.cli", "record", "--out", str(bag_dir),
                                 "--mission", "aggregation", "--arena", str(arena)],
                                capture_output=True, text=True, timeout=60)
    finally:
        stop(pub, signal.SIGINT)
    assert result.returncode == 1, result.stderr
    assert "mission is 'foraging', not 'aggregation'" in result.stderr.strip().splitlines()[-1]
    assert not bag_dir.exists()


def test_a_second_simulator_joining_stops_the_recording_with_exit_1_and_a_closed_bag(tmp_path, guard):
    """A second /clock in the domain (it steps back) ends the recording: exit 1 naming it, the bag closed."""
    bag_dir = tmp_path / "mixed"
    first = publisher(log=tmp_path / "first.jsonl", log_dir=tmp_path, rate=20.0, session=SESSION)
    rec = swarmgail(["record", "--out", str(bag_dir)], log_dir=tmp_path, name="recorder")
    second = None
    try:
        wait_for(lambda: bag_dir.exists() and len(read_log(tmp_path / "first.jsonl")[0]) > 40, timeout=90,
                 what="the recording to start and the first clock to pass 4 s")
        second = publisher(log=tmp_path / "second.jsonl", log_dir=tmp_path, rate=20.0)
        code = rec.wait(timeout=90)
    finally:
        if rec.poll() is None:
            rec.kill()
        stop(first, signal.SIGINT)
        if second is not None:
            stop(second, signal.SIGINT)
    err = (tmp_path / "recorder.err").read_text()
    assert code == 1, err
    assert re.search(r"error: /clock went back from [\d.]+ s to [\d.]+ s: another simulator in this ROS domain", err)
    assert read_bag(bag_dir).scan.closed
