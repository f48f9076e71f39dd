"""The exact distance to a Lissajous contour in the compiled kernels (numba): the numpy model's
algorithm (``ParametricCurve._nearest``), once across the lanes of a block
(:func:`lane_distance`, for :mod:`contour_env.engine.lanes`) and once for one point
(:func:`scalar_distance`, for :mod:`contour_env.engine.kernel`).

The steps and their floating-point operations are numpy's, in its order:

1. the squared distance from the tip to the points of the curve's search grid (the model's own
   ``_grid`` / ``_grid_p``, copied into the table CV), ``(x - gx)^2 + (y - gy)^2``;
2. the grid's local minima (``values <= left and values <= right``, the ends padded with
   +inf), and of those the four smallest (``_candidates``, k = 4);
3. a safeguarded Newton iteration on t for each of them (``_refine``): at most 80 steps, each
   bracketed by the neighbouring grid times, a bisection where the Newton step leaves the
   bracket or the curvature term is not positive, stopped once the step is <= 4e-16 duration;
4. per candidate the better of the refined point and its grid point, over the candidates the
   nearest (the first on a tie);
5. the signed distance: positive when the tip is left of the unit tangent ``v / |v|`` (``a /
   |a|`` where the speed is below 1e-12 (1 + |a|)) at the nearest point.

p, v and a are Lissajous's own expressions: ``c + amp sin(w t + phase)``, ``(amp w) cos(.)``,
``((-amp) w) w sin(.)``, with ``w = 2 pi freq`` as the model computes it.

Where the kernels differ from numpy, and why it is below the tests' tolerances
(tests/test_lanes.py, tests/test_fast.py):

* steps 1-2 skip the parts of the grid that cannot hold the nearest point: the grid is cut
  into chunks of ``CV_CHUNK`` points, each with a circle that holds the curve over its points'
  Newton brackets (built by :func:`contour_env.engine.tables.curve_table`); a chunk whose circle
  is farther from the tip than the farthest point of the nearest circle holds no local minimum
  that numpy could pick (all of its points, grid or refined, are farther than the nearest grid
  point), so the candidates that can win are numpy's (where numpy's four included ones that
  cannot, the next local minima take their places; their grid values exceed all of numpy's
  four, so they change the result only where two parts of the curve lie within the grid's
  sampling error of the same distance). A lane ignores the chunks it does not need even where
  another lane of its block searches them, so its result does not depend on its batch. The
  full grid is 4096 distances a tick; near the path, the chunks searched hold a few hundred;
* numpy iterates every candidate of the whole batch until all have converged, so a converged
  candidate may take more steps (each moving t by an ulp or so); here each candidate stops at
  its own convergence, which keeps an episode's result independent of the rest of its batch
  (the lane kernel's batch-equals-episodes guarantee). At a converged minimum the distance is
  stationary in t, so an ulp of t is far below an ulp of the distance;
* numpy also refines stand-in grid points (arbitrary ones, from ``argpartition`` over +inf)
  where the grid has fewer than four local minima; a stand-in's refined point is a point of
  the curve, never nearer than the refined true minimum, so it can only tie: they are skipped;
* the lane kernel takes sin and cos from :func:`contour_env.engine.fastmath.sincos` (within an
  ulp of the C library) and ``sqrt(x^2 + y^2)`` for ``hypot``; the scalar kernel calls the C
  library, as numpy may or may not (its SIMD sin and cos round differently in the last bit).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from contour_env.engine.fastmath import sincos
from contour_env.engine.notice import engine_sources as _engine_sources
from contour_env.engine.notice import refresh_cache as _refresh_cache

__all__ = ["CV_CHUNK", "CV_HEAD", "CW_ROWS", "lane_distance", "scalar_distance"]

#: The curve table CV (built by :func:`contour_env.engine.tables.curve_table`): CV_HEAD rows of
#: constants, (centre x, centre y, duration), (amplitude x, y, grid points m), (w x, y, grid
#: points per chunk), (phase x, y, 0), then one row per grid point, (t, x, y), then one row per
#: chunk of CV_CHUNK grid points, (x, y, radius) of a circle that holds the curve over the
#: chunk's Newton brackets. A contour that is not a Lissajous curve has an empty table (0 rows).
CV_HEAD = 4
#: Grid points per chunk of the search.
CV_CHUNK = 32

# Rows of the lane kernel's scratch CW (one column per lane): the grid values two and one
# points back, the four smallest local minima (values, then grid indices, ascending), the
# Newton state of the candidate being refined (t, bracket, still iterating), the best point
# so far (value, t), the bound on the nearest grid point's distance, whether the lane searches
# the current chunk.
_PV2, _PV1, _BV, _BI, _NT, _NLO, _NHI, _NACT, _BOBJ, _BT = 0, 1, 2, 6, 10, 11, 12, 13, 14, 15
_UB, _ON = 16, 17
#: Rows of the scratch array :func:`lane_distance` needs.
CW_ROWS = 18
#: The bounds' relative margin (for the rounding of the distances to the chunks' circles).
_MARGIN = 1e-9
_K = 4  # candidates refined (ParametricCurve._best_times' k)
_ITERS = 80  # Newton steps at most (ParametricCurve._refine)


@njit(cache=True, inline="always")
def _keep(CW, j, v, idx):
    """Insert (v, idx) into lane j's four smallest values (ascending; an equal value keeps the
    earlier index first). By selects, so that the loop over lanes vectorises."""
    b0, b1, b2, b3 = CW[_BV, j], CW[_BV + 1, j], CW[_BV + 2, j], CW[_BV + 3, j]
    i0, i1, i2, i3 = CW[_BI, j], CW[_BI + 1, j], CW[_BI + 2, j], CW[_BI + 3, j]
    c0 = v < b0
    c1 = v < b1
    c2 = v < b2
    c3 = v < b3
    CW[_BV + 3, j] = b2 if c2 else (v if c3 else b3)
    CW[_BI + 3, j] = i2 if c2 else (idx if c3 else i3)
    CW[_BV + 2, j] = b1 if c1 else (v if c2 else b2)
    CW[_BI + 2, j] = i1 if c1 else (idx if c2 else i2)
    CW[_BV + 1, j] = b0 if c0 else (v if c1 else b1)
    CW[_BI + 1, j] = i0 if c0 else (idx if c1 else i1)
    CW[_BV, j] = v if c0 else b0
    CW[_BI, j] = idx if c0 else i0


@njit(cache=True, error_model="numpy")
def lane_distance(V, CW, CV, nl, r_px, r_py, r_eps):
    """The signed distance from each lane's tip (rows ``r_px``, ``r_py`` of V) to the curve of
    CV into row ``r_eps`` of V, for lanes 0..nl-1; CW is scratch of ``CW_ROWS`` rows. Every loop
    runs over the lanes with selects only (a Newton loop stops when no lane iterates).

    Not inlined: the lane kernel calls it once a tick. Inlined into ``lanes._block`` it ran ten
    times slower (the ellipse_paperfault_v2 episodes: 0.5 s against 0.05 s for 10 x 3000 ticks),
    LLVM optimising the one huge function less well."""
    _lane_candidates(V, CW, CV, nl, r_px, r_py)
    _lane_nearest(V, CW, CV, nl, r_px, r_py)
    _lane_sign(V, CW, CV, nl, r_px, r_py, r_eps)


@njit(cache=True, inline="always", error_model="numpy")
def _lane_candidates(V, CW, CV, nl, r_px, r_py):
    """Steps 1-2 over the chunks that can hold the nearest point: the four smallest local
    minima of the grid's squared distances (CW rows _BV, _BI)."""
    g = CV_HEAD
    m = int(CV[1, 2])  # grid points
    size = int(CV[2, 2])  # grid points per chunk
    n_chunks = (m + size - 1) // size
    kc = g + m  # the chunks' rows
    for j in range(nl):
        CW[_UB, j] = np.inf
        for c in range(_K):
            CW[_BV + c, j] = np.inf
            CW[_BI + c, j] = 0.0
    for k in range(n_chunks):  # the farthest point of the nearest chunk's circle
        ccx, ccy, rr = CV[kc + k, 0], CV[kc + k, 1], CV[kc + k, 2]
        for j in range(nl):
            dx = V[r_px, j] - ccx
            dy = V[r_py, j] - ccy
            ub = math.sqrt(dx * dx + dy * dy) + rr
            CW[_UB, j] = ub if ub < CW[_UB, j] else CW[_UB, j]
    for j in range(nl):
        CW[_UB, j] = CW[_UB, j] * (1.0 + _MARGIN)
    for k in range(n_chunks):
        ccx, ccy, rr = CV[kc + k, 0], CV[kc + k, 1], CV[kc + k, 2]
        searched = 0
        for j in range(nl):
            dx = V[r_px, j] - ccx
            dy = V[r_py, j] - ccy
            on = math.sqrt(dx * dx + dy * dy) - rr <= CW[_UB, j]
            CW[_ON, j] = 1.0 if on else 0.0
            searched += 1 if on else 0
        if searched == 0:
            continue  # no lane of the block searches this chunk
        i0 = k * size
        i1 = min(i0 + size, m)
        gx, gy = CV[g + max(i0 - 1, 0), 1], CV[g + max(i0 - 1, 0), 2]
        for j in range(nl):  # the left neighbour of the chunk's first point (+inf: none)
            dx = V[r_px, j] - gx
            dy = V[r_py, j] - gy
            CW[_PV2, j] = dx * dx + dy * dy if i0 > 0 else np.inf
        gx, gy = CV[g + i0, 1], CV[g + i0, 2]
        for j in range(nl):
            dx = V[r_px, j] - gx
            dy = V[r_py, j] - gy
            CW[_PV1, j] = dx * dx + dy * dy
        for i in range(i0 + 1, i1 + 1):  # grid point i - 1 between its neighbours
            gx, gy = CV[g + min(i, m - 1), 1], CV[g + min(i, m - 1), 2]
            idx = float(i - 1)
            end = i >= m  # past the last grid point: +inf
            for j in range(nl):
                dx = V[r_px, j] - gx
                dy = V[r_py, j] - gy
                cur = np.inf if end else dx * dx + dy * dy
                pv = CW[_PV1, j]
                v = pv if (pv <= CW[_PV2, j] and pv <= cur and CW[_ON, j] != 0.0) else np.inf
                _keep(CW, j, v, idx)
                CW[_PV2, j] = pv
                CW[_PV1, j] = cur


@njit(cache=True, inline="always", error_model="numpy")
def _lane_nearest(V, CW, CV, nl, r_px, r_py):
    """Steps 3-4: each candidate refined, the nearest point's time into CW row _BT."""
    cx, cy, dur = CV[0, 0], CV[0, 1], CV[0, 2]
    ax, ay = CV[1, 0], CV[1, 1]
    wx, wy = CV[2, 0], CV[2, 1]
    fx, fy = CV[3, 0], CV[3, 1]
    vx, vy = ax * wx, ay * wy  # amp * w, the velocity's factor
    kx, ky = (-ax) * wx * wx, (-ay) * wy * wy  # -amp * w * w, the acceleration's
    tol = 4e-16 * dur
    g = CV_HEAD
    m = int(CV[1, 2])  # grid points
    for j in range(nl):
        CW[_BOBJ, j] = np.inf
        CW[_BT, j] = 0.0
    for c in range(_K):
        live = 0
        for j in range(nl):
            ix = int(CW[_BI + c, j])
            CW[_NT, j] = CV[g + ix, 0]
            CW[_NLO, j] = CV[g + max(ix - 1, 0), 0]
            CW[_NHI, j] = CV[g + min(ix + 1, m - 1), 0]
            on = CW[_BV + c, j] < np.inf  # a local minimum, not the +inf padding
            CW[_NACT, j] = 1.0 if on else 0.0
            live += 1 if on else 0
        if live == 0:
            continue  # no lane of the block has a c-th local minimum
        for _ in range(_ITERS):
            live = 0
            for j in range(nl):
                t = CW[_NT, j]
                lo = CW[_NLO, j]
                hi = CW[_NHI, j]
                s0, c0 = sincos(t * wx + fx)
                s1, c1 = sincos(t * wy + fy)
                r0 = (cx + ax * s0) - V[r_px, j]
                r1 = (cy + ay * s1) - V[r_py, j]
                v0 = vx * c0
                v1 = vy * c1
                f = r0 * v0 + r1 * v1
                fp = (v0 * v0 + v1 * v1) + (r0 * (kx * s0) + r1 * (ky * s1))
                right = f > 0.0
                hi = t if right else hi
                lo = lo if right else t
                tn = t - f / fp
                ok = fp > 0.0 and tn >= lo and tn <= hi
                tnew = tn if ok else 0.5 * (lo + hi)
                tnew = t if f == 0.0 else tnew
                act = CW[_NACT, j] != 0.0
                more = act and not (abs(tnew - t) <= tol)
                CW[_NT, j] = tnew if act else t
                CW[_NLO, j] = lo if act else CW[_NLO, j]
                CW[_NHI, j] = hi if act else CW[_NHI, j]
                CW[_NACT, j] = 1.0 if more else 0.0
                live += 1 if more else 0
            if live == 0:
                break
        for j in range(nl):
            t = CW[_NT, j]
            s0 = sincos(t * wx + fx)[0]
            s1 = sincos(t * wy + fy)[0]
            e0 = (cx + ax * s0) - V[r_px, j]
            e1 = (cy + ay * s1) - V[r_py, j]
            obj = e0 * e0 + e1 * e1
            obj0 = CW[_BV + c, j]  # the grid point's value (+inf: no candidate)
            t0 = CV[g + int(CW[_BI + c, j]), 0]
            tt = t if obj <= obj0 else t0
            ob = obj if (obj <= obj0 or obj != obj) else obj0  # np.minimum
            ob = ob if obj0 < np.inf else np.inf
            better = ob < CW[_BOBJ, j]
            CW[_BOBJ, j] = ob if better else CW[_BOBJ, j]
            CW[_BT, j] = tt if better else CW[_BT, j]


@njit(cache=True, inline="always", error_model="numpy")
def _lane_sign(V, CW, CV, nl, r_px, r_py, r_eps):
    """Step 5: the signed distance at the nearest point into V row r_eps."""
    cx, cy = CV[0, 0], CV[0, 1]
    ax, ay = CV[1, 0], CV[1, 1]
    wx, wy = CV[2, 0], CV[2, 1]
    fx, fy = CV[3, 0], CV[3, 1]
    vx, vy = ax * wx, ay * wy  # amp * w, the velocity's factor
    kx, ky = (-ax) * wx * wx, (-ay) * wy * wy  # -amp * w * w, the acceleration's
    for j in range(nl):
        t = CW[_BT, j]
        s0, c0 = sincos(t * wx + fx)
        s1, c1 = sincos(t * wy + fy)
        o0 = V[r_px, j] - (cx + ax * s0)
        o1 = V[r_py, j] - (cy + ay * s1)
        dist = math.sqrt(o0 * o0 + o1 * o1)
        v0 = vx * c0
        v1 = vy * c1
        a0 = kx * s0
        a1 = ky * s1
        sp = math.sqrt(v0 * v0 + v1 * v1)
        ac = math.sqrt(a0 * a0 + a1 * a1)
        use_a = sp <= 1e-12 * (1.0 + ac)
        spd = sp if sp > 0.0 else 1.0
        acd = ac if ac > 0.0 else 1.0
        d0 = (a0 / acd) if use_a else (v0 / spd if sp > 0.0 else 0.0)
        d1 = (a1 / acd) if use_a else (v1 / spd if sp > 0.0 else 0.0)
        side = -d1 * o0 + d0 * o1
        V[r_eps, j] = -dist if side < 0.0 else dist


@njit(cache=True, inline="always")
def _at(t, CV):
    """Lissajous's p, v, a at time t (C library sin, cos)."""
    arg0 = t * CV[2, 0] + CV[3, 0]
    arg1 = t * CV[2, 1] + CV[3, 1]
    s0, c0 = math.sin(arg0), math.cos(arg0)
    s1, c1 = math.sin(arg1), math.cos(arg1)
    ax, ay, wx, wy = CV[1, 0], CV[1, 1], CV[2, 0], CV[2, 1]
    return (
        CV[0, 0] + ax * s0,
        CV[0, 1] + ay * s1,
        ax * wx * c0,
        ay * wy * c1,
        (-ax) * wx * wx * s0,
        (-ay) * wy * wy * s1,
    )


@njit(cache=True, error_model="numpy")
def _refine(t, lo, hi, px, py, CV):
    """ParametricCurve._refine for one candidate: t of a stationary point of |p(t) - q|^2 / 2."""
    tol = 4e-16 * CV[0, 2]
    for _ in range(_ITERS):
        p0, p1, v0, v1, a0, a1 = _at(t, CV)
        r0 = p0 - px
        r1 = p1 - py
        f = r0 * v0 + r1 * v1
        fp = (v0 * v0 + v1 * v1) + (r0 * a0 + r1 * a1)
        if f > 0.0:
            hi = t
        else:
            lo = t
        tn = t - f / fp
        t_new = tn if (fp > 0.0 and tn >= lo and tn <= hi) else 0.5 * (lo + hi)
        if f == 0.0:
            t_new = t
        done = abs(t_new - t) <= tol
        t = t_new
        if done:
            break
    return t


@njit(cache=True, error_model="numpy")
def scalar_distance(px, py, CV):
    """Lissajous._nearest for one point (px, py): the exact signed distance to the curve of CV
    (the steps of the module doc, with the C library's sin, cos and hypot)."""
    g = CV_HEAD
    m = int(CV[1, 2])  # grid points
    size = int(CV[2, 2])
    n_chunks = (m + size - 1) // size
    kc = g + m  # the chunks' rows
    ub = np.inf  # the farthest point of the nearest chunk's circle
    for k in range(n_chunks):
        u = math.hypot(px - CV[kc + k, 0], py - CV[kc + k, 1]) + CV[kc + k, 2]
        ub = u if u < ub else ub
    ub = ub * (1.0 + _MARGIN)
    b0 = b1 = b2 = b3 = np.inf
    i0 = i1 = i2 = i3 = 0
    for k in range(n_chunks):
        if math.hypot(px - CV[kc + k, 0], py - CV[kc + k, 1]) - CV[kc + k, 2] > ub:
            continue  # no point of this chunk can be the nearest
        lo = k * size
        hi = min(lo + size, m)
        prev2 = np.inf
        if lo > 0:
            dx = px - CV[g + lo - 1, 1]
            dy = py - CV[g + lo - 1, 2]
            prev2 = dx * dx + dy * dy
        dx = px - CV[g + lo, 1]
        dy = py - CV[g + lo, 2]
        prev = dx * dx + dy * dy
        for i in range(lo + 1, hi + 1):  # grid point i - 1 between its neighbours
            if i < m:
                dx = px - CV[g + i, 1]
                dy = py - CV[g + i, 2]
                cur = dx * dx + dy * dy
            else:
                cur = np.inf
            if prev <= prev2 and prev <= cur and prev < b3:  # a local minimum, among the 4 least
                ix = i - 1
                if prev < b0:
                    b0, b1, b2, b3, i0, i1, i2, i3 = prev, b0, b1, b2, ix, i0, i1, i2
                elif prev < b1:
                    b1, b2, b3, i1, i2, i3 = prev, b1, b2, ix, i1, i2
                elif prev < b2:
                    b2, b3, i2, i3 = prev, b2, ix, i2
                else:
                    b3, i3 = prev, ix
            prev2 = prev
            prev = cur
    best = np.inf
    tb = 0.0
    for c in range(_K):
        obj0 = b0 if c == 0 else (b1 if c == 1 else (b2 if c == 2 else b3))
        ix = i0 if c == 0 else (i1 if c == 1 else (i2 if c == 2 else i3))
        if not obj0 < np.inf:
            break  # ascending: no more local minima
        t0 = CV[g + ix, 0]
        t = _refine(t0, CV[g + max(ix - 1, 0), 0], CV[g + min(ix + 1, m - 1), 0], px, py, CV)
        p0, p1 = _at(t, CV)[:2]
        e0 = p0 - px
        e1 = p1 - py
        obj = e0 * e0 + e1 * e1
        tt = t if obj <= obj0 else t0
        ob = obj if (obj <= obj0 or obj != obj) else obj0
        if ob < best:
            best = ob
            tb = tt
    p0, p1, v0, v1, a0, a1 = _at(tb, CV)
    o0 = px - p0
    o1 = py - p1
    dist = math.hypot(o0, o1)
    sp = math.sqrt(v0 * v0 + v1 * v1)
    ac = math.sqrt(a0 * a0 + a1 * a1)
    if sp <= 1e-12 * (1.0 + ac):
        d0, d1 = a0 / (ac if ac > 0.0 else 1.0), a1 / (ac if ac > 0.0 else 1.0)
    elif sp > 0.0:
        d0, d1 = v0 / sp, v1 / sp
    else:
        d0, d1 = 0.0, 0.0
    side = -d1 * o0 + d0 * o1
    return -dist if side < 0.0 else dist


# A change in this file or a file its kernels call drops their numba cache (engine.notice).
_refresh_cache(globals(), _engine_sources("lissajous.py"))
