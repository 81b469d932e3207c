"""``python -m gail_trainer.mission_table``: one GAIL run per mission, evaluated, and the table of their returns."""
import numpy as np
import pytest

from gail_trainer.evaluation import read_csv
from gail_trainer.mission_table import demonstration_for, main
from swarm_interface.workspace import BAG_DIR


def test_the_table_is_the_mean_and_spread_of_each_stages_evaluated_returns(tmp_path, capsys):
    out = tmp_path / "table"
    # one round of the default configuration (64 envs x 3 robots x 51 steps) in a worker process
    assert main(["--missions", "standing_still", "--timesteps", "9792", "--jobs", "1", "--out", str(out)]) == 0
    text = (out / "table.md").read_text()
    header, _, row = text.splitlines()
    assert header.startswith("| mission | demonstration | first policy | final policy | demonstration source |")
    cells = [c.strip() for c in row.strip("|").split("|")]
    rows = read_csv(out / "returns.csv")
    assert [sum(r.stage == st for r in rows) for st in ("demonstration", "first", "final")] == [5, 5, 5]
    for stage, cell in zip(("demonstration", "first", "final"), cells[1:4]):
        values = [r.ret for r in rows if r.stage == stage]
        assert cell == f"{np.mean(values):.3f} ± {np.std(values):.3f}"
    assert cells[0] == "standing_still" and cells[1] == "0.000 ± 0.000" and cells[4] == "bags/standing_still/demo"
    assert (out / "standing_still" / "policy.npz").is_file()
    assert (out / "returns_standing_still.png").stat().st_size > 5000
    assert text.strip() in capsys.readouterr().out


@pytest.mark.parametrize("args, reason", [(["--missions", "nowhere"], "unknown missions ['nowhere']"),
                                          (["--jobs", "0"], "--jobs must be >= 1")])
def test_bad_options_exit_2_naming_them(args, reason, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2 and reason in capsys.readouterr().err


def test_the_demonstration_of_a_mission_is_its_first_shipped_bag():
    assert demonstration_for("foraging") == BAG_DIR / "foraging" / "demo"
    assert demonstration_for("no_such_mission") is None  # then the mission's script is rolled out instead
