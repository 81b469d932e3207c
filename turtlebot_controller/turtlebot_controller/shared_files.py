"""The configuration this package installs under ``share/turtlebot_controller``, and how the node finds it.

``colcon build`` (``setup.py`` ``data_files``) installs the shipped arenas, ``ros2_ws/config/arenas/*.json``
of the repository, as ``share/turtlebot_controller/arenas/<name>.json``: a robot's workspace has them
without its source tree. :func:`arena_path` turns the node's ``arena_file`` parameter into a file: a path
as given, or a shipped arena by name (``aggregation`` or ``aggregation.json``), looked up in the installed
share directory (the ament index of the sourced workspaces) and then in the source checkout's
``ros2_ws/config/arenas`` (:data:`swarm_interface.workspace.ARENA_DIR`: ``pip install -e``, which installs
no share directory).
"""
from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from swarm_interface.workspace import ARENA_DIR
from swarm_robot.arena import ArenaError

PACKAGE = "turtlebot_controller"
ARENAS = "arenas"
"""Folder of the shipped arenas in the package's share directory."""


def share_directory() -> Path | None:
    """``share/turtlebot_controller`` of the installed package, or None when no sourced workspace has it."""
    try:
        path = Path(get_package_share_directory(PACKAGE, print_warning=False))
    except (PackageNotFoundError, OSError):  # not in the index; OSError: AMENT_PREFIX_PATH unset
        return None
    return path if path.is_dir() else None


def arena_dirs() -> list[Path]:
    """Where shipped arenas are looked up, in order: the installed share directory, the source checkout."""
    share = share_directory()
    return [*([share / ARENAS] if share is not None else []), ARENA_DIR]


def shipped_arenas() -> list[str]:
    """Names of the shipped arenas that :func:`arena_path` finds."""
    return sorted({p.stem for d in arena_dirs() if d.is_dir() for p in d.glob("*.json")})


def arena_path(value: str | Path) -> Path:
    """The arena file the ``arena_file`` parameter ``value`` names.

    An existing file, or a value with a directory part, is a path (``~`` expanded). A bare name is a
    shipped arena (``.json`` optional) in the first of :func:`arena_dirs` that has it; ArenaError (a
    ValueError: the node is not started) when none has it, naming the shipped ones.
    """
    path = Path(value).expanduser()
    if path.is_file() or path.parent != Path(".") or not path.name:
        return path
    name = path.name if path.suffix == ".json" else f"{path.name}.json"
    folders = [d for d in arena_dirs() if d.is_dir()]
    for folder in folders:
        if (folder / name).is_file():
            return folder / name
    raise ArenaError("file", f"no arena file {str(value)!r}, nor a shipped arena {name} in "
                             f"{', '.join(map(str, folders)) or 'no arena folder'} "
                             f"(shipped: {', '.join(shipped_arenas()) or 'none'})")
