"""The batched core under every front end: :class:`BatchCore` steps N episode slots.

``ContourTrackingEnv`` (one episode), :class:`contour_env.envs.vector.ContourTrackingVectorEnv`
(N as arrays) and :class:`contour_env.envs.sb3.ContourTrackingSB3VecEnv` (N as an SB3
``VecEnv``) are thin front ends over :class:`BatchCore`, which steps a batch of episodes on
:class:`contour_env.engine.numpy_sim.BatchSim` (one control tick = 1 ms; the agent acts every
``agent_period`` ticks), so one env and N envs compute the same numbers.

Per-episode resets inside a batch: ``BatchSim`` keeps one clock for its whole batch, so the
core groups episodes that started together into *cohorts*, one ``BatchSim`` each. An episode
that ends is retired from its cohort (the cohort keeps simulating it with a neutral action and
ignores it) and its reset starts a new cohort; a cohort is recycled when it has no live
episode. Without early terminations a batch is one cohort, i.e. one vectorised ``BatchSim``.

On the compiled engine a cohort steps through :class:`contour_env.envs.fast_step.FastStep`
where it supports the configuration (one kernel call for the agent step's ticks and their
reward sums, one compiled call for the observation, reward, termination and info); elsewhere,
and at every reset, the numpy code below computes them: it is the reference the fast step is
tested against (``tests/test_fast_step.py``).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from contour_env.engine.numpy_sim import BatchSim, RefGrid
from contour_env.envs.config import (
    DEFAULT_REWARD_WEIGHTS,
    OBS_CLIP,
    OBS_SCALES,
    REWARD_SCALES,
    EnvConfig,
    action_dim,
    obs_layout,
    residual_action,
    residual_bound,
)
from contour_env.envs.fast_step import (
    REASONS,
    TERM_ROWS,
    FastStep,
    fast_step_supported,
    reference_table,
)
from contour_env.envs.history import ObsHistory
from contour_env.model.contours import Polyline
from contour_env.model.plant import TwoLinkArm

__all__ = ["BatchCore", "StepBatch"]

_BIG = 1e6  # finite stand-in for non-finite reward terms
_REASON_NAMES = np.array(REASONS, dtype=object)  # FastStep's termination codes
# step_one's reward terms from the list of its output column (Python ints: a list indexed by
# numpy integers, in a comprehension, took a tenth of the single env's step)
_TERM_NAMES = tuple(DEFAULT_REWARD_WEIGHTS)
_term_values = operator.itemgetter(*(int(i) for i in TERM_ROWS))
if len(_TERM_NAMES) != len(TERM_ROWS):
    raise RuntimeError("fast_step.TERM_ROWS and DEFAULT_REWARD_WEIGHTS differ in length")


class _Cohort:
    """Episodes that started together: one BatchSim, one controller, rows -> slots."""

    def __init__(self, sim: BatchSim, slots: np.ndarray, scale: np.ndarray):
        self.sim = sim
        self.slots = slots  # (rows,) slot index of each row, -1 once retired
        self.scale = scale  # (rows, 2) torque scale [N m]
        self.fast: FastStep | None = None  # the compiled step, where it runs (envs.fast_step)
        self.rows = np.arange(len(slots))
        self.retired = False  # whether a row has been retired
        self.version = 0  # rows retired so far (envs.mix_step rebuilds its arguments on a change)
        self.seen_slots: np.ndarray | None = None  # a slots array found equal to ``slots``

    @property
    def live(self) -> np.ndarray:
        return self.slots >= 0


class StepBatch:
    """Per-episode results of a reset or a step, arrays over the requested slots: ``obs``,
    ``reward``, ``terminated``, ``truncated``, ``info`` (a dict of arrays; given as a function
    that builds it, it is built when first read) and ``metrics``."""

    __slots__ = ("obs", "reward", "terminated", "truncated", "_info", "metrics")

    def __init__(
        self,
        obs: np.ndarray,
        reward: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        info: dict[str, Any] | Callable[[], dict[str, Any]],
        metrics: list[dict[str, float] | None],
    ):
        self.obs, self.reward, self.terminated, self.truncated = obs, reward, terminated, truncated
        self._info, self.metrics = info, metrics

    @property
    def info(self) -> dict[str, Any]:
        if callable(self._info):
            self._info = self._info()
        return self._info


class BatchCore:
    """N episode slots over cohorts of :class:`BatchSim` (see the module docstring).

    ``reset(slots, episode_seeds)`` starts new episodes in the given slots, ``step(slots,
    actions)`` advances them by one agent step; both return a :class:`StepBatch` over those
    slots. A slot whose episode has ended must be reset before it is stepped again.
    """

    def __init__(self, n: int, cfg: EnvConfig, track_path: bool = False, record: bool = False):
        if int(n) != n or n < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.cfg = cfg
        sc = cfg.scenario
        self.scenario = sc
        self.nominal = TwoLinkArm(sc.params)
        self.ref: RefGrid = RefGrid.build(sc, self.nominal)
        self.n_ticks = sc.n_ticks
        self.dt = sc.dt
        self.n_agent_steps = -(-self.n_ticks // cfg.agent_period)
        self.obs_index, self.obs_labels = obs_layout(cfg)  # of one frame
        self.frame_dim = len(self.obs_labels)
        # obs_history > 1: the observations of reset/step are the last K frames, stacked.
        self.history = ObsHistory(self.n, self.frame_dim, cfg.obs_history)
        self.obs_dim = self.history.obs_dim
        self.act_dim = action_dim(cfg)
        self.track_path = track_path
        self.record = record  # keep full trajectories in the simulators (evaluation plots)
        # Per-tick lookups: the corner feature and the preview indices.
        self._corner = self._corner_table()
        self._preview_ticks = np.array(
            [max(1, int(round(h / self.dt))) for h in cfg.preview_s], dtype=np.int64
        )
        d = self.ref.normal
        self._direction = np.stack([d[:, 1], -d[:, 0]], axis=1)
        self._fast_ref = reference_table(self.ref) if cfg.engine == "fast" else None
        if cfg.action_mode == "gains":
            probe = cfg.make_controller()
            b = np.array(
                [cfg.gain_bounds.get(g, probe.schedulable[g]) for g in cfg.gains], dtype=float
            )
            self._gain_lo, self._gain_hi = b[:, 0], b[:, 1]
        self.weights = np.array([cfg.reward_weights[k] for k in DEFAULT_REWARD_WEIGHTS])
        self._elbow = sc.elbow
        # Slots.
        self.live = np.zeros(self.n, dtype=bool)
        self._cohort: list[_Cohort | None] = [None] * self.n
        self._one = None  # step_one's fused call (envs.mix_step.OneStep), made at its first step
        self._row = np.zeros(self.n, dtype=np.int64)
        self.prev_action = np.zeros((self.n, self.act_dim))
        self.episode_seed = np.zeros(self.n, dtype=object)
        self.paths: list[list[np.ndarray]] = [[] for _ in range(self.n)]
        self.fps = max(1, int(round(1.0 / (cfg.agent_period * self.dt))))
        # What render() draws per slot: the last state reached, its tick and fault flag.
        self._draw_q = np.tile(np.asarray(sc.q0, dtype=float), (self.n, 1))
        self._draw_k = np.zeros(self.n, dtype=np.int64)
        self._draw_fault = np.zeros(self.n, dtype=bool)
        self._cohorts: list[_Cohort] = []
        self._pool: list[BatchSim] = []

    # ------------------------------------------------------------------ helpers
    def _corner_table(self) -> np.ndarray:
        h = OBS_SCALES["corner_s"]
        out = np.ones(self.n_ticks + 1)
        contour = self.scenario.contour
        if isinstance(contour, Polyline):
            knots = np.asarray(contour.knot_times, dtype=float)[1:]
            t = self.ref.t
            j = np.searchsorted(knots, t + 1e-9 * self.dt, side="right")
            has = j < len(knots)
            gap = np.where(has, knots[np.minimum(j, len(knots) - 1)] - t, h)
            out = np.minimum(gap, h) / h
        return out

    def _new_sim(self) -> BatchSim:
        if self._pool:
            return self._pool.pop()
        if self.cfg.engine in ("fast", "v0.1"):
            from contour_env.engine.compiled import FastBatchSim

            # Serial kernels: the env calls one tick at a time, where a thread pool's fork and
            # join cost more than the batch (measured on 2 cores).
            return FastBatchSim(
                self.scenario,
                self.cfg.make_controller(),
                record=self.record,
                parallel=False,
                lanes="v0.1" if self.cfg.engine == "v0.1" else None,
            )
        return BatchSim(self.scenario, self.cfg.make_controller(), record=self.record)

    def _release(self, c: _Cohort) -> None:
        self._cohorts.remove(c)
        self._pool.append(c.sim)

    def _torque_scale(self, sim: BatchSim) -> np.ndarray:
        lim = np.asarray(sim.limit, dtype=float)
        fill = self.cfg.torque_limit_nm if self.cfg.torque_limit_nm is not None else 1.0
        return np.where(np.isfinite(lim), lim, fill)

    def _gain_scale(self, a: np.ndarray) -> np.ndarray:
        """Map a in [-1, 1] to scales: hi**a (a >= 0); lo**-a, or 1 + a (1 - lo) if lo = 0."""
        lo, hi = self._gain_lo, self._gain_hi
        up = np.exp(a * np.log(hi))
        with np.errstate(divide="ignore"):
            down_log = np.exp(-a * np.log(np.where(lo > 0, lo, 1.0)))
        down = np.where(lo > 0, down_log, 1.0 + a * (1.0 - lo))
        return np.where(a >= 0, up, down)

    # ------------------------------------------------------------------ reset
    def reset(self, slots: Sequence[int], episode_seeds: Sequence[int]) -> StepBatch:
        """Start fresh episodes in ``slots`` (one cohort) with the given episode seeds."""
        slots = np.asarray(slots, dtype=np.int64)
        seeds = [int(s) for s in episode_seeds]
        if len(seeds) != len(slots):
            raise ValueError(f"need one episode seed per slot, got {len(seeds)} for {len(slots)}")
        for s in slots:
            self._retire(int(s))
        sim = self._new_sim()
        sim.reset(seeds)
        c = _Cohort(sim, slots.copy(), None)  # type: ignore[arg-type]
        c.scale = self._torque_scale(sim)
        if fast_step_supported(self.cfg, sim):
            c.fast = FastStep(self, sim, c.scale)
        self._cohorts.append(c)
        for r, s in enumerate(slots):
            self._cohort[s] = c
            self._row[s] = r
            self.live[s] = True
            self.episode_seed[s] = seeds[r]
            self.paths[s] = []
        self.prev_action[slots] = 0.0
        rows = np.arange(len(slots))
        obs, sig = self._observe(c, rows, tau_base=np.zeros((len(slots), 2)))
        zeros = np.zeros(len(slots))
        terms = {k: zeros.copy() for k in DEFAULT_REWARD_WEIGHTS}
        info = self._info(c, rows, sig, terms, np.full(len(slots), None, dtype=object))
        info["episode_seed"] = np.array(seeds, dtype=object)
        self._keep_for_drawing(slots, sig, 0)
        no = np.zeros(len(slots), dtype=bool)
        if self.history.k > 1:
            obs = self.history.reset(slots, obs)
        return StepBatch(obs, zeros, no, no.copy(), info, [None] * len(slots))

    def _retire(self, s: int) -> None:
        c = self._cohort[s]
        if c is not None:
            c.slots[self._row[s]] = -1
            c.retired = True
            c.version += 1
            if not np.any(c.live):
                self._release(c)
        self._cohort[s] = None
        self.live[s] = False

    # ------------------------------------------------------------------ step
    def step(self, slots: Sequence[int], actions: np.ndarray) -> StepBatch:
        """One agent step of the live episodes in ``slots``; ``actions`` (len(slots), A)."""
        slots = np.asarray(slots, dtype=np.int64)
        whole = self._whole_cohort(slots)
        if whole is not None:  # one cohort, all of it live, in slot order: nothing to scatter
            return self._step_whole(whole, slots, actions)
        if not self.live[slots].all():
            bad = int(slots[np.argmin(self.live[slots])])
            raise RuntimeError(f"episode {bad} is over (or was never reset): call reset() first")
        m = len(slots)
        pos = np.full(self.n, -1, dtype=np.int64)
        pos[slots] = np.arange(m)
        obs = np.zeros((m, self.frame_dim), dtype=np.float32)
        reward = np.zeros(m)
        term = np.zeros(m, dtype=bool)
        trunc = np.zeros(m, dtype=bool)
        parts: list[tuple[np.ndarray, dict]] = []
        metrics: list[dict[str, float] | None] = [None] * m
        stepped = set()
        for s in slots:
            c = self._cohort[s]
            if id(c) in stepped:
                continue
            stepped.add(id(c))
            live_rows = np.flatnonzero(c.live)
            live_slots = c.slots[live_rows]
            if np.any(pos[live_slots] < 0):
                raise ValueError("a step must include every live episode of a cohort")
            p = pos[live_slots]
            act = np.zeros((c.sim.n, self.act_dim))
            act[live_rows] = actions[p]
            o, r, te, tr, info, met = self._advance(c, live_rows, act)
            obs[p], reward[p], term[p], trunc[p] = o, r, te, tr
            parts.append((p, info() if callable(info) else info))
            for j, pj in enumerate(p):
                metrics[pj] = met[j]
        info = _merge_infos(parts, m)
        # Retire finished episodes (their cohort is recycled once none is left).
        done = term | trunc
        for j in np.flatnonzero(done):
            self._retire(int(slots[j]))
        if self.history.k > 1:
            obs = self.history.push(slots, obs)
        return StepBatch(obs, reward, term, trunc, info, metrics)

    def step_one(self, action: np.ndarray) -> tuple | None:
        """The env's step of a one-slot core on the fast step: ``(obs, reward, terminated,
        truncated, info)`` of its episode, as ``step([0], action[None])`` gives them (info as
        plain values); None where the fast step does not run (then call :meth:`step`). One
        compiled call where it can (:class:`contour_env.envs.mix_step.OneStep`), else
        ``FastStep.step_raw``."""
        c = self._cohort[0]
        if self.n != 1 or c is None or c.fast is None or c.retired or self.history.k > 1:
            return None
        act = action.reshape(1, -1)
        if self._one is None:
            from contour_env.envs.mix_step import OneStep

            self._one = OneStep(self, act.shape[1])
        fused = self._one.step(c, act)  # one compiled call (envs.mix_step), where it can
        if fused is None:
            obs, out, code, flags, t, n_done = c.fast.step_raw(act, c.rows, c.slots)
            col, reason, te, tr = out[:, 0], int(code[0]), flags[0, 0], flags[1, 0]
        else:
            obs, col, reason, fl, n_done = fused
            t, te, tr = c.sim.k * self.dt, fl[0], fl[1]
        row = col.tolist()  # col: this step's own array, its slices need no copy
        info = {
            "t": t,
            "q": col[7:9],
            "dq": col[9:11],
            "contour_error": row[11],
            "joint_error": col[12:14],
            "torque": col[15:17],
            "fault_active": row[14] != 0.0,
            "reward_terms": dict(zip(_TERM_NAMES, _term_values(row), strict=True)),
            "termination_reason": REASONS[reason],
        }
        if self.track_path:
            self.paths[0].append(np.array(row[17:19]))
        if n_done:
            res = c.sim.result().metrics
            info["episode_metrics"] = {k: float(v[0]) for k, v in res.items()}
            self._retire(0)
        return obs[0], row[0], bool(te), bool(tr), info

    def _whole_cohort(self, slots: np.ndarray) -> _Cohort | None:
        """The cohort whose rows are exactly ``slots`` (in order, every one live), if any."""
        if len(self._cohorts) != 1:
            return None
        c = self._cohorts[0]
        if c.retired or len(c.slots) != len(slots):
            return None
        if slots is c.seen_slots:  # the array a front end passes every step (not mutated)
            return c
        if len(slots) == 1 or np.array_equal(c.slots, slots):
            if c.slots[0] == slots[0]:
                c.seen_slots = slots
                return c
        return None

    def _step_whole(self, c: _Cohort, slots: np.ndarray, actions: np.ndarray) -> StepBatch:
        """``step`` of one whole cohort: its rows are the slots, in order."""
        act = np.ascontiguousarray(actions, dtype=float)
        o, r, te, tr, info, met = self._advance(c, c.rows, act)
        if self.history.k > 1:
            o = self.history.push(slots, o)
        return self._whole_done(slots, o, r, te, tr, info, met)

    def _whole_done(self, slots, o, r, te, tr, info, met) -> StepBatch:
        """The end of :meth:`_step_whole` after the step (and the history's push): retire the
        episodes that ended; the :class:`StepBatch` (``contour_env.envs.mix_step`` calls it
        after its fused step)."""
        done = te | tr
        if done.any():
            for j in np.flatnonzero(done):
                self._retire(int(slots[j]))
        return StepBatch(o, r, te, tr, info, met)

    def _advance(self, c: _Cohort, rows: np.ndarray, act: np.ndarray):
        if c.fast is not None:
            return self._advance_fast(c, rows, act)
        cfg = self.cfg
        sim = c.sim
        n_t = min(cfg.agent_period, sim.n_ticks - sim.k)
        residual = override = None
        if cfg.action_mode == "torque":
            override = act * c.scale
        elif cfg.action_mode == "residual":
            applied = residual_action(act, cfg.residual_deadzone)
            residual = applied * residual_bound(cfg, c.scale)
        else:
            g = self._gain_scale(act)
            sim.controller.set_gain_scale(
                {name: np.ascontiguousarray(g[:, i]) for i, name in enumerate(cfg.gains)}
            )
        abs_eps = np.zeros(sim.n)
        abs_e = np.zeros(sim.n)
        effort = np.zeros(sim.n)
        tv0 = sim.metrics.tv.copy()  # the torque's total variation so far, (N, 2)
        with np.errstate(over="ignore", invalid="ignore"):
            for j in range(n_t):
                last = sim.tick(
                    residual=residual,
                    torque_override=override,
                    limit_base=cfg.residual_after_limit,
                )
                if j > 0:  # the state after j ticks of this step
                    abs_eps += np.abs(last["eps"])
                    abs_e += np.abs(last["e"][:, 0]) + np.abs(last["e"][:, 1])
                u = last["tau"] / c.scale
                effort += u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]
        slots = c.slots[rows]
        da = act[rows] - self.prev_action[slots]
        self.prev_action[slots] = act[rows]
        tau_base = last["tau_base"][rows]
        obs, sig = self._observe(c, rows, tau_base=tau_base)
        abs_eps = abs_eps[rows] + np.abs(sig["eps_exact"])
        abs_e = abs_e[rows] + np.abs(sig["e"][:, 0]) + np.abs(sig["e"][:, 1])
        reason = self._failure(c, rows, sig)
        terminated = np.array([r is not None for r in reason], dtype=bool)
        remaining = -(-(sim.n_ticks - sim.k) // cfg.agent_period)
        t_arr = np.empty((len(DEFAULT_REWARD_WEIGHTS), len(rows)))  # rows: contour .. contour_sq
        t_arr[0] = abs_eps / (n_t * REWARD_SCALES["contour_m"])
        t_arr[1] = abs_e / (n_t * REWARD_SCALES["joint_rad"])
        t_arr[2] = effort[rows] / n_t
        t_arr[3] = da[:, 0] * da[:, 0]
        for i in range(1, da.shape[1]):
            t_arr[3] += da[:, i] * da[:, i]
        t_arr[4] = np.where(terminated, float(remaining), 0.0)
        if cfg.action_mode == "residual":
            u = applied[rows]
            t_arr[5] = np.sum(u * u, axis=1)
        else:
            t_arr[5] = 0.0
        with np.errstate(over="ignore", invalid="ignore"):
            dtv = (sim.metrics.tv[rows] - tv0[rows]) / c.scale[rows]
        t_arr[6] = (dtv[:, 0] + dtv[:, 1]) / n_t
        t_arr[7] = t_arr[0] * t_arr[0]
        if not np.all(np.isfinite(t_arr)):
            t_arr = np.nan_to_num(t_arr, nan=_BIG, posinf=_BIG)
        np.clip(t_arr, 0.0, _BIG, out=t_arr)
        w = self.weights
        reward = -(w[0] * t_arr[0] + w[1] * t_arr[1] + w[2] * t_arr[2] + w[3] * t_arr[3])
        reward -= w[4] * t_arr[4] + w[5] * t_arr[5] + w[6] * t_arr[6] + w[7] * t_arr[7]
        terms = dict(zip(DEFAULT_REWARD_WEIGHTS, t_arr, strict=True))
        truncated = (sim.k >= sim.n_ticks) & ~terminated
        info = self._info(c, rows, sig, terms, reason)
        info["torque"] = last["tau"][rows].copy()
        metrics: list[dict[str, float] | None] = [None] * len(rows)
        done = terminated | truncated
        if np.any(done):
            res = sim.result().metrics
            for j in np.flatnonzero(done):
                metrics[j] = {k: float(v[rows[j]]) for k, v in res.items()}
        self._keep_for_drawing(slots, sig, sim.k)
        return obs, reward, terminated, np.asarray(truncated), info, metrics

    def _advance_fast(self, c: _Cohort, rows: np.ndarray, act: np.ndarray):
        """``_advance`` on :class:`~contour_env.envs.fast_step.FastStep`: the same results
        (it also updates the previous actions and drawing state of the slots)."""
        slots = c.slots if rows is c.rows else c.slots[rows]
        obs, out, code, flags, t, n_done = c.fast.step_raw(act, rows, slots)
        return self._fast_result(c, rows, slots, obs, out, code, flags, t, n_done)

    def _fast_result(self, c: _Cohort, rows, slots, obs, out, code, flags, t, n_done):
        """``_advance``'s results from :meth:`FastStep.step_raw`'s arrays (they must be this
        step's own: the info reads them when built)."""
        reward, terms_arr, st = out[0], out[TERM_ROWS], out[7:21].T
        m = len(rows)

        def info() -> dict[str, Any]:  # built when read (SB3's infos="episode" reads few)
            return {
                "t": np.full(m, t),
                "q": st[:, 0:2],
                "dq": st[:, 2:4],
                "contour_error": st[:, 4],
                "joint_error": st[:, 5:7],
                "torque": st[:, 8:10],
                "fault_active": flags[2],
                "reward_terms": dict(zip(DEFAULT_REWARD_WEIGHTS, terms_arr, strict=True)),
                "termination_reason": _REASON_NAMES[code],
            }

        metrics: list[dict[str, float] | None] = [None] * m
        if n_done:
            res = c.sim.result().metrics
            for j in np.flatnonzero(flags[0] | flags[1]):
                metrics[j] = {k: float(v[rows[j]]) for k, v in res.items()}
        if self.track_path:
            for j, s in enumerate(slots):
                self.paths[s].append(st[j, 10:12].copy())
        return obs, reward, flags[0], flags[1], info, metrics

    # ------------------------------------------------------------------ observation
    def _observe(self, c: _Cohort, rows: np.ndarray, tau_base: np.ndarray):
        """Observation of the current state of ``rows`` and the raw signals behind it."""
        sig, task = self._signals(c, rows)
        seen, seen_task = sig, task
        if self.cfg.observe == "measured":
            qm, dqm = c.sim.measured()
            qm, dqm = qm[rows], dqm[rows]
            # An ideal sensor measures the true state bit for bit: the same signals, computed
            # once (the exact contour distance is half of a step's time on the compiled engine).
            if not (np.array_equal(qm, sig["q"]) and np.array_equal(dqm, sig["dq"])):
                seen, seen_task = self._signals(c, rows, qm, dqm)
        obs = np.concatenate(self._feature_columns(c, rows, seen, seen_task, tau_base), axis=1)
        finite = np.isfinite(obs)
        sig["finite"] = np.all(finite, axis=1)
        if not np.all(sig["finite"]):
            obs = np.nan_to_num(obs, nan=0.0, posinf=OBS_CLIP, neginf=-OBS_CLIP)
        np.clip(obs, -OBS_CLIP, OBS_CLIP, out=obs)
        return obs.astype(np.float32), sig

    def _signals(
        self, c: _Cohort, rows: np.ndarray, q: np.ndarray | None = None, dq=None
    ) -> tuple[dict, dict]:
        """The raw signals of ``rows`` now (``sig``: state, joint error, tip, exact contour
        error, time, fault) and the task-space errors against the reference (``task``), of the
        true state, or of the state ``q, dq`` (rows of the measured one) if given."""
        sim, ref, k = c.sim, self.ref, c.sim.k
        kk = min(k, self.n_ticks)
        if q is None:
            q, dq = sim.q[rows], sim.dq[rows]
        e = q - ref.qd[kk]
        de = dq - ref.dqd[kk]
        arm = self.nominal
        p = arm.forward_kinematics(q)
        jac = arm.jacobian(q)
        v = np.stack(
            [
                jac[:, 0, 0] * dq[:, 0] + jac[:, 0, 1] * dq[:, 1],
                jac[:, 1, 0] * dq[:, 0] + jac[:, 1, 1] * dq[:, 1],
            ],
            axis=1,
        )
        task = {"kk": kk, "dp": p - ref.pd[kk], "dv": v - ref.vd[kk], "nrm": ref.normal[kk]}
        finite_p = np.all(np.isfinite(p), axis=1)
        if np.all(finite_p):
            eps_exact = self.scenario.contour.exact_error(p)[0]
        else:
            eps_exact = np.full(len(rows), np.inf)
            if np.any(finite_p):
                eps_exact[finite_p] = self.scenario.contour.exact_error(p[finite_p])[0]
        t = k * self.dt
        fault = np.asarray(sim.world.fault_active(t))[rows]
        sig = {"q": q, "dq": dq, "e": e, "de": de, "p": p, "eps_exact": eps_exact, "t": t}
        sig["fault"] = fault
        return sig, task

    def _feature_columns(
        self, c: _Cohort, rows: np.ndarray, sig: dict, task: dict, tau_base: np.ndarray
    ) -> list[np.ndarray]:
        """The scaled columns of every observed feature group, in the config's order."""
        sc = OBS_SCALES
        m, kk, n_ticks = len(rows), task["kk"], self.n_ticks
        dp, dv, nrm = task["dp"], task["dv"], task["nrm"]

        def contour_error() -> list[np.ndarray]:
            est = (dp[:, 0] * nrm[0] + dp[:, 1] * nrm[1]) / sc["eps"]
            rate = (dv[:, 0] * nrm[0] + dv[:, 1] * nrm[1]) / sc["deps"]
            return [np.stack([est, rate, sig["eps_exact"] / sc["eps"]], axis=1)]

        def preview() -> list[np.ndarray]:
            idx = np.minimum(kk + self._preview_ticks, n_ticks)
            ahead = self.ref.pd[idx][None, :, :] - sig["p"][:, None, :]
            return [ahead.reshape(m, -1) / sc["preview"]]

        def saturated() -> np.ndarray:  # the base command at the torque limit, per joint
            lim = np.broadcast_to(np.asarray(c.sim.limit, dtype=float), (c.sim.n, 2))[rows]
            return (np.abs(tau_base) >= lim).astype(float)

        def internal(key: str) -> list[np.ndarray]:
            return [np.asarray(c.sim.controller.internals()[key])[rows] / sc[key]]

        groups = {
            "joint_error": lambda: [sig["e"] / sc["e"], sig["de"] / sc["de"]],
            "task_error": lambda: [dp / sc["dp"], dv / sc["dv"]],
            "contour_error": contour_error,
            "direction": lambda: [np.broadcast_to(self._direction[kk], (m, 2))],
            "preview": preview,
            "corner": lambda: [np.full((m, 1), self._corner[kk])],
            "joint_state": lambda: [sig["q"] / sc["q"], sig["dq"] / sc["dq"]],
            "base_torque": lambda: [tau_base / c.scale[rows]],
            "sliding": lambda: internal("s"),
            "k_hat": lambda: internal("k_hat"),
            "saturation": lambda: [saturated()],
            "prev_action": lambda: [self.prev_action[c.slots[rows]]],
            "time": lambda: [np.full((m, 1), sig["t"] / (n_ticks * self.dt))],
            "fault": lambda: [sig["fault"].astype(float)[:, None]],
        }
        cols: list[np.ndarray] = []
        for f in self.cfg.obs_features:
            cols += groups[f]()
        return cols

    def _failure(self, c: _Cohort, rows: np.ndarray, sig: dict) -> np.ndarray:
        cfg = self.cfg
        q, dq, e = sig["q"], sig["dq"], sig["e"]
        reason = np.full(len(rows), None, dtype=object)
        with np.errstate(invalid="ignore"):
            checks = (
                ("contour_error", ~(np.abs(sig["eps_exact"]) <= cfg.max_contour_error_m)),
                ("joint_error", ~np.all(np.abs(e) <= cfg.max_joint_error_rad, axis=1)),
                (
                    "joint_range",
                    ~(
                        (np.abs(q[:, 0]) <= 2 * math.pi)
                        & (self._elbow * q[:, 1] > 0)
                        & (self._elbow * q[:, 1] < math.pi)
                    ),
                ),
                ("joint_speed", ~np.all(np.abs(dq) <= cfg.max_joint_speed_rad_s, axis=1)),
                ("diverged", c.sim.diverged[rows] | ~sig["finite"]),
            )
        for name, hit in checks:  # lowest priority first: later ones overwrite
            reason[hit] = name
        return reason

    def _info(self, c, rows, sig, terms, reason) -> dict[str, Any]:
        return {
            "t": np.full(len(rows), sig["t"]),
            "q": sig["q"].copy(),
            "dq": sig["dq"].copy(),
            "contour_error": sig["eps_exact"].copy(),
            "joint_error": sig["e"].copy(),
            "torque": np.zeros((len(rows), 2)),
            "fault_active": sig["fault"].copy(),
            "reward_terms": terms,
            "termination_reason": reason,
        }

    # ------------------------------------------------------------------ render
    def renderer(self):
        if not hasattr(self, "_renderer"):
            from contour_env.envs.render import ArmRenderer

            self._renderer = ArmRenderer(
                self.scenario.params, self.scenario.contour, self.ref.qd, self.cfg.render_size
            )
        return self._renderer

    def _keep_for_drawing(self, slots: np.ndarray, sig: dict, k: int) -> None:
        self._draw_q[slots] = sig["q"]
        self._draw_k[slots] = min(k, self.n_ticks)
        self._draw_fault[slots] = sig["fault"]
        if self.track_path:
            for j, s in enumerate(slots):
                self.paths[s].append(sig["p"][j].copy())

    def render(self, slot: int = 0) -> np.ndarray:
        """RGB frame of the episode in ``slot`` (its last state once it has ended)."""
        path = np.array(self.paths[slot]) if self.paths[slot] else None
        k = int(self._draw_k[slot])
        return self.renderer().frame(
            self._draw_q[slot], path, self.ref.pd[k], bool(self._draw_fault[slot])
        )


def _merge_infos(parts: list[tuple[np.ndarray, dict]], m: int) -> dict[str, Any]:
    """Scatter per-cohort info arrays into arrays over all m requested slots."""
    if len(parts) == 1 and np.array_equal(parts[0][0], np.arange(m)):
        return parts[0][1]
    out: dict[str, Any] = {}
    for p, info in parts:
        for k, v in info.items():
            if isinstance(v, dict):
                sub = out.setdefault(k, {})
                for kk, vv in v.items():
                    if kk not in sub:
                        sub[kk] = np.zeros((m, *vv.shape[1:]), dtype=vv.dtype)
                    sub[kk][p] = vv
            else:
                if k not in out:
                    out[k] = np.zeros((m, *v.shape[1:]), dtype=v.dtype)
                    if v.dtype == object:
                        out[k][:] = None
                out[k][p] = v
    return out
