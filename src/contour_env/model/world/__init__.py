"""What the world does to the arm: friction, disturbance torque, faults, model mismatch,
sensors and actuators.

The package is split by concern; every public name is re-exported here, so
``contour_env.model.world.X`` (and a scenario file's spec ``type``) works for all of them:

* :mod:`.specs`: specs and ranges (``Range``, ``JointRange``, :func:`per_joint`, the validation
  helpers, the per-episode draws, the spec base and :func:`spec_from_dict`);
* :mod:`.forces`: the force base, friction, disturbance torques and model mismatch
  (:class:`UncertaintySpec`);
* :mod:`.faults`: the fault library (paper eq. 7-9 and the suite's faults);
* :mod:`.sensing`: sensors and actuators;
* :mod:`.composite`: :class:`WorldSpec` and :class:`World`, which sum them.

Sign convention
---------------
Every force here is a generalised force ADDED to the applied joint torque::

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

Ranges (fixed values or ``(lo, hi)`` pairs, per joint or shared, and the fixed draw layout) are
described in :mod:`.specs`.
"""

from contour_env.model.world.composite import World, WorldSpec
from contour_env.model.world.faults import (
    DEFAULT_SIGMA_PER_S,
    PAPER_FAULT_ONSET_S,
    BiasTorque,
    BiasTorqueSpec,
    Dropout,
    DropoutSpec,
    Faults,
    LossOfEffectiveness,
    LossOfEffectivenessSpec,
    NoFault,
    NoFaultSpec,
    PaperFault,
    PaperFaultSpec,
    StuckJoint,
    StuckJointSpec,
    TorqueLimitDrop,
    TorqueLimitDropSpec,
    fault_profile,
)
from contour_env.model.world.forces import (
    Disturbances,
    Friction,
    FrictionSpec,
    NoiseDisturbance,
    NoiseDisturbanceSpec,
    SinusoidDisturbance,
    SinusoidDisturbanceSpec,
    StepDisturbance,
    StepDisturbanceSpec,
    UncertaintySpec,
)
from contour_env.model.world.sensing import Actuator, ActuatorSpec, Sensor, SensorSpec
from contour_env.model.world.specs import JointRange, Range, per_joint, spec_from_dict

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
