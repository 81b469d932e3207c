"""Start local lock-step simulator nodes as child processes (for ``--launch-sim-nodes``, tests, benchmarks).

On other hosts, start them by hand with the same parameters::

    python -m swarm_sim_node.lockstep_node --ros-args -r __node:=lockstep_0 \\
        -p envs:=64 -p robots:=3 -p arena_file:=ros2_ws/config/arenas/aggregation.json
"""
from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path


def lockstep_command(name: str, *, envs: int, robots: int, arena_file: str | Path, physics_dt: float = 0.1,
                     control_period: float = 1.0, protection: bool = False) -> list[str]:
    """The command line of one lock-step node named ``name`` (its topics are ``/<name>/...``)."""
    return [sys.executable, "-m", "swarm_sim_node.lockstep_node", "--ros-args", "-r", f"__node:={name}",
            "-p", f"envs:={int(envs)}", "-p", f"robots:={int(robots)}", "-p", f"arena_file:={arena_file}",
            "-p", f"physics_dt:={float(physics_dt)}", "-p", f"control_period:={float(control_period)}",
            "-p", f"protection:={str(bool(protection)).lower()}",
            "--log-level", "warn"]


@contextlib.contextmanager
def lockstep_nodes(shards: Sequence[int], *, robots: int, arena_file: str | Path, physics_dt: float = 0.1,
                   control_period: float = 1.0, protection: bool = False,
                   prefix: str = "lockstep") -> Iterator[list[str]]:
    """Run one lock-step node per entry of ``shards`` (its env count); yields their names; stops them after."""
    names = [f"{prefix}_{k}" for k in range(len(shards))]
    procs = []
    try:
        for name, envs in zip(names, shards):
            procs.append(subprocess.Popen(lockstep_command(name, envs=envs, robots=robots, arena_file=arena_file,
                                                           physics_dt=physics_dt, control_period=control_period,
                                                           protection=protection)))
        yield names
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
