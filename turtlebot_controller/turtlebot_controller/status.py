"""The status of a swarm of controller nodes, from the JSON each publishes on ``~/status``.

A controller node (:mod:`turtlebot_controller.node`) publishes ``{"robot", "driving",
"missing", "protecting", "events", "problem", "warnings", "stamp"}`` once a second and on every
change. :class:`StatusBoard` keeps the latest of each robot and renders one line:
robots driving, inputs fresh, protection events.
"""
from __future__ import annotations

import json
from collections.abc import Sequence


def status_topic(namespace: str) -> str:
    """The status topic of the controller node in ``namespace`` (e.g. ``/robot_0``)."""
    return f"{namespace.rstrip('/')}/turtlebot_controller/status"


class StatusBoard:
    """Latest status of each of ``robots``; robots never heard from count as not started."""

    def __init__(self, robots: Sequence[int]):
        self.robots = tuple(int(r) for r in robots)
        self.latest: dict[int, dict] = {}

    def update(self, text: str) -> None:
        """Take one status message (malformed ones and unknown robots are ignored)."""
        try:
            status = json.loads(text)
            robot = int(status["robot"])
        except (ValueError, KeyError, TypeError):
            return
        if robot in self.robots:
            self.latest[robot] = status

    @property
    def driving(self) -> list[int]:
        return [r for r in self.robots if self.latest.get(r, {}).get("driving")]

    @property
    def events(self) -> int:
        return sum(int(s.get("events", 0)) for s in self.latest.values())

    def line(self) -> str:
        """``3/3 robots driving, inputs fresh 3/3, protection events 2 (1 turning)`` plus what is wrong."""
        n = len(self.robots)
        silent = [r for r in self.robots if r not in self.latest]
        stale = {r: s["missing"] for r, s in self.latest.items() if s.get("missing")}
        turning = sum(bool(s.get("protecting")) for s in self.latest.values())
        parts = [f"{len(self.driving)}/{n} robots driving", f"inputs fresh {n - len(silent) - len(stale)}/{n}",
                 f"protection events {self.events} ({turning} turning)"]
        if silent:
            parts.append(f"no status from robot {', '.join(map(str, silent))}")
        for r, missing in stale.items():
            parts.append(f"robot {r} waits for {', '.join(missing)}")
        problems = {r: s["problem"] for r, s in self.latest.items() if s.get("problem")}
        for r, problem in problems.items():
            parts.append(f"robot {r}: {problem}")
        for r, status in self.latest.items():
            parts.extend(f"robot {r}: {w}" for w in status.get("warnings") or ())
        return "; ".join(parts)


class Liveness:
    """When each robot's topics were last heard from, and which robots are silent.

    Args:
        robots: robot ids.
        kinds: topic kinds every robot must publish (e.g. ``("pose", "odom", "scan")``).
        timeout: seconds after which a topic counts as silent.
    """

    def __init__(self, robots: Sequence[int], kinds: Sequence[str], *, timeout: float):
        self.robots, self.kinds, self.timeout = tuple(robots), tuple(kinds), float(timeout)
        self.last: dict[tuple[int, str], float] = {}

    def heard(self, robot: int, kind: str, now: float) -> None:
        """A message of ``kind`` from ``robot`` at ``now`` (s, any monotonic clock)."""
        self.last[(robot, kind)] = now

    def silent(self, now: float) -> dict[int, list[str]]:
        """{robot: [kinds not heard within the timeout]} for every robot with a silent topic."""
        out: dict[int, list[str]] = {}
        for r in self.robots:
            quiet = [k for k in self.kinds if now - self.last.get((r, k), -float("inf")) > self.timeout]
            if quiet:
                out[r] = quiet
        return out

    def describe(self, now: float) -> str:
        """``every robot's pose, odom, scan alive`` or ``robot 2 silent: no odom, scan``."""
        silent = self.silent(now)
        if not silent:
            return f"every robot's {', '.join(self.kinds)} alive"
        return "; ".join(f"robot {r} silent: no {', '.join(kinds)}" for r, kinds in silent.items())
