"""Recording a crowd while the recorder is starved: nothing missing, every message logged at its own time.

The faults are injected deterministically:

* over real DDS, the recorder process is frozen (SIGSTOP) for :data:`FREEZE` s in the middle
  of a recording of the simulator node; the simulator's publishers must keep enough history
  for the reliable protocol to hand over everything published meanwhile, so the bag must
  hold every stamped odometry and pose message of the window;
* in-process, a recorder node is handed messages late and out of order (as a process
  that fell behind takes them): their log times must still be the simulated time at
  their reception, which here equals their header stamps (the stamping alone is tested
  without DDS in ``swarm_bags/test/test_timebase.py``).

Judged by the bag's stamps and counts, never by wall time. The losses and lags these
faults once caused are in ``benchmarks/README.md`` (the measurements behind the interface's
and the recorder's design).
"""
from __future__ import annotations

import json
import signal
import time
from contextlib import contextmanager

import pytest
import rclpy
from bag_testing import ShmGuard, stop, swarmgail, wait_for
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from ros_system import SIM, arena_path, running_nodes
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from swarm_bags.reader import read_bag
from swarm_bags.recorder_node import READERS_PER_PARTICIPANT, BagRecorder
from swarm_bags.session import Session
from swarm_bags.stamps import header_stamp_ns, stamp_report
from swarm_interface import topics as T

ROBOTS = 20
FREEZE = 2.5
"""Seconds (wall) the recorder is frozen: more than a second of the simulator's publishing."""


@pytest.mark.ros
def test_a_frozen_recorder_loses_no_stamped_message(tmp_path):
    guard = ShmGuard()
    params = {"swarm_sim": {"robots": ROBOTS, "arena_file": arena_path("crowd"), "rate_factor": 1.0}}
    bag_dir = tmp_path / "bag"
    with running_nodes([SIM], params, tmp_path / "logs"):
        rec = swarmgail(["record", "--out", str(bag_dir), "--duration", "8", "--mission", "standing_still",
                         "--arena", arena_path("crowd"), "--robots", str(ROBOTS), "--session-timeout", "0.5"],
                        log_dir=tmp_path, name="recorder")
        try:
            guard.note(rec.pid)
            wait_for(lambda: bag_dir.exists() or rec.poll() is not None, timeout=60, what="the recording to start")
            time.sleep(2.0)
            rec.send_signal(signal.SIGSTOP)
            time.sleep(FREEZE)
            rec.send_signal(signal.SIGCONT)
            assert rec.wait(120) == 0, (tmp_path / "recorder.err").read_text()
        finally:
            if rec.poll() is None:
                rec.send_signal(signal.SIGCONT)
                stop(rec, signal.SIGINT)
    guard.cleanup()
    bag = read_bag(bag_dir)
    report = stamp_report(bag)
    assert report.topics == 2 * ROBOTS and report.period == pytest.approx(0.1)
    assert report.window[1] - report.window[0] >= 6.0  # the freeze lies inside the window
    assert report.missing == 0 and report.duplicates == 0, report
    for m in bag.messages:  # never logged before the time it was made
        if m.topic in T.interface_topics(ROBOTS) and m.msgtype in ("nav_msgs/msg/Odometry",
                                                                   "geometry_msgs/msg/PoseStamped"):
            assert m.log_time >= header_stamp_ns(m.data)


def _clock(t_ns: int) -> bytes:
    return serialize_message(Clock(clock=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)))


def _odom(t_ns: int) -> bytes:
    m = Odometry()
    m.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    return serialize_message(m)


@contextmanager
def session_recorder(out, *, source: str, clock: str, robots: int = 1):
    """A :class:`BagRecorder` of a sim-time session of ``robots`` robots from ``source``, in a context of its
    own."""
    session = Session(mission="standing_still", arena={"version": 1, "mission": "standing_still"}, n_robots=robots,
                      control_period=1.0, seed=0, clock="sim", source=source, duration=None)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        rec = BagRecorder(out=out, session=session, clock=clock, context=context)
        try:
            yield rec
        finally:
            rec.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_messages_taken_late_and_out_of_order_are_logged_at_their_reception_time(tmp_path):
    """DDS received step k's /clock, then robot 0's odometry and bumper, 1 ms apart, for 30 steps;
    the recorder takes them late: all odometry first, then the clock, then the bumpers."""
    with session_recorder(tmp_path / "bag", source="test", clock="sim") as rec:
        wall0, step = 1_700_000_000 * 10**9, 100_000_000
        odom, bumper = T.robot_topic("odom", 0), T.robot_topic("bumper", 0)
        rec._stamped.add(odom)
        for topic, msgtype in ((T.CLOCK, T.SWARM_TOPICS[T.CLOCK]), (odom, T.ROBOT_TYPES["odom"]),
                               (bumper, T.ROBOT_TYPES["bumper"])):
            rec._topic_info[topic] = (msgtype, [])
        rec._on_message(T.CLOCK, _clock(0), {"received_timestamp": wall0 - 1, "source_timestamp": 0})
        rec._maybe_start()
        assert rec.started
        arrivals = {k: wall0 + k * 7 * step for k in range(1, 31)}  # the sim ran at 1/7 real time
        late = [(odom, _odom(k * step), arrivals[k] + 1_000_000) for k in arrivals]
        late += [(T.CLOCK, _clock(k * step), arrivals[k]) for k in arrivals]
        late += [(bumper, serialize_message(Bool(data=bool(k % 2))), arrivals[k] + 2_000_000) for k in arrivals]
        for topic, data, received in late:
            rec._on_message(topic, data, {"received_timestamp": received, "source_timestamp": received})
        rec.close()
    bag = read_bag(tmp_path / "bag")
    times = {t: [m.log_time for m in bag.messages if m.topic == t] for t in (T.CLOCK, odom, bumper)}
    expected = [k * step for k in range(1, 31)]
    assert sorted(times[odom]) == expected
    assert sorted(times[bumper]) == expected
    assert sorted(times[T.CLOCK]) == [0, *expected]
    assert json.loads(bag.messages[0].decode().data)["mission"] == "standing_still"


def test_a_recorder_of_100_robots_spreads_its_topics_over_participants_of_100(tmp_path):
    """The recorded topics' readers are spread over DDS participants of READERS_PER_PARTICIPANT each."""
    with session_recorder(tmp_path / "small", source="sim", clock="sim") as rec:
        assert rec.tap.participants == 1
    with session_recorder(tmp_path / "crowd", source="sim", clock="sim", robots=100) as rec:
        wanted = len(rec.missing_topics())
        assert wanted > 500 and rec.tap.participants == -(-wanted // READERS_PER_PARTICIPANT)
