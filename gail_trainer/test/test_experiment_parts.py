"""Pure parts of the experiment grid: the job DAG, scores, the feature distance, trivial policies, trainer options."""
from __future__ import annotations

import argparse

import numpy as np
import pytest
import torch as th
from scipy.stats import wasserstein_distance

from feature_aggregator.features import AVERAGE_SPEED, FEATURE_GROUPS, N_FEATURES
from gail_trainer.config import TrainConfig, add_config_arguments, config_from_args
from gail_trainer.experiment.feature_distance import feature_distance, feature_scales, pooled, wasserstein_1d
from gail_trainer.experiment.grid import VARIANT_TARGETS, ExperimentSpec, build_jobs
from gail_trainer.experiment.report import ratio_score
from gail_trainer.experiment.trivial import baseline_candidates, trivial_rollout
from gail_trainer.networks import SwarmDiscriminator, discriminator, kept_features
from gail_trainer.spaces import action_space, observation_space
from gail_trainer.swarm_task import mission_arena


def test_full_grid_is_the_papers_protocol_as_a_dag():
    jobs = build_jobs(ExperimentSpec(out="results/x"))
    kinds = [j.kind for j in jobs]
    assert {k: kinds.count(k) for k in set(kinds)} == {"ppo": 6, "trivial": 6, "gail": 60, "eval": 60}
    index = {j.id: n for n, j in enumerate(jobs)}
    assert all(index[d] < index[j.id] for j in jobs for d in j.deps)  # dependencies first
    gail = {j.id: j for j in jobs if j.kind == "gail"}
    ppo_demo = gail["gail/paper/foraging/ppo/3"]
    assert ppo_demo.deps == ("ppo/foraging",) and ppo_demo.params["config"]["seed"] == 3
    assert len(ppo_demo.params["config"]["demos"]) == 5 and ppo_demo.params["config"]["snapshots"] == 100
    assert gail["gail/paper/foraging/scripted/0"].params["config"]["demos"][0].endswith("bags/foraging/demo")
    assert len({j.key for j in jobs}) == len(jobs)


def test_variants_run_on_the_missions_the_paper_could_not_imitate():
    jobs = build_jobs(ExperimentSpec(out="x", variants=("paper", "spectral_norm", "long"), preset="quick"))
    cells = {tuple(j.id.split("/")[1:4]) for j in jobs if j.kind == "gail" and not j.id.startswith("gail/paper")}
    assert cells == {(v, m, s) for v in ("spectral_norm", "long") for m, sources in VARIANT_TARGETS.items()
                     for s in sources}
    long = next(j for j in jobs if j.id == "gail/long/dispersion/ppo/1").params["config"]
    paper = next(j for j in jobs if j.id == "gail/paper/dispersion/ppo/1").params["config"]
    assert long["timesteps"] == 3 * paper["timesteps"]
    assert next(j for j in jobs if j.id == "gail/spectral_norm/foraging/scripted/0").params["config"][
        "disc_spectral_norm"] is True
    richer = build_jobs(ExperimentSpec(out="x", variants=("paper", "heading_patch"), preset="quick"))
    cells = {tuple(j.id.split("/")[2:4]) for j in richer if j.id.startswith("gail/heading_patch/")}
    assert cells == {("foraging", "scripted"), ("foraging", "ppo")}
    assert next(j for j in richer if j.id == "gail/heading_patch/foraging/ppo/0").params["config"][
        "observation"] == "heading_patch"


@pytest.mark.parametrize("bad, field", [({"missions": ("swimming",)}, "missions"),
                                        ({"sources": ("teleop",)}, "sources"),
                                        ({"variants": ("magic",)}, "variants"), ({"runs": 0}, "runs")])
def test_bad_spec_names_the_field(bad, field):
    with pytest.raises(ValueError, match=field):
        ExperimentSpec(out="x", **bad)


def test_wasserstein_matches_scipy_and_the_distance_is_in_demonstration_spreads():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 300), rng.normal(0.5, 2, 170)
    assert wasserstein_1d(a, b) == pytest.approx(wasserstein_distance(a, b), rel=1e-12)
    demo = rng.normal(0, 2, (400, 3))
    demo[:, 2] = 0.0  # a feature the demonstrations hold constant
    scales = feature_scales(demo, [rng.normal(0, 1, (400, 3))])
    assert scales[0] == pytest.approx(demo[:, 0].std()) and scales[2] > 0
    assert feature_distance(demo, demo, scales) == 0.0
    shifted = demo + np.array([2.0, 2.0, 0.0])
    assert feature_distance(shifted, demo, scales, columns=[0, 1]) == pytest.approx(1.0, rel=0.05)
    with pytest.raises(ValueError, match="T\\+1, E, F"):
        pooled(np.zeros((1, 2, 3)))


def test_ratio_scores_and_their_bootstrap_interval():
    rng = np.random.default_rng(0)
    s = ratio_score([9.0, 11.0, 10.0], [0.0, 1.0, -1.0], 10.0, rng=rng)
    assert s.value == pytest.approx(1.0) and s.low <= 1.0 <= s.high
    assert ratio_score([5.0], 0.0, 10.0, rng=rng).value == pytest.approx(0.5)
    assert ratio_score([5.0], 0.0, 10.0, rng=rng).low is None  # one run: no interval
    assert np.isnan(ratio_score([5.0, 6.0], 3.0, 3.0, rng=rng).value)  # demonstration = reference


def test_trivial_policies_do_what_they_say():
    arena = mission_arena("full_speed")
    still = trivial_rollout("stand_still", arena=arena, seeds=[1, 2])
    straight = trivial_rollout("straight", arena=arena, seeds=[1, 2])
    random = trivial_rollout("random", arena=arena, seeds=[1, 2])
    assert np.all(still.features[1:, :, AVERAGE_SPEED] == 0.0)
    assert straight.acts[0, :, :, 1].max() == 0.0 and straight.acts[0, :, :, 0].min() > 0.3
    assert random.returns.min() > still.returns.max()
    assert "random" not in baseline_candidates("full_speed") and "stand_still" not in baseline_candidates(
        "standing_still")
    assert len(baseline_candidates("foraging")) == 3


def test_discriminator_options_from_the_command_line():
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, algo="gail")
    args = parser.parse_args(["--mission", "dispersion", "--out", "x", "--demos", "b", "--disc-spectral-norm",
                              "--disc-input-noise", "0.3", "--disc-drop", "coverage,travel", "--bc-epochs", "2"])
    cfg = config_from_args(args)
    assert (cfg.disc_spectral_norm, cfg.disc_input_noise, cfg.disc_drop, cfg.bc_epochs) == (
        True, 0.3, ("coverage", "travel"), 2)
    with pytest.raises(SystemExit):
        parser.parse_args(["--mission", "m", "--out", "x", "--demos", "b", "--disc-spectral-norm", "maybe"])
    with pytest.raises(ValueError, match="disc_drop: unknown feature groups"):
        TrainConfig(algo="gail", demos=("b",), disc_drop=("colour",))
    with pytest.raises(ValueError, match="at least one feature group"):
        TrainConfig(algo="gail", demos=("b",), disc_drop=tuple(FEATURE_GROUPS))

    net = discriminator(cfg, observation_space(), action_space())
    assert len(net.features) == N_FEATURES - 17
    assert sum(isinstance(m, th.nn.Linear) and hasattr(m, "parametrizations") for m in net.modules()) == 3
    th.manual_seed(0)
    state, action = th.randn(8, 34), th.randn(8, 2)
    net.eval()
    assert th.equal(net(state, action, state, None), net(state, action, state, None))  # no noise for the reward
    net.train()
    assert not th.equal(net(state, action, state, None), net(state, action, state, None))
    changed = state.clone()
    changed[:, 10 + 22] += 5.0  # colour travel time, a dropped feature
    net.eval()
    assert th.equal(net(state, action, state, None), net(changed, action, changed, None))


def test_default_discriminator_keeps_the_papers_state_layout():
    net = SwarmDiscriminator(observation_space(), action_space())
    assert kept_features() == tuple(range(N_FEATURES))
    assert sorted(net.state_dict()) == sorted(
        ["mlp.normalize_input.running_mean", "mlp.normalize_input.running_var", "mlp.normalize_input.count",
         "mlp.dense0.weight", "mlp.dense0.bias", "mlp.dense1.weight", "mlp.dense1.bias", "mlp.dense_final.weight",
         "mlp.dense_final.bias"])


def test_beyond_paper_options_train_and_keep_the_untrained_initial_policy(tmp_path):
    from gail_trainer.run_files import RunFiles
    from gail_trainer.train import train
    from swarm_interface.workspace import BAG_DIR
    from turtlebot_controller.policy_runtime import load_policy

    base = dict(algo="gail", mission="dispersion", demos=(str(BAG_DIR / "dispersion" / "demo"),), envs=2,
                timesteps=2 * 306, snapshots=2, n_epochs=1, seed=4)
    paper = RunFiles(train(TrainConfig(out=str(tmp_path / "paper"), **base), progress=False).parent)
    beyond = RunFiles(train(TrainConfig(out=str(tmp_path / "beyond"), disc_spectral_norm=True, disc_input_noise=0.5,
                                        disc_drop=("coverage",), bc_epochs=2, **base), progress=False).parent)
    obs = np.random.default_rng(0).uniform(0, 1, (16, 10))
    assert np.array_equal(load_policy(paper.snapshot(0))(obs), load_policy(beyond.snapshot(0))(obs))
    assert not np.allclose(load_policy(paper.policy)(obs), load_policy(beyond.policy)(obs))


def test_scaled_arena_and_script_keep_the_density(tmp_path):
    from gail_trainer.experiment.scaling import (
        density_factor,
        read_rows,
        scale_arena,
        scale_reference_job,
        scale_script,
    )
    from swarm_behaviors.missions import demo_script

    arena = mission_arena("foraging")
    big = scale_arena(arena, density_factor(12))
    assert big.bounds == pytest.approx(tuple(2 * b for b in arena.bounds))
    assert [p.radius for p in big.patches] == pytest.approx([2 * p.radius for p in arena.patches])
    assert big.spawn_zones[0].size == pytest.approx((2.4, 2.4)) and big.mission == "foraging"
    script = scale_script(demo_script("foraging", n_robots=12), 2.0)
    beacons = next(e.beacons for e in script.events if e.beacons)
    original = next(e.beacons for e in demo_script("foraging").events if e.beacons)
    assert [b.center for b in beacons] == [(2 * b.center[0], 2 * b.center[1]) for b in original]
    scale_reference_job(str(tmp_path), "aggregation", [3, 6], 2, None)
    rows = read_rows(tmp_path / "scaling.csv")
    assert sorted({(st, n) for st, n, _, _ in rows}) == [("scripted", 3), ("scripted", 6)] and len(rows) == 4


def test_eta_from_finished_jobs_and_seconds_per_round():
    from gail_trainer.experiment.engine import Progress, estimate, job_rounds

    jobs = build_jobs(ExperimentSpec(out="x", missions=("dispersion",), preset="quick", runs=1))
    ppo, trivial, gail, evaluation = (next(j for j in jobs if j.kind == k) for k in ("ppo", "trivial", "gail", "eval"))
    progress = Progress(total=len(jobs))
    assert estimate(progress, [gail], [], 2) is None and "ETA ?" in progress.line()
    progress.finished(ppo, 300.0)  # 30 rounds
    progress.finished(trivial, 20.0)
    assert job_rounds(ppo) == 30 and job_rounds(gail) == 16 and job_rounds(trivial) is None
    assert estimate(progress, [gail, trivial], [], 2) == pytest.approx((16 * 10.0 + 20.0) / 2)
    assert estimate(progress, [evaluation], [], 1) == pytest.approx(300.0)  # unknown kind: the slowest mean


def test_experiment_command_names_bad_input(tmp_path, capsys):
    from swarmgail.cli import main as swarmgail

    assert swarmgail(["experiment", "--missions", "swimming", "--out", str(tmp_path)]) == 2
    assert "missions: unknown ['swimming']" in capsys.readouterr().err
    assert swarmgail(["experiment", "--variants", "all", "--scale-robots", "1", "--out", str(tmp_path)]) == 2
    assert "scale_robots" in capsys.readouterr().err
    assert swarmgail(["experiment", "--out", str(tmp_path), "--report-only"]) == 1
    assert "holds no experiment" in capsys.readouterr().err
