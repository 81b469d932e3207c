"""Atomic file writes: a reader finds a file's old content or its new content, whole, never a part of it.

Every writer of the project's results goes through this module (training runs, the
experiment grid's job records and reports, exported policies):

* :func:`atomic_write_text`, :func:`atomic_write_bytes`: a whole file from memory;
* :func:`atomic_open`: a file object to write to (``csv.writer(fh)``, ``np.savez(fh)``,
  ``torch.save(obj, fh)``);
* :func:`atomic_path`: a temporary path for tools that open the file themselves
  (``PPO.save``, ``np.savez_compressed``, ``Figure.savefig``). It has the target's name,
  in a hidden directory beside the target, so a tool that derives something from the
  name (a format from the suffix, an archive folder from the stem) writes the bytes it
  would have written to the target;
* :class:`AtomicFiles`: several files replaced together (an exported policy's ``.npz``
  and ``.json``), the one readers look for last.

The new content goes to a temporary in the target's directory (``.<name>.<hex>.tmp/``),
is flushed and fsynced, then ``os.replace`` puts it in place and the directory is
fsynced: after a crash or a power cut the target holds its old content or the new, in
full. An ``OSError`` while writing (a full disk, an I/O error, a permission) removes the
temporary, leaves the target as it was and is raised as :class:`WriteError`, which names
the target (not the temporary); :func:`describe` gives the words of the one line a
command ends with (``no space left on device writing runs/x/policy.npz``).

Standard library only: every package may import it.
"""
from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

TEMP_SUFFIX = ".tmp"
"""Suffix of the hidden temporary directories (``.<name>.<8 hex>.tmp``)."""
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS, errno.EFBIG, errno.EACCES})
"""errno values that mean the storage refused a write (see :func:`is_write_error`)."""


class WriteError(OSError):
    """Writing ``filename`` failed; the file holds what it held before (or does not exist, as before).

    ``errno`` and ``strerror`` are those of the cause (``__cause__``). Pickles, so a
    worker process can hand it to its driver.
    """

    @classmethod
    def of(cls, exc: OSError, path: str | os.PathLike[str]) -> WriteError:
        """``exc`` as the failure to write ``path`` (``exc`` itself if it is already a WriteError)."""
        if isinstance(exc, WriteError):
            return exc
        code = exc.errno if exc.errno is not None else errno.EIO
        return cls(code, exc.strerror or str(exc) or type(exc).__name__, os.fspath(path))


def is_write_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a refused write: a :class:`WriteError`, or an ``OSError`` of :data:`WRITE_ERRNOS`
    (from a writer that does not go through this module, e.g. TensorBoard's)."""
    return isinstance(exc, WriteError) or (isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS)


def describe(exc: BaseException) -> str:
    """The failure in words for a one-line message: ``no space left on device writing runs/x/policy.npz``."""
    if not isinstance(exc, OSError):
        return str(exc) or type(exc).__name__
    reason = exc.strerror or str(exc) or type(exc).__name__
    reason = reason[:1].lower() + reason[1:]
    if exc.filename is None:
        return reason
    return f"{reason} writing {exc.filename}" if isinstance(exc, WriteError) else f"{reason}: {exc.filename}"


class AtomicFiles:
    """Files written to temporaries and put in place together when the ``with`` block ends without an exception.

    They are replaced in the order they were staged: stage last the file readers look for
    (an exported policy's ``.npz``). If replacing one fails after others were replaced, the
    last one's old version is removed, so that no reader finds it beside companions of
    another version. An exception in the block discards every temporary and leaves every
    target as it was.

    Example::

        with AtomicFiles() as files:
            files.write_text(stem.with_suffix(".json"), layout)
            with files.open(stem.with_suffix(".npz"), "wb") as fh:
                np.savez(fh, **arrays)
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []
        """(temporary, target) of the files written completely, in order."""

    def __enter__(self) -> AtomicFiles:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()

    @contextlib.contextmanager
    def path(self, target: str | os.PathLike[str]) -> Iterator[Path]:
        """A temporary path for ``target``: write it completely in the block (it has ``target``'s name)."""
        target = Path(target)
        tmp: Path | None = None
        try:
            tmp = _temp_dir(target) / target.name
            yield tmp
            _sync(tmp, target)
        except BaseException as exc:
            if tmp is not None:
                _remove(tmp.parent)
            if isinstance(exc, OSError):
                raise WriteError.of(exc, target) from exc
            raise
        self._staged.append((tmp, target))

    @contextlib.contextmanager
    def open(self, target: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
        """A file object (``open(..., mode, **kwargs)``, mode ``w``/``wb``) on the temporary of ``target``."""
        if "w" not in mode:
            raise ValueError(f"mode: an atomic write replaces the whole file ('w' or 'wb'), got {mode!r}")
        with self.path(target) as tmp, open(tmp, mode, **kwargs) as fh:
            yield fh

    def write_bytes(self, target: str | os.PathLike[str], data: bytes) -> Path:
        with self.open(target, "wb") as fh:
            fh.write(data)
        return Path(target)

    def write_text(self, target: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
        with self.open(target, "w", encoding=encoding) as fh:
            fh.write(text)
        return Path(target)

    def commit(self) -> None:
        """Put the staged files in place (in order), then make the renames durable."""
        staged, self._staged = self._staged, []
        replaced = 0
        try:
            for tmp, target in staged:
                _replace(tmp, target)
                replaced += 1
            for directory in dict.fromkeys(target.parent for _, target in staged):
                _fsync_dir(directory)
        except OSError as exc:
            if 0 < replaced < len(staged):
                with contextlib.suppress(OSError):
                    os.unlink(staged[-1][1])
            raise WriteError.of(exc, staged[min(replaced, len(staged) - 1)][1]) from exc
        finally:
            for tmp, _ in staged:
                _remove(tmp.parent)

    def discard(self) -> None:
        """Remove the staged temporaries; the targets stay as they were."""
        staged, self._staged = self._staged, []
        for tmp, _ in staged:
            _remove(tmp.parent)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path with ``path``'s name for a tool that writes the file itself; in place after the block."""
    with AtomicFiles() as files, files.path(path) as tmp:
        yield tmp


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """A file object (``open(tmp, mode, **kwargs)``) whose content replaces ``path`` after the block."""
    with AtomicFiles() as files, files.open(path, mode, **kwargs) as fh:
        yield fh


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data``; the path."""
    with AtomicFiles() as files:
        return files.write_bytes(path, data)


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Replace ``path`` with ``text``; the path."""
    with AtomicFiles() as files:
        return files.write_text(path, text, encoding=encoding)


# The steps, one function each (the tests inject faults into them).

def _temp_dir(target: Path) -> Path:
    """A new hidden directory beside ``target`` for its temporary."""
    while True:
        directory = target.parent / f".{target.name}.{secrets.token_hex(4)}{TEMP_SUFFIX}"
        try:
            os.mkdir(directory)
            return directory
        except FileExistsError:
            continue


def _sync(tmp: Path, target: Path) -> None:
    """Flush ``target``'s complete temporary to the disk (where a full disk shows, at the latest)."""
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _replace(tmp: Path, target: Path) -> None:
    os.replace(tmp, target)


def _fsync_dir(directory: Path) -> None:
    """Make the renames into ``directory`` durable (where the file system can: not every one fsyncs folders)."""
    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


def _remove(directory: Path) -> None:
    shutil.rmtree(directory, ignore_errors=True)
