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

__all__ = ["atomic_write", "fsync_dir"]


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


def atomic_write(path: str | Path, data: bytes | str, *, mode: int = 0o644) -> None:
    """Replace ``path`` with ``data`` (``str`` is written as UTF-8) atomically.

    Raises ``OSError`` as the file system does (e.g. ``IsADirectoryError`` when ``path`` is a
    folder); the temporary file is removed on every failure.
    """
    path = Path(path)
    blob = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
            f.flush()
            os.fchmod(f.fileno(), mode)
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)
