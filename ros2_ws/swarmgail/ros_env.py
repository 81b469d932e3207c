"""The ROS 2 environment every `swarmgail` command runs in: localhost discovery, a fixed domain, private transports.

``swarmgail sim`` and the commands that talk to it (``teleop``, ``beacon``, ``record``)
must share a DDS domain; unless the user exported their own, all of them use
:data:`DEFAULT_DOMAIN_ID` with discovery limited to this machine. To reach the
simulated swarm from a full ROS install, export the same variables (the sim prints
them at start-up).

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` alone only limits *discovery*: FastDDS still
binds its UDP sockets on every interface, and a participant elsewhere that names this
host as a static peer discovers every node. So when the range is LOCALHOST (the
default) and the user has not given a FastDDS profile of their own, the orchestrator
writes :data:`LOCALHOST_PROFILE` (UDPv4 on 127.0.0.1 and shared memory only) and passes
it to every node it starts with ``FASTDDS_DEFAULT_PROFILES_FILE``. Opening it up for
real robots, and ROS 2 security, are described in ros2_ws/README.md ("Networking").
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import MutableMapping
from pathlib import Path

DEFAULT_DOMAIN_ID = "42"
DEFAULT_DISCOVERY_RANGE = "LOCALHOST"
PROFILE_VARIABLE = "FASTDDS_DEFAULT_PROFILES_FILE"
EXPORTED = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", PROFILE_VARIABLE)
"""The variables a `swarmgail` command sets for its nodes and for itself."""

LOCALHOST_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by swarmgail (ros2_ws/swarmgail/ros_env.py): DDS traffic stays on this machine. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>swarmgail_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>swarmgail_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="swarmgail_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>swarmgail_udp_loopback</transport_id>
          <transport_id>swarmgail_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="swarmgail_writer" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>500000000</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
"""
"""FastDDS profile: the default participant uses UDPv4 on the loopback interface and shared memory only;
its shared-memory segment holds 4 MiB and its port queues 4,096 messages, and reliable writers send a
heartbeat every 0.5 s.

Sized for 100 robots (about 500 messages a tick reach the recorder): FastDDS's defaults, a
512-message port and a 512 KiB segment, overflowed whenever a receiver was descheduled for a
moment; the figures are in ``benchmarks/README.md`` ("Measurements behind the interface's design")
and ros2_ws/README.md ("Networking")."""


def localhost_profile_path() -> Path:
    """Where :data:`LOCALHOST_PROFILE` is written: a per-user folder in the temporary directory."""
    return Path(tempfile.gettempdir()) / f"swarmgail-{os.getuid()}" / "fastdds_localhost.xml"


def write_localhost_profile(path: Path | None = None) -> Path:
    """Write :data:`LOCALHOST_PROFILE` to ``path`` (default :func:`localhost_profile_path`) unless it holds it."""
    path = localhost_profile_path() if path is None else path
    if not (path.exists() and path.read_text() == LOCALHOST_PROFILE):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_text(LOCALHOST_PROFILE)
        os.replace(tmp, path)
    return path


def apply_ros_defaults(env: MutableMapping[str, str] | None = None, *,
                       domain_id: str = DEFAULT_DOMAIN_ID) -> MutableMapping[str, str]:
    """Set ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE in ``env`` (default ``os.environ``) unless already set,
    and, for the LOCALHOST range without a FastDDS profile of the user's, the localhost-only profile."""
    env = os.environ if env is None else env
    env.setdefault("ROS_DOMAIN_ID", domain_id)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", DEFAULT_DISCOVERY_RANGE)
    if env["ROS_AUTOMATIC_DISCOVERY_RANGE"].upper() == "LOCALHOST" and not env.get(PROFILE_VARIABLE):
        env[PROFILE_VARIABLE] = str(write_localhost_profile())
    return env


def describe(env: MutableMapping[str, str] | None = None) -> str:
    """``ROS_DOMAIN_ID=.. ROS_AUTOMATIC_DISCOVERY_RANGE=..`` (and the profile), as a user would export them."""
    env = os.environ if env is None else env
    return " ".join(f"{k}={env.get(k, '')}" for k in EXPORTED if k in env or k != PROFILE_VARIABLE)


def lab_env(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """The environment of a session with real robots: discovery exactly as the user's environment says (ROS's
    own defaults, domain 0 and the whole subnet, when unset), plus the localhost profile only for LOCALHOST."""
    env = os.environ if env is None else env
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() == "LOCALHOST" and not env.get(PROFILE_VARIABLE):
        env[PROFILE_VARIABLE] = str(write_localhost_profile())
    return env


def describe_discovery(env: MutableMapping[str, str]) -> str:
    """Which domain and discovery range a process with ``env`` uses, naming ROS's defaults where unset."""
    domain = env.get("ROS_DOMAIN_ID") or "0 (unset: ROS's default)"
    reach = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SUBNET (unset: ROS's default)"
    peers = env.get("ROS_STATIC_PEERS")
    return (f"ROS_DOMAIN_ID={domain}, ROS_AUTOMATIC_DISCOVERY_RANGE={reach}"
            + (f", ROS_STATIC_PEERS={peers}" if peers else "")
            + (f", {PROFILE_VARIABLE}={env[PROFILE_VARIABLE]}" if env.get(PROFILE_VARIABLE) else ""))
