"""``swarmgail evaluate RUN [RUN...]``: returns of the demonstrations, first and final policies; CSV and violins.

Every policy is evaluated ``eval_episodes`` (5) times in simulation from its exported
files (numpy runtime). Writes ``OUT/returns.csv`` and per mission
``OUT/returns_<mission>.png`` plus ``OUT/returns.png`` (all missions), coloured by
demonstration source like the paper's figure. Each file is written atomically; a failed
write (a full disk) ends the command with exit status 1 and one line naming the file, the
error and the files written in full before it.
"""
from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", metavar="RUN", help="run directories (runs/NAME)")
    parser.add_argument("--out", default="runs/evaluation", help="output directory (default: runs/evaluation)")
    parser.add_argument("--protection", action=argparse.BooleanOptionalAction, default=None,
                        help="evaluate with (or without) the real robots' hardware protection layer in the "
                             "simulator (default: as each run was trained)")


def run(args: argparse.Namespace) -> int:
    from gail_trainer.evaluation import evaluate_runs
    from swarm_interface.atomic import WriteError, describe

    written: list = []

    def failed(exc: OSError) -> int:
        kept = (f"written in full before it: {', '.join(str(p) for p in written)}" if written
                else "nothing was written")
        print(f"swarmgail evaluate: error: {describe(exc)}; {kept}", file=sys.stderr)
        return 1

    try:
        rows, paths = evaluate_runs(args.runs, args.out, args.protection, written=written)
    except WriteError as exc:
        return failed(exc)
    except (FileNotFoundError, ValueError) as exc:
        print(f"swarmgail evaluate: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # creating OUT
        return failed(exc)
    table = defaultdict(list)
    for r in rows:
        table[(r.mission, r.source, r.run, r.stage)].append(r.ret)
    print(f"{'mission':18} {'source':9} {'stage':14} {'mean':>9} {'std':>8}  run")
    for (mission, source, run_dir, stage), values in table.items():
        print(f"{mission:18} {source:9} {stage:14} {np.mean(values):9.3f} {np.std(values):8.3f}  {run_dir}")
    for p in paths:
        print(f"wrote {p}")
    return 0
