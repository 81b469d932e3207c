"""Demonstration scripts: timelines of selection commands and beacon sets.

A :class:`DemoScript` is what a human demonstrator does in the demonstration tool,
written down: at time ``t`` (s since the start of the episode) send this command, or
replace the beacons by this set. Replaying one script with different seeds (spawn
positions, random-walk draws) gives independent rollouts, as the paper makes five
rollouts from one demonstration. JSON form (``version`` 1)::

    {"version": 1, "mission": "aggregation", "duration": 51.0, "description": "...",
     "events": [{"time": 0.0, "command": {"behavior": "come", "robots": "all", "target": [0, 0]}},
                {"time": 0.0, "beacons": [{"id": "b0", "center": [1, 0], "radius": 0.3,
                                           "behavior": "stop"}]}]}

``command`` is exactly a ``/swarm/command`` message and ``beacons`` the list of a
``/swarm/beacons`` message, so :meth:`ScriptEvent.message` is what to publish.
Events at the same time apply in file order.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .commands import (
    DEFAULT_BOUNDS,
    Beacon,
    Command,
    CommandError,
    _check_keys,
    _kind,
    _number,
    beacons_to_dict,
    decode,
    parse_beacon_list,
    parse_command,
)

SCRIPT_VERSION = 1
MAX_SCRIPT_BYTES = 4 * 1024 * 1024
"""Largest accepted script text (bytes)."""
MAX_EVENTS = 10000
DEFAULT_DURATION = 51.0
"""Episode length of the paper's demonstrations (s)."""


@dataclass(frozen=True)
class ScriptEvent:
    """At ``time`` s, send ``command`` or replace the beacon set by ``beacons`` (exactly one is set)."""

    time: float
    command: Command | None = None
    beacons: tuple[Beacon, ...] | None = None

    def __post_init__(self) -> None:
        if (self.command is None) == (self.beacons is None):
            raise ValueError("a script event holds exactly one of command and beacons")
        if not (math.isfinite(self.time) and self.time >= 0):
            raise ValueError(f"event time must be finite and >= 0, got {self.time}")
        if self.beacons is not None:
            object.__setattr__(self, "beacons", tuple(self.beacons))

    @property
    def kind(self) -> str:
        """``"command"`` or ``"beacons"`` (as in ``/swarm/command_status``)."""
        return "command" if self.command is not None else "beacons"

    def message(self) -> str:
        """The JSON text to publish on ``/swarm/command`` or ``/swarm/beacons``."""
        if self.command is not None:
            return self.command.to_json()
        return json.dumps(beacons_to_dict(self.beacons or ()))

    def to_dict(self) -> dict[str, Any]:
        if self.command is not None:
            return {"time": self.time, "command": self.command.to_dict()}
        return {"time": self.time, "beacons": beacons_to_dict(self.beacons or ())["beacons"]}


@dataclass(frozen=True)
class DemoScript:
    """A demonstration: events sorted by time (stable), the mission it demonstrates and its length.

    Attributes:
        events: the timeline.
        mission: mission name (informative; rollouts take the arena separately).
        duration: intended episode length (s).
        description: what the demonstrator does, in words.
    """

    events: tuple[ScriptEvent, ...]
    mission: str | None = None
    duration: float = DEFAULT_DURATION
    description: str = ""

    def __post_init__(self) -> None:
        events = tuple(sorted(self.events, key=lambda ev: ev.time))
        object.__setattr__(self, "events", events)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"version": SCRIPT_VERSION}
        if self.mission is not None:
            out["mission"] = self.mission
        out["duration"] = self.duration
        if self.description:
            out["description"] = self.description
        out["events"] = [ev.to_dict() for ev in self.events]
        return out

    def to_json(self) -> str:
        """JSON text, newline-terminated: one line per command event and per beacon."""
        data = self.to_dict()
        events = data.pop("events")
        lines = ["{"] + [f"  {json.dumps(k)}: {json.dumps(v)}," for k, v in data.items()] + ['  "events": [']
        for i, ev in enumerate(events):
            end = "," if i + 1 < len(events) else ""
            if "command" in ev:
                lines.append(f"    {json.dumps(ev)}{end}")
                continue
            if not ev["beacons"]:
                lines.append(f'    {{"time": {json.dumps(ev["time"])}, "beacons": []}}{end}')
                continue
            lines.append(f'    {{"time": {json.dumps(ev["time"])}, "beacons": [')
            lines += [f"      {json.dumps(b)}{',' if j + 1 < len(ev['beacons']) else ''}"
                      for j, b in enumerate(ev["beacons"])]
            lines.append(f"    ]}}{end}")
        lines += ["  ]", "}"]
        return "\n".join(lines) + "\n"

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json())

    def validate(self, *, n_robots: int, bounds: Sequence[float] = DEFAULT_BOUNDS) -> None:
        """Raise :class:`CommandError` if a robot id or point does not fit this swarm and arena."""
        parse_script(self.to_dict(), n_robots=n_robots, bounds=bounds)


def parse_script(data: str | bytes | dict, *, n_robots: int | None = None,
                 bounds: Sequence[float] = DEFAULT_BOUNDS) -> DemoScript:
    """Validate a script (JSON text or dict); errors name the field (``events[2].command.target``).

    ``n_robots`` None checks robot ids only for being >= 0 (a script not tied to a swarm).
    """
    obj = decode(data, "script", max_bytes=MAX_SCRIPT_BYTES)
    _check_keys(obj, "", ("version", "mission", "duration", "description", "events"), ("version", "events"))
    if obj["version"] != SCRIPT_VERSION:
        raise CommandError("version", f"unsupported version {obj['version']!r} (this reader knows {SCRIPT_VERSION})")
    mission = obj.get("mission")
    if mission is not None and not isinstance(mission, str):
        raise CommandError("mission", f"must be a string, got {_kind(mission)}")
    duration = _number(obj.get("duration", DEFAULT_DURATION), "duration")
    if duration <= 0:
        raise CommandError("duration", f"must be > 0 s, got {duration:g}")
    description = obj.get("description", "")
    if not isinstance(description, str):
        raise CommandError("description", f"must be a string, got {_kind(description)}")
    items = obj["events"]
    if not isinstance(items, list):
        raise CommandError("events", f"must be a list, got {_kind(items)}")
    if len(items) > MAX_EVENTS:
        raise CommandError("events", f"holds {len(items)} events, at most {MAX_EVENTS}")
    events = []
    for i, item in enumerate(items):
        path = f"events[{i}]"
        if not isinstance(item, dict):
            raise CommandError(path, f"must be an object, got {_kind(item)}")
        _check_keys(item, path, ("time", "command", "beacons"), ("time",))
        t = _number(item["time"], f"{path}.time")
        if t < 0:
            raise CommandError(f"{path}.time", f"must be >= 0 s, got {t:g}")
        if ("command" in item) == ("beacons" in item):
            raise CommandError(path, "needs exactly one of \"command\" and \"beacons\"")
        if "command" in item:
            if not isinstance(item["command"], dict):
                raise CommandError(f"{path}.command", f"must be an object, got {_kind(item['command'])}")
            cmd = parse_command(item["command"], n_robots=n_robots, bounds=bounds, path=f"{path}.command")
            events.append(ScriptEvent(time=t, command=cmd))
        else:
            beacons = parse_beacon_list(item["beacons"], bounds=bounds, path=f"{path}.beacons")
            events.append(ScriptEvent(time=t, beacons=tuple(beacons)))
    return DemoScript(events=tuple(events), mission=mission, duration=duration, description=description)


def load_script(path: str | Path, *, n_robots: int | None = None,
                bounds: Sequence[float] = DEFAULT_BOUNDS) -> DemoScript:
    """Read and validate a script JSON file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CommandError("file", f"cannot read {path}: {exc.strerror or exc}") from None
    return parse_script(text, n_robots=n_robots, bounds=bounds)
