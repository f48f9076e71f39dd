"""Hyperparameter files in rl-baselines3-zoo's format, resolved into an algorithm's arguments.

``agents/hyperparams/{algo}_{mode}.yml`` holds one top-level key ``ContourTracking-v0``, as
rl-baselines3-zoo's files do. :func:`load_hyperparams` reads it, :func:`apply_overrides` applies
``--hyperparams key=value`` overrides and :func:`resolve_hyperparams` splits the entry into the
constructor's keyword arguments and the command's own settings (timesteps, envs,
normalisation), checking every key against the algorithm's signature.

What comes from rl_zoo3 and what does not:

* ``lin_<value>`` schedules: ``rl_zoo3.exp_manager.ExperimentManager._preprocess_schedules``
  (a static method; it returns ``rl_zoo3.utils.SimpleLinearSchedule``, value x progress
  remaining). Only the ``lin_`` strings go through it: the zoo also turns plain numbers into
  SB3 ``ConstantSchedule`` objects, which would change what a saved model and its
  ``config.yaml`` record, and it reads any ``<word>_<value>`` string as linear.
* ``policy_kwargs``, ``replay_buffer_kwargs``, ``normalize``: the zoo ``eval()``s these strings
  (``ExperimentManager._preprocess_hyperparams`` and ``_preprocess_normalization``), which the
  design forbids, so :func:`parse_literal` reads them without ``eval``. The zoo's normalisation
  step also writes the manager's own state and overwrites an explicit ``gamma`` in the
  normalisation kwargs; ours keeps it and merges our ``normalize_kwargs`` key.
* ``noise_type``/``noise_std``: ``ExperimentManager._preprocess_action_noise`` needs a manager
  and an env and prints; the same two SB3 noise classes are built here, with a one-line error
  for an unknown type and a per-dimension ``noise_std``.
* ``env_wrapper``, ``vec_env_wrapper``, ``callback``, ``frame_stack``: ``rl_zoo3.utils.
  get_wrapper_class`` / ``get_callback_list`` import any module named in the file and wrap
  single gymnasium envs; the training env here is one batched SB3 VecEnv over several
  scenarios (:mod:`contour_env.learn.vec`), so they are refused with one line.
"""

from __future__ import annotations

import ast
import difflib
import inspect
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from contour_env.learn import yamltext
from contour_env.learn.errors import UsageError

__all__ = [
    "ENV_ID",
    "HYPERPARAMS_DIR",
    "RESERVED",
    "ZOO_KEYS",
    "apply_overrides",
    "hyperparams_file",
    "load_hyperparams",
    "parse_literal",
    "resolve_hyperparams",
]

ENV_ID = "ContourTracking-v0"
REPO_ROOT = Path(__file__).resolve().parents[3]
HYPERPARAMS_DIR = REPO_ROOT / "agents" / "hyperparams"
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
#: rl-zoo keys train.py refuses unless they are empty (see the module docstring).
UNSUPPORTED_ZOO_KEYS = ("frame_stack", "callback", "vec_env_wrapper")
#: Keys a ``lin_<value>`` string may schedule (those rl-zoo schedules that our algorithms take).
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")


# ====================================================================== literals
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


def _literal_call(node: ast.Call) -> dict:
    if _dotted(node.func) != "dict":
        raise UsageError(f"{ast.unparse(node)!r} is not a literal")
    if node.args or any(kw.arg is None for kw in node.keywords):
        raise UsageError("dict(...) takes keyword arguments only")
    return {kw.arg: _literal(kw.value) for kw in node.keywords}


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
    if isinstance(node, ast.Call):
        return _literal_call(node)
    name = _dotted(node)
    if name is not None:
        return _resolve_class_name(name)
    raise UsageError(f"{ast.unparse(node)!r} is not a literal")


def parse_literal(text: str) -> Any:
    """A Python literal with ``dict(a=1)`` calls and torch class names, without ``eval``.

    ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"`` -> ``{"net_arch": [64, 64],
    "activation_fn": torch.nn.ReLU}``. Anything else (other calls, operators, attributes
    outside torch.nn / torch.optim) raises :class:`UsageError`. (rl-zoo ``eval()``s these
    strings; a hyperparameter file here cannot run code.)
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


# ====================================================================== files
def hyperparams_file(algo: str, mode: str, suite: int | None = None) -> Path:
    """The default hyperparameter file of ``algo`` in action mode ``mode``: suite ``suite``'s
    own (``agents/hyperparams/v2/<algo>_<mode>.yml``) where there is one, else the common
    ``agents/hyperparams/<algo>_<mode>.yml`` (made for suite v1)."""
    if suite is not None and int(suite) != 1:
        own = HYPERPARAMS_DIR / f"v{int(suite)}" / f"{algo}_{mode}.yml"
        if own.is_file():
            return own
    return HYPERPARAMS_DIR / f"{algo}_{mode}.yml"


def load_hyperparams(path: str | Path) -> dict:
    """The ``ContourTracking-v0`` entry of an rl-zoo hyperparameter file.

    (Not ``ExperimentManager.read_hyperparameters``: that needs a whole manager, prints, and
    also ``exec``s ``.py`` configuration files.)
    """
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"hyperparameter file {str(p)!r} does not exist")
    try:
        doc = yamltext.load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise UsageError(f"hyperparameter file {str(p)!r} is not valid YAML: {exc}") from None
    if not isinstance(doc, Mapping) or ENV_ID not in doc:
        raise UsageError(f"hyperparameter file {str(p)!r} has no top-level key {ENV_ID!r}")
    entry = doc[ENV_ID] or {}
    if not isinstance(entry, Mapping):
        raise UsageError(f"{str(p)!r}: {ENV_ID!r} must map hyperparameter names to values")
    return dict(entry)


def apply_overrides(hp: dict, overrides: Sequence[str]) -> dict:
    """``key=value`` overrides (values read as YAML, ``1e-3`` a float:
    :mod:`contour_env.learn.yamltext`); ``a.b=v`` sets a mapping entry.

    (rl-zoo's ``--hyperparams`` action, ``rl_zoo3.utils.StoreDict``, ``eval()``s each value.)
    """
    out = dict(hp)
    for item in overrides or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"--hyperparams expects key=value, got {item!r}")
        try:
            value = yamltext.load(text) if text.strip() else None
        except yamltext.DuplicateKeyError as exc:  # {a: 1, a: 2}: not text, a mistake
            raise UsageError(f"--hyperparams {item!r}: {exc}") from None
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


# ====================================================================== resolution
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


def _refuse_unsupported(hp: Mapping[str, Any]) -> None:
    for key in UNSUPPORTED_ZOO_KEYS:
        if hp.get(key) not in (None, False):
            raise UsageError(f"hyperparameter {key!r} (rl-zoo) is not supported by train.py")
    wrapper = hp.get("env_wrapper")
    if wrapper not in (None, "none", "None", [], False):
        raise UsageError(f"hyperparameter 'env_wrapper' must be none, got {wrapper!r}")


def _constructor_kwargs(cls: type, hp: Mapping[str, Any]) -> dict[str, Any]:
    """The entry's constructor arguments, checked against ``cls``; numeric strings as numbers."""
    algo_kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    for key in algo_kwargs:
        if key in RESERVED:
            raise UsageError(f"hyperparameter {key!r} is set by train.py (use its option)")
    _check_keys(cls, algo_kwargs, "hyperparameter", skip=RESERVED)
    return {k: _number(v) for k, v in algo_kwargs.items()}


def _check_numbers(cls: type, algo_kwargs: Mapping[str, Any]) -> None:
    """A constructor argument whose default is a number is not given as text (``n_steps=abc``
    failed deep in SB3, or in int()); schedules are callables by now."""
    params = inspect.signature(cls.__init__).parameters
    for key, value in algo_kwargs.items():
        default = params[key].default if key in params else None
        numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
        if numeric and isinstance(value, (str, bytes, bool)):
            raise UsageError(
                f"hyperparameter {key!r} must be a number ({cls.__name__}'s default is "
                f"{default!r}), got {value!r}"
            )


def _policy(algo: str, cls: type, hp: Mapping[str, Any]) -> str:
    policy = hp.get("policy", DEFAULT_POLICY.get(algo, "MlpPolicy"))
    aliases = getattr(cls, "policy_aliases", {})
    if not isinstance(policy, str) or policy not in aliases:
        raise UsageError(
            f"policy {policy!r} is not one of {cls.__name__}'s: {', '.join(aliases) or '-'}"
        )
    return policy


def _policy_kwargs(policy_cls: type, value: Any) -> dict[str, Any]:
    pk = _as_mapping("policy_kwargs", value)
    for key in ("activation_fn", "optimizer_class"):
        if isinstance(pk.get(key), str):
            pk[key] = _resolve_class_name(pk[key])
    skip = ("observation_space", "action_space", "lr_schedule")
    _check_keys(policy_cls, pk, "policy_kwargs entry", skip)
    return pk


def _schedules(algo_kwargs: dict[str, Any]) -> None:
    """``lin_<value>`` strings -> rl-zoo's linear schedules (in place)."""
    lin = {
        k: algo_kwargs[k]
        for k in SCHEDULE_KEYS
        if isinstance(algo_kwargs.get(k), str) and algo_kwargs[k].startswith("lin_")
    }
    if not lin:
        return  # rl_zoo3.exp_manager imports optuna and registers rl-zoo's envs: only if needed
    from rl_zoo3.exp_manager import ExperimentManager

    for key, text in lin.items():
        try:
            algo_kwargs.update(ExperimentManager._preprocess_schedules({key: text}))
        except ValueError:
            raise UsageError(f"hyperparameter {key!r}: bad schedule {text!r}") from None


def _action_noise(hp: Mapping[str, Any], algo_kwargs: Mapping[str, Any], act_dim: int):
    """The action noise of ``noise_type``/``noise_std`` (None without ``noise_type``)."""
    noise_type = hp.get("noise_type")
    if noise_type is None:
        return None
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    if "action_noise" in algo_kwargs:
        raise UsageError("give either noise_type/noise_std or action_noise, not both")
    std = np.broadcast_to(np.asarray(_number(hp.get("noise_std", 0.1)), float), (act_dim,))
    kinds = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
    if noise_type not in kinds:
        raise UsageError(f"noise_type {noise_type!r} is unknown; valid: {', '.join(kinds)}")
    return kinds[noise_type](np.zeros(act_dim), std.copy())


def _normalization(hp: Mapping[str, Any], algo_kwargs: Mapping[str, Any]) -> tuple[bool, dict]:
    """``normalize`` (a bool, ``"true"``, a mapping or its string) and ``normalize_kwargs``."""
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
    return bool(norm), norm_kwargs


def _sizes(hp: Mapping[str, Any]) -> tuple[int | None, int | None]:
    n_timesteps, n_envs = hp.get("n_timesteps"), hp.get("n_envs")
    try:
        n_timesteps = None if n_timesteps is None else int(float(n_timesteps))
        n_envs = None if n_envs is None else int(n_envs)
    except (TypeError, ValueError):
        raise UsageError("n_timesteps and n_envs must be integers") from None
    return n_timesteps, n_envs


def resolve_hyperparams(algo: str, cls: type, hp: Mapping[str, Any], act_dim: int) -> dict:
    """Split an rl-zoo entry into the constructor's kwargs and the command's own settings.

    Returns ``{"policy", "algo_kwargs", "n_timesteps", "n_envs", "normalize",
    "normalize_kwargs", "env_kwargs"}``. An unknown key raises :class:`UsageError` naming it
    and the algorithm, checked against ``inspect.signature(cls.__init__)``.
    """
    _refuse_unsupported(hp)
    algo_kwargs = _constructor_kwargs(cls, hp)
    policy = _policy(algo, cls, hp)
    if "policy_kwargs" in algo_kwargs:
        policy_cls = cls.policy_aliases[policy]
        algo_kwargs["policy_kwargs"] = _policy_kwargs(policy_cls, algo_kwargs["policy_kwargs"])
    for key in ("replay_buffer_kwargs", "rollout_buffer_kwargs"):
        if key in algo_kwargs:
            algo_kwargs[key] = _as_mapping(key, algo_kwargs[key])
    _schedules(algo_kwargs)
    _check_numbers(cls, algo_kwargs)
    if isinstance(algo_kwargs.get("train_freq"), list):  # as rl-zoo
        algo_kwargs["train_freq"] = tuple(algo_kwargs["train_freq"])
    noise = _action_noise(hp, algo_kwargs, act_dim)
    if noise is not None:
        algo_kwargs["action_noise"] = noise
    normalize, normalize_kwargs = _normalization(hp, algo_kwargs)
    n_timesteps, n_envs = _sizes(hp)
    return {
        "policy": policy,
        "algo_kwargs": algo_kwargs,
        "n_timesteps": n_timesteps,
        "n_envs": n_envs,
        "normalize": normalize,
        "normalize_kwargs": normalize_kwargs,
        "env_kwargs": _as_mapping("env_kwargs", hp.get("env_kwargs")),
    }
