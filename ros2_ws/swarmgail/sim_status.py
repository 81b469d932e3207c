"""The orchestrator's own node: the live status line, and the latched ``/swarm/session`` record.

Subscribes ``/clock`` and ``/swarm/reward``; :meth:`SimStatus.line` is the simulated
time, the real-time factor over the last few seconds (simulated seconds per wall
second) and the latest reward with the running return, or ``PAUSED`` once ``/clock`` has
not advanced for :data:`PAUSED_AFTER` wall seconds (the simulator is paused, or stalled).
Publishes the session (see :mod:`swarm_bags.session`) once, latched, so a recorder
started later knows what it records; its ``extra["orchestrator"]`` (host, pid,
wall-clock start) tells two ``swarmgail sim`` runs in one domain apart.

Two simulators in one domain show in two ways (:mod:`swarm_interface.domain`, the one
detection every starter uses): another orchestrator's session (:attr:`SimStatus.others`),
and ``/clock`` stepping backwards (:attr:`SimStatus.clock`), which also catches a
simulator started some other way.
"""
from __future__ import annotations

import dataclasses
import time
from collections import deque

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32, String

from swarm_bags.recorder_node import SESSION_QOS
from swarm_bags.session import Session
from swarm_interface import topics
from swarm_interface.domain import (
    DOMAIN_CHECK,
    ClockWatch,
    describe_owner,
    foreign_clock,
    is_newcomer,
    process_identity,
    session_owner,
)
from swarm_interface.topics import SESSION

__all__ = ["DOMAIN_CHECK", "PAUSED_AFTER", "RTF_WINDOW", "SimStatus", "foreign_clock"]

RTF_WINDOW = 5.0
"""Wall seconds over which the real-time factor is measured."""
PAUSED_AFTER = 2.0
"""Wall seconds without a /clock advance after which the status line says PAUSED."""


class SimStatus(Node):
    """Watches the clock and the reward of a running swarm; publishes its session."""

    def __init__(self, *, session: Session, **kwargs):
        super().__init__("swarmgail_sim", **kwargs)
        self.identity = process_identity()
        session = dataclasses.replace(session, extra={**session.extra, "orchestrator": self.identity})
        self.others: dict[tuple, dict] = {}
        """Other orchestrators' identities seen on the session topic, by (host, pid)."""
        self.clock = ClockWatch()
        self._clock_advanced: float | None = None
        """Wall (monotonic) time /clock last advanced."""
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

    @property
    def sim_time(self) -> float | None:
        """Latest /clock (s), None before the first."""
        return self.clock.now

    def _on_clock(self, msg: Clock) -> None:
        now = msg.clock.sec + msg.clock.nanosec * 1e-9
        if self.clock.now is None or now != self.clock.now:
            self._clock_advanced = time.monotonic()
        self.clock.update(now)

    def _on_session(self, msg: String) -> None:
        who = session_owner(msg.data)
        if who is not None and who != self.identity:  # without an owner: another tool's, nobody to tell apart
            self.others[(who["host"], who["pid"])] = who

    def domain_conflict(self, *, elapsed: float, rate_factor: float) -> tuple[str, bool] | None:
        """``(what was seen, whether this run is the newcomer)`` once a second simulator shows, else None.

        ``elapsed``: wall s since this run started; ``rate_factor``: its simulator's.
        Another orchestrator's session decides by start time; ``/clock`` stepping back, by
        :func:`foreign_clock`.
        """
        if self.others:
            seen = "another swarmgail sim ({})".format(", ".join(describe_owner(o) for o in self.others.values()))
            return seen, is_newcomer(self.identity, list(self.others.values()))
        if self.clock.jump is not None:
            return self.clock.describe_jump(), foreign_clock(self.clock.jump[0], elapsed, rate_factor)
        return None

    def paused_for(self, now: float | None = None) -> float | None:
        """Wall seconds /clock has stood still, once that is at least :data:`PAUSED_AFTER`; else None."""
        if self._clock_advanced is None:
            return None
        still = (time.monotonic() if now is None else now) - self._clock_advanced
        return still if still >= PAUSED_AFTER else None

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
        paused = self.paused_for()
        if paused is not None:
            text += f" | PAUSED (clock still for {paused:.0f} s; ros2 service call /swarm_sim/resume resumes)"
        if self.reward is None:
            return text + " | waiting for /swarm/reward ..."
        reward, total = self.reward + 0.0, self.total_reward + 0.0  # + 0.0: no "-0.000"
        return text + f" | reward {reward:8.3f} (return {total:.2f} over {self.rewards} steps)"
