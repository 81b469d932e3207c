"""The recorder: a thin rclpy shell that writes the interface topics into a :class:`BagWriter`.

Topics: the wanted topics (the session's interface topics, ``/robot_i/scan`` with
``scan``, and ``extra_topics``) are subscribed once a publisher of each is discovered,
like ``ros2 bag record`` does, with the type and the QoS that
:func:`~swarm_bags.discovery.plan_subscription` picks (a QoS that matches every
publisher; latched topics are replayed to the recorder); the bag stores the
publishers' offered QoS (:func:`~swarm_bags.metadata.qos_to_dict`).

Messages are taken as raw CDR bytes (``raw=True`` subscriptions, no deserialise /
serialise round trip) and written as received. The recorded topics' subscriptions belong
to a :class:`~swarm_interface.tap.Tap` (:attr:`BagRecorder.tap`) that no executor spins:
:meth:`BagRecorder.drain` waits on them and takes every queued message in one pass. Spin
loops call ``executor.spin_once`` for the recorder's own timers and session subscription
and ``drain`` for the data (:func:`spin_recorder`: a turn every :data:`DRAIN_PERIOD` s
when it spins alone).

Time base (the session's ``clock``, chosen at the start by
:func:`~swarm_bags.timebase.choose_clock` from the ``clock`` argument and the session):
"sim" stamps every message with the simulated time that was current when DDS received
it (:class:`~swarm_bags.timebase.SimTimeStamper`, fed with the ``/clock`` messages and
the header stamps of stamped messages: odometry, pose, scan), so the stamps do not
depend on how far this process has fallen behind; "wall" stamps each message with the
time DDS received it (Unix ns).

A second system in the domain stops the recording with :attr:`BagRecorder.error` (the bag
is closed with what came before): ``/clock`` stepping back, or ``/swarm/session`` from two
orchestrators (:mod:`swarm_interface.domain`).

A write error (a full disk, an I/O error) stops the recording too: the :class:`BagWriter`
closes the bag with what was on disk (or leaves it for ``swarmgail bag recover``), the
recorder takes no more messages and :attr:`BagRecorder.error` is the failure's one line
(:meth:`~swarm_bags.writer.WriteFailure.line`: the bag, the time and messages kept, what
to do), :attr:`BagRecorder.write_failure` the details. Nothing raises out of a callback, so
the process (a UI node, the simulator beside it) goes on.

Start-up: the recording starts once the session is known, either given (``session``)
or received on the latched ``/swarm/session`` (then ``fallback_session`` is used if
nothing arrives within ``session_timeout`` seconds of wall time), and the time base is
chosen. Messages received before that are buffered and written right after the session
message, which is always the bag's first message. The bag directory is created only
then, so a recorder that never starts leaves nothing behind.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from swarm_interface import topics as T
from swarm_interface.domain import ClockWatch, describe_owner, session_owner
from swarm_interface.ros_messages import header_stamp_from_cdr
from swarm_interface.tap import TAP_WAIT, Tap, spin_once_with_tap

from .discovery import plan_subscription
from .errors import BagError, BagWriteError
from .metadata import SESSION_KEY, qos_profile, qos_to_dict
from .session import Session
from .timebase import SimTimeStamper, choose_clock
from .writer import CHUNK_SIZE, FLUSH_PERIOD, BagWriter, WriteFailure

DEPTH = 1000
"""History depth of the recorder's subscriptions (messages queued while it writes)."""
BUFFER_LIMIT = 200_000
"""Messages kept while waiting for the session; more are dropped (and counted)."""
DRAIN_PERIOD = 0.1
"""Seconds (wall) between two takes of the recorded topics' queued messages when the recorder spins alone
(``swarmgail record``, the browser tool's recordings). A message's log time comes from its DDS reception
time, so waiting costs no accuracy; the subscriptions keep ``DEPTH`` messages each, one or two per period."""
READERS_PER_PARTICIPANT = 100
"""Recorded topics per DDS participant (:class:`swarm_interface.tap.Tap`)."""
SESSION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
"""QoS of the latched ``/swarm/session`` topic (the orchestrator must publish with it)."""


class BagRecorder(Node):
    """Records the interface topics of a running swarm into a new bag at ``out``.

    Args:
        out: bag directory to create (must not exist).
        session: the session, when known (no waiting for ``/swarm/session``).
        fallback_session: used if no ``/swarm/session`` arrives within ``session_timeout`` s.
        expect_mission: refuse a ``/swarm/session`` of another mission.
        clock: "auto", "sim" or "wall" (:func:`~swarm_bags.timebase.choose_clock`).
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
        self.write_failure: WriteFailure | None = None
        """Set when writing the bag failed (the recording then stopped); :attr:`error` is its line."""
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
        """Discovered topics: type and the offered QoS profiles (rosbag2 layout) the bag stores."""
        self._buffer: list[tuple[str, bytes, int, int]] = []
        """Messages before the start: topic, data, received and source wall time (ns)."""
        self._sim: SimTimeStamper[tuple[str, bytes]] = SimTimeStamper()
        """Simulated-time stamps of (topic, data), from the /clock and stamped messages' reception times."""
        self._stamped: set[str] = set()
        """Subscribed topics whose messages carry a header stamp."""
        self._clock = ClockWatch()
        self._owners: dict[tuple, dict] = {}
        """Orchestrator identities seen on /swarm/session, by (host, pid)."""
        self._start_ns: int | None = None
        self._wall_deadline = time.monotonic() + session_timeout
        self._clock_wait_from: float | None = None
        """Monotonic time at which the time base began to be chosen (the session was known)."""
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

    def _write_failed(self, exc: BagWriteError) -> None:
        """Writing failed: the writer closed the bag with what was on disk; stop with its line."""
        if self.write_failure is None:
            self.write_failure = exc.failure
            line = exc.failure.line()
            self.error = line if self.error is None else f"{self.error}; then {line}"
        self.finished = True

    def _write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None) -> None:
        """Write one message; none once writing failed or the bag is closed."""
        if self.writer.closed:
            return
        try:
            self.writer.write(topic, data, log_ns, publish_ns)
        except BagWriteError as exc:
            self._write_failed(exc)

    # ----------------------------------------------------------- discovery

    def _discover(self) -> None:
        for topic, default_type in list(self._wanted.items()):
            if topic in self._subscribed or topic in self.skipped:
                continue
            infos = self.tap.next_node.get_publishers_info_by_topic(topic)  # known where it subscribes
            if not infos:
                continue
            try:
                plan = plan_subscription(topic, [(i.topic_type, qos_to_dict(i.qos_profile)) for i in infos],
                                         default_type=default_type)
            except ValueError as exc:
                self.skipped[topic] = str(exc)
                self.get_logger().warning(f"not recording {topic}: {exc}")
                continue
            self._topic_info[topic] = (plan.msgtype, plan.offered)
            if plan.stamped:
                self._stamped.add(topic)
            try:
                cls = T.message_class(plan.msgtype)
            except ValueError as exc:
                self.skipped[topic] = str(exc)
                continue
            if self.writer is not None:
                self._add_topic(topic)
            qos = QoSProfile(depth=DEPTH, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.BEST_EFFORT if plan.best_effort
                             else ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if plan.latched else DurabilityPolicy.VOLATILE)
            self._subscribed[topic] = self.tap.subscribe(
                cls, topic, lambda data, info, t=topic: self._on_message(t, data, info), qos, with_info=True)

    def _add_topic(self, topic: str) -> None:
        if self.writer.closed:
            return
        msgtype, profiles = self._topic_info[topic]
        try:
            self.writer.add_topic(topic, msgtype, qos_profiles=profiles)
        except BagWriteError as exc:
            self._write_failed(exc)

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
        return self._sim.latest_clock

    def missing_topics(self) -> list[str]:
        """Wanted topics without a subscription yet (no publisher discovered)."""
        return [t for t in self._wanted if t not in self._subscribed and t not in self.skipped]

    # ------------------------------------------------------------ messages

    def drain(self, timeout: float = 0.0) -> int:
        """Wait up to ``timeout`` s for messages on the recorded topics and record every queued one
        (:meth:`swarm_interface.tap.Tap.drain`); returns how many."""
        return self.tap.drain(timeout)

    def destroy_node(self) -> None:
        self.tap.destroy()
        super().destroy_node()

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        received = int(info["received_timestamp"])
        own = None  # the message's own simulated time (ns): its /clock value or header stamp
        if topic == T.CLOCK:
            msg = deserialize_message(data, ClockMsg)
            own = msg.clock.sec * 10**9 + msg.clock.nanosec
            self._clock.update(own * 1e-9)
            if self._clock.jump is not None and not self.finished:
                self._fail(f"{self._clock.describe_jump()} in this ROS domain; stopped recording")
            self._write_sim(self._sim.note_clock(received, own))
        elif topic in self._stamped:
            own = header_stamp_from_cdr(data)
            if own is not None:
                self._write_sim(self._sim.note_stamp(received, own))
        if self.writer is None:
            if self.finished or not self.keep_early:
                return
            if len(self._buffer) < BUFFER_LIMIT:
                self._buffer.append((topic, data, received, int(info["source_timestamp"])))
            else:
                self.dropped += 1
            return
        if self.session.clock == "sim":
            self._write_sim(self._sim.take((topic, data), received, own))
        else:
            self._write(topic, data, received, int(info["source_timestamp"]))
            self._check_duration(received)

    def _write_sim(self, stamped: Iterable[tuple[tuple[str, bytes], int]]) -> None:
        """Write ((topic, data), stamp) pairs of :attr:`_sim`, logged and published at the stamp."""
        for (topic, data), stamp in stamped:
            self._write(topic, data, stamp, stamp)
            self._check_duration(stamp)

    def _check_duration(self, stamp: int) -> None:
        if self.duration is not None and not self.finished and stamp - self._start_ns >= self.duration * 1e9:
            self.finished = True

    # --------------------------------------------------------------- start

    def _tick(self) -> None:
        if self.writer is None and not self.finished:
            self._maybe_start()
        if self.writer is not None and not self.writer.closed:
            self._write_sim(self._sim.expire(time.time_ns()))
            try:
                self.writer.maybe_flush()
            except BagWriteError as exc:
                self._write_failed(exc)
            if self.session.clock == "wall":
                self._check_duration(time.time_ns())
            elif self._sim.latest_clock is not None:
                self._check_duration(self._sim.latest_clock)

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
        if self._clock_wait_from is None:
            self._clock_wait_from = time.monotonic()
        clock, error = choose_clock(self.clock_mode, session_clock=self.session.clock,
                                    session_source=self.session.source,
                                    clock_seen=self._sim.latest_clock is not None,
                                    waited=time.monotonic() - self._clock_wait_from,
                                    clock_published=lambda: bool(self.get_publishers_info_by_topic(T.CLOCK)))
        if error is not None:
            self._fail(error)
        elif clock is not None:
            self.session = self.session.merged(clock=clock)
            self._start(clock)

    def _start(self, clock: str) -> None:
        sim = clock == "sim"
        stamped = []  # the buffered messages: topic, data, log time, publish time (ns)
        for topic, data, received, source in self._buffer:
            if sim:
                own = (header_stamp_from_cdr(data) or 0) if topic in self._stamped else 0
                stamp = self._sim.stamp(received, own)
                stamped.append((topic, data, stamp, stamp))
            else:
                stamped.append((topic, data, received, source))
        self._buffer = []
        now = self._sim.latest_clock if sim else time.time_ns()
        start = min([now, *(s for _, _, s, _ in stamped)])
        self._start_ns = self._sim.start_ns = start
        try:
            self.writer = BagWriter(self.out, **self._writer_options)
        except BagError as exc:  # cannot create the bag: nothing recorded
            self._fail(str(exc))
            return
        try:
            self.writer.set_custom_data(SESSION_KEY, self.session.to_json())
            self.writer.add_topic(T.SESSION, T.STRING,
                                  qos_profiles=[qos_profile(durability="transient_local", depth=1)])
            self.writer.write(T.SESSION, serialize_message(String(data=self.session.to_json())), start)
            for topic in self._topic_info:
                self._add_topic(topic)
            for topic, data, stamp, publish in stamped:
                self._write(topic, data, stamp, publish)
            if not self.writer.closed:
                self.writer.flush()
        except BagWriteError as exc:
            self._write_failed(exc)
        if self.writer.closed:
            return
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
        now = self._sim.latest_clock if self.session.clock == "sim" else time.time_ns()
        seconds = max((now or self._start_ns) - self._start_ns, 0) * 1e-9
        return f"{seconds:.1f} s, {self.writer.message_count} messages, {format_size(self.writer.size)}"

    def close(self) -> dict[str, Any] | None:
        """Close the bag (summary, index, metadata.yaml); returns its metadata, None if it never started.

        After a write error (then or before) the metadata is that of what the bag kept, and
        :attr:`error` says so.
        """
        if self.writer is None:
            return None
        if not self.writer.closed:
            self._write_sim(self._sim.release())
        try:
            return self.writer.close()
        except BagWriteError as exc:
            self._write_failed(exc)
            return self.writer.metadata()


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
    Raises :class:`BagError` when the recorder failed (a write error too: then
    :attr:`BagRecorder.write_failure` says what the bag kept) or was stopped before it started.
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
        while recorder.started and recorder.write_failure is None and time.monotonic() < end:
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
