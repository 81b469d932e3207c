"""The six scripted mission demonstrations: files, arenas, and that they do their missions."""
from pathlib import Path

import numpy as np
import pytest

from feature_aggregator.features import AVERAGE_SPEED, GROUPING
from gail_trainer.demo_returns import main as demo_returns_main
from gail_trainer.demo_returns import mission_returns
from gail_trainer.swarm_task import mission_arena
from swarm_behaviors import missions
from swarm_behaviors.missions import demo_script, script_path
from swarm_behaviors.script import load_script
from swarm_robot.missions import MISSIONS
from swarm_robot.robot_model import BLACK, WHITE

MISSION_DIR = Path(__file__).resolve().parents[2] / "ros2_ws" / "config" / "missions"
SEEDS = range(5)


@pytest.mark.parametrize("mission", MISSIONS)
def test_shipped_json_is_the_module_script(mission):
    path = script_path(MISSION_DIR, mission)
    arena = mission_arena(mission)
    assert load_script(path, n_robots=3, bounds=arena.bounds) == demo_script(mission, n_robots=3)
    assert demo_script(mission).mission == mission and demo_script(mission).duration == 51.0


def test_foraging_script_matches_the_foraging_arena():
    arena = mission_arena("foraging")
    patches = {p.color: p for p in arena.patches}
    assert patches["white"].center == missions.NEST and patches["black"].center == missions.SOURCE
    assert patches["white"].radius == patches["black"].radius == missions.PATCH_RADIUS
    for b in missions.foraging_beacons():
        if b.id.startswith("in_"):
            assert b.radius < missions.PATCH_RADIUS  # inside the patch
        else:
            assert all(abs(b.center[0] - p.center[0]) > b.radius + p.radius for p in arena.patches)  # on gray
    lo = np.array(arena.spawn_zones[0].extent())
    assert np.allclose((lo[:2] + lo[2:]) / 2, missions.CENTER)  # aggregation aims at the spawn centre


def test_scripts_scale_to_other_swarm_sizes():
    for mission in MISSIONS:
        demo_script(mission, n_robots=6).validate(n_robots=6)
    with pytest.raises(ValueError):
        demo_script("flocking")


@pytest.fixture(scope="module")
def returns():
    return {m: mission_returns(m, mission_arena(m), seeds=SEEDS) for m in MISSIONS}


def test_every_demonstration_beats_the_random_policy(returns):
    for mission, (demo, rand) in returns.items():
        assert demo.returns.mean() > rand.returns.mean(), mission


def test_demonstrations_do_their_missions(returns):
    still, _ = returns["standing_still"]
    assert (still.returns == 0).all()
    fast, _ = returns["full_speed"]
    assert fast.features[1:, :, AVERAGE_SPEED].mean() > 0.7 * 0.31  # turning in place costs some speed
    controlled, _ = returns["controlled_speed"]
    assert abs(controlled.features[1:, :, AVERAGE_SPEED].mean() - 0.1) < 0.01
    agg, _ = returns["aggregation"]
    assert (agg.features[-1, :, GROUPING] < 0.3).all()
    disp, _ = returns["dispersion"]
    assert (disp.features[-1, :, GROUPING] > 1.4).all()
    assert (disp.features[-10:, :, AVERAGE_SPEED] == 0).all()


def test_foraging_demonstration_scores_like_the_papers_manual_ones(returns):
    demo, rand = returns["foraging"]
    assert demo.returns.mean() > 150 and demo.returns.min() >= 120
    colors = demo.obs[..., 6:9].argmax(-1)
    assert ((colors == WHITE).any(axis=(0, 2)) & (colors == BLACK).any(axis=(0, 2))).all()
    assert demo.features[-1, :, 19:21].min() >= 2  # white->black and black->white trips in every rollout


def test_demo_returns_prints_the_table(capsys):
    assert demo_returns_main(["--mission", "standing_still", "--mission", "foraging", "--seeds", "0", "1"]) == 0
    out = capsys.readouterr().out
    assert "| standing_still | 0.00 +- 0.00 |" in out and "| foraging |" in out and "seeds 0, 1" in out


def test_missions_cli_writes_and_prints(tmp_path, capsys):
    assert missions.main(["--write", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{m}.demo.json" for m in MISSIONS)
    assert missions.main(["dispersion"]) == 0
    assert '"behavior": "leave"' in capsys.readouterr().out
