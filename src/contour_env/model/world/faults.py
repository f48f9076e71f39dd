"""The fault library: ``f = mask * gamma(t - onset) * phi(q, dq, tau)`` (paper eq. 7-9).

Each fault returns ``+f``, ADDED to the applied torque (the sign convention of
:mod:`contour_env.model.world`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contour_env.model.world.forces import _Force, _Sum
from contour_env.model.world.specs import (
    _ANY,
    _NONNEG,
    _POS,
    _UNIT_CO,
    _UNIT_OC,
    JointRange,
    Range,
    _batch_array,
    _Draws,
    _norm_joint,
    _norm_mask,
    _norm_range,
    _set,
    _Spec,
)

__all__ = [
    "DEFAULT_SIGMA_PER_S",
    "PAPER_FAULT_ONSET_S",
    "fault_profile",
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
]

#: Fault evolution rate sigma [1/s] (NOTES.md item 8; the paper gives none). With 10 1/s the
#: fault has a 0.1 s time constant: 63 % developed 0.1 s after onset, 95 % after 0.3 s, 99.3 %
#: after 0.5 s, so in the paper's run (onset 1.5 s, end 3 s) it is fully developed for most of
#: the faulty half, yet it is an incipient fault rather than a step, which is what eq. 9
#: models; sigma * dt = 0.01 at the 1 ms control period, so the profile is well resolved.
DEFAULT_SIGMA_PER_S = 10.0
#: Onset time Tf of the paper's experiment fault [s].
PAPER_FAULT_ONSET_S = 1.5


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
