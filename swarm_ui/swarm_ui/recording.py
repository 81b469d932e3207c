"""A page's recording: the project's :class:`~swarm_bags.recorder_node.BagRecorder`, run in the UI process.

The recorder is a second node in the UI node's executor (its timers and session
subscription), and the UI node's timer drains its tap every
:data:`~swarm_bags.recorder_node.DRAIN_PERIOD` s (the recorded messages), as
``swarmgail record`` does when it spins alone. One recording at a time.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.node import Node

from swarm_bags.recorder_node import DRAIN_PERIOD, BagRecorder
from swarm_bags.session import Session
from swarm_ui.actions import ActionError
from swarm_ui.remote import sleep

RECORD_GRACE = 0.3
"""Wall seconds the recorder keeps taking messages in flight after a stop request."""
RECORDER_NAME = "swarm_ui_recorder"


class PageRecording:
    """The recording a page started, if any, on behalf of ``node`` (whose context and executor it shares).

    Args:
        node: the UI node.
        session: the session a new recording describes (called at each start).
        grace: wall seconds :meth:`stop` keeps taking messages in flight.

    ``status`` is what the scenes show: ``{"name", "path", "state": "starting" | "recording"}``
    or None.
    """

    def __init__(self, node: Node, *, session: Callable[[], Session], grace: float = RECORD_GRACE):
        self._node = node
        self._session = session
        self._grace = grace
        self.recorder: BagRecorder | None = None
        self.status: dict[str, Any] | None = None
        self._drain_timer = None

    @property
    def out(self) -> Path | None:
        """The bag being recorded, or None."""
        return None if self.recorder is None else self.recorder.out

    def start(self, out: Path, name: str) -> None:
        """Start recording into the new bag ``out`` (``name`` as the page gave it)."""
        if self.recorder is not None:
            raise RuntimeError(f"already recording into {self.recorder.out}")
        recorder = BagRecorder(out=out, session=self._session(), context=self._node.context, node_name=RECORDER_NAME)
        self._node.executor.add_node(recorder)
        self.recorder = recorder
        self._drain_timer = self._node.create_timer(DRAIN_PERIOD, recorder.drain)
        self.status = {"name": name, "path": str(out), "state": "starting"}

    async def stop(self) -> dict[str, Any] | None:
        """Take messages in flight for the grace period, then close the bag: its info, or None if it never started.

        Raises :class:`~swarm_ui.actions.ActionError` with the recorder's one line when writing the bag failed
        (a full disk: the line says what the bag kept and what to do).
        """
        recorder = self.recorder
        if recorder is None:
            return None
        end = time.monotonic() + self._grace
        while recorder.started and recorder.write_failure is None and time.monotonic() < end:
            await sleep(self._node, 0.05)
        info = self.close()
        if recorder.write_failure is not None:
            raise ActionError("recording", recorder.error or recorder.write_failure.line())
        return info

    def check(self) -> str | None:
        """A periodic look: the recorder's error once it failed (the recording is then closed), else None."""
        recorder = self.recorder
        if recorder is None:
            return None
        if recorder.finished and recorder.error:
            error = recorder.error
            self.close()
            return error
        if recorder.started and self.status is not None and self.status["state"] != "recording":
            self.status = {**self.status, "state": "recording"}
        return None

    def close(self) -> dict[str, Any] | None:
        """Close the bag now and remove the recorder node: the bag's info, or None if nothing was recording."""
        recorder, self.recorder = self.recorder, None
        self.status = None
        if recorder is None:
            return None
        self._node.destroy_timer(self._drain_timer)
        self._drain_timer = None
        try:
            recorder.drain()
            return recorder.close()
        finally:
            self._node.executor.remove_node(recorder)
            recorder.destroy_node()
