"""Node parameters from the YAML files in ``ros2_ws/config``, merged and written as one rclpy params file.

Each node has ``config/<node>.yaml`` in the ``--params-file`` format
(``<node>: {ros__parameters: {...}}``). A mission may add ``config/missions/<mission>.yaml``
in the same format; its values override the node files, and values the orchestrator
computes (robots, arena file, seed, ...) override both.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from swarm_interface.workspace import CONFIG_DIR, MISSION_DIR


class ConfigError(ValueError):
    """A parameter file is missing or malformed; the message names the file and the problem."""


def read_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """``{node: {parameter: value}}`` of one params file (ConfigError naming the file on bad content)."""
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: must map node names to {{ros__parameters: ...}}, got {type(data).__name__}")
    out = {}
    for node, body in data.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} or not isinstance(
                body["ros__parameters"], dict):
            raise ConfigError(f"{path}: {node}: must hold exactly one mapping 'ros__parameters'")
        out[str(node).lstrip("/")] = dict(body["ros__parameters"])
    return out


def node_parameters(nodes: list[str], *, mission: str | None = None, config_dir: Path = CONFIG_DIR,
                    mission_dir: Path = MISSION_DIR,
                    overrides: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """Merged parameters of ``nodes``: ``<config_dir>/<node>.yaml``, then the mission file, then ``overrides``."""
    params: dict[str, dict[str, Any]] = {}
    for node in nodes:
        path = config_dir / f"{node}.yaml"
        params[node] = read_params_file(path).get(node, {}) if path.exists() else {}
    mission_file = mission_dir / f"{mission}.yaml" if mission else None
    if mission_file is not None and mission_file.exists():
        for node, values in read_params_file(mission_file).items():
            if node not in params:
                raise ConfigError(f"{mission_file}: unknown node {node!r} (expected one of {', '.join(nodes)})")
            params[node].update(values)
    for node, values in (overrides or {}).items():
        params.setdefault(node, {}).update(values)
    return params


def write_params_file(params: Mapping[str, Mapping[str, Any]], path: Path) -> Path:
    """Write ``{node: {parameter: value}}`` as an rclpy ``--params-file`` and return ``path``.

    Nodes without parameters are left out (rcl's parser refuses an empty ``ros__parameters``).
    """
    body = {node: {"ros__parameters": dict(values)} for node, values in params.items() if values}
    path.write_text(yaml.safe_dump(body, sort_keys=True))
    return path
