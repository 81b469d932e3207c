"""Run the benchmarks, print a table and merge the records into ``build/bench.json``.

Usage: ``python benchmarks/run.py [--only NAME ...] [--quick] [--output PATH]`` (``make bench``
runs all of them). Each name in :data:`MODULES` is a module of this directory exposing
``run() -> list[dict]`` (optionally ``run(*, quick=False)``); each record is::

    {"benchmark": str, "params": {...}, "value": float, "unit": str,
     "baseline": str | None, "baseline_value": float | None, "ratio": float | None}

The harness adds ``"module"`` (the module's name) so that a later run can merge: the
records of the modules run this time replace theirs in the file, those of the other
modules are kept. A module that raises is reported, keeps its old records, and makes
the exit status 1; the other modules still run.
"""
from __future__ import annotations

import argparse
import importlib
import inspect
import json
import math
import numbers
import sys
import time
import traceback
from pathlib import Path

MODULES = ["sim_engine", "training", "sim_node", "ui_node", "controller", "faults", "faults_load", "faults_resume"]
"""Benchmark modules, in the order they run."""
REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUTPUT = REPO_ROOT / "build" / "bench.json"
TEXT_KEYS = {"benchmark": False, "unit": False, "baseline": True}
"""String fields of a record, and whether each may be null."""
NUMBER_KEYS = {"value": False, "baseline_value": True, "ratio": True}


def check_record(record: dict, module: str) -> dict:
    """A validated copy of one record (numbers as float, ``module`` added); ValueError naming the bad field."""
    if not isinstance(record, dict):
        raise ValueError(f"{module}: a record must be a dict, got {type(record).__name__}")
    name = record.get("benchmark")
    missing = (TEXT_KEYS.keys() | NUMBER_KEYS.keys() | {"params"}) - record.keys()
    if missing:
        raise ValueError(f"{module}: record {name!r} lacks {sorted(missing)}")
    out = dict(record, module=module)
    if not isinstance(out["params"], dict):
        raise ValueError(f"{module}: record {name!r} params must be a dict")
    for key, nullable in TEXT_KEYS.items():
        if not (isinstance(out[key], str) or (nullable and out[key] is None)):
            raise ValueError(f"{module}: record {name!r} {key} must be a string, got {out[key]!r}")
    for key, nullable in NUMBER_KEYS.items():
        if nullable and out[key] is None:
            continue
        if isinstance(out[key], (bool, str)) or not isinstance(out[key], numbers.Real) or not math.isfinite(out[key]):
            raise ValueError(f"{module}: record {name!r} {key} must be a finite number, got {out[key]!r}")
        out[key] = float(out[key])
    return out


def run_module(name: str, *, quick: bool) -> list[dict]:
    """Import ``name`` from this directory and return its checked records."""
    module = importlib.import_module(name)
    accepts_quick = "quick" in inspect.signature(module.run).parameters
    records = module.run(quick=quick) if accepts_quick else module.run()
    return [check_record(r, name) for r in records]


def load_records(path: Path) -> list[dict]:
    """The records already in ``path`` ([] if it does not exist); ValueError if it is not a JSON list."""
    if not path.exists():
        return []
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON ({exc}); delete it or pass --output") from None
    if not isinstance(data, list):
        raise ValueError(f"{path} must hold a JSON list of records, got {type(data).__name__}")
    return data


def merge(old: list[dict], new: list[dict], replaced: set[str]) -> list[dict]:
    """``old`` without the records of the ``replaced`` modules, followed by ``new``."""
    return [r for r in old if r.get("module") not in replaced] + new


def format_number(value: float | None) -> str:
    if value is None:
        return "-"
    if abs(value) >= 100:
        return f"{value:,.0f}"
    return f"{value:.3g}"


def format_params(params: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.items() if k != "timing")


def table(records: list[dict]) -> str:
    """A fixed-width text table of the records."""
    header = ("benchmark", "params", "value", "unit", "baseline", "baseline value", "ratio")
    rows = [header] + [(r["benchmark"], format_params(r["params"]), format_number(r["value"]), r["unit"],
                        r["baseline"] or "-", format_number(r["baseline_value"]),
                        "-" if r["ratio"] is None else f"{r['ratio']:.2f}x") for r in records]
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    right = {2, 5, 6}
    lines = ["  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(row, widths))).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Run the SwarmGAIL benchmarks and write build/bench.json.")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=MODULES, help="run only these modules")
    parser.add_argument("--quick", action="store_true", help="short timings (a smoke run; numbers are noisy)")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="records file (merged into)")
    args = parser.parse_args(argv)
    names = args.only or MODULES
    try:
        old = load_records(args.output)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    new, ran, failed = [], set(), []
    for name in names:
        print(f"== {name}", flush=True)
        start = time.perf_counter()
        try:
            records = run_module(name, quick=args.quick)
        except Exception:  # one broken benchmark must not lose the others' results
            traceback.print_exc()
            failed.append(name)
            continue
        print(f"   {len(records)} records in {time.perf_counter() - start:.1f} s", flush=True)
        new += records
        ran.add(name)

    if new:
        print()
        print(table(new))
    merged = merge(old, new, ran)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(merged, indent=1) + "\n")
    print(f"\nwrote {len(merged)} records ({len(new)} new) to {args.output}")
    if failed:
        print(f"FAILED: {', '.join(failed)} (their previous records were kept)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
