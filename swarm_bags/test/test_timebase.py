"""The recorder's time base without DDS: simulated-time stamps from reception times, and the choice of clock.

Reception times are wall ns as DDS takes them; the messages are handed to the stamper
in the order a recorder that fell behind takes them, which need not be reception order.
"""
from __future__ import annotations

import pytest

from swarm_bags.timebase import CLOCK_WAIT, SESSION_CLOCK_WAIT, SimTimeStamper, choose_clock

MS = 1_000_000


def test_messages_taken_late_and_out_of_order_are_stamped_at_their_reception_time():
    """DDS received step k's /clock, then robot 0's odometry and bumper, 1 ms apart, for 30 steps;
    they are taken late: all odometry first, then the clock, then the bumpers."""
    sim: SimTimeStamper[str] = SimTimeStamper()
    wall0, step = 1_700_000_000 * 10**9, 100_000_000
    out = sim.note_clock(wall0 - 1, 0) + sim.take("clock 0", wall0 - 1, 0)
    sim.start_ns = 0
    arrivals = {k: wall0 + k * 7 * step for k in range(1, 31)}  # the sim ran at 1/7 real time
    for k, at in arrivals.items():
        out += sim.note_stamp(at + MS, k * step) + sim.take(f"odom {k}", at + MS, k * step)
    for k, at in arrivals.items():
        out += sim.note_clock(at, k * step) + sim.take(f"clock {k}", at, k * step)
    for k, at in arrivals.items():
        out += sim.take(f"bumper {k}", at + 2 * MS, None)
    assert sim.waiting == 1  # the last bumper: received after every mark
    out += sim.release()
    stamps = dict(out)
    assert len(stamps) == len(out) == 91
    for k in arrivals:
        assert stamps[f"odom {k}"] == stamps[f"clock {k}"] == stamps[f"bumper {k}"] == k * step
    assert sim.first_clock == 0 and sim.latest_clock == 30 * step


def test_a_message_without_a_stamp_waits_for_the_next_mark_and_takes_the_one_before_it():
    sim: SimTimeStamper[str] = SimTimeStamper()
    sim.note_clock(100, 1_000)
    assert sim.take("a", 150, None) == [] and sim.waiting == 1
    assert sim.take("b", 160, None) == []
    assert sim.note_stamp(155, 1_500) == [("a", 1_000)]  # a mark received after a: a is settled
    assert sim.note_clock(300, 3_000) == [("b", 1_500)]
    assert sim.take("c", 250, None) == [("c", 1_500)]  # received before the newest mark: stamped at once
    assert sim.waiting == 0


def test_a_waiting_message_expires_after_the_wait():
    sim: SimTimeStamper[str] = SimTimeStamper(wait=1.0)
    sim.note_clock(100, 1_000)
    sim.take("a", 150, None)
    assert sim.expire(150 + 10**9) == []  # waited exactly the wait: not yet
    assert sim.expire(151 + 10**9) == [("a", 1_000)]
    assert sim.expire(10**12) == []


def test_stamps_are_never_below_the_own_stamp_nor_the_start():
    sim: SimTimeStamper[str] = SimTimeStamper()
    sim.note_clock(100, 1_000)
    assert sim.take("ahead", 90, 5_000) == [("ahead", 5_000)]  # its own header stamp is later than the clock
    sim.start_ns = 2_000
    assert sim.take("early", 120, 0) == [("early", 2_000)]
    assert sim.stamp(120) == 2_000


def test_marks_received_before_the_newest_are_ignored_and_the_clock_never_goes_back():
    sim: SimTimeStamper[str] = SimTimeStamper()
    sim.note_clock(100, 1_000)
    sim.note_stamp(200, 2_000)
    sim.note_stamp(150, 9_000)  # taken late, received before the newest mark: no mark
    assert sim.clock_at(160) == 1_000
    sim.note_stamp(300, 1_500)  # an older header stamp received later: the clock stays
    assert sim.clock_at(310) == 2_000 and sim.latest_clock == 1_000


def test_before_every_mark_the_first_clock_else_the_start_is_taken():
    sim: SimTimeStamper[str] = SimTimeStamper(marks=2)
    assert sim.clock_at(5) is None
    sim.start_ns = 700
    assert sim.clock_at(5) == 700
    sim.note_stamp(100, 800)  # a header stamp is a mark, not a /clock value
    assert sim.clock_at(5) == 700
    sim.note_clock(200, 1_000)
    sim.note_clock(300, 2_000)  # only the 2 newest marks are kept
    sim.note_clock(400, 3_000)
    assert sim.first_clock == 1_000
    assert sim.clock_at(250) == 1_000  # received before every kept mark: the first /clock value
    assert sim.clock_at(350) == 2_000 and sim.clock_at(450) == 3_000


def test_beyond_the_wait_limit_the_oldest_waiting_message_is_stamped_at_once():
    sim: SimTimeStamper[str] = SimTimeStamper(wait_limit=2)
    sim.note_clock(100, 1_000)
    assert sim.take("a", 110, None) == [] and sim.take("b", 120, None) == []
    assert sim.take("c", 130, None) == [("a", 1_000)]
    assert sim.waiting == 2 and [item for item, _ in sim.release()] == ["b", "c"]


def never() -> bool:
    raise AssertionError("the graph was asked for /clock publishers where the answer does not matter")


def decide(mode, session_clock="sim", source="sim", *, seen=False, waited=0.0, published=never):
    return choose_clock(mode, session_clock=session_clock, session_source=source, clock_seen=seen, waited=waited,
                        clock_published=published)


@pytest.mark.parametrize("mode,session_clock,source", [("wall", "sim", "sim"), ("wall", "sim", "record"),
                                                       ("auto", "wall", "sim"), ("wall", "wall", "record")])
def test_wall_time_when_asked_or_when_an_orchestrators_session_says_so(mode, session_clock, source):
    assert decide(mode, session_clock, source, seen=True) == ("wall", None)


@pytest.mark.parametrize("mode,session_clock,source", [("sim", "sim", "sim"), ("auto", "sim", "sim"),
                                                       ("auto", "wall", "record"), ("auto", "sim", "record")])
def test_sim_time_once_a_clock_message_came(mode, session_clock, source):
    assert decide(mode, session_clock, source, seen=True) == ("sim", None)


def test_sim_waits_for_the_clock_while_it_is_published_and_fails_without_a_publisher():
    assert decide("sim", waited=0.0) == (None, None)
    assert decide("sim", waited=CLOCK_WAIT, published=lambda: True) == (None, None)
    clock, error = decide("sim", waited=CLOCK_WAIT, published=lambda: False)
    assert clock is None and "no /clock is published" in error


def test_auto_waits_for_the_clock_of_a_simulations_session():
    """An orchestrator's session says sim time: "auto" does not fall back to wall time when no /clock
    has come within CLOCK_WAIT (discovery may take longer), and gives up after SESSION_CLOCK_WAIT."""
    assert decide("auto", waited=CLOCK_WAIT) == (None, None)
    clock, error = decide("auto", waited=SESSION_CLOCK_WAIT)
    assert clock is None and "no /clock arrived within 30 s" in error


@pytest.mark.parametrize("session_clock", ["sim", "wall"])
def test_auto_of_its_own_session_takes_wall_time_after_the_wait_unless_a_clock_is_published(session_clock):
    assert decide("auto", session_clock, "record", waited=0.0) == (None, None)
    assert decide("auto", session_clock, "record", waited=CLOCK_WAIT, published=lambda: True) == (None, None)
    assert decide("auto", session_clock, "record", waited=CLOCK_WAIT, published=lambda: False) == ("wall", None)
