"""``swarmgail experiment``: the paper's grid (PPO demonstrations, GAIL runs, evaluations) on Ray, and its report.

Examples::

    swarmgail experiment --missions all --sources scripted,ppo --runs 5 --out results/paper
    swarmgail experiment --quick --out results/quick
    swarmgail experiment --out results/paper --address ray://head:10001      # the same grid on a cluster
    swarmgail experiment --missions controlled_speed,dispersion --variants paper,spectral_norm --out results/beyond

Rerunning the same command resumes an interrupted grid: finished jobs are skipped and
a half-finished run resumes from its checkpoint. Writes ``OUT/REPORT.md`` (see
``gail_trainer.experiment.report``); ``--report-only`` rewrites it from what has run.
Every file is written atomically. A job that cannot write a file (a full disk) stops the
session: the running jobs are cancelled and the command exits 1 with one line naming the
job, the file and the error, and how many jobs' records are kept; the jobs without a
record run again on the next session.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from swarm_robot.missions import MISSIONS


def _names(text: str, allowed) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    return tuple(allowed) if names == ("all",) else names


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from gail_trainer.experiment.grid import PAPER_SOURCES, SOURCES, VARIANTS

    parser.add_argument("--missions", default="all", help=f"comma-separated missions or all ({', '.join(MISSIONS)})")
    parser.add_argument("--sources", default=",".join(PAPER_SOURCES),
                        help=f"demonstration sources: {', '.join(SOURCES)} (human: the shipped hand demonstrations "
                             "bags/<mission>/hand, where there is one; default scripted,ppo)")
    parser.add_argument("--runs", type=int, default=None, help="GAIL runs (seeds) per cell (default: 5, quick: 2)")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="seeds of every cell: FIRST_SEED .. FIRST_SEED + runs - 1 "
                             "(default 0; e.g. 100 for held-out seeds)")
    parser.add_argument("--variants", default="paper",
                        help=f"trainer variants, comma-separated or all ({', '.join(VARIANTS)}; default paper)")
    parser.add_argument("--out", required=True, help="experiment directory (results/NAME)")
    parser.add_argument("--quick", action="store_true", help="small budgets (see gail_trainer.experiment.grid.PRESETS)")
    parser.add_argument("--address", default=None,
                        help="Ray cluster to run on (default: RAY_ADDRESS, else a local Ray on this machine's cores)")
    parser.add_argument("--cpus", type=int, default=None, help="cores of the local Ray (default: all)")
    parser.add_argument("--scale-robots", default="",
                        help="scaling study: also evaluate the policies with these swarm sizes, e.g. 6,12,24")
    parser.add_argument("--report-only", action="store_true", help="only rewrite REPORT.md from the results on disk")
    parser.add_argument("--compare-with", default=None, metavar="DIR",
                        help="another experiment directory whose scores the report sets beside these, cell by cell")
    parser.add_argument("--notes", default=None, metavar="FILE",
                        help="a markdown file the report includes after its header")


def _kept(spec) -> str:
    """The job records on disk, for the one line of a failed write."""
    from gail_trainer.experiment.engine import done_jobs
    from gail_trainer.experiment.grid import build_jobs

    jobs = build_jobs(spec)
    return (f"kept: the records of {done_jobs(jobs, spec.out)} of {len(jobs)} jobs done "
            f"({Path(spec.out) / 'jobs'}); the same command runs the others")


def run(args: argparse.Namespace) -> int:
    from gail_trainer.experiment import run_experiment
    from gail_trainer.experiment.engine import EngineStartError, ExperimentConflict, JobWriteError
    from gail_trainer.experiment.grid import SOURCES, VARIANTS, ExperimentSpec
    from gail_trainer.experiment.report import write_report
    from gail_trainer.run_files import RunConflict
    from swarm_interface.atomic import describe

    try:
        spec = ExperimentSpec(out=args.out, missions=_names(args.missions, MISSIONS),
                              sources=_names(args.sources, SOURCES), runs=args.runs, first_seed=args.first_seed,
                              preset="quick" if args.quick else "full", variants=_names(args.variants, VARIANTS),
                              scale_robots=tuple(int(n) for n in args.scale_robots.split(",") if n.strip()))
    except ValueError as exc:
        print(f"swarmgail experiment: {exc}", file=sys.stderr)
        return 2
    if args.report_only:
        if not (Path(args.out) / "experiment.json").is_file():
            print(f"swarmgail experiment: {args.out} holds no experiment (no experiment.json)", file=sys.stderr)
            return 1
        try:
            print(f"wrote {write_report(spec, compare_with=args.compare_with, notes=args.notes)}")
        except FileNotFoundError as exc:
            print(f"swarmgail experiment: {exc}", file=sys.stderr)
            return 1
        except OSError as exc:
            print(f"swarmgail experiment: error: {describe(exc)}; {_kept(spec)}", file=sys.stderr)
            return 1
        return 0
    signal.signal(signal.SIGTERM, _interrupt)  # a batch system's stop ends the session as Ctrl-C does
    try:
        progress, report = run_experiment(spec, address=args.address, num_cpus=args.cpus,
                                          report=lambda line: print(line, flush=True))
    except (ExperimentConflict, RunConflict, ValueError, EngineStartError) as exc:
        print(f"swarmgail experiment: {exc}", file=sys.stderr)
        return 1
    except JobWriteError as exc:
        print(f"swarmgail experiment: error: {describe(exc.error)} (job {exc.job_id}); {_kept(spec)}",
              file=sys.stderr)
        return 1
    except OSError as exc:  # the driver's own files: experiment.json, engine.jsonl, REPORT.md, scores.csv, plots
        print(f"swarmgail experiment: error: {describe(exc)}; {_kept(spec)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("swarmgail experiment: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    print(f"wrote {report}")
    return 1 if progress.failed or progress.blocked else 0
