"""The SIMD lane kernel (contour_env.engine.lanes) against the numpy engine and the scalar kernel.

The lane kernel runs the scalar kernel's operations in the same order, with the elementary
functions of contour_env.engine.fastmath (<= 3 ulp from the C library) and sqrt(x^2 + y^2) for
hypot,
so it is held to the tolerances of tests/test_fast.py against numpy: 1e-12 on angles, positions,
contour errors and metrics; torques (and torque RMS, chattering) to 1e-9 of their scale instead
of 1e-10: powpos is within 2 ulp of the C library's pow where the scalar kernel calls pow
itself, and the sliding-mode laws amplify a last-bit difference near s = 0 by ~1e6 (see
tests/test_fast.py; measured worst case 1.2e-10 of the scale, CCCANTSMC with delta = 1e-2).
Within the lane kernel (batch vs single episode, serial vs parallel, block boundaries) results
are bit-identical.

Every component of the v2 suite runs on the lane kernel (sensor delay, noise, quantisation, the
encoder's finite-difference velocity, rounded corners, circles and Lissajous curves): each is
checked here on its own, and every scenario of the v2 suite as a whole.
"""

import numpy as np
import pytest
import test_fast
from test_fast import (
    CONTROLLER_CONFIGS,
    LISSAJOUS,
    TOL,
    _other_components_scenario,
    _random_scenario,
    lissajous_points,
    sensor_cases,
)

from contour_env.control.laws import make_controller
from contour_env.engine import compiled, lanes
from contour_env.engine.compiled import FastBatchSim, unsupported_reason
from contour_env.engine.lissajous import CW_ROWS, lane_distance, scalar_distance
from contour_env.engine.numpy_sim import BatchSim
from contour_env.engine.tables import curve_table
from contour_env.model.contours import Circle, paper_triangle
from contour_env.model.metrics import METRIC_NAMES
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario, get_suite
from contour_env.model.world import (
    SensorSpec,
)

TAU_TOL = 1e-9


def _assert_close(a, b, what):
    """test_fast's check with the lane kernel's torque tolerance."""
    test_fast._assert_close(a, b, what, tau_tol=TAU_TOL)


SEEDS = list(range(30, 39))


def _sims(sc, name, lanes_flag=True, **params):
    model = TwoLinkArm(sc.params)
    ref = BatchSim(sc, make_controller(name, model, sc.dt, **params))
    sim = FastBatchSim(sc, make_controller(name, model, sc.dt, **params), lanes=lanes_flag)
    return ref, sim


def _run_tick_by_tick(ref, sim, seeds, residual=None, override=None, every=1):
    ref.reset(seeds)
    sim.reset(seeds)
    assert sim._use_lanes()
    while not sim.done:
        n = min(every, sim.n_ticks - sim.k)
        for _ in range(n):
            lr = ref.tick(residual=residual, torque_override=override)
        lf = sim.advance(n, residual, override)
        for k in ("e", "eps", "tau", "tau_base", "p"):
            _assert_close(lf[k], lr[k], k)
        _assert_close(sim.q, ref.q, "q")
    rf, rr = sim.result(), ref.result()
    np.testing.assert_array_equal(rf.diverged, rr.diverged)
    np.testing.assert_array_equal(rf.metrics["saturation_share"], rr.metrics["saturation_share"])
    for k in METRIC_NAMES:
        tol = TAU_TOL if k in ("torque_rms", "chattering") else TOL
        np.testing.assert_allclose(rf.metrics[k], rr.metrics[k], rtol=tol, atol=0, err_msg=k)
    return rf


def test_paper_scenario_matches_numpy():
    sc = get_scenario("paper")
    ref, sim = _sims(sc, "CCCANTSMC")
    res = _run_tick_by_tick(ref, sim, SEEDS, every=50)
    assert res.metrics["contour_rms"][0] == pytest.approx(4.479e-3, rel=2e-3)  # golden value


@pytest.mark.parametrize(("name", "params"), CONTROLLER_CONFIGS)
def test_random_scenario_matches_numpy(name, params):
    ref, sim = _sims(_random_scenario(duration_s=0.4), name, **params)
    _run_tick_by_tick(ref, sim, SEEDS, every=7)


def test_other_components_match_numpy():
    """Stuck joint, torque-limit drop, dropout, bias, sensor delay and quantisation, actuator
    lag, rounded corners and substeps (test_fast's scenario of them)."""
    sc = _other_components_scenario()
    for name in ("PID", "CCCANTSMC"):
        ref, sim = _sims(sc, name)
        _run_tick_by_tick(ref, sim, SEEDS, every=3)


@pytest.mark.parametrize("case", sorted(sensor_cases()))
@pytest.mark.parametrize("name", ["PID", "CCCANTSMC"])
def test_sensor_chain_matches_numpy(case, name):
    """Delay, quantisation, noise (refilled between and within advance calls), the encoder's
    filtered finite-difference velocity (test_fast.sensor_cases)."""
    ref, sim = _sims(sensor_cases()[case], name)
    _run_tick_by_tick(ref, sim, SEEDS, every=23)


def _circle(**kw):
    c = Circle((0.2, 0.1), 0.05, period_s=1.0, **kw)
    sc = Scenario(name="circle", contour=c, duration_s=0.6)
    q0 = TwoLinkArm(sc.params).inverse_kinematics(c.reference(0.0)[0])
    return sc.replace(q0=tuple(q0 + 0.01), actuator=_random_scenario().actuator)


@pytest.mark.parametrize(
    "sc",
    [
        _circle(),  # a full turn
        _circle(duration_s=0.7, direction=-1, phase=2.5),  # an arc (|sweep| > pi), clockwise
        _circle(duration_s=0.2, phase=-7.0),  # an arc (|sweep| < pi), its start past -2 pi
        _random_scenario(duration_s=0.4, contour=paper_triangle(corner_radius=0.03)),
    ],
    ids=["circle", "arc_big", "arc_small", "rounded_triangle"],
)
def test_arcs_match_numpy(sc):
    """Circles, arcs of a circle and rounded corners: the lane kernel's span test (cross
    products) against contours' angle test, and the distance and sign to the arcs."""
    for name in ("ANTSMC", "CCCANTSMC"):
        ref, sim = _sims(sc, name)
        _run_tick_by_tick(ref, sim, SEEDS, every=13)
    # Constant torques swing the arms through the workspace, far from the contour and past
    # the arcs' ends: the distance and its sign everywhere, not only near the path.
    over = np.random.default_rng(5).normal(scale=15.0, size=(len(SEEDS), 2))
    ref, sim = _sims(sc, "PID")
    _run_tick_by_tick(ref, sim, SEEDS, override=over, every=13)
    assert np.ptp(ref.q, axis=0).max() > 1.0  # the premise: the arms went far apart


@pytest.mark.parametrize("key", sorted(LISSAJOUS))
def test_lane_curve_distance_equals_exact_error(key):
    """The lane kernel's Lissajous distance (all points as the lanes of one call) against the
    model's exact_error and the scalar kernel's, over the workspace and near the path."""
    contour = LISSAJOUS[key]
    pts = lissajous_points(contour, seed=1)
    cv = curve_table(contour)
    v = np.zeros((3, pts.shape[0]))
    v[0], v[1] = pts[:, 0], pts[:, 1]
    lane_distance(v, np.empty((CW_ROWS, pts.shape[0])), cv, pts.shape[0], 0, 1, 2)
    want, _ = contour.exact_error(pts)
    np.testing.assert_allclose(v[2], want, rtol=0, atol=1e-15)
    scalar = np.array([scalar_distance(x, y, cv) for x, y in pts])
    np.testing.assert_allclose(v[2], scalar, rtol=0, atol=1e-15)
    assert np.any(v[2] > 1e-3) and np.any(v[2] < -1e-3)  # both sides of the path were probed


def _on_curve(contour, duration_s=0.4):
    sc = Scenario(name="curve", contour=contour, duration_s=duration_s)
    q0 = TwoLinkArm(sc.params).inverse_kinematics(contour.reference(0.0)[0])
    return sc.replace(q0=tuple(q0 + 0.01), actuator=_random_scenario().actuator)


@pytest.mark.parametrize("key", ["ellipse_cw", "figure8", "open_3_2"])
def test_lissajous_matches_numpy(key):
    """Lissajous contours through the whole simulator, tick by tick, and with constant torques
    that swing the arms far from the path (the distance and its sign everywhere)."""
    sc = _on_curve(LISSAJOUS[key])
    ref, sim = _sims(sc, "CCCANTSMC")
    _run_tick_by_tick(ref, sim, SEEDS, every=13)
    over = np.random.default_rng(6).normal(scale=15.0, size=(len(SEEDS), 2))
    ref, sim = _sims(sc, "PID")
    _run_tick_by_tick(ref, sim, SEEDS, override=over, every=13)
    assert np.ptp(ref.q, axis=0).max() > 1.0  # the premise: the arms went far apart


def _v2_names():
    try:
        return sorted(get_suite(2).scenarios)
    except ValueError:  # no v2 suite in this checkout
        return []


@pytest.mark.parametrize("scenario", _v2_names())
def test_v2_scenarios_match_numpy(scenario):
    """Every scenario of the v2 suite (the whole drive chain: torque limit, lag, delay, encoder
    and its velocity estimate, with the scenario's contour, faults and noise), whole episodes.

    The lanes are held to test_fast's tolerances, or where the scenario itself amplifies the
    last bit beyond them, to 10 x the scalar kernel's own distance from numpy (which has the
    same operations as numpy, only the C library's last bits). That happens on
    ``tri_paperfault_v2`` under CCCANTSMC: saturated on > 90 % of the ticks after the paper's
    fault, a 1-ulp difference grows ~e-fold every 200 ticks, and the scalar kernel ends 2.5e-11
    rad from numpy, the lanes 7.9e-11.
    """
    sc = get_suite(2).scenarios[scenario]
    assert unsupported_reason(sc, make_controller("PID", TwoLinkArm(sc.params))) is None
    seeds = [0, 1, 2]
    for name in ("PID", "CCCANTSMC"):
        model = TwoLinkArm(sc.params)
        runs = {
            key: sim(sc, make_controller(name, model, sc.dt), record=True).run(seeds)
            for key, sim in (
                ("numpy", BatchSim),
                ("scalar", lambda *a, **k: FastBatchSim(*a, lanes=False, **k)),
                ("lanes", lambda *a, **k: FastBatchSim(*a, lanes=True, **k)),
            )
        }
        ref, sca, lan = runs["numpy"], runs["scalar"], runs["lanes"]
        for k in ("q", "eps", "p", "tau"):
            a, b, c = (np.asarray(r.trajectories[k]) for r in (lan, ref, sca))
            tol = (TAU_TOL if k == "tau" else TOL) * max(1.0, float(np.max(np.abs(b))))
            err, floor = np.max(np.abs(a - b)), np.max(np.abs(c - b))
            assert err <= max(tol, 10 * floor), f"{name} {k}: {err:.2e} (scalar {floor:.2e})"
        np.testing.assert_array_equal(lan.diverged, ref.diverged)
        for k in (*METRIC_NAMES, "saturation_share"):
            tol = TAU_TOL if k in ("torque_rms", "chattering") else TOL
            a, b, c = lan.metrics[k], ref.metrics[k], sca.metrics[k]
            err, floor = np.max(np.abs(a - b) / np.abs(b)), np.max(np.abs(c - b) / np.abs(b))
            assert err <= max(tol, 10 * floor), f"{name} {k}: {err:.2e} (scalar {floor:.2e})"


@pytest.mark.parametrize("name", ["PID", "CCCANTSMC"])
def test_recorded_trajectories_match_numpy_and_the_unrecorded_run(name):
    sc = _random_scenario(duration_s=0.4)
    model = TwoLinkArm(sc.params)
    ref = BatchSim(sc, make_controller(name, model, sc.dt), record=True).run(SEEDS)
    rec = FastBatchSim(sc, make_controller(name, model, sc.dt), record=True).run(SEEDS)
    assert rec.trajectories is not None
    for k in ("q", "tau", "eps", "eps_est", "p", "qd", "pd"):
        _assert_close(rec.trajectories[k], ref.trajectories[k], k)
    np.testing.assert_array_equal(rec.trajectories["fault"], ref.trajectories["fault"])
    plain = FastBatchSim(sc, make_controller(name, model, sc.dt)).run(SEEDS)
    for k in METRIC_NAMES:  # recording changes nothing
        np.testing.assert_array_equal(rec.metrics[k], plain.metrics[k])


def test_residual_override_and_gain_scales_match_numpy():
    sc = _random_scenario(duration_s=0.3)
    rng = np.random.default_rng(2)
    res = rng.normal(scale=20.0, size=(len(SEEDS), 2))
    ref, sim = _sims(sc, "CCCANTSMC")
    _run_tick_by_tick(ref, sim, SEEDS, residual=res, every=5)
    ref, sim = _sims(sc, "ANTSMC")
    over = rng.normal(scale=300.0, size=(len(SEEDS), 2))
    _run_tick_by_tick(ref, sim, SEEDS, override=over, every=5)
    ref, sim = _sims(sc, "CCCANTSMC")
    for s in (ref, sim):
        s.controller.set_gain_scale({"c1": np.linspace(0.5, 2.0, len(SEEDS)), "kd_c": 2.0})
    _run_tick_by_tick(ref, sim, SEEDS, every=11)


def test_lanes_match_the_scalar_kernel_and_are_exact_within_themselves():
    sc = _random_scenario(duration_s=0.3)
    model = TwoLinkArm(sc.params)
    n = lanes.BLOCK + 3  # two blocks, the second one short
    seeds = list(range(n))
    out = {}
    for key, kw in {
        "scalar": dict(lanes=False),
        "lanes": dict(lanes=True),
        "lanes_serial": dict(lanes=True, parallel=False),
    }.items():
        sim = FastBatchSim(sc, make_controller("CCCANTSMC", model), **kw)
        sim.run(seeds)
        out[key] = (sim.q, sim.last["tau"], sim.result().metrics)
    # Over these 259 episodes the lanes and the scalar kernel agree exactly for most. A few are
    # ill-conditioned: the sliding-mode law amplifies a last-bit difference (the kernels' sin
    # and cos differ by 1-3 ulp) by ~1e6. On an AVX-512 machine that was seed 125, 3.6e-12 rad
    # apart (the scalar kernel itself 2.3e-10 rad from the numpy engine); on an AVX2 machine,
    # where numpy's arccos rounds the reference's joint angles a last bit apart, seeds 143 and
    # 125 end 1.5e-10 and 9e-11 rad apart, their torque RMS 5e-6 and chattering 1e-3
    # (relative). Hence loose bounds on at most 3 such episodes, tight ones on the rest.
    q, tau, m = out["lanes"]
    dq = np.max(np.abs(q - out["scalar"][0]), axis=1)
    well = dq < 1e-12
    assert np.sum(~well) <= 3 and np.max(dq) < 1e-9 and np.median(dq) < 1e-14
    scale = max(1.0, np.max(np.abs(tau)))
    dtau = np.max(np.abs(tau - out["scalar"][1]), axis=1)
    assert np.max(dtau) < 1e-5 * scale and np.max(dtau[well]) < 1e-7 * scale
    tight = (1e-10, 1e-10, 1e-10, 1e-10, 1e-6, 1e-4)
    loose = (1e-9, 1e-8, 1e-8, 1e-10, 1e-4, 1e-2)
    for name, rt, rl in zip(METRIC_NAMES, tight, loose, strict=True):
        a, b = m[name], out["scalar"][2][name]
        np.testing.assert_allclose(a[well], b[well], rtol=rt, err_msg=name)
        np.testing.assert_allclose(a, b, rtol=rl, err_msg=name)
    np.testing.assert_array_equal(out["lanes"][0], out["lanes_serial"][0])
    np.testing.assert_array_equal(out["lanes"][1], out["lanes_serial"][1])
    for i in (0, lanes.BLOCK - 1, lanes.BLOCK, n - 1):  # block edges: a batch of one is the same
        one = FastBatchSim(sc, make_controller("CCCANTSMC", model), lanes=True)
        one.run([seeds[i]])
        np.testing.assert_array_equal(one.q[0], out["lanes"][0][i])
        for name in METRIC_NAMES:
            assert one.result().metrics[name][0] == out["lanes"][2][name][i]


@pytest.mark.parametrize(
    "scenario", ["tri_noise_v2", "ellipse_paperfault_v2", "slot_compound_v2", "tri_stuck_v2"]
)
def test_small_blocks_equal_their_episodes_alone(scenario):
    """A block of 2 or more episodes runs on whole vectors of 8 lanes, its extra lanes copies
    of lane 0 whose results are dropped (lanes._block): every episode of such a block, recorded
    trajectories and the reward's sums included, is bit for bit the episode run alone (one
    lane, no copies). The scenarios: the whole sensor chain with noise, a Lissajous contour
    with the paper's fault, compound faults, and a stuck joint that diverges."""
    if scenario not in _v2_names():
        pytest.skip("no v2 suite in this checkout")
    sc = get_suite(2).scenarios[scenario]
    model = TwoLinkArm(sc.params)
    for n in (2, 3, 9, 11):
        seeds = list(range(40, 40 + n))
        batch = FastBatchSim(sc, make_controller("CCCANTSMC", model, sc.dt), record=True)
        res = batch.run(seeds)
        for i in sorted({0, 1, n - 1}):
            one = FastBatchSim(sc, make_controller("CCCANTSMC", model, sc.dt), record=True)
            alone = one.run([seeds[i]])
            for k in ("q", "tau", "eps", "p", "fault"):
                np.testing.assert_array_equal(
                    np.asarray(res.trajectories[k])[i], np.asarray(alone.trajectories[k])[0], k
                )
            for k in (*METRIC_NAMES, "saturation_share"):
                assert res.metrics[k][i] == alone.metrics[k][0] or (
                    np.isnan(res.metrics[k][i]) and np.isnan(alone.metrics[k][0])
                ), (n, i, k)
            assert res.diverged[i] == alone.diverged[0]
    # The env's agent steps (advance_sums, a residual per episode): a block of 5 against each
    # episode alone, step by step.
    seeds = list(range(60, 65))
    r = np.random.default_rng(3).normal(scale=30.0, size=(5, 2))
    batch = FastBatchSim(sc, make_controller("CCCANTSMC", model, sc.dt))
    batch.reset(seeds)
    alone = []
    for i, seed in enumerate(seeds):
        one = FastBatchSim(sc, make_controller("CCCANTSMC", model, sc.dt))
        one.reset([seed])
        alone.append((one, r[i : i + 1].copy()))
    for _ in range(40):
        sums = np.zeros((5, 4))
        batch.advance_sums(5, 1, r, sums)
        for i, (one, ri) in enumerate(alone):
            s1 = np.zeros((1, 4))
            one.advance_sums(5, 1, ri, s1)
            np.testing.assert_array_equal(sums[i], s1[0])
            np.testing.assert_array_equal(batch.q[i], one.q[0])


@pytest.mark.parametrize("scenario", ["tri_noise_v2", "slot_compound_v2"])
def test_padded_blocks_leave_the_next_block_alone(scenario, monkeypatch):
    """Blocks of 3 episodes, each on a vector of 8 lanes, one after the other in one simulator:
    a block writes only its own episodes' rows (the state, the sensor's ring of delayed
    states, the metrics), which the next block then reads. So 9 episodes in blocks of 3 are the
    same bits as in one block, run whole and by agent steps with the reward's sums."""
    if scenario not in _v2_names():
        pytest.skip("no v2 suite in this checkout")
    sc = get_suite(2).scenarios[scenario]
    model = TwoLinkArm(sc.params)
    seeds = list(range(70, 79))
    r = np.random.default_rng(4).normal(scale=30.0, size=(9, 2))

    def runs():
        sim = FastBatchSim(sc, make_controller("CCCANTSMC", model, sc.dt), parallel=False)
        whole = sim.run(seeds)
        sim.reset(seeds)
        sums = []
        for _ in range(40):
            s = np.zeros((9, 4))
            sim.advance_sums(5, 1, r, s)
            sums.append(s)
        return whole, sim.q.copy(), np.array(sums)

    one = runs()
    for module in (lanes, compiled):  # every batch in blocks of 3
        monkeypatch.setattr(module, "lane_block", lambda n, parallel: 3)
    three = runs()
    for k in (*METRIC_NAMES, "saturation_share"):
        np.testing.assert_array_equal(three[0].metrics[k], one[0].metrics[k], k)
    np.testing.assert_array_equal(three[0].diverged, one[0].diverged)
    np.testing.assert_array_equal(three[1], one[1])
    np.testing.assert_array_equal(three[2], one[2])


def test_which_batches_run_on_the_lane_kernel():
    model = TwoLinkArm()
    paper = get_scenario("paper")

    def uses(sc, n=9, **kw):
        sim = FastBatchSim(sc, make_controller("CCCANTSMC", model), **kw)
        sim.reset(list(range(n)))
        return sim._use_lanes()

    assert uses(paper)
    assert uses(paper, n=1)
    assert not uses(paper, lanes=False)
    assert uses(paper, record=True)
    assert uses(paper.replace(sensor=SensorSpec(delay_ticks=2)))
    assert uses(paper.replace(sensor=SensorSpec(q_quantum_rad=1e-5)))
    assert uses(paper.replace(sensor=SensorSpec(q_noise_std_rad=1e-5)))
    assert uses(paper.replace(sensor=SensorSpec(encoder_bits=18, velocity_cutoff_hz=200.0)))
    assert uses(paper.replace(contour=paper_triangle(corner_radius=0.02)))  # arcs
    assert uses(_circle())
    assert uses(_on_curve(LISSAJOUS["ellipse"]))
