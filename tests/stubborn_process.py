"""A child for the orchestrator tests: a process that ignores the signals it is told to, and says so.

``python -m stubborn_process --ros-args ...`` (the arguments a node gets are ignored).
Environment: ``STUBBORN_IGNORE`` = comma-separated signal names to ignore (e.g.
``SIGINT,SIGTERM``), ``STUBBORN_DIR`` = a directory where it writes ``<pid>.ready`` once
its handlers are installed and ``<pid>.<SIGNAL>`` for every signal it receives and does
not ignore (then it exits with 128 + the signal number, as a default handler would).
"""
from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path


def main() -> int:
    out = Path(os.environ["STUBBORN_DIR"])
    ignore = {s for s in os.environ.get("STUBBORN_IGNORE", "").split(",") if s}

    def on_signal(signum, frame):
        name = signal.Signals(signum).name
        (out / f"{os.getpid()}.{name}").write_text("")
        if name not in ignore:
            sys.exit(128 + signum)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    (out / f"{os.getpid()}.ready").write_text("")
    while True:
        time.sleep(3600)


if __name__ == "__main__":
    sys.exit(main())
