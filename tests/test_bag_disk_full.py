"""Recording onto a full disk, against a running simulator node: one line, exit 1, a closed bag, the sim goes on.

The simulator (``swarm_sim_node``, 2 robots, 4 times real time) runs as its own process for the whole
module, watched by a probe node. The recorders: ``swarmgail record`` in this process with an
injected full disk (:func:`disk_full_after`: once the recorder has handed the writer K messages,
every write of the MCAP file fails with ENOSPC, after writing part of its bytes, for as long as
the writer holds its disk reserve: a disk that filled up while the reserve held back the space
to close the bag); ``swarmgail record`` as a process writing onto a real 256 KiB tmpfs (mounted
in a private mount namespace with ``unshare -m``; skipped where that is not allowed); and a
browser-tool recording (:class:`swarm_ui.recording.PageRecording`) in a UI-like node of this
process. Each time: exactly one line names the bag, the seconds and messages kept and what to
do; the bag reads back with that many messages, the session first; the simulator (and the
UI-like node) keep running. The writer's behaviour at each failure point is tested without
DDS in ``swarm_bags/test/test_bag_write_errors.py``.
"""
from __future__ import annotations

import errno
import os
import re
import shutil
import subprocess
import sys

import pytest
from ros_system import SIM, Probe, arena_path, running_nodes, wait_until
from rosgraph_msgs.msg import Clock

from swarm_bags import metadata as metadata_module
from swarm_bags.info import bag_info
from swarm_bags.reader import read_bag
from swarm_bags.writer import RESERVE_FILE, BagWriter, McapFile
from swarmgail.cli import main as cli

pytestmark = pytest.mark.ros

LINE = (r"no space left on device writing {bag} \((?P<seconds>\d+\.\d) s recorded, (?P<kept>\d+) messages kept"
        r"(?P<rest>, bag closed; free space before recording again"
        r"|; free space and run: swarmgail bag recover {bag})\)")
"""The one line of a recording stopped by a full disk (``WriteFailure.line``)."""


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    params = {"swarm_sim": {"robots": 2, "arena_file": arena_path("foraging"), "seed": 3, "rate_factor": 4.0}}
    with running_nodes([SIM], params, tmp_path_factory.mktemp("sim")) as supervisor:
        probe = Probe("disk_full_probe")
        try:
            probe.record("/clock", Clock)
            wait_until(lambda: len(probe.received("/clock")) > 5, 60, "the simulator's /clock")
            yield probe, supervisor
        finally:
            probe.close()


def still_publishing(sim) -> None:
    probe, supervisor = sim
    seen = len(probe.received("/clock"))
    wait_until(lambda: len(probe.received("/clock")) > seen + 10, 30, "/clock after the recording stopped")
    assert supervisor.exited() is None


def disk_full_after(monkeypatch, messages: int) -> dict:
    """Fill the disk once ``messages`` messages were given to any BagWriter (see the module docstring)."""
    state = {"given": 0, "refused": 0}
    real_write, real_some = BagWriter.write, McapFile.write_some

    def write(writer, *args, **kwargs):
        state["given"] += 1
        return real_write(writer, *args, **kwargs)

    def write_some(file, data, offset):
        if file.reserved and state["given"] >= messages:
            state["refused"] += 1
            real_some(file, data[: len(data) // 2], offset)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_some(file, data, offset)

    monkeypatch.setattr(BagWriter, "write", write)
    monkeypatch.setattr(McapFile, "write_some", write_some)
    return state


def check_bag(bag_dir, match: re.Match) -> None:
    """The bag holds what the line says, the session first, and nothing is left beside it."""
    kept = int(match["kept"])
    bag = read_bag(bag_dir)
    assert len(bag.messages) == kept and kept > 0
    assert bag.messages[0].topic == "/swarm/session" and bag.session.mission == "foraging"
    assert f"{(bag.messages[-1].log_time - bag.messages[0].log_time) * 1e-9:.1f}" == match["seconds"]
    assert not (bag_dir / RESERVE_FILE).exists()
    if "bag closed" in match["rest"]:
        assert bag.complete, bag.problems
        assert bag.metadata["message_count"] == kept
    else:
        assert bag_info(bag_dir).recoverable


def test_swarmgail_record_onto_a_full_disk_stops_with_one_line_exit_1_and_a_closed_bag(sim, tmp_path, monkeypatch,
                                                                                       capfd):
    disk = disk_full_after(monkeypatch, 400)
    out = tmp_path / "full"
    code = cli(["record", "--out", str(out), "--mission", "foraging", "--robots", "2", "--session-timeout", "1",
                "--progress-period", "0.5"])
    stdout, stderr = capfd.readouterr()
    assert code == 1, stderr
    assert disk["refused"] and disk["given"] >= 400
    assert "Traceback" not in stderr and "wrote" not in stdout
    errors = [line for line in stderr.splitlines() if "error" in line.lower() or "space" in line]
    assert len(errors) == 1, stderr
    assert stderr.strip().splitlines()[-1] == errors[0]
    match = re.fullmatch("error: recording stopped: " + LINE.format(bag=re.escape(str(out))), errors[0])
    assert match and "bag closed" in match["rest"], errors[0]
    assert 0 < int(match["kept"]) < disk["given"]  # the chunk whose write failed is lost, nothing after it is taken
    check_bag(out, match)
    still_publishing(sim)


def test_swarmgail_record_on_a_small_file_system(sim, tmp_path):
    """A real 256 KiB tmpfs, in a private mount namespace, fills up under ``swarmgail record``."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) to mount a small file system in a private namespace")
    mnt, copy = tmp_path / "small", tmp_path / "copy"
    mnt.mkdir()
    script = ('mount -t tmpfs -o size=256k tmpfs "$0" || exit 97; '
              '"$1" -m swarmgail.cli record --out "$0/bag" --mission foraging --robots 2 --session-timeout 1; '
              'rc=$?; df -k "$0" | tail -1 >&2; cp -a "$0/bag" "$2"; exit $rc')
    result = subprocess.run(["unshare", "-m", "sh", "-c", script, str(mnt), sys.executable, str(copy)],
                            capture_output=True, text=True, timeout=300)
    if result.returncode == 97 or (result.returncode != 1 and "unshare:" in result.stderr):
        pytest.skip(f"cannot mount a tmpfs here: {result.stderr.strip()[-200:]}")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    errors = [line for line in lines if "error" in line.lower() or "space" in line]
    assert len(errors) == 1 and errors[0] == lines[-2], result.stderr  # the last line is df's
    match = re.fullmatch("error: recording stopped: " + LINE.format(bag=re.escape(str(mnt / "bag"))), errors[0])
    assert match, errors[0]
    check_bag(copy, match)
    still_publishing(sim)


def test_a_page_recording_onto_a_full_disk_reports_the_line_and_its_node_keeps_running(sim, tmp_path, monkeypatch):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from swarm_bags.session import Session, read_arena_file
    from swarm_interface.workspace import ARENA_DIR
    from swarm_ui.actions import ActionError
    from swarm_ui.recording import PageRecording

    context = Context()
    rclpy.init(context=context)
    try:
        node = Node("disk_full_ui", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        session = Session(mission="foraging", arena=read_arena_file(ARENA_DIR / "foraging.json"), n_robots=2,
                          clock="sim", source="ui")
        recording = PageRecording(node, session=lambda: session)
        looks: list[str | None] = []
        node.create_timer(0.05, lambda: looks.append(recording.check()))

        def spin_until(condition, timeout: float, what: str) -> None:
            wait_until(lambda: executor.spin_once(timeout_sec=0.02) or condition(), timeout, what)

        disk_full_after(monkeypatch, 300)
        recording.start(tmp_path / "page", "page")
        spin_until(lambda: any(looks), 60, "the recording to stop on the full disk")
        error = next(look for look in looks if look)
        match = re.fullmatch(LINE.format(bag=re.escape(str(tmp_path / "page"))), error)
        assert match and "bag closed" in match["rest"], error
        assert recording.status is None and recording.recorder is None  # the page shows "not recording"
        check_bag(tmp_path / "page", match)
        seen = len(looks)
        spin_until(lambda: len(looks) > seen + 10, 10, "the UI node's timer after the failure")

        # a close that cannot write metadata.yaml: stop answers with the line
        monkeypatch.undo()
        monkeypatch.setattr(metadata_module, "write_synced", lambda path, data: (_ for _ in ()).throw(
            OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))))
        recording.start(tmp_path / "stopped", "stopped")
        spin_until(lambda: recording.status is not None and recording.status["state"] == "recording", 30,
                   "the second recording to start")
        outcome: dict = {}

        async def stop() -> None:
            try:
                outcome["info"] = await recording.stop()
            except ActionError as exc:  # what the page's record_stop is answered with
                outcome["error"] = str(exc)

        executor.create_task(stop)
        spin_until(lambda: outcome, 30, "the stop")
        stopped = outcome.get("error", "")
        assert re.fullmatch(r"recording: " + LINE.format(bag=re.escape(str(tmp_path / "stopped"))), stopped)
        assert "swarmgail bag recover" in stopped
        assert not (tmp_path / "stopped" / "metadata.yaml").exists()
        assert bag_info(tmp_path / "stopped").recoverable
        still_publishing(sim)
        executor.remove_node(node)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
