"""Batched closed-loop simulation: one code path for one episode and for thousands.

One control tick (DESIGN.md)::

    measured state <- sensor(true q, dq)
    tau_cmd        <- base controller(measured state, reference(t_k)) [+ residual]
    tau_cmd        <- clip(tau_cmd, +-torque limit)        (clipped once)
    tau_applied    <- actuator(tau_cmd)                     (saturation, lag)
    metrics        <- e = q - q_d, exact contour error of FK(q), tau_applied   (sample k)
    q, dq          <- RK4 step of the true plant with tau_applied held, + world forces

The reference is precomputed on the tick grid once per simulator. Metrics accumulate online
(:class:`~contour_env.model.metrics.OnlineMetrics`); full trajectories are kept only when asked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from contour_env.control.laws import Controller, Reference
from contour_env.model.contours import joint_reference
from contour_env.model.metrics import OnlineMetrics
from contour_env.model.plant import TwoLinkArm
from contour_env.model.rng import batch_generators, is_seed
from contour_env.model.scenarios import Scenario

__all__ = [
    "BatchSim",
    "RefGrid",
    "SimResult",
    "TickClock",
    "check_record",
    "check_seeds",
    "sample_episodes",
]


def check_seeds(seeds: Sequence[int]) -> list[int]:
    """``seeds`` as a list of ints; one line naming ``seeds`` unless it is a non-empty sequence
    (a list, a tuple, a ``range``, a 1-D integer array, ...) of integers >= 0 (numpy integers
    too; bools, floats and strings are refused, never rounded or parsed)."""
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, (bool, np.bool_)):
        raise ValueError(
            f"seeds must be a sequence of seeds, e.g. [{seeds}], got the single seed {seeds!r}"
        )
    if (
        isinstance(seeds, (str, bytes, Mapping, bool, np.bool_, np.random.SeedSequence))
        or (isinstance(seeds, np.ndarray) and seeds.ndim != 1)
        or not isinstance(seeds, Iterable)
    ):
        raise ValueError(
            f"seeds must be a sequence of non-negative integers, e.g. [5], got {seeds!r}"
        )
    out = []
    for s in seeds:
        if not is_seed(s):
            raise ValueError(f"seeds must be non-negative integers, got {s!r}")
        out.append(int(s))
    if not out:
        raise ValueError(f"seeds must hold at least one seed, got {seeds!r}")
    return out


def check_record(record: bool) -> bool:
    """``record``, refused in one line unless it is True or False (no truthy strings)."""
    if not isinstance(record, (bool, np.bool_)):
        raise ValueError(f"record must be True or False, got {record!r}")
    return bool(record)


@dataclass
class RefGrid:
    """The reference sampled on the tick grid t_k = k dt, k = 0..K (arrays (K+1, 2))."""

    t: np.ndarray
    pd: np.ndarray
    vd: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    ddqd: np.ndarray
    normal: np.ndarray

    @classmethod
    def build(cls, scenario: Scenario, arm: TwoLinkArm) -> RefGrid:
        k = scenario.n_ticks
        t = np.arange(k + 1) * scenario.dt
        pd, vd, _ = scenario.contour.reference(t)
        qd, dqd, ddqd = joint_reference(arm, scenario.contour, t, elbow=scenario.elbow)
        # Unwrap q1 so a contour crossing the negative x axis gives no 2 pi jump.
        qd = np.unwrap(qd, axis=0)
        normal = scenario.contour.normal(t)
        return cls(t, pd, vd, qd, dqd, ddqd, normal)


@dataclass
class EpisodeDraws:
    """Everything random about a batch of episodes, drawn from their seeds (both engines)."""

    seeds: list[int]
    plant: TwoLinkArm
    world: object
    sensor: object
    actuator: object
    q0: np.ndarray
    dq0: np.ndarray


def sample_episodes(scenario: Scenario, seeds: Sequence[int]) -> EpisodeDraws:
    """Draw the true plant, world, sensor, actuator and initial state of each episode.

    The one place both engines (``BatchSim`` and ``fast.FastBatchSim``) sample from, so the
    same seed is the same episode in either. World, sensor and actuator are reset.
    """
    sc = scenario
    seeds = check_seeds(seeds)
    n = len(seeds)
    gens = batch_generators(seeds)
    true_params = sc.uncertainty.sample([g["uncertainty"] for g in gens], sc.params)
    plant = TwoLinkArm.stacked(true_params)
    world = sc.world.sample(gens)
    world.reset()
    sensor = sc.sensor.sample([g["sensor"] for g in gens])
    actuator = sc.actuator.sample([g["actuator"] for g in gens])
    actuator.reset()
    q0 = np.tile(np.asarray(sc.q0, dtype=float), (n, 1))
    if sc.q0_spread_rad > 0:
        spread = sc.q0_spread_rad
        q0 = q0 + np.stack([g["initial_state"].uniform(-spread, spread, 2) for g in gens], axis=0)
    dq0 = np.tile(np.asarray(sc.dq0, dtype=float), (n, 1))
    sensor.reset(q0, dq0, dt=sc.dt)
    return EpisodeDraws(seeds, plant, world, sensor, actuator, q0, dq0)


@dataclass
class SimResult:
    """Scores per episode (arrays (N,)) and, if recorded, trajectories (N, K, ...)."""

    metrics: dict[str, np.ndarray]
    trajectories: dict[str, np.ndarray] | None
    seeds: list[int]
    diverged: np.ndarray


class TickClock:
    """Time, end of episode and the reference at a tick: shared by both engines.

    Needs ``k`` (ticks done), ``dt``, ``n_ticks`` and ``ref`` (a :class:`RefGrid`).
    """

    @property
    def t(self) -> float:
        return self.k * self.dt

    @property
    def done(self) -> bool:
        return self.k >= self.n_ticks

    def reference(self, k: int | None = None) -> Reference:
        k = self.k if k is None else min(k, self.n_ticks)
        r = self.ref
        return Reference(
            r.qd[k : k + 1],
            r.dqd[k : k + 1],
            r.ddqd[k : k + 1],
            r.pd[k : k + 1],
            r.normal[k : k + 1],
        )


class BatchSim(TickClock):
    """N episodes of one scenario under one base controller, stepped tick by tick.

    Args:
        scenario: the task.
        controller: the base controller (batched; it is reset to N episodes on ``reset``).
        record: keep full trajectories (q, qd, contour error, applied torque, tip position).
    """

    def __init__(self, scenario: Scenario, controller: Controller, record: bool = False):
        self.scenario = scenario
        self.controller = controller
        self.record = check_record(record)
        self.nominal = TwoLinkArm(scenario.params)
        self.ref = RefGrid.build(scenario, self.nominal)
        self.dt = scenario.dt
        self.n_ticks = scenario.n_ticks
        self.n = 0
        self.k = 0

    # ---------------------------------------------------------------- episode start
    def reset(self, seeds: Sequence[int]) -> None:
        ep = sample_episodes(self.scenario, seeds)
        self.seeds, n = ep.seeds, len(ep.seeds)
        self.n = n
        self.plant, self.world, self.sensor, self.actuator = (
            ep.plant,
            ep.world,
            ep.sensor,
            ep.actuator,
        )
        self.q, self.dq = ep.q0, ep.dq0
        self.controller.reset(n)
        self.metrics = OnlineMetrics(n, self.dt)
        self.k = 0
        self.diverged = np.zeros(n, dtype=bool)
        self.limit = np.broadcast_to(self.actuator.torque_limit_nm, (n, 2))
        self._traj: dict[str, list] | None = (
            {k: [] for k in ("q", "qd", "eps", "eps_est", "tau", "p", "pd", "fault")}
            if self.record
            else None
        )
        self.last: dict[str, np.ndarray] = {}

    # ---------------------------------------------------------------- one tick
    def measured(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured ``(q, dq)`` the base controller gets at the next tick (the sensor's
        ``peek``: nothing is advanced)."""
        return self.sensor.peek(self.q, self.dq)

    def tick(
        self,
        residual: np.ndarray | None = None,
        torque_override: np.ndarray | None = None,
        limit_base: bool = False,
    ) -> dict[str, np.ndarray]:
        """Advance all episodes by one control period.

        ``residual`` (N, 2) [N m] is added to the base controller's torque;
        ``torque_override`` (N, 2) replaces it (the base controller is not run). The sum is
        clipped once to the actuator's torque limit; with ``limit_base`` the base torque is
        clipped to the limit first, so that the residual acts on the saturated command.
        Returns this tick's signals.
        """
        if self.done:
            raise RuntimeError("the episode is over: call reset() first")
        k, t = self.k, self.t
        ref = self.reference(k)
        qm, dqm = self.sensor.measure(self.q, self.dq)
        if torque_override is not None:
            tau_base = np.zeros((self.n, 2))
            tau_cmd = np.asarray(torque_override, dtype=float)
        else:
            tau_base = self.controller.compute(qm, dqm, ref)
            if residual is None:
                tau_cmd = tau_base
            elif limit_base:
                tau_cmd = np.clip(tau_base, -self.limit, self.limit) + residual
            else:
                tau_cmd = tau_base + residual
        saturated = np.abs(tau_cmd) >= self.limit  # the command at the limit (per joint)
        tau_cmd = np.clip(tau_cmd, -self.limit, self.limit)
        tau = self.actuator.apply(tau_cmd, self.dt)

        e = self.q - ref.qd
        p = self.nominal.forward_kinematics(self.q)
        eps, _ = self.scenario.contour.exact_error(p)
        self.metrics.update(e, eps, tau, saturated=saturated)
        if self._traj is not None:
            tr = self._traj
            tr["q"].append(self.q.copy())
            tr["qd"].append(np.broadcast_to(ref.qd, (self.n, 2)).copy())
            tr["eps"].append(eps)
            tr["eps_est"].append(np.sum(ref.normal * (p - ref.pd), axis=1))
            tr["tau"].append(tau)
            tr["p"].append(p)
            tr["pd"].append(np.broadcast_to(ref.pd, (self.n, 2)).copy())
            tr["fault"].append(self.world.fault_active(t))

        q, dq = self.plant.rk4_step(
            self.q,
            self.dq,
            tau,
            self.dt,
            substeps=self.scenario.substeps,
            t=t,
            external=self.world.callback(tau),
        )
        bad = ~(np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(dq), axis=1))
        if np.any(bad):
            # Freeze diverged episodes at their last finite state so the batch stays finite.
            self.diverged |= bad
            q = np.where(bad[:, None], self.q, q)
            dq = np.where(bad[:, None], 0.0, dq)
        self.q, self.dq = q, dq
        self.k += 1
        self.last = {"e": e, "eps": eps, "tau": tau, "tau_base": tau_base, "p": p}
        return self.last

    # ---------------------------------------------------------------- whole episodes
    def run(
        self,
        seeds: Sequence[int],
        residual_fn: Callable[[BatchSim], np.ndarray] | None = None,
    ) -> SimResult:
        """Reset and run all ticks; ``residual_fn(sim)`` may add a residual torque per tick."""
        self.reset(seeds)
        while not self.done:
            self.tick(None if residual_fn is None else residual_fn(self))
        return self.result()

    def result(self) -> SimResult:
        traj = None
        if self._traj is not None:
            traj = {k: np.stack(v, axis=1) for k, v in self._traj.items()}
            traj["t"] = self.ref.t[: self.k]
        metrics = self.metrics.result()
        for v in metrics.values():
            v[self.diverged] = np.inf
        return SimResult(metrics, traj, list(self.seeds), self.diverged.copy())
