"""rosbag2 ``metadata.yaml`` (version 9, storage ``mcap``): build, write atomically, read.

The layout is the one ``ros2 bag record`` writes in Jazzy/Kilted, so ``ros2 bag info``
and ``ros2 bag play`` on a full ROS install, and ``rosbags``' readers, accept it.
QoS profiles are dicts with rosbag2's keys (history, depth, reliability, durability,
deadline, lifespan, liveliness, liveliness_lease_duration,
avoid_ros_namespace_conventions); in metadata.yaml they are a YAML list, in the MCAP
channel metadata the same list serialised to a YAML string. :func:`qos_to_dict` turns a
publisher's rclpy QoS profile into one (without importing rclpy: any object with the
profile's attributes will do).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import BagError

ROSBAG2_VERSION = 9
ROS_DISTRO = "kilted"
METADATA_FILE = "metadata.yaml"
SESSION_KEY = "swarmgail.session"
"""custom_data key holding the session JSON."""
INFINITE = {"sec": 9223372036, "nsec": 854775807}
"""rosbag2's spelling of an infinite QoS duration."""
POLICY_NAMES = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"},
    "liveliness": {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown", 5: "best_available"},
}
"""rosbag2's name of each value of the rmw QoS policy enums (rclpy's ``HistoryPolicy`` etc.); others are
"unknown"."""


def qos_profile(*, reliability: str = "reliable", durability: str = "volatile", history: str = "keep_last",
                depth: int = 10) -> dict[str, Any]:
    """One QoS profile in rosbag2's metadata layout (policy names in lower case)."""
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def qos_duration(nanoseconds: int) -> dict[str, int]:
    """A QoS duration (ns) in rosbag2's layout; negative or at least 2**63 - 1 ns is :data:`INFINITE`."""
    ns = int(nanoseconds)
    return dict(INFINITE) if ns >= 2**63 - 1 or ns < 0 else {"sec": ns // 10**9, "nsec": ns % 10**9}


def qos_to_dict(profile: Any) -> dict[str, Any]:
    """A QoS profile as rosbag2 stores it among a topic's ``offered_qos_profiles``.

    ``profile`` is an ``rclpy.qos.QoSProfile`` (e.g. a publisher's, from
    ``get_publishers_info_by_topic``) or any object with its attributes: the policies
    ``history``, ``reliability``, ``durability``, ``liveliness`` as ints (rmw enum values,
    named by :data:`POLICY_NAMES`), ``depth``, the durations ``deadline``, ``lifespan`` and
    ``liveliness_lease_duration`` with a ``nanoseconds`` attribute, and
    ``avoid_ros_namespace_conventions``.
    """
    return {
        "history": POLICY_NAMES["history"].get(int(profile.history), "unknown"),
        "depth": int(profile.depth),
        "reliability": POLICY_NAMES["reliability"].get(int(profile.reliability), "unknown"),
        "durability": POLICY_NAMES["durability"].get(int(profile.durability), "unknown"),
        "deadline": qos_duration(profile.deadline.nanoseconds),
        "lifespan": qos_duration(profile.lifespan.nanoseconds),
        "liveliness": POLICY_NAMES["liveliness"].get(int(profile.liveliness), "unknown"),
        "liveliness_lease_duration": qos_duration(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """QoS profiles as the YAML string of an MCAP channel's ``offered_qos_profiles``."""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip() if profiles else ""


def parse_qos_yaml(text: str) -> list[dict[str, Any]]:
    """Inverse of :func:`qos_yaml`; an unreadable string gives no profiles."""
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return [p for p in value if isinstance(p, dict)] if isinstance(value, list) else []


@dataclass
class TopicRecord:
    """One topic of a bag: name, ROS type, message count, offered QoS, RIHS01 type hash."""

    name: str
    type: str
    count: int = 0
    qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    serialization_format: str = "cdr"


def build_metadata(*, file_name: str, topics: list[TopicRecord], start_ns: int, end_ns: int,
                   custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a one-file MCAP bag; times in ns."""
    count = sum(t.count for t in topics)
    start = int(start_ns) if count else 0
    duration = max(0, int(end_ns) - int(start_ns)) if count else 0
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": t.qos_profiles,
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{
            "path": file_name,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": dict(custom_data or {}),
        "ros_distro": ROS_DISTRO,
    }
    return info


def dump_metadata(info: dict[str, Any]) -> str:
    """YAML text of the bagfile information (without the top-level key, as MCAP's ``rosbag2`` record holds it)."""
    return yaml.safe_dump(info, default_flow_style=False, sort_keys=False)


def write_synced(path: Path, data: bytes) -> None:
    """Write the file ``path`` and fsync it (the seam where the tests fill the disk)."""
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def write_metadata(bag_dir: str | Path, info: dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temporary file, fsync, rename); returns its path.

    On OSError (a full disk) the temporary file is removed and any earlier metadata.yaml left as it was.
    """
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    text = yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False, sort_keys=False)
    try:
        write_synced(tmp, text.encode())
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise
    return path


def read_metadata(bag_dir: str | Path) -> dict[str, Any] | None:
    """The bagfile information of ``bag_dir/metadata.yaml``; None when the file does not exist.

    Raises :class:`BagError` when it exists but is not rosbag2 metadata.
    """
    path = Path(bag_dir) / METADATA_FILE
    if not path.exists():
        return None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagError(f"{path}: unreadable metadata ({str(exc).splitlines()[0]})") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: not rosbag2 metadata (no rosbag2_bagfile_information)")
    for key in ("version", "storage_identifier", "relative_file_paths", "topics_with_message_count"):
        if key not in info:
            raise BagError(f"{path}: rosbag2 metadata lacks {key!r}")
    if info["storage_identifier"] != "mcap":
        raise BagError(f"{path}: storage {info['storage_identifier']!r} is not supported (only mcap)")
    return info
