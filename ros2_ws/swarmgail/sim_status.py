"""The orchestrator's own node: the live status line, and the latched ``/swarm/session`` record.

Subscribes ``/clock`` and ``/swarm/reward``; :meth:`SimStatus.line` is the simulated
time, the real-time factor over the last few seconds (simulated seconds per wall
second) and the latest reward with the running return. Publishes the session (see
:mod:`swarm_bags.session`) once, latched, so a recorder started later knows what
it records; its ``extra["orchestrator"]`` (host, pid, wall-clock start) tells two
``swarmgail sim`` runs in one domain apart.

Two simulators in one domain show in two ways: another orchestrator's session
(:attr:`SimStatus.others`), and ``/clock`` stepping backwards
(:attr:`SimStatus.clock_jump`; one simulator's clock never does), which also catches a
simulator started some other way. A killed process's stale discovery entry shows in
neither: it sends nothing.
"""
from __future__ import annotations

import dataclasses
import os
import socket
import time
from collections import deque

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32, String

from swarm_sim_node import topics
from swarm_bags.errors import BagError
from swarm_bags.recorder_node import SESSION_QOS
from swarm_bags.session import Session
from swarm_bags.topics import SESSION

RTF_WINDOW = 5.0
"""Wall seconds over which the real-time factor is measured."""
DOMAIN_CHECK = 10.0
"""With an unbounded simulator: wall seconds after start within which /clock stepping back makes
this run the newcomer (localhost discovery matches within about 3 s)."""


def orchestrator_identity() -> dict:
    """This process as a session records it: ``{"host", "pid", "started"}`` (wall-clock s)."""
    return {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time()}


def foreign_clock(ahead: float, elapsed: float, rate_factor: float) -> bool:
    """Whether the clock that ran ``ahead`` (s) cannot be our simulator's, ``elapsed`` wall s after our start.

    Ours started after us and runs at most ``rate_factor`` (plus a second's slack); an
    unbounded simulator could be anywhere, so then only a jump within ``DOMAIN_CHECK`` s of
    our start counts.
    """
    if rate_factor > 0:
        return ahead > rate_factor * (elapsed + 1.0)
    return elapsed < DOMAIN_CHECK


class SimStatus(Node):
    """Watches the clock and the reward of a running swarm; publishes its session."""

    def __init__(self, *, session: Session, **kwargs):
        super().__init__("swarmgail_sim", **kwargs)
        self.identity = orchestrator_identity()
        session = dataclasses.replace(session, extra={**session.extra, "orchestrator": self.identity})
        self.others: dict[tuple, dict] = {}
        """Other orchestrators' identities seen on the session topic, by (host, pid)."""
        self.sim_time: float | None = None
        """Latest /clock (s), None before the first."""
        self.clock_jump: tuple[float, float] | None = None
        """The first backward step of /clock seen, (from s, to s): two simulators publish it."""
        self.reward: float | None = None
        self.total_reward = 0.0
        self.rewards = 0
        self._samples: deque[tuple[float, float]] = deque()
        self.create_subscription(Clock, topics.CLOCK, self._on_clock,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.create_subscription(Float32, topics.REWARD, self._on_reward, 10)
        self.create_subscription(String, SESSION, self._on_session, SESSION_QOS)
        self._session_pub = self.create_publisher(String, SESSION, SESSION_QOS)
        self._session_pub.publish(String(data=session.to_json()))

    def _on_clock(self, msg: Clock) -> None:
        now = msg.clock.sec + msg.clock.nanosec * 1e-9
        if self.clock_jump is None and self.sim_time is not None and now < self.sim_time:
            self.clock_jump = (self.sim_time, now)
        self.sim_time = now

    def _on_session(self, msg: String) -> None:
        try:
            who = Session.from_json(msg.data).extra.get("orchestrator")
            key = (who["host"], who["pid"])
        except (BagError, KeyError, TypeError):  # not a session, or another tool's: nobody to tell apart
            return
        if who != self.identity:
            self.others[key] = who

    def domain_conflict(self, *, elapsed: float, rate_factor: float) -> tuple[str, bool] | None:
        """``(what was seen, whether this run is the newcomer)`` once a second simulator shows, else None.

        ``elapsed``: wall s since this run started; ``rate_factor``: its simulator's.
        Another orchestrator's session decides by start time; ``/clock`` stepping back, by
        :func:`foreign_clock`.
        """
        if self.others:
            seen = "another swarmgail sim ({})".format(", ".join(
                f"pid {o['pid']} on {o['host']}" for o in self.others.values()))
            return seen, any(o.get("started", float("inf")) <= self.identity["started"] for o in self.others.values())
        if self.clock_jump is not None:
            seen = "/clock went back from {:.1f} s to {:.1f} s: another simulator".format(*self.clock_jump)
            return seen, foreign_clock(self.clock_jump[0], elapsed, rate_factor)
        return None

    def _on_reward(self, msg: Float32) -> None:
        self.reward = msg.data
        self.total_reward += msg.data
        self.rewards += 1

    def real_time_factor(self) -> float | None:
        """Simulated seconds per wall second over the last ``RTF_WINDOW`` s (None until measurable)."""
        now = time.monotonic()
        if self.sim_time is not None:
            self._samples.append((now, self.sim_time))
        while len(self._samples) > 2 and now - self._samples[1][0] >= RTF_WINDOW:
            self._samples.popleft()
        if len(self._samples) < 2 or self._samples[-1][0] - self._samples[0][0] < 0.2:
            return None
        (w0, s0), (w1, s1) = self._samples[0], self._samples[-1]
        return (s1 - s0) / (w1 - w0)

    def line(self) -> str:
        """``sim 12.3 s | RTF 1.00 | reward 0.123 (return 4.56 over 12 steps)``."""
        if self.sim_time is None:
            return "waiting for /clock ..."
        rtf = self.real_time_factor()
        text = f"sim {self.sim_time:8.1f} s | RTF {'  -  ' if rtf is None else f'{rtf:5.2f}'}"
        if self.reward is None:
            return text + " | waiting for /swarm/reward ..."
        reward, total = self.reward + 0.0, self.total_reward + 0.0  # + 0.0: no "-0.000"
        return text + f" | reward {reward:8.3f} (return {total:.2f} over {self.rewards} steps)"
