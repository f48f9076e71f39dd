"""Atomic file writes, for every file a run, the tuner, an export or the leaderboard writes.

:func:`write_atomic` writes into a temporary file beside the target and renames it over the
target, so a reader never sees half a file and an interrupted write leaves the old file (or
none), and no temporary file behind. The file gets the permissions a plain ``open(path, "w")``
would give it (``0o666`` less the umask), not ``tempfile.mkstemp``'s ``0o600``.
:func:`atomic_folder` does the same for a whole folder (an exported agent).
:func:`file_in_the_way` finds what would stop a folder being made, and :func:`unwritable` what
would stop a file being written in it (a read-only or permission-denied folder), for the checks
of an output path before any work is done; :func:`folder_problem` does both for an output
folder and :func:`file_problem` for an output file, each as the end of one error line.
:func:`replace_problem` says why an existing folder may not be deleted for ``--force`` (the
working folder or one above it, the home folder, a folder that is not an earlier output).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "atomic_folder",
    "file_in_the_way",
    "file_mode",
    "file_problem",
    "folder_problem",
    "out_file_check",
    "replace_problem",
    "unwritable",
    "write_atomic",
]


def file_in_the_way(folder: str | os.PathLike) -> Path | None:
    """The first of ``folder`` and its parents that exists but is not a folder: what would
    stop ``folder`` being made (None: it is a folder, or ``mkdir(parents=True)`` can make it)."""
    p = Path(folder)
    return next((q for q in (p, *p.parents) if q.exists() and not q.is_dir()), None)


def unwritable(folder: str | os.PathLike) -> tuple[Path, str] | None:
    """``(where, why)`` when nothing can be made in ``folder``: ``where`` is the nearest of
    ``folder`` and its parents that exists, ``why`` the system's reason (``Permission denied``,
    ``Read-only file system``); None when a folder can be made there. It makes, and removes, an
    empty temporary folder in ``where``, which tells what ``os.access`` cannot (root on a
    read-only mount, ACLs). Call it after :func:`file_in_the_way`, which names a file in the
    way."""
    p = Path(folder).absolute()
    where = next((q for q in (p, *p.parents) if q.is_dir()), None)
    if where is None:  # nothing of the path exists, not even its root
        return Path(p.anchor), "no such folder"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".probe-", dir=where))
    except OSError as exc:
        return where, exc.strerror or type(exc).__name__
    return None


def folder_problem(folder: str | os.PathLike) -> str | None:
    """Why ``folder`` cannot be made and written in, as the end of one error line (``"/x is a
    file, not a folder"``, ``"/sys cannot be written (Operation not permitted)"``), or None."""
    blocker = file_in_the_way(folder)
    if blocker is not None:
        return f"{blocker} is a file, not a folder"
    denied = unwritable(folder)
    if denied is not None:
        return f"{denied[0]} cannot be written ({denied[1]})"
    return None


def file_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` cannot be written as a file once its folder is made (``mkdir(parents=True)``),
    as the end of one error line (``"/x is a folder; expected a file"``), or None."""
    p = Path(path)
    if p.is_dir():
        return f"{p} is a folder; expected a file"
    return folder_problem(p.parent)


def out_file_check(path: str | os.PathLike, force: bool, flag: str = "--out") -> None:
    """One line (``ValueError``) if ``path`` cannot be a command's output file: it could not be
    written (:func:`file_problem`: a folder there, a file in the way, no write access), or it
    exists and ``force`` is not given; checked in that order, so a folder is not offered
    ``--force``."""
    problem = file_problem(path)
    if problem is not None:
        raise ValueError(f"{flag} {path}: {problem}")
    if Path(path).exists() and not force:
        raise ValueError(f"{flag} {str(path)!r} exists; give --force to replace it")


def replace_problem(folder: str | os.PathLike, markers: Sequence[str], what: str) -> str | None:
    """Why ``folder`` may not be deleted and written anew (what ``--force`` does), as the end
    of one error line, or None (it does not exist, or may be replaced). Refused whatever it
    holds: the working folder, a folder above it, the home folder and a file system's root.
    Refused when it holds anything: a folder with none of ``markers``, the files an earlier
    output of this kind (``what``, e.g. ``"a leaderboard's folder"``) always holds."""
    p = Path(folder).absolute()
    if not p.exists():
        return None
    real, cwd = p.resolve(), Path.cwd().resolve()
    if real == cwd:
        return "it is the working folder, which replacing it would delete; name a new folder"
    if cwd.is_relative_to(real):
        return f"it holds the working folder {str(cwd)!r}, which replacing it would delete"
    if real == Path.home().resolve() or real.parent == real:
        return "it is the home folder or a file system's root, which replacing it would delete"
    if real.is_dir() and any(real.iterdir()) and not any((real / m).exists() for m in markers):
        return (
            f"it is not empty and holds no {' or '.join(markers)}, so it is not {what}; "
            "--force replaces only that: remove it yourself or name another folder"
        )
    return None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode ``open(path, "w")`` gives a new file: ``0o666`` less the process's umask."""
    return 0o666 & ~_umask()


@contextmanager
def atomic_folder(dest: str | os.PathLike, replace: bool = False) -> Iterator[Path]:
    """A new empty folder beside ``dest`` to fill; renamed to ``dest`` when the ``with`` block
    ends without an error (an existing ``dest`` is replaced only with ``replace``, else
    ``FileExistsError``), removed when it raises. The folder gets ``mkdir``'s mode (``0o777``
    less the umask), not ``tempfile.mkdtemp``'s ``0o700``. Folders above ``dest`` that it
    made are removed again when it raises (the innermost first, each only if empty)."""
    dest = Path(dest)
    made = [d for d in dest.parents if not d.exists()]
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp"))
    done = False
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        if dest.exists():
            if not replace:
                raise FileExistsError(f"{str(dest)!r} exists")
            shutil.rmtree(dest)
        os.replace(tmp, dest)
        done = True
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # gone already when the rename succeeded
        for d in () if done else made:
            with contextlib.suppress(OSError):
                d.rmdir()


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
