"""Start local lock-step simulator nodes as child processes (for ``--launch-sim-nodes``, tests, benchmarks).

Before it starts them, :func:`lockstep_nodes` refuses a domain where a node of one of
their names already runs (a second trainer's nodes: both trainers' requests and replies
would mix) with :class:`swarm_interface.domain.DomainBusy`, and reclaims the shared memory
of dead DDS processes. The children die with the trainer, however it dies
(:func:`swarm_interface.processes.die_with_parent`).

On other hosts, start them by hand with the same parameters::

    python -m swarm_sim_node.lockstep_node --ros-args -r __node:=lockstep_0 \\
        -p envs:=64 -p robots:=3 -p arena_file:=ros2_ws/config/arenas/aggregation.json
"""
from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from swarm_bags.trajectories import load_demonstration
from swarm_interface.domain import refuse_busy_domain
from swarm_interface.processes import die_with_parent, reclaim_stale_segments
from swarm_robot.arena import arena_to_json

from .swarm_task import is_bag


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
                   control_period: float = 1.0, protection: bool = False, prefix: str = "lockstep",
                   check_domain: bool = True) -> Iterator[list[str]]:
    """Run one lock-step node per entry of ``shards`` (its env count); yields their names; stops them after.

    Raises :class:`~swarm_interface.domain.DomainBusy` (``check_domain``) when nodes of these
    names already run in the ROS domain. ``arena_file`` may also be a demonstration bag (see
    :func:`gail_trainer.swarm_task.mission_arena`).
    """
    names = [f"{prefix}_{k}" for k in range(len(shards))]
    if check_domain:
        refuse_busy_domain(starting=f"this trainer's lock-step node(s) {', '.join(names)}", clock=False,
                           info_topics=[f"/{n}/info" for n in names],
                           request_topics=[f"/{n}/request" for n in names])
    reclaim_stale_segments()
    procs = []
    scratch = contextlib.ExitStack()
    if is_bag(arena_file):  # the arena a demonstration was recorded in, as a file for the nodes
        folder = Path(scratch.enter_context(tempfile.TemporaryDirectory(prefix="swarmgail-arena-")))
        arena = load_demonstration(arena_file).session.arena_object()
        arena_file = folder / "arena.json"
        arena_file.write_text(arena_to_json(arena))
    try:
        for name, envs in zip(names, shards):
            procs.append(subprocess.Popen(lockstep_command(name, envs=envs, robots=robots, arena_file=arena_file,
                                                           physics_dt=physics_dt, control_period=control_period,
                                                           protection=protection),
                                          preexec_fn=die_with_parent))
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
        scratch.close()
