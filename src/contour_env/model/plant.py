"""Two-link planar arm in a vertical plane: dynamics, kinematics and RK4 integration.

Conventions (SI units throughout):

* ``q = [q1, q2]``: q1 is the angle of link 1 from the horizontal x axis, q2 the angle of
  link 2 relative to link 1 (so link 2 is at ``q1 + q2`` from the horizontal).
* Gravity acts along -y, so the potential energy is
  ``V = (m1 r1 + m2 L1) g sin q1 + m2 r2 g sin(q1 + q2)`` and ``G = dV/dq`` uses
  ``cos q1`` and ``cos(q1 + q2)``, as in the paper.
* ``M(q) ddq + C(q, dq) dq + G(q) = tau`` with C in the Christoffel form
  (the paper's printed B violates its own Property 2, see NOTES.md item 1).

Every public method accepts one state of shape (2,) or a batch of shape (N, 2) and returns
the matching shape: (2,) / (2, 2) for one state, (N, 2) / (N, 2, 2) for a batch.
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["ArmParams", "TwoLinkArm", "DEFAULT_PARAMS"]


@dataclass(frozen=True)
class ArmParams:
    """Physical parameters of the two-link arm.

    Attributes:
        m1, m2: link masses [kg].
        L1, L2: link lengths [m] (joint to joint, and joint 2 to the tool tip).
        r1, r2: distance of each link's centre of mass from its proximal joint [m], in (0, L_i].
        I1, I2: inertia of each link about its centre of mass [kg m^2]. In the default set this
            also lumps the reflected inertia of the joint's drive (see ``DEFAULT_PARAMS``).
        g: gravitational acceleration [m/s^2], acting along -y.
    """

    m1: float = 2.0
    m2: float = 1.5
    L1: float = 0.20
    L2: float = 0.15
    r1: float = 0.10
    r2: float = 0.075
    I1: float = 2.0
    I2: float = 0.8
    g: float = 9.81

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            # A bool or a string (YAML's true, 'heavy') is no number: one line, not numpy's
            # TypeError from isfinite below.
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ValueError(f"ArmParams.{f.name} must be a number, got {value!r}")
        for name in ("m1", "m2", "L1", "L2", "I1", "I2"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"ArmParams.{name} must be a finite number > 0, got {value!r}")
        for r_name, l_name in (("r1", "L1"), ("r2", "L2")):
            r, length = getattr(self, r_name), getattr(self, l_name)
            if not np.isfinite(r) or not (0 < r <= length):
                raise ValueError(
                    f"ArmParams.{r_name} must lie in (0, {l_name}] = (0, {length}], got {r!r}"
                )
        if not np.isfinite(self.g) or self.g < 0:
            raise ValueError(f"ArmParams.g must be a finite number >= 0, got {self.g!r}")

    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest distance of the tip from the base [m]."""
        return abs(self.L1 - self.L2), self.L1 + self.L2

    def scaled(self, **factors: float) -> ArmParams:
        """A copy with fields multiplied by the given factors, e.g. ``scaled(m2=1.1)``."""
        return dataclasses.replace(self, **{k: getattr(self, k) * v for k, v in factors.items()})

    def with_payload(self, mass_kg: float) -> ArmParams:
        """The arm carrying a point mass ``mass_kg`` at the tip of link 2.

        The payload is lumped into link 2 exactly: new mass, new centre of mass and, by the
        parallel-axis theorem, the new inertia about that centre of mass.
        """
        if not np.isfinite(mass_kg) or mass_kg < 0:
            raise ValueError(f"payload mass_kg must be a finite number >= 0, got {mass_kg!r}")
        if mass_kg == 0:
            return self
        m2 = self.m2 + mass_kg
        r2 = (self.m2 * self.r2 + mass_kg * self.L2) / m2
        i2 = self.I2 + self.m2 * (self.r2 - r2) ** 2 + mass_kg * (self.L2 - r2) ** 2
        return dataclasses.replace(self, m2=m2, r2=r2, I2=i2)


#: Default parameter set (NOTES.md item 2). The paper gives no physical parameters.
#: Lengths L1 = 0.20 m, L2 = 0.15 m reach the whole triangle (0.141 m to 0.316 m from the base)
#: with the elbow at |q2| in [0.90, 2.36] rad, well away from the singular q2 = 0, pi, and put
#: the start of the triangle near the paper's q(0) = [0.3, 0.3] rad (q_d(0) = [-0.058, 0.896]:
#: among equal-length-ish arms that reach the triangle, lengths near these minimise the
#: initial error, which is still [0.36, -0.60] rad). The inertias
#: I1 = 2.0, I2 = 0.8 kg m^2 are far above what thin 0.2 m links have on their own: they lump
#: the reflected inertia of geared drives (rotor inertia times gear ratio squared), which is
#: what dominates the joint inertia of a small geared arm. They are needed for the paper's
#: Table 1 gains: the smallest eigenvalue of M is about 0.5 kg m^2, so the sampled-data PID
#: with Kd = 650 at 1 ms has Kd T / lambda_min(M) ~ 1.3 < 2 and is stable (a light arm, joint
#: inertia well under 0.3 kg m^2, is not).
DEFAULT_PARAMS = ArmParams()


def _as_batch(x: np.ndarray, name: str) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1 and a.shape == (2,):
        return a[None, :], True
    if a.ndim == 2 and a.shape[1] == 2:
        return a, False
    raise ValueError(f"{name} must have shape (2,) or (N, 2), got {a.shape}")


def _out(a: np.ndarray, single: bool) -> np.ndarray:
    return a[0] if single else a


class TwoLinkArm:
    """Rigid-body model of the two-link arm for one parameter set.

    The same class serves as the controllers' nominal model and as the true plant; the
    difference between the two parameter sets is the model uncertainty.
    """

    def __init__(self, params: ArmParams = DEFAULT_PARAMS) -> None:
        if not isinstance(params, ArmParams):
            raise TypeError(f"params must be an ArmParams, got {type(params).__name__}")
        self.params = params
        p = params
        # Constant groups of the dynamics.
        self._a = p.m1 * p.r1**2 + p.m2 * (p.L1**2 + p.r2**2) + p.I1 + p.I2
        self._b = p.m2 * p.L1 * p.r2
        self._d = p.m2 * p.r2**2 + p.I2
        self._g1 = (p.m1 * p.r1 + p.m2 * p.L1) * p.g
        self._g2 = p.m2 * p.r2 * p.g
        self._L1, self._L2 = p.L1, p.L2

    @classmethod
    def stacked(cls, params: list[ArmParams]) -> TwoLinkArm:
        """One model for a batch of N episodes whose true parameters differ.

        The dynamic constants become arrays of shape (N,); all methods then require a batch
        of exactly N states. ``params`` must share the link lengths (the kinematics).
        """
        if len(params) == 0:
            raise ValueError("params must hold at least one ArmParams, got an empty list")
        arm = cls(params[0])
        if len(params) == 1:
            return arm
        lengths = {(p.L1, p.L2) for p in params}
        if len(lengths) != 1:
            raise ValueError(f"stacked params must share L1 and L2, got {sorted(lengths)}")
        parts = [cls(p) for p in params]
        for name in ("_a", "_b", "_d", "_g1", "_g2"):
            setattr(arm, name, np.array([getattr(x, name) for x in parts]))
        arm.params_list = list(params)
        return arm

    def __repr__(self) -> str:
        return f"TwoLinkArm({self.params!r})"

    # ------------------------------------------------------------------ dynamics
    def _mass_entries(self, q: np.ndarray):
        c2 = np.cos(q[:, 1])
        m11 = self._a + 2.0 * self._b * c2
        m12 = self._d + self._b * c2
        m22 = np.broadcast_to(self._d, c2.shape)
        return m11, m12, m22

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix M(q), symmetric positive definite."""
        qb, single = _as_batch(q, "q")
        m11, m12, m22 = self._mass_entries(qb)
        out = np.empty((qb.shape[0], 2, 2))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = m11, m12, m12, m22
        return _out(out, single)

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Coriolis/centripetal matrix C(q, dq) in the Christoffel form (Mdot - 2C skew)."""
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        h = self._b * np.sin(qb[:, 1])
        out = np.empty((qb.shape[0], 2, 2))
        out[:, 0, 0] = -h * dqb[:, 1]
        out[:, 0, 1] = -h * (dqb[:, 0] + dqb[:, 1])
        out[:, 1, 0] = h * dqb[:, 0]
        out[:, 1, 1] = 0.0
        return _out(out, single)

    def coriolis_force(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, dq) dq without forming the matrix."""
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        h = self._b * np.sin(qb[:, 1])
        d1, d2 = dqb[:, 0], dqb[:, 1]
        out = np.stack([-h * d2 * (2.0 * d1 + d2), h * d1 * d1], axis=1)
        return _out(out, single)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque G(q) = dV/dq."""
        qb, single = _as_batch(q, "q")
        c12 = np.cos(qb[:, 0] + qb[:, 1])
        out = np.stack([self._g1 * np.cos(qb[:, 0]) + self._g2 * c12, self._g2 * c12], axis=1)
        return _out(out, single)

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint acceleration ddq = M^-1 (tau - C dq - G)."""
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        taub, _ = _as_batch(tau, "tau")
        out = self._accel(qb, dqb, taub)
        return _out(out, single)

    def _accel(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        # Batched, no shape checks: the hot path of the integrator.
        s2, c2 = np.sin(q[:, 1]), np.cos(q[:, 1])
        m11 = self._a + 2.0 * self._b * c2
        m12 = self._d + self._b * c2
        m22 = self._d
        h = self._b * s2
        d1, d2 = dq[:, 0], dq[:, 1]
        c12 = np.cos(q[:, 0] + q[:, 1])
        g2 = self._g2 * c12
        r1 = tau[:, 0] + h * d2 * (2.0 * d1 + d2) - self._g1 * np.cos(q[:, 0]) - g2
        r2 = tau[:, 1] - h * d1 * d1 - g2
        det = m11 * m22 - m12 * m12
        out = np.empty_like(q)
        out[:, 0] = (m22 * r1 - m12 * r2) / det
        out[:, 1] = (m11 * r2 - m12 * r1) / det
        return out

    def energy(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Total mechanical energy T + V [J], shape () or (N,)."""
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        m11, m12, m22 = self._mass_entries(qb)
        d1, d2 = dqb[:, 0], dqb[:, 1]
        kin = 0.5 * (m11 * d1 * d1 + 2.0 * m12 * d1 * d2 + m22 * d2 * d2)
        pot = self._g1 * np.sin(qb[:, 0]) + self._g2 * np.sin(qb[:, 0] + qb[:, 1])
        out = kin + pot
        return out[0] if single else out

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip position p = [x, y] [m]."""
        qb, single = _as_batch(q, "q")
        p = self.params
        q12 = qb[:, 0] + qb[:, 1]
        out = np.stack(
            [
                p.L1 * np.cos(qb[:, 0]) + p.L2 * np.cos(q12),
                p.L1 * np.sin(qb[:, 0]) + p.L2 * np.sin(q12),
            ],
            axis=1,
        )
        return _out(out, single)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tip Jacobian J(q) = dp/dq, shape (2, 2) or (N, 2, 2)."""
        qb, single = _as_batch(q, "q")
        p = self.params
        q12 = qb[:, 0] + qb[:, 1]
        s1, c1, s12, c12 = np.sin(qb[:, 0]), np.cos(qb[:, 0]), np.sin(q12), np.cos(q12)
        out = np.empty((qb.shape[0], 2, 2))
        out[:, 0, 0] = -p.L1 * s1 - p.L2 * s12
        out[:, 0, 1] = -p.L2 * s12
        out[:, 1, 0] = p.L1 * c1 + p.L2 * c12
        out[:, 1, 1] = p.L2 * c12
        return _out(out, single)

    def jacobian_dot(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Time derivative of the Jacobian along the motion, dJ/dt."""
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        p = self.params
        q12 = qb[:, 0] + qb[:, 1]
        w1, w12 = dqb[:, 0], dqb[:, 0] + dqb[:, 1]
        s1, c1, s12, c12 = np.sin(qb[:, 0]), np.cos(qb[:, 0]), np.sin(q12), np.cos(q12)
        out = np.empty((qb.shape[0], 2, 2))
        out[:, 0, 0] = -p.L1 * c1 * w1 - p.L2 * c12 * w12
        out[:, 0, 1] = -p.L2 * c12 * w12
        out[:, 1, 0] = -p.L1 * s1 * w1 - p.L2 * s12 * w12
        out[:, 1, 1] = -p.L2 * s12 * w12
        return _out(out, single)

    def inverse_kinematics(self, p: np.ndarray, elbow: int = 1) -> np.ndarray:
        """Joint angles that put the tip at ``p``.

        ``elbow=+1`` gives q2 in [0, pi] (elbow on the right of the base-to-tip line when
        seen with y up, i.e. q2 > 0), ``elbow=-1`` gives q2 in [-pi, 0].

        Raises:
            ValueError: if a point is not finite or lies outside the annulus
                |L1 - L2| <= |p| <= L1 + L2.
        """
        if elbow not in (1, -1):
            raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
        pb, single = _as_batch(p, "p")
        nonfinite = ~np.all(np.isfinite(pb), axis=1)
        if np.any(nonfinite):
            i = int(np.argmax(nonfinite))
            raise ValueError(f"point {pb[i].tolist()} must be finite (x, y in m)")
        par = self.params
        r2 = np.sum(pb * pb, axis=1)
        lo, hi = par.reach
        r = np.sqrt(r2)
        tol = 1e-12
        bad = (r > hi + tol) | (r < lo - tol) | ~np.isfinite(r)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ValueError(
                f"point {pb[i].tolist()} at distance {r[i]:.6g} m is unreachable: "
                f"the reach is [{lo:.6g}, {hi:.6g}] m"
            )
        c2 = np.clip((r2 - par.L1**2 - par.L2**2) / (2.0 * par.L1 * par.L2), -1.0, 1.0)
        q2 = elbow * np.arccos(c2)
        q1 = np.arctan2(pb[:, 1], pb[:, 0]) - np.arctan2(
            par.L2 * np.sin(q2), par.L1 + par.L2 * np.cos(q2)
        )
        q1 = (q1 + np.pi) % (2.0 * np.pi) - np.pi
        return _out(np.stack([q1, q2], axis=1), single)

    # ------------------------------------------------------------------ integration
    def rk4_step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        dt: float,
        substeps: int = 1,
        t: float = 0.0,
        external: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` with fixed-step RK4, the torque ``tau`` held over the step.

        ``external(t, q, dq)``, if given, returns an extra generalised force (shape (N, 2)) added
        to ``tau`` at every RK4 stage: friction, disturbance and faults, which depend on the
        state and time within the step. ``substeps`` splits ``dt`` into equal RK4 steps.
        """
        qb, single = _as_batch(q, "q")
        dqb, _ = _as_batch(dq, "dq")
        taub, _ = _as_batch(tau, "tau")
        if substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        h = dt / substeps
        for k in range(substeps):
            qb, dqb = self._rk4(qb, dqb, taub, h, t + k * h, external)
        return _out(qb, single), _out(dqb, single)

    def _rk4(self, q, dq, tau, h, t, external):
        if external is None:

            def f(tt, qq, vv):
                return self._accel(qq, vv, tau)

        else:

            def f(tt, qq, vv):
                return self._accel(qq, vv, tau + external(tt, qq, vv))

        a1 = f(t, q, dq)
        q2, v2 = q + 0.5 * h * dq, dq + 0.5 * h * a1
        a2 = f(t + 0.5 * h, q2, v2)
        q3, v3 = q + 0.5 * h * v2, dq + 0.5 * h * a2
        a3 = f(t + 0.5 * h, q3, v3)
        q4, v4 = q + h * v3, dq + h * a3
        a4 = f(t + h, q4, v4)
        q_new = q + (h / 6.0) * (dq + 2.0 * v2 + 2.0 * v3 + v4)
        dq_new = dq + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q_new, dq_new
