"""Atomic file writes: a crash (``kill -9``, power cut) leaves the old file or the new one, never half.

The new content goes to a temporary file created exclusively (``tempfile.mkstemp``, mode 0600
then 0644) in the target's own folder, so no fixed ``<name>.tmp`` can be raced, pre-created as a
symlink, or left behind by one writer for another to trip on; it is flushed, fsynced and renamed
over the target, and the folder is fsynced so the rename survives a power cut.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> atomic_write(d / "a.json", '{"x": 1}')
>>> (d / "a.json").read_text(), sorted(p.name for p in d.iterdir())
('{"x": 1}', ['a.json'])
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["AtomicFile", "atomic_write", "fsync_dir"]


def fsync_dir(folder: str | Path) -> None:
    """fsync a folder so a rename or a new file in it is durable (a no-op where unsupported)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the rename is still atomic
    finally:
        os.close(fd)


class AtomicFile:
    """A file that appears at ``path`` whole or not at all: written to an exclusive temporary file
    beside it (``tempfile.mkstemp``), then :meth:`commit` flushes, fsyncs, sets ``mode`` and
    renames it over ``path``; :meth:`discard` removes it.  ``file`` is the binary file object to
    write.  A context manager: commits on success, discards on an error.  Both are idempotent.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with AtomicFile(d / "b.bin") as f:
    ...     _ = f.write(b"xy")
    >>> (d / "b.bin").read_bytes(), sorted(p.name for p in d.iterdir())
    (b'xy', ['b.bin'])
    """

    def __init__(self, path: str | Path, *, mode: int = 0o644) -> None:
        self.path, self.mode = Path(path), mode
        self.path.parent.mkdir(parents=True, exist_ok=True)  # a new folder on the way is made, as --record's is
        fd, self._tmp = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        self.file = os.fdopen(fd, "wb")
        self._done = False

    @property
    def temp_path(self) -> Path:
        """The temporary file being written (flush :attr:`file` before reading it)."""
        return Path(self._tmp)

    def write(self, data: bytes) -> int:
        return self.file.write(data)

    def commit(self) -> None:
        """Make the written bytes the file at ``path`` (durably: the folder is fsynced too)."""
        if self._done:
            return
        self._done = True
        try:
            self.file.flush()
            os.fchmod(self.file.fileno(), self.mode)
            os.fsync(self.file.fileno())
            self.file.close()
            os.replace(self._tmp, self.path)
        except BaseException:
            self.file.close()
            _unlink(self._tmp)
            raise
        fsync_dir(self.path.parent)

    def discard(self) -> None:
        """Remove the temporary file; ``path`` keeps what it held."""
        if self._done:
            return
        self._done = True
        self.file.close()
        _unlink(self._tmp)

    def __enter__(self) -> "AtomicFile":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def atomic_write(path: str | Path, data: bytes | str, *, mode: int = 0o644) -> None:
    """Replace ``path`` with ``data`` (``str`` is written as UTF-8) atomically (:class:`AtomicFile`).

    Raises ``OSError`` as the file system does (e.g. ``IsADirectoryError`` when ``path`` is a
    folder); the temporary file is removed on every failure.
    """
    blob = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    with AtomicFile(path, mode=mode) as f:
        f.write(blob)
