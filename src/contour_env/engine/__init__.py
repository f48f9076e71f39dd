"""The engines that step the plant under a controller, tick by tick, for a batch of episodes.

* :mod:`~contour_env.engine.numpy_sim`: ``BatchSim``, the reference simulator in numpy, and the
  pieces every engine shares (``RefGrid``, ``TickClock``, ``sample_episodes``, ``SimResult``);
* :mod:`~contour_env.engine.compiled`: ``FastBatchSim``, the same episodes compiled with numba;
* :mod:`~contour_env.engine.lanes`: its SIMD lane kernel (episodes side by side, the default);
* :mod:`~contour_env.engine.kernel`: its scalar kernel (one episode at a time);
* :mod:`~contour_env.engine.tables`: the contour and world tables both kernels read;
* :mod:`~contour_env.engine.lissajous`: both kernels' exact distance to a Lissajous contour;
* :mod:`~contour_env.engine.fastmath`: ``fma``, ``sincos``, ``tanh``, ... the lane kernel
  inlines (branch-free, within a few ulp of the C library);
* :mod:`~contour_env.engine.notice`: the one line logged before a kernel compiles on a cold
  numba cache.

:func:`make_sim` is the one front door; it imports the compiled engine only when asked for, so
``numpy_sim`` never imports ``compiled`` (the dependency runs one way).
"""

from __future__ import annotations

from collections.abc import Sequence

from contour_env.control.laws import Controller, make_controller
from contour_env.engine.numpy_sim import BatchSim, SimResult, check_record, check_seeds
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario

__all__ = ["ENGINES", "BatchSim", "SimResult", "make_sim", "simulate"]

#: "numpy": BatchSim; "fast": FastBatchSim (raises where unsupported); "auto": FastBatchSim
#: where it supports the scenario and controller, numpy otherwise; "v0.1": the engine and
#: kernel release 0.1 picked (numpy for a noisy sensor, the compiled scalar kernel for sensing
#: delay, quantisation or arcs, the lanes otherwise). The engines agree to the last bits, but
#: a chaotic episode (v1's ``tri_delay`` under the tuned gains) turns last bits into
#: millimetres, so the v1 suite is scored with "v0.1" to reproduce its published numbers.
ENGINES = ("numpy", "fast", "auto", "v0.1")


def make_sim(
    scenario: str | Scenario,
    controller: str | Controller,
    record: bool = False,
    engine: str = "numpy",
    parallel: bool | None = False,
):
    """A simulator: ``BatchSim`` ("numpy"), the compiled ``FastBatchSim`` ("fast"), or the
    compiled one where it supports the scenario and controller and numpy otherwise ("auto").

    ``scenario``: a registered name or a :class:`Scenario`; ``controller``: a
    :class:`Controller` or a name :func:`~contour_env.control.laws.make_controller` knows
    (``"CCCANTSMC-tuned"`` too), built on the scenario's nominal model and period. Both
    engines give the same episodes (joint angles and contour errors to ~1e-15, torques to
    ~1e-10 of their scale; see ``contour_env.engine.compiled``).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    record = check_record(record)
    scenario, controller = _named(scenario, controller)
    if engine in ("fast", "auto", "v0.1"):
        from contour_env.engine import compiled as fast

        release = "v0.1" if engine == "v0.1" else None
        if engine == "fast" or fast.supports(scenario, controller, release=release):
            lanes = "v0.1" if engine == "v0.1" else None
            return fast.FastBatchSim(
                scenario, controller, record=record, parallel=parallel, lanes=lanes
            )
    return BatchSim(scenario, controller, record=record)


def _named(scenario: str | Scenario, controller: str | Controller) -> tuple[Scenario, Controller]:
    """The scenario and controller objects for names (objects pass through)."""
    scenario = get_scenario(scenario)
    if isinstance(controller, str):
        controller = make_controller(controller, TwoLinkArm(scenario.params), scenario.dt)
    return scenario, controller


def simulate(
    scenario: str | Scenario,
    controller: str | Controller,
    seeds: Sequence[int] = (0,),
    record: bool = False,
    engine: str = "numpy",
) -> SimResult:
    """Run ``len(seeds)`` episodes of ``scenario`` with ``controller`` as one batch.

    ``scenario``, ``controller`` and ``engine`` as in :func:`make_sim` (the compiled engine
    runs serially here). ``seeds``: a non-empty sequence of integers >= 0 (``[5]``, not ``5``);
    anything else is refused before the simulator is built.
    """
    seeds = check_seeds(seeds)
    return make_sim(scenario, controller, record=record, engine=engine).run(seeds)
