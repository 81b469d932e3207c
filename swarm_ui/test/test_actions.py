"""Checks of what a page asks for: bag names, arenas (the field at fault), rate factors, seeds."""
import json

import pytest

from swarm_robot.arena import load_arena
from swarm_ui.actions import ActionError, bag_path, check_arena, rate_factor, seed, write_arena

ARENA = {"version": 1, "mission": "foraging", "name": "t",
         "patches": [{"color": "white", "shape": "circle", "center": [0.0, 0.0], "radius": 0.5}]}


def test_bag_names_are_plain_relative_paths_that_do_not_exist(tmp_path):
    assert bag_path(tmp_path, "demo_1") == tmp_path / "demo_1"
    assert bag_path(tmp_path, "foraging/take-2") == tmp_path / "foraging" / "take-2"
    for bad in ("", "../x", "/etc", ".hidden", "a b", "a/../b", 5, None):
        with pytest.raises(ActionError, match="name: must be"):
            bag_path(tmp_path, bad)
    (tmp_path / "taken").mkdir()
    with pytest.raises(ActionError, match="exists already"):
        bag_path(tmp_path, "taken")


@pytest.mark.parametrize("change, field", [
    (lambda a: a["patches"][0].update(radius=-1), "patches[0].radius"),
    (lambda a: a.update(colour="red"), "colour"),
    (lambda a: a.pop("version"), "version"),
    (lambda a: a.update(spawn_zones=[{"shape": "rectangle", "center": [0, 0], "size": [0.5, 0.5]}]), "spawn_zones"),
])
def test_a_bad_arena_names_its_field(change, field):
    arena = json.loads(json.dumps(ARENA))
    change(arena)
    with pytest.raises(ActionError) as info:
        check_arena(arena, n_robots=3)
    assert info.value.field == field and str(info.value).startswith(f"{field}: ")


def test_an_applied_arena_is_written_canonically_once(tmp_path):
    arena = check_arena(ARENA, n_robots=3)
    path = write_arena(arena, tmp_path)
    assert load_arena(path) == arena
    assert write_arena(arena, tmp_path) == path and len(list(tmp_path.iterdir())) == 1


def test_rate_factor_and_seed():
    assert rate_factor(0) == 0.0 and rate_factor(2.5) == 2.5
    for bad in (-1, float("nan"), float("inf"), "2", True):
        with pytest.raises(ActionError, match="rate_factor"):
            rate_factor(bad)
    assert seed(None) is None and seed(7) == 7
    for bad in (-1, 2 ** 32, 1.5, "3", False):
        with pytest.raises(ActionError, match="seed"):
            seed(bad)
