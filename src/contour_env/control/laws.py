"""The paper's controllers: PID, NTSMC, ANTSMC and CCCANTSMC, batched over episodes.

All controllers share one interface::

    ctrl = CCCANTSMC(model)          # model: the *nominal* TwoLinkArm the law is built on
    ctrl.reset(n)                    # allocate internal state for a batch of n episodes
    tau = ctrl.compute(q, dq, ref)   # q, dq: measured state (n, 2); ref: a Reference

The controllers know nothing about the true plant, Gymnasium or SB3. Internal state (the PID
integral, the adaptive estimate K_hat) lives in the controller and is cleared by ``reset``.
Every gain defaults to Table 1 of the paper; every parameter can be overridden and is
validated (a bad value raises ``ValueError`` naming the parameter).

Numerical safety (NOTES.md item 3): signed powers are written sig(x)^p = |x|^p sgn(x). The
manifold's time derivative contains |e|^(p-1) de, singular at e = 0 for Table 1's
alpha/beta = 3/5 and eta = 0.5. We regularise it as p * max(|e|, delta)^(p-1) * de with
``delta`` (default 1e-3 rad): exact for |e| >= delta, a finite linear gain below it. No
finite input state produces NaN or inf.

Implemented as an ablation of the paper's own law (NOTES.md item 9):

* NTSMC = eq. 21 with a fixed switching gain (``k_bound`` + upsilon) and no adaptation.
* ANTSMC = eq. 24 with the adaptive law eq. 27, discretised at the control period.
* CCCANTSMC = eq. 45: ANTSMC plus the cross-coupled contour term with C_n of eq. 44.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass, field

import numpy as np

from contour_env.model.contours.base import not_numeric
from contour_env.model.plant import TwoLinkArm

__all__ = [
    "Reference",
    "Controller",
    "PID",
    "NTSMC",
    "ANTSMC",
    "CCCANTSMC",
    "CONTROLLERS",
    "make_controller",
    "not_numeric",
]


@dataclass
class Reference:
    """Everything a controller may know of the reference at one tick, batched (n, 2).

    Attributes:
        qd, dqd, ddqd: joint reference and its derivatives.
        pd: task-space reference position [m].
        normal: unit left normal of the reference direction (the paper's [cx, cy], eq. 40).
    """

    qd: np.ndarray
    dqd: np.ndarray
    ddqd: np.ndarray
    pd: np.ndarray | None = None
    normal: np.ndarray | None = None


def _vec2(value, name: str, positive: bool = True, allow_zero: bool = False) -> np.ndarray:
    try:
        if not_numeric(value):
            raise TypeError
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite scalar or a pair, got {value!r}") from None
    if a.ndim == 0:
        a = np.full(2, float(a))
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite scalar or a pair, got {value!r}")
    if positive and (np.any(a < 0) if allow_zero else np.any(a <= 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return a


def _scalar(
    value,
    name: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    try:
        if not_numeric(value):
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    ok = np.isfinite(v)
    if lo is not None:
        ok &= v > lo if lo_open else v >= lo
    if hi is not None:
        ok &= v < hi if hi_open else v <= hi
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        rng = f"{lb}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{rb}"
        raise ValueError(f"{name} must lie in {rng}, got {value!r}")
    return v


def sig(x: np.ndarray, p: float) -> np.ndarray:
    """Signed power |x|^p sgn(x) for p > 0: odd, finite for every finite x, 0 at x = 0."""
    return np.abs(x) ** p * np.sign(x)


def _batch_matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack(
        [m[:, 0, 0] * v[:, 0] + m[:, 0, 1] * v[:, 1], m[:, 1, 0] * v[:, 0] + m[:, 1, 1] * v[:, 1]],
        axis=1,
    )


class Controller:
    """Base class: a batched joint-torque law on the nominal model."""

    name = "controller"
    #: Gains a gain-scheduling agent may scale: name -> (low, high) multiplicative bounds.
    schedulable: dict[str, tuple[float, float]] = {}

    def __init__(self, model: TwoLinkArm, dt: float = 1e-3) -> None:
        if not isinstance(model, TwoLinkArm):
            raise TypeError(f"model must be a TwoLinkArm, got {type(model).__name__}")
        self.model = model
        self.dt = _scalar(dt, "dt", lo=0, lo_open=True)
        self.n = 0
        self.gain_scale: dict[str, np.ndarray] = {}

    def reset(self, n: int = 1) -> None:
        """Clear the internal state for a batch of ``n`` episodes."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be an integer >= 1, got {n!r}")
        self.n = int(n)
        self.gain_scale = {}

    def set_gain_scale(self, scales: dict[str, np.ndarray]) -> None:
        """Multiply schedulable gains by per-episode factors (n,) or (n, 2) until changed."""
        for k in scales:
            if k not in self.schedulable:
                raise ValueError(
                    f"gain {k!r} is not schedulable for {self.name}; "
                    f"expected one of {sorted(self.schedulable)}"
                )
        self.gain_scale = dict(scales)

    def _g(self, name: str, value: np.ndarray) -> np.ndarray:
        s = self.gain_scale.get(name)
        if s is None:
            return value
        s = np.asarray(s, dtype=float)
        return value * (s[:, None] if s.ndim == 1 else s)

    def compute(self, q: np.ndarray, dq: np.ndarray, ref: Reference) -> np.ndarray:
        raise NotImplementedError

    def internals(self) -> dict[str, np.ndarray]:
        """Internal signals of the last ``compute`` (for observation and logging)."""
        return {}

    def config(self) -> dict:
        """The parameters of this controller as plain data."""
        return {"name": self.name, "dt": self.dt}


class PID(Controller):
    """Joint-space PID, tau = -(Kp e + Ki int(e) + Kd de), e = q - qd (Table 1 gains).

    The integral is a forward rectangle sum at the control period. No gravity or model
    feed-forward: the paper's "traditional PID".
    """

    name = "PID"
    schedulable = {"kp": (0.5, 2.0), "ki": (0.0, 2.0), "kd": (0.5, 2.0)}

    def __init__(self, model: TwoLinkArm, dt: float = 1e-3, kp=4500.0, ki=150.0, kd=650.0):
        super().__init__(model, dt)
        self.kp = _vec2(kp, "kp")
        self.ki = _vec2(ki, "ki", allow_zero=True)
        self.kd = _vec2(kd, "kd", allow_zero=True)
        self.reset(1)

    def reset(self, n: int = 1) -> None:
        super().reset(n)
        self.integral = np.zeros((self.n, 2))
        self._last: dict[str, np.ndarray] = {}

    def compute(self, q, dq, ref: Reference) -> np.ndarray:
        e = q - ref.qd
        de = dq - ref.dqd
        tau = -(
            self._g("kp", self.kp) * e
            + self._g("ki", self.ki) * self.integral
            + self._g("kd", self.kd) * de
        )
        self.integral = self.integral + self.dt * e
        self._last = {"e": e}
        return tau

    def config(self) -> dict:
        return {
            **super().config(),
            "kp": self.kp.tolist(),
            "ki": self.ki.tolist(),
            "kd": self.kd.tolist(),
        }


@dataclass(frozen=True)
class SMCParams:
    """Parameters of the paper's sliding-mode laws (Table 1 defaults).

    Attributes:
        c1, c2: manifold gains (diagonal), eq. 11.
        alpha, beta: exponent alpha/beta of the first manifold term (Table 1: 3/5).
        eta: exponent of the second manifold term (Table 1: 0.5).
        upsilon: switching gain per joint (Table 1: diag(50, 165)).
        xi: adaptation gain of eq. 27 (Table 1: 10).
        mu: exponent of the switching term, 0 < mu < 1; not in the paper (NOTES.md item 4),
            we take 0.5, the middle of the admissible range.
        delta: regularisation of the negative powers [rad] (NOTES.md item 3).
        boundary: "sgn" (the paper), "sat" or "tanh" in place of sgn(s) in the switching term.
        phi: boundary-layer width for "sat" / "tanh".
        k_bound: fixed bound used in place of ||K_hat||_max when there is no adaptation (NTSMC).
        leakage: sigma-modification rate of the adaptive law [1/s] (0 = eq. 27 as printed).
        k_max: projection bound on |K_hat| per entry [N m] (inf = no projection).
    """

    c1: tuple = (10.0, 10.0)
    c2: tuple = (10.0, 13.5)
    alpha: float = 3.0
    beta: float = 5.0
    eta: float = 0.5
    upsilon: tuple = (50.0, 165.0)
    xi: float = 10.0
    mu: float = 0.5
    delta: float = 1e-3
    boundary: str = "sgn"
    phi: float = 0.05
    k_bound: float = 0.0
    leakage: float = 0.0
    k_max: float = float("inf")

    def __post_init__(self):
        for name in ("c1", "c2"):
            object.__setattr__(self, name, tuple(_vec2(getattr(self, name), name)))
        object.__setattr__(self, "upsilon", tuple(_vec2(self.upsilon, "upsilon", allow_zero=True)))
        _scalar(self.alpha, "alpha", lo=0, lo_open=True)
        _scalar(self.beta, "beta", lo=0, lo_open=True)
        _scalar(self.eta, "eta", lo=0, lo_open=True)
        _scalar(self.xi, "xi", lo=0)
        _scalar(self.mu, "mu", lo=0, hi=1, lo_open=True, hi_open=True)
        _scalar(self.delta, "delta", lo=0, lo_open=True)
        _scalar(self.phi, "phi", lo=0, lo_open=True)
        _scalar(self.k_bound, "k_bound", lo=0)
        _scalar(self.leakage, "leakage", lo=0)
        if not (float(self.k_max) > 0):
            raise ValueError(f"k_max must be > 0, got {self.k_max!r}")
        if self.boundary not in ("sgn", "sat", "tanh"):
            raise ValueError(f"boundary must be one of 'sgn', 'sat', 'tanh', got {self.boundary!r}")


#: A nonsingular option (NOTES.md item 3): 1 < alpha/beta < 2 as the paper's text requires
#: and eta > 1, so no negative power appears and no regularisation is active.
NONSINGULAR = dict(alpha=7.0, beta=5.0, eta=1.5)


class _SMCBase(Controller):
    adaptive = False
    contour = False
    schedulable = {"c1": (0.5, 2.0), "c2": (0.5, 2.0), "upsilon": (0.25, 2.0)}

    def __init__(self, model: TwoLinkArm, dt: float = 1e-3, **params):
        super().__init__(model, dt)
        names = {f.name for f in dataclasses.fields(SMCParams)}
        unknown = sorted(set(params) - names - self._extra_params())
        if unknown:
            raise ValueError(
                f"unknown parameter {unknown[0]!r} for {self.name}; expected one of "
                f"{sorted(names | self._extra_params())}"
            )
        self.p = SMCParams(**{k: v for k, v in params.items() if k in names})
        self.c1 = np.array(self.p.c1)
        self.c2 = np.array(self.p.c2)
        self.upsilon = np.array(self.p.upsilon)
        self.reset(1)

    def _extra_params(self) -> set[str]:
        return set()

    def reset(self, n: int = 1) -> None:
        super().reset(n)
        self.k_hat = np.zeros((self.n, 2))
        self._last: dict[str, np.ndarray] = {}

    def _switch(self, s: np.ndarray) -> np.ndarray:
        p = self.p
        if p.boundary == "sgn":
            sg = np.sign(s)
        elif p.boundary == "sat":
            sg = np.clip(s / p.phi, -1.0, 1.0)
        else:
            sg = np.tanh(s / p.phi)
        return s * np.abs(s) + sg * np.abs(s) ** p.mu

    def _dpow(self, e: np.ndarray, de: np.ndarray, expo: float) -> np.ndarray:
        """d/dt sig(e)^expo = expo |e|^(expo-1) de, regularised below |e| = delta."""
        if expo >= 1.0:
            return expo * np.abs(e) ** (expo - 1.0) * de
        return expo * np.maximum(np.abs(e), self.p.delta) ** (expo - 1.0) * de

    def _contour_term(self, q, dq, ref, jac) -> np.ndarray | None:
        return None

    def compute(self, q, dq, ref: Reference) -> np.ndarray:
        p = self.p
        e = q - ref.qd
        de = dq - ref.dqd
        ab = p.alpha / p.beta
        c1, c2 = self._g("c1", self.c1), self._g("c2", self.c2)
        s = de + c1 * sig(e, ab) + c2 * sig(e, p.eta)
        m = self.model.mass_matrix(q)
        cor = self.model.coriolis_matrix(q, dq)
        g = self.model.gravity(q)
        acc = ref.ddqd - c1 * self._dpow(e, de, ab) - c2 * self._dpow(e, de, p.eta)
        if self.adaptive:
            k_norm = np.max(np.abs(self.k_hat), axis=1, keepdims=True)
        else:
            k_norm = np.full((self.n, 1), p.k_bound)
        k = k_norm + self._g("upsilon", self.upsilon)
        tau = (
            _batch_matvec(m, acc)
            - _batch_matvec(cor, s - dq)
            + g
            + self.k_hat
            - _batch_matvec(m, k * self._switch(s))
        )
        jac = None
        extra = self._contour_term(q, dq, ref, jac)
        if extra is not None:
            tau = tau + extra
        if self.adaptive:
            # Eq. 27, dK_hat/dt = -xi M^-T s, forward Euler at the control period, with optional
            # leakage (sigma-modification) and projection onto |K_hat| <= k_max.
            minv_t = np.linalg.inv(m).transpose(0, 2, 1)
            dk = -p.xi * _batch_matvec(minv_t, s) - p.leakage * self.k_hat
            self.k_hat = np.clip(self.k_hat + self.dt * dk, -p.k_max, p.k_max)
        self._last["s"] = s
        return tau

    def internals(self) -> dict[str, np.ndarray]:
        return {"s": self._last.get("s", np.zeros((self.n, 2))), "k_hat": self.k_hat}

    def config(self) -> dict:
        return {**super().config(), **dataclasses.asdict(self.p)}


class NTSMC(_SMCBase):
    """Eq. 21 with a fixed switching gain k = k_bound + upsilon and no adaptation (K_hat = 0)."""

    name = "NTSMC"


class ANTSMC(_SMCBase):
    """Eq. 24 with the adaptive law eq. 27."""

    name = "ANTSMC"
    adaptive = True


class CCCANTSMC(ANTSMC):
    """Eq. 45: ANTSMC plus the cross-coupled contour term with C_n = ([cx cy] J(q))^T (eq. 44).

    The contour error estimate is eps = [cx cy] J(q) e (eq. 43) and its rate
    d(eps)/dt = [cx cy] J(q) de (the normal is constant on an edge; the J-dot term is second
    order in the error). Sign (NOTES.md item 6): with e = q - qd the term that *reduces* eps is
    tau_c = -(Kp eps + Kd d(eps)/dt) C_n; the paper's printed "+" holds for e = qd - q.
    """

    name = "CCCANTSMC"
    contour = True
    schedulable = {**_SMCBase.schedulable, "kp_c": (0.0, 3.0), "kd_c": (0.0, 3.0)}

    def __init__(self, model: TwoLinkArm, dt: float = 1e-3, kp_c=500.0, kd_c=100.0, **params):
        self.kp_c = _scalar(kp_c, "kp_c", lo=0)
        self.kd_c = _scalar(kd_c, "kd_c", lo=0)
        super().__init__(model, dt, **params)

    def _extra_params(self) -> set[str]:
        return {"kp_c", "kd_c"}

    def _contour_term(self, q, dq, ref, jac) -> np.ndarray:
        if ref.normal is None:
            raise ValueError("CCCANTSMC needs ref.normal (the contour's cross-coupling operator)")
        jac = self.model.jacobian(q)
        n = np.broadcast_to(ref.normal, q.shape)
        cn = np.stack(
            [
                n[:, 0] * jac[:, 0, 0] + n[:, 1] * jac[:, 1, 0],
                n[:, 0] * jac[:, 0, 1] + n[:, 1] * jac[:, 1, 1],
            ],
            axis=1,
        )  # C_n = J^T n, eq. 44
        e = q - ref.qd
        de = dq - ref.dqd
        eps = np.sum(cn * e, axis=1)
        deps = np.sum(cn * de, axis=1)
        kp = self.kp_c * self.gain_scale.get("kp_c", 1.0)
        kd = self.kd_c * self.gain_scale.get("kd_c", 1.0)
        u = kp * eps + kd * deps
        self._last["eps"] = eps
        return -u[:, None] * cn

    def config(self) -> dict:
        return {**super().config(), "kp_c": self.kp_c, "kd_c": self.kd_c}


CONTROLLERS: dict[str, type[Controller]] = {
    "PID": PID,
    "NTSMC": NTSMC,
    "ANTSMC": ANTSMC,
    "CCCANTSMC": CCCANTSMC,
}


def make_controller(name: str, model: TwoLinkArm, dt: float = 1e-3, **params) -> Controller:
    """Build a controller by name; an unknown name lists the valid ones and the nearest.

    ``name`` is one of :data:`CONTROLLERS` or a shipped named configuration
    (:func:`contour_env.control.named.named_controllers`, e.g. ``"CCCANTSMC-tuned"``: its
    controller with its gains, each overridden by an explicit entry of ``params``).
    """
    if name not in CONTROLLERS:
        from contour_env.control.named import named_controllers, resolve_named

        named = named_controllers() if isinstance(name, str) else {}
        if name in named:
            base, params = resolve_named(name, params)
            if base not in CONTROLLERS:
                raise ValueError(
                    f"named controller {name!r}: its controller {base!r} is not one of "
                    f"{', '.join(CONTROLLERS)}"
                )
            return _build(CONTROLLERS[base], model, dt, params)
        import difflib

        valid = [*CONTROLLERS, *named]
        near = difflib.get_close_matches(str(name), valid, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown controller {name!r}{hint}; valid names: {', '.join(valid)}")
    return _build(CONTROLLERS[name], model, dt, params)


def _build(cls: type[Controller], model: TwoLinkArm, dt: float, params: dict) -> Controller:
    """``cls(model, dt, **params)``; a parameter its signature lacks is one line naming it and
    the valid ones (laws taking ``**params``, the sliding-mode ones, check their own)."""
    sig = inspect.signature(cls.__init__).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.values()):
        names = sorted(set(sig) - {"self", "model", "dt"})
        unknown = sorted(set(params) - set(names))
        if unknown:
            raise ValueError(
                f"unknown parameter {unknown[0]!r} for {cls.name}; expected one of {names}"
            )
    return cls(model, dt, **params)


# Keep ``field`` imported for dataclass users extending SMCParams.
_ = field
