"""Demonstrations decide the swarm: robots, control period, physics step and arena come from the bags' sessions."""
import dataclasses
import json

import numpy as np
import pytest

from gail_trainer.config import TrainConfig
from gail_trainer.demonstrations import fit_to_demonstrations, load_demonstrations
from gail_trainer.rollouts import run_policy
from gail_trainer.swarm_task import default_arena_path, mission_arena
from swarm_bags.rollout_bag import write_rollout_bag
from swarm_interface.workspace import BAG_DIR
from swarm_robot.arena import Arena, arena_to_json
from swarmgail.cli import main as swarmgail

MISSION = "full_speed"


def drive(local, features):
    return np.broadcast_to([0.2, 0.3], local.shape[:2] + (2,))


def demo_bag(path, *, robots=3, control_period=1.0, arena: Arena | None = None, seconds=5.0):
    """A demonstration bag of ``robots`` robots driving in circles for ``seconds`` s (source ppo: read from its
    topics)."""
    arena = arena or mission_arena(MISSION)
    rollout = run_policy(drive, arena=arena, seeds=[3], n_robots=robots, episode_seconds=seconds,
                         control_period=control_period)
    return write_rollout_bag(path, rollout, 0, arena=arena, control_period=control_period, physics_dt=0.1)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("fit")
    wide = dataclasses.replace(mission_arena(MISSION), name="wide", bounds=(-3.0, -3.0, 3.0, 3.0))
    (root / "wide.json").write_text(arena_to_json(wide))
    return {"three": demo_bag(root / "three"), "five": demo_bag(root / "five", robots=5),
            "half": demo_bag(root / "half", control_period=0.5), "wide": demo_bag(root / "wide", arena=wide),
            "wide_arena": root / "wide.json", "root": root}


def gail(bags, *names, **fields):
    return TrainConfig(algo="gail", mission=MISSION, demos=tuple(str(bags[n]) for n in names), **fields)


def test_settings_not_given_are_taken_from_the_bags(bags):
    cfg = fit_to_demonstrations(gail(bags, "five"), given=set())
    assert (cfg.robots, cfg.control_period, cfg.physics_dt, cfg.arena) == (5, 1.0, 0.1, "")
    assert fit_to_demonstrations(gail(bags, "half"), given={"robots"}).control_period == 0.5
    cfg = fit_to_demonstrations(gail(bags, "wide"), given=set())
    assert cfg.arena == str(bags["wide"]) and mission_arena(MISSION, cfg.arena).bounds == (-3.0, -3.0, 3.0, 3.0)
    # the recorded arena under another name, or the mission's file named explicitly, agree
    assert fit_to_demonstrations(gail(bags, "wide", arena=str(bags["wide_arena"])), given={"arena"}).arena == \
        str(bags["wide_arena"])
    assert fit_to_demonstrations(gail(bags, "three", arena=str(default_arena_path(MISSION))),
                                 given={"arena"}).robots == 3


def test_contradictions_name_both_values_and_the_bag(bags):
    five, three = str(bags["five"]), str(bags["three"])
    with pytest.raises(ValueError, match=f"robots: --robots 3 contradicts {five}, recorded with robots 5"):
        fit_to_demonstrations(gail(bags, "five", robots=3), given={"robots"})
    with pytest.raises(ValueError, match=f"demos: {three} was recorded with robots 3, {five} with 5"):
        fit_to_demonstrations(gail(bags, "three", "five"), given=set())
    with pytest.raises(ValueError, match="control_period: --control-period 1.0 contradicts .*half, recorded with "
                                         "control period 0.5"):
        fit_to_demonstrations(gail(bags, "half", control_period=1.0), given={"control_period"})
    with pytest.raises(ValueError, match=f"arena: --arena .*full_speed.json contradicts {bags['wide']}, recorded in "
                                         "another arena 'wide'"):
        fit_to_demonstrations(gail(bags, "wide", arena=str(default_arena_path(MISSION))), given={"arena"})
    with pytest.raises(ValueError, match=f"demos: {three} was recorded in arena 'full_speed', .*wide in another"):
        fit_to_demonstrations(gail(bags, "three", "wide"), given=set())
    # a library caller's configuration is checked against the bags, too
    with pytest.raises(ValueError, match="robots: --robots 3 contradicts"):
        load_demonstrations(gail(bags, "five"))


def test_train_takes_five_robots_from_the_bag_and_refuses_three(bags, capsys):
    out = bags["root"] / "run5"
    common = ["train", "gail", "--mission", MISSION, "--demos", str(bags["five"]), "--envs", "1", "--timesteps",
              "50", "--snapshots", "1", "--demo-batch-size", "25", "--no-progress", "--episode-seconds", "5"]
    assert swarmgail([*common, "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["robots"] == 5 and cfg["timesteps"] == 50  # two rounds of 1 env x 5 robots x 5 steps
    capsys.readouterr()
    assert swarmgail([*common, "--out", str(bags["root"] / "run3"), "--robots", "3"]) == 1
    err = capsys.readouterr().err
    assert f"robots: --robots 3 contradicts {bags['five']}, recorded with robots 5" in err
    assert not (bags["root"] / "run3").exists()


def test_demonstrations_cover_the_training_horizon(bags):
    recorded = load_demonstrations(gail(bags, "three", episode_seconds=3.0))  # a 5 s rollout bag, cut
    assert recorded.horizon == 3.0 and all(len(t.acts) == 3 for t in recorded.trajectories)
    assert recorded.notes == (f"{bags['three']}: recorded 5 s, cut to the training horizon of 3 s",)
    whole = load_demonstrations(gail(bags, "three", episode_seconds=5.0))
    assert whole.notes == () and np.allclose(recorded.returns, [sum(t.rews[:3]) for t in whole.trajectories[:1]])
    demo = str(BAG_DIR / "aggregation" / "demo")
    replayed = load_demonstrations(TrainConfig(algo="gail", mission="aggregation", demos=(demo,), episode_seconds=20.0,
                                               demo_rollouts=2))
    assert replayed.horizon == 20.0 and {len(t.acts) for t in replayed.trajectories} == {20}
    assert replayed.notes == (f"{demo}: recorded 51 s, re-executed for the training horizon of 20 s (its commands "
                              "after that left out)",)


def test_a_recorded_bag_shorter_than_the_training_horizon_is_refused(bags, tmp_path, capsys):
    assert swarmgail(["train", "gail", "--mission", MISSION, "--demos", str(bags["five"]), "--out",
                      str(tmp_path / "a"), "--no-progress"]) == 1
    assert (f"demos: {bags['five']} covers 5 s, shorter than the training horizon of 51 s; pass --episode-seconds 5"
            in capsys.readouterr().err)


def test_errors_name_the_file_the_user_gave(bags, tmp_path, capsys):
    mcap = next(bags["three"].glob("*.mcap"))
    assert swarmgail(["train", "gail", "--mission", "aggregation", "--demos", str(mcap), "--out",
                      str(tmp_path / "a"), "--no-progress"]) == 1
    assert f"{mcap}: recorded mission is 'full_speed', not 'aggregation'" in capsys.readouterr().err
    bad = tmp_path / "bad_arena.json"
    bad.write_text(json.dumps({"version": 1, "mission": MISSION, "bounds": [0, 0, -1, 1]}))
    assert swarmgail(["train", "ppo", "--mission", MISSION, "--arena", str(bad), "--out", str(tmp_path / "b"),
                      "--envs", "1", "--timesteps", "153", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert f"arena: {bad}: bounds" in err, err
