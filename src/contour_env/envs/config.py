"""The environment's settings: the observation, action and reward definitions, and
:func:`make_config`, which validates the keyword arguments into an :class:`EnvConfig`.

Nothing here steps a simulation; :mod:`contour_env.envs.core` does, and
:class:`contour_env.envs.env.ContourTrackingEnv` documents every keyword.
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from contour_env.control.laws import Controller, make_controller, not_numeric
from contour_env.envs import render
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario

__all__ = [
    "EnvConfig",
    "make_config",
    "ACTION_MODES",
    "OBS_FEATURES",
    "DEFAULT_OBS_FEATURES",
    "OBS_SCALES",
    "OBS_CLIP",
    "DEFAULT_REWARD_WEIGHTS",
    "REWARD_SCALES",
    "TERMINATION_REASONS",
    "ENGINES",
    "residual_action",
    "obs_layout",
    "action_dim",
    "make_spaces",
    "check_actions",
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
    "saturation",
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
_CONTROLLER_FEATURES = ("base_torque", "sliding", "k_hat", "saturation")
#: The most agent-step observations ``obs_history`` may stack (:mod:`contour_env.envs.history`).
MAX_OBS_HISTORY = 64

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
    "chattering": 0.0,
    "contour_sq": 0.0,
}
#: Scales of the reward terms.
REWARD_SCALES = {"contour_m": 1e-3, "joint_rad": 1e-2}

#: Failure reasons, highest priority first.
TERMINATION_REASONS = ("diverged", "joint_speed", "joint_range", "joint_error", "contour_error")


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
    obs_history: int = 1
    preview_s: tuple[float, ...] = (0.01, 0.025, 0.05)
    reward_weights: Mapping[str, float] = field(
        default_factory=lambda: dict(DEFAULT_REWARD_WEIGHTS)
    )
    residual_fraction: float = 0.05
    residual_after_limit: bool = False
    residual_deadzone: float = 0.0
    residual_max_nm: float | None = None
    gains: tuple[str, ...] = ()
    gain_bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    torque_limit_nm: float | None = 1000.0
    max_contour_error_m: float = 0.1
    max_joint_error_rad: float = 1.0
    max_joint_speed_rad_s: float = 50.0
    render_size: int = 400
    engine: str = "numpy"  # the resolved engine: make_config turns the env's "auto" into this
    observe: str = "measured"

    @property
    def scenario_name(self) -> str:
        """The scenario's name (what ``VecEnv.get_attr("scenario_name")`` gives each env)."""
        return self.scenario.name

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
    "obs_history",
    "preview_s",
    "reward_weights",
    "residual_fraction",
    "residual_after_limit",
    "residual_deadzone",
    "residual_max_nm",
    "gains",
    "gain_bounds",
    "torque_limit_nm",
    "max_contour_error_m",
    "max_joint_error_rad",
    "max_joint_speed_rad_s",
    "render_size",
    "engine",
    "observe",
)
#: The simulators: ``"auto"`` (the default) resolves to ``"fast"`` where the compiled engine
#: runs the scenario and base controller (same episodes, several times faster), else
#: ``"numpy"``; :attr:`EnvConfig.engine` holds the resolved one. ``"v0.1"``: the engine and
#: kernel release 0.1 picked (see :data:`contour_env.engine.ENGINES`), which the leaderboard
#: uses for the v1 suite so its published numbers reproduce.
ENGINES = ("auto", "numpy", "fast", "v0.1")
#: What the agent's state features are computed from: ``"measured"`` (default), the state
#: the base controller measures at the same tick (the sensor's delay, noise, encoder grid and
#: velocity estimate); ``"true"``, the plant's true state (privileged: no real controller has
#: it; the leaderboard marks agents that use it).
OBSERVE_MODES = ("measured", "true")
#: What an agent file whose env_kwargs name no ``observe`` observed: it was trained before the
#: option existed, when the observation was always the true state.
LEGACY_AGENT_OBSERVE = "true"


def _did_you_mean(name: str, valid: Sequence[str]) -> str:
    near = difflib.get_close_matches(str(name), list(valid), n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _unknown_kwargs(unknown: Mapping[str, Any], valid: Sequence[str]) -> None:
    if unknown:
        name = sorted(unknown)[0]
        raise ValueError(
            f"unknown keyword argument {name!r}{_did_you_mean(name, valid)}; "
            f"valid keywords: {', '.join(valid)}"
        )


def _real(value: Any) -> float:
    """``value`` as a float; TypeError for what only looks like a number (a bool, True read as
    1.0; a string, ``"0.1"``; bytes: :func:`contour_env.control.laws.not_numeric`)."""
    if not_numeric(value):
        raise TypeError(f"not a number: {value!r}")
    return float(value)


def _positive(name: str, value: Any, allow_inf: bool = False) -> float:
    try:
        v = _real(value)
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


def _integer(name: str, value: Any, lo: int, hi: float, what: str) -> int:
    """``value`` as an int in [lo, hi]; ``what`` describes the range in the error."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer {what}, got {value!r}")
    return int(value)


# ---------------------------------------------------------------- make_config, by concern
def _action_mode(mode: Any) -> str:
    if mode not in ACTION_MODES:
        raise ValueError(
            f"action_mode {mode!r} is unknown{_did_you_mean(mode, ACTION_MODES)}; "
            f"valid: {', '.join(ACTION_MODES)}"
        )
    return mode


def _controller(ctrl: Any, ckw: Any, scenario: Scenario) -> tuple[str | Controller, dict]:
    """The base controller (a name or a Controller) and its keyword arguments."""
    ckw = ckw or {}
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
    for key, what in (("model", "nominal arm"), ("dt", "control period")):
        if key in ckw:
            raise ValueError(
                f"controller_kwargs: {key!r} is not a parameter of the law: its {what} is the "
                "scenario's"
            )
    return ctrl, dict(ckw)


def _obs_features(value: Any, mode: str) -> tuple[str, ...]:
    """The observed feature groups, in the canonical order of :data:`OBS_FEATURES`."""
    feats = _name_tuple("obs_features", value)
    bad = [f for f in feats if f not in OBS_FEATURES]
    if bad:
        raise ValueError(
            f"obs_features: unknown feature {bad[0]!r}{_did_you_mean(bad[0], OBS_FEATURES)}; "
            f"valid: {', '.join(OBS_FEATURES)}"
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
    return feats


def _preview(preview: Any) -> tuple[float, ...]:
    """The look-ahead times of the reference preview [s]."""
    try:
        preview = tuple(_real(h) for h in preview)
    except (TypeError, ValueError):
        raise ValueError(
            f"preview_s must be a sequence of times > 0 [s], got {preview!r}"
        ) from None
    if not preview or not all(h > 0 and math.isfinite(h) for h in preview):
        raise ValueError(
            f"preview_s must be a non-empty sequence of times > 0 [s], got {preview!r}"
        )
    return preview


def _reward_weights(rw: Any) -> dict[str, float]:
    """:data:`DEFAULT_REWARD_WEIGHTS` with the overrides ``rw`` (a partial dict or None)."""
    weights = dict(DEFAULT_REWARD_WEIGHTS)
    if rw is None:
        return weights
    if not isinstance(rw, Mapping):
        raise ValueError(f"reward_weights must be a dict, got {rw!r}")
    for k, v in rw.items():
        if k not in DEFAULT_REWARD_WEIGHTS:
            valid = ", ".join(DEFAULT_REWARD_WEIGHTS)
            raise ValueError(f"reward_weights: unknown term {k!r}; valid: {valid}")
        try:
            fv = _real(v)
        except (TypeError, ValueError):
            raise ValueError(f"reward_weights[{k!r}] must be a number >= 0, got {v!r}") from None
        if not (fv >= 0 and math.isfinite(fv)):
            raise ValueError(f"reward_weights[{k!r}] must be a finite number >= 0, got {v!r}")
        weights[k] = fv
    return weights


def _residual(kw: Mapping[str, Any]) -> dict[str, Any]:
    """``residual_fraction``, ``residual_after_limit``, ``residual_deadzone`` and
    ``residual_max_nm``, validated."""
    frac = _positive("residual_fraction", kw.get("residual_fraction", 0.05))
    if frac > 1:
        raise ValueError(f"residual_fraction must lie in (0, 1], got {frac!r}")
    after = kw.get("residual_after_limit", False)
    if not isinstance(after, (bool, np.bool_)):
        raise ValueError(f"residual_after_limit must be True or False, got {after!r}")
    dead = kw.get("residual_deadzone", 0.0)
    try:
        dead_f = _real(dead)
    except (TypeError, ValueError):
        dead_f = math.nan
    if not 0.0 <= dead_f < 1.0:
        raise ValueError(f"residual_deadzone must be a number in [0, 1), got {dead!r}")
    cap = kw.get("residual_max_nm")
    if cap is not None:
        cap = _positive("residual_max_nm", cap)
        if not math.isfinite(cap):
            raise ValueError(f"residual_max_nm must be a finite number > 0 [N m], got {cap!r}")
    return {
        "residual_fraction": frac,
        "residual_after_limit": bool(after),
        "residual_deadzone": dead_f,
        "residual_max_nm": cap,
    }


def _torque_limit(limit: Any, scenario: Scenario) -> float | None:
    """The torque scale of the actions on joints without an actuator limit."""
    if limit is not None:
        limit = _positive("torque_limit_nm", limit)
    lim_spec = np.asarray(scenario.actuator.torque_limit_nm, dtype=float)
    if limit is None and np.any(np.isinf(lim_spec)):
        raise ValueError(
            f"torque_limit_nm is required: scenario {scenario.name!r} has no actuator torque "
            "limit, and actions are fractions of it"
        )
    return limit


def _gains(
    gains: Any, gb_in: Any, mode: str, probe: Controller
) -> tuple[tuple[str, ...], dict[str, tuple[float, float]]]:
    """The scheduled gains and their bounds (checked against ``probe.schedulable``); outside
    ``action_mode='gains'`` neither may be given (None or empty)."""
    if mode != "gains":
        for name, given in (("gains", gains), ("gain_bounds", gb_in)):
            if given is not None and not (hasattr(given, "__len__") and len(given) == 0):
                raise ValueError(
                    f"{name} applies in action_mode='gains' only, got {name}={given!r} with "
                    f"action_mode={mode!r}"
                )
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
    if mode == "gains" and not gains:
        raise ValueError(
            "gains: an empty list schedules nothing; name at least one of "
            f"{', '.join(probe.schedulable)} (or leave gains out: all of them)"
            if probe.schedulable
            else f"gains: controller {probe.name} declares no schedulable gains for "
            "action_mode='gains'"
        )
    gb_in = gb_in or {}
    if not isinstance(gb_in, Mapping):
        raise ValueError(f"gain_bounds must be a dict of name: [lo, hi], got {gb_in!r}")
    gain_bounds: dict[str, tuple[float, float]] = {}
    for g, b in gb_in.items():
        if g not in gains:
            raise ValueError(
                f"gain_bounds: {g!r} is not one of the scheduled gains {', '.join(gains)}"
            )
        try:
            lo, hi = (_real(x) for x in b)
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
    return tuple(gains), gain_bounds


def _check_controller_features(feats: tuple[str, ...], probe: Controller) -> None:
    """The sliding-mode features need a base controller that has them."""
    internals = probe.internals()
    for feat, key in (("sliding", "s"), ("k_hat", "k_hat")):
        if feat in feats and key not in internals:
            raise ValueError(
                f"obs_features: {feat!r} needs a sliding-mode base controller; "
                f"{probe.name} has no {key!r}"
            )


def _failure_bounds(kw: Mapping[str, Any]) -> dict[str, float]:
    """The failure bounds of the termination check (inf switches one off)."""
    return {
        name: _positive(name, kw.get(name, getattr(EnvConfig, name)), allow_inf=True)
        for name in ("max_contour_error_m", "max_joint_error_rad", "max_joint_speed_rad_s")
    }


def _engine(engine: Any, scenario: Scenario, probe: Controller) -> str:
    """The simulator, resolved: ``"numpy"``, or ``"fast"`` where the compiled engine runs the
    scenario (``"auto"``: fast where supported and numba imports, else numpy)."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}, got {engine!r}")
    if engine in ("auto", "v0.1"):
        try:
            from contour_env.engine.compiled import supports
        except ImportError:  # numba missing: the numpy engine gives the same episodes
            return "numpy"
        release = "v0.1" if engine == "v0.1" else None
        if not supports(scenario, probe, release=release):
            return "numpy"
        return "fast" if release is None else "v0.1"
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
    return engine


def make_config(**kwargs: Any) -> EnvConfig:
    """Validate the environment's keyword arguments; any bad one raises ValueError naming it.

    One helper per concern checks its keywords, in a fixed order (the first bad keyword is the
    one reported); the controller-dependent ones (gains, the sliding-mode features, the fast
    engine's support) are checked against a probe of the base controller.
    """
    kw = {k: kwargs.pop(k) for k in list(kwargs) if k in _KWARGS}
    _unknown_kwargs(kwargs, _KWARGS)
    scenario = get_scenario(kw.get("scenario", "paper"))  # unknown names list the valid ones
    mode = _action_mode(kw.get("action_mode", "residual"))
    ctrl, ckw = _controller(
        kw.get("controller", "CCCANTSMC"), kw.get("controller_kwargs"), scenario
    )
    ticks = scenario.n_ticks
    period = _integer(
        "agent_period",
        kw.get("agent_period", 5),
        1,
        ticks,
        f"in [1, {ticks}] (control ticks; the scenario's episode has {ticks})",
    )
    feats = _obs_features(kw.get("obs_features", DEFAULT_OBS_FEATURES), mode)
    history = _integer(
        "obs_history", kw.get("obs_history", 1), 1, MAX_OBS_HISTORY, f"in [1, {MAX_OBS_HISTORY}]"
    )
    preview = _preview(kw.get("preview_s", (0.01, 0.025, 0.05)))
    weights = _reward_weights(kw.get("reward_weights"))
    residual = _residual(kw)
    limit = _torque_limit(kw.get("torque_limit_nm", 1000.0), scenario)
    # Bad controller names / parameters raise here:
    probe = EnvConfig(scenario=scenario, controller=ctrl, controller_kwargs=ckw).make_controller()
    probe.reset(1)
    gains, gain_bounds = _gains(kw.get("gains"), kw.get("gain_bounds"), mode, probe)
    _check_controller_features(feats, probe)
    bounds = _failure_bounds(kw)
    lo, hi = render.MIN_SIZE, render.MAX_SIZE
    size = _integer("render_size", kw.get("render_size", 400), lo, hi, f"in [{lo}, {hi}] px")
    engine = _engine(kw.get("engine", "auto"), scenario, probe)
    observe = kw.get("observe", "measured")
    if observe not in OBSERVE_MODES:
        raise ValueError(
            f"observe must be one of {', '.join(map(repr, OBSERVE_MODES))}, got {observe!r}"
        )
    return EnvConfig(
        scenario=scenario,
        action_mode=mode,
        controller=ctrl,
        controller_kwargs=ckw,
        agent_period=period,
        obs_features=feats,
        obs_history=history,
        preview_s=preview,
        reward_weights=weights,
        gains=gains if mode == "gains" else (),
        gain_bounds=gain_bounds if mode == "gains" else {},
        torque_limit_nm=limit,
        render_size=size,
        engine=engine,
        observe=observe,
        **residual,
        **bounds,
    )


def residual_bound(cfg: EnvConfig, scale: np.ndarray) -> np.ndarray:
    """The residual bound [N m] per episode and joint: ``residual_fraction * scale`` (the
    torque limit), at most ``residual_max_nm`` where that is set."""
    bound = cfg.residual_fraction * scale
    if cfg.residual_max_nm is not None:
        bound = np.minimum(bound, cfg.residual_max_nm)
    return bound


def residual_action(action: np.ndarray, deadzone: float) -> np.ndarray:
    """The applied residual action (in units of the residual bound) for a residual-mode action.

    ``sign(a) max(|a| - d, 0) / (1 - d)`` elementwise: zero for ``|a| <= d``, then linear up to
    1 at ``|a| = 1``, so the bound is still reached. ``d = 0`` returns ``a`` itself.
    """
    if deadzone == 0.0:
        return action
    return np.sign(action) * (np.maximum(np.abs(action) - deadzone, 0.0) / (1.0 - deadzone))


def obs_layout(cfg: EnvConfig) -> tuple[dict[str, slice], list[str]]:
    """Slices of each feature group in one frame of the observation (the whole observation
    when ``obs_history`` is 1), and one label per index."""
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
        "saturation": ["sat1", "sat2"],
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
    """(observation_space, action_space) of one episode: ``obs_history`` frames of the
    :func:`obs_layout` observation (:mod:`contour_env.envs.history`)."""
    _, labels = obs_layout(cfg)
    shape = (len(labels) * cfg.obs_history,)
    obs = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=shape, dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(action_dim(cfg),), dtype=np.float32)
    return obs, act


def check_actions(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Actions as float64 clipped to [-1, 1] (a new array); NaN, a wrong shape or what is not
    real numbers (complex, text, bools) raises ValueError."""
    try:
        a = np.asarray(actions)
        if a.dtype.kind not in "fiu":
            raise TypeError
        a = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"action must be an array of real numbers of shape {shape}, got {actions!r}"
        ) from None
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    if not _CLIP:  # config imports no numba: the compiled clip comes with the first check
        from contour_env.envs.clip import clip_unit

        _CLIP.append(clip_unit)
    out = np.empty(a.size)
    if _CLIP[0](a.ravel(), out) >= 0:
        raise ValueError(f"action contains NaN: {a.tolist()}")
    return out.reshape(shape)


_CLIP: list = []  # check_actions' compiled clip (envs.clip.clip_unit), imported at its first call
