"""The ``main`` of every project node: init rclpy, build the node, spin it, exit cleanly on SIGINT/SIGTERM.

The signals only set a flag that the spin loop checks between callbacks. rclpy's own
handler (or Python's KeyboardInterrupt) can fire in the middle of a message conversion
and then surfaces as an error from ``take_message``, a crash under load at shutdown
(as reported for joint_state_publisher, ros/joint_state_publisher#117).

:class:`BackgroundNode` is the other way to spin: a node in its own context on a daemon
thread, for tests and benchmarks that watch topics while their main thread works.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from collections.abc import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

EXIT_BAD_CONFIG = 2
"""Exit status of a node that cannot start because of its parameters or files."""
SPIN_TIMEOUT = 0.1
"""Longest wait (s) between two checks of the stop flag while no callback is ready."""
STOP_DEADLINE = 4.0
"""Seconds after a stop request within which the node exits: one still tearing down then (a
rare hang inside the DDS teardown was seen under load) prints every thread's stack to its
log and exits at once. Nothing of a node's own is left undone by then: the spin loop
has ended and no node keeps state that outlives it."""
HARD_DEADLINE_EXTRA = 1.5
"""Seconds after :data:`STOP_DEADLINE` at which a node whose teardown holds the GIL is ended regardless
(its stacks in the log, exit status 1): still before an orchestrator's SIGKILL (SIGINT + 5 s + 2 s)."""


def run_node(factory: Callable[[], Node], *, name: str, args=None,
             turn: Callable[[Node, SingleThreadedExecutor], None] | None = None) -> int:
    """Spin the node ``factory()`` builds until SIGINT or SIGTERM; return the exit status.

    ``turn(node, executor)`` is one turn of the node's loop, repeated until a stop is requested (default:
    ``executor.spin_once(timeout_sec=SPIN_TIMEOUT)``); it must return within about ``SPIN_TIMEOUT`` s.

    A node whose construction raises ValueError (ArenaError, CommandError, bad
    parameter values) or a rclpy ParameterException (wrong parameter type) is not
    started: the reason is logged and the status is :data:`EXIT_BAD_CONFIG`.
    """
    stop: list[int] = []

    def request_stop(signum, frame) -> None:
        if not stop:
            deadline = threading.Timer(STOP_DEADLINE, _give_up, args=(name,))
            deadline.daemon = True
            deadline.start()
            # a teardown stuck in C code that holds the GIL starves the timer above: faulthandler's own
            # thread needs no GIL, dumps every stack to the log and exits (status 1) before a SIGKILL would
            faulthandler.dump_traceback_later(STOP_DEADLINE + HARD_DEADLINE_EXTRA, exit=True)
        stop.append(signum)

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        # Not ``with rclpy.init(...)``: before Kilted (Humble, Jazzy, as on the robots) it returns None.
        # rclpy.utilities.try_shutdown (every distribution) is what Kilted's context manager calls on
        # exit: the default context's shutdown, no signal handlers uninstalled (none were installed).
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            try:
                node = factory()
            except (ValueError, ParameterException) as exc:
                get_logger(name).fatal(f"cannot start: {exc}")
                return EXIT_BAD_CONFIG
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not stop:
                if turn is None:
                    executor.spin_once(timeout_sec=SPIN_TIMEOUT)
                else:
                    turn(node, executor)
            executor.remove_node(node)
            node.destroy_node()
        finally:
            try_shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def _give_up(name: str) -> None:
    """The stop deadline passed: report where the node is stuck, then exit without waiting for it."""
    sys.stderr.write(f"[{name}] still stopping {STOP_DEADLINE:g} s after the stop request; stacks:\n")
    faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
    sys.stderr.write(f"[{name}] exiting without finishing the teardown\n")
    sys.stderr.flush()
    os._exit(0)


class BackgroundNode:
    """A node in its own rclpy context, spun by a daemon thread: for code that watches or
    drives topics while its main thread does something else (tests, benchmarks).

    ``self.node`` is the rclpy node; :meth:`close` stops the thread and shuts the context down.
    """

    def __init__(self, name: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
