"""The training mix's fused step: every scenario's agent step in one compiled call.

:class:`contour_env.learn.vec.ScenarioMixVecEnv` holds one batched env per scenario, each on
its own simulators (one per cohort: the episodes that started together). Stepping them one
after the other costs, per scenario, a lane-kernel call, a
:func:`~contour_env.envs.fast_step._post_step` call and tens of microseconds of Python around
them (``FastStep.step_raw``, ``BatchCore.step``, SB3's ``step_wait``): on the v2 train mix (8
scenarios of 8 envs) that Python was two thirds of the step. :class:`MixStep` instead runs one
compiled call, :func:`_mix_run`, that for every cohort (one after the other; across numba's
threads with ``prange`` in :func:`_mix_run_threads`, ``threads > 1``, see :class:`MixStep`):

1. takes its envs' actions from the mix's action array and makes the kernel's torque command
   (the residual with its dead zone and bound, or the torque override), as ``step_raw`` does;
2. runs the lane kernel (:func:`contour_env.engine.lanes._block`) for the agent period, with
   the reward's sums, on the argument list ``FastBatchSim.advance_sums`` built;
3. runs :func:`~contour_env.envs.fast_step._post_step` (observation, reward terms, failure
   checks, info columns) into the cohort's own arrays;
4. pushes the observation history (``obs_history > 1``) as ``ObsHistory.push`` does, and
   writes the observations, float32 rewards and dones to the mix's arrays, at its envs' places.

The same functions on the same arrays in the same order as the per-scenario path, so the
results are the same bit for bit (``tests/test_mix_step.py`` steps both side by side, through
episode ends, early terminations, noise refills and resets). Python keeps what is rare. A
cohort the fused call cannot take steps the per-scenario way that step (:meth:`MixStep._entry`
says when): its first step after a reset (which builds the argument lists), a step that
reaches the end of the sensor's noise chunk (the next chunk is drawn in Python), and always
for the gains action mode, the numpy engine, ``infos="step"`` and drawn paths. A cohort where
an episode ended gets its metrics, infos, ``terminal_observation`` and reset from the same
Python code as before (``BatchCore._fast_result``, ``ContourTrackingSB3VecEnv._finish``).

:class:`OneStep` runs the same call for the single env (``gym.make("ContourTracking-v0")``,
:meth:`~contour_env.envs.core.BatchCore.step_one`) on its one cohort, in place of
``FastStep.step_raw``'s two compiled calls and the Python between them, with the same ways out.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numba import njit, prange
from numba.typed import List

from contour_env.engine.lanes import BLOCK, _block
from contour_env.engine.notice import refresh_cache as _refresh_cache
from contour_env.envs.fast_step import CACHE_SOURCES as _FAST_STEP_SOURCES
from contour_env.envs.fast_step import OUT_ROWS, _post_step

__all__ = ["MixStep", "OneStep"]

# Columns of the per-scenario integer parameters of _mix_run (one row per scenario).
_P_USE, _P_K, _P_COUNT, _P_W, _P_POS, _P_NT, _P_NRING, _P_NOISY, _P_KMODE, _P_HIST = range(10)
_N_P = 10
# Indices into the post-step argument tuple (_post_step's arguments).
_A_ROWS, _A_SLOTS, _A_ACT, _A_OBS, _A_OUT, _A_CODE, _A_FLAGS, _A_TV = 3, 4, 30, 36, 37, 38, 39, 40


class _Entry:
    """One cohort's compiled-call arguments: valid while its step objects and live rows last."""

    __slots__ = ("s", "c", "fast", "kargs", "pargs", "version", "sim", "sen", "noisy", "chunk",
                 "period", "statics", "kt", "pt", "xt", "rows", "slots", "ok", "place")  # fmt: skip


def _valid(c) -> bool:
    """Whether cohort ``c``'s step objects hold what the fused call reads: the per-scenario
    path has stepped it once since its reset (so the argument lists exist) and the kernel's
    arguments are those of its action mode."""
    fast = c.fast
    if fast is None or fast._args is None:
        return False
    call = fast.sim._sum_call
    return (
        call is not None and call[0][call[1]] is fast.r and call[0][call[1] - 1] == fast.kernel_mode
    )


class _Fused:
    """The compiled call's state, shared by :class:`MixStep` and :class:`OneStep`: the entries
    of the cohorts of ``cores`` (one :class:`~contour_env.envs.core.BatchCore` per scenario,
    whose envs are ``groups[s]`` of the caller's arrays), their places in the typed lists, and
    the per-place parameters."""

    def __init__(self, cores, groups, act_dim: int, threads: int = 1):
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"fused_threads must be an integer >= 1, got {threads!r}")
        # numba's threads for the compiled call, at most its pool's size. Default 1, no thread
        # pool: an OpenMP pool spins after each call, which starves PyTorch and any training
        # run beside it (two PPO runs side by side on 2 cores ran 4-10x slower).
        self.threads = min(int(threads), numba.config.NUMBA_NUM_THREADS)
        self.cores = list(cores)
        self.groups = [np.ascontiguousarray(g, dtype=np.int64) for g in groups]
        self.act_dim = int(act_dim)
        self.params = np.zeros((0, _N_P), dtype=np.int64)
        self.fparams = np.zeros((0, 1))
        self.ndone = np.zeros(0, dtype=np.int64)
        self._entries: dict[int, _Entry] = {}  # by id of the cohort (the entry holds it)
        self._at: list[_Entry | None] = []  # the entry at each place of the typed lists
        self._kl = self._pl = self._xl = None  # the typed lists, built with the first entry
        self._sig: tuple | None = None  # the argument types of every entry (see _signature)
        self._call = None  # OneStep: _mix_run's compiled function for its argument types

    def _entry(self, s: int, c) -> _Entry | None:
        """Cohort ``c``'s entry if the fused call can take its next step, else None."""
        e = self._entries.get(id(c))
        fast = c.fast
        if (
            e is None
            or e.c is not c
            or e.version != c.version
            or e.fast is not fast
            or e.pargs is not fast._args
            or e.kargs is not e.sim._sum_call[0]
        ):
            if not _valid(c):
                return None
            e = self._build(s, c)
        if not e.ok:
            return None
        sim = e.sim
        if not sim._ctrl_in_x or sim.k >= sim.n_ticks:
            return None
        if e.noisy and e.sen._pos + min(e.period, sim.n_ticks - sim.k) >= e.chunk:
            return None  # the step refills the sensor's noise: the per-scenario way
        return e

    def _build(self, s: int, c) -> _Entry:
        fast = c.fast
        sim = fast.sim
        a = sim._sum_call[0]
        if len(a) != 52 or a[42] is not sim.metrics.tv:
            raise RuntimeError("FastBatchSim._kernel_args changed: update envs.mix_step")
        e = _Entry()
        e.s = s
        old = self._entries.get(id(c))  # a rebuilt cohort keeps its place (MixStep._claim)
        e.place = old.place if old is not None else -1
        e.c, e.fast, e.kargs, e.pargs, e.version = c, fast, a, fast._args, c.version
        e.sim, e.sen, e.noisy = sim, sim.sensor, bool(fast.noisy)
        e.chunk, e.period = sim.sensor.noise_chunk, int(fast.cfg.agent_period)
        e.kt = (*a[5:], fast.sums)
        e.rows = rows = np.ascontiguousarray(np.flatnonzero(c.live), dtype=np.int64)
        e.slots = slots = np.ascontiguousarray(c.slots[rows], dtype=np.int64)
        pt = list(fast._args)
        n, m = sim.n, len(rows)
        pt[_A_ROWS], pt[_A_SLOTS] = rows, slots
        pt[5] = pt[6] = pt[7] = pt[8] = 0  # k, w, pos, n_t: from the parameters
        pt[_A_ACT] = np.zeros((n, self.act_dim))
        pt[_A_OBS] = np.zeros((m, fast.frame_dim), dtype=np.float32)
        pt[_A_OUT] = np.zeros((OUT_ROWS, m))
        pt[_A_CODE] = np.zeros(m, dtype=np.int64)
        pt[_A_FLAGS] = np.zeros((3, m), dtype=np.bool_)
        pt[_A_TV] = sim.metrics.tv
        e.pt = tuple(pt)
        hist = self.cores[s].history
        frames = hist._frames if hist.k > 1 else np.zeros((0, 1, fast.frame_dim), np.float32)
        rscale = np.ascontiguousarray(np.broadcast_to(fast.residual_scale, (n, 2)), dtype=float)
        env = np.ascontiguousarray(self.groups[s][slots])
        e.xt = (env, rscale, fast.scale, fast.applied, fast.r, frames, fast.tv0)
        e.statics = (
            sim.sensor._ring.shape[0],
            int(e.noisy),
            fast.kernel_mode,
            hist.k,
            fast.deadzone,
        )
        sig = _signature((e.kt, e.pt, e.xt))
        if self._sig is None:
            self._sig = sig
        e.ok = sig == self._sig  # one typed list holds one type of entry
        self._entries[id(c)] = e
        return e

    def _place(self, u: int, e: _Entry) -> None:
        """Put entry ``e`` at place ``u`` of the typed lists and its constants in row ``u`` of
        the parameters (places appended as needed)."""
        if len(self._at) <= u:
            if self._kl is None:
                self._kl, self._pl, self._xl = _new_lists(e.kt, e.pt, e.xt)
            else:
                _append(self._kl, self._pl, self._xl, e.kt, e.pt, e.xt)
            self._at.append(e)
            k = len(self._at)
            p, fp = np.zeros((k, _N_P), dtype=np.int64), np.zeros((k, 1))
            p[: k - 1], fp[: k - 1] = self.params, self.fparams
            self.params, self.fparams, self.ndone = p, fp, np.zeros(k, dtype=np.int64)
        elif self._at[u] is not e:
            _put(self._kl, self._pl, self._xl, u, e.kt, e.pt, e.xt)
            self._at[u] = e
        else:
            return
        nring, noisy, kmode, hist, dz = e.statics
        row = self.params[u]
        row[_P_NRING], row[_P_NOISY], row[_P_KMODE], row[_P_HIST] = nring, noisy, kmode, hist
        self.fparams[u, 0] = dz

    def __getstate__(self) -> dict:
        """Pickled (``copy.deepcopy``, ``pickle``) without the typed lists and entries, which
        numba cannot pickle: the copy builds its own at its cohorts' next steps."""
        state = self.__dict__.copy()
        state.update(_entries={}, _at=[], _kl=None, _pl=None, _xl=None, _sig=None, _call=None)
        state.update(params=np.zeros((0, _N_P), dtype=np.int64), fparams=np.zeros((0, 1)))
        state.update(ndone=np.zeros(0, dtype=np.int64))
        return state

    @staticmethod
    def _counters(e: _Entry) -> tuple:
        """Entry ``e``'s parameters that change every step: use, k, count, w, pos, n_t."""
        sim, sen = e.sim, e.sen
        k = sim.k
        nt = min(e.period, sim.n_ticks - k)
        return (1, k, sim.metrics.count, sen._w, sen._pos if e.noisy else 0, nt)

    @staticmethod
    def _advance(e: _Entry, counters: tuple) -> None:
        """Entry ``e``'s simulator counters after the call, as ``advance_sums`` leaves them."""
        _, k, count, w, pos, nt = counters
        sim, sen = e.sim, e.sen
        sim.k = k + nt
        sim.metrics.count = count + nt
        sen._w = (w + nt) % sen._ring.shape[0]
        if e.noisy:
            sen._pos = pos + nt
        sim._last = None


class MixStep(_Fused):
    """The fused step of a :class:`~contour_env.learn.vec.ScenarioMixVecEnv` (see the module
    docstring): the unit of the compiled call is a cohort (the episodes of one scenario that
    started together, one simulator); every other cohort steps the per-scenario way."""

    def __init__(self, subs, groups, act_dim: int, threads: int = 1):
        self.subs = list(subs)
        super().__init__([sub._core for sub in self.subs], groups, act_dim, threads)
        self.eligible = [
            not (sub._all_infos or sub._core.track_path or sub.config.action_mode == "gains")
            for sub in self.subs
        ]  # whether a scenario's steps can ever take the fused call
        self.fused_steps = 0  # cohort steps taken by the fused call
        self.slow_steps = 0  # scenario steps taken the per-scenario way

    @property
    def cohorts(self) -> int:
        """The cohorts now, over every scenario: one simulator each, a compiled call's unit.
        An episode that ends before its cohort's (an early termination) starts a cohort of its
        own, so a long run's count grows from one per scenario."""
        return sum(len(sub._core._cohorts) for sub in self.subs)

    # ---------------------------------------------------------------- the step
    def step(self, actions: np.ndarray, obs: np.ndarray, rew: np.ndarray, done: np.ndarray):
        """One step of the mix with ``actions`` (N, A) float64 clipped to [-1, 1]: fills
        ``obs``, ``rew`` and ``done`` (the mix's arrays, env order) and returns the infos of
        the envs that have any, as {env index: info}."""
        units: list[_Entry] = []
        slow: list[tuple[int, Any]] = []  # (scenario, its slots to step the other way)
        for s, sub in enumerate(self.subs):
            if not self.eligible[s]:
                slow.append((s, None))
                continue
            cohorts = sub._core._cohorts
            if len(cohorts) == 1:  # the usual case: one cohort, every env of the scenario
                e = self._entry(s, cohorts[0])
                if e is None:
                    slow.append((s, None))
                else:
                    units.append(e)
                continue
            rest = []
            for c in cohorts:
                e = self._entry(s, c)
                if e is None:
                    rest.append(c.slots[c.live])
                else:
                    units.append(e)
            if rest:
                slow.append((s, np.concatenate(rest)))
        infos: dict[int, dict] = {}
        if units:
            self._fused(units, actions, obs, rew, done, infos)
        for s, slots in slow:
            self._slow(s, slots, actions, obs, rew, done, infos)
        self.fused_steps += len(units)
        self.slow_steps += len(slow)
        if len(self._entries) > 4 * len(self.subs):  # drop the entries of cohorts gone
            live = {id(c) for sub in self.subs for c in sub._core._cohorts}
            self._entries = {k: v for k, v in self._entries.items() if k in live}
        return infos

    def _fused(self, units: list[_Entry], actions, obs, rew, done, infos) -> None:
        nd = self._run(units, actions, obs, rew, done)
        if nd.any():
            for u in np.flatnonzero(nd).tolist():
                self._ended(units[u], int(nd[u]), obs, infos)

    def _claim(self) -> int:
        """A place of the typed lists for a new entry: the first that no live cohort's entry
        holds (a cohort gone frees its place, usually for the one that replaced it), else a
        new one."""
        live = {id(c) for sub in self.subs for c in sub._core._cohorts}
        held = {e.place for key, e in self._entries.items() if key in live}
        return next((u for u in range(len(self._at)) if u not in held), len(self._at))

    def _run(self, units: list[_Entry], actions, obs, rew, done) -> np.ndarray:
        """The compiled call on ``units``: returns the number of episodes that ended in each.
        Each entry keeps its place from step to step, so the typed lists change only where a
        cohort is new or rebuilt (a write is a compiled call of about 20 us)."""
        for e in units:
            if e.place < 0:
                e.place = self._claim()
            self._place(e.place, e)
        p = self.params
        m = len(units)
        places = [e.place for e in units]
        counters = [self._counters(e) for e in units]
        if places == list(range(m)):  # the usual case: units in place order from place 0
            p[:m, :_P_NRING] = counters
            p[m:, _P_USE] = 0
            nd = slice(0, m)
        else:
            p[:, _P_USE] = 0
            p[places, :_P_NRING] = counters
            nd = places
        args = (self._kl, self._pl, self._xl, p, self.fparams, actions, obs, rew, done, self.ndone)
        if self.threads == 1:
            _mix_run(*args)
        else:
            before = numba.get_num_threads()
            numba.set_num_threads(self.threads)
            try:
                _mix_run_threads(*args)
            finally:
                numba.set_num_threads(before)
        for e, c in zip(units, counters, strict=True):
            self._advance(e, c)
        return self.ndone[nd]

    def _ended(self, e: _Entry, n_done: int, obs, infos) -> None:
        """Cohort ``e.c`` after a fused step in which episodes ended: the per-scenario path's
        metrics, infos, terminal observations and resets (its envs' rows of ``obs`` updated)."""
        c = e.c
        sub = self.subs[e.s]
        core = sub._core
        pt = e.pt
        out = (pt[_A_OBS].copy(), pt[_A_OUT].copy(), pt[_A_CODE].copy(), pt[_A_FLAGS].copy())
        t = e.sim.k * core.dt
        o, r, te, tr, info, met = core._fast_result(c, e.rows, e.slots, *out, t, n_done)
        env = e.xt[0]
        slots = e.slots.copy()  # retiring the ended rows changes the cohort's own
        sb = core._whole_done(slots, obs[env], r, te, tr, info, met)
        o2, _, _, inf = sub._finish(sb, slots)
        obs[env] = o2
        for j, i in enumerate(env.tolist()):
            if inf[j]:
                infos[i] = inf[j]

    def _slow(self, s: int, slots, actions, obs, rew, done, infos) -> None:
        """Scenario ``s``'s envs ``slots`` (None: all) stepped the per-scenario way."""
        sub, g = self.subs[s], self.groups[s]
        if slots is None:
            sub.step_async(actions[g])
            o, r, d, inf = sub.step_wait()
            env = g
        else:
            env = g[slots]
            sb = sub._core.step(slots, actions[env])
            o, r, d, inf = sub._finish(sb, slots)
        obs[env], rew[env], done[env] = o, r, d
        for j, i in enumerate(env):
            if inf[j]:
                infos[int(i)] = inf[j]


class OneStep(_Fused):
    """The fused call for a one-slot core: the step of ``gym.make("ContourTracking-v0")``
    (:meth:`contour_env.envs.core.BatchCore.step_one`). One compiled call per step in place of
    ``FastStep.step_raw``'s kernel and post-step calls and the Python between them: the same
    functions on the same arrays, so the same steps bit for bit. Never in the gains action
    mode, whose gains Python sets (as :class:`MixStep`)."""

    def __init__(self, core, act_dim: int):
        super().__init__([core], [np.zeros(1, dtype=np.int64)], act_dim)
        self.eligible = core.cfg.action_mode != "gains"
        self.fused_steps = 0  # steps taken by the fused call
        self._rew = np.zeros(1, dtype=np.float32)
        self._done = np.zeros(1, dtype=np.bool_)

    def step(self, c, act: np.ndarray):
        """Cohort ``c``'s step with ``act`` (1, A) float64 in [-1, 1], or None where the fused
        call cannot take it (then step it the per-scenario way): ``(obs (1, D) float32,
        out (OUT_ROWS,) float64, termination code, flags (3,) bool, n_done)``, each this
        step's own."""
        e = self._entry(0, c) if self.eligible else None
        if e is None:
            return None
        if len(self._entries) > 1:  # keep only this cohort's entry
            self._entries = {id(c): e}
        self._place(0, e)
        counters = self._counters(e)
        p = self.params
        p[0, :_P_NRING] = counters
        obs = np.empty((1, c.fast.frame_dim), dtype=np.float32)
        args = (self._kl, self._pl, self._xl, p, self.fparams, act, obs, self._rew, self._done,
                self.ndone)  # fmt: skip
        call = self._call
        if call is not None and act.dtype == np.float64 and act.flags.c_contiguous:
            call(*args)
        else:
            _mix_run(*args)
            if call is None:
                self._call = _compiled(_mix_run, args)
        self._advance(e, counters)
        n_done = int(self.ndone[0])
        self.fused_steps += 1
        pt = e.pt
        return obs, pt[_A_OUT][:, 0].copy(), int(pt[_A_CODE][0]), pt[_A_FLAGS][:, 0].copy(), n_done


@njit(cache=True, inline="always")  # inlined: one loop body for the serial and the threaded run
def _mix_one(s, KL, PL, XL, P, FP, acts, obs_env, rew_env, done_env, ndone):  # noqa: C901
    """One cohort's fused step (place ``s`` of the typed lists; see the module docstring)."""
    kt, pt, xt = KL[s], PL[s], XL[s]
    g, rscale, scale, applied, r, frames, tv0 = xt
    act, rows = pt[_A_ACT], pt[_A_ROWS]
    n = act.shape[0]  # the simulator's rows (retired ones run on with zero actions)
    na = act.shape[1]
    for j in range(n):
        for a in range(na):
            act[j, a] = 0.0
    for j in range(rows.shape[0]):
        for a in range(na):
            act[rows[j], a] = acts[g[j], a]
    kmode = P[s, _P_KMODE]
    if kmode == 2:  # torque override: act * scale
        for j in range(n):
            for a in range(2):
                r[j, a] = act[j, a] * scale[j, a]
    elif kmode != 0:  # residual: residual_action(act, deadzone) * bound
        dz = FP[s, 0]
        for j in range(n):
            for a in range(2):
                x = act[j, a]
                if dz != 0.0:
                    x = np.sign(x) * (max(abs(x) - dz, 0.0) / (1.0 - dz))
                applied[j, a] = x
                r[j, a] = x * rscale[j, a]
    sums = kt[47]
    tv = kt[37]
    for j in range(n):
        for c in range(4):
            sums[j, c] = 0.0
        tv0[j, 0] = tv[j, 0]
        tv0[j, 1] = tv[j, 1]
    nt, k0, cnt0, w0 = P[s, _P_NT], P[s, _P_K], P[s, _P_COUNT], P[s, _P_W]
    pos0 = P[s, _P_POS]
    for lo in range(0, n, BLOCK):
        hi = min(n, lo + BLOCK)
        _block(lo, hi, nt, k0, cnt0, w0, pos0, kt[0], kt[1], kt[2], kt[3], kt[4], kt[5],
               kt[6], kt[7], kt[8], kt[9], kt[10], kt[11], kt[12], kt[13], kt[14], kt[15],
               kt[16], kt[17], kt[18], kt[19], kt[20], kt[21], kt[22], kt[23], kt[24],
               kt[25], kt[26], kt[27], kt[28], kt[29], kt[30], kt[31], kt[32], kt[33],
               kt[34], kt[35], kt[36], kt[37], kt[38], kt[39], kt[40], kt[41], kt[42],
               kt[43], kt[44], kt[45], kt[46], sums, P[s, _P_USE])  # fmt: skip
    k1 = k0 + nt
    w1 = (w0 + nt) % P[s, _P_NRING]
    pos1 = pos0 + nt if P[s, _P_NOISY] != 0 else 0
    ndone[s] = _post_step(
        pt[0], pt[1], pt[2], pt[3], pt[4], k1, w1, pos1, nt, pt[9], pt[10], pt[11], pt[12],
        pt[13], pt[14], pt[15], pt[16], pt[17], pt[18], pt[19], pt[20], pt[21], pt[22],
        pt[23], pt[24], pt[25], pt[26], pt[27], pt[28], pt[29], act, pt[31], pt[32],
        pt[33], pt[34], pt[35], pt[36], pt[37], pt[38], pt[39], tv, tv0, pt[42],
    )  # fmt: skip
    fobs, out, flags, slots = pt[_A_OBS], pt[_A_OUT], pt[_A_FLAGS], pt[_A_SLOTS]
    hk = P[s, _P_HIST]
    d = fobs.shape[1]
    for j in range(rows.shape[0]):
        i = g[j]
        if hk > 1:  # ObsHistory.push: drop the oldest frame, this one the newest
            sl = slots[j]
            for f in range(hk - 1):
                for c in range(d):
                    frames[sl, f, c] = frames[sl, f + 1, c]
            for c in range(d):
                frames[sl, hk - 1, c] = fobs[j, c]
            for f in range(hk):
                for c in range(d):
                    obs_env[i, f * d + c] = frames[sl, f, c]
        else:
            for c in range(d):
                obs_env[i, c] = fobs[j, c]
        rew_env[i] = np.float32(out[0, j])
        done_env[i] = flags[0, j] or flags[1, j]


@njit(cache=True)
def _mix_run(KL, PL, XL, P, FP, acts, obs_env, rew_env, done_env, ndone):
    """Every cohort's fused step, one after the other."""
    for s in range(P.shape[0]):
        if P[s, _P_USE] != 0:
            _mix_one(s, KL, PL, XL, P, FP, acts, obs_env, rew_env, done_env, ndone)


@njit(cache=True, parallel=True)
def _mix_run_threads(KL, PL, XL, P, FP, acts, obs_env, rew_env, done_env, ndone):
    """Every cohort's fused step, across numba's threads."""
    for s in prange(P.shape[0]):
        if P[s, _P_USE] != 0:
            _mix_one(np.int64(s), KL, PL, XL, P, FP, acts, obs_env, rew_env, done_env, ndone)


# The typed lists are made and changed by compiled (cached) functions: typed List's own
# methods compile for each item type in every process (8-9 s for these tuples).
@njit(cache=True)
def _new_lists(kt, pt, xt):
    kl, pl, xl = List(), List(), List()
    kl.append(kt)
    pl.append(pt)
    xl.append(xt)
    return kl, pl, xl


@njit(cache=True)
def _append(kl, pl, xl, kt, pt, xt):
    kl.append(kt)
    pl.append(pt)
    xl.append(xt)


@njit(cache=True)
def _put(kl, pl, xl, u, kt, pt, xt):
    kl[u] = kt
    pl[u] = pt
    xl[u] = xt


def _compiled(dispatcher, args):
    """The compiled function ``dispatcher`` runs for ``args`` (after a call with them), which
    takes arguments of the same types without the dispatcher's type checks (about 1.5 us of a
    call of the single env's step: every argument's type, three typed lists' among them); the
    dispatcher itself if it has none. Only for arguments whose types cannot change: OneStep's
    typed lists hold one type of entry (``_Fused._sig``) and its arrays are its own, but
    ``act``, whose dtype and layout it checks before each call."""
    sig = tuple(numba.typeof(a) for a in args)
    cres = dispatcher.overloads.get(sig)
    return dispatcher if cres is None else cres.entry_point


def _signature(x) -> tuple:
    """The numba type of a tuple of arrays and scalars, told apart by what numba types them by
    (dtype, dimensions, contiguity; the scalar's type), in a fraction of ``numba.typeof``'s
    time."""
    if isinstance(x, tuple):
        return tuple(_signature(v) for v in x)
    if isinstance(x, np.ndarray):
        f = x.flags
        layout = "C" if f.c_contiguous else ("F" if f.f_contiguous else "A")
        return (x.dtype.str, x.ndim, layout, f.writeable)
    return numba.typeof(x)


#: The files whose code or constants _mix_run compiles in (_post_step's, which hold the lane
#: kernel's, and this file): a change in one of them drops its numba cache.
CACHE_SOURCES = [*_FAST_STEP_SOURCES, __file__]
_refresh_cache(globals(), CACHE_SOURCES)
