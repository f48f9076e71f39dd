"""Specs and ranges: the validation helpers, the per-episode draws and the spec base class.

A *spec* is a frozen, serialisable dataclass of plain floats and tuples (``to_dict`` /
``from_dict``; :func:`spec_from_dict` dispatches on the ``"type"`` key over every spec class of
:mod:`contour_env.model.world`).

Ranges
------
* A *Range* is a fixed value ``x`` or a ``(lo, hi)`` pair, drawn uniformly in ``[lo, hi]``.
  ``(x, x)`` is stored as ``x``.
* A *JointRange* (per-joint or per-link fields) is a Range applied to each joint, each joint
  drawn independently, or a pair of Ranges, one per joint, written so that at least one member
  is a pair: ``((0.1, 0.2), 0.5)``; distinct fixed values are ``((2.0, 2.0), (1.0, 1.0))`` or
  :func:`per_joint` ``(2.0, 1.0)``. A plain ``(a, b)`` of two numbers is ALWAYS a range.
* Draw layout: every Range slot consumes exactly one ``Generator.random()`` per episode, fixed
  value or not, in field order (joint 1 before joint 2), so making one field random never shifts
  the draws of another. Validation happens in ``__post_init__`` and raises ``ValueError`` with
  one line naming the parameter, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

__all__ = ["Range", "JointRange", "per_joint", "spec_from_dict"]

Range = float | tuple[float, float]
JointRange = Range | tuple[Range, Range]

# ===================================================================== validation helpers


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def _is_pair(x: Any) -> bool:
    return isinstance(x, (tuple, list, np.ndarray)) and len(x) == 2


@dataclass(frozen=True)
class _Bounds:
    lo: float = -math.inf
    lo_open: bool = False
    hi: float = math.inf
    hi_open: bool = False
    inf_ok: bool = False  # a fixed value may be +inf (e.g. "no torque limit")

    def ok(self, x: float, allow_inf: bool = True) -> bool:
        if math.isnan(x):
            return False
        if math.isinf(x):
            return allow_inf and self.inf_ok and x > 0
        lo_ok = x > self.lo if self.lo_open else x >= self.lo
        hi_ok = x < self.hi if self.hi_open else x <= self.hi
        return lo_ok and hi_ok

    def ok_array(self, a: np.ndarray) -> bool:
        lo_ok = a > self.lo if self.lo_open else a >= self.lo
        hi_ok = a < self.hi if self.hi_open else a <= self.hi
        fin = np.isfinite(a) | (np.isposinf(a) if self.inf_ok else False)
        return bool(np.all(fin & lo_ok & hi_ok))

    def text(self, allow_inf: bool = True) -> str:
        if math.isfinite(self.lo) and math.isfinite(self.hi):
            s = (
                f"a number in {'(' if self.lo_open else '['}{self.lo:g}, "
                f"{self.hi:g}{')' if self.hi_open else ']'}"
            )
        elif math.isfinite(self.lo):
            s = f"a finite number {'>' if self.lo_open else '>='} {self.lo:g}"
        else:
            s = "a finite number"
        if allow_inf and self.inf_ok:
            s += " or inf"
        return s


_ANY = _Bounds()
_NONNEG = _Bounds(lo=0.0)
_POS = _Bounds(lo=0.0, lo_open=True)
_POS_OR_INF = _Bounds(lo=0.0, lo_open=True, inf_ok=True)
_UNIT_OC = _Bounds(lo=0.0, lo_open=True, hi=1.0)  # (0, 1]
_UNIT_CO = _Bounds(lo=0.0, hi=1.0, hi_open=True)  # [0, 1)


def _norm_range(owner: str, name: str, value: Any, b: _Bounds) -> Range:
    where = f"{owner}.{name}"
    if _is_num(value):
        x = float(value)
        if not b.ok(x):
            raise ValueError(f"{where}: expected {b.text()}, got {value!r}")
        return x
    if _is_pair(value) and all(_is_num(v) for v in value):
        lo, hi = float(value[0]), float(value[1])
        for v in (lo, hi):
            if not b.ok(v, allow_inf=False):
                raise ValueError(
                    f"{where}: range bounds must each be {b.text(allow_inf=False)}, "
                    f"got {(lo, hi)!r}"
                )
        if lo > hi:
            raise ValueError(f"{where}: range (lo, hi) needs lo <= hi, got {(lo, hi)!r}")
        return lo if lo == hi else (lo, hi)
    raise ValueError(f"{where}: expected {b.text()} or a (lo, hi) range, got {value!r}")


def _lohi(r: Range) -> tuple[float, float]:
    return (r, r) if _is_num(r) else (r[0], r[1])


def _norm_joint(owner: str, name: str, value: Any, b: _Bounds) -> JointRange:
    if _is_num(value) or (_is_pair(value) and all(_is_num(v) for v in value)):
        return _norm_range(owner, name, value, b)
    if _is_pair(value):
        rs = [_norm_range(owner, f"{name}[{j}]", v, b) for j, v in enumerate(value)]
        if rs[0] == rs[1]:
            return rs[0]
        return (_lohi(rs[0]), _lohi(rs[1]))
    raise ValueError(
        f"{owner}.{name}: expected {b.text()}, a (lo, hi) range, or one of these per joint, "
        f"got {value!r}"
    )


def _joint_lohi(jr: JointRange) -> tuple[tuple[float, float], tuple[float, float]]:
    if _is_num(jr) or all(_is_num(v) for v in jr):
        p = _lohi(jr)
        return p, p
    return _lohi(jr[0]), _lohi(jr[1])


def _norm_int_range(owner: str, name: str, value: Any, lo_min: int) -> int | tuple[int, int]:
    where = f"{owner}.{name}"

    def is_int(v: Any) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))

    if is_int(value):
        if value < lo_min:
            raise ValueError(f"{where}: expected an integer >= {lo_min}, got {value!r}")
        return int(value)
    if _is_pair(value) and all(is_int(v) for v in value):
        lo, hi = int(value[0]), int(value[1])
        if lo < lo_min or hi < lo_min:
            raise ValueError(
                f"{where}: range bounds must each be an integer >= {lo_min}, got {(lo, hi)!r}"
            )
        if lo > hi:
            raise ValueError(f"{where}: range (lo, hi) needs lo <= hi, got {(lo, hi)!r}")
        return lo if lo == hi else (lo, hi)
    raise ValueError(
        f"{where}: expected an integer >= {lo_min} or an integer (lo, hi) range, got {value!r}"
    )


def _norm_mask(owner: str, value: Any) -> tuple[bool, bool]:
    if (
        _is_pair(value)
        and all(isinstance(v, (bool, np.bool_)) for v in value)
        and any(bool(v) for v in value)
    ):
        return (bool(value[0]), bool(value[1]))
    raise ValueError(
        f"{owner}.joints: expected two booleans (joint 1, joint 2) with at least one True, "
        f"got {value!r}"
    )


def per_joint(joint1: Range, joint2: Range) -> JointRange:
    """A JointRange with one Range per joint, e.g. ``per_joint(2.0, (0.5, 1.0))``."""
    r1 = _norm_range("per_joint", "joint1", joint1, _ANY)
    r2 = _norm_range("per_joint", "joint2", joint2, _ANY)
    return (_lohi(r1), _lohi(r2))


class _Draws:
    """Per-episode uniform draws: each call draws one number from EVERY episode's generator."""

    def __init__(self, gens: Sequence[np.random.Generator], owner: str) -> None:
        if isinstance(gens, (Mapping, np.random.Generator)) or not isinstance(gens, Sequence):
            raise ValueError(
                f"{owner}.sample: gens must be a list of numpy Generators, one per episode "
                f"(e.g. [g['fault'] for g in batch_generators(seeds)]), got {type(gens).__name__}"
            )
        if len(gens) == 0:
            raise ValueError(f"{owner}.sample: gens must hold at least one Generator, got none")
        for g in gens:
            if not isinstance(g, np.random.Generator):
                raise ValueError(
                    f"{owner}.sample: every element of gens must be a numpy Generator, "
                    f"got {type(g).__name__}"
                )
        self.gens = list(gens)
        self.n = len(self.gens)

    def uniform(self) -> np.ndarray:
        return np.fromiter((g.random() for g in self.gens), dtype=float, count=self.n)

    def scalar(self, r: Range) -> np.ndarray:
        lo, hi = _lohi(r)
        u = self.uniform()
        return np.full(self.n, lo) if lo == hi else lo + (hi - lo) * u

    def joint(self, jr: JointRange) -> np.ndarray:
        out = np.empty((self.n, 2))
        for j, (lo, hi) in enumerate(_joint_lohi(jr)):
            u = self.uniform()
            out[:, j] = lo if lo == hi else lo + (hi - lo) * u
        return out

    def integer(self, r: int | tuple[int, int]) -> np.ndarray:
        lo, hi = (r, r) if isinstance(r, int) else r
        u = self.uniform()
        return np.minimum(lo + np.floor(u * (hi - lo + 1)).astype(np.int64), hi)

    def block(self, k: int) -> np.ndarray:
        return np.stack([g.random(k) for g in self.gens])


# ===================================================================== spec base


_REGISTRY: dict[str, type[_Spec]] = {}


def _plain(x: Any) -> Any:
    if isinstance(x, _Spec):
        return x.to_dict()
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)
    return x


def _tuplify(x: Any) -> Any:
    if isinstance(x, (list, tuple)):
        return tuple(_tuplify(v) for v in x)
    return x


class _Spec:
    """Base of all specs: registry by class name, ``to_dict`` / ``from_dict``."""

    _nested: ClassVar[dict[str, type]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if not cls.__name__.startswith("_"):
            _REGISTRY[cls.__name__] = cls

    def to_dict(self) -> dict[str, Any]:
        """Plain, YAML/JSON-friendly dict (lists for tuples) with a ``"type"`` key."""
        out: dict[str, Any] = {"type": type(self).__name__}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            out[f.name] = _plain(getattr(self, f.name))
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]):
        """Inverse of ``to_dict``; the ``"type"`` key is optional but must match if given."""
        if not isinstance(d, Mapping):
            raise ValueError(f"{cls.__name__}.from_dict: expected a mapping, got {d!r}")
        d = dict(d)
        typ = d.pop("type", cls.__name__)
        if typ != cls.__name__:
            raise ValueError(
                f"{cls.__name__}.from_dict: type must be {cls.__name__!r}, got {typ!r}"
            )
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(
                f"{cls.__name__}.from_dict: unknown field {unknown[0]!r}; expected one of "
                f"{sorted(names)}"
            )
        return cls(**{k: cls._field_from_plain(k, v) for k, v in d.items()})

    @classmethod
    def _field_from_plain(cls, name: str, value: Any) -> Any:
        return _tuplify(value)


def spec_from_dict(d: Mapping[str, Any]) -> _Spec:
    """Build any spec of :mod:`contour_env.model.world` from its ``to_dict`` form, dispatching
    on ``"type"``."""
    if not isinstance(d, Mapping) or "type" not in d:
        raise ValueError(f"spec_from_dict: expected a mapping with a 'type' key, got {d!r}")
    typ = d["type"]
    if typ not in _REGISTRY:
        raise ValueError(
            f"spec_from_dict: unknown type {typ!r}; expected one of {sorted(_REGISTRY)}"
        )
    return _REGISTRY[typ].from_dict(d)


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _batch_array(
    name: str, a: Any, n: int | None, shape: tuple[int, ...], b: _Bounds = _ANY
) -> np.ndarray:
    """``a`` as a fresh float array of shape (n, *shape), broadcasting, every element within
    ``b``; n is taken from ``a`` if None."""
    arr = np.array(a, dtype=float)
    if n is None:
        if arr.ndim <= len(shape):
            raise ValueError(
                f"{name}: cannot tell the batch size from shape {arr.shape}; "
                f"expected shape (N, {', '.join(map(str, shape))})"
            )
        n = arr.shape[0]
    try:
        arr = np.broadcast_to(arr, (n, *shape)).copy()
    except ValueError:
        raise ValueError(
            f"{name}: expected shape {(n, *shape)} or one that broadcasts to it, got {arr.shape}"
        ) from None
    if not b.ok_array(arr):
        raise ValueError(f"{name}: expected elements each {b.text()}, got {arr.tolist()!r}")
    return arr
