"""Arena files: every validation error names its field; shipped arenas load, save and reload unchanged."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from swarm_robot.arena import (
    FORMAT_VERSION,
    Arena,
    ArenaError,
    arena_from_json,
    arena_to_json,
    load_arena,
    parse_arena,
    save_arena,
)
from swarm_robot.robot_model import ARENA_HALF

ARENA_DIR = Path(__file__).resolve().parents[2] / "ros2_ws" / "config" / "arenas"
MISSION_ARENAS = ("standing_still", "full_speed", "controlled_speed", "aggregation", "dispersion", "foraging")


def shipped_arena(name: str) -> Arena:
    return load_arena(ARENA_DIR / f"{name}.json")


BASE = {
    "version": 1,
    "name": "base",
    "mission": "foraging",
    "bounds": [-2.0, -2.0, 2.0, 2.0],
    "walls": [{"start": [-1.0, -1.0], "end": [-1.0, 1.0]}],
    "patches": [{"color": "white", "shape": "circle", "center": [-1.3, 0.0], "radius": 0.5},
                {"color": "black", "shape": "rectangle", "center": [1.3, 0.0], "size": [0.6, 1.0]}],
    "spawn_zones": [{"shape": "rectangle", "center": [0.0, 0.0], "size": [1.2, 1.2]}],
    "beacons": [{"id": "b0", "center": [1.0, 1.0], "radius": 0.3, "behavior": "come", "target": [0.0, 0.0],
                 "max_speed": 0.2}],
}


def edit(path: str, value=None, *, delete: bool = False) -> dict:
    """A copy of BASE with the item at a dotted ``path`` ("patches.0.radius") set to ``value`` or deleted."""
    data = copy.deepcopy(BASE)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if isinstance(node, list):
        last = int(last)
    if delete:
        del node[last]
    else:
        node[last] = value
    return data


def test_base_is_valid():
    arena = parse_arena(BASE)
    assert arena.mission == "foraging" and arena.name == "base" and len(arena.walls) == 1
    assert [p.color for p in arena.patches] == ["white", "black"]
    assert arena.beacons == tuple(BASE["beacons"])


def test_optional_beacon_keys_may_be_null():
    data = edit("beacons.0", {"id": None, "center": [0.5, 0.5], "radius": 0.2, "behavior": "stop",
                              "target": None, "max_speed": None})
    assert parse_arena(data).beacons[0]["behavior"] == "stop"


def test_minimal_arena_gets_the_defaults():
    arena = parse_arena({"version": 1, "mission": "dispersion"})
    assert arena.bounds == (-ARENA_HALF, -ARENA_HALF, ARENA_HALF, ARENA_HALF)
    assert arena.walls == () and arena.patches == () and arena.beacons == () and arena.name == ""
    (zone,) = arena.spawn_zones
    assert zone.shape == "rectangle" and zone.center == (0.0, 0.0) and zone.size == (1.2, 1.2)


BAD = [
    # top level
    ("not an object", [1, 2], "arena: must be an object"),
    ("missing version", edit("version", delete=True), "version: missing"),
    ("missing mission", edit("mission", delete=True), "mission: missing"),
    ("wrong version", edit("version", 2), "version: unsupported version 2"),
    ("version as text", edit("version", "1"), "version: unsupported version"),
    ("version as bool", edit("version", True), "version: unsupported version"),
    ("unknown top-level key", edit("colour", "red"), "colour: unknown key"),
    ("empty mission", edit("mission", ""), "mission: must be a non-empty string"),
    ("mission not text", edit("mission", 3), "mission: must be a non-empty string"),
    ("name not text", edit("name", 3), "name: must be a string"),
    # bounds
    ("bounds too short", edit("bounds", [0, 0, 1]), "bounds: must be [xmin, ymin, xmax, ymax]"),
    ("bounds not a list", edit("bounds", 5), "bounds: must be [xmin, ymin, xmax, ymax]"),
    ("bounds with text", edit("bounds", [-2, -2, "2", 2]), "bounds: must be"),
    ("bounds with bool", edit("bounds", [-2, -2, True, 2]), "bounds: must be"),
    ("bounds NaN", edit("bounds", [-2, -2, float("nan"), 2]), "bounds: must be"),
    ("bounds inverted", edit("bounds", [2, -2, -2, 2]), "bounds: must be larger than a robot"),
    ("bounds smaller than a robot", edit("bounds", [0, 0, 0.3, 2]), "bounds: must be larger than a robot"),
    # walls
    ("walls not a list", edit("walls", {"start": [0, 0]}), "walls: must be a list"),
    ("wall not an object", edit("walls.0", [0, 0, 1, 1]), "walls[0]: must be an object"),
    ("wall unknown key", edit("walls.0.thickness", 0.1), "walls[0].thickness: unknown key"),
    ("wall missing end", edit("walls.0.end", delete=True), "walls[0].end: missing"),
    ("wall point as text", edit("walls.0.start", "0,0"), "walls[0].start: must be a pair of numbers"),
    ("wall point of three", edit("walls.0.start", [0, 0, 0]), "walls[0].start: must be a pair of numbers"),
    ("wall point with bool", edit("walls.0.end", [True, 0]), "walls[0].end: must be a pair of numbers"),
    ("wall point NaN", edit("walls.0.start", [float("nan"), 0]), "walls[0].start: must be finite"),
    ("wall point inf", edit("walls.0.end", [0, float("inf")]), "walls[0].end: must be finite"),
    ("wall point huge int", edit("walls.0.end", [0, 10 ** 400]), "walls[0].end: must be finite"),
    ("wall of zero length", edit("walls.0.end", [-1.0, -1.0]), "walls[0]: has zero length"),
    ("wall outside", edit("walls.0.end", [-1.0, 2.5]), "walls[0].end: lies outside the arena bounds"),
    # patches
    ("patches not a list", edit("patches", "none"), "patches: must be a list"),
    ("patch not an object", edit("patches.0", "white"), "patches[0]: must be an object"),
    ("patch missing colour", edit("patches.0.color", delete=True), "patches[0].color: missing"),
    ("unknown colour", edit("patches.1.color", "red"), "patches[1].color: must be one of ['black', 'white']"),
    ("colour as a list", edit("patches.1.color", ["white"]), "patches[1].color: must be one of"),
    ("unknown shape", edit("patches.0.shape", "triangle"), "patches[0].shape: must be one of ('circle', 'rectangle')"),
    ("missing shape", edit("patches.0.shape", delete=True), "patches[0].shape: must be one of"),
    ("unknown nested key", edit("patches.0.size", [1, 1]), "patches[0].size: unknown key"),
    ("circle missing radius", edit("patches.0.radius", delete=True), "patches[0].radius: missing"),
    ("negative radius", edit("patches.0.radius", -0.5), "patches[0].radius: must be positive"),
    ("zero radius", edit("patches.0.radius", 0), "patches[0].radius: must be positive"),
    ("radius as text", edit("patches.0.radius", "big"), "patches[0].radius: must be a finite number"),
    ("radius inf", edit("patches.0.radius", float("inf")), "patches[0].radius: must be a finite number"),
    ("zero size", edit("patches.1.size", [0.0, 1.0]), "patches[1].size: must be positive"),
    ("negative size", edit("patches.1.size", [0.5, -1.0]), "patches[1].size: must be positive"),
    ("size not a pair", edit("patches.1.size", 1.0), "patches[1].size: must be a pair of numbers"),
    ("centre NaN", edit("patches.1.center", [float("nan"), 0.0]), "patches[1].center: must be finite"),
    ("patch outside", edit("patches.0.center", [-1.8, 0.0]), "patches[0]: lies outside the arena bounds"),
    ("rectangle outside", edit("patches.1.center", [1.3, 1.7]), "patches[1]: lies outside the arena bounds"),
    # spawn zones
    ("zones not a list", edit("spawn_zones", {}), "spawn_zones: must be a list"),
    ("no zones", edit("spawn_zones", []), "spawn_zones: must hold at least one zone"),
    ("zone unknown key", edit("spawn_zones.0.color", "white"), "spawn_zones[0].color: unknown key"),
    ("zone unknown shape", edit("spawn_zones.0.shape", "star"), "spawn_zones[0].shape: must be one of"),
    ("zone outside", edit("spawn_zones.0.center", [1.7, 0.0]), "spawn_zones[0]: lies outside the arena bounds"),
    ("zone too small", edit("spawn_zones.0.size", [0.3, 1.0]), "spawn_zones[0]: too small to hold a single robot"),
    # beacons
    ("beacons not a list", edit("beacons", {"id": "b0"}), "beacons: must be a list"),
    ("beacon not an object", edit("beacons.0", "b0"), "beacons[0]: must be an object"),
    ("beacon unknown key", edit("beacons.0.colour", "red"), "beacons[0].colour: unknown key"),
    ("beacon missing radius", edit("beacons.0.radius", delete=True), "beacons[0].radius: missing"),
    ("beacon missing behaviour", edit("beacons.0.behavior", delete=True), "beacons[0].behavior: missing"),
    ("beacon centre bad", edit("beacons.0.center", [1.0]), "beacons[0].center: must be a pair of numbers"),
    ("beacon centre outside", edit("beacons.0.center", [3.0, 0.0]), "beacons[0].center: lies outside"),
    ("beacon radius zero", edit("beacons.0.radius", 0.0), "beacons[0].radius: must be positive"),
    ("beacon behaviour number", edit("beacons.0.behavior", 2), "beacons[0].behavior: must be a non-empty string"),
    ("beacon target bad", edit("beacons.0.target", [0.0, "x"]), "beacons[0].target: must be a pair of numbers"),
    ("beacon target outside", edit("beacons.0.target", [0.0, -2.5]), "beacons[0].target: lies outside"),
    ("beacon id number", edit("beacons.0.id", 7), "beacons[0].id: must be a string"),
    ("beacon max_speed zero", edit("beacons.0.max_speed", 0.0), "beacons[0].max_speed: must be positive"),
    ("beacon max_speed too high", edit("beacons.0.max_speed", 0.5), "beacons[0].max_speed: must be at most 0.31"),
    ("beacon max_speed text", edit("beacons.0.max_speed", "fast"), "beacons[0].max_speed: must be a finite number"),
]


@pytest.mark.parametrize(("data", "message"), [case[1:] for case in BAD], ids=[case[0] for case in BAD])
def test_every_error_names_its_field(data, message):
    with pytest.raises(ArenaError) as info:
        parse_arena(data)
    assert str(info.value).startswith(message)
    assert str(info.value).startswith(info.value.field + ": ")


def test_arena_error_is_a_value_error():
    assert issubclass(ArenaError, ValueError)
    err = ArenaError("patches[2].radius", "must be positive, got -1")
    assert err.field == "patches[2].radius" and str(err) == "patches[2].radius: must be positive, got -1"


@pytest.mark.parametrize(("content", "message"), [
    (b'{"version": 1, "mission": ', r"^file: .*bad\.json is not valid JSON \(line 1, column 27: Expecting value"),
    (b"", r"^file: .*bad\.json is not valid JSON \(line 1, column 1"),
    (b"\xff\xfe\x00{", r"^file: .*bad\.json is not UTF-8 text"),
], ids=["truncated", "empty", "binary"])
def test_bad_files_are_file_errors(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(ArenaError, match=message) as info:
        load_arena(path)
    assert info.value.field == "file"


def test_missing_file_and_directory_are_file_errors(tmp_path):
    with pytest.raises(ArenaError, match=r"^file: cannot read .*nowhere\.json"):
        load_arena(tmp_path / "nowhere.json")
    with pytest.raises(ArenaError, match=r"^file: cannot read"):
        load_arena(tmp_path)


def test_errors_inside_a_file_name_the_field(tmp_path):
    path = tmp_path / "arena.json"
    path.write_text(json.dumps(edit("patches.0.radius", -1)))
    with pytest.raises(ArenaError, match=r"^patches\[0\]\.radius: must be positive"):
        load_arena(path)
    path.write_text('{"version": 1, "mission": "x", "bounds": [-2, -2, NaN, 2]}')
    with pytest.raises(ArenaError, match=r"^bounds: "):
        load_arena(path)


def test_arena_from_json():
    assert arena_from_json(json.dumps(BASE)) == parse_arena(BASE)
    with pytest.raises(ArenaError, match=r"^file: not valid JSON"):
        arena_from_json("{")
    with pytest.raises(ArenaError, match=r"^version: missing"):
        arena_from_json('{"mission": "x"}')


# ------------------------------------------------------------------ shipped files

SHIPPED = [*MISSION_ARENAS, "walls_demo"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_arena_round_trips(tmp_path, name):
    path = ARENA_DIR / f"{name}.json"
    arena = load_arena(path)
    save_arena(arena, tmp_path / "copy.json")
    again = load_arena(tmp_path / "copy.json")
    assert again == arena
    assert (tmp_path / "copy.json").read_text() == path.read_text()  # the shipped file is in canonical form
    assert arena_from_json(arena_to_json(arena)) == arena
    assert json.loads(path.read_text())["version"] == FORMAT_VERSION


def test_round_trip_keeps_every_field(tmp_path):
    arena = parse_arena(BASE)
    save_arena(arena, tmp_path / "a.json")
    assert load_arena(tmp_path / "a.json") == arena
    assert json.loads((tmp_path / "a.json").read_text()) == json.loads(json.dumps(BASE))


@pytest.mark.parametrize("mission", MISSION_ARENAS)
def test_mission_arenas(mission):
    arena = shipped_arena(mission)
    assert arena.mission == mission and arena.name == mission
    assert arena.bounds == (-2.0, -2.0, 2.0, 2.0)
    assert arena.walls == () and arena.beacons == ()
    (zone,) = arena.spawn_zones
    assert (zone.shape, zone.center, zone.size) == ("rectangle", (0.0, 0.0), (1.2, 1.2))
    if mission == "foraging":
        nest, source = arena.patches
        assert (nest.color, nest.shape, nest.center, nest.radius) == ("white", "circle", (-1.3, 0.0), 0.5)
        assert (source.color, source.shape, source.center, source.radius) == ("black", "circle", (1.3, 0.0), 0.5)
    else:
        assert arena.patches == ()


def test_readme_example_is_a_valid_arena():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    example = readme.split("```json\n", 1)[1].split("```", 1)[0]
    arena = arena_from_json(example)
    assert arena.name == "example" and len(arena.walls) == 1 and len(arena.patches) == 2 and len(arena.beacons) == 1


def test_walls_demo_is_a_richer_scene():
    arena = shipped_arena("walls_demo")
    assert arena.name == "walls_demo" and len(arena.walls) == 2
    assert sorted((p.color, p.shape) for p in arena.patches) == [("black", "circle"), ("white", "rectangle")]
    assert isinstance(arena, Arena) and arena.spawn_capacity() >= 3
