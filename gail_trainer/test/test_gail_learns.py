"""GAIL learns: a short run on a shipped bag beats its initial policy and the trivial policies.

Two cells. Controlled Speed with the paper's configuration, and Aggregation from the scripted
bag with the project's default, a cell the paper's configuration cannot imitate (it stands
still: 0.53, and below standing still, in ``results/paper``): there the final policy must beat
standing still by three standard errors on held-out spawn seeds.

Mission: Controlled Speed (reward ``-|0.1 - mean v|`` per step, demonstration: Random
capped at 0.11 m/s, return about -0.7). Its trivial policies are bad in opposite
directions: standing still (-5.1) and the Random behaviour at full speed (-7.8), so a
policy only beats both by imitating the demonstrated speed. (In Full Speed the Random
behaviour *is* the demonstration, which imitation cannot beat.)

Two seeds, 10 rounds of 2 envs each (3,060 agent steps), with a discriminator that
takes 8 steps per round at learning rate 1e-3 (the paper's defaults take 2 at 3e-4 and
need the full budget). Every policy is scored deterministically on the same 10
held-out spawn seeds; "beats by a margin" means the mean return is higher by more than
three standard errors of the difference of the two means.

The discriminator must have learnt what the demonstration looks like: the final one ranks
held-out expert samples (the demonstration re-executed from unseen seeds) above those of
the initial policy on the same seeds (8 episodes, 1,224 samples each) with an AUC above
chance by more than three standard deviations of a blind scorer's AUC. (The AUC, not the
accuracy at logit 0, which this test judged first: the accuracy hangs on the logit's bias,
and seed 0's was 0.554 on one machine and above the bar on another, while its AUC is
0.69. Against the *final* policy the AUC is printed, not judged: a generator that
imitates well drives it back towards chance.)
"""
from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from gail_trainer.config import TrainConfig, preset_config
from gail_trainer.demonstrations import load_demonstrations
from gail_trainer.evaluation import evaluate_policy, policy_rollout
from gail_trainer.networks import SwarmDiscriminator
from gail_trainer.rollouts import run_policy, sb3_actor
from gail_trainer.run_files import RunFiles
from gail_trainer.spaces import action_space, observation_space, to_normalized
from gail_trainer.swarm_task import mission_arena
from gail_trainer.train import train
from swarm_bags.rollout import rollout_script
from swarm_bags.trajectories import bag_rollout, rollout_to_trajectories
from swarm_behaviors.missions import demo_script
from swarm_interface.workspace import BAG_DIR

MISSION = "controlled_speed"
ROUNDS, ENVS, ROBOTS = 10, 2, 3
EVAL_SEEDS = tuple(range(100, 110))
BAG = BAG_DIR / MISSION / "demo"
HELD_OUT_SEED = 1000
"""Spawn seed of the held-out samples (training uses the bag's seeds 0-4 and its own episode seeds)."""


def config(out, seed: int) -> TrainConfig:
    """The paper's configuration (its discriminator sees the features and the action) at a small budget."""
    return preset_config("paper", algo="gail", mission=MISSION, out=str(out), demos=(str(BAG),), seed=seed,
                         envs=ENVS, robots=ROBOTS, timesteps=ENVS * ROBOTS * 51 * ROUNDS, snapshots=ROUNDS,
                         demo_batch_size=128, disc_updates=8, disc_lr=1e-3, n_epochs=10, learning_rate=2e-3)


@pytest.fixture(scope="module")
def demonstrations(tmp_path_factory):
    return load_demonstrations(config(tmp_path_factory.mktemp("cfg"), 0))


@pytest.fixture(scope="module")
def trivial() -> dict[str, np.ndarray]:
    """Returns on the evaluation seeds of the trivial policies: every robot stopped, every robot on Random."""
    arena = mission_arena(MISSION)

    def returns(behaviour: str) -> np.ndarray:
        return rollout_script(demo_script(behaviour, n_robots=ROBOTS), arena=arena, n_envs=len(EVAL_SEEDS),
                              n_robots=ROBOTS, seeds=EVAL_SEEDS, mission=MISSION).returns
    return {"standing still": returns("standing_still"), "Random": returns("full_speed")}


def margin(a: np.ndarray, b: np.ndarray) -> float:
    """Three standard errors of the difference of the means of two independent samples."""
    return 3.0 * float(np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b)))


def samples(rollout) -> tuple[th.Tensor, th.Tensor]:
    """(joint obs (S, 34), normalised actions (S, 2)) of every robot's every step of a rollout."""
    trajs = rollout_to_trajectories(rollout, action_map=to_normalized)
    obs = np.concatenate([t.obs[:-1] for t in trajs])
    acts = np.concatenate([t.acts for t in trajs])
    return th.as_tensor(obs, dtype=th.float32), th.as_tensor(acts, dtype=th.float32)


def auc(a: th.Tensor, b: th.Tensor) -> float:
    """The probability that a random element of ``a`` exceeds a random one of ``b`` (ties count 0)."""
    return float((a[:, None] > b[None]).float().mean())


def chance_auc_sd(n: int, m: int) -> float:
    """Standard deviation of the AUC of a scorer that cannot tell samples of size ``n`` and ``m`` apart."""
    return float(np.sqrt((n + m + 1) / (12.0 * n * m)))


def held_out_auc(files: RunFiles, cfg: TrainConfig) -> tuple[float, float, int]:
    """How well the final discriminator ranks held-out expert samples above those of the initial policy
    (snapshot 0) and above the final policy's own (sampled) actions: two AUCs, and the samples per class."""
    _, checkpoint = files.latest_checkpoint()
    net = SwarmDiscriminator(observation_space(), action_space(), hidden=cfg.disc_hidden)
    net.load_state_dict(th.load(checkpoint / "trainer.pt", weights_only=False)["extra"]["disc"])
    net.eval()
    expert = bag_rollout(BAG, n_rollouts=8, seed=HELD_OUT_SEED)
    initial = policy_rollout(files.snapshot(0), cfg, expert.seeds)
    model = PPO.load(checkpoint / "ppo.zip", device="cpu")
    th.manual_seed(0)
    final = run_policy(sb3_actor(model, deterministic=False), arena=mission_arena(MISSION),
                       seeds=expert.seeds, n_robots=ROBOTS)

    def logits(rollout) -> th.Tensor:
        obs, acts = samples(rollout)
        with th.no_grad():
            return net(obs, acts, obs, th.zeros(len(obs)))
    e = logits(expert)
    return auc(e, logits(initial)), auc(e, logits(final)), len(e)


@pytest.mark.parametrize("seed", [0, 1])
def test_gail_beats_its_initial_policy_and_the_trivial_policies(seed, demonstrations, trivial, tmp_path):
    cfg = config(tmp_path / "run", seed)
    train(cfg, demonstrations=demonstrations, progress=False)
    files = RunFiles(cfg.out)
    first = evaluate_policy(files.snapshot(0), cfg, EVAL_SEEDS)
    final = evaluate_policy(files.policy, cfg, EVAL_SEEDS)
    print(f"seed {seed}: final {final.mean():.2f} ± {final.std():.2f}, initial {first.mean():.2f} ± {first.std():.2f}, "
          + ", ".join(f"{k} {v.mean():.2f} ± {v.std():.2f}" for k, v in trivial.items()))
    for name, base in {"its initial policy": first, **trivial}.items():
        assert final.mean() > base.mean() + margin(final, base), \
            f"final {final.mean():.2f} ± {final.std():.2f} does not beat {name} {base.mean():.2f} ± {base.std():.2f}"

    initial_auc, final_auc, n = held_out_auc(files, cfg)
    print(f"seed {seed}: held-out discriminator AUC {initial_auc:.3f} against the initial policy, "
          f"{final_auc:.3f} against the final one, on {n} + {n} samples")
    assert initial_auc > 0.5 + 3 * chance_auc_sd(n, n), f"held-out discriminator AUC {initial_auc:.3f} ({n} + {n})"


AGGREGATION_ROUNDS, AGGREGATION_ENVS = 30, 16
"""30 rounds of 16 envs (73,440 agent steps, 7 % of the full budget)."""


@pytest.mark.parametrize("seed", [0, 1])
def test_the_default_imitates_aggregation_from_the_scripted_bag_and_beats_standing_still(seed, tmp_path):
    mission = "aggregation"
    cfg = TrainConfig(algo="gail", mission=mission, out=str(tmp_path / "run"), demos=(str(BAG_DIR / mission / "demo"),),
                      seed=seed, envs=AGGREGATION_ENVS, timesteps=AGGREGATION_ENVS * ROBOTS * 51 * AGGREGATION_ROUNDS,
                      snapshots=5, disc_updates=8, disc_lr=1e-3, n_epochs=10, learning_rate=2e-3)
    train(cfg, progress=False)
    final = evaluate_policy(RunFiles(cfg.out).policy, cfg, EVAL_SEEDS)
    still = rollout_script(demo_script("standing_still", n_robots=ROBOTS), arena=mission_arena(mission),
                           n_envs=len(EVAL_SEEDS), n_robots=ROBOTS, seeds=EVAL_SEEDS, mission=mission).returns
    print(f"seed {seed}: final {final.mean():.1f} ± {final.std():.1f}, standing still {still.mean():.1f} ± "
          f"{still.std():.1f}")
    assert final.mean() > still.mean() + margin(final, still), \
        f"final {final.mean():.1f} ± {final.std():.1f} does not beat standing still {still.mean():.1f} ± " \
        f"{still.std():.1f}"
