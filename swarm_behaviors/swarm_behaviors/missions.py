"""Scripted demonstrations of the six missions, following the paper's strategies (section IV-A).

Each is a fixed :class:`~swarm_behaviors.script.DemoScript` (what the human did in the
demonstration tool, written down once) for the mission arenas of
``ros2_ws/config/arenas`` (4 m x 4 m, spawn zone 1.2 m x 1.2 m at the centre; foraging
adds the white nest circle at (-1.3, 0) and the black source circle at (1.3, 0), radius
0.5 m). ``ros2_ws/config/missions/<mission>.demo.json`` holds the same scripts for 3
robots (``python -m swarm_behaviors.missions --write DIR`` regenerates them).

================= =====================================================================
mission           script
================= =====================================================================
standing_still    t=0: all Stop.
full_speed        t=0: all Random.
controlled_speed  t=0: all Random with ``max_speed`` = CONTROLLED_MAX_SPEED (0.11 m/s):
                  Random turns in place now and then, so a cap a little above the
                  0.1 m/s target gives a mean speed of about 0.1 m/s.
aggregation       t=0: all Come to the arena centre. A script cannot see the spawn, so,
                  as the human did ("approximately the centroid"), the target is the
                  centre of the spawn zone, which is where the swarm's centroid starts.
dispersion        t=0: all Leave from the centre (each robot drives straight out and
                  switches to Random at the wall); t=DISPERSION_STOP_TIME: all Stop, so
                  the robots stay spread along the walls instead of random-walking back.
foraging          Beacon control with way points on a counter-clockwise loop
                  nest -> lower way point -> source -> upper way point -> nest: beacons
                  at the two gray way points switch robots to Come into the source
                  (lower) or the nest (upper); beacons inside the nest and the source
                  switch them to Come towards the next way point. Initially all robots
                  Come to the lower way point, then robot 0 is sent to the nest and
                  robot 1 to the source, one robot per region of interest (a fixed
                  timeline cannot pick each robot's closest region; this spreads them
                  along the loop).
================= =====================================================================
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_robot.missions import MISSIONS

from .commands import Beacon, Command
from .script import DEFAULT_DURATION, DemoScript, ScriptEvent

CENTER = (0.0, 0.0)
"""Arena centre (m): aggregation's Come target and dispersion's Leave origin."""
CONTROLLED_MAX_SPEED = 0.11
"""Random's speed cap (m/s) in the controlled-speed demonstration."""
DISPERSION_STOP_TIME = 7.0
"""When (s) the dispersion demonstration stops every robot."""

NEST = (-1.3, 0.0)
"""Centre (m) of the foraging nest (white patch, radius 0.5 m)."""
SOURCE = (1.3, 0.0)
"""Centre (m) of the foraging source (black patch, radius 0.5 m)."""
PATCH_RADIUS = 0.5
LOWER_WAY_POINT = (0.0, -0.55)
"""Gray way point (m) on the way from the nest to the source."""
UPPER_WAY_POINT = (0.0, 0.55)
"""Gray way point (m) on the way from the source to the nest."""
WAY_POINT_RADIUS = 0.35
"""Radius (m) of the way-point beacons."""
PATCH_BEACON_RADIUS = 0.45
"""Radius (m) of the beacons inside nest and source (centred on them, so inside the patch)."""


def foraging_beacons() -> tuple[Beacon, ...]:
    """The four beacons of the foraging loop."""
    return (
        Beacon(id="to_source", center=LOWER_WAY_POINT, radius=WAY_POINT_RADIUS, behavior="come", target=SOURCE),
        Beacon(id="in_source", center=SOURCE, radius=PATCH_BEACON_RADIUS, behavior="come", target=UPPER_WAY_POINT),
        Beacon(id="to_nest", center=UPPER_WAY_POINT, radius=WAY_POINT_RADIUS, behavior="come", target=NEST),
        Beacon(id="in_nest", center=NEST, radius=PATCH_BEACON_RADIUS, behavior="come", target=LOWER_WAY_POINT),
    )


def _all(behavior: str, **kwargs) -> Command:
    return Command(behavior=behavior, robots=None, **kwargs)


def demo_script(mission: str, *, n_robots: int = 3) -> DemoScript:
    """The scripted demonstration of ``mission`` (one of MISSIONS) for ``n_robots`` robots.

    Only foraging addresses robots by id (0 and 1, so it needs at least 2 robots); the
    other scripts address "all" and are the same for every swarm size.
    """
    if mission not in MISSIONS:
        raise ValueError(f"unknown mission {mission!r}; expected one of {MISSIONS}")
    if mission == "standing_still":
        events = [ScriptEvent(0.0, _all("stop"))]
        text = "Select all robots and give them Stop."
    elif mission == "full_speed":
        events = [ScriptEvent(0.0, _all("random"))]
        text = "Select all robots and give them Random (ballistic motion at full speed)."
    elif mission == "controlled_speed":
        events = [ScriptEvent(0.0, _all("random", max_speed=CONTROLLED_MAX_SPEED))]
        text = (f"Select all robots and give them Random with the maximum speed reduced to "
                f"{CONTROLLED_MAX_SPEED} m/s (mean speed about 0.1 m/s, as robots sometimes turn in place).")
    elif mission == "aggregation":
        events = [ScriptEvent(0.0, _all("come", target=CENTER))]
        text = "Select all robots and give them Come to the arena centre, approximately the swarm's centroid."
    elif mission == "dispersion":
        events = [ScriptEvent(0.0, _all("leave", target=CENTER)), ScriptEvent(DISPERSION_STOP_TIME, _all("stop"))]
        text = (f"Select all robots and give them Leave from the centre; once they have reached the walls "
                f"(t = {DISPERSION_STOP_TIME:g} s) give them Stop so they stay spread out.")
    else:
        if n_robots < 2:
            raise ValueError("the foraging demonstration needs at least 2 robots")
        events = [
            ScriptEvent(0.0, beacons=foraging_beacons()),
            ScriptEvent(0.0, _all("come", target=LOWER_WAY_POINT)),
            ScriptEvent(0.0, Command(behavior="come", robots=(0,), target=NEST)),
            ScriptEvent(0.0, Command(behavior="come", robots=(1,), target=SOURCE)),
        ]
        text = ("Beacon control with way points: the loop nest -> lower way point -> source -> upper way point "
                "-> nest. Way-point beacons switch robots to Come into the source or nest; beacons inside the "
                "nest and source switch them to Come towards the next way point. Initially robot 0 comes to the "
                "nest, robot 1 to the source and the others to the lower way point.")
    return DemoScript(events=tuple(events), mission=mission, duration=DEFAULT_DURATION, description=text)


def script_path(directory: str | Path, mission: str) -> Path:
    """Where the JSON script of ``mission`` lives in ``directory``: ``<mission>.demo.json``."""
    return Path(directory) / f"{mission}.demo.json"


def write_scripts(directory: str | Path, *, n_robots: int = 3) -> list[Path]:
    """Write every mission's script as ``<directory>/<mission>.demo.json``; returns the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for mission in MISSIONS:
        path = script_path(directory, mission)
        demo_script(mission, n_robots=n_robots).save(path)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m swarm_behaviors.missions",
                                     description="Print or write the scripted demonstrations of the six missions.")
    parser.add_argument("--write", metavar="DIR", help="write <DIR>/<mission>.demo.json for every mission")
    parser.add_argument("--robots", type=int, default=3, help="swarm size (default 3)")
    parser.add_argument("mission", nargs="?", choices=MISSIONS, help="print this mission's script")
    args = parser.parse_args(argv)
    if args.write:
        for path in write_scripts(args.write, n_robots=args.robots):
            print(path)
    elif args.mission:
        sys.stdout.write(demo_script(args.mission, n_robots=args.robots).to_json())
    else:
        parser.error("give a mission to print or --write DIR")
    return 0


if __name__ == "__main__":
    sys.exit(main())
