"""Closing what a :class:`~swarm_bags.writer.BagWriter` got onto disk before a write failed (a full disk, an I/O error).

The writer hands the MCAP file whole writes of whole records, so once it has cut the file back to
the end of its last whole write, :func:`walk_data` finds what the file holds by reading record
headers only: the chunks (their headers) with their message indexes (the message counts per
channel), never the messages. A last chunk written without its message indexes (the write of
the indexes failed) gets them rebuilt from its records. :func:`tail` is what then closes the
file, describing those chunks and nothing else: the ``rosbag2`` metadata record, data end, the
summary (schemas, channels, statistics, chunk and metadata indexes, summary offsets), footer
and magic, the layout :class:`mcap.writer.Writer` finishes a file with. If the tail does not fit
either, the file stays cut at the end of its last whole chunk: every chunk before stays readable
by a streaming reader, and ``swarmgail bag recover`` restores exactly the messages
:func:`walk_data` counted.
"""
from __future__ import annotations

import errno
import os
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import get_chunk_data_stream

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")
"""Opcode and body length of every MCAP record."""
_CHUNK_HEAD = struct.Struct("<QQQII")
"""Start and end time, uncompressed size and CRC, compression name length: a chunk body's beginning."""


@dataclass
class DataSection:
    """The chunks of an MCAP file's data section up to ``end``, where its closing :func:`tail` goes.

    ``extra``: message index records to write at ``end`` for a last chunk that has none.
    """

    end: int
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    extra: bytes = b""

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def _read(fd: int, size: int, offset: int) -> bytes:
    data = os.pread(fd, size, offset)
    if len(data) != size:
        raise OSError(errno.EIO, f"the file ends before byte {offset + size}")
    return data


def _rebuilt_indexes(fd: int, pos: int, length: int) -> list[MessageIndex]:
    """Message indexes of the chunk record at ``pos`` rebuilt from its messages; none when it is damaged."""
    chunk = Chunk.read(ReadDataStream(BytesIO(_read(fd, length, pos + _RECORD.size))))
    indexes: dict[int, MessageIndex] = {}
    try:
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        while stream.count < size:
            offset = stream.count
            opcode, body_length = stream.read1(), stream.read8()
            body = stream.read(body_length)
            if opcode == Opcode.MESSAGE:
                channel_id, _sequence, log_time = struct.unpack_from("<HIQ", body)
                indexes.setdefault(channel_id, MessageIndex(channel_id=channel_id, records=[])).records.append(
                    (log_time, offset))
    except Exception:  # mcap and lz4 raise several types for a damaged chunk
        return []
    return list(indexes.values())


def walk_data(fd: int, size: int) -> DataSection:
    """The header and the whole chunks (with their message indexes) of the first ``size`` bytes of the MCAP file ``fd``.

    The walk ends at the first record that is not one of those (a ``rosbag2`` metadata record
    or data end of a close that failed: the tail rewrites them) or that the file does not hold
    whole. Raises OSError when the file cannot be read.
    """
    section = DataSection(end=len(MAGIC))
    pos = len(MAGIC)
    chunk: ChunkIndex | None = None  # the last chunk, while its message indexes are read

    def add(channel_id: int, count: int) -> None:
        section.counts[channel_id] = section.counts.get(channel_id, 0) + count

    while pos + _RECORD.size <= size:
        opcode, length = _RECORD.unpack(_read(fd, _RECORD.size, pos))
        end = pos + _RECORD.size + length
        if end > size:
            break
        if opcode == Opcode.MESSAGE_INDEX and chunk is not None:
            channel_id, records_length = struct.unpack("<HI", _read(fd, 6, pos + 9))
            chunk.message_index_offsets[channel_id] = pos
            chunk.message_index_length += end - pos
            add(channel_id, records_length // 16)
        elif chunk is not None and not chunk.message_index_offsets:
            break  # a chunk without message indexes that is not the last: the file ends before it
        elif opcode == Opcode.HEADER and pos == len(MAGIC):
            pass
        elif opcode == Opcode.CHUNK:
            start_ns, end_ns, uncompressed_size, _crc, name_length = _CHUNK_HEAD.unpack(
                _read(fd, _CHUNK_HEAD.size, pos + 9))
            head = _CHUNK_HEAD.size + name_length
            compression = _read(fd, name_length, pos + 9 + _CHUNK_HEAD.size).decode()
            (compressed_size,) = struct.unpack("<Q", _read(fd, 8, pos + 9 + head))
            chunk = ChunkIndex(message_start_time=start_ns, message_end_time=end_ns, chunk_start_offset=pos,
                               chunk_length=end - pos, message_index_offsets={}, message_index_length=0,
                               compression=compression, compressed_size=compressed_size,
                               uncompressed_size=uncompressed_size)
            section.chunk_indexes.append(chunk)
        else:
            break
        pos = section.end = end
    last = section.chunk_indexes[-1] if section.chunk_indexes else None
    if last is not None and not last.message_index_offsets:  # its message indexes were not written
        section.end = last.chunk_start_offset + last.chunk_length
        indexes = _rebuilt_indexes(fd, last.chunk_start_offset, last.chunk_length - _RECORD.size)
        if indexes:
            builder = RecordBuilder()
            for index in indexes:
                last.message_index_offsets[index.channel_id] = section.end + builder.count
                index.write(builder)
                add(index.channel_id, len(index.records))
            last.message_index_length = builder.count
            section.extra = builder.end()
        else:  # damaged: the file ends before it
            section.chunk_indexes.pop()
            section.end = last.chunk_start_offset
    if section.chunk_indexes:
        section.start_ns = min(c.message_start_time for c in section.chunk_indexes)
        section.end_ns = max(c.message_end_time for c in section.chunk_indexes)
    return section


def tail(section: DataSection, *, schemas: list[Schema], channels: list[Channel],
         metadata: Metadata | None) -> bytes:
    """The bytes that, written at ``section.end``, close the file: its metadata record, data end, summary, footer."""
    out = bytearray(section.extra)
    metadata_indexes = []
    builder = RecordBuilder()
    if metadata is not None:
        metadata.write(builder)
        record = builder.end()
        metadata_indexes.append(MetadataIndex(offset=section.end + len(out), length=len(record), name=metadata.name))
        out += record
    DataEnd(data_section_crc=0).write(builder)
    out += builder.end()
    summary_start = section.end + len(out)
    statistics = Statistics(
        message_count=section.message_count, schema_count=len(schemas), channel_count=len(channels),
        attachment_count=0, metadata_count=len(metadata_indexes), chunk_count=len(section.chunk_indexes),
        message_start_time=section.start_ns or 0, message_end_time=section.end_ns or 0,
        channel_message_counts=dict(section.counts))
    summary = RecordBuilder()
    offsets = []
    for opcode, records in ((Opcode.SCHEMA, schemas), (Opcode.CHANNEL, channels), (Opcode.STATISTICS, [statistics]),
                            (Opcode.CHUNK_INDEX, section.chunk_indexes), (Opcode.METADATA_INDEX, metadata_indexes)):
        group_start = summary.count
        for record in records:
            record.write(summary)
        if records:
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=summary.count - group_start))
    summary_offset_start = summary_start + summary.count
    for offset in offsets:
        offset.write(summary)
    data = summary.end()
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), zlib.crc32(data))
    Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(builder)
    return bytes(out + data + builder.end() + MAGIC)
