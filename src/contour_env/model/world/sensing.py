"""Sensing and actuation: what the controller measures and what torque reaches the joints."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contour_env.model.world.specs import (
    _NONNEG,
    _POS,
    _POS_OR_INF,
    JointRange,
    _batch_array,
    _Draws,
    _joint_lohi,
    _norm_int_range,
    _norm_joint,
    _set,
    _Spec,
)

__all__ = ["SensorSpec", "Sensor", "ActuatorSpec", "Actuator"]

# ===================================================================== sensors


#: Encoder resolutions a scenario may name (``SensorSpec.encoder_bits``): 8 to 32 bits per turn.
ENCODER_BITS_RANGE = (8, 32)


@dataclass(frozen=True, kw_only=True)
class SensorSpec(_Spec):
    """Joint sensors; ideal by default.

    The measurement at a tick is the true state ``delay_ticks`` ticks ago, plus Gaussian noise
    (std per joint), with q then rounded to the encoder grid: ``q_quantum_rad`` (0: off), or
    ``encoder_bits`` b (an int or an int (lo, hi) range in [8, 32]; one draw per episode, the
    same encoder on both joints), which gives the grid 2 pi / 2**b rad. ``delay_ticks`` is an
    int or an int (lo, hi) range (inclusive).

    ``velocity_cutoff_hz`` (None: off) replaces the measured velocity by the one a drive
    computes from its encoder: the backward finite difference of the measured (delayed, noisy,
    quantised) angle, low-pass filtered at the cutoff f_c (a first-order filter with time
    constant T = 1 / (2 pi f_c), discretised exactly for an input held over the tick)::

        raw_k = (qm_k - qm_{k-1}) / dt
        v_k   = v_{k-1} + alpha (raw_k - v_{k-1}),   alpha = 1 - exp(-2 pi f_c dt)

    The estimator starts at rest on the initial state: ``v_{-1} = dq0`` and
    ``qm_{-1} = Q(q0) - dq0 dt`` (Q the encoder grid), so an arm at rest reads 0 until it moves.
    It excludes ``dq_noise_std_rad_s`` > 0 (the velocity no longer comes from a sensor of its
    own). ``encoder_bits`` excludes ``q_quantum_rad`` > 0.

    Draws per episode: q std (j1, j2), dq std (j1, j2), quantum (j1, j2), delay; then
    ``encoder_bits`` only if it is not None, then the cutoff (j1, j2) only if it is not None;
    then, only if some std can be > 0, the noise itself, in chunks of ``noise_chunk`` ticks of
    4 standard normals (q1, q2, dq1, dq2) from the episode's own generator. ``to_dict`` leaves
    out ``encoder_bits`` and ``velocity_cutoff_hz`` while they are None, so the hash of a
    scenario written before they existed is unchanged.
    """

    q_noise_std_rad: JointRange = 0.0
    dq_noise_std_rad_s: JointRange = 0.0
    q_quantum_rad: JointRange = 0.0
    delay_ticks: int | tuple[int, int] = 0
    noise_chunk: int = 256
    encoder_bits: int | tuple[int, int] | None = None
    velocity_cutoff_hz: JointRange | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name in ("q_noise_std_rad", "dq_noise_std_rad_s", "q_quantum_rad"):
            _set(self, name, _norm_joint(o, name, getattr(self, name), _NONNEG))
        _set(self, "delay_ticks", _norm_int_range(o, "delay_ticks", self.delay_ticks, 0))
        _set(self, "noise_chunk", _norm_int_range(o, "noise_chunk", self.noise_chunk, 1))
        if not isinstance(self.noise_chunk, int):
            raise ValueError(f"{o}.noise_chunk: expected an integer >= 1, got {self.noise_chunk!r}")
        if self.encoder_bits is not None:
            lo_b, hi_b = ENCODER_BITS_RANGE
            bits = _norm_int_range(o, "encoder_bits", self.encoder_bits, lo_b)
            if max(_int_lohi(bits)) > hi_b:
                raise ValueError(
                    f"{o}.encoder_bits: expected an integer in [{lo_b}, {hi_b}] or such an "
                    f"integer (lo, hi) range, got {self.encoder_bits!r}"
                )
            if max(hi for _, hi in _joint_lohi(self.q_quantum_rad)) > 0:
                raise ValueError(
                    f"{o}.encoder_bits: give either encoder_bits or q_quantum_rad, got both "
                    f"(encoder_bits={self.encoder_bits!r}, q_quantum_rad={self.q_quantum_rad!r})"
                )
            _set(self, "encoder_bits", bits)
        if self.velocity_cutoff_hz is not None:
            _set(
                self,
                "velocity_cutoff_hz",
                _norm_joint(o, "velocity_cutoff_hz", self.velocity_cutoff_hz, _POS),
            )
            if max(hi for _, hi in _joint_lohi(self.dq_noise_std_rad_s)) > 0:
                raise ValueError(
                    f"{o}.dq_noise_std_rad_s: must be 0 when velocity_cutoff_hz is set (the "
                    f"velocity is estimated from the angle), got {self.dq_noise_std_rad_s!r}"
                )

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        for name in ("encoder_bits", "velocity_cutoff_hz"):
            if out[name] is None:
                del out[name]
        return out

    @property
    def noisy(self) -> bool:
        """Whether some episode can get a std > 0 (then the sensor draws noise)."""
        fields = (self.q_noise_std_rad, self.dq_noise_std_rad_s)
        return max(hi for f in fields for _, hi in _joint_lohi(f)) > 0

    @property
    def estimates_velocity(self) -> bool:
        """Whether the measured velocity is the filtered finite difference of the angle."""
        return self.velocity_cutoff_hz is not None

    def sample(self, gens: Sequence[np.random.Generator]) -> Sensor:
        d = _Draws(gens, type(self).__name__)
        q_std, dq_std = d.joint(self.q_noise_std_rad), d.joint(self.dq_noise_std_rad_s)
        quantum, delay = d.joint(self.q_quantum_rad), d.integer(self.delay_ticks)
        if self.encoder_bits is not None:
            bits = d.integer(self.encoder_bits)
            quantum = np.repeat((2.0 * math.pi / np.exp2(bits))[:, None], 2, axis=1)
        cutoff = None if self.velocity_cutoff_hz is None else d.joint(self.velocity_cutoff_hz)
        return Sensor(
            q_std,
            dq_std,
            quantum,
            delay,
            generators=d.gens if self.noisy else None,
            noise_chunk=self.noise_chunk,
            velocity_cutoff_hz=cutoff,
        )


def _int_lohi(r: int | tuple[int, int]) -> tuple[int, int]:
    return (r, r) if isinstance(r, int) else (int(r[0]), int(r[1]))


class Sensor:
    """Batched sensor: ``reset(q0, dq0, dt)`` then ``measure(q, dq)`` once per control tick.

    ``peek(q, dq)`` returns what ``measure(q, dq)`` would return now without advancing the
    sensor (no delay-line write, no noise consumed, no filter update), so that an observer sees
    exactly the measurement the controller gets at this tick.

    Args:
        q_noise_std_rad, dq_noise_std_rad_s, q_quantum_rad: (N, 2).
        delay_ticks: (N,) integers >= 0.
        generators: one Generator per episode, required if any std > 0.
        velocity_cutoff_hz: (N, 2) cutoffs > 0 of the velocity estimate (see
            :class:`SensorSpec`), or None: the measured velocity is the delayed, noisy true one.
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
        velocity_cutoff_hz: Any = None,
    ) -> None:
        if n is None:
            n = self._batch_size(
                (q_noise_std_rad, dq_noise_std_rad_s, q_quantum_rad),
                delay_ticks,
                generators,
                velocity_cutoff_hz,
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
        self._init_noise(generators)
        self._init_velocity(velocity_cutoff_hz)
        self._quant = bool(np.any(self.q_quantum_rad > 0))
        self._qmask = self.q_quantum_rad > 0
        self._qstep = np.where(self._qmask, self.q_quantum_rad, 1.0)
        self._kmax = int(self.delay_ticks.max())
        self._uniform_delay = bool(np.all(self.delay_ticks == self.delay_ticks[0]))
        self._ring: np.ndarray | None = None
        self._w = 0
        self._rows = np.arange(self.n)
        # Velocity estimate: previous measured angle, filter output, gain, period.
        self._qprev = np.zeros((self.n, 2))
        self._v = np.zeros((self.n, 2))
        self._valpha: np.ndarray | None = None
        self._dt: float | None = None

    @staticmethod
    def _batch_size(
        per_joint: tuple[Any, ...],
        delay_ticks: Any,
        generators: Sequence[np.random.Generator] | None,
        velocity_cutoff_hz: Any,
    ) -> int:
        """N from the first argument that has a batch axis, for ``n=None``."""
        shapes = [np.shape(a) for a in per_joint]
        if generators is not None:
            return len(generators)
        if any(len(s) == 2 for s in shapes):
            return next(s[0] for s in shapes if len(s) == 2)
        if np.ndim(delay_ticks) == 1:
            return len(delay_ticks)
        if velocity_cutoff_hz is not None and np.ndim(velocity_cutoff_hz) == 2:
            return len(velocity_cutoff_hz)
        raise ValueError("Sensor.n: cannot tell the batch size from scalar arguments; pass n=")

    def _init_noise(self, generators: Sequence[np.random.Generator] | None) -> None:
        """The per-episode generators and noise buffer (a noise std > 0 needs generators)."""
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

    def _init_velocity(self, velocity_cutoff_hz: Any) -> None:
        """The velocity estimate's cutoffs, or None (then dq is measured directly)."""
        if velocity_cutoff_hz is None:
            self.velocity_cutoff_hz = None
            return
        self.velocity_cutoff_hz = _batch_array(
            "Sensor.velocity_cutoff_hz", velocity_cutoff_hz, self.n, (2,), _POS
        )
        if np.any(self.dq_noise_std_rad_s > 0):
            raise ValueError(
                "Sensor.dq_noise_std_rad_s: must be 0 when velocity_cutoff_hz is given, got "
                f"{self.dq_noise_std_rad_s.tolist()!r}"
            )

    @property
    def estimates_velocity(self) -> bool:
        return self.velocity_cutoff_hz is not None

    @property
    def velocity_alpha(self) -> np.ndarray | None:
        """(N, 2) gain ``1 - exp(-2 pi f_c dt)`` of the velocity filter (after ``reset``)."""
        return self._valpha

    def _quantise(self, q: np.ndarray) -> np.ndarray:
        if self._quant:
            return np.where(self._qmask, self._qstep * np.rint(q / self._qstep), q)
        return q

    def reset(self, q0: Any, dq0: Any, dt: float | None = None) -> None:
        """Start an episode at the true state ``q0, dq0``: the first ``delay`` measurements
        repeat it. ``dt`` [s], the control period, is required with a velocity estimate."""
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (self.n, 2))
        dq0 = np.broadcast_to(np.asarray(dq0, dtype=float), (self.n, 2))
        self._ring = np.empty((self._kmax + 1, self.n, 4))
        self._ring[:, :, :2] = q0
        self._ring[:, :, 2:] = dq0
        self._w = 0
        if self.velocity_cutoff_hz is not None:
            if not (
                isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0
            ) or isinstance(dt, bool):
                raise ValueError(
                    f"Sensor.reset: dt must be a finite number > 0 with a velocity estimate, "
                    f"got {dt!r}"
                )
            self._dt = float(dt)
            self._valpha = -np.expm1(-2.0 * math.pi * self.velocity_cutoff_hz * self._dt)
            self._qprev = self._quantise(q0) - dq0 * self._dt
            self._v = dq0.copy()

    def _refill(self) -> None:
        for i, g in enumerate(self._gens):
            self._noise[:, i, :] = g.standard_normal((self.noise_chunk, 4))
        self._pos = 0

    def _measure(self, q: np.ndarray, dq: np.ndarray, commit: bool):
        if self._ring is None:
            raise RuntimeError("Sensor.measure called before Sensor.reset(q0, dq0)")
        ring, w, k = self._ring, self._w, self._kmax + 1
        saved = None if commit else ring[w].copy()
        ring[w, :, :2] = q
        ring[w, :, 2:] = dq
        if self._uniform_delay:
            x = ring[(w - self._kmax) % k].copy()
        else:
            x = ring[(w - self.delay_ticks) % k, self._rows]
        if commit:
            self._w = (w + 1) % k
        else:
            ring[w] = saved
        if self._noisy:
            if self._pos >= self.noise_chunk:
                self._refill()  # the draws the next measure would make, in the same order
            x += self._std * self._noise[self._pos]
            if commit:
                self._pos += 1
        qm = self._quantise(x[:, :2])
        if self.velocity_cutoff_hz is None:
            dqm = x[:, 2:]
        else:
            raw = (qm - self._qprev) / self._dt
            v = self._v + self._valpha * (raw - self._v)
            if commit:
                self._qprev = np.array(qm)
                self._v = v
            dqm = v.copy()
        return np.ascontiguousarray(qm), np.ascontiguousarray(dqm)

    def measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q, dq)``, each (N, 2) and a fresh array, for the true state now."""
        return self._measure(q, dq, commit=True)

    def peek(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`measure` would return for the true state ``q, dq`` now, leaving the
        sensor as it is."""
        return self._measure(q, dq, commit=False)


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
    the limits. The period's end value is applied over the whole period, so the drive runs about
    half a period ahead of a continuous lag: after a unit step at T = dt it delivers 0.632 over
    the first period, where a continuous lag's mean over it is 0.368.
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
