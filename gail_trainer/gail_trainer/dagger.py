"""An interactive expert for foraging: DAgger with the scripted demonstrator, and a PPO forager warm-started from it.

Foraging, issue "Imitation that works from the demonstrations people give", item 2. This is
its own condition ("interactive expert"), not learning from a bag: the expert is asked
about the states the learner visits.

DAgger (Ross, Gordon & Bagnell 2011, "A Reduction of Imitation Learning and Structured
Prediction to No-Regret Online Learning"): iteration i runs the mixture
``beta_i * expert + (1 - beta_i) * learner_i`` in ``envs`` fresh episodes, labels every
visited (step, robot) with the expert's action, aggregates all labelled pairs so far and
fits the next learner on them by behaviour cloning
(:class:`gail_trainer.bc_policy.BCRegressor`: MLP 64-64 tanh on the policy's local
values, MSE on the normalised mean action, warm-started from the previous learner).

The expert is the scripted foraging demonstrator, the behaviours core
(:class:`swarm_behaviors.controller.SwarmBehaviors` with the demonstration bag's script:
beacons and selection commands) acting on the true state. :func:`collect` steps the same
simulator as :func:`swarm_bags.rollout.rollout_script` (physics step by physics step) and
runs the behaviours core as a *shadow* on the executed trajectory: at every physics step it
computes, from the current poses and bumpers and its own behaviour state, the command it
would give every robot; the label of a control step is the mean of those commands over the
period (as a demonstration's action is). The executed command of a robot in a period is
the expert's (with probability ``beta``, drawn per robot and period) or the learner's,
computed from the robot's local observation at the start of the period and held. With
``beta = 1`` the episode *is* the scripted rollout (same observations, actions and rewards).

Each iteration's learner is evaluated as a policy (:func:`gail_trainer.rollouts.run_policy`,
its mission return on held-out spawn seeds).

:func:`finetune_ppo`: PPO (``gail_trainer.training.make_ppo``, the project's policy on
observation set ``heading_patch``) with its actor initialised from the DAgger policy and
fine-tuned on the foraging mission reward, after a critic warm-up with the actor frozen.

``python -m gail_trainer.dagger [--export PATH]`` runs DAgger and prints the per-iteration
table; ``python -m gail_trainer.dagger ppo --init PATH`` fine-tunes PPO from an exported policy.
"""
from __future__ import annotations

import argparse
import copy
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch as th

from feature_aggregator.features import SwarmFeatures
from feature_aggregator.rewards import MissionReward
from swarm_bags.rollout import BUMPER, TIME_TOLERANCE, Rollout, env_seeds
from swarm_behaviors.controller import SwarmBehaviors
from swarm_robot.observation_sets import LocalExtras, colors_of
from swarm_robot.robot_model import clamp_action
from swarm_sim_node.engine import SwarmSim

from .bc_policy import BCRegressor, policy_returns, save_runtime
from .spaces import to_normalized
from .swarm_task import EPISODE_SECONDS

MISSION = "foraging"


def demo_path() -> str:
    """The shipped scripted foraging demonstration bag."""
    from swarm_interface.workspace import BAG_DIR
    return str(BAG_DIR / MISSION / "demo")

LocalPolicy = Callable[[np.ndarray], np.ndarray]
"""``policy(local (E, N, 10 + K)) -> (v m/s, w rad/s) (E, N, 2)``, e.g. a runtime ``MlpPolicy``."""


# ----------------------------------------------------------------- the expert

@dataclass(frozen=True)
class Demonstrator:
    """The scripted demonstration of a bag: its script and the session it runs in."""

    script: object
    """The :class:`swarm_behaviors.script.DemoScript` (beacon sets and selection commands in time)."""
    arena: object
    n_robots: int
    control_period: float
    physics_dt: float

    @staticmethod
    def from_bag(path: str | None = None) -> Demonstrator:
        """The demonstrator of a demonstration bag (default: the shipped scripted foraging demonstration)."""
        from swarm_bags.trajectories import bag_script, load_demonstration

        bag = load_demonstration(path or demo_path(), mission=MISSION)
        script, _ = bag_script(bag)
        s = bag.session
        return Demonstrator(script=script, arena=s.arena_object(), n_robots=s.n_robots,
                            control_period=s.control_period, physics_dt=s.physics_dt)


class ShadowExpert:
    """The behaviours core under the script's events, asked for its commands every physics step.

    As in :func:`swarm_bags.rollout.rollout_script`: an event at time t applies before the
    first physics step starting at or after t; env e draws its random turns from seeds[e].
    """

    def __init__(self, demo: Demonstrator, *, seeds: Sequence[int]):
        self.demo = demo
        self.behaviors = SwarmBehaviors(n_envs=len(seeds), n_robots=demo.n_robots, arena=demo.arena,
                                        seed=tuple(seeds))
        self._events = demo.script.events
        self._next = 0

    def act(self, step: int, pos: np.ndarray, theta: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """The expert's commands (E, N, 2) for physics step ``step`` (the script's due events applied first)."""
        now = step * self.demo.physics_dt
        while self._next < len(self._events) and self._events[self._next].time <= now + TIME_TOLERANCE:
            event = self._events[self._next]
            if event.command is not None:
                self.behaviors.apply(event.command)
            else:
                self.behaviors.set_beacons(event.beacons)
            self._next += 1
        return self.behaviors.act(pos=pos, theta=theta, bumper=contact, dt=self.demo.physics_dt)

    def clone(self) -> ShadowExpert:
        """An independent copy (behaviour state, random draws and script position)."""
        out = ShadowExpert.__new__(ShadowExpert)
        out.demo, out._events, out._next = self.demo, self._events, self._next
        out.behaviors = copy.deepcopy(self.behaviors)
        return out


LABELS = ("shadow", "lookahead")
"""How a control step is labelled: ``shadow`` = the mean of the expert's commands along the executed
trajectory of the period; ``lookahead`` = the mean command of the expert executing the period itself
from the current state, in a copy of the simulator and of its behaviour state (what a demonstration's
action is: the command held for the period should be the one the expert's period averages to)."""


@dataclass(frozen=True)
class Collected:
    """One batch of mixture episodes labelled by the expert."""

    rollout: Rollout
    """The executed episodes: obs (T+1, E, N, 10 + K) in the observation set, acts = the executed mean commands."""
    labels: np.ndarray
    """(T, E, N, 2) the expert's mean (v, w) over each period along the executed trajectory."""
    expert_mask: np.ndarray
    """(T, E, N) bool: the robot executed the expert's commands in that period."""

    def dataset(self) -> tuple[np.ndarray, np.ndarray]:
        """(local inputs (T*E*N, 10 + K), normalised expert labels (T*E*N, 2))."""
        x = self.rollout.obs[:-1]
        return x.reshape(-1, x.shape[-1]), to_normalized(self.labels).reshape(-1, 2)


def collect(demo: Demonstrator, *, seeds: Sequence[int], beta: float, policy: LocalPolicy | None = None,
            observation: str = "heading_patch", rng: np.random.Generator | None = None,
            duration: float = EPISODE_SECONDS, label: str = "shadow") -> Collected:
    """Run the mixture of the expert and ``policy`` from ``seeds`` (one env each), the expert shadowing it.

    ``beta``: probability that a robot executes the expert's commands in a period (1: the
    scripted rollout; 0: the learner alone). ``policy`` may be None only with ``beta = 1``.
    ``label``: one of :data:`LABELS` (both give the scripted rollout's actions at ``beta = 1``).
    """
    if label not in LABELS:
        raise ValueError(f"label: must be one of {LABELS}, got {label!r}")
    if policy is None and beta < 1.0:
        raise ValueError("collect: a beta below 1 needs a learner policy")
    rng = np.random.default_rng(0) if rng is None else rng
    seeds = env_seeds(seeds, len(seeds))
    arena, e, n = demo.arena, len(seeds), demo.n_robots
    demo.script.validate(n_robots=n, bounds=arena.bounds)
    dt, period = demo.physics_dt, demo.control_period
    n_steps = int(round(duration / period))
    sim = SwarmSim(arena, n_envs=e, n_robots=n, physics_dt=dt, control_period=period, seed=seeds[0])
    starts = []
    for s in seeds:
        sim.rng = np.random.default_rng(s)
        starts.append(sim.spawn(1))
    sim.set_state(np.concatenate([p for p, _ in starts]), np.concatenate([t for _, t in starts]))
    expert = ShadowExpert(demo, seeds=seeds)
    features = SwarmFeatures(n_envs=e, n_robots=n, bounds=arena.bounds)
    reward = MissionReward(mission=arena.mission, n_envs=e, n_robots=n)
    extras = LocalExtras(observation, (e, n))

    def local(o: np.ndarray) -> np.ndarray:
        if not extras.size:
            return o
        return np.concatenate((o, extras.update(sim.theta, colors_of(o))), axis=-1)

    o = sim.observe()
    obs, feats, acts, labels, masks, rewards = [local(o)], [], [], [], [], []
    feats.append(features.update(positions=sim.pos, speeds=sim.speed, colors=sim.ground_color(), dt=0.0))
    pos, theta = [sim.pos.copy()], [sim.theta.copy()]
    contact = np.zeros((e, n), dtype=bool)
    step = 0
    for _ in range(n_steps):
        if beta >= 1.0:
            mask = np.ones((e, n), dtype=bool)
        else:
            mask = rng.random((e, n)) < beta
        learner = np.zeros((e, n, 2)) if policy is None else clamp_action(policy(obs[-1]))
        executed = np.zeros((e, n, 2))
        shadow = np.zeros((e, n, 2))
        latch = np.zeros((e, n), dtype=bool)
        if label == "lookahead":
            labels.append(_lookahead(sim, expert, step, contact))
        for _ in range(sim.substeps):
            cmd = clamp_action(expert.act(step, sim.pos, sim.theta, contact), sim.v_max)
            shadow += cmd
            sim.set_command(np.where(mask[..., None], cmd, learner))
            executed += sim.cmd
            sim.physics_step()
            contact = sim.read_bumper()
            latch |= contact
            step += 1
        acts.append(executed / sim.substeps)
        if label == "shadow":
            labels.append(shadow / sim.substeps)
        masks.append(mask)
        o = sim.observe()
        o[..., BUMPER] = latch
        obs.append(local(o))
        colors = sim.ground_color()
        feats.append(f := features.update(positions=sim.pos, speeds=sim.speed, colors=colors, dt=period))
        rewards.append(reward.step(features=f, positions=sim.pos, colors=colors))
        pos.append(sim.pos.copy())
        theta.append(sim.theta.copy())
    rollout = Rollout(obs=np.stack(obs), features=np.stack(feats), acts=np.stack(acts), rewards=np.stack(rewards),
                      pos=np.stack(pos), theta=np.stack(theta), seeds=seeds, mission=arena.mission,
                      control_period=float(period))
    return Collected(rollout=rollout, labels=np.stack(labels), expert_mask=np.stack(masks))


def _lookahead(sim: SwarmSim, expert: ShadowExpert, step: int, contact: np.ndarray) -> np.ndarray:
    """The expert's mean command (E, N, 2) over one period it executes itself from the current state (on copies)."""
    sim, expert = copy.deepcopy(sim), expert.clone()
    total = np.zeros((sim.n_envs, sim.n_robots, 2))
    for k in range(sim.substeps):
        sim.set_command(expert.act(step + k, sim.pos, sim.theta, contact))
        total += sim.cmd
        sim.physics_step()
        contact = sim.read_bumper()
    return total / sim.substeps


# ----------------------------------------------------------------- DAgger

@dataclass(frozen=True)
class Iteration:
    """One DAgger iteration: what was collected, and the learner fitted on everything so far."""

    iteration: int
    beta: float
    samples: int
    """Aggregated (state, expert action) pairs after this iteration."""
    collected_return: float
    """Mean mission return of the iteration's mixture episodes."""
    learner_agreement_mse: float
    """MSE (normalised) between the executing learner's commands and the expert's labels (NaN at beta = 1)."""
    train_mse: float
    return_mean: float
    """The new learner's mission return over the evaluation seeds (run_policy)."""
    return_std: float
    returns: tuple[float, ...]
    cpu_seconds: float


def beta_schedule(iteration: int, *, decay: float = 0.5) -> float:
    """beta_0 = 1 (the expert's own episodes: plain behaviour cloning), then decay**i."""
    return 1.0 if iteration == 0 else float(decay) ** iteration


@dataclass
class DaggerResult:
    iterations: list[Iteration]
    regressor: BCRegressor
    policy: object
    """The final learner as a runtime MlpPolicy."""
    data: tuple[np.ndarray, np.ndarray]
    """The aggregated dataset (inputs, normalised labels)."""
    observation: str
    best_iteration: int = -1
    """The iteration whose learner had the best mean return on the evaluation seeds (DAgger returns the best
    learner on validation)."""
    best_policy: object = None
    test_returns: tuple[float, ...] = ()
    """The final learner's returns on ``test_seeds`` (never used for selection)."""
    best_test_returns: tuple[float, ...] = ()
    """The best learner's returns on ``test_seeds``."""


def dagger(*, iterations: int = 10, envs: int = 16, observation: str = "heading_patch", beta_decay: float = 0.5,
           epochs_first: int = 100, epochs: int = 40, eval_seeds: Sequence[int] = range(100, 105), seed: int = 0,
           seed_offset: int = 10_000, demo: Demonstrator | None = None, evaluate: bool = True,
           label: str = "shadow", test_seeds: Sequence[int] = (),
           log: Callable[[str], None] | None = None) -> DaggerResult:
    """DAgger with the scripted foraging demonstrator (see the module docstring).

    Iteration i collects ``envs`` episodes from spawn seeds ``seed_offset + i * envs + k``
    (never the evaluation seeds) with ``beta_schedule(i, decay=beta_decay)``, then trains the
    learner ``epochs_first`` (iteration 0) or ``epochs`` more epochs on the aggregate. The final and the
    best learner (by mean return on ``eval_seeds``) are evaluated on ``test_seeds`` as well.
    """
    demo = demo or Demonstrator.from_bag()
    rng = np.random.default_rng(seed)
    bc: BCRegressor | None = None
    policy = None
    xs, ys, out = [], [], []
    best = (-np.inf, -1, None)
    for i in range(iterations):
        start = time.process_time()
        beta = beta_schedule(i, decay=beta_decay)
        seeds = [seed_offset + i * envs + k for k in range(envs)]
        col = collect(demo, seeds=seeds, beta=beta, policy=policy, observation=observation, rng=rng, label=label)
        x, y = col.dataset()
        xs.append(x)
        ys.append(y)
        learner = ~col.expert_mask.reshape(-1)
        agree = (float(((to_normalized(col.rollout.acts).reshape(-1, 2)[learner] - y[learner]) ** 2).mean())
                 if learner.any() else float("nan"))
        if bc is None:
            bc = BCRegressor(x.shape[1], seed=seed)
        data_x, data_y = np.concatenate(xs), np.concatenate(ys)
        bc.fit(data_x, data_y, epochs=epochs_first if i == 0 else epochs)
        train_mse = float(((bc.predict(data_x) - data_y) ** 2).mean())
        policy = bc.runtime(observation, metadata={"mission": MISSION, "algo": "dagger", "iteration": i,
                                                   "observation": observation})
        returns = policy_returns(policy, eval_seeds, observation) if evaluate else np.full(1, np.nan)
        it = Iteration(iteration=i, beta=beta, samples=len(data_x), collected_return=float(col.rollout.returns.mean()),
                       learner_agreement_mse=agree, train_mse=train_mse, return_mean=float(returns.mean()),
                       return_std=float(returns.std()), returns=tuple(float(r) for r in returns),
                       cpu_seconds=time.process_time() - start)
        out.append(it)
        if it.return_mean > best[0]:
            best = (it.return_mean, i, policy)
        if log:
            log(f"iteration {i}: beta {beta:.3f}, {it.samples} samples, collected {it.collected_return:.1f}, "
                f"learner {it.return_mean:.1f} ± {it.return_std:.1f} ({it.cpu_seconds:.1f} s CPU)")
    test = best_test = ()
    if test_seeds:
        test = tuple(float(r) for r in policy_returns(policy, test_seeds, observation))
        best_test = tuple(float(r) for r in policy_returns(best[2], test_seeds, observation))
    return DaggerResult(iterations=out, regressor=bc, policy=policy, data=(np.concatenate(xs), np.concatenate(ys)),
                        observation=observation, best_iteration=best[1], best_policy=best[2], test_returns=test,
                        best_test_returns=best_test)


def iteration_table(iterations: Sequence[Iteration]) -> str:
    lines = ["| iteration | beta | samples | mixture return | learner-vs-expert MSE | train MSE | learner return "
             "| CPU s |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for it in iterations:
        lines.append(f"| {it.iteration} | {it.beta:.3f} | {it.samples} | {it.collected_return:.1f} | "
                     f"{it.learner_agreement_mse:.3f} | {it.train_mse:.3f} | "
                     f"{it.return_mean:.1f} ± {it.return_std:.1f} | {it.cpu_seconds:.1f} |")
    return "\n".join(lines)


# ----------------------------------------------------------------- PPO from the DAgger policy

@dataclass(frozen=True)
class PpoResult:
    returns_initial: tuple[float, ...]
    """Evaluation returns of the warm-started actor before any PPO update."""
    returns_final: tuple[float, ...]
    history: tuple[tuple[int, float], ...]
    """(agent steps, training mission return mean) per evaluated round."""
    best_returns: tuple[float, ...]
    """Evaluation returns of the best evaluated snapshot (by mean)."""
    best_timesteps: int
    cpu_seconds: float
    policy: object
    best_policy: object
    test_returns: tuple[float, ...] = ()
    """The final policy's returns on ``test_seeds`` (never used for selection)."""
    warm_policy: object = None
    """The actor after the critic warm-up (the initial actor: it is frozen then)."""


def finetune_ppo(init=None, *, observation: str = "heading_patch", timesteps: int = 1_000_000, envs: int = 32,
                 critic_rounds: int = 5,
                 learning_rate: float = 3e-4, log_std_init: float = -1.5, n_epochs: int = 5, ent_coef: float = 0.0,
                 gamma: float = 0.97, clip_range: float = 0.1, eval_seeds: Sequence[int] = range(100, 105),
                 eval_every: int = 0, test_seeds: Sequence[int] = (), seed: int = 0,
                 log: Callable[[str], None] | None = None) -> PpoResult:
    """PPO on the foraging mission reward, the actor initialised from ``init`` (a runtime MlpPolicy, e.g. the
    DAgger learner; None: PPO's own random initialisation in ``observation``), the project's PPO
    (:func:`gail_trainer.training.make_ppo`).

    First ``critic_rounds`` rounds train only the value function (actor and log std frozen), so the
    advantages the actor first sees come from a critic of the warm-started policy; then PPO
    updates everything for ``timesteps`` agent steps. ``eval_every`` rounds (0: only at the end)
    the deterministic actor is evaluated on ``eval_seeds`` and the best one kept.
    """
    from .bc_policy import load_into_sb3
    from .config import TrainConfig
    from .export import runtime_policy
    from .training import make_env, make_ppo

    start = time.process_time()
    observation = init.observation if init is not None else observation
    cfg = TrainConfig(algo="ppo", mission=MISSION, observation=observation, envs=envs, seed=seed,
                      learning_rate=learning_rate, log_std_init=log_std_init, n_epochs=n_epochs, ent_coef=ent_coef,
                      gamma=gamma, clip_range=clip_range, timesteps=timesteps, out="/nonexistent")
    env = make_env(cfg)
    model = make_ppo(cfg, env)
    if init is not None:
        load_into_sb3(init, model.policy)

    def evaluate() -> np.ndarray:
        return policy_returns(runtime_policy(model.policy), eval_seeds, observation)

    initial = evaluate()
    if log:
        log(f"warm start: {initial.mean():.1f} ± {initial.std():.1f}")
    actor = [*model.policy.mlp_extractor.policy_net.parameters(), *model.policy.action_net.parameters(),
             model.policy.log_std]
    history: list[tuple[int, float]] = []
    if critic_rounds:
        for p in actor:
            p.requires_grad_(False)
        model.learn(critic_rounds * cfg.round_timesteps, reset_num_timesteps=False)
        for p in actor:
            p.requires_grad_(True)
        history.append((model.num_timesteps, float(np.mean(env.pop_returns()))))
    warm = runtime_policy(model.policy)
    best = (float(initial.mean()), tuple(float(r) for r in initial), 0, warm)
    rounds = max(1, timesteps // cfg.round_timesteps)
    chunk = eval_every if eval_every else rounds
    done = 0
    while done < rounds:
        k = min(chunk, rounds - done)
        model.learn(k * cfg.round_timesteps, reset_num_timesteps=False)
        done += k
        train_ret = float(np.mean(env.pop_returns()))
        history.append((model.num_timesteps, train_ret))
        r = evaluate()
        if r.mean() > best[0]:
            best = (float(r.mean()), tuple(float(v) for v in r), model.num_timesteps, runtime_policy(model.policy))
        if log:
            log(f"{model.num_timesteps} steps: training {train_ret:.1f}, eval {r.mean():.1f} ± {r.std():.1f} "
                f"({time.process_time() - start:.0f} s CPU)")
    final = r
    env.close()
    policy = runtime_policy(model.policy)
    test = tuple(float(v) for v in policy_returns(policy, test_seeds, observation)) if test_seeds else ()
    return PpoResult(returns_initial=tuple(float(v) for v in initial), returns_final=tuple(float(v) for v in final),
                     test_returns=test, warm_policy=warm, history=tuple(history), best_returns=best[1],
                     best_timesteps=best[2], cpu_seconds=time.process_time() - start, policy=policy,
                     best_policy=best[3])


# ----------------------------------------------------------------- command line

def parse_seeds(text: str) -> tuple[int, ...]:
    """``a:b`` (range) or ``a,b,c``."""
    if ":" in text:
        lo, hi = text.split(":")
        return tuple(range(int(lo), int(hi)))
    return tuple(int(s) for s in text.split(","))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    th.set_num_threads(1)
    if argv[:1] == ["ppo"]:
        from turtlebot_controller.policy_runtime import load_policy

        p = argparse.ArgumentParser(prog="python -m gail_trainer.dagger ppo",
                                    description="PPO on the foraging reward, warm-started from an exported policy")
        p.add_argument("--init", help="exported policy (e.g. the DAgger policy) to start the actor from "
                                      "(default: PPO's random initialisation)")
        p.add_argument("--observation", default="heading_patch", help="observation set without --init")
        p.add_argument("--timesteps", type=int, default=1_000_000)
        p.add_argument("--envs", type=int, default=32)
        p.add_argument("--critic-rounds", type=int, default=5)
        p.add_argument("--lr", type=float, default=3e-4)
        p.add_argument("--log-std", type=float, default=-1.5)
        p.add_argument("--epochs", type=int, default=5)
        p.add_argument("--clip", type=float, default=0.1)
        p.add_argument("--gamma", type=float, default=0.97)
        p.add_argument("--eval-every", type=int, default=20, help="rounds between evaluations (0: at the end)")
        p.add_argument("--eval-seeds", default="100:110", help="seeds of the periodic evaluations")
        p.add_argument("--test-seeds", default="200:210", help="seeds of the final policy's test episodes")
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--export", help="write the final PPO actor here (and the best one as <stem>_best)")
        a = p.parse_args(argv[1:])
        res = finetune_ppo(load_policy(a.init) if a.init else None, observation=a.observation, timesteps=a.timesteps,
                           envs=a.envs, critic_rounds=a.critic_rounds,
                           learning_rate=a.lr, log_std_init=a.log_std, n_epochs=a.epochs, clip_range=a.clip,
                           gamma=a.gamma, eval_seeds=parse_seeds(a.eval_seeds), eval_every=a.eval_every,
                           test_seeds=parse_seeds(a.test_seeds), seed=a.seed, log=print)
        fmt = lambda r: f"{np.mean(r):.1f} ± {np.std(r):.1f} ({', '.join(f'{v:g}' for v in r)})"  # noqa: E731
        print(f"warm start {fmt(res.returns_initial)}\nfinal {fmt(res.returns_final)}\n"
              f"best {fmt(res.best_returns)} at {res.best_timesteps} steps\n"
              f"final on the test seeds {fmt(res.test_returns)}\nCPU {res.cpu_seconds:.0f} s")
        if a.export:
            save_runtime(res.policy, a.export)
            stem = Path(a.export).with_suffix("")
            save_runtime(res.best_policy, stem.parent / f"{stem.name}_best")
        return 0
    p = argparse.ArgumentParser(prog="python -m gail_trainer.dagger", description=__doc__.split("\n\n")[0])
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--envs", type=int, default=16, help="episodes collected per iteration")
    p.add_argument("--observation", default="heading_patch")
    p.add_argument("--beta-decay", type=float, default=0.5)
    p.add_argument("--epochs-first", type=int, default=100)
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--eval-seeds", default="100:110", help="seeds of each iteration's evaluation (validation)")
    p.add_argument("--test-seeds", default="200:210", help="seeds of the final and best learner's test episodes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--label", default="shadow", choices=LABELS, help="how learner-visited states are labelled")
    p.add_argument("--export", help="write the final learner in the exported policy format (.npz + .json)")
    a = p.parse_args(argv)
    start = time.process_time()
    res = dagger(iterations=a.iterations, envs=a.envs, observation=a.observation, beta_decay=a.beta_decay,
                 epochs_first=a.epochs_first, epochs=a.epochs, eval_seeds=parse_seeds(a.eval_seeds), seed=a.seed,
                 label=a.label,
                 test_seeds=parse_seeds(a.test_seeds), log=print)
    print(iteration_table(res.iterations))
    fmt = lambda r: f"{np.mean(r):.1f} ± {np.std(r):.1f} ({', '.join(f'{v:g}' for v in r)})"  # noqa: E731
    print(f"final learner on the test seeds: {fmt(res.test_returns)}\n"
          f"best learner (iteration {res.best_iteration}) on the test seeds: {fmt(res.best_test_returns)}")
    print(f"CPU seconds: {time.process_time() - start:.1f}")
    if a.export:
        print(save_runtime(res.policy, a.export))
        stem = Path(a.export).with_suffix("")
        print(save_runtime(res.best_policy, stem.parent / f"{stem.name}_best"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
