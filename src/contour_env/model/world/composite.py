"""The composite: :class:`WorldSpec` (friction, disturbances and faults of a scenario) and the
:class:`World` instance that sums their forces."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contour_env.model.world.faults import (
    BiasTorqueSpec,
    DropoutSpec,
    Faults,
    LossOfEffectivenessSpec,
    NoFaultSpec,
    PaperFaultSpec,
    StuckJointSpec,
    TorqueLimitDropSpec,
)
from contour_env.model.world.forces import (
    Disturbances,
    Friction,
    FrictionSpec,
    NoiseDisturbanceSpec,
    SinusoidDisturbanceSpec,
    StepDisturbanceSpec,
    _Force,
)
from contour_env.model.world.specs import _set, _Spec, spec_from_dict

__all__ = ["WorldSpec", "World"]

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
