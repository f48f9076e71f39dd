"""A compiled (numba) twin of :class:`contour_env.engine.numpy_sim.BatchSim`: same episodes, much
faster.

``FastBatchSim(scenario, controller)`` has the public surface of ``BatchSim`` (``reset``,
``tick``, ``run``, ``result``, ``q``, ``dq``, ``k``, ``t``, ``done``, ``n``, ``last``,
``metrics``, ...) plus :meth:`FastBatchSim.advance`, which runs several control ticks in one
compiled call with the residual held. It reproduces ``BatchSim`` tick for tick:

* every random part of an episode is drawn by the specs' own ``sample()`` (the same code as
  ``BatchSim.reset``), and only the resulting arrays go into the kernel, so both paths see the
  same episode for the same seed;
* the reference is ``sim.RefGrid`` (precomputed on the tick grid), the metrics accumulate into
  a :class:`~contour_env.model.metrics.OnlineMetrics` whose ``result()`` gives the scores;
* the kernel performs the floating-point operations of the numpy code in the same order (the
  2x2 inverse of the adaptive law as OpenBLAS's LU does it, with its fused multiply-add). The
  two paths still differ in the last bit where numpy's SIMD ``tanh``, ``expm1`` and ``power``
  round differently from the C library the kernel calls (and ``sqrt`` stands for ``x**0.5``):
  joint angles, contour errors and metrics agree to ~1e-15, torques to ~1e-12 of their scale
  (the sliding-mode laws amplify a 1-ulp difference near s = 0; see ``tests/test_fast.py``).
  Within the fast path, batch vs single episode and serial vs parallel are bit-identical.

Engine layout: two kernels do the work. The SIMD lane kernel of :mod:`contour_env.engine.lanes`
(episodes side by side, blocks of up to 256 across the cores) runs every batch; the scalar kernel
of :mod:`contour_env.engine.kernel` (one episode at a time, its state in registers; a batch is a
loop over episodes, serial or ``numba.prange`` across the cores, ``parallel=None``: prange from
N = 2 on) runs with ``lanes=False``. :mod:`contour_env.engine.tables` builds the contour and
world tables both read. The sensor's state (delay ring, noise chunk, velocity estimate) is the
numpy Sensor's own arrays, advanced in place, so :meth:`FastBatchSim.measured` is the Sensor's
``peek`` as in ``BatchSim``. Memory is O(N) unless ``record=True``.

Supported (anything else raises ``NotImplementedError`` naming the component; see
:func:`supports`): contours ``Polyline`` (sharp or rounded corners), ``Circle`` and
``Lissajous`` (its exact distance by numpy's grid search and Newton refinement, in
:mod:`contour_env.engine.lissajous`; other ``ParametricCurve`` contours are numpy's alone);
friction; sinusoid and step disturbances; the paper fault, loss of effectiveness, bias torque,
stuck joint, torque-limit drop, dropout and no-fault; every sensor (delay, noise, quantisation
or encoder bits, the filtered finite-difference velocity); actuators with limit and lag; the
controllers PID, NTSMC, ANTSMC and CCCANTSMC with every ``SMCParams`` option and
``Controller.gain_scale``. The metrics include ``saturation_share``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numba import get_num_threads

from contour_env.control.laws import ANTSMC, CCCANTSMC, NTSMC, PID, Controller
from contour_env.engine.kernel import LAST_COLS, _run_parallel, _run_serial, _signed_distance
from contour_env.engine.lanes import (
    B_SAT,
    B_SGN,
    B_TANH,
    C_PID,
    C_SMC,
    _run_blocks,
    _run_blocks_serial,
    lane_block,
    run_lanes,
)
from contour_env.engine.notice import first_call_notice
from contour_env.engine.numpy_sim import RefGrid, SimResult, TickClock, sample_episodes
from contour_env.engine.tables import col as _col
from contour_env.engine.tables import contour_tables as _contour_tables
from contour_env.engine.tables import curve_table as _curve_table
from contour_env.engine.tables import world_table as _world_table
from contour_env.model.contours import Circle, Lissajous, Polyline
from contour_env.model.metrics import OnlineMetrics
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario
from contour_env.model.world import (
    BiasTorqueSpec,
    DropoutSpec,
    FrictionSpec,
    LossOfEffectivenessSpec,
    NoFaultSpec,
    PaperFaultSpec,
    SinusoidDisturbanceSpec,
    StepDisturbanceSpec,
    StuckJointSpec,
    TorqueLimitDropSpec,
)

__all__ = ["FastBatchSim", "supports", "unsupported_reason", "fast_simulate"]
# Also importable from here (tests use them): the kernel's distance and the contour tables.
_REEXPORTED = (_signed_distance, _contour_tables)

_NO_SUMS = np.zeros((0, 4))  # _run_kernel's sums when none are asked for
_ARG_GAINS = 12  # the gains' index in _kernel_args

# Batches at least this large use the prange kernel by default: on 2 cores prange halves the
# time of a call already at N = 2 with 10 ticks (the thread start costs ~5 us per call).
PARALLEL_MIN_BATCH = 2


# ---------------------------------------------------------------------------- support
_CONTROLLER_TYPES = (PID, NTSMC, ANTSMC, CCCANTSMC)
_DISTURBANCE_SPECS = (SinusoidDisturbanceSpec, StepDisturbanceSpec)
_FAULT_SPECS = (
    NoFaultSpec,
    PaperFaultSpec,
    LossOfEffectivenessSpec,
    BiasTorqueSpec,
    StuckJointSpec,
    TorqueLimitDropSpec,
    DropoutSpec,
)


def unsupported_reason(scenario: Scenario, controller: Controller) -> str | None:
    """The first component the fast path cannot simulate (a phrase), or None if it can."""
    if type(controller) not in _CONTROLLER_TYPES:
        return (
            f"the controller {type(controller).__name__} (supported: "
            f"{', '.join(c.__name__ for c in _CONTROLLER_TYPES)})"
        )
    if not isinstance(controller.model, TwoLinkArm):
        return f"a controller model of type {type(controller.model).__name__}"
    contour = scenario.contour
    if type(contour) not in (Polyline, Circle, Lissajous):
        return f"the contour {type(contour).__name__} (supported: Polyline, Circle, Lissajous)"
    world = scenario.world
    if world.friction is not None and type(world.friction) is not FrictionSpec:
        return f"the friction {type(world.friction).__name__}"
    for spec in world.disturbances:
        if type(spec) not in _DISTURBANCE_SPECS:
            return (
                f"the disturbance {type(spec).__name__} (supported: "
                f"{', '.join(c.__name__ for c in _DISTURBANCE_SPECS)})"
            )
    for spec in world.faults:
        if type(spec) not in _FAULT_SPECS:
            return f"the fault {type(spec).__name__}"
    return None


def supports(scenario: Scenario, controller: Controller, release: str | None = None) -> bool:
    """Whether :class:`FastBatchSim` can run ``scenario`` with ``controller``; with
    ``release="v0.1"``, whether release 0.1's compiled engine could (it had no noisy sensors and
    no Lissajous contours), the one place the ``"v0.1"`` engine's numpy fallback is decided."""
    if release == "v0.1" and (scenario.sensor.noisy or type(scenario.contour) is Lissajous):
        return False
    return unsupported_reason(scenario, controller) is None


# ---------------------------------------------------------------------------- simulator
class FastBatchSim(TickClock):
    """N episodes of one scenario under one base controller, compiled (see the module doc).

    Args:
        scenario: the task.
        controller: the base controller; its internal state (``k_hat`` / ``integral``) and
            ``internals()`` are kept in step with the kernel after every call.
        record: keep full trajectories (as ``BatchSim``).
        parallel: run episodes across cores with ``numba.prange``; None picks it for batches
            of ``PARALLEL_MIN_BATCH`` or more when numba has more than one thread.
        lanes: run on the SIMD lane kernel of :mod:`contour_env.engine.lanes`: None or True
            (default None); False: the scalar kernel of :mod:`contour_env.engine.kernel`;
            ``"v0.1"``: the kernel release 0.1 chose (the scalar one for a batch with sensing
            delay, quantisation or an arc in its contour, the lanes otherwise), so the v1
            suite's episodes are those its published numbers came from (see
            :data:`contour_env.engine.ENGINES`).

    Raises:
        NotImplementedError: naming the first component the fast path does not support.
    """

    def __init__(
        self,
        scenario: Scenario,
        controller: Controller,
        record: bool = False,
        parallel: bool | None = None,
        lanes: bool | str | None = None,
    ):
        if lanes not in (None, True, False, "v0.1"):
            raise ValueError(f"lanes must be None, True, False or 'v0.1', got {lanes!r}")
        reason = unsupported_reason(scenario, controller)
        if reason is not None:
            raise NotImplementedError(
                f"FastBatchSim does not support {reason}; use contour_env.engine.numpy_sim.BatchSim"
            )
        self.scenario = scenario
        self.controller = controller
        self.record = bool(record)
        self.parallel = parallel
        self.lanes = lanes
        self.nominal = TwoLinkArm(scenario.params)
        self.ref = RefGrid.build(scenario, self.nominal)
        r = self.ref
        self._REF = np.ascontiguousarray(
            np.concatenate([r.qd, r.dqd, r.ddqd, r.pd, r.normal], axis=1)
        )
        self._LN, self._JN, self._AR, self._n_lines = _contour_tables(scenario.contour)
        self._CV = _curve_table(scenario.contour)
        self.dt = scenario.dt
        self.n_ticks = scenario.n_ticks
        self.n = 0
        self.k = 0
        self._setup_controller()

    # ---------------------------------------------------------------- controller constants
    def _setup_controller(self) -> None:
        c = self.controller
        cfl = np.zeros(14)
        cin = np.zeros(13, dtype=np.int64)  # 9..12: the sensor's (set on reset)
        cfl[11] = c.dt
        m = c.model
        cfl[12], cfl[13] = float(m.params.L1), float(m.params.L2)
        if isinstance(c, PID):
            cin[0] = C_PID
        else:
            p = c.p
            ab = p.alpha / p.beta
            cin[0] = C_SMC
            cin[1] = int(c.adaptive)
            cin[2] = int(c.contour)
            cin[3] = {"sgn": B_SGN, "sat": B_SAT, "tanh": B_TANH}[p.boundary]
            cin[4] = int(ab == 0.5)
            cin[5] = int(p.eta == 0.5)
            cin[6] = int(p.mu == 0.5)
            cin[7] = int(ab >= 1.0)
            cin[8] = int(p.eta >= 1.0)
            cfl[0:11] = [ab, ab - 1.0, p.eta, p.eta - 1.0, p.mu, p.delta, p.phi, p.k_bound,
                         p.xi, p.leakage, float(p.k_max)]  # fmt: skip
        self._cfl = cfl
        self._cin = cin

    def _gains(self) -> np.ndarray:
        """(N, 8) effective gains for this call, ``Controller._g`` applied (numpy, exact)."""
        c, n = self.controller, self.n
        if not c.gain_scale and self._G_base is not None:
            return self._G_base
        g = np.zeros((n, 8))
        if isinstance(c, PID):
            names = (("kp", c.kp), ("ki", c.ki), ("kd", c.kd))
        else:
            names = (("c1", c.c1), ("c2", c.c2), ("upsilon", c.upsilon))
        for j, (name, value) in enumerate(names):
            g[:, 2 * j : 2 * j + 2] = np.broadcast_to(c._g(name, value), (n, 2))
        if isinstance(c, CCCANTSMC):
            g[:, 6] = _col(c.kp_c * c.gain_scale.get("kp_c", 1.0), n)
            g[:, 7] = _col(c.kd_c * c.gain_scale.get("kd_c", 1.0), n)
        if not c.gain_scale:
            self._G_base = g
        return g

    # ---------------------------------------------------------------- episode start
    def reset(self, seeds: Sequence[int]) -> None:
        """Start ``len(seeds)`` episodes; draws exactly what ``BatchSim.reset`` draws."""
        sc = self.scenario
        ep = sample_episodes(sc, seeds)
        self.seeds, n = ep.seeds, len(ep.seeds)
        self.n = n
        self.plant, self.world, self.sensor, self.actuator = (
            ep.plant,
            ep.world,
            ep.sensor,
            ep.actuator,
        )
        q0, dq0 = ep.q0, ep.dq0
        self.controller.reset(n)
        self.metrics = OnlineMetrics(n, self.dt)
        self.k = 0
        self.limit = np.broadcast_to(self.actuator.torque_limit_nm, (n, 2))

        # Kernel arrays.
        self._X = np.zeros((n, 8))
        self._X[:, 0:2] = q0
        self._X[:, 2:4] = dq0
        self._LT = np.zeros((n, 2))
        pp = np.empty((n, 10))
        for j, name in enumerate(("_a", "_b", "_d", "_g1", "_g2")):
            pp[:, j] = _col(getattr(self.plant, name), n)
            pp[:, 5 + j] = _col(getattr(self.controller.model, name), n)
        self._PP = pp
        self._kind, self._off, self._W = _world_table(self.world, n)
        self._S = np.zeros_like(self._W)
        self._setup_sensor()
        act = self.actuator
        # Fresh writable arrays throughout: a read-only view would be another numba signature
        # (another compilation).
        self._lim = np.array(self.limit, dtype=float)
        if act.time_constant_s is None:
            self._alpha = np.zeros((n, 2))
            self._has_lag = False
        else:
            self._alpha = -np.expm1(-self.dt / act.time_constant_s)
            self._has_lag = True
        self._R0 = np.zeros((n, 2))
        self.metrics.sat_known = True  # the kernels count the saturated ticks
        self.diverged = np.zeros(n, dtype=bool)
        self._LAST = np.zeros((n, LAST_COLS))
        self._G_base = None
        t = self.n_ticks if self.record else 1
        m = n if self.record else 1
        self._RQ = np.zeros((m, t, 2))
        self._RE = np.zeros((m, t, 2))
        self._RT = np.zeros((m, t, 2))
        self._RP = np.zeros((m, t, 2))
        self._RF = np.zeros((m, t), dtype=bool)
        self.last: dict[str, np.ndarray] = {}
        self._sum_call = None  # advance_sums' argument list (of these arrays)
        self._ctrl_in_x = False  # whether the controller's state is only in the kernel's arrays
        self._ctrl_mode = 0

    def _setup_sensor(self) -> None:
        """The sensor's arrays for the kernels. The delay ring, the velocity estimate's state
        and the noise are the Sensor's own arrays, advanced in place by the kernels (its write
        index and noise position by :meth:`advance`), so ``sensor.peek`` stays exact."""
        sen, n = self.sensor, self.n
        kmax = int(sen.delay_ticks.max())
        self._delay = np.array(sen.delay_ticks, dtype=np.int64)
        quant = np.zeros((n, 4))
        quant[:, 0:2] = sen._qstep
        quant[:, 2:4] = sen._qmask
        self._quant = quant
        self._noisy = bool(sen._noisy)
        self._noise = sen._noise if self._noisy else np.zeros((1, 1, 4))
        self._std = np.ascontiguousarray(sen._std) if self._noisy else np.zeros((1, 4))
        fd = sen.estimates_velocity
        if fd:  # contiguous float64 arrays: one numba signature
            sen._qprev = np.ascontiguousarray(sen._qprev, dtype=float)
            sen._v = np.ascontiguousarray(sen._v, dtype=float)
            self._valpha = np.ascontiguousarray(sen.velocity_alpha, dtype=float)
        else:
            self._valpha = np.zeros((n, 2))
        self._cin = self._cin.copy()
        self._cin[9:13] = kmax, int(sen._quant), int(self._noisy), int(fd)

    # ---------------------------------------------------------------- state
    def measured(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured ``(q, dq)`` the base controller gets at the next tick (as
        ``BatchSim.measured``: the sensor's ``peek``, nothing is advanced)."""
        return self.sensor.peek(self.q, self.dq)

    @property
    def q(self) -> np.ndarray:
        """True joint angles (N, 2) (a copy)."""
        return self._X[:, 0:2].copy()

    @q.setter
    def q(self, value) -> None:
        self._X[:, 0:2] = value

    @property
    def dq(self) -> np.ndarray:
        """True joint velocities (N, 2) (a copy)."""
        return self._X[:, 2:4].copy()

    @dq.setter
    def dq(self, value) -> None:
        self._X[:, 2:4] = value

    # ---------------------------------------------------------------- ticks
    def _use_lanes(self) -> bool:
        """Whether this batch runs on the lane kernel (see contour_env.engine.lanes): every
        supported scenario does, unless ``lanes=False`` (or, with ``lanes="v0.1"``, where
        release 0.1 ran the scalar kernel: sensing delay, quantisation, arcs)."""
        if self.lanes == "v0.1":
            return (
                self._cin[9] == 0
                and self._cin[10] == 0
                and self._AR.shape[0] == 0
                and self._n_lines > 0
            )
        return self.lanes is not False

    def tick(
        self,
        residual: np.ndarray | None = None,
        torque_override: np.ndarray | None = None,
        limit_base: bool = False,
    ) -> dict[str, np.ndarray]:
        """Advance all episodes by one control period (as ``BatchSim.tick``)."""
        return self.advance(1, residual, torque_override, limit_base)

    def advance(
        self,
        n_ticks: int,
        residual: np.ndarray | None = None,
        torque_override: np.ndarray | None = None,
        limit_base: bool = False,
    ) -> dict[str, np.ndarray]:
        """Run ``n_ticks`` control ticks in one compiled call (fewer if the episode ends).

        ``residual`` / ``torque_override`` (N, 2) are held over all of them; equal to
        ``n_ticks`` calls of ``tick`` with the same arguments (``limit_base``: the residual is
        added to the base torque clipped to the limit). Returns ``last``, the signals of the
        final tick.
        """
        if self.done:
            raise RuntimeError("the episode is over: call reset() first")
        if int(n_ticks) != n_ticks or n_ticks < 1:
            raise ValueError(f"n_ticks must be an integer >= 1, got {n_ticks!r}")
        m = min(int(n_ticks), self.n_ticks - self.k)
        mode, r = self._command(residual, torque_override, limit_base)
        self._ticks(m, mode, r, _NO_SUMS)
        return self.last

    @property
    def last(self) -> dict[str, np.ndarray]:
        """The signals of the last tick (as ``BatchSim.last``: copies), built when read."""
        if self._last is None:
            L = self._LAST
            self._last = {
                "e": L[:, 0:2].copy(),
                "eps": L[:, 2].copy(),
                "tau": L[:, 3:5].copy(),
                "tau_base": L[:, 5:7].copy(),
                "p": L[:, 7:9].copy(),
            }
        return self._last

    @last.setter
    def last(self, value: dict[str, np.ndarray]) -> None:
        self._last = value

    def advance_sums(self, n_ticks: int, mode: int, r: np.ndarray, sums: np.ndarray) -> None:
        """The env's agent step (``contour_env.envs.fast_step``): ``n_ticks`` ticks as
        :meth:`advance` runs them (``mode``: 0 base, 1 + residual ``r``, 2 override ``r``,
        3 + residual after the limit; ``r`` (N, 2) float64), adding to ``sums`` (N, 4) the
        reward's sums over them (:meth:`_run_kernel`). Lane kernel only. The base
        controller's state stays in the kernel's arrays until :meth:`sync_controller` (or the
        next :meth:`advance`) copies it to the controller: an env step reads it from there."""
        if self.done:
            raise RuntimeError("the episode is over: call reset() first")
        m = min(int(n_ticks), self.n_ticks - self.k)
        call = self._sum_call
        if call is None or call[0][call[1]] is not r or call[0][call[1] - 1] != mode:
            call = self._sum_call = self._lane_call(mode, r)
        a, _, fn, block = call
        ctrl = self.controller
        if not self._ctrl_in_x:
            self._X[:, 4:6] = ctrl.integral if isinstance(ctrl, PID) else ctrl.k_hat
        if ctrl.gain_scale:
            a[_ARG_GAINS] = self._gains()
        sen, met, done, acc0 = self.sensor, self.metrics, 0, 1
        nring = sen._ring.shape[0]
        while done < m:  # as _ticks, on the argument list built once
            steps = m - done
            if self._noisy:
                if sen._pos >= sen.noise_chunk:
                    sen._refill()
                steps = min(steps, sen.noise_chunk - sen._pos)
            a[0], a[1], a[2], a[3] = steps, self.k, met.count, sen._w
            a[4] = sen._pos if self._noisy else 0
            fn(*a, sums, acc0, block)
            self.k += steps
            met.count += steps
            sen._w = (sen._w + steps) % nring
            if self._noisy:
                sen._pos += steps
            done += steps
            acc0 = 0
        met._last_tau = self._LT
        self._ctrl_in_x, self._ctrl_mode = True, mode
        self._last = None

    def sync_controller(self) -> None:
        """Copy the base controller's state and last signals from the kernel's arrays to it,
        after :meth:`advance_sums` (as every :meth:`advance` does)."""
        if self._ctrl_in_x:
            self._ctrl_in_x = False
            self._sync_controller(self._ctrl_mode)

    def _lane_call(self, mode: int, r: np.ndarray) -> tuple[list, int, Callable, int]:
        """The lane kernel's argument list for :meth:`advance_sums` (the arrays are this
        episode batch's own, updated in place; the caller sets the tick counters, and the
        gains where they are scheduled), the index of ``r`` in it, the kernel and its block."""
        if not self._use_lanes():
            raise ValueError("advance_sums needs the lane kernel (lanes=False was asked for)")
        parallel = self.parallel
        if parallel is None:
            parallel = self.n >= PARALLEL_MIN_BATCH and get_num_threads() > 1
        a = list(self._kernel_args(0, mode, r))
        if np.shape(a[_ARG_GAINS]) != (self.n, 8):  # the place advance_sums updates
            raise RuntimeError("FastBatchSim._kernel_args moved the gains: fix _ARG_GAINS")
        ir = next(i for i, x in enumerate(a) if x is r)
        fn = _run_blocks if parallel else _run_blocks_serial
        first_call_notice(fn)
        return a, ir, fn, lane_block(self.n, bool(parallel))

    def _ticks(self, m: int, mode: int, r: np.ndarray, sums: np.ndarray) -> None:
        """``m`` ticks in kernel calls of at most one noise chunk each (controller synced)."""
        self.sync_controller()
        ctrl = self.controller
        self._X[:, 4:6] = ctrl.integral if isinstance(ctrl, PID) else ctrl.k_hat
        sen, done = self.sensor, 0
        acc0 = 1 if sums.shape[0] else -1  # the first tick's state is the step's start
        while done < m:  # one kernel call per chunk of the sensor's noise
            steps = m - done
            if self._noisy:
                if sen._pos >= sen.noise_chunk:
                    sen._refill()  # the draws Sensor.measure makes, in its order
                steps = min(steps, sen.noise_chunk - sen._pos)
            self._run_kernel(steps, mode, r, sums, acc0)
            self.k += steps
            self.metrics.count += steps
            sen._w = (sen._w + steps) % sen._ring.shape[0]
            if self._noisy:
                sen._pos += steps
            done += steps
            acc0 = 0 if acc0 >= 0 else acc0
        self.metrics._last_tau = self._LT
        self._sync_controller(mode)
        self._last = None  # ``last`` is built from _LAST when read

    def _command(self, residual, torque_override, limit_base) -> tuple[int, np.ndarray]:
        """The kernel's mode (0 base, 1 + residual, 2 override, 3 + residual after the limit)
        and its (N, 2) residual or override torque."""
        if torque_override is not None:
            mode, r = 2, torque_override
        elif residual is not None:
            mode, r = (3 if limit_base else 1), residual
        else:
            return 0, self._R0
        return mode, np.array(np.broadcast_to(np.asarray(r, dtype=float), (self.n, 2)), dtype=float)

    def _sync_controller(self, mode: int) -> None:
        """The controller's state and last signals from the kernel's, as after its compute()."""
        ctrl, L = self.controller, self._LAST
        if isinstance(ctrl, PID):
            ctrl.integral = self._X[:, 4:6].copy()
            if mode != 2:
                ctrl._last = {"e": L[:, 9:11].copy()}
        else:
            ctrl.k_hat = self._X[:, 4:6].copy()
            if mode != 2:
                ctrl._last["s"] = L[:, 9:11].copy()
                if ctrl.contour:
                    ctrl._last["eps"] = L[:, 11].copy()

    def _run_kernel(
        self, m: int, mode: int, r: np.ndarray, sums: np.ndarray = _NO_SUMS, acc0: int = -1
    ) -> None:
        """``m`` ticks from tick ``k`` on the lane or the scalar kernel (state in place).

        ``acc0 >= 0`` (lane kernel only): add to ``sums`` (N, 4) the env's reward sums over the
        ticks (:data:`contour_env.engine.lanes._AW`: ``|eps|`` and ``|e1| + |e2|`` from the
        call's tick ``acc0`` on, ``tau1^2`` and ``tau2^2`` of every tick)."""
        parallel = self.parallel
        if parallel is None:
            parallel = self.n >= PARALLEL_MIN_BATCH and get_num_threads() > 1
        args = self._kernel_args(m, mode, r)
        if self._use_lanes():
            first_call_notice(_run_blocks if parallel else _run_blocks_serial)
            run_lanes(*args, sums, int(acc0), parallel=bool(parallel))
        else:
            if acc0 >= 0:
                raise ValueError("reward sums need the lane kernel (lanes=False was asked for)")
            first_call_notice(_run_parallel if parallel else _run_serial)
            (_run_parallel if parallel else _run_serial)(*args)

    def _kernel_args(self, m: int, mode: int, r: np.ndarray) -> tuple:
        """Both kernels' arguments for ``m`` ticks from tick ``k`` (the lane kernel's reward
        sums and block follow them)."""
        met, sen = self.metrics, self.sensor
        args = (
            m, self.k, met.count, sen._w, sen._pos if self._noisy else 0, float(self.dt),
            int(self.scenario.substeps), self._X, self._LT, self._PP, self._cfl, self._cin,
            self._gains(), self._kind, self._off, self._W, self._S, self._delay, sen._ring,
            self._noise, self._std, self._quant, sen._qprev, sen._v, self._valpha, self._lim,
            self._alpha, self._has_lag, self._REF, self._LN, self._JN, self._AR, self._CV,
            self._n_lines,
            float(self.nominal.params.L1), float(self.nominal.params.L2), mode, r, met.e2,
            met.eps2, met.eps_max, met.tau2, met.tv, met.sat, self.diverged, self._LAST,
            self.record, self._RQ, self._RE, self._RT, self._RP, self._RF,
        )  # fmt: skip
        return args

    # ---------------------------------------------------------------- whole episodes
    def run(
        self,
        seeds: Sequence[int],
        residual_fn: Callable[[FastBatchSim], np.ndarray] | None = None,
    ) -> SimResult:
        """Reset and run all ticks (one compiled call unless ``residual_fn`` is given)."""
        self.reset(seeds)
        if residual_fn is None:
            self.advance(self.n_ticks)
        else:
            while not self.done:
                self.tick(residual_fn(self))
        return self.result()

    def result(self) -> SimResult:
        traj = None
        if self.record:
            k, n = self.k, self.n
            r = self.ref
            traj = {
                "q": self._RQ[:, :k].copy(),
                "qd": np.broadcast_to(r.qd[:k], (n, k, 2)).copy(),
                "eps": self._RE[:, :k, 0].copy(),
                "eps_est": self._RE[:, :k, 1].copy(),
                "tau": self._RT[:, :k].copy(),
                "p": self._RP[:, :k].copy(),
                "pd": np.broadcast_to(r.pd[:k], (n, k, 2)).copy(),
                "fault": self._RF[:, :k].copy(),
                "t": r.t[:k],
            }
        metrics = self.metrics.result()
        for v in metrics.values():
            v[self.diverged] = np.inf
        return SimResult(metrics, traj, list(self.seeds), self.diverged.copy())


def fast_simulate(
    scenario: Scenario,
    controller: Controller,
    seeds: Sequence[int] = (0,),
    record: bool = False,
) -> SimResult:
    """``sim.simulate`` on the fast path."""
    return FastBatchSim(scenario, controller, record=record).run(seeds)
