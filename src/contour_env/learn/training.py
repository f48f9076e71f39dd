"""Train one agent with one command (``python train/train.py``; needs the ``[train]`` extra).

    python train/train.py --algo sac --mode residual --timesteps 300000 --seed 0

trains a Stable-Baselines3 agent on the train split's scenarios and writes one run folder per
seed, ``DIR/<name>_seed<k>/`` (default ``runs/sac_residual_seed0/``):

* ``model.zip`` (final), ``best_model.zip`` (best validation score, the untrained policy
  included), ``config.yaml`` (everything the run depends on; loadable by
  :func:`contour_env.learn.agents.load_agent_config`, so ``run_agent("runs/.../model.zip", ...)``
  and the leaderboard's ``--agent`` read it), ``learning_curve.csv``, ``evaluations.json``
  (every validation evaluation, per scenario and seed), ``monitor.csv`` (training episodes),
  ``logs/`` (SB3's progress.csv and, if tensorboard is installed, TensorBoard events),
  ``checkpoints/`` (periodic and final, with the replay buffer of the newest one) and
  ``vecnormalize.pkl`` when observations are normalised.

Hyperparameters: ``agents/hyperparams/{algo}_{mode}.yml`` in rl-baselines3-zoo's format (one
top-level key ``ContourTracking-v0``), overridden by ``--hyperparams key=value`` (values read
as YAML; ``policy_kwargs.net_arch=[64,64]`` sets one entry of a mapping). ``policy_kwargs``
given as a string such as ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` is read by a
restricted literal parser (no ``eval``): literals, ``dict(...)`` calls and the names of
``torch.nn`` / ``torch.optim`` classes only.

Practice for residual and gain-scheduling agents: the last layer of the actor mean is
zero-initialised, so the untrained deterministic policy outputs exactly 0 (the base
controller, or its nominal gains); SAC's state-dependent log-std starts at ``--init-log-std``.
``--warmup-steps N`` (SAC, TD3, TQC) fills the replay buffer with base-controller transitions
(zero action plus Gaussian noise of std ``--warmup-noise``) before learning starts.

Evaluation: on the validation split (``--eval-seeds`` episode seeds from
``--eval-first-seed``, distinct from the leaderboard's 0..9) with
:func:`contour_env.learn.agents.run_agent`; the score is the leaderboard's headline aggregate, the
geometric mean over scenarios of the agent's mean contour RMS over CCCANTSMC's (paper gains),
run through the same code path, seeds paired. Lower is better; 1.0 is CCCANTSMC.

Any bad argument ends the command with one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import ast
import copy
import csv
import datetime as _dt
import difflib
import importlib
import inspect
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

__all__ = [
    "ENV_ID",
    "UsageError",
    "algorithms",
    "build_model",
    "load_hyperparams",
    "main",
    "make_train_env",
    "parse_literal",
    "resolve_hyperparams",
    "zero_init_actor",
    "ScenarioMixVecEnv",
    "Validator",
]

ENV_ID = "ContourTracking-v0"
REPO_ROOT = Path(__file__).resolve().parents[3]
HYPERPARAMS_DIR = REPO_ROOT / "agents" / "hyperparams"
CORE_ALGOS = ("sac", "td3", "ppo")
CONTRIB_ALGOS = {"tqc": "TQC", "recurrentppo": "RecurrentPPO"}
OFF_POLICY = ("sac", "td3", "tqc")
DEFAULT_POLICY = {"recurrentppo": "MlpLstmPolicy"}
#: rl-zoo keys that are not constructor arguments of the algorithm.
ZOO_KEYS = (
    "n_timesteps",
    "n_envs",
    "policy",
    "normalize",
    "normalize_kwargs",
    "env_wrapper",
    "env_kwargs",
    "noise_type",
    "noise_std",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
)
#: Constructor arguments the command sets itself.
RESERVED = ("env", "seed", "device", "verbose", "tensorboard_log", "_init_setup_model")
#: env kwargs that do not define the agent's env (training machinery only).
_NOT_AGENT_KWARGS = ("scenario", "render_size", "engine")


class UsageError(Exception):
    """A bad argument: ``main`` prints its message as one line and exits with status 2."""


# ====================================================================== algorithms
def algorithms() -> dict[str, type]:
    """Available algorithms: name -> class (sb3-contrib's only if it imports)."""
    import stable_baselines3 as sb3

    out: dict[str, type] = {a: getattr(sb3, a.upper()) for a in CORE_ALGOS}
    try:
        contrib = importlib.import_module("sb3_contrib")
    except ImportError:
        return out
    for a, cls in CONTRIB_ALGOS.items():
        if hasattr(contrib, cls):
            out[a] = getattr(contrib, cls)
    return out


def _algo_class(algo: str) -> type:
    algos = algorithms()
    if algo not in algos:
        near = difflib.get_close_matches(algo, list(algos) + list(CONTRIB_ALGOS), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        missing = [a for a in CONTRIB_ALGOS if a not in algos]
        extra = f"; {', '.join(missing)} need sb3-contrib" if missing else ""
        raise UsageError(f"unknown algorithm {algo!r}{hint}; valid: {', '.join(algos)}{extra}")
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


# ====================================================================== hyperparameters
_TORCH_MODULES = ("nn", "th.nn", "torch.nn", "optim", "th.optim", "torch.optim")


def _resolve_class_name(name: str) -> type:
    """``nn.ReLU``, ``torch.nn.Tanh``, ``th.optim.Adam``, ``ReLU``: a torch.nn/optim class."""
    import torch

    mod, _, attr = name.rpartition(".")
    if mod and mod not in _TORCH_MODULES:
        raise UsageError(f"name {name!r} is not allowed (only torch.nn and torch.optim classes)")
    places = [torch.optim] if mod.endswith("optim") else [torch.nn]
    if not mod:
        places = [torch.nn, torch.optim]
    for place in places:
        obj = getattr(place, attr, None)
        if isinstance(obj, type):
            return obj
    raise UsageError(f"name {name!r} is not a torch.nn or torch.optim class")


def _dotted(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return f"{base}.{node.attr}" if base else None
    return None


def _literal(node: ast.AST) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _literal(node.operand)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.List):
        return [_literal(e) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_literal(e) for e in node.elts)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise UsageError("'**' is not allowed in a literal")
        return {_literal(k): _literal(v) for k, v in zip(node.keys, node.values, strict=True)}
    if isinstance(node, ast.Call) and _dotted(node.func) == "dict":
        if node.args or any(kw.arg is None for kw in node.keywords):
            raise UsageError("dict(...) takes keyword arguments only")
        return {kw.arg: _literal(kw.value) for kw in node.keywords}
    name = _dotted(node)
    if name is not None:
        return _resolve_class_name(name)
    raise UsageError(f"{ast.unparse(node)!r} is not a literal")


def parse_literal(text: str) -> Any:
    """A Python literal with ``dict(a=1)`` calls and torch class names, without ``eval``.

    ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` -> ``{"net_arch": [64, 64],
    "activation_fn": torch.nn.ReLU}``. Anything else (other calls, operators, attributes
    outside torch.nn / torch.optim) raises :class:`UsageError`.
    """
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise UsageError(f"cannot parse {text!r}: {exc.msg}") from None
    return _literal(tree.body)


def _as_mapping(key: str, value: Any) -> dict:
    if value is None:
        return {}
    if isinstance(value, str):
        value = parse_literal(value)
    if not isinstance(value, Mapping):
        raise UsageError(f"hyperparameter {key!r} must be a mapping, got {value!r}")
    return dict(value)


def _number(value: Any) -> Any:
    """YAML 1.1 reads ``3e-4`` as a string: turn numeric strings into numbers."""
    if isinstance(value, str):
        for conv in (int, float):
            try:
                return conv(value)
            except ValueError:
                pass
    return value


def hyperparams_file(algo: str, mode: str) -> Path:
    return HYPERPARAMS_DIR / f"{algo}_{mode}.yml"


def load_hyperparams(path: str | Path) -> dict:
    """The ``ContourTracking-v0`` entry of an rl-zoo hyperparameter file."""
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"hyperparameter file {str(p)!r} does not exist")
    try:
        doc = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise UsageError(f"hyperparameter file {str(p)!r} is not valid YAML: {exc}") from None
    if not isinstance(doc, Mapping) or ENV_ID not in doc:
        raise UsageError(f"hyperparameter file {str(p)!r} has no top-level key {ENV_ID!r}")
    entry = doc[ENV_ID] or {}
    if not isinstance(entry, Mapping):
        raise UsageError(f"{str(p)!r}: {ENV_ID!r} must map hyperparameter names to values")
    return dict(entry)


def apply_overrides(hp: dict, overrides: Sequence[str]) -> dict:
    """``key=value`` overrides (values read with yaml.safe_load); ``a.b=v`` sets a mapping entry."""
    out = dict(hp)
    for item in overrides or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"--hyperparams expects key=value, got {item!r}")
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            value = text
        head, _, sub = key.partition(".")
        if sub:
            inner = _as_mapping(head, out.get(head))
            inner[sub] = value
            out[head] = inner
        else:
            out[key] = value
    return out


def _check_keys(cls: type, kwargs: Mapping[str, Any], what: str, skip: Sequence[str] = ()) -> None:
    params = inspect.signature(cls.__init__).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    valid = [k for k in params if k not in ("self", *skip)]
    for key in kwargs:
        if key not in valid:
            near = difflib.get_close_matches(key, valid, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise UsageError(
                f"{what} {key!r} is not accepted by {cls.__name__}{hint}; valid: {', '.join(valid)}"
            )


class LinearSchedule:
    """rl-zoo's ``lin_<value>``: value * progress_remaining (1 at the start, 0 at the end)."""

    def __init__(self, value: float) -> None:
        self.value = float(value)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.value

    def __repr__(self) -> str:
        return f"lin_{self.value:g}"


def resolve_hyperparams(algo: str, cls: type, hp: Mapping[str, Any], act_dim: int) -> dict:
    """Split an rl-zoo entry into the constructor's kwargs and the command's own settings.

    Returns ``{"policy", "algo_kwargs", "n_timesteps", "n_envs", "normalize",
    "normalize_kwargs", "env_kwargs"}``. An unknown key raises :class:`UsageError` naming it
    and the algorithm, checked against ``inspect.signature(cls.__init__)``.
    """
    hp = dict(hp)
    for key in ("frame_stack", "callback", "vec_env_wrapper"):
        if hp.get(key) not in (None, False):
            raise UsageError(f"hyperparameter {key!r} (rl-zoo) is not supported by train.py")
    wrapper = hp.pop("env_wrapper", None)
    if wrapper not in (None, "none", "None", [], False):
        raise UsageError(f"hyperparameter 'env_wrapper' must be none, got {wrapper!r}")
    for key in ("frame_stack", "callback", "vec_env_wrapper"):
        hp.pop(key, None)
    algo_kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    for key in algo_kwargs:
        if key in RESERVED:
            raise UsageError(f"hyperparameter {key!r} is set by train.py (use its option)")
    _check_keys(cls, algo_kwargs, "hyperparameter", skip=RESERVED)

    policy = hp.get("policy", DEFAULT_POLICY.get(algo, "MlpPolicy"))
    aliases = getattr(cls, "policy_aliases", {})
    if not isinstance(policy, str) or policy not in aliases:
        raise UsageError(
            f"policy {policy!r} is not one of {cls.__name__}'s: {', '.join(aliases) or '-'}"
        )
    for key, value in list(algo_kwargs.items()):
        algo_kwargs[key] = _number(value)
    if "policy_kwargs" in algo_kwargs:
        pk = _as_mapping("policy_kwargs", algo_kwargs["policy_kwargs"])
        for key in ("activation_fn", "optimizer_class"):
            if isinstance(pk.get(key), str):
                pk[key] = _resolve_class_name(pk[key])
        _check_keys(
            aliases[policy],
            pk,
            "policy_kwargs entry",
            ("observation_space", "action_space", "lr_schedule"),
        )
        algo_kwargs["policy_kwargs"] = pk
    for key in ("replay_buffer_kwargs", "rollout_buffer_kwargs"):
        if key in algo_kwargs:
            algo_kwargs[key] = _as_mapping(key, algo_kwargs[key])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        v = algo_kwargs.get(key)
        if isinstance(v, str) and v.startswith("lin_"):
            try:
                algo_kwargs[key] = LinearSchedule(float(v[4:]))
            except ValueError:
                raise UsageError(f"hyperparameter {key!r}: bad schedule {v!r}") from None
    if isinstance(algo_kwargs.get("train_freq"), list):
        algo_kwargs["train_freq"] = tuple(algo_kwargs["train_freq"])
    noise_type = hp.get("noise_type")
    if noise_type is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        if "action_noise" in algo_kwargs:
            raise UsageError("give either noise_type/noise_std or action_noise, not both")
        std = np.broadcast_to(np.asarray(_number(hp.get("noise_std", 0.1)), float), (act_dim,))
        kinds = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        if noise_type not in kinds:
            raise UsageError(f"noise_type {noise_type!r} is unknown; valid: {', '.join(kinds)}")
        algo_kwargs["action_noise"] = kinds[noise_type](np.zeros(act_dim), std.copy())
    norm = hp.get("normalize", False)
    norm_kwargs = _as_mapping("normalize_kwargs", hp.get("normalize_kwargs"))
    if isinstance(norm, str) and norm.lower() not in ("true", "false"):
        norm_kwargs = {**_as_mapping("normalize", norm), **norm_kwargs}
        norm = True
    elif isinstance(norm, str):
        norm = norm.lower() == "true"
    elif isinstance(norm, Mapping):
        norm_kwargs = {**norm, **norm_kwargs}
        norm = True
    if norm and "gamma" in algo_kwargs:  # as rl-zoo: reward normalisation uses the gamma
        norm_kwargs.setdefault("gamma", float(algo_kwargs["gamma"]))
    n_timesteps = hp.get("n_timesteps")
    n_envs = hp.get("n_envs")
    try:
        n_timesteps = None if n_timesteps is None else int(float(n_timesteps))
        n_envs = None if n_envs is None else int(n_envs)
    except (TypeError, ValueError):
        raise UsageError("n_timesteps and n_envs must be integers") from None
    return {
        "policy": policy,
        "algo_kwargs": algo_kwargs,
        "n_timesteps": n_timesteps,
        "n_envs": n_envs,
        "normalize": bool(norm),
        "normalize_kwargs": norm_kwargs,
        "env_kwargs": _as_mapping("env_kwargs", hp.get("env_kwargs")),
    }


def _plain(x: Any) -> Any:
    """YAML-safe form of a configuration value (classes by name, arrays as lists)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if x is None or isinstance(x, bool):
        return x
    for t in (str, int, float):  # plain types, not subclasses (torch's version string)
        if isinstance(x, t):
            return t(x)
    if isinstance(x, type):
        return f"{x.__module__}.{x.__qualname__}"
    if isinstance(x, LinearSchedule):
        return repr(x)
    if hasattr(x, "_sigma") and hasattr(x, "_mu"):  # SB3 action noise
        return {"type": type(x).__name__, "mean": _plain(x._mu), "sigma": _plain(x._sigma)}
    return repr(x)


# ====================================================================== environments
def _scenario_name(scenario: Any) -> str:
    """The name of a suite scenario given by name or as a Scenario."""
    return scenario if isinstance(scenario, str) else scenario.name


def _fast_supported(env_kwargs: Mapping[str, Any], scenario: str) -> str | None:
    """None if the fast engine runs ``scenario`` with these env kwargs, else why not."""
    try:
        from contour_env.engine import compiled as fast
    except ImportError as exc:
        return f"contour_env.engine.compiled does not import ({exc})"
    from contour_env.envs.env import make_config

    cfg = make_config(scenario=scenario, **env_kwargs)
    check = getattr(fast, "unsupported_reason", None)
    if check is not None:
        return check(cfg.scenario, cfg.make_controller())
    return None if fast.supports(cfg.scenario, cfg.make_controller()) else "unsupported"


def engines_for(
    scenarios: Sequence[str], env_kwargs: Mapping[str, Any], engine: str
) -> dict[str, str]:
    """The engine of each scenario: ``fast`` where ``contour_env.engine.compiled`` supports it."""
    if engine == "numpy":  # "fast" and "auto": fast where supported
        return {s: "numpy" for s in scenarios}
    return {s: "fast" if _fast_supported(env_kwargs, s) is None else "numpy" for s in scenarios}


class ScenarioMixVecEnv(VecEnv):
    """Several scenarios as one SB3 ``VecEnv``: one batched env per scenario, concatenated.

    Env ``i`` runs ``scenarios[i % len(scenarios)]`` (a suite name or a Scenario); the envs of
    one scenario share one :class:`~contour_env.envs.sb3.ContourTrackingSB3VecEnv` (one batched
    simulation). ``seed(s)`` gives env i the seed ``s + i``.
    """

    def __init__(
        self,
        scenarios: Sequence[Any],
        n_envs: int,
        env_kwargs: Mapping[str, Any],
        engines: Mapping[str, str],
        per_scenario: Mapping[str, Mapping[str, Any]] | None = None,
    ):
        if n_envs < len(scenarios):
            raise UsageError(
                f"--n-envs {n_envs} is fewer than the {len(scenarios)} training scenarios "
                "(each env runs one scenario): raise --n-envs or pass fewer --scenarios"
            )
        self.scenarios = [_scenario_name(sc) for sc in scenarios]
        groups = [list(range(j, n_envs, len(scenarios))) for j in range(len(scenarios))]
        self.subs = [
            ContourTrackingSB3VecEnv(
                num_envs=len(g),
                scenario=sc,
                engine=engines[name],
                **{**env_kwargs, **dict((per_scenario or {}).get(name, {}))},
            )
            for sc, name, g in zip(scenarios, self.scenarios, groups, strict=True)
        ]
        self.groups = [np.asarray(g, dtype=np.int64) for g in groups]
        self.env_scenario = [self.scenarios[i % len(scenarios)] for i in range(n_envs)]
        first = self.subs[0]
        super().__init__(n_envs, first.observation_space, first.action_space)
        self.metadata = first.metadata

    def seed(self, seed=None):
        if seed is None:
            return [None] * self.num_envs
        for sub, g in zip(self.subs, self.groups, strict=True):
            sub._seeds = [int(seed) + int(i) for i in g]
        return [int(seed) + i for i in range(self.num_envs)]

    def reset(self):
        obs = np.zeros((self.num_envs, *self.observation_space.shape), np.float32)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        for sub, g in zip(self.subs, self.groups, strict=True):
            obs[g] = sub.reset()
            for j, i in enumerate(g):
                infos[i] = sub.reset_infos[j]
        self.reset_infos = infos
        return obs

    def step_async(self, actions):
        actions = np.asarray(actions)
        for sub, g in zip(self.subs, self.groups, strict=True):
            sub.step_async(actions[g])

    def step_wait(self):
        obs = np.zeros((self.num_envs, *self.observation_space.shape), np.float32)
        rew = np.zeros(self.num_envs, np.float32)
        done = np.zeros(self.num_envs, bool)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        for sub, g in zip(self.subs, self.groups, strict=True):
            o, r, d, inf = sub.step_wait()
            obs[g], rew[g], done[g] = o, r, d
            for j, i in enumerate(g):
                infos[i] = inf[j]
        return obs, rew, done, infos

    def close(self):
        for sub in self.subs:
            sub.close()

    def _owners(self, indices):
        for i in self._get_indices(indices):
            j = i % len(self.scenarios)
            yield self.subs[j], int(np.flatnonzero(self.groups[j] == i)[0])

    def get_attr(self, attr_name, indices=None):
        if attr_name == "scenario_name":
            return [self.env_scenario[i] for i in self._get_indices(indices)]
        return [sub.get_attr(attr_name, [k])[0] for sub, k in self._owners(indices)]

    def set_attr(self, attr_name, value, indices=None):
        if indices is not None and len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("set_attr: set an attribute for all envs (indices=None)")
        for sub in self.subs:
            sub.set_attr(attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [
            sub.env_method(method_name, *method_args, indices=[k], **method_kwargs)[0]
            for sub, k in self._owners(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


def make_train_env(
    scenarios: Sequence[str],
    n_envs: int,
    env_kwargs: Mapping[str, Any],
    engines: Mapping[str, str],
    seed: int,
    monitor_file: str | None = None,
    per_scenario: Mapping[str, Mapping[str, Any]] | None = None,
):
    """The training VecEnv: the scenarios round-robin over ``n_envs`` envs, with VecMonitor.

    ``scenarios``: suite names or :class:`Scenario` objects (e.g. a suite scenario with a wider
    initial-state spread, ``--q0-spread``), keyed by name in ``engines`` and ``per_scenario``;
    ``per_scenario[name]`` overrides env kwargs for that scenario's envs (reward weights)."""
    venv = ScenarioMixVecEnv(scenarios, n_envs, env_kwargs, engines, per_scenario)
    venv.seed(seed)
    return VecMonitor(venv, filename=monitor_file)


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


# ====================================================================== evaluation
class _EvalPolicy:
    """A model as a run_agent policy: env kwargs of the agent, observations normalised."""

    def __init__(self, model, env_kwargs: Mapping[str, Any], vecnorm=None):
        from contour_env.learn.agents import rowwise

        self.model = model
        self.predictor = rowwise(model)  # as the leaderboard runs it
        self.env_kwargs = dict(env_kwargs)
        self.vecnorm = vecnorm
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.name = "training"

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = observation
        if self.vecnorm is not None:
            obs = self.vecnorm.normalize_obs(observation)
        return self.predictor.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )


def _run_agent(policy, scenario, seeds, engine: str):
    """run_agent on ``engine`` (its ``engine`` argument where it has one, else env_kwargs)."""
    from contour_env.learn.agents import run_agent

    if "engine" in inspect.signature(run_agent).parameters:
        return run_agent(policy, scenario, seeds, engine=engine)
    policy.env_kwargs = {**policy.env_kwargs, "engine": engine}
    return run_agent(policy, scenario, seeds)


class Validator:
    """The validation score of a model: the leaderboard's relative contour RMS.

    ``score = exp(mean_s log(mean(agent_s) / mean(ref_s)))`` over the scenarios s, with the
    contour RMS of each episode seed, the reference CCCANTSMC (paper gains) run through
    :func:`contour_env.learn.agents.run_agent` with the same seeds and engine.
    """

    def __init__(
        self,
        scenarios: Sequence[str],
        seeds: Sequence[int],
        env_kwargs: Mapping[str, Any],
        engines: Mapping[str, str],
        reference: str = "CCCANTSMC",
    ):
        from contour_env.learn.agents import ControllerPolicy
        from contour_env.model.scenarios import get_scenario

        self.scenarios = {n: get_scenario(n) for n in scenarios}
        self.seeds = [int(s) for s in seeds]
        self.env_kwargs = dict(env_kwargs)
        self.engines = dict(engines)
        self.seconds = 0.0
        t0 = time.perf_counter()
        self.reference = {}
        for name, sc in self.scenarios.items():
            res, _ = _run_agent(ControllerPolicy(reference), sc, self.seeds, self.engines[name])
            self.reference[name] = np.asarray(res.metrics["contour_rms"], dtype=float)
        self.seconds += time.perf_counter() - t0

    def evaluate(self, model, vecnorm=None) -> dict[str, Any]:
        t0 = time.perf_counter()
        per: dict[str, dict[str, list[float]]] = {}
        logs = []
        for name, sc in self.scenarios.items():
            pol = _EvalPolicy(model, self.env_kwargs, vecnorm)
            res, share = _run_agent(pol, sc, self.seeds, self.engines[name])
            rms = np.asarray(res.metrics["contour_rms"], dtype=float)
            per[name] = {
                "contour_rms": rms.tolist(),
                "contour_max": np.asarray(res.metrics["contour_max"], float).tolist(),
                "reference_contour_rms": self.reference[name].tolist(),
            }
            with np.errstate(divide="ignore", invalid="ignore"):
                logs.append(math.log(float(np.mean(rms)) / float(np.mean(self.reference[name]))))
        score = float(math.exp(np.mean(logs))) if logs else float("nan")
        if not math.isfinite(score):
            score = float("inf")
        dt = time.perf_counter() - t0
        self.seconds += dt
        return {
            "score": score,
            "contour_rms_mean": float(np.mean([np.mean(v["contour_rms"]) for v in per.values()])),
            "scenarios": per,
            "eval_s": dt,
        }


# ====================================================================== callbacks
class PruningCheckpoint(CheckpointCallback):
    """SB3's CheckpointCallback keeping only the newest replay buffer (they are large)."""

    def _on_step(self) -> bool:
        out = super()._on_step()
        if self.n_calls % self.save_freq == 0:
            prune_buffers(Path(self.save_path), self.name_prefix)
        return out


class TrainingMonitor(BaseCallback):
    """Periodic validation (best model, learning curve) and the wall-clock limit."""

    def __init__(self, run, eval_freq: int, deadline: float | None):
        super().__init__(verbose=0)
        self.run = run
        self.eval_freq = eval_freq
        self.deadline = deadline
        self.last_eval = None

    def _on_training_start(self) -> None:
        self.last_eval = self.num_timesteps

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.num_timesteps - self.last_eval >= self.eval_freq:
            self.last_eval = self.num_timesteps
            self.run.evaluate(self.model, logger=self.logger)
        if self.deadline is not None and time.time() > self.deadline:
            self.run.note("stopped at the --max-minutes limit")
            return False
        return True


def prune_buffers(folder: Path, prefix: str = "model", keep: int = 1) -> None:
    """Delete all but the newest ``keep`` replay-buffer checkpoints in ``folder``."""
    pat = re.compile(rf"^{re.escape(prefix)}_replay_buffer_(\d+)_steps\.pkl$")
    found = sorted((int(m.group(1)), f) for f in folder.glob("*.pkl") if (m := pat.match(f.name)))
    for _, f in found[:-keep] if keep > 0 else found:
        f.unlink(missing_ok=True)


def checkpoint_companions(path: Path) -> tuple[Path | None, Path | None]:
    """The replay buffer and VecNormalize files saved with a model file, if they exist."""
    m = re.match(r"^(?P<prefix>.*)_(?P<n>\d+)_steps\.zip$", path.name)
    if m:
        pre, n = m.group("prefix"), m.group("n")
        buf = path.parent / f"{pre}_replay_buffer_{n}_steps.pkl"
        norm = path.parent / f"{pre}_vecnormalize_{n}_steps.pkl"
    else:
        buf = path.parent / "replay_buffer.pkl"
        norm = path.parent / "vecnormalize.pkl"
    return (buf if buf.exists() else None), (norm if norm.exists() else None)


# ====================================================================== provenance
def versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for mod in ("numpy", "torch", "stable_baselines3", "gymnasium", "sb3_contrib", "numba"):
        try:
            out[mod] = str(importlib.import_module(mod).__version__)
        except Exception:  # noqa: BLE001 (optional packages)
            out[mod] = None
    import contour_env

    out["contour_env"] = contour_env.__version__
    return out


def git_state() -> dict[str, Any]:
    def git(*a):
        try:
            r = subprocess.run(
                ["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10
            )
            return r.stdout.strip() if r.returncode == 0 else None
        except (OSError, subprocess.SubprocessError):
            return None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain") if commit else None
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


# ====================================================================== the command
class _Parser(argparse.ArgumentParser):
    """argparse with errors as one line (and exit status 2)."""

    def error(self, message: str):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="train.py",
        description="Train one SB3 agent on the contour-tracking scenarios (see README, 'Train').",
    )
    a = p.add_argument
    a("--algo", help="sac, td3, ppo (tqc, recurrentppo with sb3-contrib); required")
    a("--mode", default="residual", help="action mode: residual, gains or torque")
    a("--split", default="train", help="scenarios to train on: train or validation")
    a("--scenarios", nargs="+", help="train on these scenarios instead of the whole split")
    a("--val-scenarios", nargs="+", help="validation scenarios (default: the validation split)")
    a("--timesteps", type=int, help="env steps (default: n_timesteps of the hyperparameters)")
    a("--seed", type=int, default=0)
    a("--seeds", type=int, nargs="+", help="several seeds, one run folder each")
    a("--n-envs", type=int, help="parallel envs (default: n_envs of the file, else 1 per scenario)")
    a("--out", default="runs", help="folder of the run folders (default runs/)")
    a("--name", help="run name (default <algo>_<mode>); folders are <name>_seed<k>")
    a("--conf-file", help="hyperparameter file (default agents/hyperparams/<algo>_<mode>.yml)")
    a("--hyperparams", nargs="+", default=[], metavar="KEY=VALUE", help="overrides (YAML values)")
    a("--env-kwargs", nargs="+", default=[], metavar="KEY=VALUE", help="env keyword arguments")
    a("--controller", help="base controller: a name or CCCANTSMC-tuned (default CCCANTSMC)")
    a(
        "--reward-scale",
        default="none",
        help="none, or base: divide each training scenario's reward by the base controller's "
        "contour RMS there in mm (every scenario counts alike, as in the relative score)",
    )
    a("--residual-fraction", type=float, help="residual bound, fraction of the torque limit")
    a(
        "--q0-spread",
        type=float,
        metavar="RAD",
        help="train from initial joint angles drawn uniformly within +-RAD of each training "
        "scenario's start (default: the scenario's own spread, 0.02 rad in the suite)",
    )
    a("--agent-period", type=int, help="control ticks per agent step (default 5)")
    a("--resume", metavar="CHECKPOINT.zip", help="continue training a saved model")
    a("--eval-freq", type=int, default=25_000, help="env steps between validations (0: off)")
    a("--eval-seeds", type=int, default=3, help="episode seeds per validation scenario")
    a("--eval-first-seed", type=int, default=10_000, help="first validation episode seed")
    a("--eval-engine", default="fast", help="validation engine: fast (where supported) or numpy")
    a("--checkpoint-freq", type=int, default=50_000, help="env steps between checkpoints")
    a(
        "--engine",
        default="fast",
        help="fast (where contour_env.engine.compiled supports it) or numpy",
    )
    a("--warmup-steps", type=int, default=0, help="base-controller steps first (SAC/TD3/TQC)")
    a("--warmup-noise", type=float, default=0.1, help="action noise std of the warm-up steps")
    a("--zero-init", default="auto", help="auto (residual, gains), on or off")
    a("--init-log-std", type=float, default=-1.0, help="SAC/TQC initial log-std")
    a("--torch-threads", type=int, default=1, help="torch CPU threads (default 1)")
    a("--device", default="cpu")
    a("--max-minutes", type=float, help="stop training after this wall time (then save)")
    a("--verbose", type=int, default=0, help="SB3 verbosity (1 prints its tables)")
    a("--progress-bar", action=argparse.BooleanOptionalAction, default=None)
    a("--force", action="store_true", help="replace existing run folders")
    a(
        "--export",
        nargs=2,
        metavar=("RUN_DIR", "AGENT_DIR"),
        help="instead of training: copy a run's model as a shippable agent (agents/<name>/)",
    )
    a("--export-model", default="best", help="best (best_model.zip, default) or final")
    return p


class Run:
    """One training run (one seed): the folder, the validation and the learning curve."""

    def __init__(self, folder: Path, validator: Validator | None, t0: float):
        self.folder = folder
        self.validator = validator
        self.t0 = t0
        self.best = math.inf
        self.best_step: int | None = None
        self.curve: list[dict[str, Any]] = []
        self.evals: list[dict[str, Any]] = []
        self.notes: list[str] = []
        self.vecnorm = None

    def note(self, msg: str) -> None:
        self.notes.append(msg)
        print(f"[{self.folder.name}] {msg}", flush=True)

    def evaluate(self, model, logger=None) -> dict[str, Any] | None:
        buf = getattr(model, "ep_info_buffer", None) or []
        rew = float(np.mean([e["r"] for e in buf])) if buf else float("nan")
        length = float(np.mean([e["l"] for e in buf])) if buf else float("nan")
        row: dict[str, Any] = {
            "timesteps": int(model.num_timesteps),
            "wall_s": round(time.time() - self.t0, 2),
            "ep_rew_mean": rew,
            "ep_len_mean": length,
            "val_score": float("nan"),
            "val_contour_rms_mm": float("nan"),
            "best_val_score": self.best,
        }
        ev = None
        if self.validator is not None:
            ev = self.validator.evaluate(model, self.vecnorm)
            ev["timesteps"] = int(model.num_timesteps)
            self.evals.append(ev)
            row["val_score"] = ev["score"]
            row["val_contour_rms_mm"] = ev["contour_rms_mean"] * 1e3
            if ev["score"] < self.best:
                self.best, self.best_step = ev["score"], int(model.num_timesteps)
                model.save(self.folder / "best_model.zip")
                if self.vecnorm is not None:
                    self.vecnorm.save(str(self.folder / "best_vecnormalize.pkl"))
            row["best_val_score"] = self.best
            if logger is not None:
                logger.record("eval/val_score", ev["score"])
                logger.record("eval/contour_rms_mm", row["val_contour_rms_mm"])
            print(
                f"[{self.folder.name}] {row['timesteps']} steps: validation score "
                f"{ev['score']:.4f} (contour RMS / CCCANTSMC, geometric mean over "
                f"{len(ev['scenarios'])} scenarios; best {self.best:.4f}), mean contour RMS "
                f"{row['val_contour_rms_mm']:.4f} mm, training episode reward {rew:.1f} "
                f"[{ev['eval_s']:.1f} s]",
                flush=True,
            )
        self.curve.append(row)
        self._write_curve()
        return ev

    def _write_curve(self) -> None:
        with open(self.folder / "learning_curve.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(self.curve[0]))
            w.writeheader()
            w.writerows(self.curve)
        (self.folder / "evaluations.json").write_text(json.dumps(self.evals, indent=1))


def _parse_kv(items: Sequence[str], what: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{what} expects key=value, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            out[key.strip()] = text
    return out


def _agent_env_kwargs(cfg) -> dict[str, Any]:
    """The env kwargs that define the agent's env (for config.yaml and run_agent)."""
    from contour_env.envs.env import _KWARGS

    out = {}
    for k in _KWARGS:
        if k in _NOT_AGENT_KWARGS:
            continue
        if k == "gains" and cfg.action_mode != "gains":
            continue
        v = getattr(cfg, k)
        if k == "controller" and not isinstance(v, str):
            raise UsageError("the base controller must be given by name")
        out[k] = _plain(v)
    for k in ("max_contour_error_m", "max_joint_error_rad", "max_joint_speed_rad_s"):
        if isinstance(out[k], str):  # inf
            out[k] = float(out[k])
    return out


def prepare(args: argparse.Namespace) -> dict[str, Any]:
    """Validate every argument and resolve the settings (nothing is built or written)."""
    from contour_env.envs.env import ACTION_MODES, make_config
    from contour_env.model.scenarios import SCENARIOS, scenarios_in_split

    if args.algo is None:
        raise UsageError("--algo is required: sac, td3, ppo (tqc, recurrentppo with sb3-contrib)")
    algo = args.algo.lower()
    cls = _algo_class(algo)
    if args.mode not in ACTION_MODES:
        raise UsageError(f"unknown mode {args.mode!r}; valid: {', '.join(ACTION_MODES)}")
    mode = args.mode
    for opt, value, valid in (
        ("--engine", args.engine, ("fast", "auto", "numpy")),
        ("--eval-engine", args.eval_engine, ("fast", "auto", "numpy")),
        ("--zero-init", args.zero_init, ("auto", "on", "off")),
    ):
        if value not in valid:
            raise UsageError(f"{opt} {value!r} is unknown; valid: {', '.join(valid)}")
    for opt, value, lo in (
        ("--eval-freq", args.eval_freq, 0),
        ("--eval-seeds", args.eval_seeds, 0),
        ("--checkpoint-freq", args.checkpoint_freq, 0),
        ("--warmup-steps", args.warmup_steps, 0),
        ("--torch-threads", args.torch_threads, 1),
    ):
        if value < lo:
            raise UsageError(f"{opt} must be >= {lo}, got {value}")
    if args.timesteps is not None and args.timesteps < 0:
        raise UsageError(f"--timesteps must be >= 0, got {args.timesteps}")
    if args.warmup_steps and algo not in OFF_POLICY:
        raise UsageError(f"--warmup-steps needs an off-policy algorithm ({', '.join(OFF_POLICY)})")

    # Scenarios.
    notes: list[str] = []
    if args.split not in ("train", "validation"):
        raise UsageError(f"--split must be train or validation (never test), got {args.split!r}")
    test = set(scenarios_in_split("test"))
    train = list(args.scenarios) if args.scenarios else scenarios_in_split(args.split)
    val = list(args.val_scenarios) if args.val_scenarios else scenarios_in_split("validation")
    for opt, names in (("--scenarios", train), ("--val-scenarios", val)):
        for n in names:
            if n not in SCENARIOS:
                near = difflib.get_close_matches(n, list(SCENARIOS), n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise UsageError(f"{opt}: unknown scenario {n!r}{hint}")
            if n in test:
                raise UsageError(f"{opt}: {n!r} is a test-split scenario; never train on it")
        if len(set(names)) != len(names):
            raise UsageError(f"{opt} lists a scenario twice")
    both = [n for n in val if n in train]
    if both:
        notes.append(f"validating on training scenarios: {', '.join(both)}")

    # Hyperparameters.
    conf = Path(args.conf_file) if args.conf_file else hyperparams_file(algo, mode)
    if args.conf_file or conf.is_file():
        hp_raw = load_hyperparams(conf)
    else:
        hp_raw = {}
        notes.append(f"no hyperparameter file {str(conf)!r}: SB3's defaults")
    hp_raw = apply_overrides(hp_raw, args.hyperparams)

    # Env kwargs: file < options < --env-kwargs.
    env_kwargs = _as_mapping("env_kwargs", hp_raw.get("env_kwargs"))
    env_kwargs.pop("scenario", None)  # rl-zoo's single scenario; train.py trains on the split
    if env_kwargs.get("action_mode", mode) != mode:
        raise UsageError(
            f"{str(conf)!r}: env_kwargs action_mode {env_kwargs['action_mode']!r} != --mode {mode}"
        )
    for key, value in (
        ("controller", args.controller),
        ("residual_fraction", args.residual_fraction),
        ("agent_period", args.agent_period),
    ):
        if value is not None:
            env_kwargs[key] = value
    env_kwargs.update(_parse_kv(args.env_kwargs, "--env-kwargs"))
    env_kwargs["action_mode"] = mode
    # A shipped named configuration (CCCANTSMC-tuned) as the base: its controller and gains
    # go into env_kwargs explicitly, so the run does not depend on the file changing later.
    from contour_env.learn.agents import named_controllers

    base_name = env_kwargs.get("controller", "CCCANTSMC")
    named = named_controllers()
    if isinstance(base_name, str) and base_name in named:
        controller, params = named[base_name]
        given = env_kwargs.get("controller_kwargs") or {}
        if not isinstance(given, Mapping):
            raise UsageError(f"--env-kwargs controller_kwargs must be a mapping, got {given!r}")
        env_kwargs["controller"] = controller
        env_kwargs["controller_kwargs"] = {**params, **dict(given)}
    if args.reward_scale not in ("none", "base"):
        raise UsageError(f"--reward-scale {args.reward_scale!r} is unknown; valid: none, base")
    for bad in ("scenario", "engine", "render_mode"):
        if bad in env_kwargs:
            raise UsageError(f"--env-kwargs: {bad!r} is set by train.py's own options")
    try:
        cfg = make_config(scenario=train[0], **env_kwargs)
        for n in train[1:] + val:
            make_config(scenario=n, **env_kwargs)
    except ValueError as exc:
        raise UsageError(f"env kwargs: {exc}") from None
    agent_kwargs = _agent_env_kwargs(cfg)
    act_dim = 2 if mode != "gains" else len(cfg.gains)

    hp = resolve_hyperparams(algo, cls, hp_raw, act_dim)
    timesteps = args.timesteps if args.timesteps is not None else hp["n_timesteps"]
    if timesteps is None:
        raise UsageError("--timesteps is required (the hyperparameters give no n_timesteps)")
    n_envs = args.n_envs or hp["n_envs"] or len(train)
    if n_envs < len(train):
        raise UsageError(
            f"--n-envs {n_envs} is fewer than the {len(train)} training scenarios "
            "(each env runs one scenario): raise --n-envs or pass fewer --scenarios"
        )

    # Run folders.
    seeds = list(args.seeds) if args.seeds else [args.seed]
    if len(set(seeds)) != len(seeds):
        raise UsageError("--seeds lists a seed twice")
    name = args.name or f"{algo}_{mode}"
    if not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):
        raise UsageError(f"--name {name!r}: use letters, digits and _ . + - only")
    out = Path(args.out)
    folders = [out / f"{name}_seed{s}" for s in seeds]
    resume = Path(args.resume) if args.resume else None
    if resume is not None:
        if not resume.is_file() or resume.suffix != ".zip":
            raise UsageError(f"--resume {str(resume)!r}: no such model .zip")
        if len(seeds) > 1:
            raise UsageError("--resume continues one run: give one --seed")
    for f in folders:
        if f.exists() and not args.force:
            raise UsageError(f"run folder {str(f)!r} exists; pass --force to replace it")
        if f.exists() and resume is not None:
            if resume.resolve().is_relative_to(f.resolve()):
                raise UsageError(
                    f"--resume {str(resume)!r} lies in {str(f)!r}, which --force would delete: "
                    "give the resumed run another --name"
                )
    q0_spread = args.q0_spread
    if q0_spread is not None and not (0 <= q0_spread <= 1.0):
        raise UsageError(f"--q0-spread must lie in [0, 1] rad, got {q0_spread}")
    zero = args.zero_init == "on" or (args.zero_init == "auto" and mode in ("residual", "gains"))
    return {
        "algo": algo,
        "cls": cls,
        "mode": mode,
        "train": train,
        "val": val,
        "hp_raw": hp_raw,
        "hp": hp,
        "conf_file": str(conf) if (args.conf_file or conf.is_file()) else None,
        "env_kwargs": agent_kwargs,
        "timesteps": int(timesteps),
        "n_envs": int(n_envs),
        "seeds": seeds,
        "name": name,
        "folders": folders,
        "resume": resume,
        "zero_init": zero,
        "notes": notes,
        "base": base_name if isinstance(base_name, str) and base_name in named else None,
        "q0_spread": q0_spread,
    }


#: Episode seeds of the base-controller runs that set ``--reward-scale base`` (apart from the
#: leaderboard's 0.., the validation's 10000..).
REWARD_SCALE_SEEDS = (20_000, 20_001, 20_002)


def base_contour_rms(
    scenarios: Sequence[Any], env_kwargs: Mapping[str, Any], engines: Mapping[str, str]
) -> dict[str, float]:
    """The base controller's mean contour RMS [m] per scenario (names or Scenario objects;
    seeds REWARD_SCALE_SEEDS), keyed by name."""
    from contour_env.engine import simulate
    from contour_env.envs.env import make_config

    kw = {k: v for k, v in env_kwargs.items() if k in ("controller", "controller_kwargs")}
    out = {}
    for sc in scenarios:
        n = _scenario_name(sc)
        cfg = make_config(scenario=sc, **kw)
        res = simulate(cfg.scenario, cfg.make_controller(), REWARD_SCALE_SEEDS, engine=engines[n])
        out[n] = float(np.mean(res.metrics["contour_rms"]))
    return out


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
    :func:`resolve_hyperparams`), its actor mean zeroed if ``zero_init``."""
    cls = _algo_class(algo)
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


def _resolved_algo_kwargs(cls: type, model, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Every constructor argument: the given ones and the algorithm's defaults."""
    out = {}
    for k, p in inspect.signature(cls.__init__).parameters.items():
        if k in ("self", "env", *RESERVED) or p.kind is inspect.Parameter.VAR_KEYWORD:
            continue
        if k == "policy":
            out[k] = hp["policy"]
        elif k in hp["algo_kwargs"]:
            out[k] = hp["algo_kwargs"][k]
        elif p.default is not inspect.Parameter.empty:
            out[k] = p.default
    if hasattr(model, "learning_starts"):
        out["learning_starts"] = int(model.learning_starts)
    return _plain(out)


def _model_for_run(args, s: dict[str, Any], venv, seed: int):
    """The model of a run (new, or loaded for --resume) and its VecNormalize, if any."""
    from stable_baselines3.common.vec_env import VecNormalize

    hp = s["hp"]
    vecnorm = None
    resumed = None
    if s["resume"] is not None:
        buf, norm_file = checkpoint_companions(s["resume"])
        if hp["normalize"] or norm_file is not None:
            if norm_file is None:
                raise UsageError(f"--resume {str(s['resume'])!r}: no VecNormalize file beside it")
            venv = vecnorm = VecNormalize.load(str(norm_file), venv)
            vecnorm.training = True
        try:
            model = s["cls"].load(str(s["resume"]), env=venv, device=args.device)
        except (ValueError, KeyError) as exc:
            raise UsageError(f"--resume {str(s['resume'])!r}: {str(exc).splitlines()[0]}") from None
        model.set_random_seed(seed)
        if buf is not None and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(str(buf))
        resumed = {
            "from": str(s["resume"]),
            "num_timesteps": int(model.num_timesteps),
            "replay_buffer": str(buf) if buf is not None else None,
        }
        if s["algo"] in OFF_POLICY and buf is None:
            print(
                f"warning: no replay buffer beside {s['resume']}; it starts empty", file=sys.stderr
            )
    else:
        if hp["normalize"]:
            venv = vecnorm = VecNormalize(venv, **hp["normalize_kwargs"])
        model = build_model(
            s["algo"],
            venv,
            hp,
            seed,
            zero_init=s["zero_init"],
            init_log_std=args.init_log_std,
            device=args.device,
            verbose=args.verbose,
            warmup_steps=args.warmup_steps,
            warmup_noise=args.warmup_noise,
        )
    return model, venv, vecnorm, resumed


def train_one(args, s: dict[str, Any], seed: int, folder: Path) -> dict[str, Any]:
    """Train one seed into ``folder``; returns the summary written into config.yaml."""
    import torch
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    from contour_env.model.scenarios import SUITE_VERSION, get_scenario

    t0 = time.time()
    started = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    if folder.exists():
        shutil.rmtree(folder)  # --force (checked in prepare)
    folder.mkdir(parents=True)
    torch.set_num_threads(args.torch_threads)
    set_random_seed(seed)

    env_kwargs = s["env_kwargs"]
    # --q0-spread: the training scenarios with a wider initial-state spread (validation keeps
    # the suite's own scenarios).
    train_objs = {n: get_scenario(n) for n in s["train"]}
    if s["q0_spread"] is not None:
        train_objs = {n: sc.replace(q0_spread_rad=s["q0_spread"]) for n, sc in train_objs.items()}
    engines = engines_for(s["train"], env_kwargs, args.engine)
    eval_engines = engines_for(s["val"], env_kwargs, args.eval_engine)
    per_scenario: dict[str, dict[str, Any]] = {}
    base_rms: dict[str, float] = {}
    if args.reward_scale == "base":
        from contour_env.envs.env import DEFAULT_REWARD_WEIGHTS

        base_rms = base_contour_rms(list(train_objs.values()), env_kwargs, engines)
        weights = {**DEFAULT_REWARD_WEIGHTS, **dict(env_kwargs.get("reward_weights") or {})}
        for n, rms in base_rms.items():
            f = 1.0 / max(rms * 1e3, 1e-6)  # reward in units of the base's contour RMS [mm]
            per_scenario[n] = {"reward_weights": {k: v * f for k, v in weights.items()}}
    venv = make_train_env(
        list(train_objs.values()),
        s["n_envs"],
        env_kwargs,
        engines,
        seed,
        str(folder / "monitor.csv"),
        per_scenario,
    )
    try:
        model, venv, vecnorm, resumed = _model_for_run(args, s, venv, seed)
    except UsageError:
        venv.close()
        shutil.rmtree(folder, ignore_errors=True)  # nothing was trained
        raise
    hp = s["hp"]
    formats = ["csv"] + (["stdout"] if args.verbose else [])
    # SB3 binds SummaryWriter when its logger module is imported; ask it, not `import
    # tensorboard` (a tensorboard installed after that import would crash the logger).
    from stable_baselines3.common import logger as sb3_logger

    if getattr(sb3_logger, "SummaryWriter", None) is not None:
        formats.append("tensorboard")
    else:
        if not getattr(train_one, "_warned", False):
            print("warning: tensorboard is not installed; no TensorBoard logs", file=sys.stderr)
            train_one._warned = True
    model.set_logger(configure(str(folder / "logs"), formats))

    validator = None
    if args.eval_seeds > 0 and s["val"]:
        seeds = range(args.eval_first_seed, args.eval_first_seed + args.eval_seeds)
        validator = Validator(s["val"], list(seeds), env_kwargs, eval_engines)
    run = Run(folder, validator, t0)
    run.vecnorm = vecnorm
    for msg in s["notes"]:
        run.note(msg)

    config = {
        "name": f"{s['name']}_seed{seed}",
        "algo": s["algo"],
        "mode": s["mode"],
        "seed": seed,
        "env_kwargs": env_kwargs,
        "base": s["base"],
        "reward_scale": args.reward_scale,
        "reward_scale_base_contour_rms_m": base_rms or None,
        "q0_spread_rad": s["q0_spread"],
        "status": "running",
        "started": started,
        "timesteps_requested": s["timesteps"],
        "n_envs": s["n_envs"],
        "hyperparams_file": s["conf_file"],
        "hyperparams_given": _plain(s["hp_raw"]),
        "hyperparameters": _resolved_algo_kwargs(s["cls"], model, hp),
        "normalize": hp["normalize"],
        "normalize_kwargs": _plain(hp["normalize_kwargs"]),
        "zero_init": s["zero_init"],
        "init_log_std": args.init_log_std if s["algo"] in ("sac", "tqc") else None,
        "warmup_steps": args.warmup_steps,
        "warmup_noise": args.warmup_noise if args.warmup_steps else None,
        "train_scenarios": [
            {"name": n, "hash": train_objs[n].hash, "engine": engines[n]} for n in s["train"]
        ],
        "env_scenarios": [s["train"][i % len(s["train"])] for i in range(s["n_envs"])],
        "validation_scenarios": [
            {"name": n, "hash": get_scenario(n).hash, "engine": eval_engines[n]} for n in s["val"]
        ],
        "validation_seeds": list(validator.seeds) if validator else [],
        "validation_reference": "CCCANTSMC",
        "suite_version": SUITE_VERSION,
        "resumed": resumed,
        "cli": {**vars(args), "argv": sys.argv[1:]},
        "versions": versions(),
        "git": git_state(),
    }
    cfg_file = folder / "config.yaml"

    def write_config():
        cfg_file.write_text(yaml.safe_dump(_plain(config), sort_keys=False, width=100))

    write_config()
    print(
        f"[{folder.name}] {s['algo']} {s['mode']}: {s['timesteps']} steps, {s['n_envs']} envs "
        f"over {len(s['train'])} scenarios ({', '.join(sorted(set(engines.values())))} engine)",
        flush=True,
    )
    steps0 = int(model.num_timesteps)
    train_s = 0.0
    try:
        run.evaluate(model)
        callbacks = [TrainingMonitor(run, args.eval_freq, None)]
        if args.max_minutes is not None:
            callbacks[0].deadline = t0 + 60.0 * args.max_minutes
        ckpt_dir = folder / "checkpoints"
        if args.checkpoint_freq > 0:
            callbacks.append(
                PruningCheckpoint(
                    save_freq=max(args.checkpoint_freq // s["n_envs"], 1),
                    save_path=str(ckpt_dir),
                    name_prefix="model",
                    save_replay_buffer=s["algo"] in OFF_POLICY,
                    save_vecnormalize=vecnorm is not None,
                )
            )
        if s["timesteps"] > 0:
            progress = args.progress_bar
            if progress is None:
                progress = sys.stderr.isatty()
            if progress:
                try:
                    import rich  # noqa: F401
                    import tqdm  # noqa: F401
                except ImportError:
                    progress = False
            t1 = time.time()
            ev0 = validator.seconds if validator else 0.0
            model.learn(
                total_timesteps=s["timesteps"],
                callback=callbacks,
                reset_num_timesteps=s["resume"] is None,
                progress_bar=progress,
            )
            train_s = time.time() - t1 - ((validator.seconds if validator else 0.0) - ev0)
        # Final model, its checkpoint (with the replay buffer: resumable), final validation.
        model.save(folder / "model.zip")
        if vecnorm is not None:
            vecnorm.save(str(folder / "vecnormalize.pkl"))
        ckpt_dir.mkdir(exist_ok=True)
        n = int(model.num_timesteps)
        model.save(ckpt_dir / f"model_{n}_steps.zip")
        if s["algo"] in OFF_POLICY:
            model.save_replay_buffer(str(ckpt_dir / f"model_replay_buffer_{n}_steps.pkl"))
            prune_buffers(ckpt_dir)
        if vecnorm is not None:
            vecnorm.save(str(ckpt_dir / f"model_vecnormalize_{n}_steps.pkl"))
        if not run.curve or run.curve[-1]["timesteps"] != n:
            run.evaluate(model)
        if not (folder / "best_model.zip").exists():
            model.save(folder / "best_model.zip")  # no validation: the final model
        config["status"] = "done"
    except BaseException as exc:
        config["status"] = f"failed: {type(exc).__name__}: {exc}"
        raise
    finally:
        wall = time.time() - t0
        steps = int(model.num_timesteps) - steps0
        config.update(
            {
                "finished": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "wall_time_s": round(wall, 1),
                "num_timesteps": int(model.num_timesteps),
                "train_steps": steps,
                "train_time_s": round(train_s, 1),
                "env_steps_per_s": round(steps / train_s, 1) if train_s > 0 else None,
                "validation_time_s": round(validator.seconds, 1) if validator else 0.0,
                "best": {"val_score": run.best, "timesteps": run.best_step},
                "final_val_score": run.curve[-1]["val_score"] if run.curve else None,
                "notes": run.notes,
            }
        )
        write_config()
        venv.close()
    rate = f" ({config['env_steps_per_s']} env steps/s while training)" if train_s > 0 else ""
    best = (
        f"best validation score {run.best:.4f} at {run.best_step} steps"
        if validator is not None
        else "no validation"
    )
    print(f"[{folder.name}] done: {steps} steps in {wall:.0f} s{rate}; {best} -> {folder}")
    return config


def export_run(run_dir: str | Path, dest: str | Path, which: str = "best", force: bool = False):
    """Copy a run's best (or final) model as an agent folder the leaderboard ships.

    ``dest/model.zip``, ``dest/config.yaml`` (the run's, ``name`` set to ``dest``'s folder
    name, ``exported`` recording the source) and ``dest/vecnormalize.pkl`` if the run has one.
    """
    run, out = Path(run_dir), Path(dest)
    if which not in ("best", "final"):
        raise UsageError(f"--export-model {which!r} is unknown; valid: best, final")
    src = run / ("best_model.zip" if which == "best" else "model.zip")
    cfg_file = run / "config.yaml"
    if not src.is_file() or not cfg_file.is_file():
        raise UsageError(f"--export: {str(run)!r} has no {src.name} and config.yaml")
    cfg = yaml.safe_load(cfg_file.read_text()) or {}
    if cfg.get("status") != "done":
        raise UsageError(
            f"--export: run {str(run)!r} did not finish (status {cfg.get('status')!r})"
        )
    if out.exists():
        if not force:
            raise UsageError(f"agent folder {str(out)!r} exists; pass --force to replace it")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    shutil.copyfile(src, out / "model.zip")
    norm = run / ("best_vecnormalize.pkl" if which == "best" else "vecnormalize.pkl")
    if norm.is_file():
        shutil.copyfile(norm, out / "vecnormalize.pkl")
    best = cfg.get("best") or {}
    cfg["exported"] = {
        "from": str(run),
        "model": src.name,
        "timesteps": best.get("timesteps") if which == "best" else cfg.get("num_timesteps"),
        "val_score": best.get("val_score") if which == "best" else cfg.get("final_val_score"),
        "run_name": cfg.get("name"),
    }
    cfg["name"] = out.name
    (out / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False, width=100))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (``python train/train.py --help``); returns the exit status."""
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    try:
        args = build_parser().parse_args(argv)
        if args.export:
            out = export_run(*args.export, which=args.export_model, force=args.force)
            print(f"exported {args.export[0]} ({args.export_model} model) -> {out}")
            return 0
        settings = prepare(args)
    except UsageError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    try:
        for seed, folder in zip(settings["seeds"], settings["folders"], strict=True):
            train_one(args, settings, seed, folder)
    except UsageError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("train.py: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    raise SystemExit(main())
