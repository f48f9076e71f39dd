"""Gymnasium environment: learning-augmented contour control of the two-link arm.

``ContourTrackingEnv`` (registered as ``ContourTracking-v0``) is one episode;
:class:`contour_env.envs.vector.ContourTrackingVectorEnv` runs N of them as arrays and
:mod:`contour_env.envs.sb3` exposes the same batch as a Stable-Baselines3 ``VecEnv``. All three are
thin front ends over :class:`contour_env.envs.core.BatchCore` (one control tick = 1 ms; the agent
acts every ``agent_period`` ticks), so one env and N envs compute the same numbers. The settings
and their validation live in :mod:`contour_env.envs.config`.

The names other modules import from here (the config, the core and their helpers) are
re-exported, so ``contour_env.envs.env.X`` keeps working for them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from contour_env.control.laws import Controller
from contour_env.envs.config import (
    _KWARGS,
    ACTION_MODES,
    DEFAULT_OBS_FEATURES,
    DEFAULT_REWARD_WEIGHTS,
    OBS_CLIP,
    OBS_FEATURES,
    TERMINATION_REASONS,
    EnvConfig,
    _unknown_kwargs,
    check_actions,
    make_config,
    make_spaces,
)
from contour_env.envs.config import residual_action as residual_action  # re-export
from contour_env.envs.config import residual_bound as residual_bound  # re-export
from contour_env.envs.core import BatchCore, StepBatch
from contour_env.model.rng import is_seed
from contour_env.model.scenarios import Scenario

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
    * ``agent_period=5``: control ticks per agent step, at most the episode's ticks.
    * ``obs_features=DEFAULT_OBS_FEATURES``: feature groups of the observation (table below).
    * ``obs_history=1``: agent steps of observations stacked into one (K frames, oldest first;
      after a reset every frame is the first observation: :mod:`contour_env.envs.history`).
    * ``preview_s=(0.01, 0.025, 0.05)``: look-ahead times of the reference preview [s], each
      rounded to whole control ticks (at least one).
    * ``reward_weights=None``: overrides of :data:`DEFAULT_REWARD_WEIGHTS` (partial dict).
    * ``residual_fraction=0.05``: residual bound as a fraction of the torque limit.
    * ``residual_after_limit=False``: add the residual to the base torque clipped to the limit
      (the saturated command) instead of to the raw base torque (below).
    * ``residual_deadzone=0.0``: in residual mode, actions with ``|a_i| <= d`` apply no
      residual on that joint (below); ``0 <= d < 1``.
    * ``residual_max_nm=None``: a ceiling on the residual bound [N m]: the bound is
      ``min(residual_fraction * limit, residual_max_nm)`` (so a drive of 1000 N m does not give
      a residual ten times the one of a 100 N m drive).
    * ``gains=None``: the schedulable gains an action scales in gains mode (default: all of
      ``controller.schedulable``, in its order).
    * ``gain_bounds=None``: ``{gain: (lo, hi)}`` replacing the controller's declared bounds
      in gains mode (``0 <= lo <= 1 <= hi``), e.g. ``{"kp_c": (0.1, 1000)}`` to let a schedule
      reach contour gains far above the nominal ones. Outside gains mode neither ``gains``
      nor ``gain_bounds`` may be given (None, or empty as a config records them there).
    * ``torque_limit_nm=1000.0``: the torque scale of the actions on joints whose scenario
      actuator has no limit (then nothing is clipped); a finite scenario limit takes precedence.
      ``None`` requires a finite scenario limit.
    * ``max_contour_error_m=0.1``, ``max_joint_error_rad=1.0``, ``max_joint_speed_rad_s=50.0``:
      failure bounds (termination below).
    * ``render_mode=None`` or ``"rgb_array"``; ``render_size=400`` [px].
    * ``engine="auto"``: the simulator. ``"auto"`` (default) is the fastest one that gives the
      same episodes: the compiled :class:`contour_env.engine.compiled.FastBatchSim` (numba)
      where it supports the scenario and base controller
      (:func:`contour_env.engine.compiled.supports`), else ``"numpy"``,
      :class:`contour_env.engine.numpy_sim.BatchSim`. The two agree to the tolerance
      :mod:`contour_env.engine.compiled` documents (joint angles and contour errors ~1e-15,
      torques ~1e-12 of their scale), not bitwise. ``"fast"`` insists on the compiled one
      (ValueError for a scenario it does not support). ``env.config.engine`` is the one
      chosen. The first compiled episode on a cold numba cache compiles the kernel (about a
      minute of CPU time, once per installation and numba version; one line logged on the
      ``contour_env`` logger says so, :mod:`contour_env.engine.notice`).
    * ``observe="measured"``: the state the observation is computed from. ``"measured"``: what
      the base controller measures at the same tick (the scenario's sensor: its delay, noise,
      encoder grid and velocity estimate), so the agent knows no more than its base controller;
      ``"true"``: the plant's true state, a privileged option (the leaderboard marks agents
      that use it; agents whose config.yaml predates this option observed the true state).

    A bad value raises ValueError naming the keyword (an unknown keyword too).

    ## Action space: ``Box(-1, 1, (A,), float32)``; values outside are clipped, NaN raises

    An action outside [-1, 1] (e.g. +-5) is clipped elementwise to [-1, 1] before it is used,
    so +5 acts exactly as +1 (the reward's action-rate term sees the clipped action too); an
    action containing NaN or of the wrong shape raises ValueError. The vector and SB3 envs
    and :func:`contour_env.learn.agents.run_agent` apply the same rule.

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
      With ``residual_max_nm`` set, ``residual_fraction * limit`` in these formulas is
      ``min(residual_fraction * limit, residual_max_nm)`` (:func:`residual_bound`).
    * ``"gains"`` (A = len(gains)): each gain g of the base controller with declared bounds
      ``(lo, hi)`` (``Controller.schedulable``) is multiplied by ``hi**a`` for ``a >= 0`` and by
      ``lo**(-a)`` for ``a < 0`` (by ``1 + a (1 - lo)`` when ``lo = 0``): ``scale(0) = 1``
      exactly (the nominal law), ``scale(1) = hi``, ``scale(-1) = lo``, the same factor on both
      joints. The action holds over the agent step.

    ## Observation space: ``Box(-10, 10, (D,), float32)``

    The groups of ``obs_features`` in this fixed order; each value is divided by its scale and
    the vector clipped to [-10, 10]. ``q``, ``dq``: the measured joint state the base controller
    gets at the current tick ``t`` (``observe="measured"``, :meth:`BatchSim.measured`), or the
    true one (``observe="true"``); ``qd, dqd, pd, vd``: reference at ``t``;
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
    | 2 | saturation | 1 where the last tick's base torque was at the limit (0 after reset) | 1 |
    | A | prev_action | the action of the last step (0 after reset) | 1 |
    | 1 | time | ``t / duration`` | 1 |
    | 1 | fault | 1 once a fault has begun (not observed by default) | 1 |

    ``env.obs_index`` maps each group to its slice, ``env.obs_labels`` names every index (of
    one frame: with ``obs_history=K`` the observation is K such frames, D x K values).

    ## Reward

    ``r = -(w_contour C + w_joint J + w_effort E + w_action_rate R + w_termination F
    + w_residual Q + w_chattering V + w_contour_sq S)``, with the terms averaged over the ``n``
    ticks of the step (states after each tick, so every one follows the action):

    * ``C = mean |eps| / 1 mm`` (eps: exact contour error);
    * ``J = mean (|e1| + |e2|) / 0.01 rad``;
    * ``E = mean sum_j (tau_j / limit_j)^2`` (applied torque);
    * ``R = sum_i (a_i - a_prev,i)^2`` (a_prev = 0 after reset);
    * ``F`` = the number of agent steps left when the episode fails (0 otherwise);
    * ``Q = sum_i u_i^2``, ``u`` the applied residual action after the dead zone (residual
      mode; 0 otherwise);
    * ``V = mean sum_j |tau_j(k) - tau_j(k-1)| / limit_j`` over the step's ticks k: the applied
      torque's total variation, the leaderboard's chattering metric per tick over the limit
      (the episode's first tick adds none);
    * ``S = C^2``: the step's contour term squared, so that the reward weighs large errors as
      the leaderboard's contour RMS does (a 5-tick step's mean |eps| stands for its RMS).

    Defaults :data:`DEFAULT_REWARD_WEIGHTS`: contour 1, joint 0.1, effort 0.01, action_rate
    0.05, termination 10 (a failure costs as much as a 10 mm error for the rest of the
    episode), residual 0, chattering 0, contour_sq 0. ``info["reward_terms"]`` holds C, J, E,
    R, F, Q, V, S (unweighted), keyed by the weights' names.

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
        obs_history: int = 1,
        preview_s: Sequence[float] = (0.01, 0.025, 0.05),
        reward_weights: Mapping[str, float] | None = None,
        residual_fraction: float = 0.05,
        residual_after_limit: bool = False,
        residual_deadzone: float = 0.0,
        residual_max_nm: float | None = None,
        gains: Sequence[str] | None = None,
        gain_bounds: Mapping[str, Sequence[float]] | None = None,
        torque_limit_nm: float | None = 1000.0,
        max_contour_error_m: float = 0.1,
        max_joint_error_rad: float = 1.0,
        max_joint_speed_rad_s: float = 50.0,
        render_mode: str | None = None,
        render_size: int = 400,
        engine: str = "auto",
        observe: str = "measured",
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
    def scenario_name(self) -> str:
        return self.config.scenario.name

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
        # The vector envs' check: a bool or a negative or non-integer seed is one line; a numpy
        # integer seeds as the same int.
        super().reset(seed=check_seed(seed))
        ep = episode_seed_from(self.np_random, options)
        out = self._core.reset([0], [ep])
        return out.obs[0], _info_row(out, 0)

    def step(self, action):
        a = check_actions(action, self.action_space.shape)
        fast = self._core.step_one(a)
        if fast is not None:
            return fast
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


def check_seed(seed: Any, what: str = "seed") -> int | None:
    """``seed`` as an int, or None; one line naming it unless it is None or an integer >= 0
    (what ``numpy`` seeds a generator with; ``gymnasium`` says so only at the next reset)."""
    if seed is None:
        return None
    if not is_seed(seed):
        raise ValueError(f"{what}: expected a non-negative integer or None, got {seed!r}")
    return int(seed)


def options_dict(options: Any) -> dict[str, Any]:
    """``reset``'s ``options`` as a new dict (None: empty); anything but a mapping is one line."""
    if options is not None and not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict such as {{'episode_seed': 3}}, got {options!r}")
    return dict(options or {})


def episode_seed_from(rng: np.random.Generator, options: Mapping[str, Any] | None) -> int:
    """The next episode seed: ``options["episode_seed"]`` if given, else drawn from ``rng``."""
    options = options_dict(options)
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
