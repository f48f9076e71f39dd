"""The algorithms train.py offers, and a new model of one: warm-up steps and a zeroed actor.

The classes come from rl-baselines3-zoo's table ``rl_zoo3.utils.ALGOS`` (SB3 and sb3-contrib);
train.py offers the continuous-action ones it has tested, under its own names.
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Mapping
from typing import Any

import numpy as np

from contour_env.learn.errors import UsageError

__all__ = ["ALGO_NAMES", "OFF_POLICY", "algorithms", "build_model", "zero_init_actor"]

#: train.py's algorithm names -> the keys of ``rl_zoo3.utils.ALGOS`` (the zoo calls
#: RecurrentPPO ``ppo_lstm``).
ALGO_NAMES = {"sac": "sac", "td3": "td3", "ppo": "ppo", "tqc": "tqc", "recurrentppo": "ppo_lstm"}
OFF_POLICY = ("sac", "td3", "tqc")


def algorithms() -> dict[str, type]:
    """Available algorithms: name -> class, from ``rl_zoo3.utils.ALGOS``.

    rl_zoo3 is imported here, not at module level: importing it replaces gymnasium's
    ``TimeLimit`` with the zoo's ``PatchedTimeLimit`` process-wide (ContourTracking-v0 is
    registered without a step limit, so its envs are not wrapped by it).
    """
    try:
        from rl_zoo3.utils import ALGOS
    except ImportError as exc:
        raise UsageError(f"rl_zoo3 does not import ({exc}); pip install -e '.[train]'") from None
    return {a: ALGOS[z] for a, z in ALGO_NAMES.items()}


def algo_class(algo: str) -> type:
    """The class train.py builds for ``algo`` (off-policy ones with the warm-up steps)."""
    algos = algorithms()
    if algo not in algos:
        near = difflib.get_close_matches(algo, list(algos), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise UsageError(f"unknown algorithm {algo!r}{hint}; valid: {', '.join(algos)}")
    cls = algos[algo]
    if algo in OFF_POLICY:
        return _warmup_class(cls)
    return cls


class _WarmupMixin:
    """Off-policy algorithm whose first ``warmup_steps`` actions are 0 + Gaussian noise.

    A zero action is the base controller in residual and gains mode, so the replay buffer
    starts with base-controller transitions. The warm-up settings are not saved with the model.
    """

    warmup_steps = 0
    warmup_noise = 0.1

    def _sample_action(self, learning_starts, action_noise=None, n_envs=1):
        if self.num_timesteps < self.warmup_steps:
            rng = self.__dict__.get("_warmup_rng")
            if rng is None:
                rng = self._warmup_rng = np.random.default_rng(0)
            shape = (n_envs, *self.action_space.shape)
            a = np.clip(rng.normal(0.0, self.warmup_noise, shape), -1.0, 1.0).astype(np.float32)
            return self.policy.unscale_action(a), a
        return super()._sample_action(learning_starts, action_noise, n_envs)

    def _excluded_save_params(self):
        return [*super()._excluded_save_params(), "_warmup_rng", "warmup_steps", "warmup_noise"]


_WARMUP_CLASSES: dict[type, type] = {}


def _warmup_class(cls: type) -> type:
    if cls not in _WARMUP_CLASSES:
        _WARMUP_CLASSES[cls] = type(cls.__name__, (_WarmupMixin, cls), {})
    return _WARMUP_CLASSES[cls]


# ====================================================================== policy init
def _last_linear(module):
    import torch.nn as nn

    if isinstance(module, nn.Linear):
        return module
    layers = [m for m in module.modules() if isinstance(m, nn.Linear)]
    if not layers:
        raise ValueError(f"no linear layer in {module!r}")
    return layers[-1]


def zero_init_actor(model, log_std: float | None = -1.0) -> None:
    """Zero the layer producing the actor's mean: the deterministic policy outputs exactly 0.

    SAC / TQC / TD3: the last linear layer of ``actor.mu`` (TD3's target actor copied);
    SAC's state-dependent log-std layer gets zero weights and bias ``log_std`` (None: left as
    initialised). PPO / RecurrentPPO: ``action_net`` (its log-std is ``policy_kwargs``'
    ``log_std_init``).
    """
    import torch
    import torch.nn as nn

    pol = model.policy
    with torch.no_grad():
        actor = getattr(pol, "actor", None)
        if actor is not None and hasattr(actor, "mu"):
            last = _last_linear(actor.mu)
            last.weight.zero_()
            last.bias.zero_()
            ls = getattr(actor, "log_std", None)
            if isinstance(ls, nn.Linear) and log_std is not None:
                ls.weight.zero_()
                ls.bias.fill_(float(log_std))
            target = getattr(pol, "actor_target", None)
            if target is not None:
                target.load_state_dict(actor.state_dict())
        elif hasattr(pol, "action_net"):
            last = _last_linear(pol.action_net)
            last.weight.zero_()
            last.bias.zero_()
        else:
            raise ValueError(f"zero_init_actor: unknown policy {type(pol).__name__}")


def build_model(
    algo: str,
    env,
    hp: Mapping[str, Any],
    seed: int,
    zero_init: bool = True,
    init_log_std: float | None = -1.0,
    device: str = "cpu",
    verbose: int = 0,
    warmup_steps: int = 0,
    warmup_noise: float = 0.1,
):
    """A new model of ``algo`` on ``env`` from resolved hyperparameters (see
    :func:`contour_env.learn.hyperparams.resolve_hyperparams`), its actor mean zeroed if
    ``zero_init``."""
    cls = algo_class(algo)
    kwargs = copy.deepcopy(dict(hp["algo_kwargs"]))  # SB3 adds entries to policy_kwargs
    try:
        model = cls(hp["policy"], env, seed=seed, device=device, verbose=verbose, **kwargs)
    except (TypeError, ValueError, AssertionError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UsageError(f"{cls.__name__}: {msg}") from None
    if zero_init:
        zero_init_actor(model, init_log_std)
    if warmup_steps:
        model.warmup_steps = int(warmup_steps)
        model.warmup_noise = float(warmup_noise)
        model._warmup_rng = np.random.default_rng(seed)
        model.learning_starts = max(int(model.learning_starts), int(warmup_steps))
    return model
