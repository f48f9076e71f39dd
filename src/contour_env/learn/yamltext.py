"""YAML that people write by hand (``--env-kwargs key=value``, ``--hyperparams``, hyperparameter
and sweep files), read as ``yaml.safe_load`` reads it but for one thing: a number in exponent
notation without a dot, such as ``1e-3`` or ``5e2``, is a float, as in YAML 1.2 and Python.

PyYAML follows YAML 1.1, whose floats need a dot (``1.0e-3``), so it reads ``1e-3`` as the
string ``'1e-3'``; the env refuses a string where a number goes, so ``--env-kwargs
max_contour_error_m=1e-3`` would fail. The files this project writes (``safe_dump``) are read
with plain ``safe_load`` as before.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["load"]


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2's exponent floats."""


# PyYAML's own float pattern (YAML 1.1) with the dot made optional before an exponent.
_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def load(text: str) -> Any:
    """``yaml.safe_load(text)``, with ``1e-3`` a float (see the module docstring); raises
    ``yaml.YAMLError`` as it does."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
