"""Named controller configurations: a shipped controller name with its gains, e.g.
``CCCANTSMC-tuned`` (CCCANTSMC with the gains ``train/tune_cccantsmc.py`` found).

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

__all__ = ["NAMED_CONTROLLER_FILES", "named_controllers", "resolve_named"]

REPO_ROOT = Path(__file__).resolve().parents[3]
#: Shipped controller configurations (the repository's ``agents/`` folder).
NAMED_CONTROLLER_FILES = (REPO_ROOT / "agents" / "cccantsmc_tuned.yaml",)


def named_controllers() -> dict[str, tuple[str, dict[str, Any]]]:
    """Shipped named controller configurations: name -> (controller, params).

    ``CCCANTSMC-tuned`` (``agents/cccantsmc_tuned.yaml``, written by
    ``train/tune_cccantsmc.py``) is CCCANTSMC with the gains of the Optuna search. A file that
    is missing is skipped; one that is not a mapping with a ``name`` raises ValueError.
    """
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for f in NAMED_CONTROLLER_FILES:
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


def resolve_named(name: str, params: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """``(controller, params)`` for a named configuration (its params, then ``params`` on
    top), or ``(name, params)`` unchanged for any other name."""
    named = named_controllers()
    if name not in named:
        return name, dict(params)
    controller, shipped = named[name]
    return controller, {**shipped, **dict(params)}
