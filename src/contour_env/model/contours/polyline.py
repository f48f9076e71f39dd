"""Polylines: straight edges at constant speed, with sharp or rounded corners; the paper's
triangle."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from contour_env.model.contours.base import (
    Contour,
    _arc_farthest_from_origin,
    _arc_nearest,
    _flag,
    _left,
    _positive,
    _segment_nearest,
    _signed_from_normal,
    _unit,
    not_numeric,
)

__all__ = ["Polyline", "paper_triangle"]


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
            if not_numeric(vertices):
                raise TypeError
            v = np.array(vertices, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"vertices must be a (K, 2) array, got {vertices!r}") from None
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 2:
            raise ValueError(f"vertices must have shape (K, 2) with K >= 2, got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"vertices must be finite, got {v.tolist()}")
        if _flag(closed, "closed") and not np.array_equal(v[0], v[-1]):
            v = np.vstack([v, v[:1]])
        self.closed = bool(np.array_equal(v[0], v[-1]))
        edges = np.diff(v, axis=0)
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        if np.any(lengths <= 0):
            i = int(np.argmax(lengths <= 0))
            raise ValueError(
                f"vertices {i} and {i + 1} are equal ({v[i].tolist()}): zero-length edge"
            )
        dur = _edge_durations(lengths, durations, speed)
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
        d, cut, turn, phi = self._corner_cuts()
        rows = self._piece_rows(d, cut, turn, phi)
        self._store_pieces(rows)
        self._junction_normals(len(rows))

    def _corner_cuts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit edge directions d (K - 1, 2) and, per vertex, the tangent length ``cut`` the
        rounding arc takes off each adjacent edge, its turn (+1 left) and its angle ``phi``
        (all 0 at the start/end vertex, at straight joins and without rounding)."""
        v, d_len, radius = self.vertices, self.edge_lengths, self.corner_radius
        n_edges = d_len.shape[0]
        d = np.diff(v, axis=0) / d_len[:, None]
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
        return d, cut, turn, phi

    def _piece_rows(
        self, d: np.ndarray, cut: np.ndarray, turn: np.ndarray, phi: np.ndarray
    ) -> list[tuple]:
        """One row per piece: kind (0 line, 1 arc), duration, start, end, unit tangent of a
        line, and for an arc its centre, start angle, turn (+1 left), sweep, entry speed and
        tangential acceleration."""
        v, d_len, spd, radius = self.vertices, self.edge_lengths, self.speeds, self.corner_radius
        rows: list[tuple] = []
        for i in range(d_len.shape[0]):
            if cut[i] > 0:  # arc at vertex i, between edge i - 1 and edge i
                start = v[i] - cut[i] * d[i - 1]
                end = v[i] + cut[i] * d[i]
                centre = start + turn[i] * radius * _left(d[i - 1])
                psi0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
                v_in, v_out = spd[i - 1], spd[i]
                t_arc = 2.0 * radius * phi[i] / (v_in + v_out)
                acc = (v_out - v_in) / t_arc
                sweep = turn[i] * phi[i]
                rows.append(
                    (1, t_arc, start, end, d[i - 1], centre, psi0, turn[i], sweep, v_in, acc)
                )
            if cut[i] == 0 and cut[i + 1] == 0:
                rows.append((0, self.durations[i], v[i], v[i + 1], d[i], (0, 0), 0, 0, 0, 0, 0))
            else:
                seg = d_len[i] - cut[i] - cut[i + 1]
                if seg > 1e-12 * d_len[i]:
                    a, b = v[i] + cut[i] * d[i], v[i + 1] - cut[i + 1] * d[i]
                    rows.append((0, seg / spd[i], a, b, d[i], (0, 0), 0, 0, 0, 0, 0))
        return rows

    def _store_pieces(self, rows: list[tuple]) -> None:
        """The pieces' columns as arrays, their start times, lengths and the totals."""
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
        self._radius = np.where(self._kind == 1, self.corner_radius, 0.0)
        self._t0 = np.concatenate([[0.0], np.cumsum(self._dur)[:-1]])
        self.knot_times = np.concatenate([[0.0], np.cumsum(self._dur)])
        self.duration_s = float(self.knot_times[-1])
        is_arc = self._kind == 1
        self._piece_len = np.where(
            is_arc,
            self.corner_radius * np.abs(self._sweep),
            np.linalg.norm(self._b - self._a, axis=1),
        )
        self.length_m = float(np.sum(self._piece_len))
        self._line_ids = np.flatnonzero(~is_arc)
        self._arc_ids = np.flatnonzero(is_arc)

    def _junction_normals(self, n_pieces: int) -> None:
        """Left normals at both ends of each piece, and a pseudo-normal at each junction (the
        sum of the normals of the two pieces meeting there) that signs points whose nearest
        point is a junction: correct on both sides of convex and concave corners."""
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


def _edge_durations(
    lengths: np.ndarray, durations: ArrayLike | float | None, speed: float | None
) -> np.ndarray:
    """Time [s] of each edge, from ``durations`` (one per edge or one for all) or ``speed``."""
    n_edges = lengths.shape[0]
    if (durations is None) == (speed is None):
        raise ValueError(
            f"give exactly one of durations and speed, got durations={durations!r}, speed={speed!r}"
        )
    if speed is not None:
        return lengths / _positive(speed, "speed")
    try:
        if not_numeric(durations):
            raise TypeError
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
    return dur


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
