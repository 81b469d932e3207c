"""Crash-safe writer of rosbag2 MCAP bags (``ros2`` profile, ``cdr`` messages, ``ros2msg`` schemas).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` and, once closed,
``metadata.yaml`` (the layout of ``ros2 bag record -s mcap``).

Crash safety: messages are grouped in small MCAP chunks. A chunk is closed, written
and flushed to the operating system as soon as it holds ``chunk_size`` bytes
(64 KiB) or ``flush_period`` seconds (0.5 s) after the previous flush, whichever
comes first; the flush-period check runs on every write and on every
:meth:`BagWriter.maybe_flush` (the recorder calls it from a timer, so an idle topic
set still gets flushed). A process killed with SIGKILL therefore loses at most the
messages of the last ``flush_period`` (plus one callback's worth), and every chunk
before that stays readable by a streaming MCAP reader; ``swarmgail bag recover``
rebuilds the index and metadata.yaml. :meth:`BagWriter.close` writes the MCAP summary
(schemas, channels, statistics, chunk and message indexes, the ``rosbag2`` metadata
record) and then metadata.yaml atomically.
"""
from __future__ import annotations

import functools
import os
import time
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .errors import BagError
from .metadata import ROS_DISTRO, TopicRecord, build_metadata, dump_metadata, qos_profile, qos_yaml, write_metadata

CHUNK_SIZE = 64 * 1024
"""Default MCAP chunk size (bytes, uncompressed)."""
FLUSH_PERIOD = 0.5
"""Default longest time (s, monotonic wall time) a written message stays unflushed."""
LIBRARY = "swarmgail-bags/1"
COMPRESSIONS = {"lz4": CompressionType.LZ4, "none": CompressionType.NONE}


@functools.lru_cache(maxsize=1)
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_KILTED)


def message_definition(msgtype: str) -> tuple[str, str]:
    """(ros2msg definition text with its dependencies, RIHS01 type hash) of a ROS 2 message type."""
    store = _typestore()
    try:
        text, _ = store.generate_msgdef(msgtype, ros_version=2)
        return text, store.hash_rihs01(msgtype)
    except Exception:  # rosbags raises several types for an unknown name
        raise BagError(f"message type {msgtype!r} is unknown (not a standard ROS 2 Kilted message)") from None


def bag_file_name(bag_dir: Path) -> str:
    """Name of the (single) MCAP file of a bag directory, as ros2 bag names it."""
    return f"{bag_dir.name}_0.mcap"


class BagWriter:
    """Writes serialized (CDR) messages into a new rosbag2 MCAP bag directory.

    Args:
        path: the bag directory to create; it must not exist (its parents are created).
        chunk_size: close a chunk when it holds this many bytes.
        flush_period: close and flush a chunk this many seconds after the previous flush.
        compression: chunk compression, "lz4" or "none".
        file_name: MCAP file name inside the directory (default ``NAME_0.mcap``).
    """

    def __init__(self, path: str | Path, *, chunk_size: int = CHUNK_SIZE, flush_period: float = FLUSH_PERIOD,
                 compression: str = "lz4", file_name: str | None = None):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; choose another name or remove it")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}")
        if chunk_size < 1 or flush_period <= 0:
            raise ValueError("chunk_size and flush_period must be positive")
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag directory ({exc.strerror or exc})") from None
        self.file_path = self.path / (file_name or bag_file_name(self.path))
        self._file = open(self.file_path, "xb")
        self._mcap = McapWriter(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._mcap.start(profile="ros2", library=LIBRARY)
        self.flush_period = float(flush_period)
        self.custom_data: dict[str, str] = {}
        self.topics: dict[str, TopicRecord] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._unflushed = False
        self._last_flush = time.monotonic()
        self.closed = False

    # ----------------------------------------------------------------- topics

    def add_topic(self, topic: str, msgtype: str, *, qos_profiles: list[dict[str, Any]] | None = None,
                  msgdef: str | None = None, type_hash: str | None = None) -> None:
        """Register a topic (idempotent for the same type). ``msgdef``/``type_hash`` default to the standard type's."""
        if topic in self.topics:
            if self.topics[topic].type != msgtype:
                raise BagError(f"topic {topic} is recorded as {self.topics[topic].type}, not {msgtype}")
            return
        if msgdef is None or not type_hash:
            std_def, std_hash = message_definition(msgtype)
            msgdef = std_def if msgdef is None else msgdef
            type_hash = type_hash or std_hash
        profiles = list(qos_profiles) if qos_profiles is not None else [qos_profile()]
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.register_schema(name=msgtype, encoding="ros2msg", data=msgdef.encode())
        self._channels[topic] = self._mcap.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": type_hash},
        )
        self.topics[topic] = TopicRecord(name=topic, type=msgtype, qos_profiles=profiles, type_hash=type_hash)

    def set_custom_data(self, key: str, value: str) -> None:
        """A metadata.yaml ``custom_data`` entry (and the MCAP ``rosbag2`` metadata record's)."""
        if not isinstance(value, str):
            raise TypeError("custom_data values are strings")
        self.custom_data[key] = value

    # --------------------------------------------------------------- messages

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized message; times are ns in the bag's time base."""
        if self.closed:
            raise BagError(f"{self.path}: bag is closed")
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(f"topic {topic} was not added to the bag")
        log_time_ns = int(log_time_ns)
        self._mcap.add_message(channel_id=channel, log_time=log_time_ns, data=bytes(data),
                               publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns))
        self.topics[topic].count += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
        self._unflushed = True
        self.maybe_flush()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def size(self) -> int:
        """Bytes handed to the file so far (the open chunk not included)."""
        return self._file.tell()

    def maybe_flush(self) -> bool:
        """Flush if messages have waited ``flush_period`` seconds; returns whether it flushed."""
        if self._unflushed and time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        self._mcap.flush()
        self._unflushed = False
        self._last_flush = time.monotonic()

    # ------------------------------------------------------------------ close

    def metadata(self) -> dict[str, Any]:
        """The rosbag2 bagfile information of what has been written so far."""
        return build_metadata(file_name=self.file_path.name, topics=list(self.topics.values()),
                              start_ns=self.start_ns or 0, end_ns=self.end_ns or 0, custom_data=self.custom_data)

    def close(self) -> dict[str, Any]:
        """Write the MCAP summary and index, then metadata.yaml; returns the metadata. Idempotent."""
        if self.closed:
            return self.metadata()
        info = self.metadata()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_metadata(info), "ROS_DISTRO": ROS_DISTRO})
        self._mcap.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        self.closed = True
        write_metadata(self.path, info)
        return info

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
