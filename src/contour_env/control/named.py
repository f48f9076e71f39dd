"""Named controller configurations: a shipped controller name with its gains, e.g.
``CCCANTSMC-tuned`` (CCCANTSMC with the gains ``train/tune_cccantsmc.py`` found).

Tuned gains belong to the suite they were tuned on (:data:`NAMED_CONTROLLER_FILES_BY_SUITE`):
suite v1's ``CCCANTSMC-tuned`` is ``agents/cccantsmc_tuned.yaml``; suite v2's
``CCCANTSMC-tuned`` and ``PID-tuned`` are ``agents/v2/cccantsmc_tuned.yaml`` and
``agents/v2/pid_tuned.yaml``. :func:`named_controllers` reads the files of one suite (default:
the default suite, v2); the leaderboard passes the suite it scores. A name given to
:func:`~contour_env.control.laws.make_controller` (so the env's ``controller="CCCANTSMC-tuned"``)
resolves with the default suite's file; pass the gains as ``controller_kwargs`` to use another.

Each configuration is a YAML file with ``name``, ``controller`` (a name of
:data:`contour_env.control.laws.CONTROLLERS`) and ``params`` (its keyword arguments).
:func:`contour_env.control.laws.make_controller` accepts these names wherever it accepts a
controller name, so the env (``controller="CCCANTSMC-tuned"``), the leaderboard and training all
resolve a name the same way: the file's params, overridden key by key by explicit ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "NAMED_CONTROLLER_FILES",
    "NAMED_CONTROLLER_FILES_BY_SUITE",
    "TUNABLE",
    "named_controllers",
    "resolve_named",
    "tuned_file",
]

REPO_ROOT = Path(__file__).resolve().parents[3]
#: The laws ``train/tune.py`` tunes; ``<LAW>-tuned`` is the name of the result.
TUNABLE = ("CCCANTSMC", "PID")
#: Where each suite version's tuned files live.
_TUNED_DIRS = {1: REPO_ROOT / "agents", 2: REPO_ROOT / "agents" / "v2"}


def tuned_file(controller: str, suite: int) -> Path:
    """The tuned configuration file of ``controller`` for suite version ``suite``."""
    if suite not in _TUNED_DIRS:
        raise ValueError(f"suite {suite!r}: tuned files exist for versions {sorted(_TUNED_DIRS)}")
    return _TUNED_DIRS[suite] / f"{controller.lower()}_tuned.yaml"


#: Shipped controller configurations per suite version (a missing file is skipped; suite v1 has
#: no PID-tuned).
NAMED_CONTROLLER_FILES_BY_SUITE = {
    1: (tuned_file("CCCANTSMC", 1),),
    2: tuple(tuned_file(c, 2) for c in TUNABLE),
}
#: The default suite's (v2's) files, ``CCCANTSMC-tuned`` first.
NAMED_CONTROLLER_FILES = NAMED_CONTROLLER_FILES_BY_SUITE[2]


def _version(suite: int | str | None) -> int:
    from contour_env.model.scenarios import get_suite

    return get_suite(suite).version


def named_controllers(suite: int | str | None = None) -> dict[str, tuple[str, dict[str, Any]]]:
    """Shipped named configurations of suite ``suite`` (a version, as
    :func:`~contour_env.model.scenarios.get_suite` takes; None: the default suite, v2):
    name -> (controller, params).

    ``CCCANTSMC-tuned`` and ``PID-tuned`` (``agents/v2/*_tuned.yaml`` for v2,
    ``agents/cccantsmc_tuned.yaml`` for v1; written by ``train/tune.py``) are the law with the
    gains of the Optuna search on that suite's train split. A file that is missing is skipped;
    one that is not a mapping with a ``name`` raises ValueError.
    """
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for f in NAMED_CONTROLLER_FILES_BY_SUITE[_version(suite)]:
        if not f.is_file():
            continue
        try:
            cfg = yaml.safe_load(f.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"named controller file {str(f)!r} is not valid YAML: {exc}") from None
        params = cfg.get("params") if isinstance(cfg, dict) else None
        if not (isinstance(cfg, dict) and cfg.get("name") and isinstance(params or {}, dict)):
            raise ValueError(
                f"named controller file {str(f)!r}: expected a mapping with name, controller "
                "and params"
            )
        out[str(cfg["name"])] = (str(cfg.get("controller", "CCCANTSMC")), dict(params or {}))
    return out


def resolve_named(
    name: str, params: dict[str, Any], suite: int | str | None = None
) -> tuple[str, dict[str, Any]]:
    """``(controller, params)`` for a named configuration of suite ``suite`` (default v2; its
    params, then ``params`` on top), or ``(name, params)`` unchanged for any other name."""
    named = named_controllers(suite)
    if name not in named:
        return name, dict(params)
    controller, shipped = named[name]
    return controller, {**shipped, **dict(params)}
