"""The whole configuration of a training run, in one dataclass saved next to its results.

CleanRL style: every field has a one-line docstring, which is also its ``--help``
text; :func:`add_config_arguments` turns the fields into ``--kebab-case`` options
and :func:`config_from_args` reads them back. A run directory holds its
``config.json`` (:meth:`TrainConfig.save`); restarting the same command resumes it.

Budget: ``timesteps`` counts agent steps (one robot acting for one control period),
as SB3 does for a vectorised env of E x N slots. One round of GAIL (or one PPO
update) collects ``rollout_episodes`` episodes of every env, i.e.
``envs * robots * rollout_episodes * episode_steps`` agent steps.
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import math
import typing
from dataclasses import dataclass
from pathlib import Path

from feature_aggregator.features import FEATURE_GROUPS
from swarm_interface.atomic import atomic_write_text
from swarm_robot.missions import MISSIONS
from swarm_robot.observation_sets import OBSERVATIONS

ALGOS = ("gail", "ppo")
ADVERSARIES = ("gail", "airl")
CRITICS = ("local", "swarm")
"""What the value function reads: local (the actor's values, the paper) or swarm (also the features and time)."""
SIMS = ("inprocess", "ros")
DEMO_SOURCES = ("human", "scripted", "ppo")


@dataclass
class TrainConfig:
    """Configuration of one GAIL or PPO run (paper sections III-D and IV-C)."""

    algo: str = "gail"
    """Algorithm: gail (imitate the demonstrations) or ppo (maximise the mission reward)."""
    mission: str = "aggregation"
    """Mission (arena and reward): standing_still, full_speed, controlled_speed, aggregation, dispersion or foraging."""
    out: str = "runs/run"
    """Run directory: config.json, rounds.csv, tb/, snapshots/, checkpoint/, policy.npz."""
    demos: tuple[str, ...] = ()
    """Demonstration bags (gail), comma-separated; each is replayed into demo_rollouts rollouts."""
    demo_rollouts: int = 5
    """Rollouts generated from each demonstration bag (paper: 5)."""
    demo_source: str = ""
    """Source of the demonstrations for the plots: human, scripted or ppo (empty: from the bags)."""
    arena: str = ""
    """Arena file, or a demonstration bag recorded in it (empty: the mission's ros2_ws/config/arenas/<mission>.json;
    train gail: the bags')."""
    seed: int = 0
    """Seed of the policy, the discriminator and the training spawns (demonstrations replay from their bag's seed)."""
    timesteps: int = 1_000_000
    """Training budget in agent steps (robots x control steps); rounded down to whole rounds."""
    envs: int = 64
    """Parallel environments (with --sim ros: in total over the lock-step nodes)."""
    robots: int = 3
    """Robots per environment (paper: 3; train gail: the bags')."""
    episode_seconds: float = 51.0
    """Episode length (s) (paper: 51)."""
    control_period: float = 1.0
    """Control period (s) of the policy in simulation (paper: 1; train gail: the bags')."""
    physics_dt: float = 0.1
    """Physics integration step (s) (train gail: the bags')."""
    sim: str = "inprocess"
    """Simulator backend: inprocess (fast) or ros (lock-step nodes driven by the gail_trainer node)."""
    sim_nodes: tuple[str, ...] = ("lockstep",)
    """With --sim ros: namespaces of the running lock-step nodes, comma-separated (one shard each)."""
    ros_timeout: float = 20.0
    """With --sim ros: seconds to wait for the lock-step nodes (discovery) and for each reply."""
    snapshots: int = 100
    """Policy snapshots kept over the run, evenly spaced (paper: 100), plus the initial policy_000."""
    eval_episodes: int = 5
    """Evaluation episodes per policy (paper: 5)."""
    rollout_episodes: int = 1
    """Episodes of every env collected per round (PPO n_steps = this x episode steps)."""
    n_epochs: int = 5
    """PPO epochs over each round's samples."""
    minibatches: int = 4
    """PPO minibatches per epoch (batch size = samples per round / minibatches)."""
    learning_rate: float = 1e-3
    """PPO Adam learning rate."""
    gamma: float = 0.97
    """PPO discount factor per control step."""
    gae_lambda: float = 0.95
    """PPO GAE lambda."""
    clip_range: float = 0.2
    """PPO clipping parameter."""
    ent_coef: float = 0.0
    """PPO entropy bonus coefficient."""
    log_std_init: float = -1.0
    """Initial log standard deviation of the policy's Gaussian (normalised action units)."""
    policy_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of the policy and value MLPs (paper: 64-64)."""
    disc_hidden: tuple[int, ...] = (32, 32)
    """Hidden layers of the discriminator MLP (paper: 32-32)."""
    disc_lr: float = 3e-4
    """Discriminator Adam learning rate."""
    disc_updates: int = 2
    """Discriminator updates per round."""
    demo_batch_size: int = 256
    """Expert (and as many generator) samples per discriminator update."""
    disc_spectral_norm: bool = False
    """Beyond the paper: spectral normalisation of the discriminator's linear layers (Miyato et al. 2018)."""
    disc_input_noise: float = 0.0
    """Beyond the paper: std of Gaussian noise added to the discriminator's normalised inputs while it trains."""
    disc_drop: tuple[str, ...] = ()
    """Feature groups the discriminator does not see, comma-separated: speed, grouping, coverage, visits, travel."""
    bc_epochs: int = 0
    """Beyond the paper: epochs of behaviour cloning on the demonstrations before the first GAIL round (0: none)."""
    disc_transition: bool = True
    """Beyond the paper (paper: off): the discriminator also sees the change of the swarm features over the step
    (GAIfO, AMP)."""
    disc_time: bool = True
    """Beyond the paper (paper: off): the discriminator also sees the episode time (s)."""
    disc_action: bool = False
    """The discriminator sees the focal robot's action (paper: on); off: it judges the swarm's state transitions
    only."""
    disc_grad_penalty: float = 10.0
    """Beyond the paper (paper: 0): weight of the gradient penalty on expert samples, w/2 E||grad_x D||^2 over the
    normalised inputs (R1; AMP uses 10)."""
    critic: str = "swarm"
    """The value function's input: local (the policy's own values, paper) or, beyond the paper, swarm (also the swarm
    features and the episode time: a centralised critic; the deployed policy stays local)."""
    adversary: str = "gail"
    """Adversarial imitation algorithm: gail (paper) or airl (Fu et al. 2018, imitation's AIRL with the same
    discriminator as its reward)."""
    observation: str = "paper"
    """The policy's local observation: paper (the 10 values) or, beyond the paper, heading or heading_patch (the 10
    values, the arena-frame heading, a memory of the last coloured patch; swarm_robot.observation_sets)."""
    torch_threads: int = 1
    """Torch intra-op threads (the simulator and the networks are small)."""
    protection: bool = False
    """Model the real robots' hardware protection layer in the simulator (swarm_robot.protection)."""

    def __post_init__(self) -> None:
        self.demos = _as_tuple(self.demos, str)
        self.sim_nodes = _as_tuple(self.sim_nodes, str)
        self.policy_hidden = _as_tuple(self.policy_hidden, int)
        self.disc_hidden = _as_tuple(self.disc_hidden, int)
        self.disc_drop = _as_tuple(self.disc_drop, str)
        problems = self.problems()
        if problems:
            raise ValueError("; ".join(problems))

    def problems(self) -> list[str]:
        """Every invalid field, as "field: problem" strings."""
        out = []
        if self.algo not in ALGOS:
            out.append(f"algo: must be one of {ALGOS}, got {self.algo!r}")
        if self.mission not in MISSIONS:
            out.append(f"mission: must be one of {MISSIONS}, got {self.mission!r}")
        if self.sim not in SIMS:
            out.append(f"sim: must be one of {SIMS}, got {self.sim!r}")
        if self.demo_source and self.demo_source not in DEMO_SOURCES:
            out.append(f"demo_source: must be one of {DEMO_SOURCES} or empty, got {self.demo_source!r}")
        if self.algo == "gail" and not self.demos:
            out.append("demos: gail needs at least one demonstration bag")
        for name in ("demo_rollouts", "timesteps", "envs", "robots", "snapshots", "eval_episodes", "rollout_episodes",
                     "n_epochs", "minibatches", "disc_updates", "demo_batch_size", "torch_threads"):
            if getattr(self, name) < 1:
                out.append(f"{name}: must be >= 1, got {getattr(self, name)}")
        if bad := [g for g in self.disc_drop if g not in FEATURE_GROUPS]:
            out.append(f"disc_drop: unknown feature groups {bad}; expected some of {', '.join(FEATURE_GROUPS)}")
        elif len(set(self.disc_drop)) == len(FEATURE_GROUPS):
            out.append("disc_drop: the discriminator needs at least one feature group")
        if self.observation not in OBSERVATIONS:
            out.append(f"observation: must be one of {', '.join(OBSERVATIONS)}, got {self.observation!r}")
        if self.critic not in CRITICS:
            out.append(f"critic: must be one of {CRITICS}, got {self.critic!r}")
        if self.adversary not in ADVERSARIES:
            out.append(f"adversary: must be one of {ADVERSARIES}, got {self.adversary!r}")
        if not (math.isfinite(self.disc_grad_penalty) and self.disc_grad_penalty >= 0):
            out.append(f"disc_grad_penalty: must be a number >= 0, got {self.disc_grad_penalty}")
        if self.bc_epochs < 0:
            out.append(f"bc_epochs: must be >= 0, got {self.bc_epochs}")
        if not (math.isfinite(self.disc_input_noise) and self.disc_input_noise >= 0):
            out.append(f"disc_input_noise: must be a number >= 0, got {self.disc_input_noise}")
        for name in ("episode_seconds", "control_period", "physics_dt", "learning_rate", "disc_lr", "ros_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                out.append(f"{name}: must be a positive number, got {value}")
        if not out:
            steps = self.episode_seconds / self.control_period
            if abs(steps - round(steps)) > 1e-9:
                out.append(f"episode_seconds: {self.episode_seconds} is not a multiple of control_period "
                           f"{self.control_period}")
            elif self.timesteps < self.round_timesteps:
                out.append(f"timesteps: {self.timesteps} is less than one round ({self.round_timesteps} agent steps "
                           f"= envs x robots x rollout_episodes x episode steps)")
        return out

    # ----------------------------------------------------------- derived sizes

    @property
    def episode_steps(self) -> int:
        """Control steps per episode."""
        return int(round(self.episode_seconds / self.control_period))

    @property
    def n_steps(self) -> int:
        """PPO rollout length per agent slot (whole episodes, so rounds start with a reset)."""
        return self.rollout_episodes * self.episode_steps

    @property
    def round_timesteps(self) -> int:
        """Agent steps collected per round."""
        return self.envs * self.robots * self.n_steps

    @property
    def rounds(self) -> int:
        """Rounds of the run (GAIL rounds, or PPO updates)."""
        return self.timesteps // self.round_timesteps

    @property
    def batch_size(self) -> int:
        """PPO minibatch size: the largest divisor of a round's samples up to samples / minibatches."""
        n = self.round_timesteps
        b = max(1, n // self.minibatches)
        while n % b:
            b -= 1
        return b

    # ------------------------------------------------------------ persistence

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def save(self, path: str | Path) -> None:
        """Write the configuration as JSON (plus the field docs under ``"_doc"``), atomically."""
        data = {**self.to_dict(), "_doc": field_docs()}
        atomic_write_text(path, json.dumps(data, indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        """Read a ``config.json``; unknown keys are an error naming them."""
        data = json.loads(Path(path).read_text())
        data.pop("_doc", None)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{path}: unknown configuration fields {unknown}")
        return cls(**data)

    def differences(self, other: TrainConfig) -> list[str]:
        """Names of the fields whose values differ from ``other``'s."""
        return [f.name for f in dataclasses.fields(self) if getattr(self, f.name) != getattr(other, f.name)]


def _as_tuple(value, kind) -> tuple:
    if isinstance(value, str):
        value = [v for v in value.split(",") if v.strip()]
    return tuple(kind(v.strip()) if isinstance(v, str) else kind(v) for v in value)


def field_docs(cls=TrainConfig) -> dict[str, str]:
    """The docstring under each field of a dataclass, read from its source."""
    tree = ast.parse(inspect.getsource(cls))
    cls_def = tree.body[0]
    assert isinstance(cls_def, ast.ClassDef)
    body = cls_def.body
    docs = {}
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant)):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


PAPER_OPTIONS = {"disc_transition": False, "disc_time": False, "disc_action": True, "disc_grad_penalty": 0.0,
                 "critic": "local", "adversary": "gail", "bc_epochs": 0, "observation": "paper"}
"""The paper's value of every option on which the project's default differs or goes beyond it."""
PRESETS = {"default": {}, "paper": PAPER_OPTIONS}
"""Named starting points of a configuration: ``default`` (TrainConfig's own defaults) and ``paper``
(Kraus & Kuckling's configuration); options given explicitly override the preset."""


def preset_config(preset: str = "default", **fields) -> TrainConfig:
    """A :class:`TrainConfig` from preset ``preset`` of :data:`PRESETS` with ``fields`` on top."""
    if preset not in PRESETS:
        raise ValueError(f"preset: must be one of {', '.join(PRESETS)}, got {preset!r}")
    return TrainConfig(**{**PRESETS[preset], **fields})


def add_config_arguments(parser: argparse.ArgumentParser, *, algo: str, skip: tuple[str, ...] = ("algo",)) -> None:
    """Add one ``--option`` per :class:`TrainConfig` field (defaults shown) and ``--preset``; ``algo`` fixes the
    algorithm."""
    parser.add_argument("--preset", choices=tuple(PRESETS), default="default",
                        help="starting configuration: default (the project's) or paper (Kraus & Kuckling's: "
                             + ", ".join(f"{k} {_shown(v)}" for k, v in PAPER_OPTIONS.items())
                             + "); options given explicitly override it (default: default)")
    docs = field_docs()
    hints = typing.get_type_hints(TrainConfig)
    defaults = TrainConfig(algo="ppo")
    required = {"mission", "out"} | ({"demos"} if algo == "gail" else set())
    for f in dataclasses.fields(TrainConfig):
        if f.name in skip:
            continue
        kind = hints[f.name]
        default = getattr(defaults, f.name)
        help_text = docs.get(f.name, "") + ("" if f.name in required else f" (default: {_shown(default)})")
        if kind is bool:
            parser.add_argument("--" + f.name.replace("_", "-"), dest=f.name, action=argparse.BooleanOptionalAction,
                                default=None, help=help_text)
            continue
        conv = str if typing.get_origin(kind) is tuple else kind
        metavar = "LIST" if conv is str and kind is not str else {int: "N", float: "X"}.get(kind, f.name.upper())
        parser.add_argument("--" + f.name.replace("_", "-"), dest=f.name, type=conv, required=f.name in required,
                            default=None, help=help_text, metavar=metavar)
    parser.set_defaults(algo=algo)


def _shown(default) -> str:
    if isinstance(default, bool):
        return "on" if default else "off"
    return ",".join(map(str, default)) if isinstance(default, tuple) else str(default)


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The :class:`TrainConfig` of parsed :func:`add_config_arguments` options (unset ones keep the preset's
    values, else the defaults)."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(TrainConfig)
              if getattr(args, f.name, None) is not None}
    return preset_config(getattr(args, "preset", "default"), **values)


def explicit_fields(args: argparse.Namespace) -> set[str]:
    """Names of the fields given on the command line."""
    return {f.name for f in dataclasses.fields(TrainConfig) if getattr(args, f.name, None) is not None}


