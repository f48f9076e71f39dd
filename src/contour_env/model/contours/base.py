"""The contour base class and the helpers every contour uses: input checks and the geometry
kernels (nearest points on segments and arcs, signs from normals)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Contour"]

_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------- input helpers
def not_numeric(value: object) -> bool:
    """Whether ``value`` only looks like a number (or numbers): a bool, a string or bytes, or a
    list, tuple or array holding one (``float()`` and numpy would take them: YAML's ``true`` as
    1.0, ``'0.5'`` as 0.5)."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        return True
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "O":
            return any(not_numeric(v) for v in value.ravel())
        return value.dtype.kind in "bUS"
    if isinstance(value, (list, tuple)):
        return any(not_numeric(v) for v in value)
    return False


def _positive(value: object, name: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else ValueError (a bool or a
    string is no number)."""
    bound = ">= 0" if allow_zero else "> 0"
    try:
        if not_numeric(value):
            raise TypeError
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return v


def _finite(value: object, name: str) -> float:
    try:
        if not_numeric(value):
            raise TypeError
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def _pair(value: ArrayLike, name: str, positive: bool = False) -> np.ndarray:
    """``value`` as a finite array of shape (2,) (entries > 0 with ``positive``)."""
    what = "a pair of finite numbers > 0" if positive else "a pair of finite numbers"
    try:
        if not_numeric(value):
            raise TypeError
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    if a.shape != (2,) or not np.all(np.isfinite(a)) or (positive and np.any(a <= 0)):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return a


def _flag(value: object, name: str) -> bool:
    """``value`` as a bool: true or false only (not ``'no'``, which ``bool()`` reads as true)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def _as_times(t: ArrayLike) -> tuple[np.ndarray, bool]:
    a = np.asarray(t, dtype=float)
    if a.ndim > 1:
        raise ValueError(f"t must be a float or a 1-D array, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("t must be finite, got NaN or inf")
    return (a.reshape(1), True) if a.ndim == 0 else (a, False)


def _as_points(p: ArrayLike, name: str = "p") -> tuple[np.ndarray, bool]:
    a = np.asarray(p, dtype=float)
    if a.shape == (2,):
        return a[None, :], True
    if a.ndim == 2 and a.shape[1] == 2:
        return a, False
    raise ValueError(f"{name} must have shape (2,) or (N, 2), got {a.shape}")


def _left(d: np.ndarray) -> np.ndarray:
    """Left normal [-dy, dx] of direction(s) d, shape (..., 2)."""
    return np.stack([-d[..., 1], d[..., 0]], axis=-1)


def _unit(angle: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


# ---------------------------------------------------------------------- geometry kernels
def _segment_nearest(
    q: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest points from q (N, 2) to segments a -> b (S, 2).

    Returns ``dist`` (N, S), ``near`` (N, S, 2) and ``feature`` (N, S): 0 when the nearest point
    is inside the segment, 1 at its start, 2 at its end.
    """
    d = b - a
    l2 = np.sum(d * d, axis=1)
    rel = q[:, None, :] - a[None, :, :]
    s = np.sum(rel * d[None], axis=2) / l2[None, :]
    near = a[None] + np.clip(s, 0.0, 1.0)[..., None] * d[None]
    diff = q[:, None, :] - near
    dist = np.hypot(diff[..., 0], diff[..., 1])
    feature = np.where(s <= 0.0, 1, np.where(s >= 1.0, 2, 0))
    return dist, near, feature


def _in_span(angle: np.ndarray, psi0: np.ndarray, sweep: np.ndarray) -> np.ndarray:
    """Whether polar angle(s) lie on the arc from psi0 over the signed angle sweep."""
    full = np.abs(sweep) >= _TWO_PI * (1.0 - 1e-12)
    delta = np.mod((angle - psi0) * np.where(sweep < 0, -1.0, 1.0), _TWO_PI)
    return full | (delta <= np.abs(sweep) * (1.0 + 1e-12))


def _arc_nearest(
    q: np.ndarray, c: np.ndarray, r: np.ndarray, psi0: np.ndarray, sweep: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest points from q (N, 2) to circular arcs (A,) ``c + r [cos psi, sin psi]``.

    The arc runs from ``psi0`` over the signed angle ``sweep``. Returns ``dist`` (N, A), ``near``
    (N, A, 2), ``feature`` (N, A) (0 inside, 1 start, 2 end) and ``rho`` (N, A) = |q - c|.
    """
    rel = q[:, None, :] - c[None]
    rho = np.hypot(rel[..., 0], rel[..., 1])
    inside = _in_span(np.arctan2(rel[..., 1], rel[..., 0]), psi0[None], sweep[None])
    e0 = c + r[:, None] * _unit(psi0)
    e1 = c + r[:, None] * _unit(psi0 + sweep)
    d0 = np.linalg.norm(q[:, None, :] - e0[None], axis=2)
    d1 = np.linalg.norm(q[:, None, :] - e1[None], axis=2)
    safe = np.where(rho > 0, rho, 1.0)
    radial = c[None] + r[None, :, None] * rel / safe[..., None]
    radial = np.where((rho > 0)[..., None], radial, np.broadcast_to(e0[None], radial.shape))
    at_start = d0 <= d1
    dist = np.where(inside, np.abs(rho - r[None]), np.where(at_start, d0, d1))
    feature = np.where(inside, 0, np.where(at_start, 1, 2))
    end = np.where(at_start[..., None], e0[None], e1[None])
    near = np.where(inside[..., None], radial, end)
    return dist, near, feature, rho


def _arc_farthest_from_origin(
    c: np.ndarray, r: np.ndarray, psi0: np.ndarray, sweep: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Point of each arc farthest from the origin: (dist (A,), point (A, 2))."""
    ang = np.arctan2(c[:, 1], c[:, 0])
    top = c + r[:, None] * _unit(ang)
    e0 = c + r[:, None] * _unit(psi0)
    e1 = c + r[:, None] * _unit(psi0 + sweep)
    end = np.where((np.linalg.norm(e0, axis=1) >= np.linalg.norm(e1, axis=1))[:, None], e0, e1)
    pt = np.where(_in_span(ang, psi0, sweep)[:, None], top, end)
    return np.linalg.norm(pt, axis=1), pt


def _signed_from_normal(dist: np.ndarray, normal: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``dist`` with the sign of normal . offset (positive when that is 0)."""
    side = np.sum(normal * offset, axis=-1)
    return np.where(side < 0, -dist, dist)


# ---------------------------------------------------------------------- base class
class Contour(ABC):
    """A task-space reference: a path and a timing law along it.

    Attributes:
        duration_s: time [s] the reference takes to run the whole path.
        closed: True when the path traced over [0, duration_s] is a closed curve (then, for a
            counter-clockwise traversal, "left" is the inside).
        length_m: length [m] of the path travelled over [0, duration_s].
        name: label used in error messages.
    """

    duration_s: float
    closed: bool
    length_m: float
    name: str

    # -- to implement: all take times already clipped to [0, duration_s], shape (T,)
    @abstractmethod
    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """p, v, a, each (T, 2), for t in [0, duration_s]."""

    @abstractmethod
    def _tangent(self, t: np.ndarray) -> np.ndarray:
        """Unit tangent (T, 2) for t in [0, duration_s]."""

    @abstractmethod
    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (N,) and nearest point (N, 2) on the whole path."""

    @abstractmethod
    def _radius_extremes(self) -> tuple[float, np.ndarray, float, np.ndarray]:
        """(r_min, point at r_min, r_max, point at r_max) over the path."""

    @abstractmethod
    def _sample(self, n: int) -> np.ndarray:
        """n points (n, 2) along the path."""

    def __repr__(self) -> str:
        return (
            f"<{type(self).__name__} {self.name!r}: duration {self.duration_s:g} s, "
            f"length {self.length_m:.6g} m, closed={self.closed}>"
        )

    # -- public API
    def reference(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration ``(p_d, v_d, a_d)`` at time(s) ``t``.

        Each is (2,) for a float ``t`` and (T, 2) for ``t`` of shape (T,). Outside
        [0, duration_s] the start (t < 0) or final (t > duration_s) point is held with zero
        velocity and acceleration.
        """
        tb, single = _as_times(t)
        p, v, a = self._eval(np.clip(tb, 0.0, self.duration_s))
        hold = (tb < 0.0) | (tb > self.duration_s)
        if np.any(hold):
            v = np.where(hold[:, None], 0.0, v)
            a = np.where(hold[:, None], 0.0, a)
        if single:
            return p[0], v[0], a[0]
        return p, v, a

    def direction(self, t: ArrayLike) -> np.ndarray:
        """Unit tangent ``[cos theta, sin theta]`` of the reference motion, (2,) or (T, 2).

        Times outside [0, duration_s] use the tangent at the nearer end.
        """
        tb, single = _as_times(t)
        d = self._tangent(np.clip(tb, 0.0, self.duration_s))
        return d[0] if single else d

    def normal(self, t: ArrayLike) -> np.ndarray:
        """Left normal ``[-sin theta, cos theta]`` of ``direction(t)``: eq. 40's ``[cx, cy]``."""
        return _left(self.direction(t))

    def _error_along(self, t: ArrayLike, p: ArrayLike, use_normal: bool) -> np.ndarray:
        tb, t_single = _as_times(t)
        pb, p_single = _as_points(p)
        if not t_single and not p_single and tb.shape[0] != pb.shape[0]:
            raise ValueError(
                f"t has {tb.shape[0]} times but p has {pb.shape[0]} points; they must match"
            )
        tc = np.clip(tb, 0.0, self.duration_s)
        pd = self._eval(tc)[0]
        d = self._tangent(tc)
        axis = _left(d) if use_normal else d
        out = np.sum(axis * (pb - pd), axis=1)
        return out[0] if (t_single and p_single) else out

    def estimate(self, t: ArrayLike, p: ArrayLike) -> np.ndarray:
        """The paper's contour-error estimate ``eps = normal(t) . (p - p_d(t))`` (eq. 40).

        ``t`` float or (N,), ``p`` (2,) or (N, 2) (a single time or point broadcasts against
        the other). Returns a float, or shape (N,). Positive when p is left of the direction of
        travel. It is the distance to the tangent line through p_d(t), not to the contour.
        """
        return self._error_along(t, p, use_normal=True)

    def tangential_error(self, t: ArrayLike, p: ArrayLike) -> np.ndarray:
        """Along-track error ``direction(t) . (p - p_d(t))``; same shapes as ``estimate``."""
        return self._error_along(t, p, use_normal=False)

    def exact_error(
        self, p: ArrayLike, t: ArrayLike | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Exact signed shortest distance from ``p`` to the whole contour, and the nearest point.

        ``p`` is (2,) or (N, 2); returns ``(signed_distance, nearest_point)`` of shapes
        () / (2,) or (N,) / (N, 2). The sign is positive when p is to the left of the local
        direction of travel at the nearest point (inside, for a closed counter-clockwise
        contour). ``t`` is accepted for symmetry with ``estimate`` and ignored: the distance is
        to the whole path, whatever the time.
        """
        del t
        pb, single = _as_points(p)
        if not np.all(np.isfinite(pb)):
            raise ValueError("p must be finite, got NaN or inf")
        signed, near = self._nearest(pb)
        return (signed[0], near[0]) if single else (signed, near)

    def sample(self, n: int = 500) -> np.ndarray:
        """``n`` points (n, 2) along the whole path, first and last point included."""
        if int(n) != n or n < 2:
            raise ValueError(f"n must be an integer >= 2, got {n!r}")
        return self._sample(int(n))

    def radius_range(self) -> tuple[float, float]:
        """Smallest and largest distance [m] from the origin (the arm's base) of the path."""
        rmin, _, rmax, _ = self._radius_extremes()
        return rmin, rmax
