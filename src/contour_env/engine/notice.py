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
"""

from __future__ import annotations

import logging
from typing import Any

__all__ = ["COMPILE_ESTIMATE_S", "cache_state", "first_call_notice"]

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
