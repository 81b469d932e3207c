"""The ROS 2 environment every `swarmgail` command runs in: localhost discovery and a fixed domain.

``swarmgail sim`` and the commands that talk to it (``teleop``, ``beacon``, ``record``)
must share a DDS domain; unless the user exported their own, all of them use
:data:`DEFAULT_DOMAIN_ID` with discovery limited to this machine. To reach the
simulated swarm from a full ROS install, export the same two variables (the sim prints
them at start-up).
"""
from __future__ import annotations

import os
from collections.abc import MutableMapping

DEFAULT_DOMAIN_ID = "42"
DEFAULT_DISCOVERY_RANGE = "LOCALHOST"


def apply_ros_defaults(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE in ``env`` (default ``os.environ``) unless already set."""
    env = os.environ if env is None else env
    env.setdefault("ROS_DOMAIN_ID", DEFAULT_DOMAIN_ID)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DEFAULT_DISCOVERY_RANGE)
    return env


def describe(env: MutableMapping[str, str] | None = None) -> str:
    """``ROS_DOMAIN_ID=.. ROS_AUTOMATIC_DISCOVERY_RANGE=..``, as a user would export them."""
    env = os.environ if env is None else env
    return " ".join(f"{k}={env.get(k, '')}" for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"))
