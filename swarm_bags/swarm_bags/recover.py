"""``swarmgail bag recover``: turn a bag whose recorder died into a complete, indexed bag.

Everything :func:`swarm_bags.reader.scan_mcap` can read (every intact chunk,
in any order, of a file without summary, footer or metadata.yaml, truncated or with
damaged chunks) is rewritten into a fresh MCAP file with summary and indexes, and
metadata.yaml is regenerated (session included in ``custom_data``). The original
file is never deleted: it is kept beside the new one as ``<file>.damaged``
(ignored by rosbag2 tools, which read the files metadata.yaml lists). The disk reserve a killed
recorder left (:data:`~swarm_bags.writer.RESERVE_FILE`) is removed. A recovery that does not fit
on the disk changes nothing and says so.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .errors import BagError, BagWriteError
from .metadata import METADATA_FILE, SESSION_KEY
from .reader import DAMAGED_SUFFIX, read_bag
from .writer import RESERVE_FILE, BagWriter


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover_bag` did: counts, and where the damaged original now lives."""

    path: Path
    recovered: bool
    messages: int
    topics: int
    problems_before: tuple[str, ...]
    backup: Path | None
    lost_chunks: int
    orphans: int

    def summary(self) -> str:
        if not self.recovered:
            return f"{self.path}: complete bag, nothing to recover ({self.messages} messages)"
        lost = []
        if self.lost_chunks:
            lost.append(f"{self.lost_chunks} damaged chunks skipped")
        if self.orphans:
            lost.append(f"{self.orphans} messages without a channel dropped")
        return (f"{self.path}: recovered {self.messages} messages on {self.topics} topics"
                + (f" ({'; '.join(lost)})" if lost else "") + f"; original kept as {self.backup.name}")


def _free_name(path: Path) -> Path:
    if not path.exists():
        return path
    for i in range(1, 1000):
        candidate = path.with_name(f"{path.name}.{i}")
        if not candidate.exists():
            return candidate
    raise BagError(f"{path}: too many earlier backups beside it")


def recover_bag(path: str | Path, *, force: bool = False) -> RecoveryReport:
    """Rewrite the bag at ``path`` (directory or its .mcap) with a full index and metadata.yaml.

    A bag without problems is left alone unless ``force``. Raises :class:`BagError` when
    nothing can be read from the file.
    """
    bag = read_bag(path)
    n_topics = len({c.topic for c in bag.scan.channels.values()})
    if bag.complete and not force:
        return RecoveryReport(path=bag.path, recovered=False, messages=len(bag.messages), topics=n_topics,
                              problems_before=(), backup=None, lost_chunks=0, orphans=0)
    if not bag.scan.channels:
        raise BagError(f"{bag.file_path}: nothing to recover (no readable channel or message in "
                       f"{bag.scan.size} bytes)")
    tmp_dir = bag.path.parent / f".{bag.path.name}.recovering"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    try:
        writer = BagWriter(tmp_dir, file_name=bag.file_path.name, flush_period=3600.0)
    except BagError as exc:
        why = str(exc).removesuffix("; nothing was recorded")
        raise BagError(f"{bag.name}: cannot write the recovered copy beside it ({why}); nothing was changed") from None
    try:
        for ch in sorted(bag.scan.channels.values(), key=lambda c: c.id):
            if ch.msgtype:
                writer.add_topic(ch.topic, ch.msgtype, qos_profiles=ch.qos_profiles, msgdef=ch.msgdef or None,
                                 type_hash=ch.type_hash or None)
        custom = dict((bag.metadata or {}).get("custom_data") or {})
        if bag.session is not None:
            custom[SESSION_KEY] = bag.session.to_json()
        for key, value in custom.items():
            writer.set_custom_data(str(key), str(value))
        for m in bag.messages:
            writer.write(m.topic, m.data, m.log_time, m.publish_time)
        writer.close()
    except BagWriteError as exc:
        shutil.rmtree(tmp_dir, ignore_errors=True)
        from .info import format_size

        raise BagError(f"{bag.name}: {exc.failure.error} writing the recovered copy beside it; nothing was changed "
                       f"(it needs about {format_size(bag.scan.size)} free)") from None
    except BaseException:
        shutil.rmtree(tmp_dir, ignore_errors=True)
        raise
    backup = _free_name(bag.file_path.with_name(bag.file_path.name + DAMAGED_SUFFIX))
    os.replace(bag.file_path, backup)
    os.replace(tmp_dir / bag.file_path.name, bag.file_path)
    old_meta = bag.path / METADATA_FILE
    if old_meta.exists():
        os.replace(old_meta, _free_name(old_meta.with_name(METADATA_FILE + DAMAGED_SUFFIX)))
    os.replace(tmp_dir / METADATA_FILE, old_meta)
    shutil.rmtree(tmp_dir, ignore_errors=True)
    (bag.path / RESERVE_FILE).unlink(missing_ok=True)  # left by a recorder that was killed
    return RecoveryReport(path=bag.path, recovered=True, messages=len(bag.messages), topics=n_topics,
                          problems_before=tuple(bag.problems), backup=backup,
                          lost_chunks=sum("chunk" in d for d in bag.scan.damaged), orphans=bag.scan.orphans)
