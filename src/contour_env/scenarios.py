"""Named scenarios: the contour, the world, the sensors and actuators, the initial state.

A :class:`Scenario` is a frozen description. Everything random in it (mismatch, fault onset,
noise, ...) is drawn per episode from that episode's seed when a simulation is reset, so a
scenario plus a seed is one reproducible episode.

The ``paper`` scenario (Experiments section of the paper, with the gaps of NOTES.md filled):

* the triangle (0.3, 0.1) -> (0.1, 0.3) -> (0.1, 0.1) -> (0.3, 0.1) m, 1 s per edge, 3 s,
  control period 1 ms, q(0) = [0.3, 0.3] rad, dq(0) = 0, elbow q2 > 0;
* the experiment fault on joint 1 from Tf = 1.5 s (sigma: :data:`world.DEFAULT_SIGMA_PER_S`);
* the lumped uncertainty phi of eq. 3 (NOTES.md item 7), fixed so the scenario is
  deterministic: the true plant's masses and inertias are 10 % above the nominal model's,
  joint friction 0.5 N m s/rad viscous + 0.3 N m Coulomb, and an external disturbance torque
  2 sin(2 pi t) N m on each joint;
* a torque limit of 1000 N m per joint. The paper gives none, but without one the sliding-mode
  laws diverge in sampled data at 1 ms from q(0) = [0.3, 0.3]: the initial |s| is ~10-20 and
  the s|s| switching term needs T k |s| < 2 (k = upsilon = 165 on joint 2) to be stable. The
  limit binds only in the first tens of milliseconds; the README reports how the results move
  with it.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field

import numpy as np

from contour_env.contours import Contour, check_reachable, paper_triangle
from contour_env.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm
from contour_env.world import (
    ActuatorSpec,
    FrictionSpec,
    PaperFaultSpec,
    SensorSpec,
    SinusoidDisturbanceSpec,
    UncertaintySpec,
    WorldSpec,
)

__all__ = ["Scenario", "SCENARIOS", "get_scenario", "register_scenario", "paper_scenario"]


@dataclass(frozen=True)
class Scenario:
    """One task: contour, world, sensors, actuators, initial state and timing.

    Attributes:
        name: registry name.
        contour: the reference path and timing law.
        params: the controllers' nominal model.
        uncertainty: mismatch between the nominal model and the true plant (per episode).
        world: friction, disturbance torques and faults.
        sensor, actuator: ideal by default.
        q0, dq0: initial joint state [rad, rad/s]; ``q0_spread_rad`` adds a uniform per-episode
            offset in [-spread, spread] to each joint.
        dt: control period [s]; ``substeps`` RK4 steps of the true plant per period.
        duration_s: episode length (default: the contour's duration).
        elbow: the inverse-kinematics branch of the reference (+1: q2 > 0).
        description: one line for tables.
    """

    name: str
    contour: Contour
    params: ArmParams = DEFAULT_PARAMS
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)
    world: WorldSpec = field(default_factory=WorldSpec)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    actuator: ActuatorSpec = field(default_factory=ActuatorSpec)
    q0: tuple[float, float] = (0.3, 0.3)
    dq0: tuple[float, float] = (0.0, 0.0)
    q0_spread_rad: float = 0.0
    dt: float = 1e-3
    substeps: int = 1
    duration_s: float | None = None
    elbow: int = 1
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.contour, Contour):
            raise ValueError(f"Scenario.contour must be a Contour, got {self.contour!r}")
        for name in ("q0", "dq0"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise ValueError(f"Scenario.{name} must be two finite numbers, got {v.tolist()}")
            object.__setattr__(self, name, (float(v[0]), float(v[1])))
        if not (self.dt > 0 and np.isfinite(self.dt)):
            raise ValueError(f"Scenario.dt must be > 0, got {self.dt!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"Scenario.substeps must be an integer >= 1, got {self.substeps!r}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"Scenario.duration_s must be > 0, got {self.duration_s!r}")
        if not self.q0_spread_rad >= 0:
            raise ValueError(f"Scenario.q0_spread_rad must be >= 0, got {self.q0_spread_rad!r}")
        if self.elbow not in (1, -1):
            raise ValueError(f"Scenario.elbow must be +1 or -1, got {self.elbow!r}")
        # A contour the arm cannot follow is rejected here, not mid-episode.
        try:
            check_reachable(TwoLinkArm(self.params), self.contour, elbow=self.elbow)
        except ValueError as exc:
            raise ValueError(f"scenario {self.name!r}: {exc}") from None

    @property
    def horizon_s(self) -> float:
        return self.contour.duration_s if self.duration_s is None else self.duration_s

    @property
    def n_ticks(self) -> int:
        """Number of control ticks of an episode (samples of the metrics, eq. 46)."""
        return int(round(self.horizon_s / self.dt))

    def replace(self, **changes) -> Scenario:
        return dataclasses.replace(self, **changes)


def paper_scenario(faults: bool = True) -> Scenario:
    """The paper's experiment (see the module docstring); ``faults=False`` drops the fault."""
    world = WorldSpec(
        friction=FrictionSpec(viscous_nm_s=0.5, coulomb_nm=0.3),
        disturbances=(SinusoidDisturbanceSpec(amplitude_nm=2.0, frequency_hz=1.0),),
        faults=(PaperFaultSpec(),) if faults else (),
    )
    return Scenario(
        name="paper" if faults else "paper_nofault",
        contour=paper_triangle(),
        uncertainty=UncertaintySpec(mass_scale=1.1, inertia_scale=1.1),
        world=world,
        actuator=ActuatorSpec(torque_limit_nm=1000.0),
        description="the paper's triangle, fault on joint 1 from 1.5 s"
        if faults
        else "the paper's triangle without the fault",
    )


SCENARIOS: dict[str, Scenario] = {}


def register_scenario(scenario: Scenario, overwrite: bool = False) -> None:
    if scenario.name in SCENARIOS and not overwrite:
        raise ValueError(f"a scenario named {scenario.name!r} is already registered")
    SCENARIOS[scenario.name] = scenario


def get_scenario(name: str | Scenario) -> Scenario:
    """A registered scenario by name; an unknown name lists the valid names and the nearest."""
    if isinstance(name, Scenario):
        return name
    if name not in SCENARIOS:
        near = difflib.get_close_matches(str(name), list(SCENARIOS), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(
            f"unknown scenario {name!r}{hint}; valid names: {', '.join(sorted(SCENARIOS))}"
        )
    return SCENARIOS[name]


register_scenario(paper_scenario(True))
register_scenario(paper_scenario(False))
