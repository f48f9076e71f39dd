"""The tables the compiled kernels read: a contour's pieces (LN, JN, AR), a Lissajous curve's
constants and search grid (CV) and a world's components (kind, offset, W), built from the numpy
model's own arrays so that both engines see the same numbers, bit for bit.
"""

from __future__ import annotations

import numpy as np

from contour_env.engine.lanes import (
    K_BIAS,
    K_DROP,
    K_FRICTION,
    K_LOE,
    K_PAPER,
    K_SIN,
    K_STEP,
    K_STUCK,
    K_TLD,
)
from contour_env.engine.lissajous import CV_CHUNK, CV_HEAD
from contour_env.model.contours import Lissajous, Polyline, _left, _unit
from contour_env.model.contours.base import _TWO_PI
from contour_env.model.world import (
    BiasTorque,
    Dropout,
    Friction,
    LossOfEffectiveness,
    NoFault,
    PaperFault,
    SinusoidDisturbance,
    StepDisturbance,
    StuckJoint,
    TorqueLimitDrop,
)

__all__ = ["contour_tables", "curve_table", "world_table", "col"]


def contour_tables(contour) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Pieces of a Polyline or Circle as the kernels' tables LN, JN, AR (kernel._signed_distance).

    Built with the same numpy expressions as ``contours._arc_nearest`` and
    ``Polyline._build_pieces`` so the stored end points are bit-identical. A Lissajous curve has
    no pieces (its table is :func:`curve_table`): LN and AR are empty, JN two rows of zeros
    (the lane kernel's sign step reads a row of it whatever the contour).
    """
    if isinstance(contour, Lissajous):
        return np.zeros((0, 7)), np.zeros((2, 4)), np.zeros((0, 17)), 0
    if isinstance(contour, Polyline):
        li, ai = contour._line_ids, contour._arc_ids
        ln = np.empty((li.size, 7))
        ln[:, 0:2] = contour._a[li]
        ln[:, 2:4] = contour._b[li]
        ln[:, 4:6] = contour._dir[li]
        ln[:, 6] = li
        c, r = contour._c[ai], contour._radius[ai]
        psi0, sweep, turn = contour._psi0[ai], contour._sweep[ai], contour._turn[ai]
        jn = np.concatenate([contour._junction_normal, contour._junction_point], axis=1)
        pieces = ai
    else:  # Circle: one arc; its ends are signed by the normal of the motion there.
        ln = np.empty((0, 7))
        c, r, psi0, sweep = contour._args()
        turn = np.array([contour.turn])
        ends = np.array([contour.phase, contour.phase + contour._sweep[0]])
        normals = _left(contour.turn * _left(_unit(ends)))
        pts = c + r[:, None] * _unit(ends)
        jn = np.concatenate([normals, pts], axis=1)
        pieces = np.array([0])
    ar = np.empty((c.shape[0], 17))
    ar[:, 0:2] = c
    ar[:, 2] = r
    ar[:, 3] = psi0
    ar[:, 4] = sweep
    ar[:, 5] = turn
    ar[:, 6:8] = c + r[:, None] * _unit(psi0)
    ar[:, 8:10] = c + r[:, None] * _unit(psi0 + sweep)
    ar[:, 10] = pieces
    # For the lane kernel's test of an arc's span: cos, sin of its start angle and of |sweep|,
    # whether it is a full turn (as contours._in_span), whether |sweep| > pi.
    span = np.abs(sweep)
    ar[:, 11], ar[:, 12] = np.cos(psi0), np.sin(psi0)
    ar[:, 13], ar[:, 14] = np.cos(span), np.sin(span)
    ar[:, 15] = span >= 2.0 * np.pi * (1.0 - 1e-12)
    ar[:, 16] = span > np.pi
    return (
        np.ascontiguousarray(ln),
        np.ascontiguousarray(jn),
        np.ascontiguousarray(ar),
        int(ln.shape[0]),
    )


def curve_table(contour) -> np.ndarray:
    """A Lissajous curve as the kernels' table CV (its layout: ``engine.lissajous.CV_HEAD``): its
    centre and duration, amplitude, angular frequency ``2 pi freq`` (the model's expression)
    and phase, the model's own search grid ``_grid``, ``_grid_p`` (the points numpy's exact
    distance starts from), and per chunk of ``CV_CHUNK`` grid points a circle that holds the
    curve over the chunk's Newton brackets (from the grid point before the chunk to the one
    after it): centred on the bounding box of those grid points, its radius the farthest of
    them plus the curve's largest distance from its chords, ``dt^2 / 8 max |a|``, with a
    margin. Any other contour: an empty (0, 3) table."""
    if not isinstance(contour, Lissajous):
        return np.zeros((0, 3))
    w = _TWO_PI * contour.freq
    grid, gp = contour._grid, contour._grid_p
    m = grid.shape[0]
    n_chunks = -(-m // CV_CHUNK)
    cv = np.zeros((CV_HEAD + m + n_chunks, 3))
    cv[0] = contour.center[0], contour.center[1], contour.duration_s
    cv[1] = contour.amplitude[0], contour.amplitude[1], m
    cv[2] = w[0], w[1], CV_CHUNK
    cv[3, 0:2] = contour.phase
    cv[CV_HEAD : CV_HEAD + m, 0] = grid
    cv[CV_HEAD : CV_HEAD + m, 1:3] = gp
    a_max = float(np.hypot(*(contour.amplitude * w * w)))
    sag = float(np.max(np.diff(grid))) ** 2 / 8.0 * a_max
    for k in range(n_chunks):
        pts = gp[max(k * CV_CHUNK - 1, 0) : min((k + 1) * CV_CHUNK, m - 1) + 1]
        c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        r = float(np.max(np.hypot(*(pts - c).T))) + sag
        cv[CV_HEAD + m + k] = c[0], c[1], r * (1.0 + 1e-9) + 1e-12
    return cv


def col(x, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (n,))


def _fault_head(p, n: int) -> list:
    return [p.onset_s, p.sigma_per_s, col(p._mask[0], n), col(p._mask[1], n)]


# Each component's kind and the columns of its row in W (numpy's arrays, in the kernels' order).
_ROWS = {
    Friction: lambda p, n: (
        K_FRICTION,
        [p.viscous_nm_s[:, 0], p.viscous_nm_s[:, 1], p.coulomb_nm[:, 0], p.coulomb_nm[:, 1],
         col(p._inv_veps, n)],
    ),
    SinusoidDisturbance: lambda p, n: (
        K_SIN,
        [p._omega[:, 0], p._omega[:, 1], p.phase_rad[:, 0], p.phase_rad[:, 1],
         p.amplitude_nm[:, 0], p.amplitude_nm[:, 1]],
    ),
    StepDisturbance: lambda p, n: (K_STEP, [p.onset_s, p.magnitude_nm[:, 0], p.magnitude_nm[:, 1]]),
    PaperFault: lambda p, n: (K_PAPER, [p.onset_s, p.sigma_per_s, p.scale]),
    LossOfEffectiveness: lambda p, n: (K_LOE, _fault_head(p, n) + [p.rho]),
    BiasTorque: lambda p, n: (K_BIAS, _fault_head(p, n) + [p.bias_nm[:, 0], p.bias_nm[:, 1]]),
    # The S row of a stuck joint: recorded, tau(2).
    StuckJoint: lambda p, n: (K_STUCK, _fault_head(p, n) + [col(0.0, n)]),
    TorqueLimitDrop: lambda p, n: (K_TLD, _fault_head(p, n) + [p.cap_nm[:, 0], p.cap_nm[:, 1]]),
    Dropout: lambda p, n: (K_DROP, _fault_head(p, n) + [p._inv_period, p.duty, p.phase]),
}  # fmt: skip


def world_table(world, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kind (C,), offset (C,), W (N, width)) for World.external's components, in its order."""
    kinds: list[int] = []
    cols: list[np.ndarray] = []
    parts = [] if world.friction is None else [world.friction]
    parts.extend(world.disturbances.items)
    parts.extend(world.faults.items)
    for p in parts:
        if isinstance(p, NoFault):
            continue
        row = next((f for t, f in _ROWS.items() if isinstance(p, t)), None)
        if row is None:
            raise NotImplementedError(
                f"FastBatchSim does not support the world component {type(p).__name__}; "
                "use contour_env.engine.numpy_sim.BatchSim"
            )
        kind, c = row(p, n)
        # Every row gets at least 3 slots so the stuck-joint state (S) fits at the offset.
        while len(c) < 3:
            c.append(col(0.0, n))
        kinds.append(kind)
        cols.append(np.stack([col(x, n) for x in c], axis=1))
    off = np.cumsum([0] + [x.shape[1] for x in cols])[:-1].astype(np.int64)
    w = np.concatenate(cols, axis=1) if cols else np.zeros((n, 1))
    return np.array(kinds, dtype=np.int64), off, np.ascontiguousarray(w)
