"""What the world does to the arm: friction, disturbance torque, faults, model mismatch,
sensors and actuators.

Sign convention
---------------
Every force in this module is a generalised force ADDED to the applied joint torque::

    M(q) ddq + C(q, dq) dq + G(q) = tau + force(t, q, dq, tau)

so, against the paper's eq. 1 and 7 (``M ddq + B dq + G + F = tau - tau_d`` and ``... = tau + f``):

* friction returns ``-F(q, dq) = -(b dq + fc tanh(dq / v_eps))``: it opposes the motion;
* a disturbance returns ``-tau_d``;
* a fault returns ``+f = gamma(t - Tf) phi(q, dq, tau)``.

``tau`` is the APPLIED torque (the actuator's output, held over the control period).
:meth:`World.external` sums all of them; :meth:`World.callback` binds ``tau`` and gives the
``external(t, q, dq)`` callable of :meth:`TwoLinkArm.rk4_step`, evaluated at every RK4 stage.

Specs and instances
-------------------
A *spec* is a frozen, serialisable dataclass of plain floats and tuples (``to_dict`` /
``from_dict``; :func:`spec_from_dict` dispatches on the ``"type"`` key). Its ``sample(gens)``
takes one ``numpy.random.Generator`` per episode (that episode's generator of the spec's
component, see :mod:`contour_env.model.rng`) and returns an *instance* holding per-episode arrays of
leading size N = ``len(gens)``. Instance methods take (N, 2) states and return (N, 2).

Every random number of an episode is drawn from that episode's own generator, so one episode
of a batch is bit-identical to the same episode sampled alone with the same seed.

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

from contour_env.model.plant import DEFAULT_PARAMS, ArmParams

__all__ = [
    "Range",
    "JointRange",
    "per_joint",
    "fault_profile",
    "spec_from_dict",
    # friction
    "FrictionSpec",
    "Friction",
    # disturbances
    "SinusoidDisturbanceSpec",
    "SinusoidDisturbance",
    "StepDisturbanceSpec",
    "StepDisturbance",
    "NoiseDisturbanceSpec",
    "NoiseDisturbance",
    "Disturbances",
    # faults
    "DEFAULT_SIGMA_PER_S",
    "PAPER_FAULT_ONSET_S",
    "NoFaultSpec",
    "NoFault",
    "PaperFaultSpec",
    "PaperFault",
    "LossOfEffectivenessSpec",
    "LossOfEffectiveness",
    "BiasTorqueSpec",
    "BiasTorque",
    "StuckJointSpec",
    "StuckJoint",
    "TorqueLimitDropSpec",
    "TorqueLimitDrop",
    "DropoutSpec",
    "Dropout",
    "Faults",
    # mismatch, sensors, actuators, composite
    "UncertaintySpec",
    "SensorSpec",
    "Sensor",
    "ActuatorSpec",
    "Actuator",
    "WorldSpec",
    "World",
]

Range = float | tuple[float, float]
JointRange = Range | tuple[Range, Range]

#: Fault evolution rate sigma [1/s] (NOTES.md item 8; the paper gives none). With 10 1/s the
#: fault has a 0.1 s time constant: 63 % developed 0.1 s after onset, 95 % after 0.3 s, 99.3 %
#: after 0.5 s, so in the paper's run (onset 1.5 s, end 3 s) it is fully developed for most of
#: the faulty half, yet it is an incipient fault rather than a step, which is what eq. 9
#: models; sigma * dt = 0.01 at the 1 ms control period, so the profile is well resolved.
DEFAULT_SIGMA_PER_S = 10.0
#: Onset time Tf of the paper's experiment fault [s].
PAPER_FAULT_ONSET_S = 1.5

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
    """Build any spec of this module from its ``to_dict`` form, dispatching on ``"type"``."""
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


# ===================================================================== force base


def _zeros_like_batch(n: int) -> np.ndarray:
    return np.zeros((n, 2))


def _check_state(name: str, a: np.ndarray, n: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape != (n, 2):
        raise ValueError(f"{name} must have shape ({n}, 2) for this batch, got {a.shape}")
    return a


class _Force:
    """A batched generalised force added to tau. Subclasses implement ``add_to``."""

    n: int

    def force(
        self, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray | None = None
    ) -> np.ndarray:
        """The force (N, 2) at time ``t``, state ``q, dq`` and applied torque ``tau``."""
        q = _check_state("q", q, self.n)
        dq = _check_state("dq", dq, self.n)
        tau = np.zeros((self.n, 2)) if tau is None else _check_state("tau", tau, self.n)
        out = _zeros_like_batch(self.n)
        self.add_to(out, float(t), q, dq, tau)
        return out

    def add_to(
        self, out: np.ndarray, t: float, q: np.ndarray, dq: np.ndarray, tau: np.ndarray
    ) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def reset(self) -> None:
        """Clear any internal state (only stateful faults have some)."""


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


# ===================================================================== friction


@dataclass(frozen=True, kw_only=True)
class FrictionSpec(_Spec):
    """Joint friction ``F = b dq + fc tanh(dq / v_eps)``; the force returned is ``-F``.

    Attributes:
        viscous_nm_s: viscous coefficient b per joint [N m s / rad], JointRange >= 0.
        coulomb_nm: Coulomb level fc per joint [N m], JointRange >= 0.
        v_eps_rad_s: smoothing velocity of the Coulomb term [rad/s], > 0. The default 0.05
            keeps the slope fc / v_eps of the friction near dq = 0 from making the 1 ms RK4
            step stiff (h fc / (v_eps lambda_min(M)) < 2.8, the RK4 limit, for fc < ~70 N m
            with lambda_min(M) ~ 0.5 kg m^2), while the friction is within 1 % of fc sgn(dq)
            above 0.13 rad/s.
    """

    viscous_nm_s: JointRange = 0.0
    coulomb_nm: JointRange = 0.0
    v_eps_rad_s: float = 0.05

    def __post_init__(self) -> None:
        o = type(self).__name__
        _set(self, "viscous_nm_s", _norm_joint(o, "viscous_nm_s", self.viscous_nm_s, _NONNEG))
        _set(self, "coulomb_nm", _norm_joint(o, "coulomb_nm", self.coulomb_nm, _NONNEG))
        v = self.v_eps_rad_s
        if not _is_num(v) or not _POS.ok(float(v), allow_inf=False):
            raise ValueError(f"{o}.v_eps_rad_s: expected {_POS.text()}, got {v!r}")
        _set(self, "v_eps_rad_s", float(v))

    def sample(self, gens: Sequence[np.random.Generator]) -> Friction:
        """Draws per episode: viscous (joint 1, 2), coulomb (joint 1, 2)."""
        d = _Draws(gens, type(self).__name__)
        return Friction(d.joint(self.viscous_nm_s), d.joint(self.coulomb_nm), self.v_eps_rad_s)


class Friction(_Force):
    """Batched friction: ``force = -(b dq + fc tanh(dq / v_eps))`` (N, 2); power <= 0."""

    def __init__(self, viscous_nm_s: Any, coulomb_nm: Any, v_eps_rad_s: float = 0.05) -> None:
        self.viscous_nm_s = _batch_array("Friction.viscous_nm_s", viscous_nm_s, None, (2,), _NONNEG)
        self.n = self.viscous_nm_s.shape[0]
        self.coulomb_nm = _batch_array("Friction.coulomb_nm", coulomb_nm, self.n, (2,), _NONNEG)
        if not _POS.ok(float(v_eps_rad_s), allow_inf=False):
            raise ValueError(f"Friction.v_eps_rad_s: expected {_POS.text()}, got {v_eps_rad_s!r}")
        self.v_eps_rad_s = float(v_eps_rad_s)
        self._inv_veps = 1.0 / self.v_eps_rad_s
        self._tmp = np.empty((self.n, 2))

    def add_to(self, out, t, q, dq, tau) -> None:
        tmp = self._tmp
        np.multiply(dq, self._inv_veps, out=tmp)
        np.tanh(tmp, out=tmp)
        tmp *= self.coulomb_nm
        out -= tmp
        np.multiply(dq, self.viscous_nm_s, out=tmp)
        out -= tmp


# ===================================================================== disturbances


@dataclass(frozen=True, kw_only=True)
class SinusoidDisturbanceSpec(_Spec):
    """``tau_d = A sin(2 pi f t + phase)`` per joint; the force returned is ``-tau_d``.

    Draws per episode: amplitude (j1, j2), frequency (j1, j2), phase (j1, j2).
    """

    amplitude_nm: JointRange = 0.0
    frequency_hz: JointRange = 1.0
    phase_rad: JointRange = 0.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        _set(self, "amplitude_nm", _norm_joint(o, "amplitude_nm", self.amplitude_nm, _NONNEG))
        _set(self, "frequency_hz", _norm_joint(o, "frequency_hz", self.frequency_hz, _NONNEG))
        _set(self, "phase_rad", _norm_joint(o, "phase_rad", self.phase_rad, _ANY))

    def sample(self, gens: Sequence[np.random.Generator]) -> SinusoidDisturbance:
        d = _Draws(gens, type(self).__name__)
        return SinusoidDisturbance(
            d.joint(self.amplitude_nm), d.joint(self.frequency_hz), d.joint(self.phase_rad)
        )


class SinusoidDisturbance(_Force):
    """Batched sinusoidal disturbance; ``force = -A sin(2 pi f t + phase)`` (N, 2)."""

    def __init__(self, amplitude_nm: Any, frequency_hz: Any, phase_rad: Any) -> None:
        self.amplitude_nm = _batch_array(
            "SinusoidDisturbance.amplitude_nm", amplitude_nm, None, (2,), _NONNEG
        )
        self.n = self.amplitude_nm.shape[0]
        self.frequency_hz = _batch_array(
            "SinusoidDisturbance.frequency_hz", frequency_hz, self.n, (2,), _NONNEG
        )
        self.phase_rad = _batch_array("SinusoidDisturbance.phase_rad", phase_rad, self.n, (2,))
        self._omega = 2.0 * np.pi * self.frequency_hz
        self._tmp = np.empty((self.n, 2))

    def add_to(self, out, t, q, dq, tau) -> None:
        tmp = self._tmp
        np.multiply(self._omega, t, out=tmp)
        tmp += self.phase_rad
        np.sin(tmp, out=tmp)
        tmp *= self.amplitude_nm
        out -= tmp


@dataclass(frozen=True, kw_only=True)
class StepDisturbanceSpec(_Spec):
    """``tau_d = magnitude`` for ``t >= onset_s`` (0 before); the force returned is ``-tau_d``.

    Draws per episode: onset, magnitude (j1, j2).
    """

    onset_s: Range = 1.0
    magnitude_nm: JointRange = 0.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        _set(self, "onset_s", _norm_range(o, "onset_s", self.onset_s, _NONNEG))
        _set(self, "magnitude_nm", _norm_joint(o, "magnitude_nm", self.magnitude_nm, _ANY))

    def sample(self, gens: Sequence[np.random.Generator]) -> StepDisturbance:
        d = _Draws(gens, type(self).__name__)
        return StepDisturbance(d.scalar(self.onset_s), d.joint(self.magnitude_nm))


class StepDisturbance(_Force):
    """Batched step disturbance; ``force = -magnitude * (t >= onset)`` (N, 2)."""

    def __init__(self, onset_s: Any, magnitude_nm: Any) -> None:
        self.magnitude_nm = _batch_array("StepDisturbance.magnitude_nm", magnitude_nm, None, (2,))
        self.n = self.magnitude_nm.shape[0]
        self.onset_s = _batch_array("StepDisturbance.onset_s", onset_s, self.n, (), _NONNEG)
        self._onset_col = self.onset_s[:, None]
        self._tmp = np.empty((self.n, 2))

    def add_to(self, out, t, q, dq, tau) -> None:
        np.multiply(self.magnitude_nm, self._onset_col <= t, out=self._tmp)
        out -= self._tmp


@dataclass(frozen=True, kw_only=True)
class NoiseDisturbanceSpec(_Spec):
    """Band-limited noise torque, made a deterministic function of (episode, t).

    ``tau_d,j(t) = sum_k a_j sin(2 pi f_jk t + phi_jk)``, k = 0..K-1: a random-phase multisine
    with K = ``n_components`` per joint, frequencies stratified below the cutoff,
    ``f_jk = cutoff (k + u_jk) / K`` with u uniform in [0, 1), phases uniform in [0, 2 pi), and
    ``a_j = std_j sqrt(2 / K)`` so the long-run RMS of ``tau_d,j`` is ``std_j``. Its spectrum is
    flat-ish up to the cutoff and zero above it. All its randomness is drawn at sample time, so
    it costs no random draws per tick and a batch equals its episodes run alone. The force
    returned is ``-tau_d``.

    Draws per episode: std (j1, j2), cutoff, then one block of 4 K uniforms (frequency offsets
    for joint 1 then joint 2, then phases for joint 1 then joint 2).
    """

    std_nm: JointRange = 0.0
    cutoff_hz: Range = 5.0
    n_components: int = 16

    def __post_init__(self) -> None:
        o = type(self).__name__
        _set(self, "std_nm", _norm_joint(o, "std_nm", self.std_nm, _NONNEG))
        _set(self, "cutoff_hz", _norm_range(o, "cutoff_hz", self.cutoff_hz, _POS))
        k = self.n_components
        if not isinstance(k, (int, np.integer)) or isinstance(k, (bool, np.bool_)) or k < 1:
            raise ValueError(f"{o}.n_components: expected an integer >= 1, got {k!r}")
        _set(self, "n_components", int(k))

    def sample(self, gens: Sequence[np.random.Generator]) -> NoiseDisturbance:
        d = _Draws(gens, type(self).__name__)
        std = d.joint(self.std_nm)
        cutoff = d.scalar(self.cutoff_hz)
        k = self.n_components
        u = d.block(4 * k).reshape(d.n, 2, 2, k)  # (N, freq|phase, joint, K)
        freq = cutoff[:, None, None] * (np.arange(k) + u[:, 0]) / k
        phase = 2.0 * np.pi * u[:, 1]
        return NoiseDisturbance(std, freq, phase)


class NoiseDisturbance(_Force):
    """Batched multisine noise: ``force = -sum_k a_j sin(2 pi f_jk t + phi_jk)`` (N, 2).

    Args:
        std_nm: (N, 2) target RMS per joint; the amplitude of each of the K components is
            ``std sqrt(2 / K)``.
        frequency_hz, phase_rad: (N, 2, K) component frequencies and phases.
    """

    def __init__(self, std_nm: Any, frequency_hz: Any, phase_rad: Any) -> None:
        self.std_nm = _batch_array("NoiseDisturbance.std_nm", std_nm, None, (2,), _NONNEG)
        self.n = self.std_nm.shape[0]
        f = np.asarray(frequency_hz, dtype=float)
        if f.ndim != 3 or f.shape[:2] != (self.n, 2):
            raise ValueError(
                f"NoiseDisturbance.frequency_hz: expected shape ({self.n}, 2, K), got {f.shape}"
            )
        k = f.shape[2]
        self.frequency_hz = _batch_array(
            "NoiseDisturbance.frequency_hz", f, self.n, (2, k), _NONNEG
        )
        self.phase_rad = _batch_array("NoiseDisturbance.phase_rad", phase_rad, self.n, (2, k))
        self.n_components = k
        self._omega = 2.0 * np.pi * self.frequency_hz
        self._amp = (self.std_nm * math.sqrt(2.0 / k))[:, :, None] * np.ones((1, 1, k))
        self._tmp = np.empty((self.n, 2, k))
        self._sum = np.empty((self.n, 2))

    def torque(self, t: float) -> np.ndarray:
        """``tau_d(t)`` (N, 2) (the force is its negative)."""
        out = np.zeros((self.n, 2))
        self.add_to(out, float(t), None, None, None)
        return -out

    def add_to(self, out, t, q, dq, tau) -> None:
        tmp = self._tmp
        np.multiply(self._omega, t, out=tmp)
        tmp += self.phase_rad
        np.sin(tmp, out=tmp)
        tmp *= self._amp
        np.sum(tmp, axis=2, out=self._sum)
        out -= self._sum


class _Sum(_Force):
    def __init__(self, items: Sequence[_Force], n: int | None = None) -> None:
        self.items = tuple(items)
        ns = {it.n for it in self.items}
        if n is not None:
            ns.add(int(n))
        if len(ns) != 1:
            raise ValueError(
                f"{type(self).__name__}: all items must share one batch size; got sizes "
                f"{sorted(ns)} (pass n= when there are no items)"
            )
        self.n = ns.pop()

    def add_to(self, out, t, q, dq, tau) -> None:
        for it in self.items:
            it.add_to(out, t, q, dq, tau)

    def reset(self) -> None:
        for it in self.items:
            it.reset()


class Disturbances(_Sum):
    """Sum of several disturbance instances (possibly none: give ``n``)."""


# ===================================================================== faults


def fault_profile(t: Any, onset_s: Any, sigma: Any) -> np.ndarray:
    """Fault time profile, paper eq. 9 (NOTES.md item 8), vectorised by broadcasting.

    ``gamma = 0`` for ``t < onset``, ``1 - exp(-sigma (t - onset))`` for ``t >= onset``
    (so ``gamma(onset) = 0``); computed as ``-expm1(-sigma max(t - onset, 0))``.
    """
    dt = np.maximum(np.subtract(t, onset_s), 0.0)
    return -np.expm1(-np.multiply(sigma, dt))


def _fault_common(spec: Any, o: str, with_mask: bool = True) -> None:
    _set(spec, "onset_s", _norm_range(o, "onset_s", spec.onset_s, _NONNEG))
    _set(spec, "sigma_per_s", _norm_range(o, "sigma_per_s", spec.sigma_per_s, _POS))
    if with_mask:
        _set(spec, "joints", _norm_mask(o, spec.joints))


_GAMMA_FULL_X = 40.0


class _Fault(_Force):
    """Base of the faults: ``f = mask * gamma(t - onset) * phi(q, dq, tau)``.

    Args:
        onset_s: (N,) onset time Tf per episode.
        sigma_per_s: (N,) evolution rate sigma per episode (> 0).
        joints: affected joints, two booleans (at least one True).
    """

    def __init__(self, onset_s: Any, sigma_per_s: Any, joints: Any, n: int | None = None):
        name = type(self).__name__
        self.onset_s = _batch_array(f"{name}.onset_s", onset_s, n, (), _NONNEG)
        self.n = self.onset_s.shape[0]
        self.sigma_per_s = _batch_array(f"{name}.sigma_per_s", sigma_per_s, self.n, (), _POS)
        self.joints = _norm_mask(name, joints)
        self._mask = np.array(self.joints, dtype=float)
        self._onset_col = self.onset_s[:, None]
        self._sigma_col = self.sigma_per_s[:, None]
        self._g = np.empty((self.n, 1))
        self._first_onset = float(self.onset_s.min())
        self._t_full = float(np.max(self.onset_s + _GAMMA_FULL_X / self.sigma_per_s))
        self._full = np.broadcast_to(self._mask, (self.n, 2)).copy()
        self._gm = np.empty((self.n, 2))
        self._tmp = np.empty((self.n, 2))

    def fault_active(self, t: float) -> np.ndarray:
        """(N,) bool: the fault has begun (``t >= onset``)."""
        return self.onset_s <= t

    def profile(self, t: float) -> np.ndarray:
        """(N, 2) ``mask * gamma(t - onset)``."""
        g = self._profile(float(t))
        return np.zeros((self.n, 2)) if g is None else g.copy()

    def _profile(self, t: float) -> np.ndarray | None:
        # Shortcuts, bit-identical to the formula: gamma is exactly 0 before every onset and
        # exactly 1.0 once sigma (t - onset) >= 40 for every episode (exp(-40) < 2**-54).
        if t < self._first_onset:
            return None
        if t >= self._t_full:
            return self._full
        g = self._g
        np.subtract(t, self._onset_col, out=g)
        np.maximum(g, 0.0, out=g)
        g *= self._sigma_col
        np.negative(g, out=g)
        np.expm1(g, out=g)
        np.negative(g, out=g)
        np.multiply(g, self._mask, out=self._gm)
        return self._gm


class NoFault(_Force):
    """No fault: zero force, never active."""

    def __init__(self, n: int) -> None:
        self.n = int(n)

    def add_to(self, out, t, q, dq, tau) -> None:
        return None

    def fault_active(self, t: float) -> np.ndarray:
        return np.zeros(self.n, dtype=bool)


@dataclass(frozen=True, kw_only=True)
class NoFaultSpec(_Spec):
    """No fault (draws nothing)."""

    def sample(self, gens: Sequence[np.random.Generator]) -> NoFault:
        return NoFault(_Draws(gens, type(self).__name__).n)


@dataclass(frozen=True, kw_only=True)
class PaperFaultSpec(_Spec):
    """The paper's experiment fault (Experiments section, eq. 7-9).

    Joint 1: ``phi_1 = scale (30 sin(q1 q2) + 4 cos(dq1 q2) + 15 cos(dq1 dq2))``, joint 2:
    ``phi_2 = 0``; ``f = gamma(t - Tf) phi`` with Tf = ``onset_s`` (1.5 s) and sigma =
    ``sigma_per_s`` (:data:`DEFAULT_SIGMA_PER_S`). ``scale`` = 1 is the paper's fault.

    Draws per episode: onset, sigma, scale.
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    scale: Range = 1.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        _fault_common(self, o, with_mask=False)
        _set(self, "scale", _norm_range(o, "scale", self.scale, _NONNEG))

    def sample(self, gens: Sequence[np.random.Generator]) -> PaperFault:
        d = _Draws(gens, type(self).__name__)
        return PaperFault(d.scalar(self.onset_s), d.scalar(self.sigma_per_s), d.scalar(self.scale))


class PaperFault(_Fault):
    """Batched paper fault; depends on q, dq, so it is evaluated at every RK4 stage."""

    def __init__(self, onset_s: Any, sigma_per_s: Any, scale: Any = 1.0) -> None:
        super().__init__(onset_s, sigma_per_s, (True, False))
        self.scale = _batch_array("PaperFault.scale", scale, self.n, (), _NONNEG)

    def phi(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(N, 2) fault vector phi(q, dq) before the time profile."""
        q1, q2, d1, d2 = q[:, 0], q[:, 1], dq[:, 0], dq[:, 1]
        out = np.zeros((self.n, 2))
        out[:, 0] = self.scale * (
            30.0 * np.sin(q1 * q2) + 4.0 * np.cos(d1 * q2) + 15.0 * np.cos(d1 * d2)
        )
        return out

    def add_to(self, out, t, q, dq, tau) -> None:
        g = self._profile(t)
        if g is None:
            return
        q1, q2, d1, d2 = q[:, 0], q[:, 1], dq[:, 0], dq[:, 1]
        phi1 = 30.0 * np.sin(q1 * q2) + 4.0 * np.cos(d1 * q2) + 15.0 * np.cos(d1 * d2)
        phi1 *= self.scale
        phi1 *= g[:, 0]
        out[:, 0] += phi1


@dataclass(frozen=True, kw_only=True)
class LossOfEffectivenessSpec(_Spec):
    """Loss of actuator effectiveness: ``phi = -rho tau`` on the affected joints.

    At full profile the applied torque is ``(1 - rho) tau``. rho in (0, 1] (1: dead actuator).
    Draws per episode: onset, sigma, rho.
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    joints: tuple[bool, bool] = (True, True)
    rho: Range = 0.5

    def __post_init__(self) -> None:
        o = type(self).__name__
        _fault_common(self, o)
        _set(self, "rho", _norm_range(o, "rho", self.rho, _UNIT_OC))

    def sample(self, gens: Sequence[np.random.Generator]) -> LossOfEffectiveness:
        d = _Draws(gens, type(self).__name__)
        onset, sigma = d.scalar(self.onset_s), d.scalar(self.sigma_per_s)
        return LossOfEffectiveness(onset, sigma, self.joints, d.scalar(self.rho))


class LossOfEffectiveness(_Fault):
    """Batched loss of effectiveness: ``f = -mask gamma rho tau``."""

    def __init__(self, onset_s: Any, sigma_per_s: Any, joints: Any, rho: Any) -> None:
        super().__init__(onset_s, sigma_per_s, joints)
        self.rho = _batch_array("LossOfEffectiveness.rho", rho, self.n, (), _UNIT_OC)
        self._rho_col = self.rho[:, None]

    def add_to(self, out, t, q, dq, tau) -> None:
        g = self._profile(t)
        if g is None:
            return
        tmp = self._tmp
        np.multiply(g, self._rho_col, out=tmp)
        tmp *= tau
        out -= tmp


@dataclass(frozen=True, kw_only=True)
class BiasTorqueSpec(_Spec):
    """Actuator bias: ``phi = bias_nm`` on the affected joints.

    Draws per episode: onset, sigma, bias (j1, j2).
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    joints: tuple[bool, bool] = (True, True)
    bias_nm: JointRange = 5.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        _fault_common(self, o)
        _set(self, "bias_nm", _norm_joint(o, "bias_nm", self.bias_nm, _ANY))

    def sample(self, gens: Sequence[np.random.Generator]) -> BiasTorque:
        d = _Draws(gens, type(self).__name__)
        onset, sigma = d.scalar(self.onset_s), d.scalar(self.sigma_per_s)
        return BiasTorque(onset, sigma, self.joints, d.joint(self.bias_nm))


class BiasTorque(_Fault):
    """Batched bias torque: ``f = mask gamma bias``."""

    def __init__(self, onset_s: Any, sigma_per_s: Any, joints: Any, bias_nm: Any) -> None:
        super().__init__(onset_s, sigma_per_s, joints)
        self.bias_nm = _batch_array("BiasTorque.bias_nm", bias_nm, self.n, (2,))

    def add_to(self, out, t, q, dq, tau) -> None:
        g = self._profile(t)
        if g is None:
            return
        np.multiply(g, self.bias_nm, out=self._tmp)
        out += self._tmp


@dataclass(frozen=True, kw_only=True)
class StuckJointSpec(_Spec):
    """Lock-in-place: the actuator output freezes at its value at onset.

    ``phi = tau_at_onset - tau``, so at full profile the applied torque is ``tau_at_onset``.
    Draws per episode: onset, sigma.
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    joints: tuple[bool, bool] = (True, False)

    def __post_init__(self) -> None:
        _fault_common(self, type(self).__name__)

    def sample(self, gens: Sequence[np.random.Generator]) -> StuckJoint:
        d = _Draws(gens, type(self).__name__)
        onset, sigma = d.scalar(self.onset_s), d.scalar(self.sigma_per_s)
        return StuckJoint(onset, sigma, self.joints)


class StuckJoint(_Fault):
    """Batched lock-in-place fault. Stateful: ``tau_at_onset`` is recorded, per episode, at the
    first call with ``t >= onset`` (the torque held over the control tick in which the fault
    starts). Calls must come in non-decreasing time; :meth:`reset` clears the record."""

    def __init__(self, onset_s: Any, sigma_per_s: Any, joints: Any) -> None:
        super().__init__(onset_s, sigma_per_s, joints)
        self.tau_at_onset = np.zeros((self.n, 2))
        self.recorded = np.zeros(self.n, dtype=bool)
        self._all_recorded = False

    def reset(self) -> None:
        self.tau_at_onset[:] = 0.0
        self.recorded[:] = False
        self._all_recorded = False

    def add_to(self, out, t, q, dq, tau) -> None:
        if not self._all_recorded:
            new = (self.onset_s <= t) & ~self.recorded
            if new.any():
                self.tau_at_onset[new] = tau[new]
                self.recorded |= new
                self._all_recorded = bool(self.recorded.all())
        g = self._profile(t)
        if g is None:
            return
        tmp = self._tmp
        np.subtract(self.tau_at_onset, tau, out=tmp)
        tmp *= g
        out += tmp


@dataclass(frozen=True, kw_only=True)
class TorqueLimitDropSpec(_Spec):
    """The joint's torque limit drops to ``fraction * limit_nm``.

    ``phi = clip(tau, -fraction limit, fraction limit) - tau``. ``limit_nm`` (required) is the
    nominal limit the drop is relative to: give it the actuator's ``torque_limit_nm``.
    fraction in [0, 1) (0: no torque at all). Draws per episode: onset, sigma, limit (j1, j2),
    fraction.
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    joints: tuple[bool, bool] = (True, True)
    limit_nm: JointRange
    fraction: Range = 0.5

    def __post_init__(self) -> None:
        o = type(self).__name__
        _fault_common(self, o)
        _set(self, "limit_nm", _norm_joint(o, "limit_nm", self.limit_nm, _POS))
        _set(self, "fraction", _norm_range(o, "fraction", self.fraction, _UNIT_CO))

    def sample(self, gens: Sequence[np.random.Generator]) -> TorqueLimitDrop:
        d = _Draws(gens, type(self).__name__)
        onset, sigma = d.scalar(self.onset_s), d.scalar(self.sigma_per_s)
        limit = d.joint(self.limit_nm)
        return TorqueLimitDrop(onset, sigma, self.joints, limit, d.scalar(self.fraction))


class TorqueLimitDrop(_Fault):
    """Batched torque-limit drop: ``f = mask gamma (clip(tau, -cap, cap) - tau)``,
    ``cap = fraction * limit``."""

    def __init__(
        self, onset_s: Any, sigma_per_s: Any, joints: Any, limit_nm: Any, fraction: Any
    ) -> None:
        super().__init__(onset_s, sigma_per_s, joints)
        self.limit_nm = _batch_array("TorqueLimitDrop.limit_nm", limit_nm, self.n, (2,), _POS)
        self.fraction = _batch_array("TorqueLimitDrop.fraction", fraction, self.n, (), _UNIT_CO)
        self.cap_nm = self.limit_nm * self.fraction[:, None]
        self._neg_cap = -self.cap_nm

    def add_to(self, out, t, q, dq, tau) -> None:
        g = self._profile(t)
        if g is None:
            return
        tmp = self._tmp
        np.clip(tau, self._neg_cap, self.cap_nm, out=tmp)
        tmp -= tau
        tmp *= g
        out += tmp


@dataclass(frozen=True, kw_only=True)
class DropoutSpec(_Spec):
    """Intermittent dropout: the actuator output is zero (``phi = -tau``) in windows.

    After onset, time is cut into periods of ``period_s``; the output drops out for the first
    ``duty`` fraction of each period, shifted by a random phase drawn uniform in [0, 1) of a
    period. Deterministic from the sampled parameters (no per-tick draws).
    duty in (0, 1] (1: permanent dropout). Draws per episode: onset, sigma, period, duty, phase.
    """

    onset_s: Range = PAPER_FAULT_ONSET_S
    sigma_per_s: Range = DEFAULT_SIGMA_PER_S
    joints: tuple[bool, bool] = (True, True)
    period_s: Range = 0.2
    duty: Range = 0.25

    def __post_init__(self) -> None:
        o = type(self).__name__
        _fault_common(self, o)
        _set(self, "period_s", _norm_range(o, "period_s", self.period_s, _POS))
        _set(self, "duty", _norm_range(o, "duty", self.duty, _UNIT_OC))

    def sample(self, gens: Sequence[np.random.Generator]) -> Dropout:
        d = _Draws(gens, type(self).__name__)
        onset, sigma = d.scalar(self.onset_s), d.scalar(self.sigma_per_s)
        period, duty = d.scalar(self.period_s), d.scalar(self.duty)
        return Dropout(onset, sigma, self.joints, period, duty, d.uniform())


class Dropout(_Fault):
    """Batched intermittent dropout: ``f = -mask gamma window(t) tau`` with
    ``window(t) = t >= onset and frac((t - onset) / period + phase) < duty``."""

    def __init__(
        self,
        onset_s: Any,
        sigma_per_s: Any,
        joints: Any,
        period_s: Any,
        duty: Any,
        phase: Any = 0.0,
    ) -> None:
        super().__init__(onset_s, sigma_per_s, joints)
        self.period_s = _batch_array("Dropout.period_s", period_s, self.n, (), _POS)
        self.duty = _batch_array("Dropout.duty", duty, self.n, (), _UNIT_OC)
        self.phase = _batch_array("Dropout.phase", phase, self.n, (), _UNIT_CO)
        self._inv_period = 1.0 / self.period_s

    def in_window(self, t: float) -> np.ndarray:
        """(N,) bool: the output is dropped out at ``t`` (ignoring the profile)."""
        x = (t - self.onset_s) * self._inv_period + self.phase
        return (self.onset_s <= t) & (x - np.floor(x) < self.duty)

    def add_to(self, out, t, q, dq, tau) -> None:
        g = self._profile(t)
        if g is None:
            return
        win = self.in_window(t)
        if not win.any():
            return
        tmp = self._tmp
        np.multiply(g, win[:, None], out=tmp)
        tmp *= tau
        out -= tmp


class Faults(_Sum):
    """Sum of several faults (possibly none: give ``n``)."""

    def fault_active(self, t: float) -> np.ndarray:
        """(N,) bool: any fault has begun."""
        out = np.zeros(self.n, dtype=bool)
        for it in self.items:
            out |= it.fault_active(t)
        return out


# ===================================================================== model mismatch


@dataclass(frozen=True, kw_only=True)
class UncertaintySpec(_Spec):
    """Mismatch between the nominal model and the true plant, and a tip payload.

    Per episode the true parameters are ``m_i = s_m,i m_i``, ``I_i = s_I,i I_i``,
    ``r_i = min(s_r,i r_i, L_i)`` (clamped to (0, L_i]), then a point payload ``payload_kg``
    at the tip of link 2 (:meth:`ArmParams.with_payload`). The scale fields are JointRanges
    indexed by link; a plain ``(lo, hi)`` draws each link independently.

    Draws per episode: mass (link 1, 2), inertia (1, 2), com (1, 2), payload.
    """

    mass_scale: JointRange = 1.0
    inertia_scale: JointRange = 1.0
    com_scale: JointRange = 1.0
    payload_kg: Range = 0.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name in ("mass_scale", "inertia_scale", "com_scale"):
            _set(self, name, _norm_joint(o, name, getattr(self, name), _POS))
        _set(self, "payload_kg", _norm_range(o, "payload_kg", self.payload_kg, _NONNEG))

    def sample(
        self, gens: Sequence[np.random.Generator], nominal: ArmParams = DEFAULT_PARAMS
    ) -> list[ArmParams]:
        """The true ``ArmParams`` of each episode (a list: episodes differ)."""
        if not isinstance(nominal, ArmParams):
            raise ValueError(
                "UncertaintySpec.sample: nominal must be an ArmParams, "
                f"got {type(nominal).__name__}"
            )
        d = _Draws(gens, type(self).__name__)
        sm, si, sr = d.joint(self.mass_scale), d.joint(self.inertia_scale), d.joint(self.com_scale)
        payload = d.scalar(self.payload_kg)
        out = []
        for i in range(d.n):
            p = nominal.scaled(m1=sm[i, 0], m2=sm[i, 1], I1=si[i, 0], I2=si[i, 1])
            p = dataclasses.replace(
                p,
                r1=float(min(nominal.r1 * sr[i, 0], nominal.L1)),
                r2=float(min(nominal.r2 * sr[i, 1], nominal.L2)),
            )
            out.append(p.with_payload(float(payload[i])))
        return out


# ===================================================================== sensors


@dataclass(frozen=True, kw_only=True)
class SensorSpec(_Spec):
    """Joint sensors; ideal by default.

    The measurement at a tick is the true state ``delay_ticks`` ticks ago, plus Gaussian noise
    (std per joint), with q then rounded to the encoder grid ``q_quantum_rad`` (0: off).
    ``delay_ticks`` is an int or an int (lo, hi) range (inclusive).

    Draws per episode: q std (j1, j2), dq std (j1, j2), quantum (j1, j2), delay; then, only if
    some std can be > 0, the noise itself, in chunks of ``noise_chunk`` ticks of 4 standard
    normals (q1, q2, dq1, dq2) from the episode's own generator.
    """

    q_noise_std_rad: JointRange = 0.0
    dq_noise_std_rad_s: JointRange = 0.0
    q_quantum_rad: JointRange = 0.0
    delay_ticks: int | tuple[int, int] = 0
    noise_chunk: int = 256

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name in ("q_noise_std_rad", "dq_noise_std_rad_s", "q_quantum_rad"):
            _set(self, name, _norm_joint(o, name, getattr(self, name), _NONNEG))
        _set(self, "delay_ticks", _norm_int_range(o, "delay_ticks", self.delay_ticks, 0))
        _set(self, "noise_chunk", _norm_int_range(o, "noise_chunk", self.noise_chunk, 1))
        if not isinstance(self.noise_chunk, int):
            raise ValueError(f"{o}.noise_chunk: expected an integer >= 1, got {self.noise_chunk!r}")

    @property
    def noisy(self) -> bool:
        """Whether some episode can get a std > 0 (then the sensor draws noise)."""
        fields = (self.q_noise_std_rad, self.dq_noise_std_rad_s)
        return max(hi for f in fields for _, hi in _joint_lohi(f)) > 0

    def sample(self, gens: Sequence[np.random.Generator]) -> Sensor:
        d = _Draws(gens, type(self).__name__)
        q_std, dq_std = d.joint(self.q_noise_std_rad), d.joint(self.dq_noise_std_rad_s)
        quantum, delay = d.joint(self.q_quantum_rad), d.integer(self.delay_ticks)
        return Sensor(
            q_std,
            dq_std,
            quantum,
            delay,
            generators=d.gens if self.noisy else None,
            noise_chunk=self.noise_chunk,
        )


class Sensor:
    """Batched sensor: ``reset(q0, dq0)`` then ``measure(q, dq)`` once per control tick.

    Args:
        q_noise_std_rad, dq_noise_std_rad_s, q_quantum_rad: (N, 2).
        delay_ticks: (N,) integers >= 0.
        generators: one Generator per episode, required if any std > 0.
    """

    def __init__(
        self,
        q_noise_std_rad: Any = 0.0,
        dq_noise_std_rad_s: Any = 0.0,
        q_quantum_rad: Any = 0.0,
        delay_ticks: Any = 0,
        generators: Sequence[np.random.Generator] | None = None,
        noise_chunk: int = 256,
        n: int | None = None,
    ) -> None:
        if n is None:
            shapes = [np.shape(a) for a in (q_noise_std_rad, dq_noise_std_rad_s, q_quantum_rad)]
            if generators is not None:
                n = len(generators)
            elif any(len(s) == 2 for s in shapes):
                n = next(s[0] for s in shapes if len(s) == 2)
            elif np.ndim(delay_ticks) == 1:
                n = len(delay_ticks)
            else:
                raise ValueError(
                    "Sensor.n: cannot tell the batch size from scalar arguments; pass n="
                )
        self.n = int(n)
        self.q_noise_std_rad = _batch_array(
            "Sensor.q_noise_std_rad", q_noise_std_rad, self.n, (2,), _NONNEG
        )
        self.dq_noise_std_rad_s = _batch_array(
            "Sensor.dq_noise_std_rad_s", dq_noise_std_rad_s, self.n, (2,), _NONNEG
        )
        self.q_quantum_rad = _batch_array(
            "Sensor.q_quantum_rad", q_quantum_rad, self.n, (2,), _NONNEG
        )
        delay = np.asarray(delay_ticks)
        if not np.issubdtype(delay.dtype, np.integer) or np.any(delay < 0):
            raise ValueError(f"Sensor.delay_ticks: expected integers >= 0, got {delay.tolist()!r}")
        self.delay_ticks = np.broadcast_to(delay.astype(np.int64), (self.n,)).copy()
        if (
            isinstance(noise_chunk, bool)
            or not isinstance(noise_chunk, (int, np.integer))
            or noise_chunk < 1
        ):
            raise ValueError(f"Sensor.noise_chunk: expected an integer >= 1, got {noise_chunk!r}")
        self.noise_chunk = int(noise_chunk)
        self._noisy = generators is not None
        if not self._noisy and (
            np.any(self.q_noise_std_rad > 0) or np.any(self.dq_noise_std_rad_s > 0)
        ):
            raise ValueError(
                "Sensor.generators: expected one Generator per episode when a noise std is > 0, "
                "got None"
            )
        if self._noisy:
            gens = list(generators)
            if len(gens) != self.n or not all(isinstance(g, np.random.Generator) for g in gens):
                raise ValueError(
                    f"Sensor.generators: expected {self.n} numpy Generators, got {len(gens)} items"
                )
            self._gens = gens
            self._std = np.concatenate([self.q_noise_std_rad, self.dq_noise_std_rad_s], axis=1)
            self._noise = np.empty((self.noise_chunk, self.n, 4))
            self._pos = self.noise_chunk  # refill at the first measurement
        self._quant = bool(np.any(self.q_quantum_rad > 0))
        self._qmask = self.q_quantum_rad > 0
        self._qstep = np.where(self._qmask, self.q_quantum_rad, 1.0)
        self._kmax = int(self.delay_ticks.max())
        self._uniform_delay = bool(np.all(self.delay_ticks == self.delay_ticks[0]))
        self._ring: np.ndarray | None = None
        self._w = 0
        self._rows = np.arange(self.n)

    def reset(self, q0: Any, dq0: Any) -> None:
        """Start an episode at the true state ``q0, dq0``: the first ``delay`` measurements
        repeat it."""
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (self.n, 2))
        dq0 = np.broadcast_to(np.asarray(dq0, dtype=float), (self.n, 2))
        self._ring = np.empty((self._kmax + 1, self.n, 4))
        self._ring[:, :, :2] = q0
        self._ring[:, :, 2:] = dq0
        self._w = 0

    def _refill(self) -> None:
        for i, g in enumerate(self._gens):
            self._noise[:, i, :] = g.standard_normal((self.noise_chunk, 4))
        self._pos = 0

    def measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q, dq)``, each (N, 2) and a fresh array, for the true state now."""
        if self._ring is None:
            raise RuntimeError("Sensor.measure called before Sensor.reset(q0, dq0)")
        ring, w, k = self._ring, self._w, self._kmax + 1
        ring[w, :, :2] = q
        ring[w, :, 2:] = dq
        if self._uniform_delay:
            x = ring[(w - self._kmax) % k].copy()
        else:
            x = ring[(w - self.delay_ticks) % k, self._rows]
        self._w = (w + 1) % k
        if self._noisy:
            if self._pos >= self.noise_chunk:
                self._refill()
            x += self._std * self._noise[self._pos]
            self._pos += 1
        qm, dqm = x[:, :2], x[:, 2:]
        if self._quant:
            qm = np.where(self._qmask, self._qstep * np.rint(qm / self._qstep), qm)
        return np.ascontiguousarray(qm), np.ascontiguousarray(dqm)


# ===================================================================== actuators


@dataclass(frozen=True, kw_only=True)
class ActuatorSpec(_Spec):
    """Joint actuators; ideal by default.

    ``tau_applied`` = first-order lag (time constant ``time_constant_s``, None: no lag) of the
    command saturated at ``torque_limit_nm`` (inf: no limit). Draws per episode: limit (j1, j2),
    then time constant (j1, j2) only if ``time_constant_s`` is not None.
    """

    torque_limit_nm: JointRange = math.inf
    time_constant_s: JointRange | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        _set(
            self,
            "torque_limit_nm",
            _norm_joint(o, "torque_limit_nm", self.torque_limit_nm, _POS_OR_INF),
        )
        if self.time_constant_s is not None:
            _set(
                self,
                "time_constant_s",
                _norm_joint(o, "time_constant_s", self.time_constant_s, _POS),
            )

    def sample(self, gens: Sequence[np.random.Generator]) -> Actuator:
        d = _Draws(gens, type(self).__name__)
        limit = d.joint(self.torque_limit_nm)
        tc = None if self.time_constant_s is None else d.joint(self.time_constant_s)
        return Actuator(limit, tc, n=d.n)


class Actuator:
    """Batched actuator: ``reset()`` then ``apply(tau_cmd, dt)`` once per control tick.

    ``u = clip(tau_cmd, -limit, limit)``; with a lag, ``y += (1 - exp(-dt / T)) (u - y)``
    (the exact discretisation of ``T dy/dt = u - y`` with u held over the period) and the
    returned torque is the new ``y``, held over the next period; the lagged output stays within
    the limits.
    """

    def __init__(
        self, torque_limit_nm: Any = math.inf, time_constant_s: Any = None, n: int | None = None
    ) -> None:
        self.torque_limit_nm = _batch_array(
            "Actuator.torque_limit_nm", torque_limit_nm, n, (2,), _POS_OR_INF
        )
        self.n = self.torque_limit_nm.shape[0]
        self._neg_limit = -self.torque_limit_nm
        self._limited = bool(np.any(np.isfinite(self.torque_limit_nm)))
        if time_constant_s is None:
            self.time_constant_s = None
        else:
            self.time_constant_s = _batch_array(
                "Actuator.time_constant_s", time_constant_s, self.n, (2,), _POS
            )
        self._y = np.zeros((self.n, 2))
        self._alpha_dt: float | None = None
        self._alpha: np.ndarray | None = None

    def reset(self, tau0: Any = None) -> None:
        """Set the lag state to ``tau0`` (default 0)."""
        self._y[:] = 0.0 if tau0 is None else np.asarray(tau0, dtype=float)

    def apply(self, tau_cmd: np.ndarray, dt: float) -> np.ndarray:
        """The applied torque (N, 2, a fresh array) for the command held over ``dt``."""
        if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"Actuator.apply: dt must be a finite number > 0, got {dt!r}")
        u = np.asarray(tau_cmd, dtype=float)
        if self._limited:
            u = np.clip(u, self._neg_limit, self.torque_limit_nm)
        if self.time_constant_s is None:
            return u.copy() if u is tau_cmd else u
        if dt != self._alpha_dt:
            self._alpha = -np.expm1(-dt / self.time_constant_s)
            self._alpha_dt = dt
        self._y += self._alpha * (u - self._y)
        return self._y.copy()


# ===================================================================== composite


_DISTURBANCE_SPECS = (SinusoidDisturbanceSpec, StepDisturbanceSpec, NoiseDisturbanceSpec)
_FAULT_SPECS = (
    NoFaultSpec,
    PaperFaultSpec,
    LossOfEffectivenessSpec,
    BiasTorqueSpec,
    StuckJointSpec,
    TorqueLimitDropSpec,
    DropoutSpec,
)


@dataclass(frozen=True, kw_only=True)
class WorldSpec(_Spec):
    """Friction, disturbances and faults of a scenario.

    ``sample(batch)`` takes the per-episode dicts of :func:`contour_env.model.rng.batch_generators`
    and draws friction from the ``"friction"`` stream, the disturbances in order from the
    ``"disturbance"`` stream and the faults in order from the ``"fault"`` stream.
    """

    friction: FrictionSpec | None = None
    disturbances: tuple[Any, ...] = ()
    faults: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        o = type(self).__name__
        if self.friction is not None and not isinstance(self.friction, FrictionSpec):
            raise ValueError(
                f"{o}.friction: expected a FrictionSpec or None, got {self.friction!r}"
            )
        for name, kinds in (("disturbances", _DISTURBANCE_SPECS), ("faults", _FAULT_SPECS)):
            items = getattr(self, name)
            if isinstance(items, _Spec) or not isinstance(items, (tuple, list)):
                raise ValueError(f"{o}.{name}: expected a tuple of specs, got {items!r}")
            for it in items:
                if not isinstance(it, kinds):
                    raise ValueError(
                        f"{o}.{name}: expected specs of {[k.__name__ for k in kinds]}, got {it!r}"
                    )
            _set(self, name, tuple(items))

    @classmethod
    def _field_from_plain(cls, name: str, value: Any) -> Any:
        if name == "friction":
            return None if value is None else FrictionSpec.from_dict(value)
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"WorldSpec.{name}: expected a list of spec dicts, got {value!r}")
        return tuple(spec_from_dict(v) for v in value)

    def sample(self, batch: Sequence[Mapping[str, np.random.Generator]]) -> World:
        if isinstance(batch, Mapping) or not isinstance(batch, Sequence) or len(batch) == 0:
            raise ValueError(
                "WorldSpec.sample: batch must be a non-empty list of per-episode generator dicts "
                f"(contour_env.model.rng.batch_generators), got {type(batch).__name__}"
            )
        n = len(batch)

        def stream(name: str) -> list[np.random.Generator]:
            try:
                return [g[name] for g in batch]
            except (KeyError, TypeError) as exc:
                raise ValueError(
                    f"WorldSpec.sample: every episode needs a {name!r} generator"
                ) from exc

        friction = None if self.friction is None else self.friction.sample(stream("friction"))
        dist = stream("disturbance") if self.disturbances else None
        faults = stream("fault") if self.faults else None
        return World(
            friction=friction,
            disturbances=Disturbances([s.sample(dist) for s in self.disturbances], n=n),
            faults=Faults([s.sample(faults) for s in self.faults], n=n),
        )


class World:
    """Everything that acts on the arm besides the applied torque.

    ``external(t, q, dq, tau)`` = friction + disturbances + faults, (N, 2), to be ADDED to the
    applied torque ``tau``. ``callback(tau)`` gives the ``external(t, q, dq)`` of
    :meth:`TwoLinkArm.rk4_step` with ``tau`` held over the tick.
    """

    def __init__(
        self,
        friction: Friction | None = None,
        disturbances: Disturbances | Sequence[_Force] = (),
        faults: Faults | Sequence[_Force] = (),
        n: int | None = None,
    ) -> None:
        if not isinstance(disturbances, Disturbances):
            disturbances = (
                (disturbances,) if isinstance(disturbances, _Force) else tuple(disturbances)
            )
        if not isinstance(faults, Faults):
            faults = (faults,) if isinstance(faults, _Force) else tuple(faults)
        sizes = set() if n is None else {int(n)}
        if friction is not None:
            sizes.add(friction.n)
        for part in (disturbances, faults):
            sizes |= {part.n} if isinstance(part, _Force) else {it.n for it in part}
        if len(sizes) != 1:
            raise ValueError(
                f"World: components must share one batch size, got {sorted(sizes)} "
                "(pass n= when there are no components)"
            )
        self.n = sizes.pop()
        if not isinstance(disturbances, Disturbances):
            disturbances = Disturbances(disturbances, n=self.n)
        if not isinstance(faults, Faults):
            faults = Faults(faults, n=self.n)
        self.friction = friction
        self.disturbances = disturbances
        self.faults = faults
        self._parts: tuple[_Force, ...] = tuple(
            p for p in (friction, disturbances, faults) if p is not None
        )

    def reset(self) -> None:
        """Clear the state of stateful faults (call at every episode start)."""
        for p in self._parts:
            p.reset()

    def external(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Sum of all forces (N, 2); written into ``out`` if given, else a fresh array."""
        if out is None:
            out = np.zeros((self.n, 2))
        else:
            out.fill(0.0)
        for p in self._parts:
            p.add_to(out, t, q, dq, tau)
        return out

    def callback(self, tau: np.ndarray):
        """``f(t, q, dq) = external(t, q, dq, tau)`` for ``TwoLinkArm.rk4_step(external=f)``."""
        tau = np.asarray(tau, dtype=float)
        ext = self.external

        def f(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
            return ext(t, q, dq, tau)

        return f

    def fault_active(self, t: float) -> np.ndarray:
        """(N,) bool: some fault has begun at time ``t``."""
        return self.faults.fault_active(t)
