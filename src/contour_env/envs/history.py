"""The observation history: the last K agent-step observations of each episode slot, stacked.

With ``obs_history=K`` (an env option, :func:`contour_env.envs.config.make_config`) the
observation an agent gets is K frames of the single-step observation laid end to end,
**oldest first, newest last** (as SB3's ``VecFrameStack`` stacks them):
``[o(t-K+1), ..., o(t-1), o(t)]``, each frame laid out as
:func:`~contour_env.envs.config.obs_layout` gives. Before an episode's first step there is no
past: a reset fills every frame with the reset's observation (the first observation repeated),
so the frame differences a policy may learn from are zero, not a jump from zeros.

:class:`~contour_env.envs.core.BatchCore` applies it to the observations of its ``reset`` and
``step`` per slot, so every front end (the env, the vector envs, SB3's VecEnv) and evaluation
(:func:`contour_env.learn.agents.run_agent`, which drives ``BatchCore`` directly) see the same
stacked observation; there is no wrapper to forget. ``K = 1`` is the plain observation (the
core keeps no history then).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ObsHistory", "history_labels"]


class ObsHistory:
    """The last ``k`` observations (frames of ``frame_dim`` values) of ``n`` episode slots."""

    def __init__(self, n: int, frame_dim: int, k: int):
        if int(k) != k or k < 1:
            raise ValueError(f"obs_history must be an integer >= 1, got {k!r}")
        self.k = int(k)
        self.frame_dim = int(frame_dim)
        self._frames = np.zeros((int(n), self.k, self.frame_dim), dtype=np.float32)

    @property
    def obs_dim(self) -> int:
        """The stacked observation's length, ``k * frame_dim``."""
        return self.k * self.frame_dim

    def _check(self, slots: np.ndarray, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape != (len(slots), self.frame_dim):
            raise ValueError(
                f"expected observations of shape {(len(slots), self.frame_dim)}, got {obs.shape}"
            )
        return obs

    def reset(self, slots, obs: np.ndarray) -> np.ndarray:
        """New episodes in ``slots``: every frame is ``obs`` (their first observation);
        returns their stacked observations, shape ``(len(slots), obs_dim)``."""
        slots = np.asarray(slots, dtype=np.int64)
        obs = self._check(slots, obs)
        self._frames[slots] = obs[:, None, :]
        return self._frames[slots].reshape(len(slots), self.obs_dim)

    def push(self, slots, obs: np.ndarray) -> np.ndarray:
        """One step of ``slots``: ``obs`` becomes their newest frame and the oldest one is
        dropped; returns their stacked observations, shape ``(len(slots), obs_dim)``."""
        slots = np.asarray(slots, dtype=np.int64)
        obs = self._check(slots, obs)
        frames = self._frames[slots]  # a copy (fancy indexing)
        frames[:, :-1] = frames[:, 1:]
        frames[:, -1] = obs
        self._frames[slots] = frames
        return frames.reshape(len(slots), self.obs_dim)


def history_labels(labels: list[str], k: int) -> list[str]:
    """One label per index of the stacked observation: ``<label>@t-<j>`` for the frame ``j``
    steps old (``<label>`` itself for the newest), oldest frame first."""
    out: list[str] = []
    for j in range(k - 1, -1, -1):
        out += [f"{lab}@t-{j}" if j else lab for lab in labels]
    return out
