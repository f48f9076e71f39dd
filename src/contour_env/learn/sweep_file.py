"""The sweep file of :mod:`contour_env.learn.sweep`: reading it and checking every entry.

:func:`load_sweep` turns a sweep file (YAML; the schema is in :mod:`contour_env.learn.sweep`'s
docstring and ``train/sweep_example.yaml``) into a :class:`Sweep`; a bad entry raises
:class:`~contour_env.learn.training.UsageError` naming it.
"""

from __future__ import annotations

import argparse
import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from contour_env.learn import yamltext
from contour_env.learn.training import UsageError

__all__ = ["DISTRIBUTIONS", "Sweep", "load_sweep"]

DISTRIBUTIONS = ("uniform", "loguniform", "randint", "choice")
_TOP_KEYS = {
    "name",
    "algo",
    "mode",
    "seeds",
    "budget",
    "options",
    "env_kwargs",
    "hyperparams",
    "space",
    "search",
    "pruning",
    "resources",
}
#: train.py options a sweep sets itself.
_OWN_OPTIONS = {"algo", "mode", "seed", "seeds", "out", "name", "force", "export", "resume"}


def _is_distribution(v: Any) -> bool:
    return isinstance(v, Mapping) and len(v) == 1 and next(iter(v)) in DISTRIBUTIONS


def _integer(v: Any) -> bool:
    """An integer; YAML's true and false are not numbers here."""
    return isinstance(v, int) and not isinstance(v, bool)


def _number(v: Any) -> bool:
    """A finite int or float (not a bool, not .nan or .inf)."""
    return (_integer(v) or isinstance(v, float)) and math.isfinite(v)


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file (schema: :mod:`contour_env.learn.sweep`'s docstring)."""

    name: str
    seeds: list[int]
    minutes: float | None
    timesteps: int | None
    options: dict[str, Any]
    env_kwargs: dict[str, Any]
    hyperparams: dict[str, Any]
    space: dict[str, Any]  # algo and mode included
    samples: int = 1
    search_seed: int = 0
    pruning: dict[str, Any] | None = None
    cpus_per_trial: float = 1.0
    max_concurrent: int | None = None
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def optuna(self) -> bool:
        """Whether the space has a distribution (then Optuna samples it)."""
        return any(_is_distribution(v) for v in self.space.values())


def _mapping(doc: Mapping, key: str, where: str) -> dict:
    v = doc.get(key) or {}
    if not isinstance(v, Mapping):
        raise UsageError(f"{where}: {key} must be a mapping, got {v!r}")
    return dict(v)


def _check_space(space: Mapping[str, Any], where: str) -> None:
    for key, v in space.items():
        head, _, tail = str(key).partition(".")
        if head in ("hyperparams", "env_kwargs"):
            if not tail:
                raise UsageError(f"{where}: space key {key!r} names no {head} entry")
        elif head.replace("-", "_") in _OWN_OPTIONS - {"algo", "mode"}:
            raise UsageError(f"{where}: space key {key!r} is set by the sweep itself")
        if _is_distribution(v):
            kind, args = next(iter(v.items()))
            ok = isinstance(args, list) and (
                (kind == "choice" and len(args) >= 1) or (kind != "choice" and len(args) == 2)
            )
            if not ok:
                raise UsageError(
                    f"{where}: space {key}: {kind} expects "
                    + ("a list of values" if kind == "choice" else "[low, high]")
                    + f", got {args!r}"
                )
            if kind == "choice":
                _check_distinct(args, f"{where}: space {key}: choice", "choices")
            if kind == "randint" and not (all(map(_integer, args)) and args[0] < args[1]):
                raise UsageError(
                    f"{where}: space {key}: randint needs integers low < high (high excluded), "
                    f"got {args!r}"
                )
            if kind == "uniform" and not (all(map(_number, args)) and args[0] <= args[1]):
                raise UsageError(
                    f"{where}: space {key}: uniform needs finite numbers low <= high, got {args!r}"
                )
            if kind == "loguniform" and not (all(map(_number, args)) and 0 < args[0] < args[1]):
                raise UsageError(
                    f"{where}: space {key}: loguniform needs 0 < low < high (finite numbers), "
                    f"got {args!r}"
                )
        elif not isinstance(v, list) or not v:
            raise UsageError(
                f"{where}: space {key} must be a non-empty list (grid) or one of "
                f"{{{', '.join(DISTRIBUTIONS)}: ...}} (Optuna), got {v!r}"
            )
        else:
            _check_distinct(v, f"{where}: space {key}", "grid values")
        if head not in ("hyperparams", "env_kwargs", "algo", "mode"):
            values = v if not _is_distribution(v) else next(iter(v.values()))
            if _is_distribution(v) and next(iter(v)) != "choice":
                values = values[:1]  # numbers: checked as such above
            for x in values:
                _check_option(str(key), x, f"{where}: space")


def _same(a: Any, b: Any) -> bool:
    """Equal values (1.0e-3 and 0.001 alike); true and 1 are not the same value here."""
    return isinstance(a, bool) == isinstance(b, bool) and a == b


def _check_distinct(values: list, what: str, plural: str) -> None:
    """No value twice in a grid list or a choice list: two trials would share one run folder."""
    for i, a in enumerate(values):
        if any(_same(a, b) for b in values[:i]):
            raise UsageError(
                f"{what} lists {a!r} twice ({plural} compare as YAML reads them: 1.0e-3 is "
                "0.001): the two trials would share one run folder"
            )


def _train_actions() -> dict[str, argparse.Action]:
    """train.py's options by dest (its parser's actions)."""
    from contour_env.learn.settings import build_parser

    return {a.dest: a for a in build_parser()._actions if a.dest != "help"}


def _word(v: bool) -> str:
    return "on" if v else "off"


def _check_option(key: str, v: Any, where: str) -> None:
    """One train.py option of the sweep file (``options.KEY`` or a searched ``KEY``) and its
    value: a known option, not one the sweep sets, a bool only for train.py's on/off flags,
    never null, a list only where the option takes several values."""
    key = key.replace("-", "_")
    if key in ("hyperparams", "env_kwargs"):
        raise UsageError(
            f"{where}: give {key} as the sweep file's top-level {key}: mapping (searched: "
            f"space {key}.KEY), not as a train.py option: beside the top-level one it would "
            "be lost"
        )
    actions = _train_actions()
    if key not in actions:
        known = sorted(set(actions) - _OWN_OPTIONS - {"max_minutes", "timesteps"})
        near = difflib.get_close_matches(key, known, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise UsageError(f"{where}: unknown train.py option {key!r}{hint}")
    act = actions[key]
    flag = "--" + key.replace("_", "-")
    onoff = isinstance(act, (argparse._StoreTrueAction, argparse.BooleanOptionalAction))
    if onoff:
        if not isinstance(v, bool):
            raise UsageError(
                f"{where}: {key} is an on/off flag ({flag}): give true or false, got {v!r}"
            )
        return
    from contour_env.learn.settings import OPTION_CHOICES

    choices = OPTION_CHOICES.get(key)
    wants = (
        f"one of {', '.join(choices)}"
        if choices
        else {int: "an integer", float: "a number"}.get(act.type, "a value")
    )
    if act.nargs in ("+", "*"):
        wants = f"a list of {wants.removeprefix('a ').removeprefix('an ')}s"
    if v is None:
        raise UsageError(
            f"{where}: {key} is null (no value): train.py's {flag} takes {wants}; leave the "
            f"key out for its default ({act.default!r})"
        )
    if isinstance(v, bool):
        onoff_word = choices is not None and {"on", "off"} <= set(choices)
        raise UsageError(
            f"{where}: {key} {v!r} is a YAML boolean (unquoted on/off/yes/no/true/false), but "
            f"train.py's {flag} takes {wants}"
            + (f" (quote it: {_word(v)!r})" if onoff_word else "")
        )
    if isinstance(v, Mapping):
        raise UsageError(f"{where}: {key}: train.py's {flag} takes {wants}, got a mapping {v!r}")
    if isinstance(v, list) and act.nargs not in ("+", "*"):
        raise UsageError(
            f"{where}: {key} takes one value (train.py's {flag}), got the list {v!r} (a grid "
            "goes under space:)"
        )
    if isinstance(v, list):
        bad = [x for x in v if x is None or isinstance(x, (bool, list, Mapping))]
        if bad:
            raise UsageError(f"{where}: {key}: train.py's {flag} takes {wants}, got {bad[0]!r}")


def _read_doc(path: Path) -> dict:
    where = str(path)
    try:
        doc = yamltext.load(path.read_text())
    except OSError as exc:
        raise UsageError(f"sweep file {where!r}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise UsageError(f"sweep file {where!r} is not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, Mapping):
        raise UsageError(f"{where}: a sweep file is a mapping, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise UsageError(
            f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(sorted(_TOP_KEYS))}"
        )
    if "algo" not in doc:
        raise UsageError(f"{where}: algo is required (ppo, sac, td3, or a list of them)")
    return dict(doc)


def _seeds(doc: Mapping, where: str) -> list[int]:
    seeds = doc.get("seeds", [0])
    seeds = [seeds] if isinstance(seeds, int) else seeds
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
        or len(set(seeds)) != len(seeds)
    ):
        raise UsageError(f"{where}: seeds must be a list of distinct integers, got {seeds!r}")
    return list(seeds)


def _budget(doc: Mapping, where: str) -> tuple[float | None, int | None]:
    budget = _mapping(doc, "budget", where)
    bad = sorted(set(budget) - {"minutes", "timesteps"})
    if bad:
        raise UsageError(f"{where}: budget: unknown key {bad[0]!r}; valid: minutes, timesteps")
    minutes, timesteps = budget.get("minutes"), budget.get("timesteps")
    if minutes is not None and not (_number(minutes) and minutes > 0):
        raise UsageError(f"{where}: budget minutes must be > 0 and finite, got {minutes!r}")
    if timesteps is not None and not (_integer(timesteps) and timesteps > 0):
        raise UsageError(f"{where}: budget timesteps must be an integer > 0, got {timesteps!r}")
    return (float(minutes) if minutes is not None else None), timesteps


def _options(doc: Mapping, path: Path) -> dict[str, Any]:
    where = str(path)
    options = {str(k).replace("-", "_"): v for k, v in _mapping(doc, "options", where).items()}
    own = sorted(set(options) & (_OWN_OPTIONS | {"max_minutes", "timesteps"}))
    if own:
        raise UsageError(
            f"{where}: options: {own[0]!r} is set by the sweep (algo, mode, seeds, budget, "
            "its own folders)"
        )
    for key, v in options.items():
        _check_option(key, v, f"{where}: options")
    # Paths are read by trial processes, whose working folder differs.
    if options.get("conf_file"):
        options["conf_file"] = str((path.parent / options["conf_file"]).resolve())
    return options


def _space(doc: Mapping, where: str) -> dict[str, Any]:
    space = _mapping(doc, "space", where)
    for key in ("algo", "mode"):
        if key in space:
            raise UsageError(f"{where}: give {key} at the top level (a list is a grid)")
    top = {}
    for key in ("algo", "mode"):
        v = doc.get(key, "residual" if key == "mode" else None)
        top[key] = v if isinstance(v, list) else [v]
    space = {**top, **space}
    _check_space(space, where)
    return space


def _may_be_zero(values: Any) -> bool:
    """Whether a space entry (a grid list or an Optuna distribution) can give 0 or less, a
    number given as text ("0", as train.py's command line would read it) included."""
    if _is_distribution(values):
        kind, args = next(iter(values.items()))
        values = args if kind == "choice" else args[:1]

    def number(v: Any) -> float | None:
        if isinstance(v, str):
            try:
                return float(v)
            except ValueError:
                return None
        return float(v) if _number(v) else None

    return any((x := number(v)) is not None and x <= 0 for v in values)


def _pruning(doc: Mapping, where: str) -> dict[str, Any] | None:
    pruning = doc.get("pruning")
    if pruning is None or pruning is False:
        return None
    if not isinstance(pruning, Mapping):
        raise UsageError(f"{where}: pruning must be a mapping or false, got {pruning!r}")
    pruning = {"grace_period": 10_000, "reduction_factor": 2, **pruning}
    bad = sorted(set(pruning) - {"grace_period", "reduction_factor"})
    if bad:
        raise UsageError(
            f"{where}: pruning: unknown key {bad[0]!r}; valid: grace_period, reduction_factor"
        )
    gp = pruning["grace_period"]
    if not (_integer(gp) and gp > 0):
        raise UsageError(
            f"{where}: pruning grace_period must be an integer > 0 (env steps), got {gp!r}"
        )
    rf = pruning["reduction_factor"]
    if not (_number(rf) and rf > 1):
        raise UsageError(f"{where}: pruning reduction_factor must be > 1 and finite, got {rf!r}")
    return pruning


def _resources(doc: Mapping, where: str) -> tuple[float, int | None]:
    res = _mapping(doc, "resources", where)
    bad = sorted(set(res) - {"cpus_per_trial", "max_concurrent"})
    if bad:
        raise UsageError(
            f"{where}: resources: unknown key {bad[0]!r}; valid: cpus_per_trial, max_concurrent"
        )
    cpus = res.get("cpus_per_trial", 1)
    if not (_number(cpus) and cpus > 0):
        raise UsageError(f"{where}: resources cpus_per_trial must be > 0 and finite, got {cpus!r}")
    conc = res.get("max_concurrent")
    if conc is not None and not (_integer(conc) and conc >= 1):
        raise UsageError(f"{where}: resources max_concurrent must be an integer >= 1, got {conc!r}")
    return float(cpus), conc


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; a bad entry raises UsageError naming it."""
    path = Path(path)
    where = str(path)
    doc = _read_doc(path)
    name = doc.get("name") or path.stem
    if str(name) in (".", "..") or not re.fullmatch(r"[A-Za-z0-9_.+-]+", str(name)):
        raise UsageError(
            f"{where}: name {name!r}: use letters, digits and _ . + - only (not . or ..)"
        )
    minutes, timesteps = _budget(doc, where)
    search = _mapping(doc, "search", where)
    bad = sorted(set(search) - {"samples", "seed"})
    if bad:
        raise UsageError(f"{where}: search: unknown key {bad[0]!r}; valid: samples, seed")
    samples = search.get("samples", 1)
    if not (_integer(samples) and samples >= 1):
        raise UsageError(f"{where}: search samples must be an integer >= 1, got {samples!r}")
    seed = search.get("seed", 0)
    if not (_integer(seed) and 0 <= seed <= 2**32 - 1):
        raise UsageError(f"{where}: search seed must be an integer in [0, 2**32 - 1], got {seed!r}")
    cpus, conc = _resources(doc, where)
    space = _space(doc, where)
    options = _options(doc, path)
    if search and not any(_is_distribution(v) for v in space.values()):
        raise UsageError(
            f"{where}: search ({', '.join(sorted(search))}) is for Optuna, but this space is a "
            "grid (lists only, every configuration runs): remove search, or give a "
            "distribution in space"
        )
    pruning = _pruning(doc, where)
    validations = (("eval_freq", "only before and after training"), ("eval_seeds", "none"))
    for key, what in validations if pruning else ():
        if key in options and _may_be_zero([options[key]]):
            raise UsageError(
                f"{where}: pruning needs validations during training, but options {key} is "
                f"{options[key]!r} (validations: {what}), so ASHA would never see a result to "
                f"prune by: set {key} > 0 or remove pruning"
            )
        for spelled in (key, key.replace("_", "-")):
            if spelled in space and _may_be_zero(space[spelled]):
                raise UsageError(
                    f"{where}: pruning needs validations during training, but space {spelled} "
                    f"{space[spelled]!r} can give 0 (validations: {what}), and ASHA would never "
                    f"see such a trial's result: keep its values > 0 or remove pruning"
                )
    return Sweep(
        name=str(name),
        seeds=_seeds(doc, where),
        minutes=minutes,
        timesteps=timesteps,
        options=options,
        env_kwargs=_mapping(doc, "env_kwargs", where),
        hyperparams=_mapping(doc, "hyperparams", where),
        space=space,
        samples=samples,
        search_seed=seed,
        pruning=pruning,
        cpus_per_trial=cpus,
        max_concurrent=conc,
        source=str(path.resolve()),
        raw=doc,
    )
