"""The compiled fast path (contour_env.engine.compiled) against the numpy reference
(contour_env.engine.numpy_sim).

The two paths do the same floating-point operations in the same order; they differ only in the
last bit of a few transcendental functions (numpy's SIMD tanh, expm1 and power against the C
library's). Joint angles, tip positions, contour errors and every metric agree to 1e-12
(absolute for the O(1) signals, relative for the metrics); over these runs the largest joint
angle difference is ~7e-16 rad. The applied torque (and the torque RMS and chattering, sums
over it) is checked to 1e-10 of its scale: the
sliding-mode laws have a gain of ~1e6 N m/rad near s = 0 (the |s|^0.5 term), so a 1-ulp
difference in dq shows up as ~1e-9 N m on a 750 N m torque (2e-12 relative). That is the law's
own conditioning, not a modelling difference: perturbing q0 by 1 ulp in the numpy path alone
moves its torque by 6e-8 N m in the same random scenario.

Within the fast path (batch vs single, serial vs parallel, advance vs tick) results are
bit-identical. These tests run the scalar kernel (``lanes=False``) unless they say otherwise;
tests/test_lanes.py holds the lane kernel to the same comparisons. Nothing here is timed.
"""

import gc
import tracemalloc

import numpy as np
import pytest

from contour_env.control.laws import CCCANTSMC, NONSINGULAR, make_controller
from contour_env.engine.compiled import FastBatchSim, _contour_tables, _signed_distance, supports
from contour_env.engine.lissajous import CV_HEAD, scalar_distance
from contour_env.engine.numpy_sim import BatchSim
from contour_env.engine.tables import curve_table
from contour_env.model.contours import Circle, Lissajous, ParametricCurve, Polyline, paper_triangle
from contour_env.model.metrics import METRIC_NAMES
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario, paper_scenario
from contour_env.model.world import (
    ActuatorSpec,
    BiasTorqueSpec,
    DropoutSpec,
    FrictionSpec,
    LossOfEffectivenessSpec,
    NoiseDisturbanceSpec,
    PaperFaultSpec,
    SensorSpec,
    SinusoidDisturbanceSpec,
    StepDisturbanceSpec,
    StuckJointSpec,
    TorqueLimitDropSpec,
    UncertaintySpec,
    WorldSpec,
)

TOL = 1e-12
TAU_TOL = 1e-10
SIGNALS = ("q", "tau", "eps", "eps_est", "p", "qd", "pd")


def _assert_close(a, b, what, tau_tol=TAU_TOL):
    """max |a - b| <= tol * max(1, max |a|), tol = tau_tol for torques, TOL otherwise."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    tol = tau_tol if what.startswith("tau") else TOL
    scale = max(1.0, float(np.max(np.abs(a))))
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert err <= tol * scale, f"{what}: max |diff| {err:.3e} > {tol:g} x {scale:g}"


def _assert_same_run(ref, fast):
    for k in SIGNALS:
        _assert_close(ref.trajectories[k], fast.trajectories[k], k)
    np.testing.assert_array_equal(ref.trajectories["fault"], fast.trajectories["fault"])
    np.testing.assert_array_equal(ref.trajectories["t"], fast.trajectories["t"])
    np.testing.assert_array_equal(ref.diverged, fast.diverged)
    assert set(ref.metrics) == set(fast.metrics) == set(METRIC_NAMES) | {"saturation_share"}
    np.testing.assert_array_equal(fast.metrics["saturation_share"], ref.metrics["saturation_share"])
    for k in METRIC_NAMES:
        # Torque RMS and chattering are sums over the torque: its tolerance.
        tol = TAU_TOL if k in ("torque_rms", "chattering") else TOL
        np.testing.assert_allclose(fast.metrics[k], ref.metrics[k], rtol=tol, atol=0, err_msg=k)


def _pair(sc, name, record=True, lanes=False, **params):
    """numpy and compiled simulators; the scalar kernel unless ``lanes`` (tests/test_lanes.py)."""
    model = TwoLinkArm(sc.params)
    ref = BatchSim(sc, make_controller(name, model, sc.dt, **params), record=record)
    fast = FastBatchSim(
        sc, make_controller(name, model, sc.dt, **params), record=record, lanes=lanes
    )
    return ref, fast


def _random_scenario(duration_s=0.6, **changes):
    world = WorldSpec(
        friction=FrictionSpec(viscous_nm_s=(0.2, 0.8), coulomb_nm=((0.1, 0.5), 0.3)),
        disturbances=(
            SinusoidDisturbanceSpec(
                amplitude_nm=(0.5, 3.0), frequency_hz=(0.5, 3.0), phase_rad=(0.0, 6.0)
            ),
            StepDisturbanceSpec(onset_s=(0.1, 0.4), magnitude_nm=((-3.0, 3.0), (-2.0, 2.0))),
        ),
        faults=(
            LossOfEffectivenessSpec(onset_s=(0.2, 0.4), rho=(0.2, 0.6)),
            PaperFaultSpec(onset_s=(0.25, 0.45), sigma_per_s=(5.0, 40.0), scale=(0.5, 1.0)),
        ),
    )
    sc = Scenario(
        name="random",
        contour=paper_triangle(),
        uncertainty=UncertaintySpec(
            mass_scale=(0.8, 1.2),
            inertia_scale=(0.9, 1.3),
            com_scale=(0.9, 1.1),
            payload_kg=(0.0, 0.4),
        ),
        world=world,
        actuator=ActuatorSpec(torque_limit_nm=(300.0, 800.0)),
        q0_spread_rad=0.03,
        duration_s=duration_s,
    )
    return sc.replace(**changes) if changes else sc


# ---------------------------------------------------------------- the paper scenario
@pytest.mark.parametrize("name", ["PID", "NTSMC", "ANTSMC", "CCCANTSMC"])
def test_paper_scenario_matches_batchsim(name):
    # 1.8 s: through the fault onset at 1.5 s and 0.3 s of the developing fault.
    sc = get_scenario("paper").replace(duration_s=1.8)
    ref, fast = _pair(sc, name)
    _assert_same_run(ref.run([0]), fast.run([0]))


def test_full_paper_episode_matches_batchsim():
    ref, fast = _pair(get_scenario("paper"), "CCCANTSMC")
    r, f = ref.run([0]), fast.run([0])
    _assert_same_run(r, f)
    assert f.trajectories["fault"][0, 1500] and not f.trajectories["fault"][0, 1499]
    # The golden value of tests/test_sim.py.
    assert f.metrics["contour_rms"][0] == pytest.approx(4.479e-3, rel=2e-3)


# ---------------------------------------------------------------- random worlds
CONTROLLER_CONFIGS = [
    ("PID", {}),
    ("PID", {"kp": (3000.0, 5000.0), "ki": 0.0}),
    ("NTSMC", {"boundary": "sat", "phi": 0.1, "k_bound": 5.0}),
    ("ANTSMC", {"boundary": "tanh", "leakage": 0.5, "k_max": 20.0, "mu": 0.7}),
    ("CCCANTSMC", {"delta": 1e-2, "xi": 30.0}),
    ("CCCANTSMC", dict(NONSINGULAR, kp_c=800.0, kd_c=50.0)),
]


@pytest.mark.parametrize(("name", "params"), CONTROLLER_CONFIGS)
def test_random_scenario_matches_batchsim(name, params):
    sc = _random_scenario()
    ref, fast = _pair(sc, name, **params)
    seeds = [3, 14, 15]
    _assert_same_run(ref.run(seeds), fast.run(seeds))


def _other_components_scenario():
    """Stuck joint, torque-limit drop, dropout, bias, sensor delay and quantisation, actuator
    lag, rounded corners and substeps. The drop's limits differ by joint, so that a joint
    reading the other's cap shows."""
    world = WorldSpec(
        friction=FrictionSpec(viscous_nm_s=0.5, coulomb_nm=0.3),
        disturbances=(SinusoidDisturbanceSpec(amplitude_nm=2.0),),
        faults=(
            StuckJointSpec(onset_s=(0.25, 0.35), joints=(False, True)),
            TorqueLimitDropSpec(
                onset_s=0.1, limit_nm=((600.0, 600.0), (200.0, 200.0)), fraction=(0.3, 0.6)
            ),
            DropoutSpec(onset_s=(0.05, 0.15), period_s=0.05, duty=0.3),
            BiasTorqueSpec(onset_s=0.2, bias_nm=(-5.0, 5.0)),
        ),
    )
    return Scenario(
        name="others",
        contour=paper_triangle(corner_radius=0.02),
        world=world,
        sensor=SensorSpec(delay_ticks=(0, 3), q_quantum_rad=1e-5),
        actuator=ActuatorSpec(torque_limit_nm=600.0, time_constant_s=(0.001, 0.004)),
        substeps=2,
        duration_s=0.5,
    )


def sensor_cases() -> dict[str, Scenario]:
    """The random scenario with each part of the sensor chain on (and all of them together):
    delay, quantisation, noise (in chunks shorter than the episode, so that refills happen
    between ticks), the encoder with its filtered finite-difference velocity, and the encoder
    with noise on the angle."""
    sc = _random_scenario(duration_s=0.3)
    sensors = {
        "delay": SensorSpec(delay_ticks=(0, 3)),
        "quantum": SensorSpec(q_quantum_rad=((1e-5, 4e-5), 2e-5)),
        "noise": SensorSpec(q_noise_std_rad=2e-5, dq_noise_std_rad_s=(1e-3, 3e-3), noise_chunk=37),
        "encoder": SensorSpec(
            delay_ticks=(1, 2), encoder_bits=(17, 19), velocity_cutoff_hz=(150.0, 400.0)
        ),
        "encoder_noise": SensorSpec(
            q_noise_std_rad=(1e-5, 3e-5),
            encoder_bits=17,
            velocity_cutoff_hz=((100.0, 300.0), 250.0),
            delay_ticks=1,
            noise_chunk=64,
        ),
    }
    return {k: sc.replace(name=f"sensor_{k}", sensor=v) for k, v in sensors.items()}


@pytest.mark.parametrize("case", sorted(sensor_cases()))
@pytest.mark.parametrize("name", ["PID", "CCCANTSMC"])
def test_sensor_chain_matches_batchsim(case, name):
    ref, fast = _pair(sensor_cases()[case], name)
    seeds = [7, 8, 9]
    _assert_same_run(ref.run(seeds), fast.run(seeds))


@pytest.mark.parametrize("lanes", [False, True])
def test_measured_state_follows_batchsim(lanes):
    """``measured()`` (the sensor's peek, what the controller gets next) agrees with numpy's
    tick by tick, and it is not the true state."""
    sc = sensor_cases()["encoder_noise"]
    ref, fast = _pair(sc, "CCCANTSMC", record=False, lanes=lanes)
    seeds = [3, 4]
    for sim in (ref, fast):
        sim.reset(seeds)
    for _ in range(150):  # through two noise refills (chunk 64)
        (qr, dqr), (qf, dqf) = ref.measured(), fast.measured()
        _assert_close(qf, qr, "q measured")
        _assert_close(dqf, dqr, "dq measured")
        ref.tick()
        fast.tick()
    assert np.max(np.abs(qf - fast.q)) > 0 and np.max(np.abs(dqf - fast.dq)) > 0


def test_other_components_match_batchsim():
    sc = _other_components_scenario()
    for name in ("PID", "CCCANTSMC"):
        ref, fast = _pair(sc, name)
        _assert_same_run(ref.run([1, 2, 3]), fast.run([1, 2, 3]))


def test_circle_contour_matches_batchsim():
    sc = Scenario(name="circle", contour=Circle((0.2, 0.1), 0.05, period_s=2.0), duration_s=0.5)
    q0 = TwoLinkArm(sc.params).inverse_kinematics(sc.contour.reference(0.0)[0])
    sc = sc.replace(q0=tuple(q0 + 0.01))
    ref, fast = _pair(sc, "ANTSMC")
    _assert_same_run(ref.run([0]), fast.run([0]))


@pytest.mark.parametrize(
    "contour",
    [
        paper_triangle(),
        paper_triangle(corner_radius=0.03),
        Polyline([[0.2, 0.0], [0.25, 0.1], [0.15, 0.15], [0.2, 0.2]], durations=1.0),  # open
        Circle((0.2, 0.1), 0.05, period_s=2.0),
        Circle((0.2, 0.1), 0.05, period_s=2.0, duration_s=1.3, direction=-1),  # an arc
    ],
)
def test_signed_distance_equals_exact_error(contour):
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.05, 0.4, size=(4000, 2))
    # Points near the path (and its corners), where the sign rule matters.
    near = contour.sample(400)
    pts = np.vstack([pts, near + rng.normal(scale=1e-3, size=near.shape), near])
    ln, jn, ar, n_lines = _contour_tables(contour)
    got = np.array([_signed_distance(x, y, ln, jn, ar, n_lines) for x, y in pts])
    want, _ = contour.exact_error(pts)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


#: Lissajous curves for the compiled distance: the v2 ellipse's shape counter-clockwise and
#: clockwise, a figure eight (it crosses itself), an open piece of a 3:2 curve, and ten laps of
#: an ellipse (a longer search grid; every point of the path ten times).
LISSAJOUS = {
    "ellipse": Lissajous((0.2, 0.15), (0.08, 0.05), (1 / 3, 1 / 3), duration_s=3.0),
    "ellipse_cw": Lissajous((0.2, 0.15), (0.08, 0.05), (0.5, 0.5), phase=(-np.pi / 2, 0.0)),
    "figure8": Lissajous((0.2, 0.1), (0.06, 0.04), (0.5, 1.0), phase=(0.0, 0.0)),
    "open_3_2": Lissajous((0.2, 0.1), (0.05, 0.04), (1.5, 1.0), phase=(0.3, 0.0), duration_s=1.4),
    "ten_laps": Lissajous((0.2, 0.1), (0.05, 0.03), (1.0, 1.0), duration_s=10.0),
}


def lissajous_points(contour, n=1500, seed=0):
    """Points over the workspace, near the centre (several local minima), and on and near the
    path (where the sign matters)."""
    rng = np.random.default_rng(seed)
    far = rng.uniform(-0.05, 0.4, size=(n, 2))
    centre = contour.center + rng.normal(scale=0.01, size=(200, 2))
    on = contour.sample(300)
    return np.vstack([far, centre, on + rng.normal(scale=1e-3, size=on.shape), on])


@pytest.mark.parametrize("key", sorted(LISSAJOUS))
def test_curve_distance_equals_exact_error(key):
    """The scalar kernel's Lissajous distance against the model's exact_error (same grid
    search and Newton refinement, both run to machine precision)."""
    contour = LISSAJOUS[key]
    pts = lissajous_points(contour)
    cv = curve_table(contour)
    got = np.array([scalar_distance(x, y, cv) for x, y in pts])
    want, _ = contour.exact_error(pts)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


@pytest.mark.parametrize("key", sorted(LISSAJOUS))
def test_curve_table_circles_hold_the_curve(key):
    """The kernels skip a chunk of the search grid by its circle (engine.lissajous): each must
    hold the curve over its grid points' Newton brackets, here sampled 50 times finer."""
    contour = LISSAJOUS[key]
    cv = curve_table(contour)
    m, size = int(cv[1, 2]), int(cv[2, 2])
    grid = contour._grid
    t = np.linspace(0.0, contour.duration_s, 50 * m)
    p = contour.reference(t)[0]
    circles = cv[CV_HEAD + m :]
    assert circles.shape[0] == -(-m // size) and size < m
    for k, (x, y, r) in enumerate(circles):
        lo, hi = grid[max(k * size - 1, 0)], grid[min((k + 1) * size, m - 1)]
        inside = np.hypot(*(p[(t >= lo) & (t <= hi)] - (x, y)).T)
        assert inside.max() <= r
        assert r < 4 * inside.max()  # tight enough to skip most of the grid


def test_curve_distance_sign_outside_and_inside():
    """Known distances and signs on an ellipse's axes (inside positive when it runs counter-
    clockwise, negative when clockwise), from the geometry alone, not from numpy."""
    c, (a, b), d = np.array([0.2, 0.15]), (0.08, 0.05), 0.01  # d < b^2 / a: the vertex is nearest
    offsets = {(a + d, 0.0): -d, (a - d, 0.0): d, (0.0, b + d): -d, (0.0, -(b - d)): d}
    for phase, turn in (((np.pi / 2, 0.0), 1.0), ((-np.pi / 2, 0.0), -1.0)):
        cv = curve_table(Lissajous(c, (a, b), (0.5, 0.5), phase=phase))
        for (dx, dy), want in offsets.items():
            got = scalar_distance(c[0] + dx, c[1] + dy, cv)
            assert got == pytest.approx(turn * want, abs=1e-15), (phase, dx, dy)


def _curve_start(contour, p, lanes):
    """The first tick's contour error with the tip at p (the arm still), on the kernel asked."""
    sc = Scenario(name="curve", contour=contour, duration_s=0.01)
    q0 = TwoLinkArm(sc.params).inverse_kinematics(np.asarray(p))
    sc = sc.replace(q0=tuple(q0))
    sim = FastBatchSim(sc, make_controller("PID", TwoLinkArm(sc.params)), lanes=lanes)
    sim.reset([0])
    return sim.advance(1, torque_override=np.zeros((1, 2)))["eps"][0]


@pytest.mark.parametrize("lanes", [False, True])
def test_compiled_contour_error_sign_on_an_ellipse(lanes):
    """Through the whole simulator: a tip outside the counter-clockwise ellipse has a negative
    contour error, inside a positive one, of the size the geometry gives."""
    ell, d = LISSAJOUS["ellipse"], 0.01
    c = ell.center
    for dx, want in ((0.08 + d, -d), (0.08 - d, d)):
        p = c + [dx, 0.0]
        got = _curve_start(ell, p, lanes)
        assert got == pytest.approx(want, abs=1e-12)
        assert got == pytest.approx(float(ell.exact_error(p)[0]), abs=1e-15)


# ---------------------------------------------------------------- the fast path itself
@pytest.mark.parametrize("lanes", [False, True])
def test_batch_equals_single_episodes_and_serial_equals_parallel(lanes):
    sc = _random_scenario(duration_s=0.4)
    model = TwoLinkArm(sc.params)
    seeds = [5, 6, 7, 8]
    runs = {}
    for parallel in (False, True):
        ctrl = make_controller("CCCANTSMC", model)
        sim = FastBatchSim(sc, ctrl, record=True, parallel=parallel, lanes=lanes)
        runs[parallel] = sim.run(seeds)
    for k in ("q", "tau", "eps"):
        np.testing.assert_array_equal(runs[False].trajectories[k], runs[True].trajectories[k])
    batch = runs[True]
    for i, s in enumerate(seeds):
        ctrl = make_controller("CCCANTSMC", model)
        single = FastBatchSim(sc, ctrl, record=True, lanes=lanes).run([s])
        for k in ("q", "tau", "eps", "p"):
            np.testing.assert_array_equal(batch.trajectories[k][i], single.trajectories[k][0])
        for k in METRIC_NAMES:
            assert batch.metrics[k][i] == single.metrics[k][0]
    assert not np.allclose(batch.trajectories["q"][0], batch.trajectories["q"][1])


def test_advance_equals_ticks_with_a_held_residual():
    sc = _random_scenario(duration_s=0.3)
    model = TwoLinkArm(sc.params)
    a = FastBatchSim(sc, make_controller("ANTSMC", model), record=True, lanes=False)
    b = FastBatchSim(sc, make_controller("ANTSMC", model), record=True, lanes=False)
    seeds = [1, 2]
    a.reset(seeds)
    b.reset(seeds)
    rng = np.random.default_rng(1)
    while not a.done:
        res = rng.normal(scale=5.0, size=(2, 2))
        n = int(rng.integers(1, 40))
        last_a = a.advance(n, res)
        for _ in range(min(n, b.n_ticks - b.k)):
            last_b = b.tick(res)
        assert a.k == b.k
        for k in last_a:
            np.testing.assert_array_equal(last_a[k], last_b[k])
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.controller.k_hat, b.controller.k_hat)
    assert b.done
    ra, rb = a.result(), b.result()
    for k in ("q", "tau", "eps"):
        np.testing.assert_array_equal(ra.trajectories[k], rb.trajectories[k])
    for k in METRIC_NAMES:
        np.testing.assert_array_equal(ra.metrics[k], rb.metrics[k])
    with pytest.raises(RuntimeError, match="call reset"):
        a.advance(1)


def test_residual_and_override_paths_match_batchsim():
    sc = _random_scenario(duration_s=0.4)
    ref, fast = _pair(sc, "CCCANTSMC")

    def residual(sim):
        return -30.0 * (sim.q - sim.reference().qd) + 2.0 * np.sin(50 * sim.t)

    seeds = [21, 22]
    _assert_same_run(ref.run(seeds, residual_fn=residual), fast.run(seeds, residual_fn=residual))
    # Override replaces the base controller (and is clipped to the limit); tau_base is 0.
    for sim in (ref, fast):
        sim.reset(seeds)
    override = np.array([[5000.0, -20.0], [3.0, -5000.0]])
    for _ in range(5):
        lr = ref.tick(torque_override=override)
        lf = fast.tick(torque_override=override)
        for k in lr:
            _assert_close(lr[k], lf[k], k)
    np.testing.assert_array_equal(lf["tau_base"], 0.0)
    assert abs(lf["tau"][0, 0]) == pytest.approx(ref.limit[0, 0])
    # The controller's internal state and internals() follow the kernel.
    lr, lf = ref.tick(), fast.tick()
    for k in ("s", "k_hat"):
        _assert_close(ref.controller.internals()[k], fast.controller.internals()[k], k)


@pytest.mark.parametrize("lanes", [False, True])
def test_residual_after_the_limit_matches_batchsim(lanes):
    # The paper's start saturates the base torque for ~20 ticks: the clipping order matters.
    sc = paper_scenario().replace(name="paper_short", duration_s=0.15)
    ref, fast = _pair(sc, "CCCANTSMC", lanes=lanes)
    seeds = [0, 1, 2]
    for sim in (ref, fast):
        sim.reset(seeds)
    r = np.array([[-400.0, 250.0], [300.0, -100.0], [-50.0, -600.0]])
    saturated = 0
    for _ in range(150):
        lr = ref.tick(residual=r, limit_base=True)
        lf = fast.tick(residual=r, limit_base=True)
        for k in lr:
            _assert_close(lr[k], lf[k], k)
        base = np.clip(lr["tau_base"], -ref.limit, ref.limit)
        np.testing.assert_allclose(lr["tau"], np.clip(base + r, -ref.limit, ref.limit), atol=1e-9)
        saturated += int(np.any(np.abs(lr["tau_base"]) > ref.limit))
    assert saturated >= 5  # the premise: the residual acted on saturated commands


def test_gain_scales_match_batchsim():
    sc = _random_scenario(duration_s=0.3)
    ref, fast = _pair(sc, "CCCANTSMC")
    seeds = [4, 5, 6]
    for sim in (ref, fast):
        sim.reset(seeds)
    schedule = [
        {"c1": np.array([0.5, 1.0, 2.0]), "kp_c": np.array([0.0, 1.5, 3.0])},
        {"upsilon": np.array([[0.5, 2.0], [1.0, 1.0], [0.25, 1.5]]), "kd_c": np.full(3, 2.0)},
        {},
    ]
    for j in range(sc.n_ticks):
        if j % 100 == 0:
            for sim in (ref, fast):
                sim.controller.set_gain_scale(schedule[(j // 100) % 3])
        lr, lf = ref.tick(), fast.tick()
    for k in lr:
        _assert_close(lr[k], lf[k], k)
    for k in METRIC_NAMES:
        tol = TAU_TOL if k in ("torque_rms", "chattering") else TOL
        np.testing.assert_allclose(fast.result().metrics[k], ref.result().metrics[k], rtol=tol)


def test_unsupported_components_raise_a_clear_error():
    model = TwoLinkArm()
    base = get_scenario("paper")
    noise = base.replace(world=WorldSpec(disturbances=(NoiseDisturbanceSpec(std_nm=1.0),)))
    with pytest.raises(NotImplementedError, match="NoiseDisturbanceSpec.*BatchSim"):
        FastBatchSim(noise, make_controller("PID", model))

    def wave(t):  # a parametric curve other than Lissajous: numpy's alone
        w = 2 * np.pi
        z = np.zeros_like(t)
        p = np.stack([0.2 + 0.02 * t, 0.1 + 0.02 * np.sin(w * t)], axis=1)
        v = np.stack([0.02 + z, 0.02 * w * np.cos(w * t)], axis=1)
        return p, v, np.stack([z, -0.02 * w * w * np.sin(w * t)], axis=1)

    curve = Scenario(name="wave", contour=ParametricCurve(wave, 1.0), q0=(0.0, 1.5), duration_s=0.1)
    with pytest.raises(NotImplementedError, match="contour ParametricCurve"):
        FastBatchSim(curve, make_controller("PID", model))
    ellipse = curve.replace(contour=LISSAJOUS["ellipse"])
    assert supports(ellipse, make_controller("PID", model))
    assert not supports(ellipse, make_controller("PID", model), release="v0.1")  # numpy in 0.1

    class MyController(CCCANTSMC):
        pass

    with pytest.raises(NotImplementedError, match="controller MyController"):
        FastBatchSim(base, MyController(model))
    assert not supports(noise, make_controller("PID", model))
    assert supports(base, make_controller("PID", model))
    assert supports(_random_scenario(), make_controller("CCCANTSMC", model))
    assert all(supports(sc, make_controller("PID", model)) for sc in sensor_cases().values())


@pytest.mark.parametrize("duration_s", [1.0, pytest.param(3.0, marks=pytest.mark.slow)])
def test_large_batch_runs_in_bounded_memory(duration_s):
    """4096 episodes of the paper scenario without record: O(N) memory, no (N, T) array."""
    sc = get_scenario("paper").replace(duration_s=duration_s)
    n = 4096
    sim = FastBatchSim(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params)))
    # One (N, T, 2) float array of the 3 s episode would be 197 MB; the budget below is O(N).
    sim.reset(range(16))  # load the compiled kernel outside the measurement
    sim.advance(2)
    tracemalloc.start()
    try:
        sim.reset(range(n))
        # The reset's peak is the 8 x 4096 numpy Generators of the sampling (~30 MB, as in
        # BatchSim); they are gone once the episodes are drawn.
        _, peak_reset = tracemalloc.get_traced_memory()
        gc.collect()
        tracemalloc.reset_peak()
        sim.advance(sc.n_ticks)
        res = sim.result()
        _, peak_run = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.trajectories is None
    assert peak_reset < 50e6, f"peak traced memory of reset {peak_reset / 1e6:.1f} MB"
    # What is left is O(N): the sampled episodes (ArmParams, world instances), ~6 MB.
    assert peak_run < 10e6, f"peak traced memory of the run {peak_run / 1e6:.1f} MB"
    for name, v in vars(sim).items():
        if isinstance(v, np.ndarray):
            assert v.size < n * sc.n_ticks, f"{name} has shape {v.shape}"
    assert res.metrics["contour_rms"].shape == (n,)
    assert np.all(np.isfinite(res.metrics["contour_rms"]))
