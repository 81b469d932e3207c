"""The action table: every page action has its handler, nothing else is called, and each handler
does what the protocol says to a fake swarm (no rclpy)."""
from __future__ import annotations

import asyncio
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_ui import actions
from swarm_ui.actions import ACTIONS, HANDLERS, ActionError, perform

README = Path(__file__).resolve().parent.parent / "README.md"
ARENA = {"version": 1, "mission": "foraging", "name": "t",
         "patches": [{"color": "white", "shape": "circle", "center": [0.0, 0.0], "radius": 0.5}]}


class FakeRemote:
    """The driven nodes: records every call; ``refuse[(role, service or parameter)]`` makes one fail."""

    def __init__(self, calls: list, refuse: dict):
        self.calls, self.refuse = calls, refuse

    async def trigger(self, role: str, service: str) -> str:
        self.calls.append(("trigger", role, service))
        if (role, service) in self.refuse:
            raise ActionError(service, self.refuse[role, service])
        return f"{role} {service} done"

    async def set_parameters(self, role: str, values: dict) -> None:
        self.calls.append(("set", role, dict(values)))
        for key in values:
            if (role, key) in self.refuse:
                raise ActionError(key, self.refuse[role, key])


class FakeRecording:
    def __init__(self, calls: list):
        self.calls, self.out, self.started = calls, None, True

    def start(self, out: Path, name: str) -> None:
        self.calls.append(("record_start", out, name))
        self.out = out

    async def stop(self):
        self.calls.append(("record_stop", self.out))
        self.out = None
        return {"message_count": 42} if self.started else None


class FakeSwarm:
    """A :class:`~swarm_ui.actions.Swarm` that only records what it was asked to do."""

    def __init__(self, tmp_path: Path, refuse: dict | None = None):
        self.calls: list = []
        self.n_robots = 3
        self.arena = actions.check_arena({**ARENA, "name": "running"}, 3)
        self.arena_file = "old.json"
        self.arena_dir = tmp_path / "arenas"
        self.bag_dir = tmp_path / "bags"
        self.paused = False
        self.rate_factor = 1.0
        self.remote = FakeRemote(self.calls, refuse or {})
        self.recording = FakeRecording(self.calls)

    def publish_command(self, text: str) -> None:
        self.calls.append(("publish", "command", json.loads(text)))

    def publish_beacons(self, text: str) -> None:
        self.calls.append(("publish", "beacons", json.loads(text)))

    async def new_episode(self) -> None:
        self.calls.append(("new_episode",))


def act(swarm: FakeSwarm, message: dict) -> dict:
    return asyncio.run(perform(swarm, {"req": 7, **message}))


def test_every_action_has_a_handler_and_the_docs_list_them_all():
    assert tuple(HANDLERS) == ACTIONS and len(ACTIONS) == 10
    assert all(inspect.iscoroutinefunction(handler) for handler in HANDLERS.values())
    assert len(set(HANDLERS.values())) == len(HANDLERS)  # one handler each
    documented = set(re.findall(r"^``(\w+)``(?:, ``(\w+)``)?", actions.__doc__, flags=re.M))
    assert {name for pair in documented for name in pair if name} == set(ACTIONS)
    table = README.read_text().split("Page to server", 1)[1].split("\n## ", 1)[0]
    assert {name for row in re.findall(r"^\| (`.+?`) \|", table, flags=re.M)
            for name in re.findall(r"`(\w+)`", row)} - {"action"} == set(ACTIONS)


@pytest.mark.parametrize("kind", ["nope", "_reset", "__init__", "perform", "HANDLERS", "reply", "Pause", "",
                                  None, 5, ["pause"], {"type": "pause"}])
def test_an_unknown_or_private_name_is_refused_and_nothing_happens(tmp_path, kind):
    swarm = FakeSwarm(tmp_path)
    answer = act(swarm, {"type": kind})
    assert answer["type"] == "reply" and answer["req"] == 7 and answer["action"] == kind
    assert answer["ok"] is False and answer["field"] == "type"
    assert answer["message"].startswith(f"type: unknown action {kind!r} (one of command, beacons, ")
    assert swarm.calls == []


def arena_file(tmp_path: Path) -> str:
    return str(actions.write_arena(actions.check_arena(ARENA, 3), tmp_path / "arenas"))


CASES = {
    "command": ({"command": {"behavior": "stop", "robots": "all"}},
                lambda t: [("publish", "command", {"behavior": "stop", "robots": "all"})]),
    "beacons": ({"beacons": []}, lambda t: [("publish", "beacons", {"beacons": []})]),
    "record_start": ({"name": "demo"}, lambda t: [("record_start", t / "bags" / "demo", "demo")]),
    "record_stop": ({}, lambda t: [("record_stop", t / "bags" / "running")]),
    "pause": ({}, lambda t: [("trigger", "sim", "pause")]),
    "resume": ({}, lambda t: [("trigger", "sim", "resume")]),
    "reset": ({"seed": 11}, lambda t: [("set", "sim", {"seed": 11}), ("trigger", "sim", "reset"),
                                       ("trigger", "behaviors", "reset"), ("trigger", "aggregator", "reset"),
                                       ("new_episode",)]),
    "rate": ({"rate_factor": 2}, lambda t: [("set", "sim", {"rate_factor": 2.0})]),
    "arena_check": ({"arena": ARENA}, lambda t: []),
    "arena_apply": ({"arena": ARENA}, lambda t: [
        ("set", "sim", {"arena_file": arena_file(t)}), ("trigger", "sim", "reset"),
        ("set", "behaviors", {"arena_file": arena_file(t)}), ("trigger", "behaviors", "reset"),
        ("set", "aggregator", {"arena_file": arena_file(t)}), ("trigger", "aggregator", "reset"),
        ("new_episode",)]),
}


def test_the_cases_cover_every_action():
    assert set(CASES) == set(ACTIONS)


@pytest.mark.parametrize("kind", ACTIONS)
def test_each_action_name_runs_its_own_handler(tmp_path, kind):
    fields, expected = CASES[kind]
    swarm = FakeSwarm(tmp_path)
    if kind == "record_stop":
        swarm.recording.out = tmp_path / "bags" / "running"
    answer = act(swarm, {"type": kind, **fields})
    assert answer["ok"] is True and answer["action"] == kind and answer["req"] == 7, answer
    assert swarm.calls == expected(tmp_path)


def test_replies_carry_what_the_page_shows(tmp_path):
    swarm = FakeSwarm(tmp_path)
    assert act(swarm, {"type": "pause"})["message"] == "sim pause done" and swarm.paused
    assert act(swarm, {"type": "resume"})["message"] == "sim resume done" and not swarm.paused
    assert act(swarm, {"type": "rate", "rate_factor": 0})["message"] == "rate factor 0 (as fast as possible)"
    assert swarm.rate_factor == 0.0
    sent = act(swarm, {"type": "command", "command": {"behavior": "stop", "robots": [1]}})
    assert sent["sent"] == '{"behavior": "stop", "robots": [1]}' and sent["message"] == f"sent {sent['sent']}"
    checked = act(swarm, {"type": "arena_check", "arena": ARENA})
    assert checked["message"] == "arena t is valid" and checked["arena"]["patches"][0]["radius"] == 0.5
    applied = act(swarm, {"type": "arena_apply", "arena": ARENA})
    assert applied["message"] == "applied: sim reset done" and applied["arena_file"] == arena_file(tmp_path)
    assert swarm.arena_file == arena_file(tmp_path)
    started = act(swarm, {"type": "record_start", "name": "take_1"})
    assert started["path"] == str(tmp_path / "bags" / "take_1")
    again = act(swarm, {"type": "record_start", "name": "take_2"})
    assert again["ok"] is False and again["field"] == "name" and "already recording" in again["message"]
    stopped = act(swarm, {"type": "record_stop"})
    assert stopped == {"type": "reply", "req": 7, "action": "record_stop", "ok": True,
                       "message": f"wrote {tmp_path / 'bags' / 'take_1'}: 42 messages",
                       "path": str(tmp_path / "bags" / "take_1"), "messages": 42}
    nothing = act(swarm, {"type": "record_stop"})
    assert nothing["ok"] is False and nothing["field"] == "recording"


@pytest.mark.parametrize("message, field", [
    ({"type": "command", "command": "stop"}, "command"),
    ({"type": "beacons", "beacons": {}}, "beacons"),
    ({"type": "rate", "rate_factor": -1}, "rate_factor"),
    ({"type": "reset", "seed": "3"}, "seed"),
    ({"type": "record_start", "name": "../x"}, "name"),
    ({"type": "arena_apply", "arena": {**ARENA, "colour": "red"}}, "colour"),
])
def test_a_bad_field_is_refused_before_anything_reaches_the_swarm(tmp_path, message, field):
    swarm = FakeSwarm(tmp_path)
    answer = act(swarm, message)
    assert answer["ok"] is False and answer["field"] == field, answer
    assert swarm.calls == []


def test_a_refused_arena_restores_the_old_file_and_leaves_the_others_alone(tmp_path):
    swarm = FakeSwarm(tmp_path, refuse={("sim", "reset"): "reset refused, arena_file: too small"})
    before = swarm.arena
    answer = act(swarm, {"type": "arena_apply", "arena": ARENA})
    assert answer["ok"] is False and answer["field"] == "reset", answer
    assert swarm.calls == [("set", "sim", {"arena_file": arena_file(tmp_path)}), ("trigger", "sim", "reset"),
                           ("set", "sim", {"arena_file": "old.json"})]
    assert swarm.arena is before and swarm.arena_file == "old.json"


def test_a_refused_parameter_is_named(tmp_path):
    swarm = FakeSwarm(tmp_path, refuse={("sim", "rate_factor"): "rate_factor must be a finite number"})
    answer = act(swarm, {"type": "rate", "rate_factor": 3})
    assert answer["ok"] is False and answer["field"] == "rate_factor" and swarm.rate_factor == 1.0


def test_a_bug_in_a_handler_is_not_turned_into_a_refusal(tmp_path, monkeypatch):
    async def broken(swarm, message):
        raise KeyError("bug")
    monkeypatch.setitem(HANDLERS, "pause", broken)
    with pytest.raises(KeyError):
        act(FakeSwarm(tmp_path), {"type": "pause"})


def test_the_table_and_the_hello_need_no_ros():
    code = "import sys, swarm_ui.actions, swarm_ui.page; print(sorted(m for m in sys.modules if m.startswith('rcl')))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stdout + done.stderr
