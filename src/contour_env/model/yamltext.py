"""YAML that people write by hand (scenario and suite files, ``--env-kwargs key=value``,
``--hyperparams``, hyperparameter and sweep files), read as ``yaml.safe_load`` reads it but for
two things:

* a number in exponent notation without a dot, such as ``1e-3`` or ``5e2``, is a float, as in
  YAML 1.2 and Python. PyYAML follows YAML 1.1, whose floats need a dot (``1.0e-3``), so it
  reads ``1e-3`` as the string ``'1e-3'``; a string is refused where a number goes, so
  ``dt: 1e-3`` or ``--env-kwargs max_contour_error_m=1e-3`` would fail;
* a mapping that gives a key twice is refused (``yaml.YAMLError``, one line naming the key and
  both lines) instead of keeping the last value silently. Keys merged in with ``<<`` may be
  given again, as YAML intends.

The files this project writes (``safe_dump``) are read with plain ``safe_load`` as before.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

__all__ = ["DuplicateKeyError", "load"]


class DuplicateKeyError(yaml.constructor.ConstructorError):
    """A mapping gives the same key twice; ``str()`` is one line."""

    def __str__(self) -> str:
        mark = self.problem_mark
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        return f"{self.problem}{where}"


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2's exponent floats, refusing duplicate keys."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, yaml.Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # unhashable: the base class says so
                    continue
                if first is not None:
                    raise DuplicateKeyError(
                        None,
                        None,
                        f"duplicate key {key!r}, first given on line {first.start_mark.line + 1}",
                        key_node.start_mark,
                    )
                seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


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
    """``yaml.safe_load(text)``, with ``1e-3`` a float and duplicate keys refused (see the module
    docstring); raises ``yaml.YAMLError`` as it does."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
