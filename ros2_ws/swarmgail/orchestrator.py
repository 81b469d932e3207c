"""Start ROS 2 nodes as child processes, watch them, and stop them cleanly (no launch files).

Each node runs as ``python -m <module> --ros-args --params-file <file>`` in its own
process group, so a Ctrl-C in the terminal reaches only the orchestrator, which then
stops the children in order: SIGINT (rclpy shuts down cleanly), then SIGTERM, then
SIGKILL after the grace periods. On Linux the children also get SIGTERM if the
orchestrator itself dies (:func:`swarm_interface.processes.die_with_parent`). Each node's
stdout and stderr go to ``<log_dir>/<name>.log``. Before the first node starts, the
shared-memory segments of dead FastDDS processes are reclaimed
(:func:`swarm_interface.processes.reclaim_stale_segments`).
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from swarm_interface.processes import die_with_parent, reclaim_stale_segments


@dataclass(frozen=True)
class NodeSpec:
    """A node to run: its ROS name (for messages and its log file), its Python module and extra ROS arguments."""

    name: str
    module: str
    args: tuple[str, ...] = ()
    """Arguments after ``--ros-args --params-file FILE``, e.g. ``("-r", "__ns:=/robot_0")``."""


def describe_exit(code: int) -> str:
    """``exit code 2`` or ``killed by SIGKILL`` for a Popen return code."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class NodeProcess:
    """One running node process."""

    def __init__(self, spec: NodeSpec, *, params_file: Path, log_dir: Path, env: Mapping[str, str],
                 extra_args: Sequence[str] = ()):
        self.spec = spec
        self.log_path = log_dir / f"{spec.name}.log"
        self._log = open(self.log_path, "wb")
        cmd = [sys.executable, "-u", "-m", spec.module, "--ros-args", "--params-file", str(params_file), *spec.args,
               *extra_args]
        self.popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                      env=dict(env), start_new_session=True, preexec_fn=die_with_parent)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def log_tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of the node's output."""
        self._log.flush()
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def close(self) -> None:
        self._log.close()


class Supervisor:
    """Starts a set of nodes, reports the first one that exits, stops them all."""

    def __init__(self, specs: Sequence[NodeSpec], *, params_file: Path, log_dir: Path, env: Mapping[str, str]):
        self.specs = tuple(specs)
        self.params_file = params_file
        self.log_dir = log_dir
        self.env = env
        self.processes: list[NodeProcess] = []
        self.reclaimed: list[Path] = []
        """Files of dead FastDDS processes removed from /dev/shm at :meth:`start`."""

    def start(self) -> None:
        """Reclaim stale FastDDS shared memory, then start every node (in the given order)."""
        self.reclaimed = reclaim_stale_segments()
        for spec in self.specs:
            self.processes.append(NodeProcess(spec, params_file=self.params_file, log_dir=self.log_dir, env=self.env))

    def exited(self) -> NodeProcess | None:
        """The first node process that has exited, or None while all run."""
        for proc in self.processes:
            if proc.poll() is not None:
                return proc
        return None

    def stop(self, *, grace: float = 5.0, term_grace: float = 2.0) -> dict[str, int]:
        """Stop every node: SIGINT, wait ``grace`` s, SIGTERM, wait ``term_grace`` s, SIGKILL.

        Returns each node's exit code (negative: the signal that ended it).
        """
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, term_grace), (signal.SIGKILL, 5.0)):
            running = [p for p in self.processes if p.poll() is None]
            if not running:
                break
            for proc in running:
                try:
                    proc.popen.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(p.poll() is None for p in running):
                time.sleep(0.05)
        codes = {}
        for proc in self.processes:
            try:
                codes[proc.name] = proc.popen.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                codes[proc.name] = -int(signal.SIGKILL)
            proc.close()
        return codes


def install_stop_handlers(callback) -> dict[int, object]:
    """Call ``callback(signum)`` on SIGINT and SIGTERM; returns the previous handlers."""
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, lambda signum, frame: callback(signum))
    return previous


def restore_handlers(previous: Mapping[int, object]) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)



def watch(supervisor: Supervisor, executor, stop_request: Sequence[int], *, prog: str, status_line,
          status_period: float, duration: float | None = None, check=None) -> NodeProcess | None:
    """Spin ``executor`` and print ``status_line()`` every ``status_period`` s until a stop request,
    ``duration`` wall seconds, or a child's exit.

    Returns the child that exited (its exit and log tail already printed), else None. ``check()`` runs
    on every turn and may raise to end the watch (a verb's own fault, e.g. a busy domain).
    """
    interactive = sys.stdout.isatty()
    start = next_status = time.monotonic()
    try:
        while not stop_request:
            executor.spin_once(timeout_sec=0.05)
            if check is not None:
                check(time.monotonic() - start)
            dead = supervisor.exited()
            if dead is not None:
                if interactive:
                    print()
                print(f"{prog}: node {dead.name} (pid {dead.pid}) exited unexpectedly "
                      f"({describe_exit(dead.poll())}); stopping the others", file=sys.stderr)
                tail = dead.log_tail()
                if tail:
                    print(f"--- last lines of {dead.log_path}:\n{tail}", file=sys.stderr)
                return dead
            now = time.monotonic()
            if now >= next_status:
                next_status = now + status_period
                print(("\r\033[K" if interactive else "") + f"{prog}: " + status_line(),
                      end="" if interactive else "\n", flush=True)
            if duration is not None and now - start >= duration:
                break
        return None
    finally:
        if interactive:
            print()
