"""Smooth contours: the circle (analytic) and curves given by a timing law (the exact distance
by dense search and Newton refinement), among them the Lissajous curve."""

from __future__ import annotations

import math
from collections.abc import Callable
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike

from contour_env.model.contours.base import (
    _TWO_PI,
    Contour,
    _arc_farthest_from_origin,
    _arc_nearest,
    _finite,
    _flag,
    _left,
    _pair,
    _positive,
    _signed_from_normal,
    _unit,
    not_numeric,
)

__all__ = ["Circle", "CurveFunc", "ParametricCurve", "Lissajous"]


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
        if not_numeric(direction) or direction not in (1, -1):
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
        self.closed = _flag(closed, "closed")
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
        if np.ndim(phase) == 0:
            self.phase = np.array([_finite(phase, "phase"), 0.0])
        else:
            self.phase = _pair(phase, "phase")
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
