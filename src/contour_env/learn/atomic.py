"""Atomic file writes, for every file a run, the tuner, an export or the leaderboard writes.

:func:`write_atomic` writes into a temporary file beside the target and renames it over the
target, so a reader never sees half a file and an interrupted write leaves the old file (or
none), and no temporary file behind. The file gets the permissions a plain ``open(path, "w")``
would give it (``0o666`` less the umask), not ``tempfile.mkstemp``'s ``0o600``.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["file_mode", "write_atomic"]


def file_mode() -> int:
    """The mode ``open(path, "w")`` gives a new file: ``0o666`` less the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: str | os.PathLike, data: str | bytes | Callable[[str], None]) -> None:
    """Write ``data`` to ``path`` atomically (see the module doc).

    ``data``: text (written as UTF-8, newlines untranslated), bytes, or a function that writes
    the file at the path it is given (``lambda p: fig.savefig(p)``). The folder must exist.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if callable(data):
            os.close(fd)
            data(tmp)
        elif isinstance(data, bytes):
            with os.fdopen(fd, "wb") as f:
                f.write(data)
        else:
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
                f.write(data)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
