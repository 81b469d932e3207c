"""Write errors under the bag writer (a full disk, an I/O error): the bag is closed with what was on disk.

The faults: ``bag_fixtures.FullDisk`` (a small file system under the writer's seams: MCAP
writes, the disk reserve, metadata.yaml), or one write that fails part way (EIO) at a chosen
point: a chunk mid-recording, a chunk's message indexes, an explicit flush, each write of the
close (last chunk, its indexes, metadata record, data end, summary, footer, magic), and
metadata.yaml. Each time the writer raises one :class:`BagWriteError` whose line names the bag,
the time and messages kept and what to do; the bag holds the messages written before the failure,
in order, as many as the line says; and it is complete (closed, indexed, metadata.yaml, readable by
``rosbags`` and ``mcap``), or ``bag info`` says what ``bag recover`` restores and recover restores
exactly that (and a streaming reader reads them from the unclosed file).
"""
from __future__ import annotations

import errno
import os
import re

import pytest
from bag_fixtures import FullDisk, make_bag

from swarm_bags import writer
from swarm_bags.errors import BagError, BagWriteError
from swarm_bags.info import bag_info, format_info
from swarm_bags.metadata import METADATA_FILE
from swarm_bags.reader import read_bag
from swarm_bags.recover import recover_bag
from swarm_bags.writer import RESERVE_FILE, McapFile

STEPS = 120
"""Control steps of the test bags (about 1,400 messages in about 60 chunks)."""
SLOW = 3600.0
"""Flush period of the test bags: chunks are closed by size only, so every run writes the same bytes."""


def records(bag) -> list[tuple[str, int]]:
    """Each message of a test bag by its topic and time (one per topic and step; the CDR padding bytes of two
    runs differ)."""
    return [(m.topic, m.log_time) for m in bag.messages]


def raw(bag) -> list[tuple[str, int, bytes]]:
    return sorted((m.topic, m.log_time, m.data) for m in bag.messages)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The messages of the test bag written without a fault, and the number of writes it takes."""
    count = {"writes": 0}
    real = McapFile.write

    def counting(file, data):
        count["writes"] += bool(len(data))
        return real(file, data)

    McapFile.write = counting
    try:
        path = tmp_path_factory.mktemp("reference") / "full"
        make_bag(path, steps=STEPS, flush_period=SLOW)
    finally:
        McapFile.write = real
    return records(read_bag(path)), count["writes"]


def write_failing(bag_dir, **kwargs) -> BagWriteError:
    with pytest.raises(BagWriteError) as caught:
        make_bag(bag_dir, steps=STEPS, flush_period=SLOW, **kwargs)
    return caught.value


def check_kept(bag_dir, error: BagWriteError, written: list) -> None:
    """The one line tells the truth about the bag, which holds the first messages written."""
    failure = error.failure
    line = str(error)
    assert line == failure.line() and "\n" not in line
    remedy = "(free space|check the disk)"
    assert re.fullmatch(rf"(no space left on device|input/output error) writing {re.escape(str(bag_dir))} "
                        rf"\(\d+\.\d s recorded, {failure.kept} messages kept(, bag closed; {remedy} before "
                        rf"recording again|; {remedy} and run: swarmgail bag recover {re.escape(str(bag_dir))})\)",
                        line), line
    assert not (bag_dir / RESERVE_FILE).exists() and not (bag_dir / (METADATA_FILE + ".tmp")).exists()
    bag = read_bag(bag_dir)
    assert records(bag) == written[:failure.kept]
    assert failure.lost >= 0 and failure.kept + failure.lost <= len(written)
    if bag.messages:
        assert f"{(bag.messages[-1].log_time - bag.messages[0].log_time) * 1e-9:.1f} s recorded" in line
    if failure.complete:
        assert bag.complete, bag.problems
        assert bag.metadata["message_count"] == failure.kept
        from mcap.reader import make_reader
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        with open(bag.file_path, "rb") as f:
            reader = make_reader(f)
            assert reader.get_summary().statistics.message_count == failure.kept
            assert sorted((c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()) == raw(bag)
        with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
            assert sorted((c.topic, t, bytes(data)) for c, t, data in reader.messages()) == raw(bag)
        return
    assert not bag.complete
    info = bag_info(bag_dir)
    assert info.recoverable and info.message_count == failure.kept
    assert f"restores {failure.kept} messages" in format_info(info)
    report = recover_bag(bag_dir)
    assert report.recovered and report.messages == failure.kept
    fixed = read_bag(bag_dir)
    assert fixed.complete, fixed.problems
    assert raw(fixed) == raw(bag)


@pytest.mark.parametrize("free", [150_000, 150_500, 175_000, 195_000])
def test_a_disk_filling_up_mid_recording_leaves_a_closed_bag_with_what_was_on_disk(tmp_path, monkeypatch, reference,
                                                                                   free):
    written, _ = reference
    disk = FullDisk(monkeypatch, free)
    error = write_failing(tmp_path / "full")
    assert disk.refused and error.failure.errno == errno.ENOSPC
    assert error.failure.complete  # the reserve held the space closing it needed
    assert 0 < error.failure.kept < len(written)
    check_kept(tmp_path / "full", error, written)


def test_a_reserve_that_cannot_grow_stops_the_writer_before_the_disk_is_full_and_nothing_is_lost(
        tmp_path, monkeypatch, reference):
    written, _ = reference
    real = McapFile.reserve

    def reserve(file, size):
        if file.committed > 30_000 and size > file.reserved:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(file, size)

    monkeypatch.setattr(writer, "RESERVE_STEP", 4096)  # the reserve grows every few chunks
    monkeypatch.setattr(McapFile, "reserve", reserve)
    error = write_failing(tmp_path / "nearly")
    failure = error.failure
    assert failure.complete and failure.lost == 0 and 0 < failure.kept < len(written)
    assert "bag closed; free space before recording again" in str(error)
    check_kept(tmp_path / "nearly", error, written)


def one_failing_write(monkeypatch, at: int, err: int = errno.EIO) -> None:
    """The ``at``-th write (from 1) of the MCAP file writes half of its bytes, then fails."""
    real, count = McapFile.write_some, {"n": 0}

    def write_some(file, data, offset):
        count["n"] += 1
        if count["n"] == at:
            real(file, data[: len(data) // 2], offset)
            raise OSError(err, os.strerror(err))
        return real(file, data, offset)

    monkeypatch.setattr(McapFile, "write_some", write_some)


CLOSE = ["last chunk", "its message indexes", "metadata record", "data end", "summary", "footer", "magic"]
"""The writes of :meth:`BagWriter.close`, in order."""


@pytest.mark.parametrize("point", ["first chunk", "message indexes of the first chunk", "a chunk mid-recording",
                                   "message indexes mid-recording", *(f"close: {w}" for w in CLOSE)])
def test_a_write_failing_at_any_point_closes_the_bag_with_what_was_written_before(tmp_path, monkeypatch, reference,
                                                                                  point):
    written, total = reference
    middle = total // 2 | 1  # writes: magic, header, then a chunk and its indexes by turns
    at = {"first chunk": 3, "message indexes of the first chunk": 4, "a chunk mid-recording": middle,
          "message indexes mid-recording": middle + 1,
          **{f"close: {w}": total - len(CLOSE) + 1 + k for k, w in enumerate(CLOSE)}}[point]
    one_failing_write(monkeypatch, at)
    error = write_failing(tmp_path / "eio")
    failure = error.failure
    assert failure.errno == errno.EIO and failure.complete, str(error)
    assert "check the disk before recording again" in str(error)
    if "message indexes" in point or (point.startswith("close") and CLOSE.index(point[7:]) >= 1):
        assert failure.lost == 0  # the chunk was on disk: its indexes are rebuilt, or the close redone
    if point.startswith("close") and CLOSE.index(point[7:]) >= 1:
        assert failure.kept == len(written)
    check_kept(tmp_path / "eio", error, written)


def test_a_flush_that_fails_keeps_the_chunks_before_it(tmp_path, monkeypatch, reference):
    written, total = reference
    one_failing_write(monkeypatch, total - len(CLOSE) + 1)  # the final flush's chunk
    with pytest.raises(BagWriteError) as caught:
        make_bag(tmp_path / "flush", steps=STEPS, flush_period=SLOW, close=False)
    failure = caught.value.failure
    assert failure.complete and failure.lost > 0 and failure.kept == len(written) - failure.lost
    check_kept(tmp_path / "flush", caught.value, written)


def test_a_summary_that_does_not_fit_leaves_every_chunk_readable_and_bag_info_says_what_recover_restores(
        tmp_path, monkeypatch, reference):
    written, _ = reference
    monkeypatch.setattr(McapFile, "reserve", lambda file, size: None)  # no reserve: nothing to close it in
    FullDisk(monkeypatch, 40_000)
    error = write_failing(tmp_path / "unclosed")
    failure = error.failure
    assert not failure.closed and not failure.metadata and failure.kept > 0
    assert str(error).endswith(f"; free space and run: swarmgail bag recover {tmp_path / 'unclosed'})")
    bag = read_bag(tmp_path / "unclosed")
    assert bag.metadata is None and not bag.scan.closed and bag.scan.truncated_at is None  # cut at a chunk's end
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    streamed = []
    with open(bag.file_path, "rb") as f:
        try:
            for _, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                streamed.append((channel.topic, message.log_time))
        except McapError:
            pass  # the file ends where the footer should be
    assert streamed == written[:failure.kept]
    monkeypatch.undo()  # space freed
    check_kept(tmp_path / "unclosed", error, written)


def test_metadata_that_does_not_fit_leaves_a_closed_mcap_and_no_partial_metadata(tmp_path, monkeypatch, reference):
    written, _ = reference
    FullDisk(monkeypatch, 10**9, metadata=False)
    error = write_failing(tmp_path / "nometa")
    failure = error.failure
    assert failure.closed and not failure.metadata and failure.kept == len(written) and failure.lost == 0
    assert "free space and run: swarmgail bag recover" in str(error)
    bag = read_bag(tmp_path / "nometa")
    assert bag.scan.closed and bag.scan.indexed and bag.metadata is None
    assert any("no metadata.yaml" in p for p in bag.problems)
    monkeypatch.undo()
    check_kept(tmp_path / "nometa", error, written)


def test_a_disk_too_full_to_start_refuses_in_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    FullDisk(monkeypatch, 30_000)
    with pytest.raises(BagError) as caught:
        make_bag(tmp_path / "none", steps=5)
    assert not isinstance(caught.value, BagWriteError)
    assert str(caught.value) == (f"{tmp_path / 'none'}: cannot write the bag file (no space left on device); "
                                 "nothing was recorded")
    assert not (tmp_path / "none").exists()


def test_recover_on_a_full_disk_changes_nothing_and_says_so(tmp_path, monkeypatch):
    writer = make_bag(tmp_path / "killed", steps=40, close=False)  # as a killed recorder leaves it
    before = writer.file_path.read_bytes()
    FullDisk(monkeypatch, 50_000)
    with pytest.raises(BagError) as caught:
        recover_bag(tmp_path / "killed")
    assert str(caught.value).startswith(f"{tmp_path / 'killed'}: cannot write the recovered copy beside it")
    assert "no space left on device" in str(caught.value) and "nothing was changed" in str(caught.value)
    assert writer.file_path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["killed"]
