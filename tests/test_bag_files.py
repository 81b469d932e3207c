"""The command line's bag verbs: ``swarmgail bag info|recover``, and ``record|demo`` refusing bad arguments.

The bag library's behaviour is tested in ``swarm_bags/test``; here only what the
verbs add: the report on stdout, exit status 0, or 2 with a one-line ``error: ...``
on stderr naming the problem, never a traceback, and nothing started or written for
bad arguments. The bags are the shipped foraging demonstration and damaged copies of it.
"""
from __future__ import annotations

import shutil

from swarm_bags.reader import read_bag
from swarm_interface.workspace import BAG_DIR
from swarmgail.cli import main as cli

SHIPPED = BAG_DIR / "foraging" / "demo"


def run_cli(capsys, *args) -> tuple[int, str, str]:
    code = cli([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def test_bag_info_prints_the_report_and_exits_0(capsys):
    code, out, err = run_cli(capsys, "bag", "info", SHIPPED)
    assert code == 0 and err == ""
    assert "mission:   foraging" in out and "problems: none" in out and "/robot_1/ground_color" in out


def test_bag_info_of_a_bag_with_problems_exits_2_and_recover_repairs_it(tmp_path, capsys):
    shutil.copytree(SHIPPED, tmp_path / "t")
    mcap = next((tmp_path / "t").glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    code, out, err = run_cli(capsys, "bag", "info", tmp_path / "t")
    assert code == 2 and "mission:   foraging" in out
    assert_one_line_error(err, str(tmp_path / "t"), "truncated", "more problems")
    kept = len(read_bag(tmp_path / "t").messages)
    assert f"recover:   `swarmgail bag recover {tmp_path / 't'}` restores {kept} messages" in out  # what it does
    code, out, err = run_cli(capsys, "bag", "recover", tmp_path / "t")
    assert code == 0 and err == "" and f"recovered {kept} messages" in out
    code, _, err = run_cli(capsys, "bag", "info", tmp_path / "t")
    assert code == 0, err


def test_bag_info_with_another_mission_exits_2(capsys):
    code, _, err = run_cli(capsys, "bag", "info", SHIPPED, "--mission", "aggregation")
    assert code == 2
    assert_one_line_error(err, "recorded mission is 'foraging', not 'aggregation'")
    code, _, _ = run_cli(capsys, "bag", "info", SHIPPED, "--mission", "foraging")
    assert code == 0


def test_paths_that_are_not_bags_give_one_line_errors(tmp_path, capsys):
    (tmp_path / "empty_dir").mkdir()
    (tmp_path / "text.mcap").write_text("hello, not a bag\n")
    cases = {
        tmp_path / "missing": "no such bag",
        tmp_path / "empty_dir": "not a bag",
        tmp_path / "text.mcap": "not an MCAP file",
    }
    for path, words in cases.items():
        for action in ("info", "recover"):
            code, out, err = run_cli(capsys, "bag", action, path)
            assert code == 2, (path, action, out, err)
            assert_one_line_error(err, words)
            assert "Traceback" not in err


def test_record_and_demo_refuse_bad_arguments_before_starting_anything(tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    cases = [
        (("record", "--out", tmp_path / "taken"), "exists already"),
        (("record", "--out", tmp_path / "new", "--duration", "0"), "--duration must be positive"),
        (("record", "--out", tmp_path / "new", "--mission", "foraging", "--arena", tmp_path / "none.json"),
         "cannot read"),
        (("demo", "--mission", "foraging", "--out", tmp_path / "taken"), "exists already"),
        (("demo", "--mission", "foraging", "--out", tmp_path / "new", "--duration", "10.5"),
         "multiple of the control period"),
        (("demo", "--mission", "foraging", "--out", tmp_path / "new", "--robots", "1"), "at least 2 robots"),
    ]
    for args, words in cases:
        code, _, err = run_cli(capsys, *args)
        assert code == 2, (args, err)
        assert_one_line_error(err, words)
        assert not (tmp_path / "new").exists()
