"""The scalar kernel of :class:`contour_env.engine.compiled.FastBatchSim` (numba): one episode at
a time, its whole state in registers.

:func:`_episode` runs ``n`` control ticks of ONE episode (sensor, base controller, actuator,
metrics, RK4 of the true plant with every world component) with no temporaries and no per-tick
allocation; :func:`_run_serial` / :func:`_run_parallel` loop it over a batch (``numba.prange``
across the cores). It performs the floating-point operations of the numpy engine in the same
order (see :mod:`contour_env.engine.compiled` for what still differs in the last bit).

World components are a small table (kind, offset into a per-episode parameter row W) walked in
the order of ``World.external`` so that the force sum rounds as in numpy; the tables are built by
:mod:`contour_env.engine.tables`. The contour error is the distance to the pieces of LN and AR
(:func:`_signed_distance`), or for a Lissajous curve to its table CV
(:func:`contour_env.engine.lissajous.scalar_distance`). Columns of the packed per-tick
reference REF (K + 1, 10): qd(2) dqd(2) ddqd(2) pd(2) normal(2). Columns of LAST (N, 12): e(2)
eps tau(2) tau_base(2) p(2) s_or_e(2) ctrl_eps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from contour_env.engine.fastmath import fma
from contour_env.engine.lanes import (
    B_SAT,
    B_SGN,
    C_PID,
    K_BIAS,
    K_DROP,
    K_FRICTION,
    K_LOE,
    K_PAPER,
    K_SIN,
    K_STEP,
    K_STUCK,
    K_TLD,
    controller_constants,
)
from contour_env.engine.lissajous import scalar_distance
from contour_env.engine.notice import engine_sources as _engine_sources
from contour_env.engine.notice import refresh_cache as _refresh_cache

#: Columns of LAST (N, 12): e(2) eps tau(2) tau_base(2) p(2) s_or_e(2) ctrl_eps.
LAST_COLS = 12


@njit(cache=True)
def _sign(x):
    # np.sign: -1, 0, +1, and nan for nan.
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x


@njit(cache=True)
def _clip(x, lo, hi):
    # np.clip = minimum(maximum(x, lo), hi), nan propagates.
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True)
def _apow(x, p, half):
    """|x| ** p, with sqrt when p == 0.5 exactly (``half``)."""
    a = abs(x)
    if half:
        return math.sqrt(a)
    return a**p


@njit(cache=True)
def _accel(a, b, d, g1, g2, q0, q1, v0, v1, t0, t1):
    """TwoLinkArm._accel for one state, operation for operation."""
    s2 = math.sin(q1)
    c2 = math.cos(q1)
    m11 = a + 2.0 * b * c2
    m12 = d + b * c2
    m22 = d
    h = b * s2
    c12 = math.cos(q0 + q1)
    g2c = g2 * c12
    r1 = t0 + h * v1 * (2.0 * v0 + v1) - g1 * math.cos(q0) - g2c
    r2 = t1 - h * v0 * v0 - g2c
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@njit(cache=True)
def _time_terms(kind, off, Wi, t, out, si):
    """Parts of component forces that depend on time only, at stage time t (slot si)."""
    nc = kind.shape[0]
    for c in range(nc):
        kd = kind[c]
        o = off[c]
        if kd == K_SIN:
            out[c, si, 0] = math.sin(Wi[o] * t + Wi[o + 2]) * Wi[o + 4]
            out[c, si, 1] = math.sin(Wi[o + 1] * t + Wi[o + 3]) * Wi[o + 5]
        elif kd == K_STEP:
            out[c, si, 0] = 1.0 if Wi[o] <= t else 0.0
        elif kd >= K_PAPER:
            onset = Wi[o]
            if t < onset:
                out[c, si, 0] = -1.0  # not started: no contribution
            else:
                x = t - onset
                if x < 0.0:
                    x = 0.0
                x = x * Wi[o + 1]
                # gamma = -expm1(-x); exactly 1.0 once x >= 40 (world._Fault._profile).
                out[c, si, 0] = 1.0 if x >= 40.0 else -math.expm1(-x)
            if kd == K_DROP:
                xx = (t - onset) * Wi[o + 4] + Wi[o + 6]
                win = onset <= t and (xx - math.floor(xx)) < Wi[o + 5]
                out[c, si, 1] = 1.0 if win else 0.0


@njit(cache=True)
def _external(kind, off, Wi, Si, tt, si, t, q0, q1, v0, v1, u0, u1):  # noqa: C901 (njit: one branch per kind)
    """World.external(t, q, dq, tau) for one episode; same summation order as numpy."""
    f0 = 0.0
    f1 = 0.0
    nc = kind.shape[0]
    for c in range(nc):
        kd = kind[c]
        o = off[c]
        if kd == K_FRICTION:
            inv = Wi[o + 4]
            f0 = f0 - math.tanh(v0 * inv) * Wi[o + 2]
            f1 = f1 - math.tanh(v1 * inv) * Wi[o + 3]
            f0 = f0 - v0 * Wi[o]
            f1 = f1 - v1 * Wi[o + 1]
        elif kd == K_SIN:
            f0 = f0 - tt[c, si, 0]
            f1 = f1 - tt[c, si, 1]
        elif kd == K_STEP:
            if tt[c, si, 0] > 0.0:
                f0 = f0 - Wi[o + 1]
                f1 = f1 - Wi[o + 2]
        else:
            if kd == K_STUCK and Si[o] == 0.0 and Wi[o] <= t:
                # Lock-in-place: record the torque held over the tick of onset.
                Si[o] = 1.0
                Si[o + 1] = u0
                Si[o + 2] = u1
            g = tt[c, si, 0]
            if g < 0.0:
                continue
            if kd == K_PAPER:
                phi = 30.0 * math.sin(q0 * q1) + 4.0 * math.cos(v0 * q1) + 15.0 * math.cos(v0 * v1)
                phi = phi * Wi[o + 2]
                f0 = f0 + phi * g
                continue
            gm0 = g * Wi[o + 2]
            gm1 = g * Wi[o + 3]
            if kd == K_LOE:
                rho = Wi[o + 4]
                f0 = f0 - gm0 * rho * u0
                f1 = f1 - gm1 * rho * u1
            elif kd == K_BIAS:
                f0 = f0 + gm0 * Wi[o + 4]
                f1 = f1 + gm1 * Wi[o + 5]
            elif kd == K_STUCK:
                f0 = f0 + (Si[o + 1] - u0) * gm0
                f1 = f1 + (Si[o + 2] - u1) * gm1
            elif kd == K_TLD:
                cap0 = Wi[o + 4]
                cap1 = Wi[o + 5]
                f0 = f0 + (_clip(u0, -cap0, cap0) - u0) * gm0
                f1 = f1 + (_clip(u1, -cap1, cap1) - u1) * gm1
            elif kd == K_DROP:
                w = tt[c, si, 1]
                if w > 0.0:
                    f0 = f0 - gm0 * w * u0
                    f1 = f1 - gm1 * w * u1
    return f0, f1


@njit(cache=True)
def _signed_distance(px, py, LN, JN, AR, n_lines):
    """Polyline/Circle._nearest for one point: exact signed distance to the whole contour."""
    best = np.inf
    bcol = -1
    bfeat = 0
    bex = 0.0
    bey = 0.0
    # Straight pieces. The comparison uses the squared distance; hypot is taken once.
    for m in range(n_lines):
        ax = LN[m, 0]
        ay = LN[m, 1]
        dx = LN[m, 2] - ax
        dy = LN[m, 3] - ay
        l2 = dx * dx + dy * dy
        s = ((px - ax) * dx + (py - ay) * dy) / l2
        u = _clip(s, 0.0, 1.0)
        ex = px - (ax + u * dx)
        ey = py - (ay + u * dy)
        d2 = ex * ex + ey * ey
        if d2 < best:
            best = d2
            bcol = m
            bfeat = 1 if s <= 0.0 else (2 if s >= 1.0 else 0)
            bex = ex
            bey = ey
    dist = math.hypot(bex, bey) if bcol >= 0 else np.inf
    # Circular arcs (rounded corners, circles).
    n_arcs = AR.shape[0]
    brho = 0.0
    for m in range(n_arcs):
        cx = AR[m, 0]
        cy = AR[m, 1]
        r = AR[m, 2]
        psi0 = AR[m, 3]
        sweep = AR[m, 4]
        rx = px - cx
        ry = py - cy
        rho = math.hypot(rx, ry)
        full = abs(sweep) >= 2.0 * math.pi * (1.0 - 1e-12)
        sgn = -1.0 if sweep < 0 else 1.0
        delta = ((math.atan2(ry, rx) - psi0) * sgn) % (2.0 * math.pi)
        inside = full or delta <= abs(sweep) * (1.0 + 1e-12)
        e0x = px - AR[m, 6]
        e0y = py - AR[m, 7]
        e1x = px - AR[m, 8]
        e1y = py - AR[m, 9]
        d0 = math.sqrt(e0x * e0x + e0y * e0y)
        d1 = math.sqrt(e1x * e1x + e1y * e1y)
        if inside:
            dm = abs(rho - r)
            fm = 0
        elif d0 <= d1:
            dm = d0
            fm = 1
        else:
            dm = d1
            fm = 2
        if dm < dist:
            dist = dm
            bcol = n_lines + m
            bfeat = fm
            brho = rho
    if bcol < n_lines:
        piece = int(LN[bcol, 6])
        signed = -LN[bcol, 5] * (px - LN[bcol, 0]) + LN[bcol, 4] * (py - LN[bcol, 1])
    else:
        m = bcol - n_lines
        piece = int(AR[m, 10])
        signed = AR[m, 5] * (AR[m, 2] - brho)
    if bfeat != 0:
        j = piece + (1 if bfeat == 2 else 0)
        side = JN[j, 0] * (px - JN[j, 2]) + JN[j, 1] * (py - JN[j, 3])
        signed = -dist if side < 0 else dist
    return signed


@njit(cache=True)
def _episode(  # noqa: C901 (one function so that numba keeps the episode's state in registers)
    i,
    n_steps,
    k0,
    count0,
    w0,
    pos0,
    dt,
    substeps,
    X,
    LT,
    PP,
    cfl,
    cin,
    G,
    kind,
    off,
    W,
    S,
    delay,
    ring,
    noise,
    std,
    quant,
    qprev,
    vest,
    valpha,
    lim,
    alpha,
    has_lag,
    REF,
    LN,
    JN,
    AR,
    CV,
    n_lines,
    L1,
    L2,
    mode,
    R,
    E2,
    EPS2,
    EMAX,
    TAU2,
    TV,
    SAT,
    DIV,
    LAST,
    rec,
    RQ,
    RE,
    RT,
    RP,
    RF,
):
    # ------------------------------------------------------------------ load the episode
    q0 = X[i, 0]
    q1 = X[i, 1]
    v0 = X[i, 2]
    v1 = X[i, 3]
    z0 = X[i, 4]  # controller state: K_hat (SMC) or the integral (PID)
    z1 = X[i, 5]
    y0 = X[i, 6]  # actuator lag state
    y1 = X[i, 7]
    lt0 = LT[i, 0]
    lt1 = LT[i, 1]
    a, b, d, g1, g2 = PP[i, 0], PP[i, 1], PP[i, 2], PP[i, 3], PP[i, 4]
    ca, cb, cd, cg1, cg2 = PP[i, 5], PP[i, 6], PP[i, 7], PP[i, 8], PP[i, 9]
    (ckind, adaptive, contour, boundary, ab_half, eta_half, mu_half, ab_ge1, eta_ge1,
     ab, ab1, eta, eta1, mu, delta, phi, k_bound, xi, leak, k_max, cdt, cl1, cl2,
     ) = controller_constants(cin, cfl)  # fmt: skip
    n_delay = cin[9]
    has_quant = cin[10] != 0
    noisy = cin[11] != 0
    fd = cin[12] != 0
    ideal = n_delay == 0 and not has_quant and not noisy  # the measured q is the true q
    curve = CV.shape[0] > 0  # a Lissajous contour: its table CV (lissajous.scalar_distance)
    qp0 = qp1 = ve0 = ve1 = va0 = va1 = 0.0  # velocity estimate: last angle, output, gain
    if fd:
        qp0, qp1, ve0, ve1 = qprev[i, 0], qprev[i, 1], vest[i, 0], vest[i, 1]
        va0, va1 = valpha[i, 0], valpha[i, 1]
    sat = SAT[i]
    g_0, g_1, g_2, g_3, g_4, g_5, kpc, kdc = (
        G[i, 0],
        G[i, 1],
        G[i, 2],
        G[i, 3],
        G[i, 4],
        G[i, 5],
        G[i, 6],
        G[i, 7],
    )
    lim0 = lim[i, 0]
    lim1 = lim[i, 1]
    al0 = alpha[i, 0]
    al1 = alpha[i, 1]
    Wi = W[i]
    Si = S[i]
    nc = kind.shape[0]
    tt = np.zeros((max(nc, 1), 3, 2))
    h = dt / substeps
    e2_0, e2_1, eps2, emax = E2[i, 0], E2[i, 1], EPS2[i], EMAX[i]
    ta2_0, ta2_1, tv0, tv1 = TAU2[i, 0], TAU2[i, 1], TV[i, 0], TV[i, 1]
    diverged = DIV[i] != 0
    w = w0
    nring = ring.shape[0]
    r0 = R[i, 0]
    r1 = R[i, 1]
    e0 = e1 = eps = ub0 = ub1 = p0 = p1 = sl0 = sl1 = ceps = 0.0
    tau0 = tau1 = 0.0

    for kk in range(n_steps):
        k = k0 + kk
        t = k * dt
        qd0, qd1 = REF[k, 0], REF[k, 1]
        dqd0, dqd1 = REF[k, 2], REF[k, 3]
        # -------------------------------------------------------------- sensor
        # Sensor.measure: the ring of the last kmax + 1 states is the Sensor's own array.
        if n_delay > 0:
            ring[w, i, 0] = q0
            ring[w, i, 1] = q1
            ring[w, i, 2] = v0
            ring[w, i, 3] = v1
            slot = (w - delay[i]) % nring
            qm0 = ring[slot, i, 0]
            qm1 = ring[slot, i, 1]
            dm0 = ring[slot, i, 2]
            dm1 = ring[slot, i, 3]
            w = (w + 1) % nring
        else:
            qm0, qm1, dm0, dm1 = q0, q1, v0, v1
        if noisy:
            pk = pos0 + kk
            qm0 = qm0 + std[i, 0] * noise[pk, i, 0]
            qm1 = qm1 + std[i, 1] * noise[pk, i, 1]
            dm0 = dm0 + std[i, 2] * noise[pk, i, 2]
            dm1 = dm1 + std[i, 3] * noise[pk, i, 3]
        if has_quant:
            if quant[i, 2] != 0.0:
                qm0 = quant[i, 0] * np.rint(qm0 / quant[i, 0])
            if quant[i, 3] != 0.0:
                qm1 = quant[i, 1] * np.rint(qm1 / quant[i, 1])
        if fd:  # the drive's velocity: filtered backward difference of the measured angle
            raw0 = (qm0 - qp0) / dt
            raw1 = (qm1 - qp1) / dt
            ve0 = ve0 + va0 * (raw0 - ve0)
            ve1 = ve1 + va1 * (raw1 - ve1)
            qp0 = qm0
            qp1 = qm1
            dm0 = ve0
            dm1 = ve1
        s1 = math.sin(qm0)
        c1 = math.cos(qm0)
        qm01 = qm0 + qm1
        s12 = math.sin(qm01)
        c12 = math.cos(qm01)
        # -------------------------------------------------------------- base controller
        if mode == 2:
            ub0 = 0.0
            ub1 = 0.0
            tc0 = r0
            tc1 = r1
        else:
            ce0 = qm0 - qd0
            ce1 = qm1 - qd1
            cde0 = dm0 - dqd0
            cde1 = dm1 - dqd1
            if ckind == C_PID:
                ub0 = -(g_0 * ce0 + g_2 * z0 + g_4 * cde0)
                ub1 = -(g_1 * ce1 + g_3 * z1 + g_5 * cde1)
                z0 = z0 + cdt * ce0
                z1 = z1 + cdt * ce1
                sl0 = ce0
                sl1 = ce1
            else:
                sg0 = _sign(ce0)
                sg1 = _sign(ce1)
                s_0 = cde0 + g_0 * (_apow(ce0, ab, ab_half) * sg0)
                s_0 = s_0 + g_2 * (_apow(ce0, eta, eta_half) * sg0)
                s_1 = cde1 + g_1 * (_apow(ce1, ab, ab_half) * sg1)
                s_1 = s_1 + g_3 * (_apow(ce1, eta, eta_half) * sg1)
                sq2 = math.sin(qm1)
                cq2 = math.cos(qm1)
                m11 = ca + 2.0 * cb * cq2
                m12 = cd + cb * cq2
                m22 = cd
                hh = cb * sq2
                co00 = -hh * dm1
                co01 = -hh * (dm0 + dm1)
                co10 = hh * dm0
                gr0 = cg1 * c1 + cg2 * c12
                gr1 = cg2 * c12
                # dpow: expo |e|^(expo-1) de, regularised below delta when expo < 1.
                ae0 = abs(ce0)
                ae1 = abs(ce1)
                if ab_ge1:
                    dp0 = ab * ae0**ab1 * cde0
                    dp1 = ab * ae1**ab1 * cde1
                else:
                    x0 = ae0 if (ae0 >= delta or ae0 != ae0) else delta
                    x1 = ae1 if (ae1 >= delta or ae1 != ae1) else delta
                    dp0 = ab * x0**ab1 * cde0
                    dp1 = ab * x1**ab1 * cde1
                ac0 = REF[k, 4] - g_0 * dp0
                ac1 = REF[k, 5] - g_1 * dp1
                if eta_ge1:
                    dp0 = eta * ae0**eta1 * cde0
                    dp1 = eta * ae1**eta1 * cde1
                else:
                    x0 = ae0 if (ae0 >= delta or ae0 != ae0) else delta
                    x1 = ae1 if (ae1 >= delta or ae1 != ae1) else delta
                    if eta_half:
                        # x ** -0.5
                        dp0 = eta * (1.0 / math.sqrt(x0)) * cde0
                        dp1 = eta * (1.0 / math.sqrt(x1)) * cde1
                    else:
                        dp0 = eta * x0**eta1 * cde0
                        dp1 = eta * x1**eta1 * cde1
                ac0 = ac0 - g_2 * dp0
                ac1 = ac1 - g_3 * dp1
                if adaptive:
                    kz0 = abs(z0)
                    kz1 = abs(z1)
                    if kz0 != kz0 or kz1 != kz1:
                        kn = kz0 + kz1
                    else:
                        kn = kz0 if kz0 >= kz1 else kz1
                else:
                    kn = k_bound
                kk0 = kn + g_4
                kk1 = kn + g_5
                as0 = abs(s_0)
                as1 = abs(s_1)
                if boundary == B_SGN:
                    b0 = _sign(s_0)
                    b1 = _sign(s_1)
                elif boundary == B_SAT:
                    b0 = _clip(s_0 / phi, -1.0, 1.0)
                    b1 = _clip(s_1 / phi, -1.0, 1.0)
                else:
                    b0 = math.tanh(s_0 / phi)
                    b1 = math.tanh(s_1 / phi)
                sw0 = s_0 * as0 + b0 * _apow(as0, mu, mu_half)
                sw1 = s_1 * as1 + b1 * _apow(as1, mu, mu_half)
                sd0 = s_0 - dm0
                sd1 = s_1 - dm1
                kw0 = kk0 * sw0
                kw1 = kk1 * sw1
                ub0 = ((m11 * ac0 + m12 * ac1) - (co00 * sd0 + co01 * sd1) + gr0 + z0) - (
                    m11 * kw0 + m12 * kw1
                )
                ub1 = ((m12 * ac0 + m22 * ac1) - (co10 * sd0 + 0.0 * sd1) + gr1 + z1) - (
                    m12 * kw0 + m22 * kw1
                )
                if contour:
                    n0 = REF[k, 8]
                    n1 = REF[k, 9]
                    j00 = -cl1 * s1 - cl2 * s12
                    j01 = -cl2 * s12
                    j10 = cl1 * c1 + cl2 * c12
                    j11 = cl2 * c12
                    cn0 = n0 * j00 + n1 * j10
                    cn1 = n0 * j01 + n1 * j11
                    ceps = cn0 * ce0 + cn1 * ce1
                    deps = cn0 * cde0 + cn1 * cde1
                    uc = kpc * ceps + kdc * deps
                    ub0 = ub0 + -uc * cn0
                    ub1 = ub1 + -uc * cn1
                if adaptive:
                    # K_hat += dt (-xi M^-T s - leakage K_hat), M^-1 as OpenBLAS's getrf/getrs.
                    if abs(m12) > abs(m11):
                        # rows swapped: pivot m12
                        l_ = m11 * (1.0 / m12)
                        u22 = m12 - l_ * m22
                        iu11 = 1.0 / m12
                        iu22 = 1.0 / u22
                        x10 = 1.0 * iu22
                        x00 = fma(-m22, x10, 0.0) * iu11
                        x11 = -l_ * iu22
                        x01 = fma(-m22, x11, 1.0) * iu11
                    else:
                        l_ = m12 * (1.0 / m11)
                        u22 = m22 - l_ * m12
                        iu11 = 1.0 / m11
                        iu22 = 1.0 / u22
                        x10 = -l_ * iu22
                        x00 = fma(-m12, x10, 1.0) * iu11
                        x11 = 1.0 * iu22
                        x01 = (0.0 - m12 * x11) * iu11
                    mv0 = x00 * s_0 + x10 * s_1
                    mv1 = x01 * s_0 + x11 * s_1
                    dk0 = -xi * mv0 - leak * z0
                    dk1 = -xi * mv1 - leak * z1
                    z0 = _clip(z0 + cdt * dk0, -k_max, k_max)
                    z1 = _clip(z1 + cdt * dk1, -k_max, k_max)
                sl0 = s_0
                sl1 = s_1
            if mode == 1:
                tc0 = ub0 + r0
                tc1 = ub1 + r1
            elif mode == 3:  # the residual on the saturated base command
                tc0 = _clip(ub0, -lim0, lim0) + r0
                tc1 = _clip(ub1, -lim1, lim1) + r1
            else:
                tc0 = ub0
                tc1 = ub1
        # -------------------------------------------------------------- actuator
        if abs(tc0) >= lim0 or abs(tc1) >= lim1:
            sat += 1.0
        tc0 = _clip(tc0, -lim0, lim0)
        tc1 = _clip(tc1, -lim1, lim1)
        if has_lag:
            y0 = y0 + al0 * (tc0 - y0)
            y1 = y1 + al1 * (tc1 - y1)
            tau0 = y0
            tau1 = y1
        else:
            tau0 = tc0
            tau1 = tc1
        # -------------------------------------------------------------- metrics
        e0 = q0 - qd0
        e1 = q1 - qd1
        if ideal:
            fs1, fc1, fs12, fc12 = s1, c1, s12, c12
        else:
            fs1 = math.sin(q0)
            fc1 = math.cos(q0)
            fs12 = math.sin(q0 + q1)
            fc12 = math.cos(q0 + q1)
        p0 = L1 * fc1 + L2 * fc12
        p1 = L1 * fs1 + L2 * fs12
        if curve:
            eps = scalar_distance(p0, p1, CV)
        else:
            eps = _signed_distance(p0, p1, LN, JN, AR, n_lines)
        e2_0 = e2_0 + e0 * e0
        e2_1 = e2_1 + e1 * e1
        eps2 = eps2 + eps * eps
        aeps = abs(eps)
        if aeps > emax or aeps != aeps:
            emax = aeps
        ta2_0 = ta2_0 + tau0 * tau0
        ta2_1 = ta2_1 + tau1 * tau1
        if count0 + kk > 0:
            tv0 = tv0 + abs(tau0 - lt0)
            tv1 = tv1 + abs(tau1 - lt1)
        lt0 = tau0
        lt1 = tau1
        if rec:
            RQ[i, k, 0] = q0
            RQ[i, k, 1] = q1
            RE[i, k, 0] = eps
            RE[i, k, 1] = REF[k, 8] * (p0 - REF[k, 6]) + REF[k, 9] * (p1 - REF[k, 7])
            RT[i, k, 0] = tau0
            RT[i, k, 1] = tau1
            RP[i, k, 0] = p0
            RP[i, k, 1] = p1
            act = False
            for c in range(nc):
                if kind[c] >= K_PAPER and W[i, off[c]] <= t:
                    act = True
            RF[i, k] = act
        # -------------------------------------------------------------- true plant, RK4
        nq0, nq1, nv0, nv1 = q0, q1, v0, v1
        for j in range(substeps):
            ts = t + j * h
            th = ts + 0.5 * h
            te = ts + h
            if nc > 0:
                _time_terms(kind, off, Wi, ts, tt, 0)
                _time_terms(kind, off, Wi, th, tt, 1)
                _time_terms(kind, off, Wi, te, tt, 2)
            hh2 = 0.5 * h
            f0, f1 = _external(kind, off, Wi, Si, tt, 0, ts, nq0, nq1, nv0, nv1, tau0, tau1)
            a10, a11 = _accel(a, b, d, g1, g2, nq0, nq1, nv0, nv1, tau0 + f0, tau1 + f1)
            x20 = nq0 + hh2 * nv0
            x21 = nq1 + hh2 * nv1
            w20 = nv0 + hh2 * a10
            w21 = nv1 + hh2 * a11
            f0, f1 = _external(kind, off, Wi, Si, tt, 1, th, x20, x21, w20, w21, tau0, tau1)
            a20, a21 = _accel(a, b, d, g1, g2, x20, x21, w20, w21, tau0 + f0, tau1 + f1)
            x30 = nq0 + hh2 * w20
            x31 = nq1 + hh2 * w21
            w30 = nv0 + hh2 * a20
            w31 = nv1 + hh2 * a21
            f0, f1 = _external(kind, off, Wi, Si, tt, 1, th, x30, x31, w30, w31, tau0, tau1)
            a30, a31 = _accel(a, b, d, g1, g2, x30, x31, w30, w31, tau0 + f0, tau1 + f1)
            x40 = nq0 + h * w30
            x41 = nq1 + h * w31
            w40 = nv0 + h * a30
            w41 = nv1 + h * a31
            f0, f1 = _external(kind, off, Wi, Si, tt, 2, te, x40, x41, w40, w41, tau0, tau1)
            a40, a41 = _accel(a, b, d, g1, g2, x40, x41, w40, w41, tau0 + f0, tau1 + f1)
            h6 = h / 6.0
            nq0 = nq0 + h6 * (nv0 + 2.0 * w20 + 2.0 * w30 + w40)
            nq1 = nq1 + h6 * (nv1 + 2.0 * w21 + 2.0 * w31 + w41)
            nv0 = nv0 + h6 * (a10 + 2.0 * a20 + 2.0 * a30 + a40)
            nv1 = nv1 + h6 * (a11 + 2.0 * a21 + 2.0 * a31 + a41)
        if not (
            math.isfinite(nq0) and math.isfinite(nq1) and math.isfinite(nv0) and math.isfinite(nv1)
        ):
            # Freeze a diverged episode at its last finite state (as BatchSim does).
            diverged = True
            v0 = 0.0
            v1 = 0.0
        else:
            q0, q1, v0, v1 = nq0, nq1, nv0, nv1

    # ------------------------------------------------------------------ store the episode
    X[i, 0], X[i, 1], X[i, 2], X[i, 3] = q0, q1, v0, v1
    X[i, 4], X[i, 5], X[i, 6], X[i, 7] = z0, z1, y0, y1
    LT[i, 0], LT[i, 1] = lt0, lt1
    E2[i, 0], E2[i, 1], EPS2[i], EMAX[i] = e2_0, e2_1, eps2, emax
    TAU2[i, 0], TAU2[i, 1], TV[i, 0], TV[i, 1] = ta2_0, ta2_1, tv0, tv1
    DIV[i] = diverged
    SAT[i] = sat
    if fd:
        qprev[i, 0], qprev[i, 1], vest[i, 0], vest[i, 1] = qp0, qp1, ve0, ve1
    LAST[i, 0], LAST[i, 1], LAST[i, 2] = e0, e1, eps
    LAST[i, 3], LAST[i, 4], LAST[i, 5], LAST[i, 6] = tau0, tau1, ub0, ub1
    LAST[i, 7], LAST[i, 8], LAST[i, 9], LAST[i, 10], LAST[i, 11] = p0, p1, sl0, sl1, ceps


@njit(cache=True)
def _run_serial(n_steps, k0, count0, w0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind, off, W,
                S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha, has_lag, REF,
                LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV, SAT, DIV,
                LAST, rec, RQ, RE, RT, RP, RF):  # fmt: skip
    for i in range(X.shape[0]):
        _episode(i, n_steps, k0, count0, w0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind,
                 off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha,
                 has_lag, REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2,
                 TV, SAT, DIV, LAST, rec, RQ, RE, RT, RP, RF)  # fmt: skip


@njit(cache=True, parallel=True)
def _run_parallel(n_steps, k0, count0, w0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind, off,
                  W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha, has_lag,
                  REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2, TV, SAT,
                  DIV, LAST, rec, RQ, RE, RT, RP, RF):  # fmt: skip
    for i in prange(X.shape[0]):
        _episode(i, n_steps, k0, count0, w0, pos0, dt, substeps, X, LT, PP, cfl, cin, G, kind,
                 off, W, S, delay, ring, noise, std, quant, qprev, vest, valpha, lim, alpha,
                 has_lag, REF, LN, JN, AR, CV, n_lines, L1, L2, mode, R, E2, EPS2, EMAX, TAU2,
                 TV, SAT, DIV, LAST, rec, RQ, RE, RT, RP, RF)  # fmt: skip


# A change in this file or a file its kernels call drops their numba cache (engine.notice).
_refresh_cache(globals(), _engine_sources("kernel.py"))
