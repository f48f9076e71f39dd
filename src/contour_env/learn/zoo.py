"""Read an rl-baselines3-zoo run folder as an agent.

``python -m rl_zoo3.train --algo ppo --env ContourTracking-v0 --gym-packages contour_env
--env-kwargs ...`` writes, for its n-th run::

    logs/ppo/ContourTracking-v0_1/
        ContourTracking-v0.zip        the model (and best_model.zip with --eval-freq)
        ContourTracking-v0/
            args.yml                  the command line: algo, env, env_kwargs, seed, ...
            config.yml                the hyperparameters (normalize, frame_stack, ...)
            vecnormalize.pkl          only when the run normalised observations

Both YAML files are ``yaml.dump`` of an ``OrderedDict`` (the tag
``!!python/object/apply:collections.OrderedDict``); :func:`load_zoo_yaml` reads them with a
*safe* loader that knows that one tag and ``!!python/tuple`` and rejects every other Python
tag, so reading them runs no code. The model and ``vecnormalize.pkl`` are pickles like any SB3
file: scoring the run needs ``--trust-agent-code`` (or convert it once with
``python train/train.py --convert logs/ppo/ContourTracking-v0_1``, which writes the safe
format into that folder).

:func:`find_zoo_run` gives a :class:`ZooRun` for the run folder, its ``<env>.zip`` or its
``best_model.zip``; :meth:`ZooRun.config` is the ``config.yaml`` an agent folder would hold.
The env kwargs are ``args.yml``'s ``env_kwargs``; one that names no ``observe`` gets the env's
default (the run made its env with ``gym.make`` and the defaults of this version).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["ZooRun", "find_zoo_run", "load_zoo_yaml", "ZOO_ENV_ID"]

ZOO_ENV_ID = "ContourTracking-v0"
_ORDERED_DICT_TAG = "tag:yaml.org,2002:python/object/apply:collections.OrderedDict"
_TUPLE_TAG = "tag:yaml.org,2002:python/tuple"
#: Zoo hyperparameters that wrap the env in ways scoring does not reproduce.
_UNSUPPORTED_HYPERPARAMS = ("env_wrapper", "frame_stack", "callback")


class _ZooLoader(yaml.SafeLoader):
    """SafeLoader plus the two tags the zoo writes (OrderedDict, tuple); nothing else."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict:
    args = loader.construct_sequence(node, deep=True)  # [[[key, value], ...]]
    pairs = args[0] if args else []
    if len(args) > 1 or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
        raise yaml.constructor.ConstructorError(
            None, None, "an OrderedDict that is not a list of [key, value] pairs", node.start_mark
        )
    out = {}
    for k, v in pairs:
        try:
            out[k] = v
        except TypeError:  # a list or mapping as a key
            raise yaml.constructor.ConstructorError(
                None, None, f"an OrderedDict with the unhashable key {k!r}", node.start_mark
            ) from None
    return out


def _tuple(loader: yaml.SafeLoader, node: yaml.Node) -> tuple:
    return tuple(loader.construct_sequence(node, deep=True))


_ZooLoader.add_constructor(_ORDERED_DICT_TAG, _ordered_dict)
_ZooLoader.add_constructor(_TUPLE_TAG, _tuple)


def load_zoo_yaml(path: str | Path) -> Any:
    """A zoo ``args.yml`` / ``config.yml`` as plain data (OrderedDicts become dicts).

    Safe: any Python tag other than the zoo's OrderedDict and tuple raises ValueError (one
    line naming the file), as do invalid YAML and a file that is not UTF-8 text.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"zoo file {str(p)!r} is not UTF-8 text ({exc.reason} at byte "
                         f"{exc.start}); expected the YAML rl_zoo3 writes") from None  # fmt: skip
    try:
        return yaml.load(text, Loader=_ZooLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        msg = " ".join(str(exc).split())
        raise ValueError(f"zoo file {str(p)!r} is not plain zoo YAML: {msg}") from None


@dataclass(frozen=True)
class ZooRun:
    """One rl-baselines3-zoo run (see the module docstring).

    Attributes:
        folder: the run folder (``logs/<algo>/<env>_<n>``).
        model: the model zip scored (``<env>.zip``, else ``best_model.zip``, or the one named).
        params_dir: the folder with ``args.yml`` and ``config.yml`` (``<folder>/<env>``).
        algo: the algorithm, lower case (``args.yml``'s ``algo``).
        env_id: the env the run trained (``args.yml``'s ``env``).
        env_kwargs: the env's keyword arguments (``args.yml``'s ``env_kwargs``, ``observe``
            filled in with the env's default when missing).
        hyperparams: ``config.yml`` (empty when the file is missing).
        vecnormalize: ``<params_dir>/vecnormalize.pkl``, or None without one.
    """

    folder: Path
    model: Path
    params_dir: Path
    algo: str
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    hyperparams: dict[str, Any] = field(default_factory=dict)
    vecnormalize: Path | None = None

    @property
    def name(self) -> str:
        """``<algo>-<run folder>``, e.g. ``ppo-ContourTracking-v0_1``."""
        return f"{self.algo}-{self.folder.name}"

    def config(self) -> dict[str, Any]:
        """What ``config.yaml`` beside a ``model.zip`` holds: name, algo, env_kwargs."""
        return {"name": self.name, "algo": self.algo, "env_kwargs": dict(self.env_kwargs)}

    def files(self) -> list[Path]:
        """Every file scoring the run reads (for the provenance's sha256)."""
        names = [self.model, self.params_dir / "args.yml", self.params_dir / "config.yml"]
        if self.vecnormalize is not None:
            names.append(self.vecnormalize)
        return [f for f in names if f.is_file()]


def _layout(path: Path) -> tuple[Path, Path, Path] | None:
    """(run folder, model zip, params dir) if ``path`` has the zoo's layout, else None."""
    if path.is_dir():
        folder = path
        subs = sorted(d for d in folder.iterdir() if (d / "args.yml").is_file())
        for d in subs:
            for model in (folder / f"{d.name}.zip", folder / "best_model.zip"):
                if model.is_file():
                    return folder, model, d
        return None
    if path.suffix == ".zip" and path.is_file():
        folder = path.parent
        own = folder / path.stem
        if (own / "args.yml").is_file():
            return folder, path, own
        if path.name == "best_model.zip":
            subs = sorted(d for d in folder.iterdir() if (d / "args.yml").is_file())
            if len(subs) == 1:
                return folder, path, subs[0]
    return None


def find_zoo_run(path: str | Path) -> ZooRun | None:
    """The zoo run at ``path`` (its folder, ``<env>.zip`` or ``best_model.zip``), or None when
    ``path`` does not have the zoo's layout. A zoo run this env cannot score (another env,
    an env wrapper or frame stack, normalisation without its statistics, bad files) raises
    ValueError in one line."""
    found = _layout(Path(path))
    if found is None:
        return None
    folder, model, params = found
    where = str(params / "args.yml")
    args = load_zoo_yaml(params / "args.yml")
    if not isinstance(args, Mapping):
        raise ValueError(f"zoo file {where!r} is not a mapping of the run's arguments")
    if not args.get("env"):
        raise ValueError(f"zoo file {where!r} names no env (expected env: {ZOO_ENV_ID})")
    env_id = str(args["env"])
    if env_id.rpartition(":")[2] != ZOO_ENV_ID:
        raise ValueError(f"zoo run {str(folder)!r} trained env {env_id!r}, not {ZOO_ENV_ID!r}")
    algo = str(args.get("algo", "")).lower()
    if not algo:
        raise ValueError(f"zoo file {where!r} names no algo")
    env_kwargs = args.get("env_kwargs") or {}
    if not isinstance(env_kwargs, Mapping):
        raise ValueError(f"zoo file {where!r}: env_kwargs must be a mapping, got {env_kwargs!r}")
    env_kwargs = dict(env_kwargs)
    hyper: Any = {}
    if (params / "config.yml").is_file():
        hyper = load_zoo_yaml(params / "config.yml")
        if not isinstance(hyper, Mapping):
            raise ValueError(f"zoo file {str(params / 'config.yml')!r} is not a mapping")
    for key in _UNSUPPORTED_HYPERPARAMS:
        if hyper.get(key):
            raise ValueError(
                f"zoo run {str(folder)!r} uses {key} = {hyper[key]!r}, which scoring here does "
                "not apply; evaluate it with rl_zoo3.enjoy instead"
            )
    stats = params / "vecnormalize.pkl"
    if hyper.get("normalize") and not stats.is_file():
        raise ValueError(
            f"zoo run {str(folder)!r} normalised observations (config.yml normalize = "
            f"{hyper['normalize']!r}) but has no {str(stats)!r}"
        )
    from contour_env.envs.config import EnvConfig

    env_kwargs.setdefault("observe", EnvConfig.observe)  # the default it trained with
    return ZooRun(
        folder=folder,
        model=model,
        params_dir=params,
        algo=algo,
        env_id=env_id,
        env_kwargs=env_kwargs,
        hyperparams=dict(hyper),
        vecnormalize=stats if stats.is_file() else None,
    )
