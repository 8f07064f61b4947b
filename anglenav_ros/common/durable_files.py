"""Durable file writes: a whole new file or the old one, never half of either."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["fsync_dir", "write_atomically"]


def fsync_dir(directory: Path) -> None:
    """Flush a directory entry (a rename or link) to disk; a no-op where unsupported."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_atomically(target: Path, text: str, *, overwrite: bool,
                     error: type[Exception], what: str) -> Path:
    """Write ``text`` to ``target`` through an fsync'ed temporary file in its directory.

    Without ``overwrite`` an existing ``target`` is never replaced (a hard link makes the
    check and the write one step where the file system has them). Every failure raises
    ``error`` naming the file and ``what`` it holds (e.g. "a snapshot"); nothing existing
    is modified then.
    """
    exists = f"{target}: {what} already exists (overwrite not allowed)"
    if not overwrite and target.exists():
        raise error(exists)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                         dir=target.parent)
    except OSError as exc:
        raise error(f"{target}: cannot write {what}: {exc}") from exc
    temp = Path(temp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        if overwrite:
            os.replace(temp, target)
        else:
            try:
                os.link(temp, target)
            except FileExistsError as exc:
                raise error(exists) from exc
            except OSError:  # no hard links here (some network/FAT mounts): best effort
                if target.exists():
                    raise error(exists) from None
                os.replace(temp, target)
        fsync_dir(target.parent)
    except error:
        raise
    except OSError as exc:
        raise error(f"{target}: cannot write {what}: {exc}") from exc
    finally:
        with contextlib.suppress(FileNotFoundError):
            temp.unlink()
    return target
