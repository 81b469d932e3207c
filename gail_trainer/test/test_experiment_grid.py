"""A tiny experiment grid through the real Ray engine: two GAIL runs in parallel, one killed and resumed.

The first engine session runs the grid with a worker that dies (``os._exit``) right after
run 0's checkpoint of round 2, as a power cut would kill it; run 1, its evaluation and the
trivial policies finish. The second session skips those, resumes run 0 at round 2 and
evaluates it. The report's table must then show the runs' evaluation CSV files.
"""
from __future__ import annotations

import functools
import json
import os
import re
import sys

import numpy as np
import pytest

from gail_trainer.evaluation import read_csv
from gail_trainer.experiment.engine import run_jobs
from gail_trainer.experiment.grid import ExperimentSpec, build_jobs, run_dir
from gail_trainer.experiment.jobs import EVALUATION_CSV, run_job
from gail_trainer.experiment.report import write_report
from gail_trainer.run_files import RunFiles, read_rounds

TINY = {"envs": 2, "timesteps": 4 * 2 * 3 * 51, "snapshots": 4, "n_epochs": 1}
"""4 rounds of 2 envs, a snapshot and checkpoint after each."""


def interrupt_after(job, *, target: str, at_round: int, flag: str) -> dict:
    """Run ``job``; the first time ``target`` runs, its worker process dies right after checkpoint ``at_round``."""
    if job.id == target and not os.path.exists(flag):
        open(flag, "w").close()
        from gail_trainer.training import RoundRunner

        original = RoundRunner.checkpoint

        def checkpoint(self, round_: int) -> None:
            original(self, round_)
            if round_ == at_round:
                os._exit(3)

        RoundRunner.checkpoint = checkpoint
    return run_job(job)


@pytest.fixture(scope="module")
def local_ray():
    import ray
    import ray.cloudpickle

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    # Ray runs its workers at niceness 15: beside busy processes they would get almost no CPU
    os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def table_rows(report: str) -> dict[tuple[str, str, str], list[str]]:
    """(mission, source, variant) -> cells of the report's score table."""
    rows = {}
    for line in report.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 11 and cells[0] not in ("mission", "---"):
            rows[tuple(cells[:3])] = cells[3:]
    return rows


def mean_std_n(values) -> tuple[float, float, int]:
    return float(np.mean(values)), float(np.std(values)), len(values)


def parse_cell(text: str) -> tuple[float, float, int]:
    m = re.fullmatch(r"(-?[\d.]+) ± ([\d.]+) \((\d+)\)", text)
    assert m, text
    return float(m[1]), float(m[2]), int(m[3])


def test_tiny_grid_runs_in_parallel_resumes_a_killed_run_and_reports_its_csvs(local_ray, tmp_path):
    spec = ExperimentSpec(out=str(tmp_path / "grid"), missions=("full_speed",), sources=("scripted",), runs=2,
                          eval_episodes=2, trivial_episodes=2, overrides=TINY)
    jobs = build_jobs(spec)
    assert [j.kind for j in jobs] == ["trivial", "gail", "eval", "gail", "eval"]
    target = "gail/paper/full_speed/scripted/0"
    lines: list[str] = []
    runner = functools.partial(interrupt_after, target=target, at_round=2, flag=str(tmp_path / "interrupted"))

    first = run_jobs(jobs, spec.out, runner=runner, report=lines.append, interval=0.5)
    assert (first.done, first.failed, first.blocked) == (3, 1, 1), lines
    killed = RunFiles(run_dir(spec.out, "paper", "full_speed", "scripted", 0))
    assert killed.latest_checkpoint()[0] == 2 and not killed.policy.exists()
    assert not next(j for j in jobs if j.id == target).marker(spec.out).exists()
    assert any(re.search(r"\d+/5 done .*, 2 running, \d+ left; ETA", line) for line in lines), lines
    finished = {j.id: j.marker(spec.out).read_text() for j in jobs if j.marker(spec.out).exists()}

    second = run_jobs(jobs, spec.out, report=lines.append, interval=0.5)
    assert (second.done, second.skipped, second.failed) == (5, 3, 0)
    assert {i: jobs[0].marker(spec.out).parent.joinpath(i.replace("/", "__") + ".json").read_text()
            for i in finished} == finished  # not rerun
    marker = json.loads(next(j for j in jobs if j.id == target).marker(spec.out).read_text())
    assert marker["result"]["resumed_at_round"] == 2
    assert [int(r["round"]) for r in read_rounds(killed.rounds_csv)] == [0, 1, 2, 3]

    report = write_report(spec).read_text()
    rows = table_rows(report)
    row = rows[("full_speed", "scripted", "paper")]
    evals = [read_csv(run_dir(spec.out, "paper", "full_speed", "scripted", s) / EVALUATION_CSV) for s in (0, 1)]
    demo = {(r.episode, r.ret) for rows_ in evals for r in rows_ if r.stage == "demonstration"}
    expected = [mean_std_n([ret for _, ret in sorted(demo)])]
    expected += [mean_std_n([r.ret for rows_ in evals for r in rows_ if r.stage == stage])
                 for stage in ("first", "final")]
    for text, (mean, std, n) in zip(row[:3], expected):
        got = parse_cell(text)
        assert got[2] == n and got[0] == pytest.approx(mean, abs=0.006) and got[1] == pytest.approx(std, abs=0.006)
    assert expected[0][2] == 5 and expected[1][2] == 4  # 5 demonstration rollouts; 2 runs x 2 evaluations
    assert "stand_still" in report and (tmp_path / "grid" / "plots" / "returns_full_speed.png").is_file()
