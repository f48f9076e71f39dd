"""Native batched ``ContourTracking-v0``: N episodes stepped as arrays on one BatchSim batch.

``gym.make_vec("ContourTracking-v0", num_envs=N, vectorization_mode="vector_entry_point")``
builds :class:`ContourTrackingVectorEnv`. It takes the keyword arguments of
:class:`contour_env.envs.env.ContourTrackingEnv` and computes exactly what N single environments
with the same seeds compute (seed ``s`` gives sub-environment ``i`` the seed ``s + i``, as
Gymnasium's ``SyncVectorEnv`` does).

Autoreset: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default). When sub-environment ``i``
ends at step t (terminated or truncated), step t returns its last observation; at step t + 1
its action is ignored, it is reset (the next episode seed drawn from its own generator) and
the step returns the reset observation with reward 0, terminated = truncated = False and the
reset's info.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from contour_env.envs.env import (
    _KWARGS,
    BatchCore,
    StepBatch,
    _check_render_mode,
    _unknown_kwargs,
    check_actions,
    check_seed,
    episode_seed_from,
    make_config,
    make_spaces,
    options_dict,
)

__all__ = ["ContourTrackingVectorEnv", "SlotSeeds", "check_seed", "vector_infos"]


class SlotSeeds:
    """One ``np_random`` generator per sub-environment, seeded as Gymnasium seeds sub-envs."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.rngs: list[np.random.Generator | None] = [None] * n

    def seed(self, seed: int | Sequence[int | None] | None) -> None:
        """``int``: slot i gets ``seed + i``; a sequence: one seed (or None) per slot."""
        if seed is None:
            return
        if isinstance(seed, (int, np.integer)):  # a bool too, which check_seed refuses
            first = check_seed(seed)
            seeds: list[int | None] = [first + i for i in range(self.n)]
        else:
            if isinstance(seed, (str, bytes, float)) or not hasattr(seed, "__len__"):
                raise ValueError(
                    f"seed: expected a non-negative integer, one per env or None, got {seed!r}"
                )
            seeds = list(seed)
            if len(seeds) != self.n:
                raise ValueError(f"seed: expected {self.n} seeds (one per env), got {len(seeds)}")
            seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seeds)]
        for i, s in enumerate(seeds):
            if s is not None:
                self.rngs[i], _ = seeding.np_random(s)

    def rng(self, i: int) -> np.random.Generator:
        if self.rngs[i] is None:
            self.rngs[i], _ = seeding.np_random()
        return self.rngs[i]  # type: ignore[return-value]

    def episode_seeds(self, slots: Sequence[int], options: Mapping | None) -> list[int]:
        """Episode seeds for ``slots``; ``options["episode_seed"]`` is one int or one per slot."""
        opts = options_dict(options)
        pinned = opts.get("episode_seed")
        if pinned is not None and not isinstance(pinned, (int, np.integer)):
            pinned = list(pinned)
            if len(pinned) != len(slots):
                raise ValueError(
                    f"options['episode_seed']: expected {len(slots)} seeds, got {len(pinned)}"
                )
            return [
                episode_seed_from(self.rng(s), {**opts, "episode_seed": pinned[j]})
                for j, s in enumerate(slots)
            ]
        return [episode_seed_from(self.rng(s), opts) for s in slots]


def vector_infos(out: StepBatch, n: int, where: np.ndarray | None = None) -> dict[str, Any]:
    """Gymnasium vector infos (``key`` arrays plus ``_key`` masks) from a StepBatch."""
    where = np.arange(n) if where is None else where
    mask = np.zeros(n, dtype=bool)
    mask[where] = True
    infos: dict[str, Any] = {}

    def put(dst: dict, key: str, v: np.ndarray) -> None:
        arr = np.zeros((n, *v.shape[1:]), dtype=v.dtype)
        if v.dtype == object:
            arr[:] = None
        arr[where] = v
        dst[key], dst["_" + key] = arr, mask.copy()

    for k, v in out.info.items():
        if isinstance(v, dict):
            sub: dict[str, Any] = {}
            for kk, vv in v.items():
                put(sub, kk, vv)
            infos[k], infos["_" + k] = sub, mask.copy()
        else:
            put(infos, k, np.asarray(v))
    done = [j for j, m in enumerate(out.metrics) if m is not None]
    if done:
        sub, sub_mask = {}, np.zeros(n, dtype=bool)
        sub_mask[where[done]] = True
        for name in out.metrics[done[0]]:
            arr = np.zeros(n)
            arr[where[done]] = [out.metrics[j][name] for j in done]
            sub[name], sub["_" + name] = arr, sub_mask.copy()
        infos["episode_metrics"], infos["_episode_metrics"] = sub, sub_mask
    return infos


def _merge_vector_infos(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Combine infos over disjoint sub-environments (masks say which holds which)."""
    out = dict(a)
    for k, v in b.items():
        if k.startswith("_"):
            continue
        if k not in out:
            out[k], out["_" + k] = v, b["_" + k]
        elif isinstance(v, dict):
            out[k] = _merge_vector_infos(out[k], v)
            out["_" + k] = out["_" + k] | b["_" + k]
        else:
            m = b["_" + k]
            arr = out[k].copy()
            arr[m] = v[m]
            out[k], out["_" + k] = arr, out["_" + k] | m
    return out


class ContourTrackingVectorEnv(VectorEnv):
    """N episodes of ``ContourTracking-v0`` as arrays (see the module docstring).

    Args:
        num_envs: number of sub-environments N.
        render_mode: None or ``"rgb_array"`` (``render()`` returns one frame per sub-env).
        **kwargs: the keyword arguments of :class:`contour_env.envs.env.ContourTrackingEnv`.

    ``step(actions)`` takes actions of shape (N, A) and returns observations (N, D) float32,
    rewards (N,) float64, terminations and truncations (N,) bool, and infos as arrays with
    ``_key`` masks (``episode_metrics`` only for the sub-envs whose episode ended).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 200,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        _unknown_kwargs({k: v for k, v in kwargs.items() if k not in _KWARGS}, _KWARGS)
        self.config = make_config(**kwargs)
        self.render_mode = _check_render_mode(render_mode)
        self.num_envs = int(num_envs)
        self._core = BatchCore(self.num_envs, self.config, track_path=render_mode is not None)
        self.single_observation_space, self.single_action_space = make_spaces(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**type(self).metadata, "render_fps": self._core.fps}
        self._seeds = SlotSeeds(self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    @property
    def obs_index(self) -> dict[str, slice]:
        return self._core.obs_index

    @property
    def obs_labels(self) -> list[str]:
        return self._core.obs_labels

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ):
        """Reset every sub-environment. ``seed``: an int (sub-env i gets ``seed + i``) or one
        per sub-env; ``options={"episode_seed": k or [k_0, ..., k_N-1]}`` pins episode seeds."""
        self._seeds.seed(seed)  # checks seed first: one line for a bad one
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        slots = np.arange(self.num_envs)
        out = self._core.reset(slots, self._seeds.episode_seeds(slots, options))
        self._needs_reset[:] = False
        self._started = True
        return out.obs.copy(), vector_infos(out, self.num_envs)

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = check_actions(actions, self.action_space.shape)
        n = self.num_envs
        obs = np.zeros((n, self._core.obs_dim), dtype=np.float32)
        rew = np.zeros(n)
        term = np.zeros(n, dtype=bool)
        trunc = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        reset_idx = np.flatnonzero(self._needs_reset)
        step_idx = np.flatnonzero(~self._needs_reset)
        if step_idx.size:
            out = self._core.step(step_idx, a[step_idx])
            obs[step_idx], rew[step_idx] = out.obs, out.reward
            term[step_idx], trunc[step_idx] = out.terminated, out.truncated
            infos = vector_infos(out, n, step_idx)
        if reset_idx.size:
            out = self._core.reset(reset_idx, self._seeds.episode_seeds(reset_idx, None))
            obs[reset_idx] = out.obs
            infos = _merge_vector_infos(infos, vector_infos(out, n, reset_idx))
        self._needs_reset = term | trunc
        return obs, rew, term, trunc, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        if self.render_mode is None:
            return None
        return tuple(self._core.render(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        pass
