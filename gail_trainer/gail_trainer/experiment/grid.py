"""The paper's experiment grid as a list of jobs with dependencies (a DAG), and where each writes.

Protocol (paper section IV-D): per mission, one PPO run on the mission reward whose
``eval_episodes`` rollouts become demonstration bags (source ``ppo``); per mission,
demonstration source and seed, one GAIL run (source ``scripted``: the shipped bag
``bags/<mission>/demo`` replayed into 5 rollouts); the initial and final policy of
every GAIL run evaluated ``eval_episodes`` times; per mission the trivial policies
(:mod:`.trivial`). A *variant* is a named set of trainer options (:data:`VARIANTS`);
``paper`` is the paper's configuration; the beyond-paper variants run on :data:`VARIANT_TARGETS`, the
feature-group ablations ``no_<group>`` on :data:`ABLATION_TARGETS`, the richer observations ``heading*``
on :data:`OBSERVATION_TARGETS`.

Layout of an experiment directory ``OUT``::

    experiment.json                          the spec and every job's configuration
    jobs/<job id>.json                       done marker of a finished job (seconds, result)
    engine.jsonl                             one line per engine session (start, end, counts)
    runs/ppo/<mission>/                      PPO run; demos/rollout_K are its bags
    runs/<variant>/<mission>/<source>/seed<K>/  GAIL run; evaluation.csv, features.npz
    trivial/<mission>/                       trivial.csv, features.npz
    REPORT.md, plots/                        the report (:mod:`.report`)
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from swarm_robot.missions import MISSIONS

from ..config import PAPER_OPTIONS, TrainConfig

SOURCES = ("scripted", "ppo", "human")
"""Demonstration sources of the grid: the shipped scripted bags (``bags/<mission>/demo``), PPO rollouts, and the
shipped hand demonstrations recorded through the browser tool (``bags/<mission>/hand``, where there is one)."""
PAPER_SOURCES = ("scripted", "ppo")
"""The paper's sources (the default of ``swarmgail experiment``)."""


def hand_bag(mission: str) -> Path:
    """The shipped hand demonstration of ``mission`` (it may not exist)."""
    from swarm_interface.workspace import BAG_DIR
    return BAG_DIR / mission / "hand"
VARIANT_TARGETS = {m: PAPER_SOURCES for m in ("controlled_speed", "dispersion", "foraging", "aggregation")}
"""(mission, sources) the beyond-paper variants run on: what the paper could not imitate (and Aggregation from
PPO demonstrations, which the paper imitated but that falls short of the best trivial policy's score here)."""
ABLATION_TARGETS = {"aggregation": ("scripted",), "dispersion": ("scripted",)}
"""(mission, sources) of the feature-group ablation."""
OBSERVATION_TARGETS = {"foraging": PAPER_SOURCES}
"""(mission, sources) of the richer local observations: Foraging, which the paper thought unobservable."""


TRANSITION_TIME_GP = {"disc_transition": True, "disc_time": True, "disc_grad_penalty": 10.0}
"""A discriminator over transitions and time with a gradient penalty on expert samples (as AMP's)."""


@dataclass(frozen=True)
class Variant:
    """Trainer options and the grid cells they run on (None: every cell)."""

    options: dict
    targets: dict[str, tuple[str, ...]] | None


VARIANTS: dict[str, Variant] = {
    "default": Variant({}, None),
    "paper": Variant(PAPER_OPTIONS, None),
    "spectral_norm": Variant({**PAPER_OPTIONS, "disc_spectral_norm": True}, VARIANT_TARGETS),
    "input_noise": Variant({**PAPER_OPTIONS, "disc_input_noise": 0.5}, VARIANT_TARGETS),
    "bc_warm_start": Variant({**PAPER_OPTIONS, "bc_epochs": 20}, VARIANT_TARGETS),
    "long": Variant({**PAPER_OPTIONS, "budget_factor": 3}, VARIANT_TARGETS),
    "long_bc": Variant({**PAPER_OPTIONS, "budget_factor": 3, "bc_epochs": 20}, VARIANT_TARGETS),
    "longer_bc": Variant({**PAPER_OPTIONS, "budget_factor": 10, "bc_epochs": 20}, VARIANT_TARGETS),
    **{f"no_{group}": Variant({**PAPER_OPTIONS, "disc_drop": (group,)}, ABLATION_TARGETS)
       for group in ("speed", "grouping", "coverage", "visits", "travel")},
    "heading": Variant({**PAPER_OPTIONS, "observation": "heading"}, OBSERVATION_TARGETS),
    "heading_patch": Variant({**PAPER_OPTIONS, "observation": "heading_patch"}, OBSERVATION_TARGETS),
    "heading_patch_bc": Variant({**PAPER_OPTIONS, "observation": "heading_patch", "bc_epochs": 20},
                                OBSERVATION_TARGETS),
    "critic": Variant({**PAPER_OPTIONS, "critic": "swarm"}, None),
    "tt_gp": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP}, None),
    "tt_gp_critic": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "critic": "swarm"}, None),
    "tt_gp_critic_bc": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "critic": "swarm", "bc_epochs": 20}, None),
    "states": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "disc_action": False}, None),
    "states_critic": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "disc_action": False, "critic": "swarm"}, None),
    "states_critic_bc": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "disc_action": False, "critic": "swarm",
                                 "bc_epochs": 20}, None),
    "states_critic_hp": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "disc_action": False, "critic": "swarm",
                                 "observation": "heading_patch"}, None),
    "states_critic_gp1": Variant({**PAPER_OPTIONS, **TRANSITION_TIME_GP, "disc_action": False, "critic": "swarm",
                                  "disc_grad_penalty": 1.0}, None),
    "airl": Variant({**PAPER_OPTIONS, "adversary": "airl"}, None),
}
"""The named trainer variants: ``default`` is TrainConfig's defaults, ``paper`` the paper's configuration and every
other variant the paper's with some options changed (``budget_factor`` multiplies the preset's timesteps;
``no_<group>``: the discriminator does not see that feature group; ``heading*``: the policy observes more than the
paper's 10 values, :mod:`swarm_robot.observation_sets`)."""


@dataclass(frozen=True)
class Preset:
    """Budgets of a grid."""

    runs: int
    """GAIL runs (seeds) per mission, source and variant."""
    gail: dict
    """TrainConfig overrides of the GAIL runs."""
    ppo: dict
    """TrainConfig overrides of the PPO runs."""


QUICK_ROUND = 32 * 3 * 51
"""Agent steps of one round of 32 envs of 3 robots (51 steps)."""
PRESETS = {
    "full": Preset(runs=5, gail={}, ppo={}),
    "quick": Preset(runs=2, gail={"timesteps": 16 * QUICK_ROUND, "envs": 32, "snapshots": 8},
                    ppo={"timesteps": 30 * QUICK_ROUND, "envs": 32, "snapshots": 5}),
}
"""``full``: the paper's protocol (TrainConfig defaults: 1M agent steps of 64 envs, 100 snapshots;
PPO the same). ``quick``: 2 runs, 16 GAIL and 30 PPO rounds of 32 envs: a check of the whole
pipeline, not a result."""


@dataclass(frozen=True)
class Job:
    """One unit of work: ``kind`` is ppo, gail, eval or trivial; ``params`` is JSON."""

    id: str
    kind: str
    params: dict
    deps: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """Hash of the job's parameters: a done marker with another key belongs to another experiment."""
        return hashlib.sha256(json.dumps(self.params, sort_keys=True).encode()).hexdigest()[:16]

    def marker(self, out: str | Path) -> Path:
        """The done-marker file of this job in experiment directory ``out``."""
        return Path(out) / "jobs" / (self.id.replace("/", "__") + ".json")


@dataclass(frozen=True)
class ExperimentSpec:
    """What to run: missions x sources x runs (seeds first_seed..) for each variant, at a preset's budget."""

    out: str
    missions: tuple[str, ...] = MISSIONS
    sources: tuple[str, ...] = PAPER_SOURCES
    runs: int | None = None
    """Seeds per cell (default: the preset's)."""
    first_seed: int = 0
    """The cells' seeds are first_seed .. first_seed + runs - 1 (held-out seeds: not those a configuration was chosen
    on)."""
    preset: str = "full"
    variants: tuple[str, ...] = ("paper",)
    eval_episodes: int = 5
    trivial_episodes: int = 10
    overrides: dict = field(default_factory=dict)
    """TrainConfig overrides of every run (GAIL and PPO), applied after the preset (tests: tiny budgets)."""
    scale_robots: tuple[int, ...] = ()
    """Scaling study (:mod:`.scaling`): swarm sizes the paper variant's policies are also evaluated with."""

    def __post_init__(self) -> None:
        problems = []
        if bad := [m for m in self.missions if m not in MISSIONS]:
            problems.append(f"missions: unknown {bad}; expected some of {', '.join(MISSIONS)}")
        if bad := [s for s in self.sources if s not in SOURCES]:
            problems.append(f"sources: unknown {bad}; expected some of {', '.join(SOURCES)}")
        if bad := [v for v in self.variants if v not in VARIANTS]:
            problems.append(f"variants: unknown {bad}; expected some of {', '.join(VARIANTS)}")
        if self.preset not in PRESETS:
            problems.append(f"preset: unknown {self.preset!r}; expected one of {', '.join(PRESETS)}")
        if any(n < 2 for n in self.scale_robots):
            problems.append(f"scale_robots: swarm sizes must be >= 2, got {list(self.scale_robots)}")
        if self.first_seed < 0:
            problems.append(f"first_seed: must be >= 0, got {self.first_seed}")
        if self.runs is not None and self.runs < 1:
            problems.append(f"runs: must be >= 1, got {self.runs}")
        if not (self.missions and self.sources and self.variants):
            problems.append("missions, sources and variants must not be empty")
        if problems:
            raise ValueError("; ".join(problems))

    @property
    def n_runs(self) -> int:
        return self.runs if self.runs is not None else PRESETS[self.preset].runs

    @property
    def seeds(self) -> range:
        """The GAIL seeds of every cell."""
        return range(self.first_seed, self.first_seed + self.n_runs)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def run_dir(out: str | Path, variant: str, mission: str, source: str, seed: int) -> Path:
    """The GAIL run directory of one grid cell and seed."""
    return Path(out) / "runs" / variant / mission / source / f"seed{seed}"


def ppo_dir(out: str | Path, mission: str) -> Path:
    return Path(out) / "runs" / "ppo" / mission


def trivial_dir(out: str | Path, mission: str) -> Path:
    return Path(out) / "trivial" / mission


def scaling_dir(out: str | Path, mission: str) -> Path:
    return Path(out) / "scaling" / mission


def scale_sizes(spec: ExperimentSpec) -> list[int]:
    """Swarm sizes of the scaling study: the trained size (3) and ``spec.scale_robots``, ascending."""
    return sorted({3, *spec.scale_robots})


def cells(spec: ExperimentSpec) -> list[tuple[str, str, str]]:
    """(variant, mission, source) of every GAIL cell, in report order."""
    out = []
    for variant in spec.variants:
        for mission in spec.missions:
            for source in spec.sources:
                targets = VARIANTS[variant].targets
                if source == "human" and not (hand_bag(mission) / "metadata.yaml").is_file():
                    continue
                if targets is None or source in targets.get(mission, ()):
                    out.append((variant, mission, source))
    return out


def _config(spec: ExperimentSpec, algo: str, **values) -> dict:
    preset = PRESETS[spec.preset]
    options = {**(preset.gail if algo == "gail" else preset.ppo), **spec.overrides, **values}
    factor = options.pop("budget_factor", 1)
    cfg = TrainConfig(algo=algo, eval_episodes=spec.eval_episodes, torch_threads=1, **options)
    if factor != 1:
        cfg = dataclasses.replace(cfg, timesteps=cfg.timesteps * factor)
    return cfg.to_dict()


def build_jobs(spec: ExperimentSpec) -> list[Job]:
    """Every job of the grid, dependencies before dependants; seed 0 of every cell before seed 1 (a grid cut
    short has runs in every cell)."""
    from swarm_interface.workspace import BAG_DIR

    out = Path(spec.out)
    grid = cells(spec)
    jobs: list[Job] = []
    ppo_missions = sorted({m for _, m, s in grid if s == "ppo"}, key=MISSIONS.index)
    for mission in ppo_missions:
        jobs.append(Job(f"ppo/{mission}", "ppo", {"config": _config(spec, "ppo", mission=mission,
                                                                     out=str(ppo_dir(out, mission)),
                                                                     **PAPER_OPTIONS)}))
    for mission in dict.fromkeys(m for _, m, _ in grid):
        jobs.append(Job(f"trivial/{mission}", "trivial",
                        {"mission": mission, "out": str(trivial_dir(out, mission)), "episodes": spec.trivial_episodes}))
    for seed, (variant, mission, source) in ((k, c) for k in spec.seeds for c in grid):
        if source == "ppo":
            demos = tuple(str(ppo_dir(out, mission) / "demos" / f"rollout_{k}") for k in range(spec.eval_episodes))
            deps: tuple[str, ...] = (f"ppo/{mission}",)
        elif source == "human":
            demos, deps = (str(hand_bag(mission)),), ()
        else:
            demos, deps = (str(BAG_DIR / mission / "demo"),), ()
        name = f"{variant}/{mission}/{source}/{seed}"
        path = run_dir(out, variant, mission, source, seed)
        cfg = _config(spec, "gail", mission=mission, out=str(path), demos=demos, demo_source=source, seed=seed,
                      **VARIANTS[variant].options)
        jobs.append(Job(f"gail/{name}", "gail", {"config": cfg}, deps))
        jobs.append(Job(f"eval/{name}", "eval", {"run": str(path), "variant": variant, "seed": seed},
                        (f"gail/{name}",)))
        if spec.scale_robots and variant == "paper":
            jobs.append(Job(f"scale/{name}", "scale", {"run": str(path), "mission": mission,
                                                       "robots": scale_sizes(spec),
                                                       "episodes": spec.eval_episodes}, (f"gail/{name}",)))
    if spec.scale_robots:
        for mission in dict.fromkeys(m for v, m, _ in grid if v == "paper"):
            with_ppo = mission in ppo_missions
            jobs.append(Job(f"scale/{mission}/reference", "scale_reference",
                            {"out": str(scaling_dir(out, mission)), "mission": mission,
                             "robots": scale_sizes(spec), "episodes": spec.eval_episodes,
                             "ppo_policy": str(ppo_dir(out, mission) / "policy.npz") if with_ppo else None},
                            (f"ppo/{mission}",) if with_ppo else ()))
    return jobs
