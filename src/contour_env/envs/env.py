"""Gymnasium environment: learning-augmented contour control of the two-link arm.

``ContourTrackingEnv`` (registered as ``ContourTracking-v0``) is one episode;
:class:`contour_env.envs.vector.ContourTrackingVectorEnv` runs N of them as arrays and
:mod:`contour_env.envs.sb3` exposes the same batch as a Stable-Baselines3 ``VecEnv``. All three are
thin front ends over :class:`BatchCore`, which steps a batch of episodes on
:class:`contour_env.engine.numpy_sim.BatchSim` (one control tick = 1 ms; the agent acts every
``agent_period`` ticks), so one env and N envs compute the same numbers.

Per-episode resets inside a batch: ``BatchSim`` keeps one clock for its whole batch, so the
core groups episodes that started together into *cohorts*, one ``BatchSim`` each. An episode
that ends is retired from its cohort (the cohort keeps simulating it with a neutral action and
ignores it) and its reset starts a new cohort; a cohort is recycled when it has no live
episode. Without early terminations a batch is one cohort, i.e. one vectorised ``BatchSim``.
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from contour_env.control.laws import Controller, make_controller
from contour_env.engine.numpy_sim import BatchSim, RefGrid
from contour_env.model.contours import Polyline
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario

__all__ = [
    "ContourTrackingEnv",
    "EnvConfig",
    "BatchCore",
    "make_config",
    "ACTION_MODES",
    "OBS_FEATURES",
    "DEFAULT_OBS_FEATURES",
    "DEFAULT_REWARD_WEIGHTS",
    "TERMINATION_REASONS",
    "OBS_CLIP",
]

ACTION_MODES = ("residual", "torque", "gains")

#: Feature groups of the observation in their fixed order: name -> per-index labels (a
#: callable of the env's settings for the groups whose size varies). Every value is divided by
#: the scale given in :data:`OBS_SCALES` and the whole vector is clipped to +-OBS_CLIP.
OBS_FEATURES = (
    "joint_error",
    "task_error",
    "contour_error",
    "direction",
    "preview",
    "corner",
    "joint_state",
    "base_torque",
    "sliding",
    "k_hat",
    "prev_action",
    "time",
    "fault",
)
DEFAULT_OBS_FEATURES = (
    "joint_error",
    "task_error",
    "contour_error",
    "direction",
    "preview",
    "corner",
    "joint_state",
)
_CONTROLLER_FEATURES = ("base_torque", "sliding", "k_hat")

#: Normalisation scales of the observation (value / scale).
OBS_SCALES = {
    "e": 0.1,  # rad
    "de": 2.0,  # rad/s
    "dp": 0.01,  # m
    "dv": 0.2,  # m/s
    "eps": 0.01,  # m
    "deps": 0.2,  # m/s
    "preview": 0.02,  # m
    "corner_s": 0.25,  # s
    "q": math.pi,  # rad
    "dq": 5.0,  # rad/s
    "s": 10.0,  # rad/s
    "k_hat": 10.0,  # N m
}
#: Every observation entry lies in [-OBS_CLIP, OBS_CLIP].
OBS_CLIP = 10.0

#: Reward weights; the reward is minus the weighted sum of the terms (see ContourTrackingEnv).
DEFAULT_REWARD_WEIGHTS = {
    "contour": 1.0,
    "joint": 0.1,
    "effort": 0.01,
    "action_rate": 0.05,
    "termination": 10.0,
    "residual": 0.0,
}
#: Scales of the reward terms.
REWARD_SCALES = {"contour_m": 1e-3, "joint_rad": 1e-2}

#: Failure reasons, highest priority first.
TERMINATION_REASONS = ("diverged", "joint_speed", "joint_range", "joint_error", "contour_error")

_BIG = 1e6  # finite stand-in for non-finite reward terms


# ====================================================================== configuration
@dataclass(frozen=True)
class EnvConfig:
    """Validated settings of an environment (see :class:`ContourTrackingEnv` for each)."""

    scenario: Scenario
    action_mode: str = "residual"
    controller: str | Controller = "CCCANTSMC"
    controller_kwargs: Mapping[str, Any] = field(default_factory=dict)
    agent_period: int = 5
    obs_features: tuple[str, ...] = DEFAULT_OBS_FEATURES
    preview_s: tuple[float, ...] = (0.01, 0.025, 0.05)
    reward_weights: Mapping[str, float] = field(
        default_factory=lambda: dict(DEFAULT_REWARD_WEIGHTS)
    )
    residual_fraction: float = 0.05
    residual_after_limit: bool = False
    residual_deadzone: float = 0.0
    gains: tuple[str, ...] = ()
    gain_bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    torque_limit_nm: float | None = 1000.0
    max_contour_error_m: float = 0.1
    max_joint_error_rad: float = 1.0
    max_joint_speed_rad_s: float = 50.0
    render_size: int = 400
    engine: str = "numpy"

    def make_controller(self) -> Controller:
        """A fresh base controller (one per simulated batch)."""
        if isinstance(self.controller, Controller):
            return copy.deepcopy(self.controller)
        sc = self.scenario
        return make_controller(
            self.controller, TwoLinkArm(sc.params), sc.dt, **dict(self.controller_kwargs)
        )


_KWARGS = (
    "scenario",
    "action_mode",
    "controller",
    "controller_kwargs",
    "agent_period",
    "obs_features",
    "preview_s",
    "reward_weights",
    "residual_fraction",
    "residual_after_limit",
    "residual_deadzone",
    "gains",
    "gain_bounds",
    "torque_limit_nm",
    "max_contour_error_m",
    "max_joint_error_rad",
    "max_joint_speed_rad_s",
    "render_size",
    "engine",
)
ENGINES = ("numpy", "fast")


def _unknown_kwargs(unknown: Mapping[str, Any], valid: Sequence[str]) -> None:
    if unknown:
        name = sorted(unknown)[0]
        near = difflib.get_close_matches(name, list(valid), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(
            f"unknown keyword argument {name!r}{hint}; valid keywords: {', '.join(valid)}"
        )


def _positive(name: str, value: Any, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number > 0, got {value!r}") from None
    if not (v > 0) or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _name_tuple(name: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ValueError(f"{name} must be a sequence of names, got {value!r}")
    out = tuple(value)
    if not all(isinstance(v, str) for v in out):
        raise ValueError(f"{name} must be a sequence of names (str), got {value!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{name} lists a name twice: {value!r}")
    return out


def make_config(**kwargs: Any) -> EnvConfig:
    """Validate the environment's keyword arguments; any bad one raises ValueError naming it."""
    known = {k: kwargs.pop(k) for k in list(kwargs) if k in _KWARGS}
    _unknown_kwargs(kwargs, _KWARGS)
    kw = known

    scenario = get_scenario(kw.get("scenario", "paper"))  # unknown names list the valid ones

    mode = kw.get("action_mode", "residual")
    if mode not in ACTION_MODES:
        near = difflib.get_close_matches(str(mode), ACTION_MODES, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"action_mode {mode!r} is unknown{hint}; valid: {', '.join(ACTION_MODES)}")

    ctrl = kw.get("controller", "CCCANTSMC")
    ckw = kw.get("controller_kwargs") or {}
    if not isinstance(ckw, Mapping):
        raise ValueError(f"controller_kwargs must be a dict, got {ckw!r}")
    if isinstance(ctrl, Controller):
        if ckw:
            raise ValueError("controller_kwargs must be empty when controller is a Controller")
        if not math.isclose(ctrl.dt, scenario.dt):
            raise ValueError(
                f"controller: its dt = {ctrl.dt!r} s differs from the scenario's {scenario.dt!r} s"
            )
    elif not isinstance(ctrl, str):
        raise ValueError(f"controller must be a controller name or a Controller, got {ctrl!r}")

    period = kw.get("agent_period", 5)
    if isinstance(period, bool) or not isinstance(period, (int, np.integer)) or period < 1:
        raise ValueError(f"agent_period must be an integer >= 1 (control ticks), got {period!r}")
    period = int(period)

    feats = _name_tuple("obs_features", kw.get("obs_features", DEFAULT_OBS_FEATURES))
    bad = [f for f in feats if f not in OBS_FEATURES]
    if bad:
        near = difflib.get_close_matches(bad[0], OBS_FEATURES, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(
            f"obs_features: unknown feature {bad[0]!r}{hint}; valid: {', '.join(OBS_FEATURES)}"
        )
    if not feats:
        raise ValueError("obs_features must name at least one feature")
    feats = tuple(f for f in OBS_FEATURES if f in feats)  # canonical order
    if mode == "torque":
        ctrl_feats = [f for f in feats if f in _CONTROLLER_FEATURES]
        if ctrl_feats:
            raise ValueError(
                f"obs_features: {ctrl_feats[0]!r} observes the base controller, which does not "
                "run in action_mode='torque'"
            )

    preview = kw.get("preview_s", (0.01, 0.025, 0.05))
    try:
        preview = tuple(float(h) for h in preview)
    except (TypeError, ValueError):
        raise ValueError(
            f"preview_s must be a sequence of times > 0 [s], got {preview!r}"
        ) from None
    if not preview or not all(h > 0 and math.isfinite(h) for h in preview):
        raise ValueError(
            f"preview_s must be a non-empty sequence of times > 0 [s], got {preview!r}"
        )

    weights = dict(DEFAULT_REWARD_WEIGHTS)
    rw = kw.get("reward_weights")
    if rw is not None:
        if not isinstance(rw, Mapping):
            raise ValueError(f"reward_weights must be a dict, got {rw!r}")
        for k, v in rw.items():
            if k not in DEFAULT_REWARD_WEIGHTS:
                valid = ", ".join(DEFAULT_REWARD_WEIGHTS)
                raise ValueError(f"reward_weights: unknown term {k!r}; valid: {valid}")
            try:
                fv = float(v)
            except (TypeError, ValueError):
                raise ValueError(
                    f"reward_weights[{k!r}] must be a number >= 0, got {v!r}"
                ) from None
            if not (fv >= 0 and math.isfinite(fv)):
                raise ValueError(f"reward_weights[{k!r}] must be a finite number >= 0, got {v!r}")
            weights[k] = fv

    frac = _positive("residual_fraction", kw.get("residual_fraction", 0.05))
    if frac > 1:
        raise ValueError(f"residual_fraction must lie in (0, 1], got {frac!r}")
    after = kw.get("residual_after_limit", False)
    if not isinstance(after, (bool, np.bool_)):
        raise ValueError(f"residual_after_limit must be True or False, got {after!r}")
    dead = kw.get("residual_deadzone", 0.0)
    try:
        dead_f = float(dead)
    except (TypeError, ValueError):
        dead_f = math.nan
    if isinstance(dead, (bool, np.bool_)) or not 0.0 <= dead_f < 1.0:
        raise ValueError(f"residual_deadzone must be a number in [0, 1), got {dead!r}")

    limit = kw.get("torque_limit_nm", 1000.0)
    if limit is not None:
        limit = _positive("torque_limit_nm", limit)
    lim_spec = np.asarray(scenario.actuator.torque_limit_nm, dtype=float)
    if limit is None and np.any(np.isinf(lim_spec)):
        raise ValueError(
            f"torque_limit_nm is required: scenario {scenario.name!r} has no actuator torque "
            "limit, and actions are fractions of it"
        )

    cfg_probe = EnvConfig(scenario=scenario, controller=ctrl, controller_kwargs=dict(ckw))
    probe = cfg_probe.make_controller()  # bad controller names / parameters raise here
    probe.reset(1)
    gains = kw.get("gains")
    if gains is None:
        gains = tuple(probe.schedulable)
    else:
        gains = _name_tuple("gains", gains)
        bad = [g for g in gains if g not in probe.schedulable]
        if bad:
            raise ValueError(
                f"gains: {bad[0]!r} is not schedulable for {probe.name}; "
                f"valid: {', '.join(probe.schedulable)}"
            )
    if mode == "gains":
        if not gains:
            raise ValueError(
                f"gains: controller {probe.name} declares no schedulable gains for "
                "action_mode='gains'"
            )
    gb_in = kw.get("gain_bounds") or {}
    if not isinstance(gb_in, Mapping):
        raise ValueError(f"gain_bounds must be a dict of name: [lo, hi], got {gb_in!r}")
    gain_bounds: dict[str, tuple[float, float]] = {}
    for g, b in gb_in.items():
        if g not in gains:
            raise ValueError(
                f"gain_bounds: {g!r} is not one of the scheduled gains {', '.join(gains)}"
            )
        try:
            lo, hi = (float(x) for x in b)
        except (TypeError, ValueError):
            raise ValueError(f"gain_bounds[{g!r}] must be [lo, hi], got {b!r}") from None
        gain_bounds[str(g)] = (lo, hi)
    if mode == "gains":
        for g in gains:
            lo, hi = gain_bounds.get(g, probe.schedulable[g])
            if not (0 <= lo <= 1 <= hi and math.isfinite(hi)):
                where = "gain_bounds" if g in gain_bounds else "gains"
                raise ValueError(
                    f"{where}: the bounds {(lo, hi)!r} of {g!r} must satisfy 0 <= lo <= 1 <= hi"
                )
    internals = probe.internals()
    for feat, key in (("sliding", "s"), ("k_hat", "k_hat")):
        if feat in feats and key not in internals:
            raise ValueError(
                f"obs_features: {feat!r} needs a sliding-mode base controller; "
                f"{probe.name} has no {key!r}"
            )

    bounds = {}
    for name in ("max_contour_error_m", "max_joint_error_rad", "max_joint_speed_rad_s"):
        bounds[name] = _positive(name, kw.get(name, getattr(EnvConfig, name)), allow_inf=True)
    size = kw.get("render_size", 400)
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 32 <= size <= 4096:
        raise ValueError(f"render_size must be an integer in [32, 4096] px, got {size!r}")

    engine = kw.get("engine", "numpy")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}, got {engine!r}")
    if engine == "fast":
        try:
            from contour_env.engine.compiled import unsupported_reason
        except ImportError as exc:  # numba missing
            raise ValueError(f"engine='fast' needs numba: {exc}") from None
        why = unsupported_reason(scenario, probe)
        if why is not None:
            raise ValueError(
                f"engine='fast' does not support {why} (scenario {scenario.name!r}); "
                "use engine='numpy'"
            )

    return EnvConfig(
        scenario=scenario,
        action_mode=mode,
        controller=ctrl,
        controller_kwargs=dict(ckw),
        agent_period=period,
        obs_features=feats,
        preview_s=preview,
        reward_weights=weights,
        residual_fraction=frac,
        residual_after_limit=bool(after),
        residual_deadzone=dead_f,
        gains=tuple(gains) if mode == "gains" else (),
        gain_bounds=gain_bounds if mode == "gains" else {},
        torque_limit_nm=limit,
        render_size=int(size),
        engine=engine,
        **bounds,
    )


def residual_action(action: np.ndarray, deadzone: float) -> np.ndarray:
    """The applied residual action (in units of the residual bound) for a residual-mode action.

    ``sign(a) max(|a| - d, 0) / (1 - d)`` elementwise: zero for ``|a| <= d``, then linear up to
    1 at ``|a| = 1``, so the bound is still reached. ``d = 0`` returns ``a`` itself.
    """
    if deadzone == 0.0:
        return action
    return np.sign(action) * (np.maximum(np.abs(action) - deadzone, 0.0) / (1.0 - deadzone))


def obs_layout(cfg: EnvConfig) -> tuple[dict[str, slice], list[str]]:
    """Slices of each feature group in the observation, and one label per index."""
    n_act = action_dim(cfg)
    labels_of = {
        "joint_error": ["e1", "e2", "de1", "de2"],
        "task_error": ["ex", "ey", "dex", "dey"],
        "contour_error": ["eps_est", "deps_est", "eps_exact"],
        "direction": ["dir_x", "dir_y"],
        "preview": [f"preview{i}_{c}" for i in range(len(cfg.preview_s)) for c in "xy"],
        "corner": ["t_corner"],
        "joint_state": ["q1", "q2", "dq1", "dq2"],
        "base_torque": ["tau_base1", "tau_base2"],
        "sliding": ["s1", "s2"],
        "k_hat": ["k_hat1", "k_hat2"],
        "prev_action": [f"prev_action{i}" for i in range(n_act)],
        "time": ["time"],
        "fault": ["fault"],
    }
    index: dict[str, slice] = {}
    labels: list[str] = []
    for f in cfg.obs_features:
        index[f] = slice(len(labels), len(labels) + len(labels_of[f]))
        labels += labels_of[f]
    return index, labels


def action_dim(cfg: EnvConfig) -> int:
    return len(cfg.gains) if cfg.action_mode == "gains" else 2


def make_spaces(cfg: EnvConfig) -> tuple[spaces.Box, spaces.Box]:
    """(observation_space, action_space) of one episode."""
    _, labels = obs_layout(cfg)
    obs = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(len(labels),), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(action_dim(cfg),), dtype=np.float32)
    return obs, act


def check_actions(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Actions as float64 clipped to [-1, 1]; NaN or a wrong shape raises ValueError."""
    try:
        a = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be an array of shape {shape}, got {actions!r}") from None
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    if np.any(np.isnan(a)):
        raise ValueError(f"action contains NaN: {a.tolist()}")
    return np.clip(a, -1.0, 1.0)


# ====================================================================== batched core
class _Cohort:
    """Episodes that started together: one BatchSim, one controller, rows -> slots."""

    def __init__(self, sim: BatchSim, slots: np.ndarray, scale: np.ndarray):
        self.sim = sim
        self.slots = slots  # (rows,) slot index of each row, -1 once retired
        self.scale = scale  # (rows, 2) torque scale [N m]

    @property
    def live(self) -> np.ndarray:
        return self.slots >= 0


@dataclass
class StepBatch:
    """Per-episode results of a reset or a step, arrays over the requested slots."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, Any]
    metrics: list[dict[str, float] | None]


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
        self.obs_index, self.obs_labels = obs_layout(cfg)
        self.obs_dim = len(self.obs_labels)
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
        if self.cfg.engine == "fast":
            from contour_env.engine.compiled import FastBatchSim

            # Serial kernels: the env calls one tick at a time, where a thread pool's fork and
            # join cost more than the batch (measured on 2 cores).
            return FastBatchSim(
                self.scenario, self.cfg.make_controller(), record=self.record, parallel=False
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
        return StepBatch(obs, zeros, no, no.copy(), info, [None] * len(slots))

    def _retire(self, s: int) -> None:
        c = self._cohort[s]
        if c is not None:
            c.slots[self._row[s]] = -1
            if not np.any(c.live):
                self._release(c)
        self._cohort[s] = None
        self.live[s] = False

    # ------------------------------------------------------------------ step
    def step(self, slots: Sequence[int], actions: np.ndarray) -> StepBatch:
        """One agent step of the live episodes in ``slots``; ``actions`` (len(slots), A)."""
        slots = np.asarray(slots, dtype=np.int64)
        if not np.all(self.live[slots]):
            bad = int(slots[np.argmin(self.live[slots])])
            raise RuntimeError(f"episode {bad} is over (or was never reset): call reset() first")
        m = len(slots)
        pos = np.full(self.n, -1, dtype=np.int64)
        pos[slots] = np.arange(m)
        obs = np.zeros((m, self.obs_dim), dtype=np.float32)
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
            parts.append((p, info))
            for j, pj in enumerate(p):
                metrics[pj] = met[j]
        info = _merge_infos(parts, m)
        # Retire finished episodes (their cohort is recycled once none is left).
        done = term | trunc
        for j in np.flatnonzero(done):
            self._retire(int(slots[j]))
        return StepBatch(obs, reward, term, trunc, info, metrics)

    def _advance(self, c: _Cohort, rows: np.ndarray, act: np.ndarray):
        cfg = self.cfg
        sim = c.sim
        n_t = min(cfg.agent_period, sim.n_ticks - sim.k)
        residual = override = None
        if cfg.action_mode == "torque":
            override = act * c.scale
        elif cfg.action_mode == "residual":
            applied = residual_action(act, cfg.residual_deadzone)
            residual = applied * (cfg.residual_fraction * c.scale)
        else:
            g = self._gain_scale(act)
            sim.controller.set_gain_scale(
                {name: np.ascontiguousarray(g[:, i]) for i, name in enumerate(cfg.gains)}
            )
        abs_eps = np.zeros(sim.n)
        abs_e = np.zeros(sim.n)
        effort = np.zeros(sim.n)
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
        t_arr = np.empty((len(DEFAULT_REWARD_WEIGHTS), len(rows)))  # rows: contour .. residual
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
        if not np.all(np.isfinite(t_arr)):
            t_arr = np.nan_to_num(t_arr, nan=_BIG, posinf=_BIG)
        np.clip(t_arr, 0.0, _BIG, out=t_arr)
        w = self.weights
        reward = -(w[0] * t_arr[0] + w[1] * t_arr[1] + w[2] * t_arr[2] + w[3] * t_arr[3])
        reward -= w[4] * t_arr[4] + w[5] * t_arr[5]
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

    # ------------------------------------------------------------------ observation
    def _observe(self, c: _Cohort, rows: np.ndarray, tau_base: np.ndarray):
        """Observation of the current state of ``rows`` and the raw signals behind it."""
        sim, ref, k = c.sim, self.ref, c.sim.k
        kk = min(k, self.n_ticks)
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
        dp = p - ref.pd[kk]
        dv = v - ref.vd[kk]
        nrm = ref.normal[kk]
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
        sc = OBS_SCALES
        cols: list[np.ndarray] = []
        m = len(rows)
        for f in self.cfg.obs_features:
            if f == "joint_error":
                cols += [e / sc["e"], de / sc["de"]]
            elif f == "task_error":
                cols += [dp / sc["dp"], dv / sc["dv"]]
            elif f == "contour_error":
                cols.append(
                    np.stack(
                        [
                            (dp[:, 0] * nrm[0] + dp[:, 1] * nrm[1]) / sc["eps"],
                            (dv[:, 0] * nrm[0] + dv[:, 1] * nrm[1]) / sc["deps"],
                            eps_exact / sc["eps"],
                        ],
                        axis=1,
                    )
                )
            elif f == "direction":
                cols.append(np.broadcast_to(self._direction[kk], (m, 2)))
            elif f == "preview":
                idx = np.minimum(kk + self._preview_ticks, self.n_ticks)
                ahead = ref.pd[idx][None, :, :] - p[:, None, :]
                cols.append(ahead.reshape(m, -1) / sc["preview"])
            elif f == "corner":
                cols.append(np.full((m, 1), self._corner[kk]))
            elif f == "joint_state":
                cols += [q / sc["q"], dq / sc["dq"]]
            elif f == "base_torque":
                cols.append(tau_base / c.scale[rows])
            elif f == "sliding":
                cols.append(np.asarray(sim.controller.internals()["s"])[rows] / sc["s"])
            elif f == "k_hat":
                cols.append(np.asarray(sim.controller.internals()["k_hat"])[rows] / sc["k_hat"])
            elif f == "prev_action":
                cols.append(self.prev_action[c.slots[rows]])
            elif f == "time":
                cols.append(np.full((m, 1), t / (self.n_ticks * self.dt)))
            elif f == "fault":
                cols.append(fault.astype(float)[:, None])
        obs = np.concatenate(cols, axis=1)
        finite = np.isfinite(obs)
        sig["finite"] = np.all(finite, axis=1)
        if not np.all(sig["finite"]):
            obs = np.nan_to_num(obs, nan=0.0, posinf=OBS_CLIP, neginf=-OBS_CLIP)
        np.clip(obs, -OBS_CLIP, OBS_CLIP, out=obs)
        return obs.astype(np.float32), sig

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


# ====================================================================== single env
class ContourTrackingEnv(gym.Env):
    """Contour tracking with a two-link arm: residual, torque or gain-scheduling control.

    One episode of a scenario (default ``"paper"``: the paper's triangle, 3 s, fault on joint 1
    from 1.5 s) at a 1 ms control period. The base controller and the plant run every tick; the
    agent acts every ``agent_period`` ticks (default 5 = 5 ms), so an episode of the paper
    scenario is 3000 / 5 = 600 agent steps.

    ## Keyword arguments

    * ``scenario="paper"``: a registered name (:func:`contour_env.model.scenarios.get_scenario`; an
      unknown name lists the valid ones and the nearest) or a :class:`Scenario`.
    * ``action_mode="residual"``: ``"residual"``, ``"torque"`` or ``"gains"`` (below).
    * ``controller="CCCANTSMC"``: the base controller, a name of
      :data:`contour_env.control.laws.CONTROLLERS` or a :class:`Controller` (deep-copied per
      batch); ``controller_kwargs={}`` are its parameters (names only).
    * ``agent_period=5``: control ticks per agent step.
    * ``obs_features=DEFAULT_OBS_FEATURES``: feature groups of the observation (table below).
    * ``preview_s=(0.01, 0.025, 0.05)``: look-ahead times of the reference preview [s].
    * ``reward_weights=None``: overrides of :data:`DEFAULT_REWARD_WEIGHTS` (partial dict).
    * ``residual_fraction=0.05``: residual bound as a fraction of the torque limit.
    * ``residual_after_limit=False``: add the residual to the base torque clipped to the limit
      (the saturated command) instead of to the raw base torque (below).
    * ``residual_deadzone=0.0``: in residual mode, actions with ``|a_i| <= d`` apply no
      residual on that joint (below); ``0 <= d < 1``.
    * ``gains=None``: the schedulable gains an action scales in gains mode (default: all of
      ``controller.schedulable``, in its order).
    * ``gain_bounds=None``: ``{gain: (lo, hi)}`` replacing the controller's declared bounds
      in gains mode (``0 <= lo <= 1 <= hi``), e.g. ``{"kp_c": (0.1, 1000)}`` to let a schedule
      reach contour gains far above the nominal ones.
    * ``torque_limit_nm=1000.0``: the torque scale of the actions on joints whose scenario
      actuator has no limit (then nothing is clipped); a finite scenario limit takes precedence.
      ``None`` requires a finite scenario limit.
    * ``max_contour_error_m=0.1``, ``max_joint_error_rad=1.0``, ``max_joint_speed_rad_s=50.0``:
      failure bounds (termination below).
    * ``render_mode=None`` or ``"rgb_array"``; ``render_size=400`` [px].
    * ``engine="numpy"``: ``"numpy"`` steps :class:`contour_env.engine.numpy_sim.BatchSim`,
      ``"fast"`` the
      compiled :class:`contour_env.engine.compiled.FastBatchSim` (numba; same episodes to ~1e-13,
      several
      times faster; raises ValueError for a scenario it does not support).

    A bad value raises ValueError naming the keyword (an unknown keyword too).

    ## Action space: ``Box(-1, 1, (A,), float32)``; values outside are clipped, NaN raises

    ``limit``: the episode's actuator torque limit per joint (drawn with the scenario), or
    ``torque_limit_nm`` on a joint whose actuator has none.

    * ``"torque"`` (A = 2): ``tau = a * limit`` per joint; the base controller does not run.
    * ``"residual"`` (A = 2): ``tau = clip(tau_base + a * residual_fraction * limit, +-limit)``,
      clipped once. With ``residual_after_limit=True``:
      ``tau = clip(clip(tau_base, +-limit) + a * residual_fraction * limit, +-limit)``, so a
      residual can act while the base controller is saturated (a high-gain base may command
      many times the limit). ``a = 0`` is exactly the base controller's run either way.
      With ``residual_deadzone=d > 0``, ``a`` in these formulas is replaced by
      ``u = sign(a) max(|a| - d, 0) / (1 - d)`` (:func:`residual_action`): any ``|a_i| <= d`` is
      exactly the base controller's torque on joint i, and ``|a_i| = 1`` still gives the bound.
    * ``"gains"`` (A = len(gains)): each gain g of the base controller with declared bounds
      ``(lo, hi)`` (``Controller.schedulable``) is multiplied by ``hi**a`` for ``a >= 0`` and by
      ``lo**(-a)`` for ``a < 0`` (by ``1 + a (1 - lo)`` when ``lo = 0``): ``scale(0) = 1``
      exactly (the nominal law), ``scale(1) = hi``, ``scale(-1) = lo``, the same factor on both
      joints. The action holds over the agent step.

    ## Observation space: ``Box(-10, 10, (D,), float32)``

    The groups of ``obs_features`` in this fixed order; each value is divided by its scale and
    the vector clipped to [-10, 10]. ``q``, ``dq``: true joint state at the current time ``t``
    (the sensor model acts on the base controller only); ``qd, dqd, pd, vd``: reference at ``t``;
    ``p = FK(q)``, ``v = J(q) dq``; ``n``: the reference's left normal (eq. 40). Default
    indices (D = 24 with three preview points):

    | index | group | quantity | scale |
    | --- | --- | --- | --- |
    | 0, 1 | joint_error | ``e = q - qd`` (joint 1, 2) | 0.1 rad |
    | 2, 3 | joint_error | ``de = dq - dqd`` | 2 rad/s |
    | 4, 5 | task_error | ``p - pd`` (x, y) | 0.01 m |
    | 6, 7 | task_error | ``v - vd`` (x, y) | 0.2 m/s |
    | 8 | contour_error | estimate ``n . (p - pd)`` (eq. 40) | 0.01 m |
    | 9 | contour_error | its rate ``n . (v - vd)`` | 0.2 m/s |
    | 10 | contour_error | exact signed distance to the contour | 0.01 m |
    | 11, 12 | direction | unit tangent of the reference (cos, sin) | 1 |
    | 13 .. 18 | preview | ``pd(t + h) - p`` (x, y) for h in preview_s | 0.02 m |
    | 19 | corner | ``min(t_knot - t, 0.25 s)``, t_knot: next polyline knot after t | 0.25 s |
    | 20, 21 | joint_state | ``q`` | pi rad |
    | 22, 23 | joint_state | ``dq`` | 5 rad/s |

    (corner: the knots are the corners and the end of the motion; 1 for smooth contours.)

    Optional groups, appended in this order when listed in ``obs_features``:

    | size | group | quantity | scale |
    | --- | --- | --- | --- |
    | 2 | base_torque | base controller torque at the last tick (before residual and clip) | limit |
    | 2 | sliding | sliding variable s of the base controller | 10 rad/s |
    | 2 | k_hat | adaptive estimate K_hat of the base controller | 10 N m |
    | A | prev_action | the action of the last step (0 after reset) | 1 |
    | 1 | time | ``t / duration`` | 1 |
    | 1 | fault | 1 once a fault has begun (not observed by default) | 1 |

    ``env.obs_index`` maps each group to its slice, ``env.obs_labels`` names every index.

    ## Reward

    ``r = -(w_contour C + w_joint J + w_effort E + w_action_rate R + w_termination F
    + w_residual Q)``, with the terms averaged over the ``n`` ticks of the step (states after
    each tick, so every one follows the action): ``C = mean |eps| / 1 mm`` (eps: exact contour
    error), ``J = mean (|e1| + |e2|) / 0.01 rad``, ``E = mean sum_j (tau_j / limit_j)^2``
    (applied torque), ``R = sum_i (a_i - a_prev,i)^2`` (a_prev = 0 after reset), ``F`` = the
    number of agent steps left when the episode fails (0 otherwise), ``Q = sum_i u_i^2`` with
    ``u`` the applied residual action after the dead zone (residual mode; 0 otherwise). Defaults
    :data:`DEFAULT_REWARD_WEIGHTS`: contour 1, joint 0.1, effort 0.01, action_rate 0.05,
    termination 10 (a failure costs as much as a 10 mm error for the rest of the episode),
    residual 0. ``info["reward_terms"]`` holds C, J, E, R, F, Q (unweighted), keyed by the
    weights' names.

    ## Episode end

    ``truncated`` when the scenario's duration is reached (``scenario.n_ticks`` ticks).
    ``terminated`` on failure, checked after every step, ``info["termination_reason"]`` one of
    (highest priority first): ``"diverged"`` (non-finite state or observation), ``"joint_speed"``
    (``|dq_j| > max_joint_speed_rad_s``), ``"joint_range"`` (``|q1| > 2 pi`` or the elbow
    leaves ``0 < elbow * q2 < pi``: it straightens past the singularity or folds onto link 1),
    ``"joint_error"`` (``|e_j| > max_joint_error_rad``) and ``"contour_error"`` (the tip leaves
    the workspace tube ``|eps| <= max_contour_error_m`` around the contour); None otherwise.

    ## Info

    ``t`` [s], ``q``, ``dq``, ``contour_error`` (exact, [m]) and ``joint_error`` (e, [rad]) of the
    current state, ``torque`` (applied at the last tick, [N m]), ``fault_active``,
    ``reward_terms``, ``termination_reason``; ``episode_seed`` after reset; at the episode's
    end ``episode_metrics``, the scores of :mod:`contour_env.model.metrics` over the ticks run.

    ## Vectorised

    ``gym.make_vec("ContourTracking-v0", num_envs=N)`` gives the native batched
    :class:`contour_env.envs.vector.ContourTrackingVectorEnv` (autoreset ``NEXT_STEP``);
    :class:`contour_env.envs.sb3.ContourTrackingSB3VecEnv` is the same batch as an SB3 ``VecEnv``.

    ## Seeding

    ``reset(seed=s)`` seeds ``self.np_random``; each episode's seed is
    ``np_random.integers(2**63)`` and seeds all the scenario's random parts
    (:mod:`contour_env.model.rng`). ``options={"episode_seed": k}`` pins the episode seed instead.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 200}

    def __init__(
        self,
        scenario: str | Scenario = "paper",
        *,
        action_mode: str = "residual",
        controller: str | Controller = "CCCANTSMC",
        controller_kwargs: Mapping[str, Any] | None = None,
        agent_period: int = 5,
        obs_features: Sequence[str] = DEFAULT_OBS_FEATURES,
        preview_s: Sequence[float] = (0.01, 0.025, 0.05),
        reward_weights: Mapping[str, float] | None = None,
        residual_fraction: float = 0.05,
        residual_after_limit: bool = False,
        residual_deadzone: float = 0.0,
        gains: Sequence[str] | None = None,
        gain_bounds: Mapping[str, Sequence[float]] | None = None,
        torque_limit_nm: float | None = 1000.0,
        max_contour_error_m: float = 0.1,
        max_joint_error_rad: float = 1.0,
        max_joint_speed_rad_s: float = 50.0,
        render_mode: str | None = None,
        render_size: int = 400,
        engine: str = "numpy",
        **unknown: Any,
    ) -> None:
        _unknown_kwargs(unknown, [*_KWARGS, "render_mode"])
        kwargs = {k: v for k, v in locals().items() if k in _KWARGS}
        self.config = make_config(**kwargs)
        self.render_mode = _check_render_mode(render_mode)
        self._core = BatchCore(1, self.config, track_path=self.render_mode is not None)
        self.observation_space, self.action_space = make_spaces(self.config)
        self.metadata = {**type(self).metadata, "render_fps": self._core.fps}

    # convenient read-only views
    @property
    def scenario(self) -> Scenario:
        return self.config.scenario

    @property
    def obs_index(self) -> dict[str, slice]:
        return self._core.obs_index

    @property
    def obs_labels(self) -> list[str]:
        return self._core.obs_labels

    @property
    def n_agent_steps(self) -> int:
        """Agent steps of a full episode."""
        return self._core.n_agent_steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        ep = episode_seed_from(self.np_random, options)
        out = self._core.reset([0], [ep])
        return out.obs[0], _info_row(out, 0)

    def step(self, action):
        a = check_actions(action, self.action_space.shape)
        out = self._core.step([0], a[None])
        return (
            out.obs[0],
            float(out.reward[0]),
            bool(out.terminated[0]),
            bool(out.truncated[0]),
            _info_row(out, 0),
        )

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render() without a render mode: "
                'gym.make("ContourTracking-v0", render_mode="rgb_array")'
            )
            return None
        return self._core.render(0)

    def close(self) -> None:
        pass


def _check_render_mode(render_mode: str | None) -> str | None:
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    return render_mode


def episode_seed_from(rng: np.random.Generator, options: Mapping[str, Any] | None) -> int:
    """The next episode seed: ``options["episode_seed"]`` if given, else drawn from ``rng``."""
    options = dict(options or {})
    ep = options.pop("episode_seed", None)
    if options:
        raise ValueError(f"options: unknown key {sorted(options)[0]!r}; valid keys: 'episode_seed'")
    if ep is None:
        return int(rng.integers(2**63))
    if isinstance(ep, bool) or not isinstance(ep, (int, np.integer)) or ep < 0:
        raise ValueError(f"options['episode_seed'] must be an integer >= 0, got {ep!r}")
    return int(ep)


def _info_row(out: StepBatch, j: int) -> dict[str, Any]:
    """The info of one episode of a StepBatch, as plain Python values and small arrays."""
    info: dict[str, Any] = {}
    for k, v in out.info.items():
        if isinstance(v, dict):
            info[k] = {kk: float(vv[j]) for kk, vv in v.items()}
        elif v.ndim > 1:
            info[k] = v[j].copy()
        elif v.dtype == bool:
            info[k] = bool(v[j])
        elif v.dtype == object:
            info[k] = v[j]
        else:
            info[k] = float(v[j])
    if out.metrics[j] is not None:
        info["episode_metrics"] = out.metrics[j]
    return info
