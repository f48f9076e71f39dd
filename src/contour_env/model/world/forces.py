"""Forces and disturbances: the force base, friction, disturbance torques and model mismatch.

Every force is a generalised force ADDED to the applied joint torque (the sign convention of
:mod:`contour_env.model.world`): friction returns ``-F(q, dq)``, a disturbance ``-tau_d``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contour_env.model.plant import DEFAULT_PARAMS, ArmParams
from contour_env.model.world.specs import (
    _ANY,
    _NONNEG,
    _POS,
    JointRange,
    Range,
    _batch_array,
    _Draws,
    _is_num,
    _norm_joint,
    _norm_range,
    _set,
    _Spec,
)

__all__ = [
    "FrictionSpec",
    "Friction",
    "SinusoidDisturbanceSpec",
    "SinusoidDisturbance",
    "StepDisturbanceSpec",
    "StepDisturbance",
    "NoiseDisturbanceSpec",
    "NoiseDisturbance",
    "Disturbances",
    "UncertaintySpec",
]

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
