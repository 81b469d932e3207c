"""The paper's experiment grid on Ray, and its report.

:mod:`.grid` lists the jobs (PPO runs, GAIL runs, evaluations, trivial policies) with
their dependencies; :mod:`.engine` runs them on a local or remote Ray cluster and
resumes an interrupted grid; :mod:`.report` writes ``REPORT.md`` from the results;
:func:`run_experiment` does all three (``swarmgail experiment``).
"""
from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from swarm_interface.atomic import atomic_write_text

from .grid import ExperimentSpec, build_jobs


def run_experiment(spec: ExperimentSpec, *, address: str | None = None, num_cpus: int | None = None,
                   report: Callable[[str], None] = print, interval: float = 10.0):
    """Run (or resume) the grid of ``spec``, then write its report; (progress counts, REPORT.md path)."""
    from .engine import run_jobs
    from .report import write_report

    jobs = build_jobs(spec)
    out = Path(spec.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "experiment.json", json.dumps(
        {"spec": spec.to_dict(), "jobs": [{"id": j.id, "kind": j.kind, "deps": list(j.deps), "key": j.key,
                                           "params": j.params} for j in jobs]}, indent=1) + "\n")
    progress = run_jobs(jobs, out, address=address, num_cpus=num_cpus, report=report, interval=interval)
    return progress, write_report(spec)
