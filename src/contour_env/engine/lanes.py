"""The lane kernel of :class:`contour_env.engine.compiled.FastBatchSim`: episodes side by side in
SIMD.

The scalar kernel (:func:`contour_env.engine.kernel._episode`) runs one episode at a time with
its state in registers; two thirds of its time went to C-library calls (sin/cos, tanh, pow),
which also keep the compiler from vectorising anything. Here a block of episodes advances tick
by tick: the state lives in one array per variable (structure of arrays), and every stage of a
tick (sensor, control law, actuator, forward kinematics, distance to each straight piece and
arc, metrics, the four RK4 stages with every world component) is a loop over the episodes of
the block with no calls and no branches on the episode (selects only), the elementary functions
coming from :mod:`contour_env.engine.fastmath`. LLVM turns these loops into AVX2/AVX-512 code.
Branches on the scenario's structure (component kinds, controller options, which parts of the
sensor chain are on) sit outside the loops: they are the same for every episode.

Same operations in the same order as the scalar kernel; the results differ only where
:mod:`contour_env.engine.fastmath` rounds differently from the C library (<= 3 ulp), where
``sqrt(x*x + y*y)`` stands for ``hypot``, and in whether a point within an ulp of an arc's end
counts as on the arc (a sign test of two cross products instead of ``atan2`` and ``mod 2 pi``;
both distances agree there). ``tests/test_lanes.py`` checks lanes against the numpy engine and
the scalar kernel to the tolerances of the scalar kernel against numpy (tests/test_fast.py).

The sensor (Sensor.measure): the state ``delay`` ticks ago from the Sensor's own ring array,
plus ``std * noise`` from the Sensor's own chunk of normals (the caller refills it between
calls, as Sensor.measure does), q rounded to the encoder grid, and the drive's velocity
estimate (the filtered backward difference of the measured angle) when it is on; the metrics
take the true angles.

A Lissajous contour has no pieces: its distance is numpy's grid search and Newton
refinement (:func:`contour_env.engine.lissajous.lane_distance`, one call a tick), loops over
the episodes too, each Newton loop run until no episode of the block still iterates.

Used by ``FastBatchSim`` for every supported scenario and batch size (one episode runs as fast
as on the scalar kernel, and a batch then equals its episodes run one by one, bit for bit),
with or without recorded trajectories.

A block of 2 or more episodes runs on whole vectors of 8 lanes. LLVM's loops take 8 lanes at a
time (AVX-512) and the rest one at a time, and from 3 lanes on that rest costs more than a
whole vector (``eval/benchmark.py --block-sweep``: a block of 4 ran at 1.4 M episode-ticks/s,
3.0-3.5 M on a vector of 8). The extra lanes start as copies of lane 0, take lane 0's
measurements (the sensor's ring and noise are the block's own episodes'), and are never
stored, so they change nothing: each episode's bits are those it has alone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import get_num_threads, njit, prange

from contour_env.engine.fastmath import expm1 as _expm1
from contour_env.engine.fastmath import fma, powpos, sincos, tanh
from contour_env.engine.lissajous import CW_ROWS, lane_distance
from contour_env.engine.notice import engine_sources as _engine_sources
from contour_env.engine.notice import refresh_cache as _refresh_cache

__all__ = ["BLOCK", "run_lanes"]

#: Episodes per block (one block per thread at a time), and the row stride of the block's
#: array (``_block``'s ``V``). A short row keeps a small block's variables in few pages and L1
#: sets: with rows of 256 lanes (2 kB apart) one call of 5 ticks on a block of 8 episodes took
#: about 10 us, with rows of 32 about 7 us (the training mix's blocks of 8), and calls of 50
#: ticks on 50 or 1024 episodes took 12 % less (docs/speed.md, "The block's row stride").
BLOCK = 32

# World component kinds, controller kinds, boundary layers: the tables both kernels read
# (contour_env.engine.compiled imports them from here).
K_FRICTION, K_SIN, K_STEP, K_PAPER, K_LOE, K_BIAS, K_STUCK, K_TLD, K_DROP = range(9)
C_PID, C_SMC = 0, 1
B_SGN, B_SAT, B_TANH = 0, 1, 2

# No nnan/ninf: divergence is detected with isfinite. No reassoc: same rounding order.
_FM = False

# Rows of the block array V (see _block): one per per-episode variable.
(_Q0, _Q1, _V0, _V1, _Z0, _Z1, _Y0, _Y1, _LT0, _LT1,
 _PA, _PB, _PD, _PG1, _PG2, _CA, _CB, _CD, _CG1, _CG2,
 _G_0, _G_1, _G_2, _G_3, _G_4, _G_5, _KPC, _KDC, _LIM0, _LIM1, _AL0, _AL1, _R0, _R1,
 _E2_0, _E2_1, _EPS2, _EMAX, _TA2_0, _TA2_1, _TV0, _TV1, _DIV,
 _E0, _E1, _EPS, _UB0, _UB1, _TC0, _TC1, _TAU0, _TAU1, _P0, _P1, _SL0, _SL1, _CEP,
 _SN1, _CS1, _SN12, _CS12, _BEST, _BCOL, _BFEAT, _BEX, _BEY,
 _NQ0, _NQ1, _NV0, _NV1, _SX0, _SX1, _SW0, _SW1, _F0, _F1,
 ) = range(76)  # fmt: skip
_ACC = 76  # acc[stage, joint]: 8 rows
_WST = 84  # w2, w3, w4 per joint: 6 rows
# The sensor: measured q0 q1 dq0 dq1 (4 rows), noise std (4), quantum (2) and its mask (2),
# delay, velocity estimate: previous measured angle (2), filter output (2) and gain (2).
_QM0, _STD, _QS, _QK, _DLY, _QP, _VE, _VA = 90, 94, 98, 100, 102, 103, 105, 107
# The true forward kinematics for the metrics (sin q1, cos q1, sin q12, cos q12), the distance
# so far, the radius to the best arc, the saturated-tick count.
_FS1, _FC1, _FS12, _FC12, _DIST, _BRHO, _SAT = 109, 110, 111, 112, 113, 114, 115
# The env's sums over an agent step (RW, when acc0 >= 0): |eps| and |e1| + |e2| of the ticks
# from the call's tick acc0 on, and tau1^2, tau2^2 of every tick.
_AW = 116
# The control law's powers and switching term (see the sliding-mode branch of _block):
# |e|^(alpha/beta), |e|^eta, max(|e|, delta)^(eta - 1) and |s|^mu per joint, the boundary layer.
_PWA, _PWE, _PWW, _PWM, _BL = 120, 122, 124, 126, 128
_NV = 130


@njit(cache=True, inline="always")
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


@njit(cache=True, inline="always")
def _clip(x, lo, hi):
    y = lo if x < lo else x
    return hi if y > hi else y


@njit(cache=True, inline="always")
def _abs_pow_rows(V, nl, dst, src, ref, half, p):
    """``V[dst, j] = |V[src, j] - ref| ** p`` for the block's episodes: ``sqrt`` where ``half``
    (p = 0.5), else :func:`powpos`, in a loop each, so that the side not taken is not computed
    (a select in one loop would compute both for every episode)."""
    if half:
        for j in range(nl):
            V[dst, j] = math.sqrt(abs(V[src, j] - ref))
    else:
        for j in range(nl):
            V[dst, j] = powpos(abs(V[src, j] - ref), p)


@njit(cache=True, inline="always")
def controller_constants(cin, cfl):
    """The controller's flags and constants from the packed ``cin`` (ints) and ``cfl`` (floats)
    (:mod:`contour_env.engine.compiled` packs them), unpacked in one place for both kernels: kind,
    adaptive, contour, boundary, ab_half, eta_half, mu_half, ab_ge1, eta_ge1, then ab, ab1, eta,
    eta1, mu, delta, phi, k_bound, xi, leak, k_max, cdt, cl1, cl2."""
    return (
        cin[0], cin[1] != 0, cin[2] != 0, cin[3], cin[4] != 0, cin[5] != 0, cin[6] != 0,
        cin[7] != 0, cin[8] != 0,
        cfl[0], cfl[1], cfl[2], cfl[3], cfl[4], cfl[5], cfl[6],
        cfl[7], cfl[8], cfl[9], cfl[10], cfl[11], cfl[12], cfl[13],
    )  # fmt: skip


# noqa: C901 below: one function, so that numba sees every stage's loop and vectorises it whole.
@njit(cache=True, fastmath=_FM, error_model="numpy")
def _block(lo, hi, n_steps, k0, count0, wr0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind,  # noqa: C901
           off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha, has_lag,
           REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV, SAT, DIV, LAST,
           rec, RQ, RE, RT, RP, RF, RW, acc0):  # fmt: skip
    nr = hi - lo  # the block's episodes
    # Its lanes: nr rounded up to whole vectors of 8 from 2 episodes on, the extra lanes copies
    # of lane 0 (see the module docstring). Loops that read or write the caller's arrays run
    # over the nr episodes, every other over the nl lanes.
    nl = nr if nr < 2 else 8 * -(-nr // 8)
    # One array for every per-episode variable of the block: a compile-time row stride, so
    # the vectoriser needs no run-time alias checks between them.
    V = np.empty((_NV, BLOCK))  # no memset: a tick-by-tick caller pays for none of it
    for c in range(_E0, _CEP + 1):  # the signals LAST reports (kept by torque override)
        for j in range(nl):
            V[c, j] = 0.0
    for j in range(nr):
        i = lo + j
        for c in range(8):
            V[_Q0 + c, j] = X[i, c]  # q0 q1 v0 v1 z0 z1 y0 y1
        V[_LT0, j] = LT[i, 0]
        V[_LT1, j] = LT[i, 1]
        for c in range(10):
            V[_PA + c, j] = PP[i, c]  # pa pb pd pg1 pg2 ca cb cd cg1 cg2
        for c in range(8):
            V[_G_0 + c, j] = G[i, c]  # g_0 .. g_5 kpc kdc
        V[_LIM0, j] = lim[i, 0]
        V[_LIM1, j] = lim[i, 1]
        V[_AL0, j] = alpha[i, 0]
        V[_AL1, j] = alpha[i, 1]
        V[_R0, j] = R[i, 0]
        V[_R1, j] = R[i, 1]
        V[_E2_0, j] = E2[i, 0]
        V[_E2_1, j] = E2[i, 1]
        V[_EPS2, j] = EPS2[i]
        V[_EMAX, j] = EMAX[i]
        V[_TA2_0, j] = TAU2[i, 0]
        V[_TA2_1, j] = TAU2[i, 1]
        V[_TV0, j] = TV[i, 0]
        V[_TV1, j] = TV[i, 1]
        V[_DIV, j] = 1.0 if DIV[i] else 0.0
        V[_SAT, j] = SAT[i]
        for c in range(4):
            V[_AW + c, j] = RW[i, c] if acc0 >= 0 else 0.0
    n_delay = cin[9]
    has_quant = cin[10] != 0
    noisy = cin[11] != 0
    fd = cin[12] != 0
    ideal = n_delay == 0 and not has_quant and not noisy  # the measured q is the true q
    nring = ring.shape[0]
    for j in range(nr):
        i = lo + j
        V[_DLY, j] = delay[i] if n_delay > 0 else 0
        for c in range(4):
            V[_STD + c, j] = std[i, c] if noisy else 0.0
        for c in range(2):
            V[_QS + c, j] = quant[i, c]
            V[_QK + c, j] = quant[i, 2 + c]
            V[_QP + c, j] = qprev[i, c] if fd else 0.0
            V[_VE + c, j] = vest[i, c] if fd else 0.0
            V[_VA + c, j] = valpha[i, c] if fd else 0.0
    n_arcs = AR.shape[0]
    curve = CV.shape[0] > 0  # a Lissajous contour (engine.lissajous): no LN, AR pieces
    CW = np.empty((CW_ROWS, BLOCK))  # its scratch
    width = W.shape[1]
    WT = np.empty((width, nl))
    ST = np.empty((width, nl))
    for c in range(width):
        for j in range(nr):
            WT[c, j] = W[lo + j, c]
            ST[c, j] = S[lo + j, c]
    for j in range(nr, nl):  # the extra lanes: copies of lane 0 (their results are dropped)
        for c in range(_NV):
            V[c, j] = V[c, 0]
        for c in range(width):
            WT[c, j] = WT[c, 0]
            ST[c, j] = ST[c, 0]
    nc = kind.shape[0]
    TT = np.zeros((max(nc, 1), 3, 2, nl))
    # Earliest fault onset of the block per component: before it no episode's fault acts.
    ONSET = np.full(max(nc, 1), -np.inf)
    for c in range(nc):
        if kind[c] >= K_PAPER:
            m = np.inf
            for j in range(nl):
                m = WT[off[c], j] if WT[off[c], j] < m else m
            ONSET[c] = m

    (ckind, adaptive, contour, boundary, ab_half, eta_half, mu_half, ab_ge1, eta_ge1,
     ab, ab1, eta, eta1, mu, delta, phi, k_bound, xi, leak, k_max, cdt, cl1, cl2,
     ) = controller_constants(cin, cfl)  # fmt: skip
    h = dt / substeps
    hh2 = 0.5 * h
    h6 = h / 6.0

    for kk in range(n_steps):
        k = k0 + kk
        t = k * dt
        qd0, qd1 = REF[k, 0], REF[k, 1]
        dqd0, dqd1 = REF[k, 2], REF[k, 3]
        dd0, dd1 = REF[k, 4], REF[k, 5]
        rn0, rn1 = REF[k, 8], REF[k, 9]
        # -------------------------------------------------------------- sensor
        # Sensor.measure: the state delay ticks ago (a ring of the last kmax + 1 states in
        # the Sensor's own array), + std * noise, q to the encoder grid, the velocity estimate.
        if n_delay > 0:
            ws = (wr0 + kk) % nring
            for j in range(nr):
                for c in range(4):
                    ring[ws, lo + j, c] = V[_Q0 + c, j]
            for j in range(nr):
                slot = (ws - int(V[_DLY, j])) % nring
                for c in range(4):
                    V[_QM0 + c, j] = ring[slot, lo + j, c]
        else:
            for j in range(nl):
                for c in range(4):
                    V[_QM0 + c, j] = V[_Q0 + c, j]
        if noisy:
            pk = pos0 + kk
            for j in range(nr):
                for c in range(4):
                    V[_QM0 + c, j] = V[_QM0 + c, j] + V[_STD + c, j] * noise[pk, lo + j, c]
        if n_delay > 0 or noisy:  # the extra lanes' measurements: lane 0's
            for j in range(nr, nl):
                for c in range(4):
                    V[_QM0 + c, j] = V[_QM0 + c, 0]
        if has_quant:
            for j in range(nl):
                for c in range(2):
                    qq = V[_QS + c, j] * np.rint(V[_QM0 + c, j] / V[_QS + c, j])
                    V[_QM0 + c, j] = qq if V[_QK + c, j] != 0.0 else V[_QM0 + c, j]
        if fd:
            for j in range(nl):
                for c in range(2):
                    raw = (V[_QM0 + c, j] - V[_QP + c, j]) / dt
                    ve = V[_VE + c, j] + V[_VA + c, j] * (raw - V[_VE + c, j])
                    V[_QP + c, j] = V[_QM0 + c, j]
                    V[_VE + c, j] = ve
                    V[_QM0 + 2 + c, j] = ve
        # -------------------------------------------------------------- kinematics
        for j in range(nl):
            s_, c_ = sincos(V[_QM0, j])
            V[_SN1, j] = s_
            V[_CS1, j] = c_
            s_, c_ = sincos(V[_QM0, j] + V[_QM0 + 1, j])
            V[_SN12, j] = s_
            V[_CS12, j] = c_
        if ideal:
            for j in range(nl):
                V[_FS1, j] = V[_SN1, j]
                V[_FC1, j] = V[_CS1, j]
                V[_FS12, j] = V[_SN12, j]
                V[_FC12, j] = V[_CS12, j]
        else:  # the metrics take the true angles
            for j in range(nl):
                s_, c_ = sincos(V[_Q0, j])
                V[_FS1, j] = s_
                V[_FC1, j] = c_
                s_, c_ = sincos(V[_Q0, j] + V[_Q1, j])
                V[_FS12, j] = s_
                V[_FC12, j] = c_
        # -------------------------------------------------------------- base controller
        if mode == 2:
            for j in range(nl):
                V[_UB0, j] = 0.0
                V[_UB1, j] = 0.0
                V[_TC0, j] = V[_R0, j]
                V[_TC1, j] = V[_R1, j]
        elif ckind == C_PID:
            for j in range(nl):
                ce0 = V[_QM0, j] - qd0
                ce1 = V[_QM0 + 1, j] - qd1
                cde0 = V[_QM0 + 2, j] - dqd0
                cde1 = V[_QM0 + 3, j] - dqd1
                u0 = -(V[_G_0, j] * ce0 + V[_G_2, j] * V[_Z0, j] + V[_G_4, j] * cde0)
                u1 = -(V[_G_1, j] * ce1 + V[_G_3, j] * V[_Z1, j] + V[_G_5, j] * cde1)
                V[_Z0, j] = V[_Z0, j] + cdt * ce0
                V[_Z1, j] = V[_Z1, j] + cdt * ce1
                V[_SL0, j] = ce0
                V[_SL1, j] = ce1
                V[_UB0, j] = u0
                V[_UB1, j] = u1
        else:
            # The powers of the law. A select on a flag inside the loop would compute both of
            # its sides for every episode, so each flag picks its loop here instead (the same
            # values, bit for bit: a power is stored and read back as it was computed).
            for c in range(2):
                qdc = qd0 if c == 0 else qd1
                _abs_pow_rows(V, nl, _PWA + c, _QM0 + c, qdc, ab_half, ab)
                _abs_pow_rows(V, nl, _PWE + c, _QM0 + c, qdc, eta_half, eta)
                # expo >= 1: |e| itself; else regularised below delta (one path, selects),
                # then its power eta - 1.
                for j in range(nl):
                    ae = abs(V[_QM0 + c, j] - qdc)
                    V[_PWW + c, j] = ae if (eta_ge1 or ae >= delta or ae != ae) else delta
                if eta_half and not eta_ge1:  # x ** -0.5
                    for j in range(nl):
                        V[_PWW + c, j] = 1.0 / math.sqrt(V[_PWW + c, j])
                else:
                    for j in range(nl):
                        V[_PWW + c, j] = powpos(V[_PWW + c, j], eta1)
            # The sliding variables, then the switching term's power and boundary layer.
            for j in range(nl):
                ce0 = V[_QM0, j] - qd0
                ce1 = V[_QM0 + 1, j] - qd1
                sg0 = _sign(ce0)
                sg1 = _sign(ce1)
                s_0 = (V[_QM0 + 2, j] - dqd0) + V[_G_0, j] * (V[_PWA, j] * sg0)
                s_0 = s_0 + V[_G_2, j] * (V[_PWE, j] * sg0)
                s_1 = (V[_QM0 + 3, j] - dqd1) + V[_G_1, j] * (V[_PWA + 1, j] * sg1)
                s_1 = s_1 + V[_G_3, j] * (V[_PWE + 1, j] * sg1)
                V[_SL0, j] = s_0
                V[_SL1, j] = s_1
            for c in range(2):
                _abs_pow_rows(V, nl, _PWM + c, _SL0 + c, 0.0, mu_half, mu)  # |s - 0| = |s|
                if boundary == B_TANH:
                    for j in range(nl):
                        V[_BL + c, j] = tanh(V[_SL0 + c, j] / phi)
                elif boundary == B_SGN:
                    for j in range(nl):
                        V[_BL + c, j] = _sign(V[_SL0 + c, j])
                else:
                    for j in range(nl):
                        V[_BL + c, j] = _clip(V[_SL0 + c, j] / phi, -1.0, 1.0)
            for j in range(nl):
                qm0 = V[_QM0, j]
                qm1 = V[_QM0 + 1, j]
                dm0 = V[_QM0 + 2, j]
                dm1 = V[_QM0 + 3, j]
                ce0 = qm0 - qd0
                ce1 = qm1 - qd1
                cde0 = dm0 - dqd0
                cde1 = dm1 - dqd1
                s_0 = V[_SL0, j]
                s_1 = V[_SL1, j]
                sq2, cq2 = sincos(qm1)
                m11 = V[_CA, j] + 2.0 * V[_CB, j] * cq2
                m12 = V[_CD, j] + V[_CB, j] * cq2
                m22 = V[_CD, j]
                hh = V[_CB, j] * sq2
                co00 = -hh * dm1
                co01 = -hh * (dm0 + dm1)
                co10 = hh * dm0
                gr0 = V[_CG1, j] * V[_CS1, j] + V[_CG2, j] * V[_CS12, j]
                gr1 = V[_CG2, j] * V[_CS12, j]
                ae0 = abs(ce0)
                ae1 = abs(ce1)
                # expo >= 1: |e| itself; else regularised below delta (one path, selects).
                x0 = ae0 if (ab_ge1 or ae0 >= delta or ae0 != ae0) else delta
                x1 = ae1 if (ab_ge1 or ae1 >= delta or ae1 != ae1) else delta
                dp0 = ab * powpos(x0, ab1) * cde0
                dp1 = ab * powpos(x1, ab1) * cde1
                ac0 = dd0 - V[_G_0, j] * dp0
                ac1 = dd1 - V[_G_1, j] * dp1
                dp0 = eta * V[_PWW, j] * cde0
                dp1 = eta * V[_PWW + 1, j] * cde1
                ac0 = ac0 - V[_G_2, j] * dp0
                ac1 = ac1 - V[_G_3, j] * dp1
                kz0 = abs(V[_Z0, j])
                kz1 = abs(V[_Z1, j])
                kn = kz0 if kz0 >= kz1 else kz1
                kn = kz0 + kz1 if (kz0 != kz0 or kz1 != kz1) else kn
                kn = kn if adaptive else k_bound
                kk0 = kn + V[_G_4, j]
                kk1 = kn + V[_G_5, j]
                as0 = abs(s_0)
                as1 = abs(s_1)
                sw0_ = s_0 * as0 + V[_BL, j] * V[_PWM, j]
                sw1_ = s_1 * as1 + V[_BL + 1, j] * V[_PWM + 1, j]
                sd0 = s_0 - dm0
                sd1 = s_1 - dm1
                kw0 = kk0 * sw0_
                kw1 = kk1 * sw1_
                u0 = ((m11 * ac0 + m12 * ac1) - (co00 * sd0 + co01 * sd1) + gr0 + V[_Z0, j]) - (
                    m11 * kw0 + m12 * kw1
                )
                u1 = ((m12 * ac0 + m22 * ac1) - (co10 * sd0 + 0.0 * sd1) + gr1 + V[_Z1, j]) - (
                    m12 * kw0 + m22 * kw1
                )
                j00 = -cl1 * V[_SN1, j] - cl2 * V[_SN12, j]
                j01 = -cl2 * V[_SN12, j]
                j10 = cl1 * V[_CS1, j] + cl2 * V[_CS12, j]
                j11 = cl2 * V[_CS12, j]
                cn0 = rn0 * j00 + rn1 * j10
                cn1 = rn0 * j01 + rn1 * j11
                ceps = cn0 * ce0 + cn1 * ce1
                deps = cn0 * cde0 + cn1 * cde1
                uc = V[_KPC, j] * ceps + V[_KDC, j] * deps
                u0 = u0 + -uc * cn0 if contour else u0
                u1 = u1 + -uc * cn1 if contour else u1
                ceps = ceps if contour else 0.0
                swap = abs(m12) > abs(m11)
                # rows swapped: pivot m12
                l_a = m11 * (1.0 / m12)
                u22a = m12 - l_a * m22
                iu11a = 1.0 / m12
                iu22a = 1.0 / u22a
                x10a = 1.0 * iu22a
                x00a = fma(-m22, x10a, 0.0) * iu11a
                x11a = -l_a * iu22a
                x01a = fma(-m22, x11a, 1.0) * iu11a
                l_b = m12 * (1.0 / m11)
                u22b = m22 - l_b * m12
                iu11b = 1.0 / m11
                iu22b = 1.0 / u22b
                x10b = -l_b * iu22b
                x00b = fma(-m12, x10b, 1.0) * iu11b
                x11b = 1.0 * iu22b
                x01b = (0.0 - m12 * x11b) * iu11b
                x00 = x00a if swap else x00b
                x01 = x01a if swap else x01b
                x10 = x10a if swap else x10b
                x11 = x11a if swap else x11b
                mv0 = x00 * s_0 + x10 * s_1
                mv1 = x01 * s_0 + x11 * s_1
                dk0 = -xi * mv0 - leak * V[_Z0, j]
                dk1 = -xi * mv1 - leak * V[_Z1, j]
                nz0 = _clip(V[_Z0, j] + cdt * dk0, -k_max, k_max)
                nz1 = _clip(V[_Z1, j] + cdt * dk1, -k_max, k_max)
                V[_Z0, j] = nz0 if adaptive else V[_Z0, j]
                V[_Z1, j] = nz1 if adaptive else V[_Z1, j]
                V[_CEP, j] = ceps
                V[_UB0, j] = u0
                V[_UB1, j] = u1
        if mode == 1:
            for j in range(nl):
                V[_TC0, j] = V[_UB0, j] + V[_R0, j]
                V[_TC1, j] = V[_UB1, j] + V[_R1, j]
        elif mode == 3:  # the residual on the saturated base command
            for j in range(nl):
                V[_TC0, j] = _clip(V[_UB0, j], -V[_LIM0, j], V[_LIM0, j]) + V[_R0, j]
                V[_TC1, j] = _clip(V[_UB1, j], -V[_LIM1, j], V[_LIM1, j]) + V[_R1, j]
        elif mode == 0:
            for j in range(nl):
                V[_TC0, j] = V[_UB0, j]
                V[_TC1, j] = V[_UB1, j]
        # -------------------------------------------------------------- actuator, metrics
        tv_on = count0 + kk > 0
        for j in range(nl):
            sat = abs(V[_TC0, j]) >= V[_LIM0, j] or abs(V[_TC1, j]) >= V[_LIM1, j]
            V[_SAT, j] = V[_SAT, j] + 1.0 if sat else V[_SAT, j]
            u0 = _clip(V[_TC0, j], -V[_LIM0, j], V[_LIM0, j])
            u1 = _clip(V[_TC1, j], -V[_LIM1, j], V[_LIM1, j])
            ly0 = V[_Y0, j] + V[_AL0, j] * (u0 - V[_Y0, j])
            ly1 = V[_Y1, j] + V[_AL1, j] * (u1 - V[_Y1, j])
            V[_Y0, j] = ly0 if has_lag else V[_Y0, j]
            V[_Y1, j] = ly1 if has_lag else V[_Y1, j]
            u0 = ly0 if has_lag else u0
            u1 = ly1 if has_lag else u1
            V[_TAU0, j] = u0
            V[_TAU1, j] = u1
            a0 = V[_Q0, j] - qd0
            a1 = V[_Q1, j] - qd1
            V[_E0, j] = a0
            V[_E1, j] = a1
            V[_P0, j] = L1 * V[_FC1, j] + L2 * V[_FC12, j]
            V[_P1, j] = L1 * V[_FS1, j] + L2 * V[_FS12, j]
            V[_E2_0, j] = V[_E2_0, j] + a0 * a0
            V[_E2_1, j] = V[_E2_1, j] + a1 * a1
            V[_TA2_0, j] = V[_TA2_0, j] + u0 * u0
            V[_TA2_1, j] = V[_TA2_1, j] + u1 * u1
            d0 = abs(u0 - V[_LT0, j])
            d1 = abs(u1 - V[_LT1, j])
            V[_TV0, j] = V[_TV0, j] + d0 if tv_on else V[_TV0, j]
            V[_TV1, j] = V[_TV1, j] + d1 if tv_on else V[_TV1, j]
            V[_LT0, j] = u0
            V[_LT1, j] = u1
            V[_BEST, j] = np.inf
            V[_BCOL, j] = -1
            V[_BFEAT, j] = 0
            V[_BEX, j] = 0.0
            V[_BEY, j] = 0.0
        # -------------------------------------------------------------- contour distance
        if curve:  # the signed distance to the Lissajous curve, into V[_EPS] (a call)
            lane_distance(V, CW, CV, nl, _P0, _P1, _EPS)
        for m in range(n_lines):
            ax = LN[m, 0]
            ay = LN[m, 1]
            dx = LN[m, 2] - ax
            dy = LN[m, 3] - ay
            l2 = dx * dx + dy * dy
            for j in range(nl):
                s = ((V[_P0, j] - ax) * dx + (V[_P1, j] - ay) * dy) / l2
                u = _clip(s, 0.0, 1.0)
                ex = V[_P0, j] - (ax + u * dx)
                ey = V[_P1, j] - (ay + u * dy)
                d2 = ex * ex + ey * ey
                better = d2 < V[_BEST, j]
                ft = 1 if s <= 0.0 else (2 if s >= 1.0 else 0)
                V[_BEST, j] = d2 if better else V[_BEST, j]
                V[_BCOL, j] = m if better else V[_BCOL, j]
                V[_BFEAT, j] = ft if better else V[_BFEAT, j]
                V[_BEX, j] = ex if better else V[_BEX, j]
                V[_BEY, j] = ey if better else V[_BEY, j]
        for j in range(nl):
            d_ = math.sqrt(V[_BEX, j] * V[_BEX, j] + V[_BEY, j] * V[_BEY, j])
            V[_DIST, j] = d_ if V[_BCOL, j] >= 0 else np.inf
            V[_BRHO, j] = 0.0
        # Circular arcs (rounded corners, circles). Whether the tip's direction from the centre
        # lies within the arc is decided by the signs of two cross products in the frame of the
        # arc's start (no atan2 and mod 2 pi): the same answer as contours._in_span except
        # within an ulp of the arc's ends, where both candidate distances agree.
        for m in range(n_arcs):
            cx = AR[m, 0]
            cy = AR[m, 1]
            r = AR[m, 2]
            sgn = -1.0 if AR[m, 4] < 0 else 1.0
            c0, s0, ce, se = AR[m, 11], AR[m, 12], AR[m, 13], AR[m, 14]
            full = AR[m, 15] != 0.0
            big = AR[m, 16] != 0.0  # |sweep| > pi
            for j in range(nl):
                px = V[_P0, j]
                py = V[_P1, j]
                rx = px - cx
                ry = py - cy
                rho = math.sqrt(rx * rx + ry * ry)
                xa = rx * c0 + ry * s0
                ya = sgn * (ry * c0 - rx * s0)
                cr = ce * ya - se * xa
                inside = full or ((ya >= 0.0 or cr <= 0.0) if big else (ya >= 0.0 and cr <= 0.0))
                e0x = px - AR[m, 6]
                e0y = py - AR[m, 7]
                e1x = px - AR[m, 8]
                e1y = py - AR[m, 9]
                d0 = math.sqrt(e0x * e0x + e0y * e0y)
                d1 = math.sqrt(e1x * e1x + e1y * e1y)
                dm = abs(rho - r) if inside else (d0 if d0 <= d1 else d1)
                fm = 0 if inside else (1 if d0 <= d1 else 2)
                better = dm < V[_DIST, j]
                V[_DIST, j] = dm if better else V[_DIST, j]
                V[_BCOL, j] = n_lines + m if better else V[_BCOL, j]
                V[_BFEAT, j] = fm if better else V[_BFEAT, j]
                V[_BRHO, j] = rho if better else V[_BRHO, j]
        for j in range(nl):
            px = V[_P0, j]
            py = V[_P1, j]
            dist = V[_DIST, j]
            bc = int(V[_BCOL, j]) if V[_BCOL, j] >= 0 else 0
            on_arc = bc >= n_lines
            bl = 0 if on_arc else bc
            ba = bc - n_lines if on_arc else 0
            signed = 0.0
            piece = 0.0
            if n_lines > 0:
                signed = -LN[bl, 5] * (px - LN[bl, 0]) + LN[bl, 4] * (py - LN[bl, 1])
                piece = LN[bl, 6]
            if n_arcs > 0:
                sa = AR[ba, 5] * (AR[ba, 2] - V[_BRHO, j])
                signed = sa if on_arc else signed
                piece = AR[ba, 10] if on_arc else piece
            jj = int(piece) + (1 if V[_BFEAT, j] == 2 else 0)
            side = JN[jj, 0] * (px - JN[jj, 2]) + JN[jj, 1] * (py - JN[jj, 3])
            alt = -dist if side < 0 else dist
            signed = alt if V[_BFEAT, j] != 0 else signed
            signed = V[_EPS, j] if curve else signed
            V[_EPS, j] = signed
            V[_EPS2, j] = V[_EPS2, j] + signed * signed
            ae = abs(signed)
            V[_EMAX, j] = ae if (ae > V[_EMAX, j] or ae != ae) else V[_EMAX, j]
        if acc0 >= 0:  # the env's reward sums (see _AW)
            on = kk >= acc0
            for j in range(nl):
                e_ = V[_AW + 1, j] + abs(V[_E0, j])
                V[_AW, j] = V[_AW, j] + abs(V[_EPS, j]) if on else V[_AW, j]
                V[_AW + 1, j] = e_ + abs(V[_E1, j]) if on else V[_AW + 1, j]
                V[_AW + 2, j] = V[_AW + 2, j] + V[_TAU0, j] * V[_TAU0, j]
                V[_AW + 3, j] = V[_AW + 3, j] + V[_TAU1, j] * V[_TAU1, j]
        if rec:  # trajectories, as the scalar kernel records them
            for j in range(nr):
                i = lo + j
                RQ[i, k, 0] = V[_Q0, j]
                RQ[i, k, 1] = V[_Q1, j]
                RE[i, k, 0] = V[_EPS, j]
                RE[i, k, 1] = REF[k, 8] * (V[_P0, j] - REF[k, 6]) + REF[k, 9] * (
                    V[_P1, j] - REF[k, 7]
                )
                RT[i, k, 0] = V[_TAU0, j]
                RT[i, k, 1] = V[_TAU1, j]
                RP[i, k, 0] = V[_P0, j]
                RP[i, k, 1] = V[_P1, j]
                act = False
                for c in range(nc):
                    if kind[c] >= K_PAPER and W[i, off[c]] <= t:
                        act = True
                RF[i, k] = act
        # -------------------------------------------------------------- true plant, RK4
        for j in range(nl):
            V[_NQ0, j] = V[_Q0, j]
            V[_NQ1, j] = V[_Q1, j]
            V[_NV0, j] = V[_V0, j]
            V[_NV1, j] = V[_V1, j]
        for sub in range(substeps):
            ts = t + sub * h
            th = ts + 0.5 * h
            te = ts + h
            # Time-only parts of the component forces at ts, th, te.
            for c in range(nc):
                kd = kind[c]
                o = off[c]
                for si in range(3):
                    tsi = ts if si == 0 else (th if si == 1 else te)
                    if kd == K_SIN:
                        for j in range(nl):
                            TT[c, si, 0, j] = (
                                sincos(WT[o, j] * tsi + WT[o + 2, j])[0] * WT[o + 4, j]
                            )
                            TT[c, si, 1, j] = (
                                sincos(WT[o + 1, j] * tsi + WT[o + 3, j])[0] * WT[o + 5, j]
                            )
                    elif kd == K_STEP:
                        for j in range(nl):
                            TT[c, si, 0, j] = 1.0 if WT[o, j] <= tsi else 0.0
                    elif kd >= K_PAPER and tsi < ONSET[c]:
                        for j in range(nl):
                            TT[c, si, 0, j] = -1.0
                            TT[c, si, 1, j] = 0.0
                    elif kd >= K_PAPER:
                        for j in range(nl):
                            onset = WT[o, j]
                            x = tsi - onset
                            x = 0.0 if x < 0.0 else x
                            x = x * WT[o + 1, j]
                            g = 1.0 if x >= 40.0 else -_expm1(-x)
                            TT[c, si, 0, j] = -1.0 if tsi < onset else g
                        if kd == K_DROP:
                            for j in range(nl):
                                onset = WT[o, j]
                                xx = (tsi - onset) * WT[o + 4, j] + WT[o + 6, j]
                                win = onset <= tsi and (xx - math.floor(xx)) < WT[o + 5, j]
                                TT[c, si, 1, j] = 1.0 if win else 0.0
            for st in range(4):
                # Stage state.
                if st == 0:
                    for j in range(nl):
                        V[_SX0, j] = V[_NQ0, j]
                        V[_SX1, j] = V[_NQ1, j]
                        V[_SW0, j] = V[_NV0, j]
                        V[_SW1, j] = V[_NV1, j]
                    si = 0
                    tst = ts
                elif st == 1 or st == 2:
                    hs = hh2
                    for j in range(nl):
                        pw0 = V[_NV0, j] if st == 1 else V[_WST + 2 * (0) + 0, j]
                        pw1 = V[_NV1, j] if st == 1 else V[_WST + 2 * (0) + 1, j]
                        V[_SX0, j] = V[_NQ0, j] + hs * pw0
                        V[_SX1, j] = V[_NQ1, j] + hs * pw1
                        V[_SW0, j] = V[_NV0, j] + hs * V[_ACC + 2 * (st - 1) + 0, j]
                        V[_SW1, j] = V[_NV1, j] + hs * V[_ACC + 2 * (st - 1) + 1, j]
                        V[_WST + 2 * (st - 1) + 0, j] = V[_SW0, j]
                        V[_WST + 2 * (st - 1) + 1, j] = V[_SW1, j]
                    si = 1
                    tst = th
                else:
                    for j in range(nl):
                        V[_SX0, j] = V[_NQ0, j] + h * V[_WST + 2 * (1) + 0, j]
                        V[_SX1, j] = V[_NQ1, j] + h * V[_WST + 2 * (1) + 1, j]
                        V[_SW0, j] = V[_NV0, j] + h * V[_ACC + 2 * (2) + 0, j]
                        V[_SW1, j] = V[_NV1, j] + h * V[_ACC + 2 * (2) + 1, j]
                        V[_WST + 2 * (2) + 0, j] = V[_SW0, j]
                        V[_WST + 2 * (2) + 1, j] = V[_SW1, j]
                    si = 2
                    tst = te
                # External forces, World.external's order.
                for j in range(nl):
                    V[_F0, j] = 0.0
                    V[_F1, j] = 0.0
                for c in range(nc):
                    kd = kind[c]
                    o = off[c]
                    if kd >= K_PAPER and tst < ONSET[c]:
                        continue  # not started in any episode of the block (nothing to record)
                    if kd == K_FRICTION:
                        for j in range(nl):
                            inv = WT[o + 4, j]
                            a0 = V[_F0, j] - tanh(V[_SW0, j] * inv) * WT[o + 2, j]
                            a1 = V[_F1, j] - tanh(V[_SW1, j] * inv) * WT[o + 3, j]
                            V[_F0, j] = a0 - V[_SW0, j] * WT[o, j]
                            V[_F1, j] = a1 - V[_SW1, j] * WT[o + 1, j]
                    elif kd == K_SIN:
                        for j in range(nl):
                            V[_F0, j] = V[_F0, j] - TT[c, si, 0, j]
                            V[_F1, j] = V[_F1, j] - TT[c, si, 1, j]
                    elif kd == K_STEP:
                        for j in range(nl):
                            on = TT[c, si, 0, j] > 0.0
                            V[_F0, j] = V[_F0, j] - WT[o + 1, j] if on else V[_F0, j]
                            V[_F1, j] = V[_F1, j] - WT[o + 2, j] if on else V[_F1, j]
                    else:
                        if kd == K_STUCK:
                            for j in range(nl):
                                rec_ = ST[o, j] == 0.0 and WT[o, j] <= tst
                                ST[o, j] = 1.0 if rec_ else ST[o, j]
                                ST[o + 1, j] = V[_TAU0, j] if rec_ else ST[o + 1, j]
                                ST[o + 2, j] = V[_TAU1, j] if rec_ else ST[o + 2, j]
                        if kd == K_PAPER:
                            for j in range(nl):
                                g = TT[c, si, 0, j]
                                a_ = sincos(V[_SX0, j] * V[_SX1, j])[0]
                                b_ = sincos(V[_SW0, j] * V[_SX1, j])[1]
                                c_ = sincos(V[_SW0, j] * V[_SW1, j])[1]
                                ph = 30.0 * a_ + 4.0 * b_ + 15.0 * c_
                                ph = ph * WT[o + 2, j]
                                V[_F0, j] = V[_F0, j] + ph * g if g >= 0.0 else V[_F0, j]
                            continue
                        for j in range(nl):
                            g = TT[c, si, 0, j]
                            on = g >= 0.0
                            gm0 = g * WT[o + 2, j]
                            gm1 = g * WT[o + 3, j]
                            u0 = V[_TAU0, j]
                            u1 = V[_TAU1, j]
                            if kd == K_LOE:
                                rho = WT[o + 4, j]
                                a0 = V[_F0, j] - gm0 * rho * u0
                                a1 = V[_F1, j] - gm1 * rho * u1
                            elif kd == K_BIAS:
                                a0 = V[_F0, j] + gm0 * WT[o + 4, j]
                                a1 = V[_F1, j] + gm1 * WT[o + 5, j]
                            elif kd == K_STUCK:
                                a0 = V[_F0, j] + (ST[o + 1, j] - u0) * gm0
                                a1 = V[_F1, j] + (ST[o + 2, j] - u1) * gm1
                            elif kd == K_TLD:
                                cap0 = WT[o + 4, j]
                                cap1 = WT[o + 5, j]
                                a0 = V[_F0, j] + (_clip(u0, -cap0, cap0) - u0) * gm0
                                a1 = V[_F1, j] + (_clip(u1, -cap1, cap1) - u1) * gm1
                            else:  # K_DROP
                                w_ = TT[c, si, 1, j]
                                a0 = V[_F0, j] - gm0 * w_ * u0 if w_ > 0.0 else V[_F0, j]
                                a1 = V[_F1, j] - gm1 * w_ * u1 if w_ > 0.0 else V[_F1, j]
                            V[_F0, j] = a0 if on else V[_F0, j]
                            V[_F1, j] = a1 if on else V[_F1, j]
                # Accelerations (TwoLinkArm._accel).
                for j in range(nl):
                    s2, c2 = sincos(V[_SX1, j])
                    c1_ = sincos(V[_SX0, j])[1]
                    c12 = sincos(V[_SX0, j] + V[_SX1, j])[1]
                    m11 = V[_PA, j] + 2.0 * V[_PB, j] * c2
                    m12 = V[_PD, j] + V[_PB, j] * c2
                    m22 = V[_PD, j]
                    hq = V[_PB, j] * s2
                    g2c = V[_PG2, j] * c12
                    vv0 = V[_SW0, j]
                    vv1 = V[_SW1, j]
                    t0 = V[_TAU0, j] + V[_F0, j]
                    t1 = V[_TAU1, j] + V[_F1, j]
                    rr1 = t0 + hq * vv1 * (2.0 * vv0 + vv1) - V[_PG1, j] * c1_ - g2c
                    rr2 = t1 - hq * vv0 * vv0 - g2c
                    det = m11 * m22 - m12 * m12
                    V[_ACC + 2 * (st) + 0, j] = (m22 * rr1 - m12 * rr2) / det
                    V[_ACC + 2 * (st) + 1, j] = (m11 * rr2 - m12 * rr1) / det
            for j in range(nl):
                V[_NQ0, j] = V[_NQ0, j] + h6 * (
                    V[_NV0, j]
                    + 2.0 * V[_WST + 2 * (0) + 0, j]
                    + 2.0 * V[_WST + 2 * (1) + 0, j]
                    + V[_WST + 2 * (2) + 0, j]
                )
                V[_NQ1, j] = V[_NQ1, j] + h6 * (
                    V[_NV1, j]
                    + 2.0 * V[_WST + 2 * (0) + 1, j]
                    + 2.0 * V[_WST + 2 * (1) + 1, j]
                    + V[_WST + 2 * (2) + 1, j]
                )
                V[_NV0, j] = V[_NV0, j] + h6 * (
                    V[_ACC + 2 * (0) + 0, j]
                    + 2.0 * V[_ACC + 2 * (1) + 0, j]
                    + 2.0 * V[_ACC + 2 * (2) + 0, j]
                    + V[_ACC + 2 * (3) + 0, j]
                )
                V[_NV1, j] = V[_NV1, j] + h6 * (
                    V[_ACC + 2 * (0) + 1, j]
                    + 2.0 * V[_ACC + 2 * (1) + 1, j]
                    + 2.0 * V[_ACC + 2 * (2) + 1, j]
                    + V[_ACC + 2 * (3) + 1, j]
                )
        for j in range(nl):
            ok = (
                math.isfinite(V[_NQ0, j])
                and math.isfinite(V[_NQ1, j])
                and math.isfinite(V[_NV0, j])
                and math.isfinite(V[_NV1, j])
            )
            V[_DIV, j] = 1.0 if (V[_DIV, j] != 0.0 or not ok) else 0.0
            V[_Q0, j] = V[_NQ0, j] if ok else V[_Q0, j]
            V[_Q1, j] = V[_NQ1, j] if ok else V[_Q1, j]
            V[_V0, j] = V[_NV0, j] if ok else 0.0
            V[_V1, j] = V[_NV1, j] if ok else 0.0

    # ------------------------------------------------------------------ store the block
    for j in range(nr):
        i = lo + j
        for c in range(8):
            X[i, c] = V[_Q0 + c, j]
        LT[i, 0], LT[i, 1] = V[_LT0, j], V[_LT1, j]
        E2[i, 0], E2[i, 1], EPS2[i], EMAX[i] = V[_E2_0, j], V[_E2_1, j], V[_EPS2, j], V[_EMAX, j]
        TAU2[i, 0], TAU2[i, 1] = V[_TA2_0, j], V[_TA2_1, j]
        TV[i, 0], TV[i, 1] = V[_TV0, j], V[_TV1, j]
        DIV[i] = V[_DIV, j] != 0.0
        SAT[i] = V[_SAT, j]
        if acc0 >= 0:
            for c in range(4):
                RW[i, c] = V[_AW + c, j]
        if fd:
            for c in range(2):
                qprev[i, c] = V[_QP + c, j]
                vest[i, c] = V[_VE + c, j]
        LAST[i, 0], LAST[i, 1], LAST[i, 2] = V[_E0, j], V[_E1, j], V[_EPS, j]
        LAST[i, 3], LAST[i, 4] = V[_TAU0, j], V[_TAU1, j]
        LAST[i, 5], LAST[i, 6] = V[_UB0, j], V[_UB1, j]
        LAST[i, 7], LAST[i, 8] = V[_P0, j], V[_P1, j]
        LAST[i, 9], LAST[i, 10], LAST[i, 11] = V[_SL0, j], V[_SL1, j], V[_CEP, j]
        for c in range(width):
            S[i, c] = ST[c, j]


@njit(cache=True, parallel=True)
def _run_blocks(n_steps, k0, count0, wr0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind, off,
                W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha, has_lag,
                REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV, SAT, DIV,
                LAST, rec, RQ, RE, RT, RP, RF, RW, acc0, block):  # fmt: skip
    n = X.shape[0]
    nb = (n + block - 1) // block
    for ib in prange(nb):
        lo = ib * block
        hi = min(n, lo + block)
        _block(lo, hi, n_steps, k0, count0, wr0, pos0, dt, substeps, X, LT, PP, cfl, cin, G,
               kind, off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha,
               has_lag, REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV,
               SAT, DIV, LAST, rec, RQ, RE, RT, RP, RF, RW, acc0)  # fmt: skip


@njit(cache=True)
def _run_blocks_serial(n_steps, k0, count0, wr0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind,
                       off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha,
                       has_lag, REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2,
                       TV, SAT, DIV, LAST, rec, RQ, RE, RT, RP, RF, RW, acc0, block):  # fmt: skip
    n = X.shape[0]
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        _block(lo, hi, n_steps, k0, count0, wr0, pos0, dt, substeps, X, LT, PP, cfl, cin, G,
               kind, off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha,
               has_lag, REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV,
               SAT, DIV, LAST, rec, RQ, RE, RT, RP, RF, RW, acc0)  # fmt: skip


def lane_block(n: int, parallel: bool) -> int:
    """Episodes per block for a batch of ``n``: ``BLOCK``, or fewer (a multiple of 8) so that
    a small batch still gives every thread a block."""
    threads = get_num_threads() if parallel else 1
    per_thread = -(-n // threads)  # ceil(n / threads)
    return min(BLOCK, max(8, 8 * -(-per_thread // 8)))  # a multiple of 8


def run_lanes(*args, parallel: bool = True, block: int | None = None) -> None:
    """Run the lane kernel over the batch in blocks of episodes (across threads).

    ``block=None``: ``BLOCK`` episodes per block, or fewer (a multiple of 8) so that a small
    batch still gives every thread a block.
    """
    if block is None:
        block = lane_block(args[7].shape[0], parallel)  # args[7]: X
    if not 1 <= block <= BLOCK:
        raise ValueError(f"block must be in [1, {BLOCK}], got {block}")
    (_run_blocks if parallel else _run_blocks_serial)(*args, block)


# A change in this file or a file its kernels call drops their numba cache (engine.notice).
_refresh_cache(globals(), _engine_sources("lanes.py"))
