"""Read rosbag2 MCAP bags, including ones whose recorder was killed.

:func:`scan_mcap` walks an MCAP file record by record without relying on its summary
or index, so it reads a file that was never closed (no summary, no footer), stops
cleanly where a truncated file ends, and skips a chunk whose CRC or compression is
damaged (every chunk is checked against its CRC). :func:`read_bag` resolves a bag
directory (or its ``.mcap`` file), reads its metadata.yaml if present, scans the
file and returns a :class:`Bag`: the messages sorted by log time (ns in the bag's
time base), the session and every problem found. Messages decode to rclpy message
objects (``rclpy.serialization``), independently of the ``mcap_ros2`` and
``rosbags`` decoders.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema, Statistics
from mcap.stream_reader import breakup_chunk

from swarm_interface import topics as T

from .errors import BagError
from .metadata import SESSION_KEY, parse_qos_yaml, read_metadata
from .session import Session

MAGIC = b"\x89MCAP0\r\n"
DAMAGED_SUFFIX = ".damaged"
"""Suffix ``swarmgail bag recover`` gives the original of a file it rewrote."""


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, ROS type, log/publish time (ns) and its CDR bytes."""

    topic: str
    msgtype: str
    log_time: int
    publish_time: int
    data: bytes

    @property
    def time(self) -> float:
        """Log time in seconds."""
        return self.log_time * 1e-9

    def decode(self) -> Any:
        """The rclpy message object; raises :class:`BagError` if the bytes do not decode."""
        from rclpy.serialization import deserialize_message

        try:
            return deserialize_message(self.data, T.message_class(self.msgtype))
        except Exception as exc:
            raise BagError(f"message on {self.topic} at {self.time:.3f} s does not decode as {self.msgtype} "
                           f"({exc})") from None


@dataclass
class ChannelInfo:
    """An MCAP channel of the ``ros2`` profile."""

    id: int
    topic: str
    msgtype: str
    encoding: str
    schema_encoding: str
    msgdef: str
    type_hash: str
    qos_profiles: list[dict[str, Any]]


@dataclass
class McapScan:
    """What a record-by-record walk over an MCAP file found.

    ``closed``: the file ends with a footer and the magic (the writer finished);
    ``indexed``: it has a summary with chunk indexes; ``truncated_at``: byte offset of
    the record the file ends inside (None if it ends on a record boundary);
    ``damaged``: one line per unreadable chunk or record; ``chunk_offsets``: where each
    chunk record starts; ``orphans``: messages of
    channels the file never defines. ``messages`` are in file order.
    """

    path: Path
    size: int
    profile: str = ""
    library: str = ""
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    messages: list[BagMessage] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    chunk_offsets: list[int] = field(default_factory=list)
    closed: bool = False
    indexed: bool = False
    statistics_count: int | None = None
    truncated_at: int | None = None
    damaged: list[str] = field(default_factory=list)
    orphans: int = 0


_RECORDS = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.CHUNK: Chunk,
            Opcode.METADATA: Metadata, Opcode.CHUNK_INDEX: ChunkIndex, Opcode.STATISTICS: Statistics,
            Opcode.FOOTER: Footer}
"""MCAP records this reader decodes (besides messages); others are skipped."""


def _parse(opcode: int, body: bytes):
    stream = ReadDataStream(BytesIO(body))
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    record = _RECORDS.get(opcode)
    return record.read(stream) if record is not None else None


def scan_mcap(path: str | Path) -> McapScan:
    """Walk every record of an MCAP file, tolerating a missing summary, truncation and damaged chunks.

    Raises :class:`BagError` only when the file cannot be opened or is not MCAP at all.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BagError(f"{path}: cannot read ({exc.strerror or exc})") from None
    scan = McapScan(path=path, size=len(data))
    if not data:
        raise BagError(f"{path}: empty file, not an MCAP file")
    if not data.startswith(MAGIC[: min(len(data), len(MAGIC))]) or len(data) < len(MAGIC):
        raise BagError(f"{path}: not an MCAP file (bad magic bytes)")
    schemas: dict[int, Schema] = {}
    raw_channels: dict[int, Channel] = {}
    raw_messages: list[Message] = []

    def keep(record) -> bool:
        """File a schema, channel or message (in a chunk or not); False for any other record."""
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            raw_channels[record.id] = record
        elif isinstance(record, Message):
            raw_messages.append(record)
        else:
            return False
        return True

    pos = len(MAGIC)
    while pos < len(data):
        if len(data) - pos < 9:
            scan.truncated_at = pos
            break
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        start, end = pos + 9, pos + 9 + length
        if end > len(data):
            scan.truncated_at = pos
            break
        body = data[start:end]
        try:
            record = _parse(opcode, body)
        except Exception as exc:
            scan.damaged.append(f"record at byte {pos} (opcode 0x{opcode:02x}) is unreadable "
                                f"({exc or type(exc).__name__})")
            pos = end
            continue
        pos = end
        if isinstance(record, Chunk):
            scan.chunk_offsets.append(start - 9)
            try:
                inner = breakup_chunk(record, validate_crc=True)
            except Exception as exc:
                scan.damaged.append(f"chunk at byte {start - 9} is damaged ({str(exc) or type(exc).__name__})")
                continue
            for item in inner:
                keep(item)
        elif keep(record):
            continue
        elif isinstance(record, Header):
            scan.profile, scan.library = record.profile, record.library
        elif isinstance(record, Metadata):
            scan.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, ChunkIndex):
            scan.indexed = True
        elif isinstance(record, Statistics):
            scan.statistics_count = record.message_count
        elif isinstance(record, Footer):
            scan.closed = data[pos:pos + len(MAGIC)] == MAGIC
            if not scan.closed:
                scan.damaged.append(f"footer at byte {start - 9} is not followed by the MCAP magic")
            break
    for cid, ch in raw_channels.items():
        schema = schemas.get(ch.schema_id)
        scan.channels[cid] = ChannelInfo(
            id=cid, topic=ch.topic, msgtype=schema.name if schema else "", encoding=ch.message_encoding,
            schema_encoding=schema.encoding if schema else "",
            msgdef=schema.data.decode(errors="replace") if schema else "",
            type_hash=ch.metadata.get("topic_type_hash", ""),
            qos_profiles=parse_qos_yaml(ch.metadata.get("offered_qos_profiles", "")),
        )
    for m in raw_messages:
        ch = scan.channels.get(m.channel_id)
        if ch is None or not ch.msgtype:
            scan.orphans += 1
            continue
        scan.messages.append(BagMessage(topic=ch.topic, msgtype=ch.msgtype, log_time=m.log_time,
                                        publish_time=m.publish_time, data=bytes(m.data)))
    return scan


@dataclass
class Bag:
    """A bag read into memory: messages sorted by log time, session, and the problems found.

    ``problems`` lists reasons the bag is not a complete, closed recording (each a
    one-line sentence); ``session_error`` says why the session could not be read.
    ``path`` is the bag directory; ``given`` the path it was read from (the directory
    or its ``.mcap`` file), which :attr:`name` shows in messages.
    """

    path: Path
    file_path: Path
    metadata: dict[str, Any] | None
    scan: McapScan
    messages: list[BagMessage]
    session: Session | None
    session_error: str | None
    problems: list[str]
    given: Path | None = None

    @property
    def name(self) -> str:
        """The bag as the user named it (directory or ``.mcap`` file), for messages."""
        return str(self.given if self.given is not None else self.path)

    @property
    def complete(self) -> bool:
        return not self.problems

    def topics(self) -> dict[str, str]:
        """Topic -> message type of every channel in the file (and in metadata.yaml)."""
        out = {c.topic: c.msgtype for c in self.scan.channels.values() if c.msgtype}
        for t in (self.metadata or {}).get("topics_with_message_count", []):
            meta = t.get("topic_metadata", {})
            out.setdefault(meta.get("name", ""), meta.get("type", ""))
        out.pop("", None)
        return out

    def counts(self) -> dict[str, int]:
        """Messages read per topic (every topic of :meth:`topics`, 0 when none was read)."""
        out = dict.fromkeys(self.topics(), 0)
        for m in self.messages:
            out[m.topic] = out.get(m.topic, 0) + 1
        return out

    def on(self, topic: str) -> list[BagMessage]:
        """Messages of one topic in log-time order."""
        return [m for m in self.messages if m.topic == topic]

    def start_time(self) -> int | None:
        return self.messages[0].log_time if self.messages else None

    def end_time(self) -> int | None:
        return self.messages[-1].log_time if self.messages else None


def resolve_bag(path: str | Path) -> tuple[Path, Path, dict[str, Any] | None, str | None]:
    """(bag directory, MCAP file, metadata or None, why the metadata was unusable or None).

    A metadata.yaml that cannot be read (corrupt YAML, not rosbag2 metadata) does not
    hide an intact MCAP file beside it: the bag is then read as if it had none, and the
    fourth element names the problem (``bag recover`` rewrites the file).
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (the path does not exist)")
    if path.is_file():
        bag_dir = path.parent
        try:
            meta = read_metadata(bag_dir)
        except BagError:
            meta = None
        if meta is not None and path.name not in [Path(p).name for p in meta["relative_file_paths"]]:
            meta = None
        return bag_dir, path, meta, None
    try:
        meta, meta_error = read_metadata(path), None
    except BagError as exc:
        meta, meta_error = None, str(exc)
    if meta is not None:
        names = [Path(p).name for p in meta["relative_file_paths"]]
        if len(names) != 1:
            raise BagError(f"{path}: metadata.yaml lists {len(names)} files; only single-file bags are supported")
        file_path = path / names[0]
        if not file_path.exists():
            raise BagError(f"{path}: metadata.yaml lists {names[0]}, which is missing")
        return path, file_path, meta, None
    candidates = sorted(p for p in path.glob("*.mcap") if p.is_file())
    if not candidates:
        raise BagError(meta_error or f"{path}: not a bag (no metadata.yaml and no .mcap file)")
    if len(candidates) > 1:
        what = "an unusable metadata.yaml" if meta_error else "no metadata.yaml"
        raise BagError(f"{path}: {what} and several .mcap files ({', '.join(p.name for p in candidates)})")
    return path, candidates[0], None, meta_error


def _session_of(messages: list[BagMessage], meta: dict[str, Any] | None) -> tuple[Session | None, str | None]:
    error = None
    for m in messages:
        if m.topic == T.SESSION:
            try:
                return Session.from_json(m.decode().data), None
            except BagError as exc:
                error = str(exc)
                break
    custom = (meta or {}).get("custom_data") or {}
    if isinstance(custom, dict) and SESSION_KEY in custom:
        try:
            return Session.from_json(custom[SESSION_KEY]), None
        except BagError as exc:
            error = error or str(exc)
    return None, error or f"no {T.SESSION} message and no session in metadata.yaml"


def read_bag(path: str | Path) -> Bag:
    """Read a bag directory (or its ``.mcap`` file), however it ended; see :class:`Bag` for the problems."""
    bag_dir, file_path, meta, meta_error = resolve_bag(path)
    scan = scan_mcap(file_path)
    messages = sorted(scan.messages, key=lambda m: m.log_time)
    problems = []
    if meta_error is not None:
        problems.append(f"{meta_error}; run `swarmgail bag recover` to rewrite it")
    elif meta is None:
        problems.append("no metadata.yaml (the recording was not closed; run `swarmgail bag recover`)")
    if scan.profile != "ros2":
        problems.append(f"MCAP profile is {scan.profile!r}, not 'ros2'")
    if scan.truncated_at is not None:
        problems.append(f"{file_path.name} is truncated: it ends inside a record at byte {scan.truncated_at} "
                        f"of {scan.size}")
    elif not scan.closed:
        problems.append(f"{file_path.name} has no summary or footer (not closed; run `swarmgail bag recover`)")
    elif not scan.indexed and scan.chunk_offsets:
        problems.append(f"{file_path.name} has no chunk index")
    problems.extend(f"{file_path.name}: {d}" for d in scan.damaged)
    if scan.statistics_count is not None and scan.statistics_count != len(scan.messages) + scan.orphans:
        problems.append(f"{file_path.name}: its statistics count {scan.statistics_count} messages, "
                        f"{len(scan.messages) + scan.orphans} are readable")
    if scan.orphans:
        problems.append(f"{scan.orphans} messages belong to channels the file does not define")
    bad_encoding = sorted({c.topic for c in scan.channels.values() if c.encoding != "cdr"})
    if bad_encoding:
        problems.append(f"channels not CDR-encoded: {', '.join(bad_encoding)}")
    if meta is not None:
        listed = meta.get("message_count")
        if isinstance(listed, int) and listed != len(messages):
            problems.append(f"metadata.yaml lists {listed} messages but the file holds {len(messages)}")
    session, session_error = _session_of(messages, meta)
    return Bag(path=bag_dir, file_path=file_path, metadata=meta, scan=scan, messages=messages, session=session,
               session_error=session_error, problems=problems, given=Path(path))
