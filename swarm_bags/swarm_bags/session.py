"""What makes a bag self-describing: the session record on ``/swarm/session``.

A session is a JSON object (std_msgs/String on the latched topic ``/swarm/session``,
the first message of every bag, and ``custom_data["swarmgail.session"]`` in the
bag's metadata.yaml)::

    {"format": 1, "mission": "foraging", "arena": {...arena file...}, "n_robots": 3,
     "control_period": 1.0, "physics_dt": 0.1, "seed": 7, "clock": "sim",
     "source": "demo", "duration": 51.0, "script": {...} (optional), ...}

``arena`` is the arena file's JSON object as read (see swarm_robot.arena);
``clock`` says which time base the bag's timestamps use ("sim": ROS time from
/clock, the simulator's seconds since its start; "wall": Unix time); ``duration``
is the planned length in seconds (null when open-ended); ``episode_start`` (optional)
the clock time in seconds the episode began. Unknown keys are kept in
``extra`` so a newer orchestrator can add fields.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from swarm_robot.arena import Arena, ArenaError, parse_arena

from .errors import BagError

SESSION_FORMAT = 1
EPISODE_START_KEY = "episode_start"
"""Optional session key: the clock time (s) at which the recorded episode (and its script) started;
without it the episode starts at the bag's first message."""
CLOCKS = ("sim", "wall")
_KNOWN = ("format", "mission", "arena", "n_robots", "control_period", "physics_dt", "seed", "clock", "source",
          "duration")


@dataclass(frozen=True)
class Session:
    """The recorded run's configuration; times in seconds."""

    mission: str
    arena: dict[str, Any]
    n_robots: int
    control_period: float = 1.0
    physics_dt: float = 0.1
    seed: int | None = None
    clock: str = "sim"
    source: str = "record"
    duration: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    format: int = SESSION_FORMAT

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise :class:`BagError` naming the first invalid field."""
        def bad(name: str, problem: str):
            raise BagError(f"session {name}: {problem}")

        if self.format != SESSION_FORMAT:
            bad("format", f"unsupported version {self.format!r} (this reader knows {SESSION_FORMAT})")
        if not isinstance(self.mission, str) or not self.mission:
            bad("mission", f"must be a non-empty string, got {self.mission!r}")
        if not isinstance(self.arena, dict):
            bad("arena", f"must be the arena file's JSON object, got {type(self.arena).__name__}")
        if not isinstance(self.n_robots, int) or isinstance(self.n_robots, bool) or self.n_robots < 1:
            bad("n_robots", f"must be an integer >= 1, got {self.n_robots!r}")
        for name in ("control_period", "physics_dt"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
                bad(name, f"must be a positive number of seconds, got {value!r}")
        if self.seed is not None and (not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0):
            bad("seed", f"must be a non-negative integer or null, got {self.seed!r}")
        if self.clock not in CLOCKS:
            bad("clock", f"must be one of {CLOCKS}, got {self.clock!r}")
        if self.duration is not None and (not isinstance(self.duration, (int, float)) or not self.duration > 0):
            bad("duration", f"must be a positive number of seconds or null, got {self.duration!r}")

    def arena_object(self) -> Arena:
        """The validated :class:`Arena` of the session."""
        try:
            return parse_arena(self.arena)
        except ArenaError as exc:
            raise BagError(f"session arena: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k != "extra"}
        return {**self.extra, **out}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data: Any) -> Session:
        if not isinstance(data, dict):
            raise BagError(f"session: must be a JSON object, got {type(data).__name__}")
        for key in ("mission", "arena", "n_robots"):
            if key not in data:
                raise BagError(f"session {key}: missing")
        known = {k: data[k] for k in _KNOWN if k in data}
        return cls(**known, extra={k: v for k, v in data.items() if k not in _KNOWN})

    @classmethod
    def from_json(cls, text: str | bytes) -> Session:
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise BagError(f"session: not valid JSON ({exc})") from None
        return cls.from_dict(data)

    def merged(self, **changes: Any) -> Session:
        """A copy with the given fields replaced (None values are ignored)."""
        fields = {**asdict(self), **{k: v for k, v in changes.items() if v is not None}}
        return Session(**fields)


def read_arena_file(path: str | Path) -> dict[str, Any]:
    """The JSON object of an arena file, validated (raises :class:`BagError` naming the problem)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        parse_arena(data)
    except OSError as exc:
        raise BagError(f"arena {path}: cannot read ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise BagError(f"arena {path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except ArenaError as exc:
        raise BagError(f"arena {path}: {exc}") from None
    return data
