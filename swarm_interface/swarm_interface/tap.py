"""Raw subscriptions read in batches, outside the executor: for a node that takes many topics.

rclpy's executor handles one message per callback and spends several times the cost of a small
callback on doing so; a node with a subscription per robot at 100 robots and 10 Hz receives
thousands of messages a second. A :class:`Tap` holds such subscriptions on a second node of the
same context that no executor spins; :meth:`Tap.drain` waits on them once and takes every queued
message of every ready one, calling its callback with the raw CDR bytes.

Two ways to use one: a node that acts on a timer takes its inputs there, with ``drain()``
(no wait) at the start of each step (the simulator's cmd_vel, the behaviours node's
bumpers); a node that records everything alternates ``executor.spin_once(timeout_sec=0)``
(its timers, services and other subscriptions) with ``tap.drain(timeout)``:
:func:`spin_once_with_tap` (the recorder). The aggregator keeps the executor: it publishes a
tick's features as soon as the tick's last message arrives.
Each topic's messages keep their order; one thread runs everything, so a callback never
runs concurrently with another.

Participants: ``Tap(owner, readers_per_participant=100)`` puts each further 100 subscriptions in
a DDS participant of their own, because FastDDS matches every received sample against every
reader of the receiving participant.

QoS events: a tapped subscription has no event handlers (rmw_fastrtps wakes a wait on a
subscription's events whenever the subscription holds unread data, so the owner's executor would
spin without pause between two drains). Instead, ``subscribe(..., check_qos=True)`` has the owner
look at the topic's publishers every :data:`QOS_CHECK_PERIOD` seconds and log, once per publisher,
the warning rclpy's default handler gives for one whose QoS cannot serve the subscription.

Why, in figures: ``benchmarks/README.md``, "Measurements behind the interface's design".
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSCompatibility, QoSProfile, qos_check_compatible

QOS_CHECK_PERIOD = 2.0
"""How often (s, the owner's clock) a tap looks for publishers with an incompatible QoS."""


class _Participant:
    """A tap node and the subscriptions it holds, with the wait set reused for them."""

    def __init__(self, node: Node, context, own_context: bool):
        self.node, self.context, self.own_context = node, context, own_context
        self.readers: dict[int, tuple[Any, Any, Callable, bool]] = {}
        """By subscription handle pointer, in subscription order: (handle, message type, callback, with_info)."""
        self.wait_set = None

    def wait(self, timeout: float) -> list[int]:
        """Handle pointers of the subscriptions with data after waiting up to ``timeout`` s for one."""
        with self.context.handle:
            if self.wait_set is None:
                self.wait_set = _rclpy.WaitSet(len(self.readers), 0, 0, 0, 0, 0, self.context.handle)
            self.wait_set.clear_entities()
            for handle, *_ in self.readers.values():
                self.wait_set.add_subscription(handle)
            self.wait_set.wait(int(timeout * 1e9))
            return self.wait_set.get_ready_entities("subscription")

    def take(self, ready: list[int]) -> int:
        n = 0
        for pointer in ready:
            handle, msg_type, callback, with_info = self.readers[pointer]
            while (taken := handle.take_message(msg_type, True)) is not None:
                if with_info:
                    callback(*taken)
                else:
                    callback(taken[0])
                n += 1
        return n

    def destroy(self) -> None:
        self.readers, self.wait_set = {}, None
        self.node.destroy_node()
        if self.own_context:
            self.context.try_shutdown()  # not rclpy.try_shutdown: the owner's shutdown holds its lock


class Tap:
    """Raw subscriptions of ``owner``'s context, taken in batches by :meth:`drain`.

    Args:
        owner: the node the subscriptions serve (the tap node is named ``<owner>_tap``).
        readers_per_participant: with a number, each further that many subscriptions go to
            a new DDS participant (an rclpy context of the owner's domain, node
            ``<owner>_tap_<k>``); None keeps them all in the owner's. See the module docstring.
    """

    def __init__(self, owner: Node, *, readers_per_participant: int | None = None):
        if readers_per_participant is not None and readers_per_participant < 1:
            raise ValueError(f"readers_per_participant must be >= 1 or None, got {readers_per_participant}")
        self.context = owner.context
        self.owner = owner
        self.readers_per_participant = readers_per_participant
        self._participants = [_Participant(Node(f"{owner.get_name()}_tap", context=self.context), self.context, False)]
        self._checked: list[Any] = []
        """Subscriptions whose publishers :meth:`check_qos` looks at."""
        self._publishers_seen: set[bytes] = set()
        self._check_timer = None

    @property
    def node(self) -> Node:
        """The tap node in the owner's context."""
        return self._participants[0].node

    @property
    def subscriptions(self) -> int:
        """How many subscriptions the tap holds."""
        return sum(len(p.readers) for p in self._participants)

    @property
    def participants(self) -> int:
        """How many DDS participants hold the subscriptions."""
        return len(self._participants)

    def reserve(self, subscriptions: int) -> None:
        """Create now the participants ``subscriptions`` subscriptions will need, so that none joins the
        domain while messages already flow to the others (a participant joining under load made the
        simulator's messages to the tap's first extra participant overflow its port: late messages)."""
        if self.readers_per_participant is not None:
            while len(self._participants) * self.readers_per_participant < subscriptions:
                context = rclpy.Context()
                rclpy.init(context=context, domain_id=self.context.get_domain_id())
                node = Node(f"{self.owner.get_name()}_tap_{len(self._participants)}", context=context)
                self._participants.append(_Participant(node, context, True))

    @property
    def next_node(self) -> Node:
        """The tap node whose participant the next subscription goes to.

        A subscriber that waits for a topic's publishers (the recorder) asks this node's graph: a
        participant that has not yet discovered a publisher drops the publisher's first messages
        and has them resent after a heartbeat (messages recorded up to 2 s late when five new
        participants subscribed at once)."""
        return self._next_participant().node

    def _next_participant(self) -> _Participant:
        if self.readers_per_participant is None:
            return self._participants[0]
        held = self.subscriptions
        self.reserve(held + 1)
        return self._participants[held // self.readers_per_participant]

    def subscribe(self, msg_type, topic: str, callback: Callable, qos: QoSProfile | int, *,
                  with_info: bool = False, check_qos: bool = False):
        """Subscribe to ``topic``; ``callback(data)`` (or ``callback(data, info)``) gets each message's
        CDR bytes (and rmw's message info dict). With ``check_qos`` the owner warns of publishers whose
        QoS cannot serve the subscription (see the module docstring). Returns the rclpy Subscription."""
        participant = self._next_participant()
        sub = participant.node.create_subscription(msg_type, topic, _never_called, qos, raw=True)
        participant.readers[sub.handle.pointer] = (sub.handle, sub.msg_type, callback, with_info)
        participant.wait_set = None
        if check_qos:
            self._checked.append((participant.node, sub))
            if self._check_timer is None:
                self._check_timer = self.owner.create_timer(QOS_CHECK_PERIOD, self.check_qos)
        return sub

    def check_qos(self) -> list[str]:
        """Log (the owner's logger) and return a warning for each publisher, new since the last check, of a
        ``check_qos`` subscription whose QoS is incompatible with the subscription's."""
        warnings = []
        for node, sub in self._checked:
            for info in node.get_publishers_info_by_topic(sub.topic_name):
                gid = bytes(info.endpoint_gid)
                if gid in self._publishers_seen:
                    continue
                self._publishers_seen.add(gid)
                compatibility, reason = qos_check_compatible(info.qos_profile, sub.qos_profile)
                if compatibility == QoSCompatibility.ERROR:
                    reason = reason.removeprefix("ERROR:").strip().rstrip(";")
                    warnings.append(f"New publisher discovered on topic '{sub.topic_name}', offering incompatible "
                                    f"QoS. No messages will be received from it: {reason}")
                    self.owner.get_logger().warning(warnings[-1])
        return warnings

    def drain(self, timeout: float = 0.0) -> int:
        """Wait up to ``timeout`` s for a message on any subscription, then take every queued message
        of the ready ones (in subscription order); returns how many. Raises ``ExternalShutdownException``
        once the context is shut down, as ``spin_once`` does. With several participants the wait is
        on the first one's subscriptions only (it ends early only for them), the others are polled.

        The wait set is built once and refilled for each wait, and only the ready subscriptions are
        visited: at 500 subscriptions, building it and scanning every subscription for readiness
        cost the recorder more than taking its messages."""
        if not self.context.ok():
            raise ExternalShutdownException()
        if not self.subscriptions:
            if timeout > 0:
                time.sleep(timeout)
            return 0
        holding = [p for p in self._participants if p.readers]  # reserved ones may hold none yet
        ready = [p.wait(timeout if k == 0 else 0.0) for k, p in enumerate(holding)]
        if not self.context.ok():
            raise ExternalShutdownException()
        return sum(p.take(r) for p, r in zip(holding, ready))

    def destroy(self) -> None:
        if self._check_timer is not None:
            self.owner.destroy_timer(self._check_timer)
        self._checked = []
        for participant in self._participants:
            participant.destroy()
        self._participants = self._participants[:1]


def _never_called(data) -> None:
    """Tap subscriptions are read by :meth:`Tap.drain`; no executor spins the tap node."""


TAP_WAIT = 0.01
"""Longest wait (s) of a spin loop in :meth:`Tap.drain` before it looks at the executor's entities
again: the delay a timer or service of a tapped node can see."""


def spin_once_with_tap(executor, tap: Tap, timeout: float = TAP_WAIT) -> None:
    """One turn of a spin loop: the executor's ready callbacks without waiting, then the tap's
    messages (waiting up to ``timeout`` s)."""
    executor.spin_once(timeout_sec=0.0)
    tap.drain(timeout)
