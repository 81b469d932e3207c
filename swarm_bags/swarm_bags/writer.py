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

Write errors (a full disk, an I/O error): the MCAP file is written unbuffered, each write
handed whole to the operating system, so the first write, flush or close that fails
(OSError) leaves the file made of whole records up to the last write that succeeded. The
writer then stops taking messages and closes what is on disk (:mod:`swarm_bags.salvage`):
the file is cut back to its last whole chunk and given a summary and footer describing
only the chunks on disk, and metadata.yaml is written with their counts. Either may not
fit: the bag then stays a readable unclosed file (or lacks metadata.yaml) and ``swarmgail
bag recover`` restores exactly the messages counted. What happened is
:attr:`BagWriter.failure` (:class:`WriteFailure`, with its one-line :meth:`~WriteFailure.line`),
raised as :class:`~swarm_bags.errors.BagWriteError`; the messages lost are those not yet
on disk (at most the last ``flush_period``).
"""
from __future__ import annotations

import errno
import functools
import os
import shlex
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TypeVar, cast

from mcap.records import Channel, Metadata, Schema
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from . import salvage
from .errors import BagError, BagWriteError
from .metadata import ROS_DISTRO, TopicRecord, build_metadata, dump_metadata, qos_profile, qos_yaml, write_metadata

_T = TypeVar("_T")

CHUNK_SIZE = 64 * 1024
"""Default MCAP chunk size (bytes, uncompressed)."""
FLUSH_PERIOD = 0.5
"""Default longest time (s, monotonic wall time) a written message stays unflushed."""
RESERVE_FILE = ".swarmgail-reserve"
"""File in the bag directory, while the bag is written, that holds back the disk space closing the bag needs
(MCAP summary, metadata record, metadata.yaml: :meth:`BagWriter.closing_bound` and half again, in steps of
:data:`RESERVE_STEP`). When it cannot grow the disk is full: the writer stops and closes the bag in its space."""
RESERVE_STEP = 64 * 1024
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


class McapFile:
    """The MCAP file as the MCAP writer's output stream, and the bag's reserve of disk space.

    Unbuffered: every write is handed whole to the OS. ``committed`` is the length of the file
    made of whole writes (the MCAP writer writes whole records), where the next write goes: a
    write that fails part way is undone by :meth:`cut`. The reserve (:data:`RESERVE_FILE` beside
    it, :meth:`reserve`) holds disk space for closing the bag, given back by :meth:`release`.
    """

    def __init__(self, path: Path, reserve_path: Path):
        self.fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        self.committed = 0
        self.writes = 0
        """Writes made (two a chunk: the chunk, its message indexes)."""
        self.closed = False
        self.reserve_path = reserve_path
        self.reserved = 0
        self._reserve_fd: int | None = None

    def write_some(self, data: memoryview, offset: int) -> int:
        """One ``os.pwrite`` (a seam where the tests fill the disk)."""
        return os.pwrite(self.fd, data, offset)

    def write(self, data: bytes) -> int:
        view, at = memoryview(data), self.committed
        if not len(view):
            return 0
        while len(view):
            n = self.write_some(view, at)
            if n <= 0:
                raise OSError(errno.EIO, "the operating system took no byte of a write")
            view, at = view[n:], at + n
        self.committed = at
        self.writes += 1
        return len(data)

    def tell(self) -> int:
        return self.committed

    def flush(self) -> None:
        """Nothing is buffered: every write is with the operating system already."""

    def cut(self, size: int) -> None:
        """Make the file ``size`` bytes long (dropping what a failed write left beyond); the next write goes there."""
        os.ftruncate(self.fd, size)
        self.committed = size

    def sync(self) -> None:
        os.fsync(self.fd)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            os.close(self.fd)

    @staticmethod
    def allocate(fd: int, start: int, end: int) -> None:
        """Make the file ``fd`` hold bytes ``start`` to ``end`` on disk (a seam where the tests fill the disk)."""
        try:
            os.posix_fallocate(fd, start, end - start)
            return
        except AttributeError:  # not on this platform
            pass
        except OSError as exc:
            if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS):
                raise
        zeros = bytes(min(end - start, 1 << 16))
        while start < end:
            start += os.pwrite(fd, zeros[:end - start], start)

    def reserve(self, size: int) -> None:
        """Hold at least ``size`` bytes of disk in the reserve file (OSError when the disk has no room for them)."""
        if self._reserve_fd is None:
            self._reserve_fd = os.open(self.reserve_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                                       | getattr(os, "O_CLOEXEC", 0), 0o600)
        if size > self.reserved:
            self.allocate(self._reserve_fd, self.reserved, size)
            self.reserved = size

    def release(self) -> None:
        """Give the reserved space back (remove the reserve file)."""
        fd, self._reserve_fd, self.reserved = self._reserve_fd, None, 0
        if fd is not None:
            for undo in (lambda: os.close(fd), self.reserve_path.unlink):
                try:
                    undo()
                except OSError:
                    pass


@dataclass(frozen=True)
class WriteFailure:
    """What a write error did to a bag: ``kept`` messages over ``seconds`` are in the bag (None: unreadable),
    ``lost`` given messages are not; ``closed``: the MCAP file has its summary and footer; ``metadata``:
    metadata.yaml was written."""

    path: Path
    error: str
    errno: int | None
    kept: int | None
    seconds: float
    lost: int
    closed: bool
    metadata: bool

    @property
    def complete(self) -> bool:
        """The bag is closed with its metadata: nothing to recover."""
        return self.closed and self.metadata

    def line(self) -> str:
        """``no space left on device writing bags/x (18.4 s recorded, 1234 messages kept; free space and run:
        swarmgail bag recover bags/x)``: the error, the bag, what it holds and what to do."""
        remedy = "free space" if self.errno in (errno.ENOSPC, errno.EDQUOT) else "check the disk"
        if self.kept is None:
            held = "what is on disk could not be read back"
        else:
            held = f"{self.seconds:.1f} s recorded, {self.kept} messages kept"
        if self.complete:
            return f"{self.error} writing {self.path} ({held}, bag closed; {remedy} before recording again)"
        return f"{self.error} writing {self.path} ({held}; {remedy} and run: swarmgail bag recover " \
               f"{shlex.quote(str(self.path))})"


def _describe(exc: OSError) -> str:
    text = os.strerror(exc.errno) if exc.errno else str(exc)
    return text[:1].lower() + text[1:]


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
        self.flush_period = float(flush_period)
        self.custom_data: dict[str, str] = {}
        self.topics: dict[str, TopicRecord] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._schema_records: list[Schema] = []
        self._channel_records: list[Channel] = []
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._given = 0
        """Messages given to :meth:`write`."""
        self._fixed_bound = 16 * 1024
        """:meth:`closing_bound` without the chunk indexes."""
        self._reserve_writes = -1
        self._unflushed = False
        self._last_flush = time.monotonic()
        self.closed = False
        self.failure: WriteFailure | None = None
        """Set by the first write error (the bag is then closed with what was on disk)."""
        try:
            self._file = McapFile(self.file_path, self.path / RESERVE_FILE)
        except OSError as exc:
            self._remove_new_bag()
            raise BagError(f"{self.path}: cannot create the bag file ({_describe(exc)})") from None
        self._mcap = McapWriter(cast(IO[bytes], self._file), chunk_size=chunk_size,
                                compression=COMPRESSIONS[compression])
        try:
            self._mcap.start(profile="ros2", library=LIBRARY)
            self._keep_reserve()
        except OSError as exc:
            self._file.close()
            self._file.release()
            self._remove_new_bag()
            raise BagError(f"{self.path}: cannot write the bag file ({_describe(exc)}); nothing was recorded") from None

    def _remove_new_bag(self) -> None:
        for remove in (self.file_path.unlink, self.path.rmdir):
            try:
                remove()
            except OSError:
                pass

    def _do(self, action: Callable[[], _T]) -> _T:
        """``action()`` (a call into the MCAP writer), then the reserve grown to what closing needs.

        A write error closes the bag with what is on disk (:meth:`_salvage`); a reserve that cannot grow
        closes it normally in the space held (:meth:`_stop_full`). Both raise :class:`BagWriteError`.
        """
        try:
            result = action()
        except OSError as exc:
            raise self._salvage(exc) from None
        if self._file.writes != self._reserve_writes:
            self._after_write()
        return result

    def _after_write(self) -> None:
        if self._file.reserved:
            try:
                self._keep_reserve()
            except OSError as exc:
                raise self._stop_full(exc) from None

    def closing_bound(self) -> int:
        """Bytes closing the bag takes at most as it stands (summary, metadata record, metadata.yaml), estimated."""
        chunks = self._file.writes // 2 + 2
        return self._fixed_bound + chunks * (96 + 12 * len(self._channels))

    def _keep_reserve(self) -> None:
        self._reserve_writes = self._file.writes
        need = self.closing_bound() * 3 // 2
        if need > self._file.reserved:
            self._file.reserve(-(-need // RESERVE_STEP) * RESERVE_STEP)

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
        if self.closed:
            raise BagError(f"{self.path}: bag is closed")
        profiles = list(qos_profiles) if qos_profiles is not None else [qos_profile()]
        metadata = {"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": type_hash}
        # the schema and channel records, and the topic twice in metadata (record and file)
        self._fixed_bound += len(msgdef) + 3 * (len(topic) + len(msgtype) + len(metadata["offered_qos_profiles"])
                                                + len(type_hash)) + 1024
        self._reserve_writes = -1
        if msgtype not in self._schemas:
            data = msgdef.encode()
            self._schemas[msgtype] = self._do(lambda: self._mcap.register_schema(name=msgtype, encoding="ros2msg",
                                                                                 data=data))
            self._schema_records.append(Schema(id=self._schemas[msgtype], name=msgtype, encoding="ros2msg", data=data))
        schema_id = self._schemas[msgtype]
        self._channels[topic] = self._do(lambda: self._mcap.register_channel(
            topic=topic, message_encoding="cdr", schema_id=schema_id, metadata=metadata))
        self._channel_records.append(Channel(id=self._channels[topic], topic=topic, message_encoding="cdr",
                                             schema_id=schema_id, metadata=metadata))
        self.topics[topic] = TopicRecord(name=topic, type=msgtype, qos_profiles=profiles, type_hash=type_hash)

    def set_custom_data(self, key: str, value: str) -> None:
        """A metadata.yaml ``custom_data`` entry (and the MCAP ``rosbag2`` metadata record's)."""
        if not isinstance(value, str):
            raise TypeError("custom_data values are strings")
        self._fixed_bound += 2 * (len(key) + len(value) + len(self.custom_data.get(key, "")) + 64)
        self._reserve_writes = -1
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
        publish = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        self.topics[topic].count += 1
        self._given += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
        self._unflushed = True
        try:  # :meth:`_do`, inline: this is the path of every message
            self._mcap.add_message(channel_id=channel, log_time=log_time_ns, data=bytes(data), publish_time=publish)
        except OSError as exc:
            raise self._salvage(exc) from None
        if self._file.writes != self._reserve_writes:
            self._after_write()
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
        if not self.closed and self._unflushed and time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        if self.closed:
            raise BagError(f"{self.path}: bag is closed")
        self._do(self._mcap.flush)
        self._unflushed = False
        self._last_flush = time.monotonic()

    # ------------------------------------------------------------------ close

    def metadata(self) -> dict[str, Any]:
        """The rosbag2 bagfile information of what has been written so far."""
        return build_metadata(file_name=self.file_path.name, topics=list(self.topics.values()),
                              start_ns=self.start_ns or 0, end_ns=self.end_ns or 0, custom_data=self.custom_data)

    def _rosbag2_record(self, info: dict[str, Any]) -> dict[str, str]:
        return {"serialized_metadata": dump_metadata(info), "ROS_DISTRO": ROS_DISTRO}

    def close(self) -> dict[str, Any]:
        """Write the MCAP summary and index, then metadata.yaml; returns the metadata. Idempotent.

        Raises :class:`BagWriteError` when a write fails (the bag is then closed with what was on disk).
        """
        if self.closed:
            return self.metadata()
        info = self.metadata()
        self._file.release()

        def finish() -> None:
            self._mcap.flush()  # the last chunk before the metadata record: a failure after it keeps the chunk
            self._mcap.add_metadata("rosbag2", self._rosbag2_record(info))
            self._mcap.finish()
            self._file.sync()

        self._do(finish)
        self.closed = True
        try:
            self._file.close()
            write_metadata(self.path, info)
        except OSError as exc:
            raise self._fail(exc, kept=self.message_count, closed=True, metadata=False) from None
        return info

    def _fail(self, exc: OSError, *, kept: int | None, closed: bool, metadata: bool) -> BagWriteError:
        self.failure = WriteFailure(path=self.path, error=_describe(exc), errno=exc.errno, kept=kept,
                                    seconds=self._seconds(), lost=self._given - (kept or 0), closed=closed,
                                    metadata=metadata)
        return BagWriteError(self.failure.line(), self.failure)

    def _stop_full(self, exc: OSError) -> BagWriteError:
        """The reserve cannot grow: the disk is (nearly) full. Close the bag normally in the space it held."""
        if self.failure is not None:
            return BagWriteError(self.failure.line(), self.failure)
        try:
            self.close()
        except BagWriteError as error:
            return error
        return self._fail(exc, kept=self.message_count, closed=True, metadata=True)

    def _seconds(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9 if self.start_ns is not None and self.end_ns is not None else 0.0

    def _salvage(self, exc: OSError) -> BagWriteError:
        """After the first write error: stop, close what is on disk as far as it fits; the error to raise."""
        if self.failure is not None:
            return BagWriteError(self.failure.line(), self.failure)
        self.closed = True
        self._file.release()
        kept: int | None = None
        closed = written = False
        try:
            self._file.cut(self._file.committed)  # frees what the failed write took
            section = salvage.walk_data(self._file.fd, self._file.committed)
            kept = section.message_count
            for topic, record in self.topics.items():
                record.count = section.counts.get(self._channels[topic], 0)
            self.start_ns, self.end_ns = section.start_ns, section.end_ns
            info = self.metadata()
            tail = salvage.tail(section, schemas=self._schema_records, channels=self._channel_records,
                                metadata=Metadata(name="rosbag2", metadata=self._rosbag2_record(info)))
            try:
                self._file.committed = section.end
                self._file.write(tail)
                self._file.cut(self._file.committed)
                self._file.sync()
                closed = True
            except OSError:
                self._file.cut(section.end)
        except OSError:
            pass
        finally:
            try:
                self._file.close()
            except OSError:
                pass
        if closed:
            try:
                write_metadata(self.path, info)
                written = True
            except OSError:
                pass
        return self._fail(exc, kept=kept, closed=closed, metadata=written)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
