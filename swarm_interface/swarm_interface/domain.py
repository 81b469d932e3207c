"""Who else runs in this ROS domain: the one detection of a busy domain that every starter uses.

Two simulators in one domain mix their ``/clock`` and robot topics, and a service call
(``/swarm_sim/pause``) reaches both. Signs of another system, by what it sends (a
killed process's stale discovery entry sends nothing):

* an orchestrator's latched ``/swarm/session`` whose ``orchestrator`` identity
  (host, pid, start time) is not ours (:func:`session_owner`);
* ``/clock`` stepping backwards (one simulator's clock never does: :class:`ClockWatch`);
* any ``/clock`` at all before we started a simulator of our own;
* a lock-step node's latched ``~/info`` under a name we are about to start.

and, for a starter that has not started anything yet, by the graph: a node already
serving a service we would call (``/swarm_sim/pause``), or a subscriber of a request
topic we would serve. :func:`survey_domain` looks for all of these for a few seconds
(localhost discovery takes about 3 s) and :func:`refuse_busy_domain` raises
:class:`DomainBusy` naming what it found. ``swarmgail sim`` watches during its run with
:class:`ClockWatch` and :func:`session_owner` (:mod:`swarmgail.sim_status`);
``swarmgail demo``, ``swarmgail record`` and the trainer's ``--launch-sim-nodes``
call :func:`refuse_busy_domain` before they start.
"""
from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Sequence

from swarm_interface.topics import CLOCK, SESSION

DISCOVERY_WAIT = 4.0
"""Wall seconds a survey listens: localhost discovery matches within about 3 s."""
DOMAIN_CHECK = 10.0
"""With an unbounded simulator: wall seconds after start within which /clock stepping back makes
this run the newcomer."""


class DomainBusy(RuntimeError):
    """Another system runs in this ROS domain; the message names it and how to pick another domain."""


def process_identity() -> dict:
    """This process as a session or a lock-step node's info records it: ``{"host", "pid", "started"}``."""
    return {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time()}


def session_owner(text: str) -> dict | None:
    """The ``orchestrator`` identity of a ``/swarm/session`` JSON text (a session extra), None if it has none."""
    try:
        who = json.loads(text).get("orchestrator")
        return who if isinstance(who, dict) and {"host", "pid"} <= set(who) else None
    except (ValueError, AttributeError):
        return None


def describe_owner(who: dict) -> str:
    return f"pid {who.get('pid')} on {who.get('host')}"


def is_newcomer(own: dict, others: Sequence[dict]) -> bool:
    """Whether ``own`` started after (or with) any of ``others`` (identities with ``started``)."""
    return any(o.get("started", float("inf")) <= own["started"] for o in others)


def foreign_clock(ahead: float, elapsed: float, rate_factor: float) -> bool:
    """Whether the clock that ran ``ahead`` (s) cannot be our simulator's, ``elapsed`` wall s after our start.

    Ours started after us and runs at most ``rate_factor`` (plus a second's slack); an
    unbounded simulator could be anywhere, so then only a jump within ``DOMAIN_CHECK`` s of
    our start counts.
    """
    if rate_factor > 0:
        return ahead > rate_factor * (elapsed + 1.0)
    return elapsed < DOMAIN_CHECK


class ClockWatch:
    """The latest ``/clock`` time and its first backward step (two simulators publish it)."""

    def __init__(self):
        self.now: float | None = None
        """Latest /clock (s), None before the first."""
        self.jump: tuple[float, float] | None = None
        """The first backward step seen, (from s, to s)."""

    def update(self, seconds: float) -> None:
        if self.jump is None and self.now is not None and seconds < self.now:
            self.jump = (self.now, seconds)
        self.now = seconds

    def describe_jump(self) -> str:
        return "/clock went back from {:.1f} s to {:.1f} s: another simulator".format(*self.jump)


def busy_message(found: Sequence[str], *, starting: str) -> str:
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    return (f"ROS_DOMAIN_ID={domain} is busy: {'; '.join(found)}. {starting} would mix its topics and services "
            f"with it. Stop it, or run in another domain: ROS_DOMAIN_ID=<0-101> (a process killed less than "
            f"20 s ago may still be listed until DDS notices)")


def survey_domain(*, services: Sequence[str] = (), request_topics: Sequence[str] = (),
                  info_topics: Sequence[str] = (), clock: bool = True, wait: float = DISCOVERY_WAIT) -> list[str]:
    """Listen to the domain for ``wait`` wall seconds; what of another system it shows (empty: none).

    Args:
        services: service names a starter would call; one already served is busy.
        request_topics: topics a starter would serve; one with a subscriber or publisher is busy.
        info_topics: latched std_msgs/String topics a starter's nodes would announce on; a
            message on them is busy.
        clock: whether a ``/clock`` message or a ``/swarm/session`` is busy.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    heard: dict[str, str] = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("swarmgail_domain_survey", context=context, start_parameter_services=False)
        if clock:
            def on_clock(msg) -> None:
                heard.setdefault(CLOCK, f"a simulator publishes {CLOCK} "
                                              f"(at {msg.clock.sec + msg.clock.nanosec * 1e-9:.1f} s)")

            def on_session(msg) -> None:
                who = session_owner(msg.data)
                heard.setdefault(SESSION, f"swarmgail {describe_owner(who)} publishes {SESSION}"
                                 if who else f"something publishes {SESSION}")
            node.create_subscription(Clock, CLOCK, on_clock, QoSProfile(depth=1,
                                     reliability=ReliabilityPolicy.BEST_EFFORT))
            node.create_subscription(String, SESSION, on_session, latched)
        for topic in info_topics:
            node.create_subscription(String, topic, lambda m, t=topic: heard.setdefault(
                t, f"a node announces itself on {t}"), latched)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        found = list(heard.values())
        served = {name for name, _ in node.get_service_names_and_types()}
        found += [f"a node already serves {s}" for s in services if s in served]
        for topic in request_topics:
            if node.count_subscribers(topic) or node.count_publishers(topic):
                found.append(f"a node already uses {topic}")
        executor.remove_node(node)
        node.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=context)


def refuse_busy_domain(*, starting: str, **survey) -> None:
    """Raise :class:`DomainBusy` if :func:`survey_domain` (with ``survey``'s arguments) finds anything."""
    found = survey_domain(**survey)
    if found:
        raise DomainBusy(busy_message(found, starting=starting))
