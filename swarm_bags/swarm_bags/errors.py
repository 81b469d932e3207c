"""The one exception of the bag library."""
from __future__ import annotations


class BagError(ValueError):
    """A bag cannot be used; the message names the bag and the problem in one line.

    The CLI prints ``error: <message>`` and exits 2; library callers (the trainer) get
    it as a ValueError.
    """
