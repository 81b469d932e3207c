"""Is the demonstrated behaviour learnable from a robot's local observation? Behaviour cloning, held out.

Foraging, issue "Imitation that works from the demonstrations people give", item 2. The
scripted foraging demonstration (``bags/foraging/demo``: beacon control of the
behaviours core) is re-executed into rollouts from consecutive spawn seeds
(:func:`gail_trainer.demonstrations.bag_demonstrations`), observed in each observation set
(:func:`~gail_trainer.demonstrations.from_rollout`): the rollouts of ``train_seeds`` fit a
deterministic policy by behaviour cloning and those of ``test_seeds`` measure it.

Behaviour cloning here is a regression of the demonstrated (period-mean, normalised)
action on the local values the policy reads (``obs[..., 0:10]`` and the extras
``obs[..., 34:]`` of the joint observation), with the policy's architecture: an MLP 64-64
tanh with a linear output = the mean action (:class:`BCRegressor`; inputs are
standardised during training and the standardisation is folded into the first layer, so
the result is exactly an exported SwarmGAIL actor: :meth:`BCRegressor.runtime` is a
``turtlebot_controller.policy_runtime.MlpPolicy``, and :func:`load_into_sb3` copies it into
an SB3 policy's actor).

Per observation set (:func:`measure`): the held-out mean squared error of the clipped mean
action in normalised units ``[-1, 1]^2``, v and w separately, against the trivial
predictor (the training mean action), and the fraction of the held-out variance it
explains (``1 - MSE / trivial MSE``); then the cloned policy's mission return when it runs
(:func:`gail_trainer.rollouts.run_policy`) from ``eval_seeds``, next to the
demonstration's on the same seeds.

Two state distributions (``states``):

``demonstration``
    the scripted rollouts themselves (what a bag gives).
``perturbed``
    the states of the expert driven off its path: in every control period each robot executes, with
    probability ``1 - PERTURB_BETA``, a random command (uniform in the action box) instead of the
    expert's, and every period is labelled with the action the expert would take from there
    (:func:`gail_trainer.dagger.collect`, ``label="lookahead"``; noise injection as in DART, Laskey et
    al. 2017). The demonstrator corrects its heading continuously, so on its own states the action is
    mostly "keep going" whatever the observation; how well an observation set tells the *corrective*
    action is what closing the loop needs.

``python -m gail_trainer.learnability`` prints the markdown table (``--csv`` also writes it).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch as th

from swarm_interface.atomic import atomic_open
from swarm_robot.observation_sets import OBSERVATIONS
from swarm_robot.robot_model import ACTION_HIGH, ACTION_LOW

from .bc_policy import (
    BCRegressor,
    local_inputs,
    policy_returns,
)
from .dagger import MISSION, Demonstrator, collect, demo_path, parse_seeds

STATES = ("demonstration", "perturbed")
"""State distributions of the measure (see the module docstring)."""
PERTURB_BETA = 0.7
"""Probability that a robot follows the expert in a period of the perturbed states (else a random command)."""
START_SECONDS = 5.0
"""The first seconds of an episode, when the script's initial commands (which depend on the robot's id) steer."""


# ----------------------------------------------------------------- data

def rollout_dataset(rollout, observation: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(inputs (M, 10 + K), normalised actions (M, 2), env index (M,), control step (M,)) of every (step, robot)
    of a rollout, through the trainer's demonstration path (:func:`~gail_trainer.demonstrations.from_rollout`)."""
    from .demonstrations import from_rollout

    demos = from_rollout(rollout, source="scripted", observation=observation)
    n = rollout.obs.shape[2]
    xs, ys, envs, steps = [], [], [], []
    for k, traj in enumerate(demos.trajectories):
        xs.append(local_inputs(traj.obs[:-1]))
        ys.append(np.asarray(traj.acts, dtype=np.float32))
        envs.append(np.full(len(traj.acts), k // n))
        steps.append(np.arange(len(traj.acts)))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(envs), np.concatenate(steps)


def demonstration_rollout(seeds: Sequence[int], *, bag: str | None = None):
    """The scripted foraging demonstration re-executed from consecutive spawn ``seeds`` (s0, s0 + 1, ...)."""
    from .demonstrations import bag_demonstrations

    seeds = [int(s) for s in seeds]
    if seeds != list(range(seeds[0], seeds[0] + len(seeds))):
        raise ValueError(f"seeds: need consecutive seeds (bag_demonstrations re-executes from one seed), got {seeds}")
    rollout, _, _ = bag_demonstrations(bag or demo_path(), mission=MISSION, n_rollouts=len(seeds), seed=seeds[0])
    return rollout


def perturbed_dataset(seeds: Sequence[int], observation: str, *, beta: float = PERTURB_BETA, demo=None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`rollout_dataset`, for the expert perturbed by random commands (``1 - beta`` of the periods),
    labelled by the expert's lookahead action; deterministic from ``seeds``."""

    demo = demo or Demonstrator.from_bag()
    seeds = tuple(int(s) for s in seeds)
    rng = np.random.default_rng(seeds[0])

    def random_actor(local: np.ndarray) -> np.ndarray:
        return rng.uniform(ACTION_LOW, ACTION_HIGH, size=(*local.shape[:-1], 2))

    col = collect(demo, seeds=seeds, beta=beta, policy=random_actor, observation=observation,
                  rng=np.random.default_rng(seeds[0] + 1), label="lookahead")
    x, y = col.dataset()
    t, e, n = col.labels.shape[:3]
    env = np.broadcast_to(np.arange(e)[None, :, None], (t, e, n)).reshape(-1)
    step = np.broadcast_to(np.arange(t)[:, None, None], (t, e, n)).reshape(-1)
    return x, y, env, step


# ----------------------------------------------------------------- the measure

@dataclass(frozen=True)
class Learnability:
    """Held-out behaviour cloning of the foraging demonstration in one observation set."""

    observation: str
    states: str
    """``demonstration`` or ``perturbed`` (:data:`STATES`)."""
    n_inputs: int
    n_train: int
    """Training (step, robot) samples."""
    n_test: int
    mse_v: float
    """Held-out MSE of the cloned mean v (normalised units)."""
    mse_w: float
    trivial_mse_v: float
    """Held-out MSE of the training mean action's v."""
    trivial_mse_w: float
    explained_v: float
    """1 - mse_v / trivial_mse_v: the fraction of the held-out variance of v the policy explains."""
    explained_w: float
    explained: float
    """Over both components: 1 - (mse_v + mse_w) / (trivial_mse_v + trivial_mse_w)."""
    explained_after_start: float
    """``explained`` over the held-out steps from ``START_SECONDS`` on (without the robot-specific first commands
    of the script: robot 0 to the nest, 1 to the source, the others to a way point, from a random heading)."""
    train_mse: float
    """Training MSE (both components, mean), to see over- or underfitting."""
    bc_return_mean: float
    """Mission return of the cloned policy, mean over ``eval_seeds``."""
    bc_return_std: float
    bc_returns: tuple[float, ...]
    demo_return_mean: float
    """The demonstration's return on the same seeds."""
    train_seeds: tuple[int, ...]
    test_seeds: tuple[int, ...]
    eval_seeds: tuple[int, ...]
    epochs: int
    cpu_seconds: float


def action_errors(pred: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """Mean squared error (v, w) of predictions (M, 2) against targets (M, 2)."""
    err = (np.asarray(pred, dtype=np.float64) - np.asarray(target, dtype=np.float64)) ** 2
    return float(err[:, 0].mean()), float(err[:, 1].mean())


def measure(observation: str, *, train_seeds: Sequence[int] = range(8), test_seeds: Sequence[int] = range(8, 10),
            eval_seeds: Sequence[int] = range(100, 110), epochs: int = 300, seed: int = 0, weight_decay: float = 0.0,
            states: str = "demonstration", data: dict | None = None) -> Learnability:
    """Clone the scripted foraging demonstration in ``observation`` and measure it (see the module docstring).

    ``states``: the state distribution of the training and held-out data (:data:`STATES`; the
    perturbed states of ``train_seeds`` and ``test_seeds``). ``data``: a cache {seeds tuple: rollout}
    shared by the calls of :func:`measure_all`.
    """
    if states not in STATES:
        raise ValueError(f"states: must be one of {STATES}, got {states!r}")
    start = time.process_time()
    data = {} if data is None else data
    rollouts = {}
    needed = (("train", tuple(train_seeds)), ("test", tuple(test_seeds))) if states == "demonstration" else ()
    for name, seeds in (*needed, ("eval", tuple(eval_seeds))):
        if seeds not in data:
            data[seeds] = demonstration_rollout(seeds)
        rollouts[name] = data[seeds]
    if states == "demonstration":
        x, y, _, _ = rollout_dataset(rollouts["train"], observation)
        xt, yt, _, step = rollout_dataset(rollouts["test"], observation)
    else:
        x, y, _, _ = perturbed_dataset(train_seeds, observation)
        xt, yt, _, step = perturbed_dataset(test_seeds, observation)
    bc = BCRegressor(x.shape[1], seed=seed, weight_decay=weight_decay)
    bc.fit(x, y, epochs=epochs)
    pred = bc.predict(xt)
    mse_v, mse_w = action_errors(pred, yt)
    trivial = np.broadcast_to(y.mean(0), yt.shape)
    tv, tw = action_errors(trivial, yt)
    late = step * rollouts["eval"].control_period >= START_SECONDS
    late_v, late_w = action_errors(pred[late], yt[late])
    late_tv, late_tw = action_errors(trivial[late], yt[late])
    train_v, train_w = action_errors(bc.predict(x), y)
    policy = bc.runtime(observation, metadata={"mission": MISSION, "algo": "bc", "observation": observation})
    returns = policy_returns(policy, eval_seeds, observation)
    return Learnability(observation=observation, states=states, n_inputs=x.shape[1], n_train=len(x), n_test=len(xt),
                        mse_v=mse_v, mse_w=mse_w, trivial_mse_v=tv, trivial_mse_w=tw, explained_v=1.0 - mse_v / tv,
                        explained_w=1.0 - mse_w / tw, explained=1.0 - (mse_v + mse_w) / (tv + tw),
                        explained_after_start=1.0 - (late_v + late_w) / (late_tv + late_tw),
                        train_mse=(train_v + train_w) / 2, bc_return_mean=float(returns.mean()),
                        bc_return_std=float(returns.std()), bc_returns=tuple(float(r) for r in returns),
                        demo_return_mean=float(rollouts["eval"].returns.mean()),
                        train_seeds=tuple(train_seeds), test_seeds=tuple(test_seeds), eval_seeds=tuple(eval_seeds),
                        epochs=epochs, cpu_seconds=time.process_time() - start)


def measure_all(observations: Sequence[str] = tuple(OBSERVATIONS), states: Sequence[str] = ("demonstration",),
                **kwargs) -> list[Learnability]:
    """:func:`measure` for every state distribution and observation set (the demonstration rollouts simulated once)."""
    data: dict = {}
    return [measure(obs, states=st, data=data, **kwargs) for st in states for obs in observations]


TABLE_COLUMNS = ("states", "observation", "train samples", "test samples", "held-out MSE v", "held-out MSE w",
                 "trivial MSE v", "trivial MSE w", "variance explained v", "variance explained w", "variance explained",
                 "explained after 5 s", "train MSE", "BC return", "demo return")


def table_rows(results: Sequence[Learnability]) -> list[list[str]]:
    return [[r.states, r.observation, str(r.n_train), str(r.n_test), f"{r.mse_v:.3f}", f"{r.mse_w:.3f}",
             f"{r.trivial_mse_v:.3f}", f"{r.trivial_mse_w:.3f}", f"{r.explained_v:.2f}", f"{r.explained_w:.2f}",
             f"{r.explained:.2f}", f"{r.explained_after_start:.2f}", f"{r.train_mse:.3f}",
             f"{r.bc_return_mean:.1f} ± {r.bc_return_std:.1f}", f"{r.demo_return_mean:.1f}"]
            for r in results]


def markdown_table(results: Sequence[Learnability]) -> str:
    """The results as a markdown table (one row per state distribution and observation set)."""
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "| --- |" + " ---: |" * (len(TABLE_COLUMNS) - 1)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(results)]
    return "\n".join(lines)


def write_csv(results: Sequence[Learnability], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = [f.name for f in dataclasses.fields(Learnability)]
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for r in results:
            w.writerow([" ".join(map(str, v)) if isinstance(v, tuple) else v for v in dataclasses.astuple(r)])
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m gail_trainer.learnability", description=__doc__.split("\n\n")[0])
    parser.add_argument("--observations", default=",".join(OBSERVATIONS), help="observation sets (comma-separated)")
    parser.add_argument("--states", default=",".join(STATES), help="state distributions (comma-separated)")
    parser.add_argument("--train-seeds", default="0:8", help="spawn seeds of the training rollouts (a:b or a,b,...)")
    parser.add_argument("--test-seeds", default="8:10", help="spawn seeds of the held-out rollouts")
    parser.add_argument("--eval-seeds", default="100:110", help="spawn seeds of the cloned policy's mission episodes")
    parser.add_argument("--epochs", type=int, default=300)
    parser.add_argument("--weight-decay", type=float, default=0.0)
    parser.add_argument("--seed", type=int, default=0, help="torch seed of the fit")
    parser.add_argument("--csv", help="also write the results to this CSV file")
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    results = measure_all(tuple(args.observations.split(",")), states=tuple(args.states.split(",")),
                          train_seeds=parse_seeds(args.train_seeds), test_seeds=parse_seeds(args.test_seeds),
                          eval_seeds=parse_seeds(args.eval_seeds), epochs=args.epochs, seed=args.seed,
                          weight_decay=args.weight_decay)
    print(markdown_table(results))
    print(f"\nCPU seconds: {sum(r.cpu_seconds for r in results):.1f} "
          f"({', '.join(f'{r.states}/{r.observation} {r.cpu_seconds:.1f}' for r in results)})")
    if args.csv:
        write_csv(results, args.csv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
