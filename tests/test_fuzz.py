"""Robustness of the suite itself (issue 14, item 7): random scenarios drawn within every range
the schema documents, run with random actions in all three action modes on both engines; an
out-of-range value in a scenario file gives one clear line naming it.

The quick sample is small (``N_CI`` scenarios); ``test_fuzz_full`` (slow, about 4 min of one
core) draws 200 more, split over ``FULL_CHUNKS`` tests (every ``FULL_CHUNKS``-th seed) that
pytest-xdist's workers share. Episodes are 0.1 s (100 ticks, 20 agent steps) with the faults'
onsets drawn inside them, so every component acts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.envs.env import ACTION_MODES
from contour_env.envs.vector import ContourTrackingVectorEnv
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, load_suite

N_CI, N_FULL = 30, 200
FULL_CHUNKS = 10

# The ranges the suites document (suite.yaml's and suite_v2.yaml's comments, the drive chain of
# issue 14), each as the interval a random scenario draws its own (lo, hi) range from.
RANGES = {
    "mass_scale": (0.8, 1.2),
    "inertia_scale": (0.8, 1.2),
    "com_scale": (0.9, 1.1),
    "payload_kg": (0.0, 0.5),
    "viscous_nm_s": (0.0, 1.0),
    "coulomb_nm": (0.0, 0.5),
    "disturbance_nm": (0.0, 3.0),
    "disturbance_hz": (0.0, 2.0),
    "step_nm": (-5.0, 5.0),
    "torque_limit_nm": (50.0, 150.0),
    "time_constant_s": (0.0005, 0.003),
    "delay_ticks": (0, 3),
    "encoder_bits": (17, 19),
    "q_quantum_rad": (1e-5, 5e-5),
    "q_noise_std_rad": (0.0, 5e-5),
    "dq_noise_std_rad_s": (0.0, 1e-2),
    "velocity_cutoff_hz": (100.0, 1000.0),
    "rho": (0.2, 0.6),
    "bias_nm": (5.0, 20.0),
    "paper_scale": (0.5, 1.0),
    "drop_fraction": (0.3, 0.6),
    "dropout_period_s": (0.1, 0.3),
    "dropout_duty": (0.1, 0.3),
    "sigma_per_s": (10.0, 1000.0),
    "q0_spread_rad": (0.0, 0.05),
}


def _range(rng, key, integer=False):
    lo, hi = RANGES[key]
    a, b = sorted(rng.uniform(lo, hi, 2))
    if integer:
        a, b = sorted(int(x) for x in rng.integers(lo, hi + 1, 2))
        return [a, b]
    return [float(a), float(b)]


def _contour(rng, duration):
    kind = rng.integers(5)
    cx, cy = 0.2 + rng.uniform(-0.02, 0.02), 0.15 + rng.uniform(-0.02, 0.02)
    if kind == 0:
        return {"type": "paper_triangle", "time_scale": float(rng.uniform(0.6, 1.2))}
    if kind == 1:  # a regular polygon, sharp or rounded corners
        k, r = int(rng.integers(3, 9)), float(rng.uniform(0.04, 0.08))
        ang = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(k) / k
        verts = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], axis=1)
        radius = (
            0.0 if rng.random() < 0.5 else float(rng.uniform(0.002, 0.3 * r * np.sin(np.pi / k)))
        )
        return {
            "type": "polyline",
            "vertices": verts.tolist(),
            "durations": duration / k,
            "corner_radius": radius,
            "closed": True,
        }
    if kind == 2:  # a star
        k, r = int(rng.integers(4, 7)), float(rng.uniform(0.05, 0.08))
        ang = np.pi * np.arange(2 * k) / k
        rad = np.where(np.arange(2 * k) % 2 == 0, r, r * rng.uniform(0.3, 0.6))
        verts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], axis=1)
        return {"type": "polyline", "vertices": verts.tolist(), "durations": duration / (2 * k),
                "closed": True}  # fmt: skip
    if kind == 3:
        return {
            "type": "circle",
            "center": [cx, cy],
            "radius": float(rng.uniform(0.03, 0.08)),
            "period_s": float(rng.uniform(1.0, 4.0)),
            "duration_s": duration,
        }
    f = 1.0 / float(rng.uniform(1.5, 4.0))
    return {
        "type": "lissajous",
        "center": [cx, cy],
        "amplitude": [float(rng.uniform(0.03, 0.08)), float(rng.uniform(0.03, 0.06))],
        "freq": [f, f * int(rng.integers(1, 3))],
        "duration_s": duration,
    }


def _joints(rng):
    j = [bool(x) for x in rng.integers(0, 2, 2)]
    return j if any(j) else [True, False]


def _faults(rng, duration):
    onset = sorted(float(x) for x in rng.uniform(0.0, duration, 2))
    common = lambda: {"onset_s": onset, "sigma_per_s": _range(rng, "sigma_per_s")}  # noqa: E731
    makers = [
        lambda: {"type": "PaperFaultSpec", "scale": _range(rng, "paper_scale"), **common()},
        lambda: {
            "type": "LossOfEffectivenessSpec",
            "rho": _range(rng, "rho"),
            "joints": _joints(rng),
            **common(),
        },  # fmt: skip
        lambda: {
            "type": "BiasTorqueSpec",
            "bias_nm": _range(rng, "bias_nm"),
            "joints": _joints(rng),
            **common(),
        },  # fmt: skip
        lambda: {"type": "StuckJointSpec", "joints": _joints(rng), **common()},
        lambda: {
            "type": "TorqueLimitDropSpec",
            "limit_nm": 100.0,
            "fraction": _range(rng, "drop_fraction"),
            **common(),
        },  # fmt: skip
        lambda: {
            "type": "DropoutSpec",
            "period_s": _range(rng, "dropout_period_s"),
            "duty": _range(rng, "dropout_duty"),
            **common(),
        },  # fmt: skip
    ]
    picks = rng.choice(len(makers), size=int(rng.integers(0, 3)), replace=False)
    return [makers[i]() for i in picks]


def random_scenario(seed: int, duration: float) -> Scenario:
    """One scenario, every field drawn within the documented ranges, built from plain data
    (the suite-file path: ``Scenario.from_dict``)."""
    rng = np.random.default_rng(seed)
    sensor: dict = {"delay_ticks": _range(rng, "delay_ticks", integer=True)}
    enc = rng.integers(3)
    if enc == 1:
        sensor["encoder_bits"] = _range(rng, "encoder_bits", integer=True)
    elif enc == 2:
        sensor["q_quantum_rad"] = _range(rng, "q_quantum_rad")
    if rng.random() < 0.5:
        sensor["q_noise_std_rad"] = _range(rng, "q_noise_std_rad")
    if rng.random() < 0.6:
        sensor["velocity_cutoff_hz"] = _range(rng, "velocity_cutoff_hz")
    elif rng.random() < 0.5:
        sensor["dq_noise_std_rad_s"] = _range(rng, "dq_noise_std_rad_s")
    actuator: dict = {
        "torque_limit_nm": _range(rng, "torque_limit_nm") if rng.random() < 0.8 else 1000.0
    }
    if rng.random() < 0.7:
        actuator["time_constant_s"] = _range(rng, "time_constant_s")
    disturbances = [
        {
            "type": "SinusoidDisturbanceSpec",
            "amplitude_nm": _range(rng, "disturbance_nm"),
            "frequency_hz": _range(rng, "disturbance_hz"),
            "phase_rad": [0.0, 2 * math.pi],
        }
    ]
    if rng.random() < 0.3:
        disturbances.append(
            {
                "type": "StepDisturbanceSpec",
                "onset_s": [0.0, duration],
                "magnitude_nm": _range(rng, "step_nm"),
            }
        )
    d = {
        "name": f"fuzz_{seed}",
        "contour": _contour(rng, duration),
        "q0": "reference",
        "q0_spread_rad": float(rng.uniform(*RANGES["q0_spread_rad"])),
        "duration_s": duration,
        "uncertainty": {
            "mass_scale": _range(rng, "mass_scale"),
            "inertia_scale": _range(rng, "inertia_scale"),
            "com_scale": _range(rng, "com_scale"),
            "payload_kg": _range(rng, "payload_kg"),
        },
        "world": {
            "friction": {
                "viscous_nm_s": _range(rng, "viscous_nm_s"),
                "coulomb_nm": _range(rng, "coulomb_nm"),
            },
            "disturbances": disturbances,
            "faults": _faults(rng, duration),
        },
        "sensor": sensor,
        "actuator": actuator,
    }
    return Scenario.from_dict(d)


def _engines(sc: Scenario) -> list[str]:
    from contour_env.engine.compiled import unsupported_reason

    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
    return ["numpy"] + (["fast"] if unsupported_reason(sc, ctrl) is None else [])


def _fuzz_one(seed: int, duration: float) -> None:
    sc = random_scenario(seed, duration)
    rng = np.random.default_rng(10_000 + seed)
    for engine in _engines(sc):
        for law in ("PID", "CCCANTSMC"):
            ctrl = make_controller(law, TwoLinkArm(sc.params), sc.dt)
            res = simulate(sc, ctrl, [seed, seed + 1], engine=engine)
            for k, v in res.metrics.items():
                assert np.all(np.isfinite(v)), (sc.to_dict(), engine, law, k, v)
        for mode in ACTION_MODES:
            env = ContourTrackingVectorEnv(2, scenario=sc, action_mode=mode, engine=engine)
            obs, _ = env.reset(seed=seed)
            assert np.all(np.isfinite(obs))
            for _ in range(env._core.n_agent_steps + 1):
                a = rng.uniform(-1.2, 1.2, env.action_space.shape).astype(np.float32)
                obs, rew, term, trunc, info = env.step(a)
                assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew)), (
                    sc.to_dict(),
                    engine,
                    mode,
                )
                assert np.all(np.abs(obs) <= 10.0)
            env.close()


@pytest.mark.parametrize("seed", range(N_CI))
def test_fuzz_random_scenarios(seed):
    _fuzz_one(seed, duration=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(FULL_CHUNKS))
def test_fuzz_full(chunk):
    for seed in range(N_CI + chunk, N_CI + N_FULL, FULL_CHUNKS):
        _fuzz_one(seed, duration=0.1)


def test_random_scenarios_cover_every_component():
    """The sample exercises each documented component (so the fuzz is not vacuous)."""
    seen = set()
    for seed in range(N_CI):
        d = random_scenario(seed, 0.25).to_dict()
        seen |= {d["contour"]["type"]}
        seen |= {f["type"] for f in d["world"]["faults"]}
        seen |= {f["type"] for f in d["world"]["disturbances"]}
        seen |= {k for k in ("encoder_bits", "velocity_cutoff_hz") if k in d["sensor"]}
        if d["actuator"]["time_constant_s"] is not None:
            seen.add("lag")
    expected = {
        "paper_triangle", "polyline", "circle", "lissajous", "PaperFaultSpec",
        "LossOfEffectivenessSpec", "BiasTorqueSpec", "StuckJointSpec", "TorqueLimitDropSpec",
        "DropoutSpec", "SinusoidDisturbanceSpec", "StepDisturbanceSpec", "encoder_bits",
        "velocity_cutoff_hz", "lag",
    }  # fmt: skip
    assert expected <= seen, expected - seen


# ---------------------------------------------------------------- out-of-range values
BAD_VALUES = [
    ("actuator: {torque_limit_nm: -50.0}", "ActuatorSpec.torque_limit_nm"),
    ("actuator: {torque_limit_nm: [150.0, 50.0]}", "needs lo <= hi"),
    ("actuator: {time_constant_s: 0.0}", "ActuatorSpec.time_constant_s"),
    ("sensor: {delay_ticks: -1}", "SensorSpec.delay_ticks"),
    ("sensor: {delay_ticks: 1.5}", "SensorSpec.delay_ticks"),
    ("sensor: {encoder_bits: [17, 64]}", "SensorSpec.encoder_bits"),
    ("sensor: {velocity_cutoff_hz: -100.0}", "SensorSpec.velocity_cutoff_hz"),
    ("sensor: {q_noise_std_rad: -1.0e-5}", "SensorSpec.q_noise_std_rad"),
    ("uncertainty: {mass_scale: 0.0}", "UncertaintySpec.mass_scale"),
    ("uncertainty: {payload_kg: -0.1}", "UncertaintySpec.payload_kg"),
    ("world: {friction: {viscous_nm_s: -0.2}}", "FrictionSpec.viscous_nm_s"),
    ("world: {faults: [{type: LossOfEffectivenessSpec, rho: 1.5}]}", "rho"),
    ("world: {faults: [{type: DropoutSpec, duty: 2.0}]}", "duty"),
    ("world: {faults: [{type: NoSuchFault}]}", "unknown type 'NoSuchFault'"),
    ("q0_spread_rad: -0.1", "q0_spread_rad"),
    ("dt: 0", "Scenario.dt"),
    ("contour: {type: circle, center: [0.2, 0.1], radius: 0.5, period_s: 3.0}", "scenario 'x'"),
]


@pytest.mark.parametrize("line, name", BAD_VALUES)
def test_out_of_range_value_gives_one_line_naming_it(tmp_path, line, name):
    # A line that gives the contour replaces the default one (a key given twice is refused).
    contour = "" if line.startswith("contour:") else "contour: {type: paper_triangle}\n"
    body = "name: x\n" + contour + line + "\n"
    f = tmp_path / "bad.yaml"
    f.write_text(body)
    with pytest.raises(ValueError) as info:
        load_suite(f)
    msg = str(info.value)
    assert name in msg and str(f) in msg and "\n" not in msg, msg
