"""A Stable-Baselines3 ``VecEnv`` over the batched environment (imports SB3; optional).

    from stable_baselines3 import PPO
    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    venv = ContourTrackingSB3VecEnv(num_envs=16, action_mode="residual")
    model = PPO("MlpPolicy", venv).learn(100_000)

SB3 semantics (what its ``DummyVecEnv`` does): an episode that ends is reset in the same
``step_wait``; the returned observation is the reset one, the last one is in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is True when the
episode was truncated (not terminated). ``seed(s)`` gives sub-environment i the seed ``s + i``
at the next ``reset()``, so the episodes equal those of N single environments with those seeds.
The sub-environments share one configuration and one batched simulator: ``get_attr`` reads
them; ``set_attr`` refuses them (a setting of the configuration, or the simulator's state) and
sets attributes of your own; ``env_method("render")`` renders each sub-env, and any other
method but a function set with ``set_attr`` is refused (it would act on the whole batch once
per index).

``infos="episode"`` keeps only what SB3's algorithms and ``VecMonitor`` read: a step's
``infos[i]`` is empty unless sub-env i's episode ended there, when it is the env's info of that
last step (``episode_metrics``, ``termination_reason``, ...) with ``terminal_observation`` and
``TimeLimit.truncated``. Building N info dicts per step costs more than the step itself at
N = 64 (the training env, :mod:`contour_env.learn.vec`, uses it). ``infos="step"`` (default):
every step's info, as ``ContourTrackingEnv.step`` gives it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from contour_env.envs.env import (
    _KWARGS,
    BatchCore,
    _check_render_mode,
    _info_row,
    _unknown_kwargs,
    check_actions,
    make_config,
    make_spaces,
)
from contour_env.envs.vector import SlotSeeds, check_seed

__all__ = ["ContourTrackingSB3VecEnv"]

_INFOS = ("step", "episode")


class ContourTrackingSB3VecEnv(VecEnv):
    """N episodes of ``ContourTracking-v0`` as an SB3 ``VecEnv`` (see the module docstring).

    Args:
        num_envs: number of sub-environments.
        render_mode: None or ``"rgb_array"``.
        infos: ``"step"`` (every step's info) or ``"episode"`` (only at an episode's end; see
            the module docstring).
        **kwargs: the keyword arguments of :class:`contour_env.envs.env.ContourTrackingEnv`.
    """

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        infos: str = "step",
        **kwargs: Any,
    ):
        if infos not in _INFOS:
            raise ValueError(f"infos must be one of {', '.join(map(repr, _INFOS))}, got {infos!r}")
        self._all_infos = infos == "step"
        _unknown_kwargs({k: v for k, v in kwargs.items() if k not in _KWARGS}, _KWARGS)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.config = make_config(**kwargs)
        self.render_mode = _check_render_mode(render_mode)
        self._core = BatchCore(int(num_envs), self.config, track_path=render_mode is not None)
        obs_space, act_space = make_spaces(self.config)
        self._slot_seeds = SlotSeeds(int(num_envs))
        self._actions: np.ndarray | None = None
        self._slots = np.arange(int(num_envs))
        self._user_attrs: set[str] = set()  # what set_attr added (each sub-env's, as SB3's)
        super().__init__(int(num_envs), obs_space, act_space)
        self.metadata = {**self.metadata, "render_fps": self._core.fps}

    # ------------------------------------------------------------------ core API
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """SB3's ``VecEnv.seed``: sub-env i gets ``seed + i`` at the next ``reset()`` (None: a
        random ``seed``); a seed that is not an integer >= 0 is refused here, not at that
        reset."""
        return super().seed(check_seed(seed))

    def reset(self):
        self._slot_seeds.seed(self._seeds)
        slots = np.arange(self.num_envs)
        eps = [self._slot_seeds.episode_seeds([i], self._options[i] or None)[0] for i in slots]
        out = self._core.reset(slots, eps)
        self.reset_infos = [_info_row(out, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return out.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_async() must be called before step_wait()")
        n = self.num_envs
        a = check_actions(self._actions, (n, *self.action_space.shape))
        self._actions = None
        return self._finish(self._core.step(self._slots, a))

    def _finish(self, out, slots: np.ndarray | None = None):
        """``step_wait``'s results from the core's :class:`StepBatch` (its arrays this step's
        own) over the sub-envs ``slots`` (default: all, in order): SB3's infos, and the reset
        of the episodes that ended (``contour_env.envs.mix_step`` calls it after its fused
        step, on the sub-envs of one cohort)."""
        obs = out.obs
        m = len(obs)
        dones = out.terminated | out.truncated
        ended = bool(dones.any())
        done_idx = np.flatnonzero(dones) if ended else ()
        if self._all_infos:
            infos = [_info_row(out, j) for j in range(m)]
            for j in range(m):
                infos[j]["TimeLimit.truncated"] = bool(out.truncated[j] and not out.terminated[j])
        else:
            infos = [{} for _ in range(m)]
            for j in done_idx:
                infos[j] = _info_row(out, j)
                infos[j]["TimeLimit.truncated"] = bool(out.truncated[j] and not out.terminated[j])
        if ended:
            for j in done_idx:
                infos[j]["terminal_observation"] = obs[j].copy()
            idx = done_idx if slots is None else slots[done_idx]
            res = self._core.reset(idx, self._slot_seeds.episode_seeds(idx, None))
            obs[done_idx] = res.obs
            for j, i in enumerate(idx):
                self.reset_infos[i] = _info_row(res, j)
        return obs, out.reward.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ attributes
    def _attr_owner(self, name: str):
        for owner in (self, self._core, self.config):
            if hasattr(owner, name):
                return owner
        raise AttributeError(f"ContourTrackingSB3VecEnv has no attribute {name!r}")

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        owner = self._attr_owner(attr_name)
        value = getattr(owner, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        idx = list(self._get_indices(indices))
        if len(idx) != self.num_envs:
            raise ValueError(
                "set_attr: the sub-environments share one configuration; set an attribute "
                f"for all of them (indices=None), got indices={indices!r}"
            )
        if hasattr(self.config, attr_name):
            shown = " ".join(repr(value).split())  # one line, however long the value
            raise ValueError(
                f"set_attr: {attr_name!r} is a setting of the env's configuration, fixed once the "
                f"env is built; make a new env with {attr_name}={shown:.80}"
            )
        if attr_name not in self._user_attrs and any(
            hasattr(owner, attr_name) for owner in (self, self._core)
        ):
            raise ValueError(
                f"set_attr: {attr_name!r} is part of the env itself (the VecEnv or its batched "
                "simulator), not a setting; set_attr sets only attributes of your own, as SB3's "
                "VecEnvs set them on their envs"
            )
        setattr(self, attr_name, value)
        self._user_attrs.add(attr_name)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "render":
            return [self._core.render(i) for i in idx]
        if method_name not in self._user_attrs:
            self._attr_owner(method_name)  # an unknown name: its AttributeError
            raise ValueError(
                f"env_method: {method_name!r} acts on the whole batch (the sub-environments "
                "share one simulator), not on one sub-env; call it on the VecEnv itself "
                "(env_method calls render per sub-env, and functions set with set_attr)"
            )
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in idx]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None for _ in range(self.num_envs)]
        return [self._core.render(i) for i in range(self.num_envs)]
