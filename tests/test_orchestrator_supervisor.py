"""The orchestrator's supervisor stopping children that do not listen, and children outliving a killed parent.

Children are :mod:`stubborn_process` (started exactly as nodes are, ``python -m module
--ros-args --params-file ...``): each ignores the signals it is told to and leaves a
marker file for every signal it receives, so the test reads what reached it, not how
long anything took. Waits are for conditions (files, process exits) with a deadline.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from ros_system import wait_until

from swarmgail.orchestrator import NodeSpec, Supervisor

TESTS = Path(__file__).parent
STUBBORN = NodeSpec("stubborn", "stubborn_process")


def child_env(out: Path, ignore: str) -> dict[str, str]:
    path = os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path, "STUBBORN_DIR": str(out), "STUBBORN_IGNORE": ignore}


def gone(pid: int) -> bool:
    """The process has exited (a zombie that nobody has reaped yet counts as exited)."""
    try:
        os.kill(pid, 0)
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (ProcessLookupError, FileNotFoundError):
        return True
    return state == "Z"


def received(out: Path, pid: int) -> set[str]:
    return {p.suffix[1:] for p in out.glob(f"{pid}.*")} - {"ready"}


@pytest.mark.parametrize("ignore, code, signals", [
    ("", 128 + signal.SIGINT, {"SIGINT"}),
    ("SIGINT", 128 + signal.SIGTERM, {"SIGINT", "SIGTERM"}),
    ("SIGINT,SIGTERM", -signal.SIGKILL, {"SIGINT", "SIGTERM"}),
], ids=["listens", "ignores-SIGINT", "ignores-SIGINT-and-SIGTERM"])
def test_stop_escalates_sigint_sigterm_sigkill_until_the_child_is_gone(tmp_path, ignore, code, signals):
    params = tmp_path / "params.yaml"
    params.write_text("{}\n")
    supervisor = Supervisor([STUBBORN], params_file=params, log_dir=tmp_path, env=child_env(tmp_path, ignore))
    supervisor.start()
    pid = supervisor.processes[0].pid
    try:
        wait_until(lambda: (tmp_path / f"{pid}.ready").exists(), 30, "the child's signal handlers")
    finally:
        codes = supervisor.stop(grace=0.5, term_grace=0.5)
    assert codes == {"stubborn": code}, supervisor.processes[0].log_tail()
    assert received(tmp_path, pid) == signals
    assert gone(pid)


PARENT = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    from swarmgail.orchestrator import NodeSpec, Supervisor
    out = Path(sys.argv[1])
    (out / "params.yaml").write_text("{}\\n")
    env = {**os.environ, "STUBBORN_DIR": str(out), "STUBBORN_IGNORE": "SIGINT"}
    supervisor = Supervisor([NodeSpec("stubborn", "stubborn_process")], params_file=out / "params.yaml",
                            log_dir=out, env=env)
    supervisor.start()
    print(supervisor.processes[0].pid, flush=True)
    time.sleep(3600)
""")


def test_children_of_a_killed_orchestrator_are_told_to_stop_and_do(tmp_path):
    """SIGKILL leaves the orchestrator no chance to stop its children: the parent-death signal must."""
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                              env=child_env(tmp_path, ""))
    try:
        child = int(parent.stdout.readline())
        wait_until(lambda: (tmp_path / f"{child}.ready").exists(), 30, "the child's signal handlers")
        parent.send_signal(signal.SIGKILL)
        assert parent.wait(10) == -signal.SIGKILL
        wait_until(lambda: gone(child), 30, "the orphaned child to exit")
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
    assert received(tmp_path, child) == {"SIGTERM"}  # not SIGINT, which this child ignores
