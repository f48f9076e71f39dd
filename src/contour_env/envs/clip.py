"""The clip of :func:`contour_env.envs.config.check_actions`, compiled.

A step's actions are few (2 per env), and numpy's ``isnan(...).any()`` and ``clip`` took about
a quarter of ``env.step`` around its compiled call (docs/speed.md, "The single env's step"):
one numba call does both.
"""

from __future__ import annotations

from numba import njit

__all__ = ["clip_unit"]


@njit(cache=True)
def clip_unit(a, out) -> int:
    """``out[:] = a`` clipped to [-1, 1], as ``numpy.clip`` gives it (1-D float64 arrays of one
    size): the index of ``a``'s first NaN (``out`` then holds only the values before it), else
    -1."""
    for i in range(a.shape[0]):
        x = a[i]
        if x != x:
            return i
        out[i] = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return -1
