"""The env's fast step: one compiled call for the ticks, one for the observation and reward.

:class:`contour_env.envs.core.BatchCore` steps a cohort on the compiled engine through
:class:`FastStep` where it can (:func:`fast_step_supported`: the ``"fast"`` engine on the lane
kernel, a Polyline, Circle or Lissajous contour, the feature groups of :data:`KNOWN_FEATURES`);
everywhere else (the numpy engine, the ``"v0.1"`` engine, the scalar kernel, other parametric
curves) it keeps its numpy path, which stays the reference. One agent step is then

1. one lane-kernel call for the ``agent_period`` ticks
   (:meth:`contour_env.engine.compiled.FastBatchSim.advance_sums`, its argument list built
   once per episode start), which also returns the reward's sums over the ticks (``|eps|``,
   ``|e1| + |e2|`` of the states after ticks 1 .. n-1, ``tau_j^2`` of every tick), and
2. one call of :func:`_post_step`, which computes from the new state, episode by episode: the
   sensor's measurement (``Sensor.peek``: the delayed, noisy, quantised state and the filtered
   velocity estimate), every observation group of ``obs_features``, the exact contour
   distance (:func:`contour_env.engine.kernel._signed_distance`; for a Lissajous curve
   :func:`contour_env.engine.lissajous.scalar_distance`, whose search differs from numpy's
   where the module's doc says) of the true and the measured tip, the reward terms, the
   failure checks and the info columns, into fresh arrays, and updates the core's previous
   actions and drawing state in place.

The single env (``BatchCore.step_one``) and the training mix run both in one compiled call where
they can (:mod:`contour_env.envs.mix_step`: ``OneStep``, ``MixStep``), on the same arrays.

Same operations in the same order as the numpy path (``BatchCore._observe``, ``_signals``,
``_feature_columns``, ``_failure``, ``_advance``); the results differ in the last bits where
numba's ``sin``/``cos`` round differently from numpy's SIMD ones and where the effort term sums
``tau^2 / scale^2`` instead of ``(tau / scale)^2`` (``tests/test_fast_step.py`` checks whole
episodes against ``engine="numpy"``). numba's cache tracks only this file's source; the
constants _post_step compiles in come from ``envs/config.py`` (``OBS_SCALES``,
``REWARD_SCALES``, ...) and the functions it calls from the engine's kernel files, so a change
in any of them drops this module's cache (:data:`CACHE_SOURCES`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from contour_env.engine.kernel import _signed_distance
from contour_env.engine.lissajous import scalar_distance
from contour_env.engine.notice import engine_sources as _engine_sources
from contour_env.engine.notice import refresh_cache as _refresh_cache
from contour_env.envs.config import (
    DEFAULT_REWARD_WEIGHTS,
    OBS_CLIP,
    OBS_FEATURES,
    OBS_SCALES,
    REWARD_SCALES,
    obs_layout,
    residual_action,
    residual_bound,
)
from contour_env.model.contours import Circle, Lissajous, Polyline

__all__ = ["FastStep", "fast_step_supported"]

_BIG = 1e6  # as core._BIG: the finite stand-in for non-finite reward terms
_CODE = {name: i for i, name in enumerate(OBS_FEATURES)}
#: The feature groups _post_step computes (any other one: the numpy path).
KNOWN_FEATURES = (
    "joint_error", "task_error", "contour_error", "direction", "preview", "corner",
    "joint_state", "base_torque", "sliding", "k_hat", "saturation", "prev_action", "time",
    "fault",
)  # fmt: skip
(_JOINT_ERROR, _TASK_ERROR, _CONTOUR_ERROR, _DIRECTION, _PREVIEW, _CORNER, _JOINT_STATE,
 _BASE_TORQUE, _SLIDING, _K_HAT, _SATURATION, _PREV_ACTION, _TIME, _FAULT,
 ) = (_CODE.get(f, -1 - i) for i, f in enumerate(KNOWN_FEATURES))  # fmt: skip
#: Termination codes of :func:`_post_step` (0: none), lowest priority first as in
#: ``BatchCore._failure``; :data:`REASONS` maps them to the names.
REASONS = (None, "contour_error", "joint_error", "joint_range", "joint_speed", "diverged")
_MODES = {"residual": 0, "torque": 1, "gains": 2}
# Layout of the integer and float parameter vectors of _post_step.
_I_PERIOD, _I_NTICKS, _I_MEASURED, _I_NOISY, _I_QUANT, _I_FD, _I_NLINES, _I_MODE = range(8)
_N_I = 8
_F_DT, _F_L1, _F_L2, _F_MAXEPS, _F_MAXE, _F_MAXDQ, _F_ELBOW = range(7)
_F_W = 7  # the reward weights, in DEFAULT_REWARD_WEIGHTS' order, start here
_N_W = len(DEFAULT_REWARD_WEIGHTS)
_N_F = _F_W + _N_W
#: Rows of :meth:`FastStep.step_raw`'s ``out`` holding the reward terms, in
#: DEFAULT_REWARD_WEIGHTS' order (the chattering and squared contour terms, added later, follow
#: the info columns).
TERM_ROWS = np.array([1, 2, 3, 4, 5, 6, 21, 22])
#: Rows of ``out``: the reward, 6 terms, 14 info columns, the chattering and squared contour terms.
OUT_ROWS = 23


def fast_step_supported(cfg, sim) -> bool:
    """Whether :class:`FastStep` runs this cohort's simulator: the ``"fast"`` engine on the
    lane kernel, a contour the kernels' distance knows (Polyline, Circle, Lissajous)."""
    from contour_env.engine.compiled import FastBatchSim

    return (
        cfg.engine == "fast"
        and isinstance(sim, FastBatchSim)
        and sim._use_lanes()
        and type(cfg.scenario.contour) in (Polyline, Circle, Lissajous)
        and all(f in KNOWN_FEATURES for f in cfg.obs_features)
    )


class FastStep:
    """The fast step of one cohort (a :class:`FastBatchSim` after its ``reset``).

    Built per episode start (the arrays it reads are the simulator's own, filled by its
    reset); :meth:`step` runs one agent step of every row and returns arrays over ``rows``.
    """

    def __init__(self, core, sim, scale: np.ndarray):
        cfg = core.cfg
        self.core, self.sim, self.cfg = core, sim, cfg
        n = sim.n
        self.scale = np.ascontiguousarray(scale, dtype=float)
        self.feats = np.array([_CODE[f] for f in cfg.obs_features], dtype=np.int64)
        self.frame_dim = len(obs_layout(cfg)[1])
        self.sums = np.zeros((n, 4))
        self.tv0 = np.zeros((n, 2))  # the torque's total variation before the step
        self.iv = np.zeros(_N_I, dtype=np.int64)
        self.fv = np.zeros(_N_F)
        sen = sim.sensor
        iv, fv = self.iv, self.fv
        iv[_I_PERIOD] = cfg.agent_period
        iv[_I_NTICKS] = core.n_ticks
        iv[_I_MEASURED] = int(cfg.observe == "measured")
        iv[_I_NOISY] = int(sen._noisy)
        iv[_I_QUANT] = int(sen._quant)
        iv[_I_FD] = int(sen.estimates_velocity)
        iv[_I_NLINES] = sim._n_lines
        iv[_I_MODE] = _MODES[cfg.action_mode]
        fv[_F_DT] = core.dt
        fv[_F_L1] = float(core.nominal.params.L1)
        fv[_F_L2] = float(core.nominal.params.L2)
        fv[_F_MAXEPS] = cfg.max_contour_error_m
        fv[_F_MAXE] = cfg.max_joint_error_rad
        fv[_F_MAXDQ] = cfg.max_joint_speed_rad_s
        fv[_F_ELBOW] = float(core._elbow)
        fv[_F_W:_N_F] = core.weights
        self.onset = _fault_onset(sim)
        self.noise = sen._noise if sen._noisy else np.zeros((1, n, 4))
        self.std = np.ascontiguousarray(sen._std) if sen._noisy else np.zeros((n, 4))
        self.applied = np.zeros((n, 2))
        self.r = np.zeros((n, 2))
        self.noisy = bool(sen._noisy)
        self._args: list | None = None  # _post_step's, built at the first step
        self.deadzone = cfg.residual_deadzone
        self.residual_scale = residual_bound(cfg, self.scale)
        self.kernel_mode = {"torque": 2, "gains": 0}.get(
            cfg.action_mode, 3 if cfg.residual_after_limit else 1
        )

    def step(self, act: np.ndarray, rows: np.ndarray, slots: np.ndarray):
        """One agent step with actions ``act`` (N, A) of every row; ``rows`` (M,): the live
        ones, in slots ``slots`` of the core. Updates the core's previous actions and drawing
        state of those slots; returns obs (M, D), reward (M,), termination codes (M,), reward
        terms (7, M), the info columns ``st`` (M, 14: q, dq, eps, e, fault, torque, p,
        truncated, finite), flags (3, M) bool (terminated, truncated, fault), the time and
        the number of episodes that ended."""
        obs, out, code, flags, t, n_done = self.step_raw(act, rows, slots)
        return obs, out[0], code, out[TERM_ROWS], out[7:21].T, flags, t, n_done

    def step_raw(self, act: np.ndarray, rows: np.ndarray, slots: np.ndarray):
        """:meth:`step` with its reward, terms and info columns as one array ``out`` (23, M):
        reward, the first 6 terms, the 14 info columns, then the chattering and squared contour
        terms."""
        core, cfg, sim = self.core, self.cfg, self.sim
        n_t = min(cfg.agent_period, sim.n_ticks - sim.k)
        mode = self.kernel_mode
        if mode == 2:  # torque
            np.multiply(act, self.scale, out=self.r)
        elif mode != 0:  # residual
            applied = act if self.deadzone == 0.0 else residual_action(act, self.deadzone)
            self.applied[:] = applied
            np.multiply(applied, self.residual_scale, out=self.r)
        else:  # gains
            g = core._gain_scale(act)
            sim.controller.set_gain_scale(
                {name: np.ascontiguousarray(g[:, i]) for i, name in enumerate(cfg.gains)}
            )
        sums = self.sums
        sums[:] = 0.0
        tv = sim.metrics.tv
        self.tv0[:] = tv
        sim.advance_sums(n_t, mode, self.r, sums)
        sen = sim.sensor
        if self.noisy and sen._pos >= sen.noise_chunk:
            sen._refill()  # the draws the next measure would make, as Sensor.peek does
        k = sim.k
        m = len(rows)
        obs = np.empty((m, self.frame_dim), dtype=np.float32)
        out = np.empty((OUT_ROWS, m))  # reward, 6 terms, st's 14 columns, the last 2 terms
        code = np.empty(m, dtype=np.int64)
        flags = np.empty((3, m), dtype=np.bool_)
        a = self._args
        if a is None:
            a = self._args = self._post_args()
        a[3], a[4], a[5], a[6], a[7], a[8] = (
            rows,
            slots,
            k,
            sen._w,
            sen._pos if self.noisy else 0,
            n_t,
        )
        a[30], a[36], a[37], a[38], a[39], a[40] = act, obs, out, code, flags, tv
        n_done = _post_step(*a)
        return obs, out, code, flags, k * core.dt, n_done

    def _post_args(self) -> list:
        """:func:`_post_step`'s arguments: the arrays of this episode batch (updated in place
        by the kernels and by :func:`_post_step`) and None where :meth:`step_raw` puts this
        step's (rows, slots, k, w, pos, n_t; act; obs, out, code, flags)."""
        core, sim, sen = self.core, self.sim, self.sim.sensor
        a = [
            self.iv, self.fv, self.feats, None, None, None, None, None, None, sim._X,
            sim._LAST, self.sums, self.scale, sim._lim, sim.diverged, sen._ring, sim._delay,
            self.noise, self.std, sim._quant, sen._qprev, sen._v, sim._valpha, core._fast_ref,
            core._corner, core._preview_ticks, sim._LN, sim._JN, sim._AR, self.onset, None,
            core.prev_action, self.applied, core._draw_q, core._draw_k, core._draw_fault,
            None, None, None, None, sim.metrics.tv, self.tv0, sim._CV,
        ]  # fmt: skip
        assert len(a) == 43 and a[29] is self.onset and a[31] is core.prev_action
        return a


def _fault_onset(sim) -> np.ndarray:
    """(N,) the earliest fault onset of each episode [s] (inf: none), as the kernels' fault
    record reads it from the world table (kinds >= K_PAPER hold the onset first)."""
    from contour_env.engine.lanes import K_PAPER

    onset = np.full(sim.n, np.inf)
    for c in range(sim._kind.shape[0]):
        if sim._kind[c] >= K_PAPER:
            onset = np.minimum(onset, sim._W[:, sim._off[c]])
    return onset


def reference_table(ref) -> np.ndarray:
    """(K + 1, 12) the reference per tick for :func:`_post_step`: qd, dqd, pd, vd, the normal
    and the direction (the unit tangent, ``(n_y, -n_x)``)."""
    d = ref.normal
    return np.ascontiguousarray(
        np.concatenate([ref.qd, ref.dqd, ref.pd, ref.vd, d, d[:, 1:2], -d[:, 0:1]], axis=1)
    )


_SC = OBS_SCALES
_S_E, _S_DE, _S_DP, _S_DV = _SC["e"], _SC["de"], _SC["dp"], _SC["dv"]
_S_EPS, _S_DEPS, _S_PRE, _S_Q, _S_DQ = _SC["eps"], _SC["deps"], _SC["preview"], _SC["q"], _SC["dq"]
_S_S, _S_K = _SC["s"], _SC["k_hat"]
_R_C, _R_J = REWARD_SCALES["contour_m"], REWARD_SCALES["joint_rad"]
_CLIP = float(OBS_CLIP)


@njit(cache=True, inline="always")
def _fk(q0, q1, L1, L2):
    q12 = q0 + q1
    s1, c1, s12, c12 = math.sin(q0), math.cos(q0), math.sin(q12), math.cos(q12)
    return L1 * c1 + L2 * c12, L1 * s1 + L2 * s12, s1, c1, s12, c12


@njit(cache=True, inline="always")
def _term(x):
    """nan_to_num(nan=BIG, posinf=BIG) then clip to [0, BIG]."""
    if x != x or x == np.inf:
        return _BIG
    return 0.0 if x < 0.0 else (_BIG if x > _BIG else x)


@njit(cache=True, inline="always")
def _distance(px, py, LN, JN, AR, n_lines, CV, curve):
    """The exact signed distance of the tip to the contour, as the kernels take it: from the
    Lissajous table CV, or from the pieces of a Polyline or Circle."""
    if curve:
        return scalar_distance(px, py, CV)
    return _signed_distance(px, py, LN, JN, AR, n_lines)


@njit(cache=True)
def _post_step(iv, fv, feats, rows, slots, k, w, pos, n_t, X, LAST, SUMS, scale, lim,  # noqa: C901
               diverged, ring, delay, noise, std, quant, qprev, vest, valpha, REF, corner,
               preview, LN, JN, AR, onset, act, prev, applied, draw_q, draw_k, draw_fault, obs,
               out, code, flags, tv, tv0, CV):  # fmt: skip
    n_ticks = iv[_I_NTICKS]
    curve = CV.shape[0] > 0  # a Lissajous contour: its distance from its table CV
    kk = k if k < n_ticks else n_ticks
    remaining = -((-(n_ticks - k)) // iv[_I_PERIOD])
    at_end = k >= n_ticks
    measured = iv[_I_MEASURED] != 0
    noisy = iv[_I_NOISY] != 0
    has_quant = iv[_I_QUANT] != 0
    fd = iv[_I_FD] != 0
    n_lines = iv[_I_NLINES]
    amode = iv[_I_MODE]
    dt, L1, L2 = fv[_F_DT], fv[_F_L1], fv[_F_L2]
    t = k * dt
    tfrac = t / (n_ticks * dt)
    n_done = 0
    elbow = fv[_F_ELBOW]
    nring = ring.shape[0]
    n_act = act.shape[1]
    qd0, qd1, dqd0, dqd1 = REF[kk, 0], REF[kk, 1], REF[kk, 2], REF[kk, 3]
    pd0, pd1, vd0, vd1 = REF[kk, 4], REF[kk, 5], REF[kk, 6], REF[kk, 7]
    nr0, nr1 = REF[kk, 8], REF[kk, 9]
    for j in range(rows.shape[0]):
        i = rows[j]
        slot = slots[j]
        q0, q1, v0, v1 = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        # The true signals (reward, termination, info).
        e0 = q0 - qd0
        e1 = q1 - qd1
        p0, p1, _, _, _, _ = _fk(q0, q1, L1, L2)
        fin_p = math.isfinite(p0) and math.isfinite(p1)
        eps = _distance(p0, p1, LN, JN, AR, n_lines, CV, curve) if fin_p else np.inf
        # What the agent sees: the sensor's measurement now (Sensor.peek), or the true state.
        m0, m1, mv0, mv1 = q0, q1, v0, v1
        if measured:
            d = delay[i] if delay.shape[0] > 0 else 0
            rs = (w - d) % nring
            if rs != w:
                m0, m1, mv0, mv1 = (
                    ring[rs, i, 0],
                    ring[rs, i, 1],
                    ring[rs, i, 2],
                    ring[rs, i, 3],
                )
            if noisy:
                m0 = m0 + std[i, 0] * noise[pos, i, 0]
                m1 = m1 + std[i, 1] * noise[pos, i, 1]
                mv0 = mv0 + std[i, 2] * noise[pos, i, 2]
                mv1 = mv1 + std[i, 3] * noise[pos, i, 3]
            if has_quant:
                m0 = quant[i, 0] * np.rint(m0 / quant[i, 0]) if quant[i, 2] != 0.0 else m0
                m1 = quant[i, 1] * np.rint(m1 / quant[i, 1]) if quant[i, 3] != 0.0 else m1
            if fd:
                raw0 = (m0 - qprev[i, 0]) / dt
                raw1 = (m1 - qprev[i, 1]) / dt
                mv0 = vest[i, 0] + valpha[i, 0] * (raw0 - vest[i, 0])
                mv1 = vest[i, 1] + valpha[i, 1] * (raw1 - vest[i, 1])
        s0_, s1_ = m0, m1
        if measured and (m0 != q0 or m1 != q1 or mv0 != v0 or mv1 != v1):
            sp0, sp1, sn1, cs1, sn12, cs12 = _fk(m0, m1, L1, L2)
            fin_s = math.isfinite(sp0) and math.isfinite(sp1)
            seps = _distance(sp0, sp1, LN, JN, AR, n_lines, CV, curve) if fin_s else np.inf
        else:
            sp0, sp1, sn1, cs1, sn12, cs12 = _fk(q0, q1, L1, L2)
            seps = eps
            s0_, s1_ = q0, q1
        se0 = s0_ - qd0
        se1 = s1_ - qd1
        sde0 = mv0 - dqd0
        sde1 = mv1 - dqd1
        j00 = -L1 * sn1 - L2 * sn12
        j01 = -L2 * sn12
        j10 = L1 * cs1 + L2 * cs12
        j11 = L2 * cs12
        vv0 = j00 * mv0 + j01 * mv1
        vv1 = j10 * mv0 + j11 * mv1
        dp0 = sp0 - pd0
        dp1 = sp1 - pd1
        dv0 = vv0 - vd0
        dv1 = vv1 - vd1
        # The observation, group by group in the config's order.
        c = 0
        fin_o = True
        for f in feats:
            if f == _JOINT_ERROR:
                vals = (se0 / _S_E, se1 / _S_E, sde0 / _S_DE, sde1 / _S_DE)
                for x in vals:
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _TASK_ERROR:
                vals = (dp0 / _S_DP, dp1 / _S_DP, dv0 / _S_DV, dv1 / _S_DV)
                for x in vals:
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _CONTOUR_ERROR:
                vals3 = (
                    (dp0 * nr0 + dp1 * nr1) / _S_EPS,
                    (dv0 * nr0 + dv1 * nr1) / _S_DEPS,
                    seps / _S_EPS,
                )
                for x in vals3:
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _DIRECTION:
                for x in (REF[kk, 10], REF[kk, 11]):
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _PREVIEW:
                for h in range(preview.shape[0]):
                    idx = kk + preview[h]
                    idx = n_ticks if idx > n_ticks else idx
                    for x in ((REF[idx, 4] - sp0) / _S_PRE, (REF[idx, 5] - sp1) / _S_PRE):
                        fin_o = fin_o and math.isfinite(x)
                        obs[j, c] = _clipo(x)
                        c += 1
            elif f == _CORNER:
                x = corner[kk]
                fin_o = fin_o and math.isfinite(x)
                obs[j, c] = _clipo(x)
                c += 1
            elif f == _JOINT_STATE:
                vals = (s0_ / _S_Q, s1_ / _S_Q, mv0 / _S_DQ, mv1 / _S_DQ)
                for x in vals:
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _BASE_TORQUE or f == _SLIDING or f == _K_HAT:
                if f == _BASE_TORQUE:
                    x0, x1 = LAST[i, 5] / scale[i, 0], LAST[i, 6] / scale[i, 1]
                elif f == _SLIDING:
                    x0, x1 = LAST[i, 9] / _S_S, LAST[i, 10] / _S_S
                else:
                    x0, x1 = X[i, 4] / _S_K, X[i, 5] / _S_K
                for x in (x0, x1):
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _SATURATION:  # the base command at the torque limit, per joint
                obs[j, c] = 1.0 if abs(LAST[i, 5]) >= lim[i, 0] else 0.0
                obs[j, c + 1] = 1.0 if abs(LAST[i, 6]) >= lim[i, 1] else 0.0
                c += 2
            elif f == _PREV_ACTION:  # this step's action
                for a in range(n_act):
                    x = act[i, a]
                    fin_o = fin_o and math.isfinite(x)
                    obs[j, c] = _clipo(x)
                    c += 1
            elif f == _TIME:
                fin_o = fin_o and math.isfinite(tfrac)
                obs[j, c] = _clipo(tfrac)
                c += 1
            else:  # _FAULT
                obs[j, c] = 1.0 if onset[i] <= t else 0.0
                c += 1
        # Termination (BatchCore._failure: later checks overwrite earlier ones).
        r = 0
        if not (abs(eps) <= fv[_F_MAXEPS]):
            r = 1
        if not (abs(e0) <= fv[_F_MAXE] and abs(e1) <= fv[_F_MAXE]):
            r = 2
        if not (abs(q0) <= 2 * math.pi and elbow * q1 > 0 and elbow * q1 < math.pi):
            r = 3
        if not (abs(v0) <= fv[_F_MAXDQ] and abs(v1) <= fv[_F_MAXDQ]):
            r = 4
        if diverged[i] or not fin_o:
            r = 5
        code[j] = r
        trunc = at_end and r == 0
        n_done += 1 if (r != 0 or trunc) else 0
        # Reward terms (BatchCore._advance).
        t0 = (SUMS[i, 0] + abs(eps)) / (n_t * _R_C)
        t1 = (SUMS[i, 1] + abs(e0) + abs(e1)) / (n_t * _R_J)
        t2 = SUMS[i, 2] / (scale[i, 0] * scale[i, 0]) + SUMS[i, 3] / (scale[i, 1] * scale[i, 1])
        t2 = t2 / n_t
        da = act[i, 0] - prev[slot, 0]
        t3 = da * da
        for a in range(1, n_act):
            da = act[i, a] - prev[slot, a]
            t3 += da * da
        for a in range(n_act):
            prev[slot, a] = act[i, a]
        t4 = float(remaining) if r != 0 else 0.0
        t5 = 0.0
        if amode == 0:
            t5 = applied[i, 0] * applied[i, 0] + applied[i, 1] * applied[i, 1]
        t6 = ((tv[i, 0] - tv0[i, 0]) / scale[i, 0] + (tv[i, 1] - tv0[i, 1]) / scale[i, 1]) / n_t
        t0, t1, t2, t3, t4, t5 = _term(t0), _term(t1), _term(t2), _term(t3), _term(t4), _term(t5)
        t6 = _term(t6)
        t7 = _term(t0 * t0)  # as BatchCore._advance: the clipped contour term, squared, clipped
        out[1, j], out[2, j], out[3, j] = t0, t1, t2
        out[4, j], out[5, j], out[6, j] = t3, t4, t5
        out[21, j], out[22, j] = t6, t7
        wr = fv[_F_W:_N_F]
        rw = -(wr[0] * t0 + wr[1] * t1 + wr[2] * t2 + wr[3] * t3)
        out[0, j] = rw - (wr[4] * t4 + wr[5] * t5 + wr[6] * t6 + wr[7] * t7)
        # Info columns: q dq eps e fault torque p truncated finite; flags; drawing state.
        fault = onset[i] <= t
        out[7, j], out[8, j], out[9, j], out[10, j] = q0, q1, v0, v1
        out[11, j], out[12, j], out[13, j] = eps, e0, e1
        out[14, j] = 1.0 if fault else 0.0
        out[15, j], out[16, j] = LAST[i, 3], LAST[i, 4]
        out[17, j], out[18, j] = p0, p1
        out[19, j] = 1.0 if trunc else 0.0
        out[20, j] = 1.0 if fin_o else 0.0
        flags[0, j] = r != 0
        flags[1, j] = trunc
        flags[2, j] = fault
        draw_q[slot, 0] = q0
        draw_q[slot, 1] = q1
        draw_k[slot] = kk
        draw_fault[slot] = fault
    return n_done


@njit(cache=True, inline="always")
def _clipo(x):
    """One observation entry as the numpy path leaves it: nan_to_num (nan 0, +-inf to the
    clip) then clipped to +-OBS_CLIP."""
    if x != x:
        return 0.0
    return -_CLIP if x < -_CLIP else (_CLIP if x > _CLIP else x)


#: The files whose code or constants _post_step compiles in: a change in one of them drops its
#: numba cache (numba itself checks this file's alone).
CACHE_SOURCES = [
    *_engine_sources("kernel.py"),
    __file__,
    __file__.replace("fast_step.py", "config.py"),
]
_refresh_cache(globals(), CACHE_SOURCES)
