"""Bag files without a ROS graph: writing, reading, info, recovery, and every kind of bad input.

Each bad input must be named in one line: a :class:`BagError` whose message names the
problem, or a problem in :func:`bag_info`'s list, never another exception. Bags are
written with the project's writer from real serialised messages
(``bag_fixtures.make_bag``); a writer process killed with SIGKILL stands for a crashed
recorder.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from bag_fixtures import make_bag

from swarm_bags.errors import BagError
from swarm_bags.info import bag_info, format_info
from swarm_bags.reader import read_bag
from swarm_bags.recover import recover_bag
from swarm_bags.writer import BagWriter


def one_line(text: str, *words: str) -> str:
    assert "\n" not in text.strip(), text
    for w in words:
        assert w in text, text
    return text


def test_written_bag_reads_back_complete_with_rosbags_and_mcap(tmp_path):
    make_bag(tmp_path / "b", steps=30)
    bag = read_bag(tmp_path / "b")
    assert bag.complete, bag.problems
    assert bag.messages[0].topic == "/swarm/session"
    assert bag.session.mission == "foraging" and bag.session.n_robots == 2 and bag.session.seed == 5
    assert bag.counts()["/robot_1/odom"] == 31 and bag.counts()["/swarm/reward"] == 4
    assert bag.metadata["custom_data"]["swarmgail.session"] == bag.session.to_json()
    assert [m.decode().twist.twist.linear.x for m in bag.on("/robot_0/odom")] == pytest.approx(
        [0.01 * k for k in range(31)])
    assert len(bag.scan.chunk_offsets) > 3  # small chunks: the crash-safety bound

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([tmp_path / "b"], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        assert reader.message_count == len(bag.messages)
        theirs = sorted((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())
    assert theirs == sorted((m.topic, m.log_time, m.data) for m in bag.messages)


def test_info_reports_topics_duration_mission_and_return(tmp_path):
    make_bag(tmp_path / "b", steps=30)
    info = bag_info(tmp_path / "b")
    assert info.problems == [] and info.mission == "foraging" and info.n_robots == 2
    assert info.duration_s == pytest.approx(3.0)
    assert info.return_ == pytest.approx(4.0)
    text = format_info(info)
    assert "mission:   foraging" in text and "return:    4" in text and "problems: none" in text
    assert "/robot_1/ground_color" in text


def test_writer_killed_with_sigkill_leaves_every_flushed_chunk_readable_and_recoverable(tmp_path):
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from bag_fixtures import make_bag
        w = make_bag(__import__("pathlib").Path({str(tmp_path / "k")!r}), steps=40, close=False)
        print(w.message_count, flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    flushed = int(proc.stdout.readline())
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    bag = read_bag(tmp_path / "k")
    assert len(bag.messages) == flushed
    assert bag.metadata is None and not bag.scan.closed
    assert any("no metadata.yaml" in p for p in bag.problems)
    report = recover_bag(tmp_path / "k")
    assert report.recovered and report.messages == flushed
    fixed = read_bag(tmp_path / "k")
    assert fixed.complete, fixed.problems
    assert fixed.session == bag.session
    assert recover_bag(tmp_path / "k").recovered is False  # a complete bag is left alone


def test_truncated_mcap_is_reported_and_recovered_up_to_the_cut(tmp_path):
    make_bag(tmp_path / "t", steps=40)
    full = read_bag(tmp_path / "t")
    data = full.file_path.read_bytes()
    middle = full.scan.chunk_offsets[len(full.scan.chunk_offsets) // 2]
    full.file_path.write_bytes(data[: middle + 40])  # cut inside the middle chunk
    one_line(bag_info(tmp_path / "t").problems[0], "truncated")
    part = read_bag(tmp_path / "t")
    assert 0 < len(part.messages) < len(full.messages)
    assert [m.data for m in part.messages] == [m.data for m in full.messages[: len(part.messages)]]
    report = recover_bag(tmp_path / "t")
    assert f"recovered {len(part.messages)} messages" in report.summary()
    assert read_bag(tmp_path / "t").complete


def test_corrupted_chunk_is_named_and_skipped_by_recovery(tmp_path):
    make_bag(tmp_path / "c", steps=40)
    full = read_bag(tmp_path / "c")
    data = bytearray(full.file_path.read_bytes())
    inside = full.scan.chunk_offsets[2] + 80  # past the chunk record's header, in its compressed records
    data[inside:inside + 16] = bytes(16)
    full.file_path.write_bytes(bytes(data))
    one_line(bag_info(tmp_path / "c").problems[0], "damaged")
    damaged = read_bag(tmp_path / "c")
    assert 0 < len(damaged.messages) < len(full.messages)
    report = recover_bag(tmp_path / "c")
    assert report.lost_chunks >= 1 and report.messages == len(damaged.messages)
    assert read_bag(tmp_path / "c").complete


def test_paths_that_are_not_bags_raise_one_line_bag_errors(tmp_path):
    (tmp_path / "empty_dir").mkdir()
    (tmp_path / "text.mcap").write_text("hello, not a bag\n")
    (tmp_path / "zero.mcap").write_bytes(b"")
    (tmp_path / "bad_meta").mkdir()
    (tmp_path / "bad_meta" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    cases = {
        tmp_path / "missing": "no such bag",
        tmp_path / "empty_dir": "not a bag",
        tmp_path / "text.mcap": "not an MCAP file",
        tmp_path / "zero.mcap": "empty file",
        tmp_path / "bad_meta": "unreadable metadata",
    }
    for path, words in cases.items():
        for action in (bag_info, recover_bag):
            with pytest.raises(BagError) as caught:
                action(path)
            one_line(str(caught.value), str(path), words)


def test_recover_rewrites_a_corrupt_metadata_yaml_beside_an_intact_mcap(tmp_path):
    make_bag(tmp_path / "b")
    full = read_bag(tmp_path / "b")
    (tmp_path / "b" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    problems = bag_info(tmp_path / "b").problems
    assert len(problems) == 1
    one_line(problems[0], "unreadable metadata", "bag recover")
    assert recover_bag(tmp_path / "b").recovered
    bag = read_bag(tmp_path / "b")
    assert bag.complete and len(bag.messages) == len(full.messages)
    assert (tmp_path / "b" / "metadata.yaml.damaged").read_text().startswith("rosbag2_bagfile_information: [")


def test_bag_info_reports_clock_jumps_skips_gaps_and_late_messages_as_problems(tmp_path):
    make_bag(tmp_path / "ok", steps=60)
    assert bag_info(tmp_path / "ok").problems == []
    make_bag(tmp_path / "jump", steps=60, clock_at={k: 300.0 + 0.1 * k for k in range(20, 25)})
    problems = bag_info(tmp_path / "jump").problems
    assert any("/clock skipped ahead" in p and "to 302.00 s" in p for p in problems), problems
    assert any("/clock went back 1 time(s), first from 302.40 s to 2.50 s" in p and "second simulator" in p
               for p in problems), problems
    make_bag(tmp_path / "gap", steps=60, skip_steps=range(20, 40))
    problems = bag_info(tmp_path / "gap").problems
    assert any(p.startswith("gap of 2.10 s in /clock after 1.90 s") for p in problems), problems
    assert any("/clock skipped ahead 1 time(s), first from 1.90 s to 4.00 s" in p for p in problems), problems
    make_bag(tmp_path / "late", n_robots=2, steps=60, stamp_lag={30: 1.5, 31: 0.5})
    problems = bag_info(tmp_path / "late").problems
    assert len(problems) == 1 and problems[0].startswith(
        "4 of 244 stamped messages recorded more than 1 s from their header stamps (worst +1.50 s on /"), problems


def test_bag_missing_required_topics_is_refused(tmp_path):
    make_bag(tmp_path / "m", skip_topics=("/robot_1/odom", "/vicon/robot_1/robot_1"))
    problems = bag_info(tmp_path / "m").problems
    assert len(problems) == 1
    one_line(problems[0], "missing topics", "/robot_1/odom", "/vicon/robot_1/robot_1")


def test_bag_of_another_mission_is_refused_when_a_mission_is_given(tmp_path):
    make_bag(tmp_path / "f", mission="foraging")
    assert bag_info(tmp_path / "f", mission="aggregation").problems == [
        "recorded mission is 'foraging', not 'aggregation'"]
    assert bag_info(tmp_path / "f", mission="foraging").problems == []


def test_bag_without_a_session_is_refused(tmp_path):
    make_bag(tmp_path / "s", skip_topics=("/swarm/session",))
    meta = tmp_path / "s" / "metadata.yaml"
    meta.write_text(meta.read_text().replace("swarmgail.session", "other.key"))
    problems = bag_info(tmp_path / "s").problems
    assert len(problems) == 1
    one_line(problems[0], "no session")


def test_writer_refuses_an_existing_path_and_unknown_types(tmp_path):
    make_bag(tmp_path / "x")
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "x")
    w = BagWriter(tmp_path / "y")
    with pytest.raises(BagError, match="unknown"):
        w.add_topic("/t", "no_such_pkg/msg/Thing")
    w.close()
    assert json.loads(json.dumps(read_bag(tmp_path / "y").metadata))["message_count"] == 0
