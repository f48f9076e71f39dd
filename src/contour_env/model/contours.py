"""Task-space reference contours, their contour-error measures and joint-space references.

Conventions (SI units, positions in the arm's base frame, y up):

* A contour is a path *and* a timing law: ``reference(t)`` gives the desired tip position,
  velocity and acceleration ``(p_d, v_d, a_d)`` at time ``t`` in [0, ``duration_s``].
* Outside [0, ``duration_s``] every contour holds its end point: for ``t < 0`` the start point,
  for ``t > duration_s`` the final point, with ``v = a = 0`` in both cases. This holds for closed
  and periodic contours too (a circle does not keep going round after ``duration_s``).
  ``direction(t)`` and ``normal(t)`` keep the tangent of the nearest end (start or final).
* ``direction(t)`` is the unit tangent ``[cos theta, sin theta]`` of the reference motion and
  ``normal(t)`` its left normal ``[-sin theta, cos theta]``, the paper's cross-coupling operator
  ``[cx, cy]`` of eq. 40. For a polyline the tangent is that of the *active edge*, the edge the
  reference is on at ``t``; at an exact corner time it is the edge that starts there, and for
  ``t >= duration_s`` the last edge.
* ``estimate(t, p) = normal(t) . (p - p_d(t))`` is the paper's contour-error estimate (eq. 40):
  the signed distance from ``p`` to the tangent line through ``p_d(t)`` (for a sharp polyline,
  the line of the active edge). ``exact_error(p)`` is the
  exact signed shortest distance to the *whole* contour (NOTES.md item 10). Both are positive
  when ``p`` is to the LEFT of the direction of travel, so for a closed counter-clockwise
  contour positive means inside.
* Sharp polyline corners (NOTES.md item 11): the velocity jumps at a corner and the
  acceleration is 0 on every edge; the impulse in the acceleration at the corner is not
  represented. ``Polyline(..., corner_radius=r)`` rounds the corners instead (see there).

Every method that takes a time accepts a float (results of shape (2,) or ()) or a 1-D array of
shape (T,) (results of shape (T, 2) or (T,)), and is vectorised over ``t``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike

from contour_env.model.plant import TwoLinkArm

__all__ = [
    "Contour",
    "Polyline",
    "Circle",
    "ParametricCurve",
    "Lissajous",
    "paper_triangle",
    "joint_reference",
    "check_reachable",
]

_TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------------- input helpers
def _positive(value: object, name: str, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (>= 0 with ``allow_zero``), else ValueError."""
    bound = ">= 0" if allow_zero else "> 0"
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {bound}, got {value!r}")
    return v


def _finite(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def _pair(value: ArrayLike, name: str, positive: bool = False) -> np.ndarray:
    """``value`` as a finite array of shape (2,) (entries > 0 with ``positive``)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of finite numbers, got {value!r}") from None
    if a.shape != (2,) or not np.all(np.isfinite(a)) or (positive and np.any(a <= 0)):
        what = "a pair of finite numbers > 0" if positive else "a pair of finite numbers"
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return a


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


# ---------------------------------------------------------------------- polyline
class Polyline(Contour):
    """Piecewise-linear path through ``vertices``, at constant speed along each edge.

    Args:
        vertices: (K, 2) points, K >= 2, no two consecutive ones equal. If ``closed`` and the
            last vertex differs from the first, the closing edge back to the first vertex is
            appended. If the last vertex equals the first the polyline is closed anyway.
        durations: time [s] for each edge (one per edge, closing edge included), or one number
            for every edge. Give exactly one of ``durations`` and ``speed``.
        speed: constant speed [m/s] on every edge instead of ``durations``.
        corner_radius: 0 (default) keeps the sharp corners of the paper: the velocity jumps at a
            corner, the acceleration is 0 on the edges and the impulse at the corner is not
            represented. ``r > 0`` replaces every interior corner (not the start and end point,
            where the motion starts and stops) by a circular arc of radius r tangent to both
            edges. The straight parts keep their edge's speed; on the arc the speed changes
            linearly in time from the incoming to the outgoing edge's speed, so the velocity is
            continuous (the acceleration stays bounded but jumps at the arc's ends). The arc is
            shorter than the two cut-off pieces of edge, so ``duration_s`` is a little shorter
            than ``sum(durations)``. Raises ValueError if an arc does not fit on its edges.
        closed: see ``vertices``.
        name: label for error messages.

    Attributes:
        vertices: (K, 2) vertices including the closing vertex of a closed polyline.
        durations, speeds, edge_lengths: per edge, (K - 1,).
        knot_times: (P + 1,) boundaries in time of the P pieces (straight parts and arcs), from
            0 to duration_s; without rounding these are the corner times.
    """

    def __init__(
        self,
        vertices: ArrayLike,
        durations: ArrayLike | float | None = None,
        speed: float | None = None,
        corner_radius: float = 0.0,
        closed: bool = False,
        name: str | None = None,
    ) -> None:
        try:
            v = np.array(vertices, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"vertices must be a (K, 2) array, got {vertices!r}") from None
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise ValueError(f"vertices must have shape (K, 2) with K >= 2, got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"vertices must be finite, got {v.tolist()}")
        if closed and not np.array_equal(v[0], v[-1]):
            v = np.vstack([v, v[:1]])
        self.closed = bool(np.array_equal(v[0], v[-1]))
        edges = np.diff(v, axis=0)
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        if np.any(lengths <= 0):
            i = int(np.argmax(lengths <= 0))
            raise ValueError(
                f"vertices {i} and {i + 1} are equal ({v[i].tolist()}): zero-length edge"
            )
        n_edges = edges.shape[0]

        if (durations is None) == (speed is None):
            raise ValueError(
                f"give exactly one of durations and speed, got durations={durations!r}, "
                f"speed={speed!r}"
            )
        if speed is not None:
            spd = _positive(speed, "speed")
            dur = lengths / spd
        else:
            try:
                dur = np.array(durations, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"durations must be numbers, got {durations!r}") from None
            if dur.ndim == 0:
                dur = np.full(n_edges, float(dur))
            if dur.shape != (n_edges,):
                raise ValueError(
                    f"durations must have one entry per edge ({n_edges} edges), got {durations!r}"
                )
            if not np.all(np.isfinite(dur)) or np.any(dur <= 0):
                raise ValueError(f"durations must be finite numbers > 0, got {dur.tolist()}")
        radius = _positive(corner_radius, "corner_radius", allow_zero=True)

        self.vertices = v
        self.edge_lengths = lengths
        self.durations = dur
        self.speeds = lengths / dur
        self.corner_radius = radius
        self.name = name if name is not None else f"Polyline({v.shape[0]} vertices)"
        self._build_pieces()

    # -- construction of the pieces (straight parts and arcs), in time order
    def _build_pieces(self) -> None:
        v, d_len, spd, radius = self.vertices, self.edge_lengths, self.speeds, self.corner_radius
        n_edges = d_len.shape[0]
        d = np.diff(v, axis=0) / d_len[:, None]
        # Tangent length cut off at each vertex (0 at the start/end vertex and straight joins).
        cut = np.zeros(n_edges + 1)
        turn = np.zeros(n_edges + 1)
        phi = np.zeros(n_edges + 1)
        if radius > 0:
            for j in range(1, n_edges):
                cross = d[j - 1, 0] * d[j, 1] - d[j - 1, 1] * d[j, 0]
                dot = float(d[j - 1] @ d[j])
                ang = math.atan2(abs(cross), dot)
                if ang < 1e-9:
                    continue
                if math.pi - ang < 1e-9:
                    raise ValueError(
                        f"corner_radius={radius!r} cannot round vertex {j} "
                        f"({v[j].tolist()}): the path reverses there"
                    )
                cut[j], turn[j], phi[j] = radius * math.tan(ang / 2), math.copysign(1, cross), ang
            for i in range(n_edges):
                if cut[i] + cut[i + 1] > d_len[i] * (1 + 1e-12):
                    raise ValueError(
                        f"corner_radius={radius!r} is too large: the arcs at vertices {i} and "
                        f"{i + 1} need {cut[i] + cut[i + 1]:.6g} m of edge {i}, which is "
                        f"{d_len[i]:.6g} m long"
                    )

        # One row per piece: kind (0 line, 1 arc), duration, start, end, unit tangent of a
        # line, and for an arc its centre, start angle, turn (+1 left), sweep, entry speed and
        # tangential acceleration.
        rows: list[tuple] = []
        for i in range(n_edges):
            if cut[i] > 0:  # arc at vertex i, between edge i - 1 and edge i
                start = v[i] - cut[i] * d[i - 1]
                end = v[i] + cut[i] * d[i]
                centre = start + turn[i] * radius * _left(d[i - 1])
                psi0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
                v_in, v_out = spd[i - 1], spd[i]
                t_arc = 2.0 * radius * phi[i] / (v_in + v_out)
                acc = (v_out - v_in) / t_arc
                rows.append(
                    (
                        1,
                        t_arc,
                        start,
                        end,
                        d[i - 1],
                        centre,
                        psi0,
                        turn[i],
                        turn[i] * phi[i],
                        v_in,
                        acc,
                    )
                )
            if cut[i] == 0 and cut[i + 1] == 0:
                rows.append((0, self.durations[i], v[i], v[i + 1], d[i], (0, 0), 0, 0, 0, 0, 0))
            else:
                seg = d_len[i] - cut[i] - cut[i + 1]
                if seg > 1e-12 * d_len[i]:
                    a, b = v[i] + cut[i] * d[i], v[i + 1] - cut[i + 1] * d[i]
                    rows.append((0, seg / spd[i], a, b, d[i], (0, 0), 0, 0, 0, 0, 0))
        cols = list(zip(*rows, strict=True))
        self._kind = np.array(cols[0], dtype=int)
        self._dur = np.array(cols[1], dtype=float)
        self._a = np.array(cols[2], dtype=float)
        self._b = np.array(cols[3], dtype=float)
        self._dir = np.array(cols[4], dtype=float)
        self._c = np.array(cols[5], dtype=float)
        self._psi0 = np.array(cols[6], dtype=float)
        self._turn = np.array(cols[7], dtype=float)
        self._sweep = np.array(cols[8], dtype=float)
        self._v0 = np.array(cols[9], dtype=float)
        self._acc = np.array(cols[10], dtype=float)
        self._radius = np.where(self._kind == 1, radius, 0.0)
        self._t0 = np.concatenate([[0.0], np.cumsum(self._dur)[:-1]])
        self.knot_times = np.concatenate([[0.0], np.cumsum(self._dur)])
        self.duration_s = float(self.knot_times[-1])
        is_arc = self._kind == 1
        self._piece_len = np.where(
            is_arc, radius * np.abs(self._sweep), np.linalg.norm(self._b - self._a, axis=1)
        )
        self.length_m = float(np.sum(self._piece_len))
        self._line_ids = np.flatnonzero(~is_arc)
        self._arc_ids = np.flatnonzero(is_arc)

        # Left normals at both ends of each piece, and a pseudo-normal at each junction (the
        # sum of the normals of the two pieces meeting there) that signs points whose nearest
        # point is a junction: correct on both sides of convex and concave corners.
        n_pieces = len(rows)
        n_start = _left(self._tangent_pieces(np.arange(n_pieces), np.zeros(n_pieces)))
        n_end = _left(self._tangent_pieces(np.arange(n_pieces), self._dur))
        jn = np.empty((n_pieces + 1, 2))
        jn[1:-1] = n_end[:-1] + n_start[1:]
        if self.closed:
            jn[0] = jn[-1] = n_end[-1] + n_start[0]
        else:
            jn[0], jn[-1] = n_start[0], n_end[-1]
        fallback = np.vstack([n_start[:1], n_end])
        small = np.linalg.norm(jn, axis=1) < 1e-12
        jn[small] = fallback[small]
        self._junction_normal = jn
        self._junction_point = np.vstack([self._a, self._b[-1:]])

    # -- evaluation
    def _piece_index(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self._t0, t, side="right") - 1, 0, len(self._dur) - 1)

    def _tangent_pieces(self, k: np.ndarray, tau: np.ndarray) -> np.ndarray:
        out = self._dir[k].copy()
        arc = self._kind[k] == 1
        if np.any(arc):
            kk, tt = k[arc], np.clip(tau[arc], 0.0, self._dur[k[arc]])
            s = self._v0[kk] * tt + 0.5 * self._acc[kk] * tt * tt
            psi = self._psi0[kk] + self._turn[kk] * s / self._radius[kk]
            out[arc] = self._turn[kk, None] * np.stack([-np.sin(psi), np.cos(psi)], axis=1)
        return out

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = self._piece_index(t)
        tau = t - self._t0[k]
        p = np.empty((t.shape[0], 2))
        v = np.empty_like(p)
        a = np.zeros_like(p)
        line = self._kind[k] == 0
        if np.any(line):
            kk = k[line]
            u = np.clip(tau[line] / self._dur[kk], 0.0, 1.0)
            seg = self._b[kk] - self._a[kk]
            p[line] = self._a[kk] + seg * u[:, None]
            v[line] = seg / self._dur[kk, None]
        arc = ~line
        if np.any(arc):
            kk = k[arc]
            tt = np.clip(tau[arc], 0.0, self._dur[kk])
            r = self._radius[kk]
            s = self._v0[kk] * tt + 0.5 * self._acc[kk] * tt * tt
            speed = self._v0[kk] + self._acc[kk] * tt
            psi = self._psi0[kk] + self._turn[kk] * s / r
            u = _unit(psi)
            tangent = self._turn[kk, None] * _left(u)
            p[arc] = self._c[kk] + r[:, None] * u
            v[arc] = speed[:, None] * tangent
            a[arc] = self._acc[kk, None] * tangent - (speed * speed / r)[:, None] * u
        return p, v, a

    def _tangent(self, t: np.ndarray) -> np.ndarray:
        k = self._piece_index(t)
        return self._tangent_pieces(k, t - self._t0[k])

    # -- geometry
    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        li, ai = self._line_ids, self._arc_ids
        dl, nl, fl = _segment_nearest(q, self._a[li], self._b[li])
        da, na, fa, rho = _arc_nearest(
            q, self._c[ai], self._radius[ai], self._psi0[ai], self._sweep[ai]
        )
        dist = np.concatenate([dl, da], axis=1)
        near = np.concatenate([nl, na], axis=1)
        feat = np.concatenate([fl, fa], axis=1)
        col = np.argmin(dist, axis=1)
        rows = np.arange(q.shape[0])
        piece = np.concatenate([li, ai])[col]
        d_best, n_best, f_best = dist[rows, col], near[rows, col], feat[rows, col]
        # Interior of a straight part: the normal offset itself; of an arc: turn * (R - rho).
        signed = np.sum(_left(self._dir[piece]) * (q - self._a[piece]), axis=1)
        is_arc = col >= li.shape[0]
        if np.any(is_arc):
            rho_best = rho[rows[is_arc], col[is_arc] - li.shape[0]]
            pk = piece[is_arc]
            signed[is_arc] = self._turn[pk] * (self._radius[pk] - rho_best)
        # At a junction: the sign of the junction's pseudo-normal.
        at_end = f_best != 0
        if np.any(at_end):
            j = piece[at_end] + (f_best[at_end] == 2)
            signed[at_end] = _signed_from_normal(
                d_best[at_end],
                self._junction_normal[j],
                q[at_end] - self._junction_point[j],
            )
        return signed, n_best

    def _radius_extremes(self) -> tuple[float, np.ndarray, float, np.ndarray]:
        origin = np.zeros((1, 2))
        li, ai = self._line_ids, self._arc_ids
        dl, nl, _ = _segment_nearest(origin, self._a[li], self._b[li])
        cands_min = [(dl[0], nl[0])]
        ends = np.vstack([self._a[li], self._b[li]])
        cands_max = [(np.linalg.norm(ends, axis=1), ends)]
        if ai.size:
            args = (self._c[ai], self._radius[ai], self._psi0[ai], self._sweep[ai])
            da, na, _, _ = _arc_nearest(origin, *args)
            cands_min.append((da[0], na[0]))
            cands_max.append(_arc_farthest_from_origin(*args))
        dmin = np.concatenate([c[0] for c in cands_min])
        pmin = np.concatenate([c[1] for c in cands_min])
        dmax = np.concatenate([c[0] for c in cands_max])
        pmax = np.concatenate([c[1] for c in cands_max])
        i, j = int(np.argmin(dmin)), int(np.argmax(dmax))
        return float(dmin[i]), pmin[i], float(dmax[j]), pmax[j]

    def _points_at_length(self, s: np.ndarray) -> np.ndarray:
        ends = np.concatenate([[0.0], np.cumsum(self._piece_len)])
        k = np.clip(np.searchsorted(ends, s, side="right") - 1, 0, len(self._dur) - 1)
        ds = np.clip(s - ends[k], 0.0, self._piece_len[k])
        out = self._a[k] + (self._b[k] - self._a[k]) * (ds / self._piece_len[k])[:, None]
        arc = self._kind[k] == 1
        if np.any(arc):
            kk = k[arc]
            psi = self._psi0[kk] + self._turn[kk] * ds[arc] / self._radius[kk]
            out[arc] = self._c[kk] + self._radius[kk, None] * _unit(psi)
        return out

    def _sample(self, n: int) -> np.ndarray:
        """Equally spaced in arc length; each junction (corner) replaces the nearest sample."""
        s = np.linspace(0.0, self.length_m, n)
        knots = np.cumsum(self._piece_len)[:-1]
        if knots.size:
            idx = np.clip(np.rint(knots / self.length_m * (n - 1)).astype(int), 1, n - 2)
            if n > 2:
                s[idx] = knots
        return self._points_at_length(s)


def paper_triangle(corner_radius: float = 0.0) -> Polyline:
    """The paper's reference: (0.3, 0.1) -> (0.1, 0.3) -> (0.1, 0.1) -> (0.3, 0.1) m, 1 s per edge.

    Counter-clockwise, 3 s. The edges are 0.283, 0.2 and 0.2 m long, so the speed differs per
    edge. ``corner_radius > 0`` rounds the two corners at t = 1 s and 2 s (then the duration
    is a little under 3 s, see ``Polyline``); the paper scenario uses 0.
    """
    return Polyline(
        [[0.3, 0.1], [0.1, 0.3], [0.1, 0.1], [0.3, 0.1]],
        durations=[1.0, 1.0, 1.0],
        corner_radius=corner_radius,
        closed=True,
        name="paper_triangle",
    )


# ---------------------------------------------------------------------- circle
class Circle(Contour):
    """Circle at constant angular speed: ``p = center + radius [cos psi, sin psi]``.

    ``psi = phase + direction * 2 pi t / period_s``; ``direction=+1`` is counter-clockwise (so
    the left normal points inside), ``-1`` clockwise. ``duration_s`` defaults to one period; a
    shorter one traces an arc, a longer one more than one lap. p, v, a are analytic.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        period_s: float,
        duration_s: float | None = None,
        phase: float = 0.0,
        direction: int = 1,
        name: str | None = None,
    ) -> None:
        self.center = _pair(center, "center")
        self.radius = _positive(radius, "radius")
        self.period_s = _positive(period_s, "period_s")
        self.duration_s = (
            self.period_s if duration_s is None else _positive(duration_s, "duration_s")
        )
        self.phase = _finite(phase, "phase")
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        self.turn = float(direction)
        self.omega = self.turn * _TWO_PI / self.period_s
        span = min(abs(self.omega) * self.duration_s, _TWO_PI)
        self.closed = span >= _TWO_PI * (1.0 - 1e-12)
        self._sweep = np.array([self.turn * (_TWO_PI if self.closed else span)])
        self.length_m = self.radius * abs(self.omega) * self.duration_s
        self.name = (
            name
            if name is not None
            else (f"Circle(center={self.center.tolist()}, radius={self.radius:g})")
        )

    def _args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.center[None], np.array([self.radius]), np.array([self.phase]), self._sweep

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = _unit(self.phase + self.omega * t)
        p = self.center + self.radius * u
        v = (self.radius * self.omega) * _left(u)
        a = -(self.omega**2 * self.radius) * u
        return p, v, a

    def _tangent(self, t: np.ndarray) -> np.ndarray:
        return self.turn * _left(_unit(self.phase + self.omega * t))

    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dist, near, feat, rho = _arc_nearest(q, *self._args())
        dist, near, feat, rho = dist[:, 0], near[:, 0], feat[:, 0], rho[:, 0]
        signed = self.turn * (self.radius - rho)
        ends = feat != 0
        if np.any(ends):
            ang = self.phase + np.where(feat[ends] == 2, self._sweep[0], 0.0)
            normal = _left(self.turn * _left(_unit(ang)))
            signed[ends] = _signed_from_normal(dist[ends], normal, q[ends] - near[ends])
        return signed, near

    def _radius_extremes(self) -> tuple[float, np.ndarray, float, np.ndarray]:
        origin = np.zeros((1, 2))
        dmin, nmin, _, _ = _arc_nearest(origin, *self._args())
        dmax, pmax = _arc_farthest_from_origin(*self._args())
        return float(dmin[0, 0]), nmin[0, 0], float(dmax[0]), pmax[0]

    def _sample(self, n: int) -> np.ndarray:
        """Equally spaced in angle over the traced arc (one lap at most)."""
        return self.center + self.radius * _unit(self.phase + np.linspace(0, self._sweep[0], n))


# ---------------------------------------------------------------------- smooth curves
CurveFunc = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


class ParametricCurve(Contour):
    """A smooth curve given by its timing law: ``func(t) -> (p, v, a)``, each (T, 2).

    ``func`` is called with times in [0, duration_s] of shape (T,) and must be vectorised and
    return the position with its exact first and second time derivatives (checked against
    finite differences at a few times). The exact distance samples the curve at ``n_search``
    equally spaced times, then refines the four best local minima with a safeguarded Newton
    iteration on t (bracketed by the neighbouring samples) to machine precision.

    ``closed`` defaults to whether the motion ends where it started, with the same velocity
    (within 1e-9). Where the speed is 0 the tangent is taken along the acceleration.
    """

    def __init__(
        self,
        func: CurveFunc,
        duration_s: float,
        closed: bool | None = None,
        n_search: int = 4096,
        name: str = "ParametricCurve",
    ) -> None:
        if not callable(func):
            raise ValueError(f"func must be callable, got {func!r}")
        self._func = func
        self.duration_s = _positive(duration_s, "duration_s")
        if int(n_search) != n_search or n_search < 16:
            raise ValueError(f"n_search must be an integer >= 16, got {n_search!r}")
        self.name = name
        grid = np.linspace(0.0, self.duration_s, int(n_search))
        p, v, _ = self._call(grid)
        self._grid, self._grid_p = grid, p
        scale = max(1.0, float(np.max(np.abs(p))))
        h = 1e-6 * self.duration_s
        tc = np.linspace(0.1, 0.9, 5) * self.duration_s
        fd = (self._call(tc + h)[0] - self._call(tc - h)[0]) / (2 * h)
        fd_a = (self._call(tc + h)[1] - self._call(tc - h)[1]) / (2 * h)
        v_c, a_c = self._call(tc)[1:]
        vs = float(np.max(np.abs(v_c))) + 1e-12
        as_ = float(np.max(np.abs(a_c))) + 1e-12
        if np.max(np.abs(fd - v_c)) > 1e-4 * vs or np.max(np.abs(fd_a - a_c)) > 1e-4 * as_:
            raise ValueError(f"func of {name!r} returns v or a inconsistent with p")
        if closed is None:
            ends = self._call(np.array([0.0, self.duration_s]))
            closed = bool(
                np.linalg.norm(ends[0][1] - ends[0][0]) <= 1e-9 * scale
                and np.linalg.norm(ends[1][1] - ends[1][0]) <= 1e-9 * (1.0 + vs)
            )
        self.closed = bool(closed)
        speed = np.linalg.norm(v, axis=1)
        self.length_m = float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(grid)))

    def _call(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = self._func(t)
        try:
            p, v, a = (np.asarray(x, dtype=float) for x in out)
        except (TypeError, ValueError):
            raise ValueError(f"func of {self.name!r} must return (p, v, a)") from None
        shape = (t.shape[0], 2)
        if p.shape != shape or v.shape != shape or a.shape != shape:
            raise ValueError(
                f"func of {self.name!r} must return three arrays of shape {shape}, got "
                f"{p.shape}, {v.shape}, {a.shape}"
            )
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
            raise ValueError(f"func of {self.name!r} returned NaN or inf")
        return p, v, a

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._call(t)

    def _tangent(self, t: np.ndarray) -> np.ndarray:
        _, v, a = self._call(t)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        acc = np.linalg.norm(a, axis=1, keepdims=True)
        use_a = speed[:, 0] <= 1e-12 * (1.0 + acc[:, 0])
        out = np.where(speed > 0, v / np.where(speed > 0, speed, 1.0), 0.0)
        if np.any(use_a):
            out[use_a] = a[use_a] / np.where(acc[use_a] > 0, acc[use_a], 1.0)
        return out

    def _refine(
        self, t: np.ndarray, lo: np.ndarray, hi: np.ndarray, q: np.ndarray, sign: float
    ) -> np.ndarray:
        """Safeguarded Newton on t for a stationary point of sign * |p(t) - q|^2 / 2."""
        for _ in range(80):
            p, v, a = self._call(t)
            r = p - q
            f = sign * np.sum(r * v, axis=1)
            fp = sign * (np.sum(v * v, axis=1) + np.sum(r * a, axis=1))
            right = f > 0
            hi = np.where(right, t, hi)
            lo = np.where(right, lo, t)
            with np.errstate(divide="ignore", invalid="ignore"):
                tn = t - f / fp
            ok = (fp > 0) & (tn >= lo) & (tn <= hi)
            t_new = np.where(ok, tn, 0.5 * (lo + hi))
            t_new = np.where(f == 0, t, t_new)
            if np.all(np.abs(t_new - t) <= 4e-16 * self.duration_s):
                t = t_new
                break
            t = t_new
        return t

    def _candidates(self, values: np.ndarray, k: int) -> np.ndarray:
        """Indices (N, k) of the k smallest local minima along axis 1 (k smallest if fewer)."""
        inf = np.full((values.shape[0], 1), np.inf)
        left = np.concatenate([inf, values[:, :-1]], axis=1)
        right = np.concatenate([values[:, 1:], inf], axis=1)
        masked = np.where((values <= left) & (values <= right), values, np.inf)
        k = min(k, values.shape[1])
        return np.argpartition(masked, k - 1, axis=1)[:, :k]

    def _best_times(self, q: np.ndarray, sign: float, k: int = 4) -> np.ndarray:
        g, gp = self._grid, self._grid_p
        m = g.shape[0]
        chunk = max(1, 2_000_000 // m)
        idx = np.empty((q.shape[0], min(k, m)), dtype=int)
        for s in range(0, q.shape[0], chunk):
            diff = q[s : s + chunk, None, :] - gp[None]
            idx[s : s + chunk] = self._candidates(sign * np.sum(diff * diff, axis=2), k)
        n, kk = idx.shape
        flat = idx.ravel()
        qq = np.repeat(q, kk, axis=0)
        t0 = g[flat]
        t = self._refine(t0, g[np.maximum(flat - 1, 0)], g[np.minimum(flat + 1, m - 1)], qq, sign)
        obj = sign * np.sum((self._call(t)[0] - qq) ** 2, axis=1)
        obj0 = sign * np.sum((gp[flat] - qq) ** 2, axis=1)
        t = np.where(obj <= obj0, t, t0).reshape(n, kk)
        obj = np.minimum(obj, obj0).reshape(n, kk)
        return t[np.arange(n), np.argmin(obj, axis=1)]

    def _nearest(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = self._best_times(q, +1.0)
        near = self._call(t)[0]
        off = q - near
        dist = np.hypot(off[:, 0], off[:, 1])
        return _signed_from_normal(dist, _left(self._tangent(t)), off), near

    def _radius_extremes(self) -> tuple[float, np.ndarray, float, np.ndarray]:
        origin = np.zeros((1, 2))
        pmin = self._call(self._best_times(origin, +1.0))[0][0]
        pmax = self._call(self._best_times(origin, -1.0))[0][0]
        return float(np.linalg.norm(pmin)), pmin, float(np.linalg.norm(pmax)), pmax

    def _sample(self, n: int) -> np.ndarray:
        """At equally spaced times over [0, duration_s]."""
        return self._call(np.linspace(0.0, self.duration_s, n))[0]


def _common_period(fx: float, fy: float) -> float | None:
    """Smallest T > 0 with fx T and fy T integers, if fx, fy are (near) simple rationals."""
    fr = [Fraction(f).limit_denominator(1000) for f in (fx, fy)]
    if any(abs(float(a) - f) > 1e-12 * f for a, f in zip(fr, (fx, fy), strict=True)):
        return None
    den = math.lcm(fr[0].denominator, fr[1].denominator)
    nums = [int(a * den) for a in fr]
    return den / math.gcd(*nums)


class Lissajous(ParametricCurve):
    """Lissajous curve ``p = center + amplitude * sin(2 pi freq t + phase)`` (per axis).

    Args:
        center: (2,) centre [m].
        amplitude: (ax, ay) > 0 [m].
        freq: (fx, fy) > 0 [Hz].
        phase: (phi_x, phi_y) [rad], or one number for phi_x with phi_y = 0. The default
            (pi/2, 0) with fx = fy is an ellipse traversed counter-clockwise.
        duration_s: defaults to the common period 1 / gcd(fx, fy) when fx, fy are simple
            rationals (then the curve is closed); required otherwise.
    """

    def __init__(
        self,
        center: ArrayLike,
        amplitude: ArrayLike,
        freq: ArrayLike = (1.0, 1.0),
        phase: ArrayLike | float = (math.pi / 2, 0.0),
        duration_s: float | None = None,
        name: str | None = None,
    ) -> None:
        self.center = _pair(center, "center")
        self.amplitude = _pair(amplitude, "amplitude", positive=True)
        self.freq = _pair(freq, "freq", positive=True)
        ph = np.asarray(phase, dtype=float)
        self.phase = _pair([float(ph), 0.0] if ph.ndim == 0 else ph, "phase")
        if duration_s is None:
            period = _common_period(float(self.freq[0]), float(self.freq[1]))
            if period is None:
                raise ValueError(
                    f"duration_s is required when freq={self.freq.tolist()} has no common period"
                )
            duration_s = period
        dur = _positive(duration_s, "duration_s")
        w = _TWO_PI * self.freq
        c, amp, phs = self.center, self.amplitude, self.phase

        def func(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            arg = t[:, None] * w + phs
            s, co = np.sin(arg), np.cos(arg)
            return c + amp * s, amp * w * co, -amp * w * w * s

        cycles = dur * float(np.max(self.freq))
        super().__init__(
            func,
            dur,
            n_search=max(4096, int(512 * cycles) + 1),
            name=name
            if name is not None
            else (
                f"Lissajous(center={c.tolist()}, amplitude={amp.tolist()}, "
                f"freq={self.freq.tolist()})"
            ),
        )


# ---------------------------------------------------------------------- joint space
def joint_reference(
    arm: TwoLinkArm, contour: Contour, t: ArrayLike, elbow: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint-space reference ``(qd, dqd, ddqd)`` of ``contour`` at time(s) ``t``.

    ``qd = IK(p_d)`` (with the arm's ``elbow`` branch), ``dqd = J^-1 v_d`` and
    ``ddqd = J^-1 (a_d - Jdot dqd)``, the 2x2 systems solved in closed form. Shapes (2,) for a
    float ``t``, (T, 2) for ``t`` of shape (T,). ``qd[..., 0]`` is wrapped into [-pi, pi) as by
    ``inverse_kinematics`` (a contour crossing the negative x axis gives a 2 pi jump there).

    Raises:
        ValueError: if a reference point is unreachable or the Jacobian is singular there.
    """
    tb, single = _as_times(t)
    p, v, a = contour.reference(tb)
    q = arm.inverse_kinematics(p, elbow=elbow)
    jac = arm.jacobian(q)
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    par = arm.params
    bad = np.abs(det) <= 1e-9 * par.L1 * par.L2
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(
            f"joint_reference: the arm is singular (q2 = {q[i, 1]:.6g} rad) at t = {tb[i]:.6g} s, "
            f"point {p[i].tolist()} of {contour.name}"
        )

    def solve(rhs: np.ndarray) -> np.ndarray:
        x0 = (jac[:, 1, 1] * rhs[:, 0] - jac[:, 0, 1] * rhs[:, 1]) / det
        x1 = (jac[:, 0, 0] * rhs[:, 1] - jac[:, 1, 0] * rhs[:, 0]) / det
        return np.stack([x0, x1], axis=1)

    dq = solve(v)
    jdot = arm.jacobian_dot(q, dq)
    ddq = solve(a - np.einsum("nij,nj->ni", jdot, dq))
    if single:
        return q[0], dq[0], ddq[0]
    return q, dq, ddq


def check_reachable(
    arm: TwoLinkArm,
    contour: Contour,
    elbow: int = 1,
    margin: float = 0.0,
    singular_margin: float = 0.05,
) -> None:
    """Reject a contour the arm cannot follow, when the scenario is built.

    Every point of the path (exactly for polylines and circles, by refined dense search for
    curves) must lie in the annulus ``|L1 - L2| + margin <= |p| <= L1 + L2 - margin`` and give
    ``singular_margin <= |q2| <= pi - singular_margin``, i.e. stay that far from the singular
    elbow angles 0 and pi. ``|q2|`` depends only on |p|, so the test is on the path's radius
    range and ``elbow`` (validated) gives the same answer for +1 and -1.

    Raises:
        ValueError: naming the contour, the offending point, its distance from the base and
            the arm's reach.
    """
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
    margin = _positive(margin, "margin", allow_zero=True)
    singular_margin = _positive(singular_margin, "singular_margin", allow_zero=True)
    if singular_margin >= math.pi / 2:
        raise ValueError(f"singular_margin must be < pi/2 rad, got {singular_margin!r}")
    par = arm.params
    lo, hi = par.reach

    def radius_at(q2: float) -> float:
        return math.sqrt(max(par.L1**2 + par.L2**2 + 2 * par.L1 * par.L2 * math.cos(q2), 0.0))

    r_lo = max(lo + margin, radius_at(math.pi - singular_margin))
    r_hi = min(hi - margin, radius_at(singular_margin))
    rmin, pmin, rmax, pmax = contour._radius_extremes()
    for r, pt in ((rmin, pmin), (rmax, pmax)):
        if r_lo - 1e-12 <= r <= r_hi + 1e-12:
            continue
        if r < lo or r > hi:
            why = "outside the arm's reach"
        elif r < lo + margin or r > hi - margin:
            why = f"within margin={margin:g} m of the edge of the reach"
        else:
            c2 = (r * r - par.L1**2 - par.L2**2) / (2 * par.L1 * par.L2)
            q2 = math.acos(min(max(c2, -1.0), 1.0))
            why = (
                f"too close to a singular elbow angle (|q2| = {q2:.4g} rad, "
                f"singular_margin={singular_margin:g} rad from 0 or pi)"
            )
        raise ValueError(
            f"contour {contour.name!r}: point [{pt[0]:.6g}, {pt[1]:.6g}] at distance {r:.6g} m "
            f"from the base is {why}; usable radii [{r_lo:.6g}, {r_hi:.6g}] m, arm reach "
            f"[|L1-L2|, L1+L2] = [{lo:.6g}, {hi:.6g}] m"
        )
