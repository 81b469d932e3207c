"""The one exception of the bag library, and its kind for a bag whose writing failed."""
from __future__ import annotations

from typing import Any


class BagError(ValueError):
    """A bag cannot be used; the message names the bag and the problem in one line.

    The CLI prints ``error: <message>`` and exits 2; library callers (the trainer) get
    it as a ValueError.
    """


class BagWriteError(BagError):
    """Writing a bag failed (a full disk, an I/O error); the bag was closed with what was on disk.

    ``failure`` is the :class:`~swarm_bags.writer.WriteFailure`: what was kept, whether the bag is
    closed and has its metadata; the message is its one line.
    """

    def __init__(self, message: str, failure: Any):
        super().__init__(message)
        self.failure = failure
