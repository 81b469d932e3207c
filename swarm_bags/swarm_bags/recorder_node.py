"""The recorder: a thin rclpy shell that writes the interface topics into a :class:`BagWriter`.

Messages are taken as raw CDR bytes (``raw=True`` subscriptions, no deserialise /
serialise round trip) and written as received. The recorded topics' subscriptions belong
to a :class:`~swarm_sim_node.tap.Tap` (:attr:`BagRecorder.tap`) that no executor spins:
:meth:`BagRecorder.drain` waits on them and takes every queued message in one pass, since
rclpy's executor spends several times the cost of recording a message on handling it. Spin loops call ``executor.spin_once`` for
the recorder's own timers and session subscription and ``drain`` for the data
(:func:`spin_recorder`: a turn every :data:`DRAIN_PERIOD` s when it spins alone). Like ``ros2 bag record`` the node
subscribes to a topic once a publisher for it is discovered, with a QoS that
matches every publisher (best effort if any publisher is best effort, transient
local if all are, so latched topics are replayed to it), and stores the publishers'
offered QoS in the bag.

Time base (the session's ``clock``): "sim" stamps every message with the simulated
time that was current when DDS received it (ROS sim time, what ``ros2 bag record
--use-sim-time`` does): the latest time a ``/clock`` message or the header stamp of a
stamped message (odometry, pose, scan) told, among those whose reception time (the
``received_timestamp`` DDS takes, before this process gets to the message) precedes
the message's, and never earlier than the message's own header stamp. A message
received after the newest such time mark waits in a short queue until a later mark
(or ``PENDING_WAIT`` s, as when the simulation is paused) says which time it belongs
to. So the stamps do not depend on how far this process has fallen behind, nor on a
``/clock`` message held up in transport (100 robots recorded on a busy machine used to
be logged up to 1 s late, and seconds early). "wall" stamps each message with the time
it was received (Unix ns). "auto" picks sim when a ``/clock`` message arrives before
the session is settled, or when the session is a simulation's (``clock: sim``, published by
an orchestrator; then it waits for the first ``/clock`` however long discovery takes: at
100 robots it took over 2 s, and the bag came out in wall time), wall otherwise.

A second system in the domain stops the recording with :attr:`BagRecorder.error` (the bag
is closed with what came before): ``/clock`` stepping back, or ``/swarm/session`` from two
orchestrators (:mod:`swarm_sim_node.domain`).

Start-up: the recording starts once the session is known, either given (``session``)
or received on the latched ``/swarm/session`` (then ``fallback_session`` is used if
nothing arrives within ``session_timeout`` seconds of wall time). Messages received
before that are buffered and written right after the session message, which is
always the bag's first message. The bag directory is created only then, so a
recorder that never starts leaves nothing behind.
"""
from __future__ import annotations

import bisect
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from swarm_sim_node.domain import ClockWatch, describe_owner, session_owner
from swarm_sim_node.ros_messages import header_stamp_from_cdr
from swarm_sim_node.tap import TAP_WAIT, Tap, spin_once_with_tap

from . import topics as T
from .errors import BagError
from .metadata import INFINITE, SESSION_KEY, qos_profile
from .session import Session
from .stamps import HEADER_TYPES
from .writer import CHUNK_SIZE, FLUSH_PERIOD, BagWriter

DEPTH = 1000
"""History depth of the recorder's subscriptions (messages queued while it writes)."""
BUFFER_LIMIT = 200_000
"""Messages kept while waiting for the session; more are dropped (and counted)."""
PENDING_WAIT = 1.0
"""Seconds (wall, since reception) a message waits for the next /clock before it takes the latest one."""
CLOCK_MARKS = 10_000
"""(reception time, clock) pairs of the latest /clock messages kept to stamp late-taken messages by."""
CLOCK_WAIT = 2.0
"""Seconds (wall) the "auto" clock waits for a first /clock message once the session is known."""
ANSWER_TOPICS = frozenset({T.COMMAND_STATUS})
"""Topics offered transient local so that a client finds its own late answer, but recorded volatile: the
bag holds the answers to what was sent while it recorded, not those of earlier commands."""
DRAIN_PERIOD = 0.1
"""Seconds (wall) between two takes of the recorded topics' queued messages when the recorder spins alone
(``swarmgail record``, the browser tool's recordings).

A message's log time comes from its DDS reception time, so waiting costs no accuracy, and each take
is cheaper in bulk: a wait on 500 subscriptions and a turn of the executor cost as much as taking 100
messages; drained as they came (40-50 turns a second), they were a third of the recorder's CPU at 100
robots. The subscriptions keep ``DEPTH`` messages each, one or two per period."""
READERS_PER_PARTICIPANT = 100
"""Recorded topics per DDS participant (:class:`swarm_sim_node.tap.Tap`): at 100 robots the 500 topics
in one participant cost its receiving thread 0.38 cores (it searches every reader for each message),
in five 0.115."""
SESSION_CLOCK_WAIT = 30.0
"""Seconds (wall) the "auto" clock waits for the first /clock message when the session is a simulation's."""
SESSION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
"""QoS of the latched ``/swarm/session`` topic (the orchestrator must publish with it)."""

_NAMES = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"},
    "liveliness": {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"},
}


def _duration(d) -> dict[str, int]:
    ns = int(d.nanoseconds)
    return dict(INFINITE) if ns >= 2**63 - 1 or ns < 0 else {"sec": ns // 10**9, "nsec": ns % 10**9}


def qos_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """An rclpy QoS profile in rosbag2's metadata layout."""
    return {
        "history": _NAMES["history"].get(int(profile.history), "unknown"),
        "depth": int(profile.depth),
        "reliability": _NAMES["reliability"].get(int(profile.reliability), "unknown"),
        "durability": _NAMES["durability"].get(int(profile.durability), "unknown"),
        "deadline": _duration(profile.deadline),
        "lifespan": _duration(profile.lifespan),
        "liveliness": _NAMES["liveliness"].get(int(profile.liveliness), "unknown"),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


class BagRecorder(Node):
    """Records the interface topics of a running swarm into a new bag at ``out``.

    Args:
        out: bag directory to create (must not exist).
        session: the session, when known (no waiting for ``/swarm/session``).
        fallback_session: used if no ``/swarm/session`` arrives within ``session_timeout`` s.
        expect_mission: refuse a ``/swarm/session`` of another mission.
        clock: "auto", "sim" or "wall" (see the module docstring).
        duration: stop after this many seconds of the bag's clock (None: until stopped).
        scan: also record ``/robot_i/scan``.
        n_robots: subscribe to this many robots' topics before the session is known.
        keep_early: write the messages received before the recording started (after the
            session message); False drops them (a demo whose episode starts later).
        extra_topics: more topics to record, name -> type.
        session_timeout: wall seconds to wait for ``/swarm/session`` without a given session.
        chunk_size, flush_period: crash-safety bounds of the :class:`BagWriter`.
        discovery_period: wall seconds between looks for publishers of unsubscribed topics.
    """

    def __init__(self, *, out: str | Path, session: Session | None = None, fallback_session: Session | None = None,
                 expect_mission: str | None = None, clock: str = "auto", duration: float | None = None,
                 scan: bool = False, n_robots: int | None = None, keep_early: bool = True,
                 extra_topics: dict[str, str] | None = None, session_timeout: float = 5.0,
                 chunk_size: int = CHUNK_SIZE, flush_period: float = FLUSH_PERIOD, discovery_period: float = 0.25,
                 node_name: str = "swarmgail_recorder", **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        if clock not in ("auto", "sim", "wall"):
            raise ValueError(f"clock must be auto, sim or wall, got {clock!r}")
        if Path(out).exists():
            raise BagError(f"{out} exists already; choose another --out or remove it")
        self.out = Path(out)
        self.clock_mode = clock
        self.duration = duration
        self.scan = scan
        self.extra_topics = dict(extra_topics or {})
        self.expect_mission = expect_mission
        self.fallback_session = fallback_session
        self.keep_early = keep_early
        self.session: Session | None = None
        self.writer: BagWriter | None = None
        self.error: str | None = None
        self.nobody_answered = False
        """Whether it failed because nothing published a session (no system to record)."""
        self.finished = False
        self.dropped = 0
        """Messages dropped because the start-up buffer was full."""
        self.skipped: dict[str, str] = {}
        """Topics not recorded, with the reason (e.g. an unexpected type)."""
        self._writer_options = {"chunk_size": chunk_size, "flush_period": flush_period}
        self._wanted: dict[str, str] = dict(T.SWARM_TOPICS)
        if n_robots is not None:
            self._wanted.update(T.interface_topics(n_robots, scan=scan))
        self._subscribed: dict[str, Any] = {}
        self._topic_info: dict[str, tuple[str, list[dict[str, Any]]]] = {}
        self._buffer: list[tuple[str, bytes, int, int]] = []
        """Messages before the start: topic, data, received and source wall time (ns)."""
        self._marks_received: deque[int] = deque(maxlen=CLOCK_MARKS)
        self._marks_clock: deque[int] = deque(maxlen=CLOCK_MARKS)
        """Time marks: reception wall time (ns) of /clock and stamped messages, in reception order,
        and the latest simulated time (ns) known then."""
        self._pending: deque[tuple[str, bytes, int, int]] = deque()
        """Sim-clock messages received after the newest time mark: topic, data, reception time, own stamp."""
        self._stamped: set[str] = set()
        """Subscribed topics whose messages carry a header stamp."""
        self._clock = ClockWatch()
        self._owners: dict[tuple, dict] = {}
        """Orchestrator identities seen on /swarm/session, by (host, pid)."""
        self._sim_now: int | None = None
        self._first_sim: int | None = None
        self._start_ns: int | None = None
        self._wall_deadline = time.monotonic() + session_timeout
        self._clock_deadline: float | None = None
        self.tap = Tap(self, readers_per_participant=READERS_PER_PARTICIPANT)
        """Holds the recorded topics' subscriptions; read by :meth:`drain`, never by an executor."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(discovery_period, self._discover, clock=steady)
        self._flush_timer = self.create_timer(min(0.1, flush_period / 2), self._tick, clock=steady)
        self._session_sub = self.create_subscription(String, T.SESSION, self._on_session, SESSION_QOS)
        if session is not None:
            self._set_session(session)
        self._discover()

    # ------------------------------------------------------------- session

    def _set_session(self, session: Session) -> None:
        if self.expect_mission is not None and session.mission != self.expect_mission:
            self._fail(f"the running system's mission is {session.mission!r}, not {self.expect_mission!r}")
            return
        self.session = session
        self._wanted = {**T.interface_topics(session.n_robots, scan=self.scan), **self.extra_topics}
        self.tap.reserve(len(self._wanted))
        self._discover()

    def provide_session(self, session: Session) -> None:
        """Give the session of a recorder constructed without one (it then starts as soon as it can)."""
        if self.session is None and not self.finished:
            self._set_session(session)

    def _on_session(self, msg: String) -> None:
        who = session_owner(msg.data)
        if who is not None:
            self._owners[(who["host"], who["pid"])] = who
            if len(self._owners) > 1:
                self._fail(f"two systems publish {T.SESSION} in this ROS domain "
                           f"({', '.join(describe_owner(o) for o in self._owners.values())}); their topics mix")
                return
        if self.session is not None:
            return
        try:
            self._set_session(Session.from_json(msg.data))
        except BagError as exc:
            self._fail(f"/swarm/session is invalid: {exc}")

    def _fail(self, message: str, *, nobody: bool = False) -> None:
        if self.error is None:
            self.error = message
            self.nobody_answered = nobody
        self.finished = True

    # ----------------------------------------------------------- discovery

    def _discover(self) -> None:
        for topic, default_type in list(self._wanted.items()):
            if topic in self._subscribed or topic in self.skipped:
                continue
            infos = self.tap.next_node.get_publishers_info_by_topic(topic)  # known where it subscribes
            if not infos:
                continue
            offered = {i.topic_type for i in infos}
            accepted = T.accepted_types(topic) or (default_type,)
            msgtype = next((t for t in accepted if t in offered), None)
            if msgtype is None:
                self.skipped[topic] = f"published as {', '.join(sorted(offered))}, expected {accepted[0]}"
                self.get_logger().warning(f"not recording {topic}: {self.skipped[topic]}")
                continue
            infos = [i for i in infos if i.topic_type == msgtype]
            best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
            latched = topic not in ANSWER_TOPICS and all(
                i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            self._topic_info[topic] = (msgtype, [qos_to_dict(i.qos_profile) for i in infos])
            if msgtype in HEADER_TYPES:
                self._stamped.add(topic)
            try:
                cls = T.message_class(msgtype)
            except ValueError as exc:
                self.skipped[topic] = str(exc)
                continue
            if self.writer is not None:
                self._add_topic(topic)
            self._subscribed[topic] = self.tap.subscribe(
                cls, topic, lambda data, info, t=topic: self._on_message(t, data, info), qos, with_info=True)

    def _add_topic(self, topic: str) -> None:
        msgtype, profiles = self._topic_info[topic]
        self.writer.add_topic(topic, msgtype, qos_profiles=profiles)

    def matched(self) -> bool:
        """Every wanted topic is subscribed (or skipped) and each subscription has a matched publisher."""
        return (all(t in self._subscribed or t in self.skipped for t in self._wanted)
                and all(s.get_publisher_count() > 0 for s in self._subscribed.values()))

    def ready(self) -> bool:
        """Recording, and every wanted topic has a matched publisher."""
        return self.writer is not None and self.matched()

    @property
    def sim_time_ns(self) -> int | None:
        """Latest /clock time received (ns), None before the first."""
        return self._sim_now

    def missing_topics(self) -> list[str]:
        """Wanted topics without a subscription yet (no publisher discovered)."""
        return [t for t in self._wanted if t not in self._subscribed and t not in self.skipped]

    # ------------------------------------------------------------ messages

    def drain(self, timeout: float = 0.0) -> int:
        """Wait up to ``timeout`` s for messages on the recorded topics and record every queued one
        (:meth:`swarm_sim_node.tap.Tap.drain`); returns how many."""
        return self.tap.drain(timeout)

    def destroy_node(self) -> None:
        self.tap.destroy()
        super().destroy_node()

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        received = int(info["received_timestamp"])
        told = None
        if topic == T.CLOCK:
            msg = deserialize_message(data, ClockMsg)
            told = msg.clock.sec * 10**9 + msg.clock.nanosec
            self._clock.update(told * 1e-9)
            if self._clock.jump is not None and not self.finished:
                self._fail(f"{self._clock.describe_jump()} in this ROS domain; stopped recording")
            if self._sim_now is None:
                self._first_sim = told
            self._sim_now = told if self._sim_now is None else max(self._sim_now, told)
        elif topic in self._stamped:
            told = header_stamp_from_cdr(data)
        if told is not None and (not self._marks_received or received >= self._marks_received[-1]):
            self._release_pending(before=received)
            self._marks_received.append(received)
            self._marks_clock.append(max(told, self._marks_clock[-1]) if self._marks_clock else told)
        if self.writer is None:
            if self.finished:
                return
            if not self.keep_early:
                return
            if len(self._buffer) < BUFFER_LIMIT:
                self._buffer.append((topic, data, received, int(info["source_timestamp"])))
            else:
                self.dropped += 1
            return
        if self.session.clock == "sim":
            own = told if told is not None else 0
            if told is None and self._marks_received and received >= self._marks_received[-1]:
                self._pending.append((topic, data, received, own))
                if len(self._pending) > BUFFER_LIMIT:
                    self._write_sim(*self._pending.popleft())
                return
            self._write_sim(topic, data, received, own)
        else:
            self.writer.write(topic, data, received, int(info["source_timestamp"]))
            self._check_duration(received)

    def _clock_at(self, received: int) -> int:
        """The simulated time (ns) known when a message was received at wall time ``received`` (ns)."""
        marks = self._marks_received
        if marks and received >= marks[-1]:
            return self._marks_clock[-1]
        if len(marks) > 1 and received >= marks[-2]:
            return self._marks_clock[-2]
        k = bisect.bisect_right(marks, received) - 1
        if k < 0:
            return self._first_sim if self._first_sim is not None else self._start_ns
        return self._marks_clock[k]

    def _write_sim(self, topic: str, data: bytes, received: int, own: int) -> None:
        stamp = max(self._clock_at(received), own)
        if self._start_ns is not None:
            stamp = max(stamp, self._start_ns)
        self.writer.write(topic, data, stamp, stamp)
        self._check_duration(stamp)

    def _release_pending(self, *, before: int) -> None:
        """Write the waiting messages received before wall time ``before`` (ns)."""
        while self._pending and self._pending[0][2] < before:
            self._write_sim(*self._pending.popleft())

    def _check_duration(self, stamp: int) -> None:
        if self.duration is not None and not self.finished and stamp - self._start_ns >= self.duration * 1e9:
            self.finished = True

    # --------------------------------------------------------------- start

    def _tick(self) -> None:
        if self.writer is None and not self.finished:
            self._maybe_start()
        if self.writer is not None:
            if self._pending:
                self._release_pending(before=time.time_ns() - int(PENDING_WAIT * 1e9))
            self.writer.maybe_flush()
            if self.session.clock == "wall":
                self._check_duration(time.time_ns())
            elif self._sim_now is not None:
                self._check_duration(self._sim_now)

    def _maybe_start(self) -> None:
        if self.session is None:
            if time.monotonic() < self._wall_deadline:
                return
            if self.fallback_session is None:
                self._fail(f"no session: nothing published {T.SESSION} within the timeout; pass --mission "
                           "(and --arena, --seed) to record a system that does not publish it", nobody=True)
                return
            self._set_session(self.fallback_session)
            if self.error:
                return
        if self._clock_deadline is None:
            self._clock_deadline = time.monotonic() + CLOCK_WAIT
        clock = self._decide_clock()
        if clock is not None:
            self.session = self.session.merged(clock=clock)
            self._start(clock)

    def _decide_clock(self) -> str | None:
        """The time base to record with, or None to keep waiting for the first /clock message."""
        if self.clock_mode == "wall" or (self.clock_mode == "auto" and self.session.clock == "wall"
                                         and self.session.source != "record"):
            return "wall"
        if self._sim_now is not None:
            return "sim"
        now = time.monotonic()
        waiting = now < self._clock_deadline
        if self.clock_mode == "sim":
            if not waiting and not self.get_publishers_info_by_topic(T.CLOCK):
                self._fail("no /clock is published; record with --clock wall")
            return None
        if self.clock_mode == "auto" and self.session.clock == "sim" and self.session.source != "record":
            if now >= self._clock_deadline - CLOCK_WAIT + SESSION_CLOCK_WAIT:
                self._fail(f"the session says simulated time, but no /clock arrived within {SESSION_CLOCK_WAIT:g} s; "
                           "record with --clock wall")
            return None
        return None if waiting or self.get_publishers_info_by_topic(T.CLOCK) else "wall"

    def _start(self, clock: str) -> None:
        sim = clock == "sim"
        stamped = [(t, d, max(self._clock_at(r), (header_stamp_from_cdr(d) or 0) if t in self._stamped else 0)
                    if sim else r, r if sim else src) for t, d, r, src in self._buffer]
        self._buffer = []
        now = self._sim_now if sim else time.time_ns()
        start = min([now, *(s for _, _, s, _ in stamped)])
        self._start_ns = start
        self.writer = BagWriter(self.out, **self._writer_options)
        self.writer.set_custom_data(SESSION_KEY, self.session.to_json())
        self.writer.add_topic(T.SESSION, T.STRING, qos_profiles=[qos_profile(durability="transient_local", depth=1)])
        self.writer.write(T.SESSION, serialize_message(String(data=self.session.to_json())), start)
        for topic in self._topic_info:
            self._add_topic(topic)
        for topic, data, stamp, publish in stamped:
            self.writer.write(topic, data, stamp, stamp if sim else publish)
        self.writer.flush()
        self.get_logger().info(f"recording {self.session.mission} ({self.session.n_robots} robots, {clock} clock) "
                               f"into {self.out}")

    @property
    def started(self) -> bool:
        return self.writer is not None

    def progress(self) -> str:
        """``12.3 s, 4567 messages, 1.23 MB`` recorded so far (seconds of the bag's clock), or what it waits for."""
        from .info import format_size

        if self.writer is None:
            return "waiting for " + ("the session" if self.session is None else "the first /clock")
        now = self._sim_now if self.session.clock == "sim" else time.time_ns()
        seconds = max((now or self._start_ns) - self._start_ns, 0) * 1e-9
        return f"{seconds:.1f} s, {self.writer.message_count} messages, {format_size(self.writer.size)}"

    def close(self) -> dict[str, Any] | None:
        """Close the bag (summary, index, metadata.yaml); returns its metadata, None if it never started."""
        if self.writer is None:
            return None
        if self._pending and not self.writer.closed:
            self._release_pending(before=2**63 - 1)
        return self.writer.close()


class ProgressTicker:
    """Calls ``report(text())`` at most once every ``period`` wall seconds (never without ``report``)."""

    def __init__(self, report: Callable[[str], None] | None, period: float):
        self.report, self.period = report, period
        self.next = time.monotonic() + period

    def tick(self, text: Callable[[], str]) -> None:
        if self.report is not None and time.monotonic() >= self.next:
            self.next = time.monotonic() + self.period
            self.report(text())


def spin_recorder(recorder: BagRecorder, executor=None, *, grace: float = 0.3,
                  progress=None, progress_period: float = 5.0) -> dict[str, Any]:
    """Spin until the recorder finishes or a signal stops it, close the bag and return its metadata.

    SIGINT and SIGTERM (rclpy's handlers) end the spin; the bag is then closed with its
    summary and metadata.yaml while further signals are blocked. After ``duration`` the
    node spins ``grace`` more seconds so messages in flight are kept. ``progress(text)``
    is called every ``progress_period`` wall seconds with :meth:`BagRecorder.progress`.
    With its own executor each turn lasts at least :data:`DRAIN_PERIOD` wall seconds; a given
    executor is spun without pause (its other nodes may not wait).
    Raises :class:`BagError` when the recorder failed or was stopped before it started.
    """
    import signal

    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    own = executor is None
    executor = executor or SingleThreadedExecutor(context=recorder.context)
    if own:
        executor.add_node(recorder)
    period = DRAIN_PERIOD if own else 0.0

    def turn() -> None:
        start = time.monotonic()
        spin_once_with_tap(executor, recorder.tap, 0.0 if period > 0 else TAP_WAIT)
        rest = period - (time.monotonic() - start)
        if rest > 0:
            time.sleep(rest)

    info = None
    ticker = ProgressTicker(progress, progress_period)
    try:
        while not recorder.finished:
            turn()
            ticker.tick(recorder.progress)
        end = time.monotonic() + grace
        while recorder.started and time.monotonic() < end:
            turn()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if recorder.context.ok():
            raise  # otherwise a signal shut the context down between drain and spin_once
    finally:
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            info = recorder.close()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
            if own:
                executor.remove_node(recorder)
    if recorder.error:
        raise BagError(recorder.error)
    if info is None:
        raise BagError("stopped before the recording started (no session or clock yet); nothing was written")
    return info
