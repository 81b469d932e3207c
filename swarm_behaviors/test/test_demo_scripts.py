"""Demonstration scripts: JSON form, validation with field paths, files."""
import json

import pytest

from swarm_behaviors.commands import Beacon, Command, CommandError
from swarm_behaviors.script import DemoScript, ScriptEvent, load_script, parse_script

SCRIPT = DemoScript(
    events=(
        ScriptEvent(5.0, Command(behavior="stop", robots=(1,))),
        ScriptEvent(0.0, beacons=(Beacon(id="b", center=(1.0, 0.0), radius=0.3, behavior="stop"),)),
        ScriptEvent(0.0, Command(behavior="come", target=(0.5, -0.5), max_speed=0.2, id="first")),
        ScriptEvent(9.0, beacons=()),
    ),
    mission="aggregation", duration=20.0, description="test",
)


def test_events_are_sorted_stably_and_round_trip_through_json(tmp_path):
    assert [ev.time for ev in SCRIPT.events] == [0.0, 0.0, 5.0, 9.0]
    assert SCRIPT.events[0].kind == "beacons" and SCRIPT.events[1].kind == "command"
    text = SCRIPT.to_json()
    assert json.loads(text) == SCRIPT.to_dict()
    assert parse_script(text, n_robots=3) == SCRIPT
    path = tmp_path / "s.demo.json"
    SCRIPT.save(path)
    assert load_script(path, n_robots=2) == SCRIPT


def test_event_messages_are_the_topic_payloads():
    assert json.loads(SCRIPT.events[0].message()) == {"beacons": [
        {"id": "b", "center": [1.0, 0.0], "radius": 0.3, "behavior": "stop"}]}
    assert json.loads(SCRIPT.events[1].message()) == {
        "behavior": "come", "robots": "all", "target": [0.5, -0.5], "max_speed": 0.2, "id": "first"}
    assert json.loads(SCRIPT.events[3].message()) == {"beacons": []}


def test_validate_checks_the_swarm_size_and_arena():
    SCRIPT.validate(n_robots=2)
    with pytest.raises(CommandError) as err:
        SCRIPT.validate(n_robots=1)
    assert err.value.field == "events[2].command.robots[0]"
    with pytest.raises(CommandError) as err:
        SCRIPT.validate(n_robots=3, bounds=(-0.5, -0.5, 0.5, 0.5))
    assert err.value.field == "events[0].beacons[0].center"


def _doc(**changes):
    doc = SCRIPT.to_dict()
    doc.update(changes)
    return doc


BAD_SCRIPTS = [
    (_doc(version=2), "version", "unsupported"),
    ({"events": []}, "version", "missing"),
    (_doc(events=None), "events", "must be a list"),
    (_doc(extra=1), "extra", "unknown key"),
    (_doc(duration=0), "duration", "> 0"),
    (_doc(mission=5), "mission", "string"),
    (_doc(events=[{"time": -1, "command": {"behavior": "stop", "robots": "all"}}]), "events[0].time", ">= 0"),
    (_doc(events=[{"time": "soon", "command": {"behavior": "stop", "robots": "all"}}]), "events[0].time", "number"),
    (_doc(events=[{"command": {"behavior": "stop", "robots": "all"}}]), "events[0].time", "missing"),
    (_doc(events=[{"time": 0}]), "events[0]", "exactly one"),
    (_doc(events=[{"time": 0, "command": {"behavior": "stop", "robots": "all"}, "beacons": []}]), "events[0]",
     "exactly one"),
    (_doc(events=[{"time": 0, "command": "stop"}]), "events[0].command", "object"),
    (_doc(events=[{"time": 0, "command": {"behavior": "come", "robots": "all"}}]), "events[0].command.target",
     "missing"),
    (_doc(events=[{"time": 0, "beacons": [{"center": [0, 0], "radius": 1, "behavior": "x"}]}]),
     "events[0].beacons[0].behavior", "unknown behaviour"),
    (_doc(events=[{"time": 0, "when": 1}]), "events[0].when", "unknown key"),
    (_doc(events=[3]), "events[0]", "object"),
    ("not json", "script", "not valid JSON"),
]


@pytest.mark.parametrize("doc, field, words", BAD_SCRIPTS)
def test_invalid_scripts_name_their_field(doc, field, words):
    with pytest.raises(CommandError) as err:
        parse_script(doc)
    assert err.value.field == field and words in err.value.problem


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(CommandError, match="^file: cannot read"):
        load_script(tmp_path / "nope.demo.json")
