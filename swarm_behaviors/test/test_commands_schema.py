"""The JSON command and beacon schema: valid messages, and every error path naming its field."""
import json

import pytest

from swarm_behaviors.commands import (
    MAX_BEACONS,
    MAX_MESSAGE_BYTES,
    Beacon,
    Command,
    CommandError,
    beacons_to_json,
    parse_beacons,
    parse_command,
    request_id,
)

N = 3


def test_design_example_parses_verbatim():
    # the payload of the DESIGN.md `ros2 topic pub` example
    cmd = parse_command('{"behavior": "come", "robots": [0, 2], "target": [1.0, -0.5]}', n_robots=N)
    assert cmd == Command(behavior="come", robots=(0, 2), target=(1.0, -0.5))
    assert cmd.robot_mask(N).tolist() == [True, False, True]


def test_all_fields_and_round_trip():
    text = '{"behavior": "random", "robots": "all", "max_speed": 0.11, "id": "c1"}'
    cmd = parse_command(text, n_robots=N)
    assert cmd.robots is None and cmd.max_speed == 0.11 and cmd.id == "c1" and cmd.target is None
    assert cmd.robot_mask(N).all()
    assert parse_command(cmd.to_json(), n_robots=N) == cmd
    assert parse_command(json.loads(text), n_robots=N) == cmd
    assert parse_command(text.encode(), n_robots=N) == cmd


def test_null_optional_values_count_as_absent_and_target_is_optional_for_others():
    cmd = parse_command({"behavior": "deploy", "robots": [1], "max_speed": None, "id": None}, n_robots=N)
    assert cmd == Command(behavior="deploy", robots=(1,))
    assert parse_command({"behavior": "stop", "robots": "all", "target": [0, 0]}, n_robots=N).target == (0.0, 0.0)


def test_robot_ids_are_sorted_and_unbounded_without_swarm_size():
    assert parse_command({"behavior": "stop", "robots": [2, 0]}, n_robots=N).robots == (0, 2)
    assert parse_command({"behavior": "stop", "robots": [40]}, n_robots=None).robots == (40,)
    with pytest.raises(CommandError) as err:
        Command(behavior="stop", robots=(40,)).robot_mask(N)
    assert err.value.field == "robots[0]"


def test_target_on_the_arena_edge_is_inside():
    assert parse_command({"behavior": "come", "robots": "all", "target": [2, -2]}, n_robots=N).target == (2.0, -2.0)
    cmd = parse_command({"behavior": "come", "robots": "all", "target": [4.5, 0]}, n_robots=N, bounds=(-5, -1, 5, 1))
    assert cmd.target == (4.5, 0.0)


BAD_COMMANDS = [
    # (message, field, words in the problem)
    ({"behavior": "dance", "robots": "all"}, "behavior", "unknown behaviour 'dance'"),
    ({"behavior": "Stop", "robots": "all"}, "behavior", "unknown behaviour"),
    ({"behavior": 3, "robots": "all"}, "behavior", "must be a string"),
    ({"robots": "all"}, "behavior", "missing"),
    ({"behavior": "stop"}, "robots", "missing"),
    ({"behavior": "come", "robots": "all"}, "target", "missing"),
    ({"behavior": "leave", "robots": "all", "target": None}, "target", "missing"),
    ({"behavior": "come", "robots": "all", "target": [float("nan"), 0]}, "target[0]", "finite"),
    ({"behavior": "come", "robots": "all", "target": [0, float("inf")]}, "target[1]", "finite"),
    ('{"behavior": "come", "robots": "all", "target": [NaN, 0]}', "target[0]", "finite"),
    ('{"behavior": "come", "robots": "all", "target": [1e400, 0]}', "target[0]", "finite"),
    ({"behavior": "come", "robots": "all", "target": [10 ** 400, 0]}, "target[0]", "finite"),
    ({"behavior": "come", "robots": "all", "target": [3.0, 0.0]}, "target", "outside the arena"),
    ({"behavior": "come", "robots": "all", "target": [0.0, -2.01]}, "target", "outside the arena"),
    ({"behavior": "come", "robots": "all", "target": [1.0]}, "target", "pair"),
    ({"behavior": "come", "robots": "all", "target": "1, 2"}, "target", "pair"),
    ({"behavior": "come", "robots": "all", "target": ["1", 2]}, "target[0]", "must be a number"),
    ({"behavior": "come", "robots": "all", "target": [True, 2]}, "target[0]", "must be a number"),
    ({"behavior": "stop", "robots": [0, 3]}, "robots[1]", "out of range"),
    ({"behavior": "stop", "robots": [-1]}, "robots[0]", "out of range"),
    ({"behavior": "stop", "robots": [1, 1]}, "robots[1]", "twice"),
    ({"behavior": "stop", "robots": [0.0]}, "robots[0]", "integer"),
    ({"behavior": "stop", "robots": [True]}, "robots[0]", "integer"),
    ({"behavior": "stop", "robots": ["0"]}, "robots[0]", "integer"),
    ({"behavior": "stop", "robots": []}, "robots", "at least one"),
    ({"behavior": "stop", "robots": "everyone"}, "robots", '"all"'),
    ({"behavior": "stop", "robots": 0}, "robots", '"all"'),
    ({"behavior": "stop", "robots": [0, 1, 2, 0]}, "robots", "swarm has 3 robots"),
    ({"behavior": "random", "robots": "all", "max_speed": 0.5}, "max_speed", "(0, 0.31]"),
    ({"behavior": "random", "robots": "all", "max_speed": 0}, "max_speed", "(0, 0.31]"),
    ({"behavior": "random", "robots": "all", "max_speed": -0.1}, "max_speed", "(0, 0.31]"),
    ({"behavior": "random", "robots": "all", "max_speed": "fast"}, "max_speed", "must be a number"),
    ({"behavior": "random", "robots": "all", "max_speed": float("nan")}, "max_speed", "finite"),
    ({"behavior": "stop", "robots": "all", "id": 7}, "id", "must be a string"),
    ({"behavior": "stop", "robots": "all", "id": "x" * 200}, "id", "too long"),
    ({"behaviour": "stop", "robots": "all"}, "behaviour", "unknown key"),
    ({"behavior": "stop", "robots": "all", "speed": 1}, "speed", "unknown key"),
    ({"behavior": "stop", "robots": "all", 5: 1}, "5", "unknown key"),
    ("[1, 2]", "data", "JSON object"),
    ("42", "data", "JSON object"),
    ('{"behavior": "stop", ', "data", "not valid JSON"),
    ("", "data", "not valid JSON"),
    ("x" * (1 << 20), "data", "too large"),
    ('{"id": "' + "x" * (1 << 20) + '"}', "data", "too large"),
    ("[" * 50000, "data", "nested too deeply"),
    (b"\xff\xfe{}", "data", "not UTF-8"),
    (None, "data", "JSON text or an object"),
    (3.5, "data", "JSON text or an object"),
    ('{"behavior": "stop", "robots": [' + "9" * 5000 + "]}", "robots[0]", "integer of 5000 digits"),
    ('{"behavior": "stop", "robots": [-' + "9" * 5000 + "]}", "robots[0]", "integer of 5000 digits"),
    ('{"behavior": "come", "robots": "all", "target": [' + "1" * 5000 + ", 0]}", "target[0]", "5000 digits"),
    ('{"behavior": "random", "robots": "all", "max_speed": ' + "1" * 5000 + "}", "max_speed", "5000 digits"),
    ('{"behavior": "stop", "robots": "all", "id": ' + "1" * 5000 + "}", "id", "must be a string"),
]


@pytest.mark.parametrize("message, field, words", BAD_COMMANDS)
def test_invalid_command_names_its_field(message, field, words):
    with pytest.raises(CommandError) as err:
        parse_command(message, n_robots=N)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field}: ")
    assert words in err.value.problem
    assert isinstance(err.value, ValueError)


def test_oversized_dict_string_is_cut_in_the_message():
    with pytest.raises(CommandError) as err:
        parse_command({"behavior": "z" * 1_000_000, "robots": "all"}, n_robots=N)
    assert err.value.field == "behavior" and len(str(err.value)) < 200


def test_size_limit_is_in_bytes_not_characters():
    text = json.dumps({"behavior": "stop", "robots": "all", "id": "é" * 40})
    assert parse_command(text, n_robots=N).id == "é" * 40
    big = '{"behavior": "stop", "robots": "all", "id": "' + "é" * (MAX_MESSAGE_BYTES // 2) + '"}'
    assert len(big) < MAX_MESSAGE_BYTES
    with pytest.raises(CommandError, match="^data: too large"):
        parse_command(big, n_robots=N)


# ------------------------------------------------------------------ beacons

def test_beacons_parse_with_default_ids_and_round_trip():
    text = json.dumps({"beacons": [
        {"center": [0, -0.5], "radius": 0.3, "behavior": "come", "target": [1.3, 0]},
        {"id": "park", "center": [1, 1], "radius": 0.4, "behavior": "stop", "max_speed": 0.2},
    ]})
    beacons = parse_beacons(text)
    assert beacons == [Beacon(id="b0", center=(0.0, -0.5), radius=0.3, behavior="come", target=(1.3, 0.0)),
                       Beacon(id="park", center=(1.0, 1.0), radius=0.4, behavior="stop", max_speed=0.2)]
    assert parse_beacons(beacons_to_json(beacons)) == beacons
    assert parse_beacons('{"beacons": []}') == []
    tagged = beacons_to_json(beacons, set_id="set-7")
    assert json.loads(tagged)["id"] == "set-7" and parse_beacons(tagged) == beacons
    assert request_id(tagged) == "set-7" and request_id(text) is None and request_id("[oops") is None


def _beacon(**overrides):
    b = {"center": [0.0, 0.0], "radius": 0.5, "behavior": "stop"}
    b.update(overrides)
    return {key: value for key, value in b.items() if value is not ...}


BAD_BEACONS = [
    ({"beacons": [_beacon(radius=-1)]}, "beacons[0].radius", "(0, "),
    ({"beacons": [_beacon(radius=0)]}, "beacons[0].radius", "(0, "),
    ({"beacons": [_beacon(radius=100)]}, "beacons[0].radius", "(0, "),
    ({"beacons": [_beacon(radius=float("inf"))]}, "beacons[0].radius", "finite"),
    ({"beacons": [_beacon(radius=...)]}, "beacons[0].radius", "missing"),
    ({"beacons": [_beacon(center=...)]}, "beacons[0].center", "missing"),
    ({"beacons": [_beacon(behavior=...)]}, "beacons[0].behavior", "missing"),
    ({"beacons": [_beacon(center=[5, 0])]}, "beacons[0].center", "outside the arena"),
    ({"beacons": [_beacon(center=[0, float("nan")])]}, "beacons[0].center[1]", "finite"),
    ({"beacons": [_beacon(), _beacon(behavior="fly")]}, "beacons[1].behavior", "unknown behaviour"),
    ({"beacons": [_beacon(behavior="come")]}, "beacons[0].target", "missing"),
    ({"beacons": [_beacon(behavior="leave", target=[0, 9])]}, "beacons[0].target", "outside the arena"),
    ({"beacons": [_beacon(max_speed=1.0)]}, "beacons[0].max_speed", "(0, 0.31]"),
    ({"beacons": [_beacon(id=3)]}, "beacons[0].id", "must be a string"),
    ({"beacons": [_beacon(id="a"), _beacon(id="a")]}, "beacons[1].id", "duplicate"),
    ({"beacons": [_beacon(colour="red")]}, "beacons[0].colour", "unknown key"),
    ({"beacons": [5]}, "beacons[0]", "must be an object"),
    ({"beacons": {"b0": _beacon()}}, "beacons", "must be a list"),
    ({"beacons": [_beacon(id=f"b{i}") for i in range(MAX_BEACONS + 1)]}, "beacons", f"at most {MAX_BEACONS}"),
    ({}, "beacons", "missing"),
    ({"beacons": [], "clear": True}, "clear", "unknown key"),
    ({"beacons": [], "id": 5}, "id", "must be a string"),
    ({"beacons": [], "id": "x" * 200}, "id", "too long"),
    ('{"beacons": [{"center": [0, 0], "radius": ' + "1" * 5000 + ', "behavior": "stop"}]}', "beacons[0].radius",
     "5000 digits"),
    ("[]", "data", "JSON object"),
    ("x" * (1 << 20), "data", "too large"),
    ("{beacons}", "data", "not valid JSON"),
]


@pytest.mark.parametrize("message, field, words", BAD_BEACONS)
def test_invalid_beacons_name_their_field(message, field, words):
    with pytest.raises(CommandError) as err:
        parse_beacons(message)
    assert err.value.field == field
    assert str(err.value).startswith(f"{field}: ")
    assert words in err.value.problem


def test_beacon_contains_points_on_its_circle():
    b = Beacon(id="b", center=(1.0, 0.0), radius=0.5, behavior="stop")
    assert b.contains([[1.0, 0.5], [1.5, 0.0], [1.0, 0.0]]).all()
    assert not b.contains([[1.0, 0.51]]).any()
