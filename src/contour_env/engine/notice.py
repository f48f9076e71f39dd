"""One line before the compiled engine compiles: numba's first call on a cold cache is slow.

The kernels are ``@njit(cache=True)``: the first call in an installation compiles them (tens
of seconds; ``COMPILE_ESTIMATE_S``) and writes numba's cache, later processes load it in about a
second. :func:`first_call_notice` runs before every kernel call of
:class:`contour_env.engine.compiled.FastBatchSim`; the first time a process is about to call a
kernel that is neither compiled in the process nor in numba's cache (no fresh index entry for
this machine and source), it logs ONE warning on the ``contour_env`` logger, which Python
prints on stderr when logging is not configured::

    contour_env: compiling the simulator, first run only, ~75 s (numba's cache: ...)

Later calls cost a set lookup.

numba's cache checks only the stamp of the file that defines a kernel, not of the files whose
functions the kernel inlines (``fastmath``, ``lissajous``, ...): after an edit there, a cached
kernel would go on running the old code. :func:`refresh_cache`, called at the end of every
module that caches kernels, deletes that module's cache files whenever the content of any
file it depends on differs from what the cache was made from.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "COMPILE_ESTIMATE_S",
    "cache_state",
    "compiled_in_process",
    "engine_sources",
    "first_call_notice",
    "refresh_cache",
]

#: The engine's files with cached kernels, each after the files its kernels call.
KERNEL_FILES = ("fastmath.py", "lissajous.py", "lanes.py", "kernel.py")

LOGGER = logging.getLogger("contour_env")

#: Rough time of the serial lane kernel's cold compile [s] on one free core: 70 s of CPU time
#: measured (numba 0.68, 2-core machine; the issue saw 79 s of wall time); longer on a loaded
#: machine (8 min of wall time at a load of 12 on 2 cores). Not timed by a test.
COMPILE_ESTIMATE_S = 75

_seen: set[int] = set()  # id() of the kernels already checked in this process
_said = False


def cache_state(kernel: Any) -> str:
    """Where a numba dispatcher's code would come from on its next call.

    ``"compiled"``: compiled in this process already; ``"cached"``: numba's cache holds a fresh
    entry (same numba, source stamp, bytecode and machine) for some signature; ``"cold"``: it
    would compile; ``"unknown"``: not a caching numba dispatcher (or numba's internals moved).
    """
    if getattr(kernel, "overloads", None):
        return "compiled"
    try:
        cache = kernel._cache
        index = cache._cache_file._load_index()  # {} when missing, another numba or stale
        codegen = kernel.targetctx.codegen()
        for key in index:
            if tuple(cache._index_key(key[0], codegen)[1:]) == tuple(key[1:]):
                return "cached"
        return "cold"
    except Exception:  # noqa: BLE001 - a notice must never break a run
        return "unknown"


def _cache_dir(kernel: Any) -> str:
    try:
        return str(kernel._cache.cache_path)
    except Exception:  # noqa: BLE001
        return "?"


def first_call_notice(kernel: Any) -> None:
    """Log the one compile line if ``kernel``'s coming call compiles (once per process)."""
    global _said
    key = id(kernel)
    if key in _seen:
        return
    _seen.add(key)
    if _said or cache_state(kernel) != "cold":
        return
    _said = True
    LOGGER.warning(
        "contour_env: compiling the simulator, first run only, ~%d s (numba's cache: %s)",
        COMPILE_ESTIMATE_S,
        _cache_dir(kernel),
    )


def compiled_in_process() -> bool:
    """Whether this process has announced (and so started) a compilation of the simulator."""
    return _said


def engine_sources(upto: str) -> list[Path]:
    """The engine's kernel files up to and including ``upto`` (a name of ``KERNEL_FILES``):
    what a kernel of that file may call."""
    names = KERNEL_FILES[: KERNEL_FILES.index(upto) + 1]
    return [Path(__file__).with_name(n) for n in names]


def sources_digest(sources: Sequence[str | os.PathLike]) -> str:
    """sha256 over the names and contents of ``sources`` (in the order given)."""
    h = hashlib.sha256()
    for src in sources:
        path = Path(src)
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def refresh_cache(namespace: Mapping[str, Any], sources: Sequence[str | os.PathLike]) -> bool:
    """Drop the numba cache of the module whose globals are ``namespace`` if ``sources`` (its
    own file and every file whose functions its kernels call) changed since it was written.

    The cache files of the module's caching dispatchers (``<module>.*.nbi`` / ``.nbc`` in
    numba's cache folder) are deleted when the stamp ``<module>.sources`` there is missing or
    differs from :func:`sources_digest`; the stamp is then written. Returns True if the cache
    was dropped. Never raises on a file it cannot read or delete (the cache is an
    optimisation): numba recompiles what is missing.
    """
    try:
        kernels = [
            v
            for v in namespace.values()
            if getattr(getattr(v, "_cache", None), "cache_path", None) is not None
            and getattr(getattr(v, "py_func", None), "__module__", None) == namespace["__name__"]
        ]
        if not kernels:
            return False
        folder = Path(kernels[0]._cache.cache_path)
        module = namespace["__name__"].rsplit(".", 1)[-1]
        digest = sources_digest(sources)
        stamp = folder / f"{module}.sources"
        if stamp.exists() and stamp.read_text().strip() == digest:
            return False
        for pattern in (f"{module}.*.nbi", f"{module}.*.nbc"):
            for f in folder.glob(pattern):
                f.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{module}.sources.")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(digest + "\n")
            os.replace(tmp, stamp)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return True
    except OSError:
        return False
