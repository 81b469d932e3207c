"""The report of an experiment directory: ``REPORT.md``, ``scores.csv`` and the violin plots in ``plots/``.

Per (variant, mission, source) cell, from the runs' ``evaluation.csv`` and ``features.npz``:

* returns of the demonstrations (each distinct rollout once), of the initial policies
  (``pi_0``) and of the final ones: mean, std and n (evaluations over all runs);
* the normalised score ``(F - I) / (D - I)`` of the mean final (F), initial (I) and
  demonstration (D) returns, with a 95 % bootstrap confidence interval over runs
  (runs resampled with replacement; F and I from the same resampled runs);
* the score against the best trivial policy that is not the demonstrated behaviour,
  ``(F - B) / (D - B)`` with B that policy's mean return: 1 = as good as the
  demonstration, 0 = no better than a swarm that does something trivial;
* the feature distance (:mod:`.feature_distance`) of the final and initial policies
  and of each trivial policy to the demonstrations (mean over runs), with per-feature
  scales from the demonstrations and the mission's trivial rollouts.

Every file is written atomically (:mod:`swarm_interface.atomic`).
"""
from __future__ import annotations

import csv
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import bootstrap

from swarm_interface.atomic import atomic_open, atomic_write_text
from swarm_robot.missions import MISSIONS

from ..evaluation import EvalRow, plot_violins, read_csv, save_figure
from .engine import load_marker
from .feature_distance import feature_distance, feature_scales, pooled
from .grid import ExperimentSpec, Job, build_jobs, cells, run_dir, trivial_dir
from .jobs import EVALUATION_CSV, FEATURES_NPZ, TRIVIAL_CSV, read_trivial_csv
from .trivial import TRIVIAL_POLICIES, baseline_candidates

BOOTSTRAP = 2000
"""Bootstrap resamples of the confidence intervals."""
TARGET = 0.9
"""The issue's goal for both normalised scores."""


@dataclass
class Cell:
    """The evaluated runs of one (variant, mission, source)."""

    variant: str
    mission: str
    source: str
    demo: list[float] = field(default_factory=list)
    first: dict[int, list[float]] = field(default_factory=dict)
    final: dict[int, list[float]] = field(default_factory=dict)
    features: dict[int, dict[str, np.ndarray]] = field(default_factory=dict)
    """seed -> {"demonstration", "first", "final"} features (T+1, E, 23)."""

    @property
    def seeds(self) -> list[int]:
        return sorted(self.final)


@dataclass(frozen=True)
class Score:
    value: float
    low: float | None
    high: float | None

    def text(self) -> str:
        if not np.isfinite(self.value):
            return "-"
        ci = f" [{self.low:.2f}, {self.high:.2f}]" if self.low is not None else ""
        return f"{self.value:.2f}{ci}"


def load_cell(out: str | Path, variant: str, mission: str, source: str, seeds: Sequence[int]) -> Cell:
    """The evaluation files of the cell's runs that exist."""
    cell = Cell(variant, mission, source)
    seen = set()
    for seed in seeds:
        path = run_dir(out, variant, mission, source, seed)
        if not (path / EVALUATION_CSV).is_file():
            continue
        rows = read_csv(path / EVALUATION_CSV)
        for r in rows:
            if r.stage == "demonstration" and (r.episode, r.ret) not in seen:
                seen.add((r.episode, r.ret))
                cell.demo.append(r.ret)
        cell.first[seed] = [r.ret for r in rows if r.stage == "first"]
        cell.final[seed] = [r.ret for r in rows if r.stage == "final"]
        if (path / FEATURES_NPZ).is_file():
            with np.load(path / FEATURES_NPZ) as data:
                cell.features[seed] = {k: data[k] for k in data.files}
    return cell


def load_trivial(out: str | Path, mission: str) -> tuple[dict[str, list[float]], dict[str, np.ndarray]]:
    """Returns and features of the mission's trivial policies (empty if not run yet)."""
    path = trivial_dir(out, mission)
    if not (path / TRIVIAL_CSV).is_file():
        return {}, {}
    with np.load(path / FEATURES_NPZ) as data:
        return read_trivial_csv(path / TRIVIAL_CSV), {k: data[k] for k in data.files}


def ratio_score(final: Sequence[float], reference: Sequence[float] | float, demo: float, *,
                rng: np.random.Generator, n_boot: int = BOOTSTRAP) -> Score:
    """``(mean(final) - mean(reference)) / (demo - mean(reference))`` with a bootstrap CI over runs.

    ``final`` (and ``reference`` when it is per run, same length) hold one mean return
    per run; a scalar ``reference`` is fixed (a trivial policy's mean).
    """
    final = np.asarray(final, dtype=np.float64)
    per_run = not np.isscalar(reference)
    ref = np.asarray(reference, dtype=np.float64)

    def score(f: np.ndarray, r: np.ndarray | float, axis: int = -1) -> np.ndarray:
        r = np.mean(r, axis=axis) if per_run else float(ref)
        denom = demo - r
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.abs(denom) > 1e-9, (np.mean(f, axis=axis) - r) / denom, np.nan)

    if final.size == 0:
        return Score(np.nan, None, None)
    value = float(score(final, ref))
    if final.size < 2 or not np.isfinite(value):
        return Score(value, None, None)
    data = (final, ref) if per_run else (final,)
    statistic = score if per_run else (lambda f, axis=-1: score(f, ref, axis))
    ci = bootstrap(data, statistic, paired=per_run, vectorized=True, n_resamples=n_boot, confidence_level=0.95,
                   method="percentile", random_state=rng).confidence_interval
    return Score(value, float(ci.low), float(ci.high))


def mean_std_n(values: Sequence[float]) -> str:
    """``mean ± std (n)`` of the values (population std), or ``-``."""
    v = np.asarray(values, dtype=np.float64)
    return f"{v.mean():.2f} ± {v.std():.2f} ({v.size})" if v.size else "-"


@dataclass
class CellSummary:
    cell: Cell
    score: Score
    trivial_score: Score
    baseline: str
    distance_final: float
    distance_first: float
    distance_trivial: dict[str, float]

    @property
    def baseline_distances(self) -> dict[str, float]:
        """Feature distances of the trivial policies that are not the demonstrated behaviour."""
        keep = baseline_candidates(self.cell.mission)
        return {n: d for n, d in self.distance_trivial.items() if n in keep}


def summarise(cell: Cell, trivial_returns: dict[str, list[float]], trivial_features: dict[str, np.ndarray], *,
              seed: int = 0) -> CellSummary:
    """Scores and feature distances of one cell."""
    rng = np.random.default_rng(seed)
    seeds = cell.seeds
    demo = float(np.mean(cell.demo)) if cell.demo else np.nan
    final = [float(np.mean(cell.final[s])) for s in seeds]
    first = [float(np.mean(cell.first[s])) for s in seeds]
    score = ratio_score(final, first, demo, rng=rng)
    candidates = [n for n in baseline_candidates(cell.mission) if n in trivial_returns]
    baseline = max(candidates, key=lambda n: np.mean(trivial_returns[n])) if candidates else ""
    trivial_score = (ratio_score(final, float(np.mean(trivial_returns[baseline])), demo, rng=rng) if baseline
                     else Score(np.nan, None, None))
    distances: dict[str, list[float]] = {"final": [], "first": []}
    d_trivial: dict[str, float] = {}
    with_features = [s for s in seeds if s in cell.features]
    if with_features:
        demo_samples = pooled(cell.features[with_features[0]]["demonstration"])
        scales = feature_scales(demo_samples, [pooled(f) for f in trivial_features.values()])
        for s in with_features:
            for stage in ("final", "first"):
                distances[stage].append(feature_distance(pooled(cell.features[s][stage]), demo_samples, scales))
        d_trivial = {n: feature_distance(pooled(f), demo_samples, scales) for n, f in trivial_features.items()}
    return CellSummary(cell, score, trivial_score, baseline,
                       float(np.mean(distances["final"])) if distances["final"] else np.nan,
                       float(np.mean(distances["first"])) if distances["first"] else np.nan, d_trivial)


def eval_rows(cell: Cell) -> list[EvalRow]:
    """The cell as :class:`EvalRow` s for the violin plots (demonstrations once)."""
    run = f"{cell.variant}/{cell.mission}/{cell.source}"
    rows = [EvalRow(run, cell.mission, "gail", cell.source, "demonstration", k, r) for k, r in enumerate(cell.demo)]
    for stage, by_seed in (("first", cell.first), ("final", cell.final)):
        rows += [EvalRow(f"{run}/{s}", cell.mission, "gail", cell.source, stage, k, r)
                 for s in sorted(by_seed) for k, r in enumerate(by_seed[s])]
    return rows


def spec_command(spec: ExperimentSpec) -> str:
    """The ``swarmgail experiment`` command line of ``spec``."""
    parts = ["swarmgail experiment", f"--missions {','.join(spec.missions)}", f"--sources {','.join(spec.sources)}"]
    if spec.runs is not None:
        parts.append(f"--runs {spec.runs}")
    if spec.first_seed:
        parts.append(f"--first-seed {spec.first_seed}")
    if spec.variants != ("paper",):
        parts.append(f"--variants {','.join(spec.variants)}")
    if spec.scale_robots:
        parts.append(f"--scale-robots {','.join(map(str, spec.scale_robots))}")
    if spec.preset == "quick":
        parts.append("--quick")
    return " ".join([*parts, f"--out {spec.out}"])


def _engine_sessions(out: Path) -> list[dict]:
    """The sessions of ``engine.jsonl`` (a line that is not JSON, e.g. left cut by an older engine, is skipped)."""
    path = out / "engine.jsonl"
    sessions = []
    for line in path.read_text().splitlines() if path.is_file() else []:
        try:
            sessions.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return [s for s in sessions if isinstance(s, dict) and "start" in s]


def _job_seconds(out: Path, jobs: Sequence[Job], key: str = "seconds") -> dict[str, list[float]]:
    """Per job kind, the ``key`` (wall ``seconds`` or ``cpu_seconds``) of the finished jobs that recorded it."""
    seconds: dict[str, list[float]] = {}
    for job in jobs:
        marker = load_marker(job.marker(out))
        if marker is not None and marker.get("key") == job.key:
            value = marker.get(key)
            if value is not None:
                seconds.setdefault(job.kind, []).append(float(value))
    return seconds


def _f(x: float) -> str:
    return f"{x:.2f}" if np.isfinite(x) else "-"


def write_report(spec: ExperimentSpec, *, title: str | None = None, compare_with: str | Path | None = None,
                 notes: str | Path | None = None) -> Path:
    """Write ``REPORT.md``, ``scores.csv`` and ``plots/`` into ``spec.out``; the report's path.

    ``compare_with``: another experiment directory whose ``scores.csv`` is set beside this one's, cell by cell.
    ``notes``: a markdown file included after the header (what the numbers alone do not say)."""
    out = Path(spec.out)
    jobs = build_jobs(spec)
    seeds = spec.seeds
    trivial = {m: load_trivial(out, m) for m in dict.fromkeys(m for _, m, _ in cells(spec))}
    summaries = [summarise(load_cell(out, v, m, s, seeds), *trivial[m]) for v, m, s in cells(spec)]
    plots = out / "plots"
    main = spec.variants[0]
    paper_rows = [r for s in summaries if s.cell.variant == main for r in eval_rows(s.cell)]
    figures = plot_violins(paper_rows, plots) if paper_rows else []
    variant_figures = plot_variants(summaries, plots) if len(spec.variants) > 1 else []

    sessions = _engine_sessions(out)
    wall = sum(s.get("end", s["start"]) - s["start"] for s in sessions)
    seconds = _job_seconds(out, jobs)
    n_done = sum(len(v) for v in seconds.values())
    lines = [f"# {title or 'Experiment ' + out.name}", "",
             f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `swarmgail experiment` "
             f"(`gail_trainer.experiment`): `{spec_command(spec)}`.", "",
             f"- preset **{spec.preset}**: missions {', '.join(spec.missions)}; sources {', '.join(spec.sources)}; "
             f"{spec.n_runs} runs (seeds {spec.seeds[0]}..{spec.seeds[-1]}) per cell; "
             f"variants {', '.join(spec.variants)}; "
             f"{spec.eval_episodes} evaluations per policy; {spec.trivial_episodes} episodes per trivial policy.",
             f"- jobs done: {n_done} of {len(jobs)}"
             + ("" if n_done == len(jobs) else " — **the grid is incomplete; the tables show what ran**") + ".",
             f"- wall time of the engine sessions: {wall / 60:.1f} min in {len(sessions)} session(s)"
             + (" (" + "; ".join(f"{time.strftime('%H:%M', time.gmtime(x['start']))} UTC: "
                                 f"{(x.get('end', x['start']) - x['start']) / 60:.1f} min, "
                                 f"{x.get('done', 0) - x.get('skipped', 0)} jobs run, {x.get('skipped', 0)} done before"
                                 for x in sessions) + ")" if sessions else "")
             + "; mean wall time per job: " + ", ".join(f"{k} {len(v)} x {np.mean(v) / 60:.1f} min"
                                                        for k, v in sorted(seconds.items())) + ".",
             ]
    gail_cfg = next((j.params["config"] for j in jobs if j.kind == "gail"), None)
    if gail_cfg:
        lines.append(f"- GAIL budget: {gail_cfg['timesteps']:,} agent steps ({gail_cfg['envs']} envs, "
                     f"{gail_cfg['snapshots']} snapshots) per run"
                     + (" — the quick preset is a check of the pipeline, not the paper's budget of 1,000,000"
                        if spec.preset == "quick" else "") + ".")
    cpu = _job_seconds(out, jobs, "cpu_seconds")
    if cpu:
        total = sum(sum(v) for v in cpu.values())
        lines.append("- job CPU time (jobs that recorded it): " + ", ".join(
            f"{k} {len(v)} x {np.mean(v):.0f} s" for k, v in sorted(cpu.items()))
            + f"; {total / 60:.1f} CPU-min in all.")
    loads = [s["load"] for s in sessions if "load" in s]
    if loads:
        lines.append(f"- machine: {sessions[-1].get('cpus', '?')} cores; 1-min load average at session start "
                     f"{', '.join(f'{x:.1f}' for x in loads)} (shared machine).")
    if notes is not None:
        lines += ["", Path(notes).read_text().rstrip()]
    lines += ["", "## Returns", "",
              "Violins per mission: blue = scripted (and human) demonstrations, brown = PPO demonstrations; "
              "dark = initial "
              f"policy (pi_0), light = final policy; one circle per evaluation (variant {main}).", ""]
    lines += [f"![{p.stem}](plots/{p.name})" for p in figures if p.name == "returns.png"]
    lines += ["", "## Scores", "",
              "Returns mean ± std (n). Score = (final - initial) / (demonstration - initial); vs trivial = "
              "(final - B) / (demonstration - B), B = the best trivial policy that is not the demonstrated "
              "behaviour; [95 % bootstrap CI over runs]. Distance = mean over the 23 features of the scaled "
              "1-D Wasserstein distance to the demonstrations' features (0 = same distributions; the demonstrated "
              "behaviour itself on other spawn seeds is not 0, see standing still's stand_still); lowest trivial "
              "distance: over the trivial policies that are not the demonstrated behaviour.", "",
              "| mission | source | variant | demonstration | initial | final | score | vs trivial (B) | "
              "distance final | distance initial | lowest trivial distance |",
              "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for s in summaries:
        c = s.cell
        first = [r for seed in c.seeds for r in c.first[seed]]
        final = [r for seed in c.seeds for r in c.final[seed]]
        best_trivial = min(s.baseline_distances.items(), key=lambda kv: kv[1]) if s.baseline_distances else None
        lines.append(f"| {c.mission} | {c.source} | {c.variant} | {mean_std_n(c.demo)} | {mean_std_n(first)} | "
                     f"{mean_std_n(final)} | {s.score.text()} | {s.trivial_score.text()} ({s.baseline or '-'}) | "
                     f"{_f(s.distance_final)} | {_f(s.distance_first)} | "
                     + (f"{best_trivial[1]:.2f} ({best_trivial[0]})" if best_trivial else "-") + " |")
    lines += ["", "## Trivial policies", "",
              "Returns mean ± std (n) of each trivial policy; feature distance to each source's demonstrations.", "",
              "| mission | " + " | ".join(TRIVIAL_POLICIES) + " | distance to scripted | distance to ppo |",
              "| --- |" + " ---: |" * (len(TRIVIAL_POLICIES) + 2)]
    for mission, (returns, _) in trivial.items():
        if not returns:
            continue
        dist = {}
        for s in summaries:
            if s.cell.mission == mission and s.cell.variant == main and s.distance_trivial:
                dist[s.cell.source] = ", ".join(f"{n} {d:.2f}" for n, d in s.distance_trivial.items())
        lines.append(f"| {mission} | " + " | ".join(mean_std_n(returns.get(n, [])) for n in TRIVIAL_POLICIES)
                     + f" | {dist.get('scripted', '-')} | {dist.get('ppo', '-')} |")
    lines += ["", "## Against the goal", ""]
    lines += goal_lines(summaries)
    if compare_with is not None:
        lines += ["", f"## Beside `{compare_with}`", ""]
        lines += comparison_lines(summaries, Path(compare_with))
    if spec.scale_robots:
        lines += ["", "## Scaling: trained with 3 robots, evaluated with more", ""]
        lines += scaling_lines(spec)
    if variant_figures:
        lines += ["", "## Beyond the paper: variants", "",
                  "Final-policy returns per variant (one circle per evaluation; dashed: the demonstrations' mean), on "
                  "the missions the paper could not imitate; the variants' trainer options are in "
                  "`gail_trainer.experiment.grid.VARIANTS`. "
                  "The `heading*` variants change the policy's input (`--observation`: the arena-frame heading, and a "
                  "memory of the last coloured patch), not only the training: they are not the paper's "
                  "observation.", ""]
        lines += [f"![{p.stem}](plots/{p.name})" for p in variant_figures]
    lines.append("")
    path = atomic_write_text(out / "REPORT.md", "\n".join(lines))
    write_scores_csv(summaries, out / "scores.csv")
    return path


def scaling_lines(spec: ExperimentSpec) -> list[str]:
    """Table of the scaling study: per mission, source and swarm size, reference / initial / final and the score."""
    from .grid import scale_sizes, scaling_dir
    from .scaling import SCALING_CSV, read_rows

    rng = np.random.default_rng(0)
    lines = ["Arena lengths x sqrt(N / 3) (same density); reference = the scripted demonstration (script scaled) or "
             "the PPO policy with N robots; returns mean ± std (n); score = (final - initial) / (reference - initial) "
             "[95 % bootstrap CI over runs].", "",
             "| mission | source | robots | reference | initial | final | score |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for mission in spec.missions:
        ref_path = scaling_dir(spec.out, mission) / SCALING_CSV
        refs = read_rows(ref_path) if ref_path.is_file() else []
        for source in spec.sources:
            runs = [run_dir(spec.out, "paper", mission, source, s) / SCALING_CSV for s in spec.seeds]
            rows = [read_rows(p) for p in runs if p.is_file()]
            if not rows:
                continue
            for n in scale_sizes(spec):
                ref = [r for st, m, _, r in refs if st == source and m == n]
                first = [[r for st, m, _, r in run if st == "first" and m == n] for run in rows]
                final = [[r for st, m, _, r in run if st == "final" and m == n] for run in rows]
                score = ratio_score([np.mean(f) for f in final], [np.mean(f) for f in first],
                                    float(np.mean(ref)) if ref else np.nan, rng=rng)
                lines.append(f"| {mission} | {source} | {n} | {mean_std_n(ref)} | {mean_std_n(sum(first, []))} | "
                             f"{mean_std_n(sum(final, []))} | {score.text()} |")
    return lines


def goal_lines(summaries: Sequence[CellSummary]) -> list[str]:
    """Per variant: the cells meeting both scores >= TARGET, and the final distance below every trivial one."""
    out = []
    for variant in dict.fromkeys(s.cell.variant for s in summaries):
        group = [s for s in summaries if s.cell.variant == variant and s.cell.seeds]
        if not group:
            continue
        ok = [s for s in group if s.score.value >= TARGET and s.trivial_score.value >= TARGET]
        below = [s for s in group if s.baseline_distances and s.distance_final < min(s.baseline_distances.values())]
        out.append(f"- **{variant}**: both scores ≥ {TARGET}: {len(ok)} of {len(group)} cells"
                   + (f" ({', '.join(f'{s.cell.mission}/{s.cell.source}' for s in ok)})" if ok else "")
                   + f"; final feature distance below every trivial policy's: {len(below)} of {len(group)}"
                   + (f" ({', '.join(f'{s.cell.mission}/{s.cell.source}' for s in below)})" if below else "") + ".")
    return out


def comparison_lines(summaries: Sequence[CellSummary], other: Path) -> list[str]:
    """Each cell's score and score against the trivial policies beside the same cell's in ``other/scores.csv``
    (every variant there), with the CIs over runs."""
    with open(other / "scores.csv", newline="") as fh:
        theirs = list(csv.DictReader(fh))
    variants = list(dict.fromkeys(r["variant"] for r in theirs))
    mine = list(dict.fromkeys(s.cell.variant for s in summaries))

    def cell(value, low, high) -> str:
        return "-" if value in (None, "") else f"{float(value):.2f} [{float(low):.2f}, {float(high):.2f}]"

    out = [f"Score, score against the best trivial policy [95 % bootstrap CI over runs] and final feature "
           f"distance, here "
           f"({', '.join(mine)}) and in `{other}` ({', '.join(variants)}; its own seeds, see its report).", "",
           "| mission | source | "
           + " | ".join(f"{v} score | {v} vs trivial | {v} distance" for v in [*mine, *variants])
           + " |", "| --- | --- |" + " ---: | ---: | ---: |" * (len(mine) + len(variants))]
    cells_ = list(dict.fromkeys((s.cell.mission, s.cell.source) for s in summaries))
    for mission, source in cells_:
        row = [mission, source]
        for v in mine:
            s = next((x for x in summaries if (x.cell.variant, x.cell.mission, x.cell.source) == (v, mission, source)),
                     None)
            row += ([s.score.text(), s.trivial_score.text(), _f(s.distance_final)] if s and s.cell.seeds
                    else ["-", "-", "-"])
        for v in variants:
            r = next((x for x in theirs if (x["variant"], x["mission"], x["source"]) == (v, mission, source)), None)
            row += ([cell(r["score"], r["score_low"], r["score_high"]),
                     cell(r["trivial_score"], r["trivial_low"], r["trivial_high"]),
                     _f(float(r["distance_final"])) if r["distance_final"] else "-"] if r else ["-", "-", "-"])
        out.append("| " + " | ".join(row) + " |")
    return out


def write_scores_csv(summaries: Sequence[CellSummary], path: Path) -> Path:
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["variant", "mission", "source", "runs", "demo_mean", "first_mean", "final_mean", "score",
                    "score_low", "score_high", "trivial_score", "trivial_low", "trivial_high", "baseline",
                    "distance_final", "distance_first", "distance_trivial_min"])
        for s in summaries:
            c = s.cell
            firsts = [r for seed in c.seeds for r in c.first[seed]]
            finals = [r for seed in c.seeds for r in c.final[seed]]
            w.writerow([c.variant, c.mission, c.source, len(c.seeds),
                        *(f"{np.mean(v):.4g}" if v else "" for v in (c.demo, firsts, finals)),
                        *(("" if x is None else f"{x:.4g}") for x in (s.score.value, s.score.low, s.score.high)),
                        *(("" if x is None else f"{x:.4g}") for x in
                          (s.trivial_score.value, s.trivial_score.low, s.trivial_score.high)),
                        s.baseline, f"{s.distance_final:.4g}", f"{s.distance_first:.4g}",
                        f"{min(s.baseline_distances.values()):.4g}" if s.baseline_distances else ""])
    return path


def plot_variants(summaries: Sequence[CellSummary], out_dir: Path) -> list[Path]:
    """Per mission with variants, ``variants_<mission>.png``: final returns per (variant, source)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..evaluation import SOURCE_COLORS

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    rng = np.random.default_rng(0)
    for mission in MISSIONS:
        group = [s for s in summaries if s.cell.mission == mission and s.cell.seeds]
        if len({s.cell.variant for s in group}) < 2:
            continue
        fig, ax = plt.subplots(figsize=(max(4.0, 1.0 + 0.7 * len(group)), 3.4), constrained_layout=True)
        for x, s in enumerate(group):
            values = [r for seed in s.cell.seeds for r in s.cell.final[seed]]
            color = SOURCE_COLORS[s.cell.source][2]
            if len(set(values)) > 1:
                for body in ax.violinplot([values], positions=[x], widths=0.8, showextrema=False)["bodies"]:
                    body.set_facecolor(color)
                    body.set_edgecolor("black")
                    body.set_alpha(0.9)
            ax.scatter(x + rng.uniform(-0.08, 0.08, len(values)), values, s=10, facecolors="none",
                       edgecolors="black", linewidths=0.7, zorder=3)
            if s.cell.demo:
                ax.hlines(np.mean(s.cell.demo), x - 0.4, x + 0.4, colors=SOURCE_COLORS[s.cell.source][0],
                          linestyles="dashed", linewidth=1)
        ax.set_xticks(range(len(group)), [f"{s.cell.variant}\n{s.cell.source}" for s in group], fontsize=6,
                      rotation=45)
        ax.set_title(f"{mission.replace('_', ' ')}: final policies", fontsize=9)
        ax.set_ylabel("return")
        paths.append(save_figure(fig, out_dir / f"variants_{mission}.png", dpi=110))
    return paths
