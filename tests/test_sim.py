"""Closed-loop simulation, metrics and the paper scenario."""

import numpy as np
import pytest

from contour_env.bench.paper import PAPER_TABLE2, improvements, main, run_paper_table
from contour_env.control.laws import CONTROLLERS, make_controller
from contour_env.engine import BatchSim, simulate
from contour_env.model import metrics
from contour_env.model.contours import Circle, paper_triangle
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario
from contour_env.model.world import (
    ActuatorSpec,
    NoiseDisturbanceSpec,
    SensorSpec,
    UncertaintySpec,
    WorldSpec,
)


@pytest.fixture(scope="module")
def paper_results():
    return run_paper_table("paper", record=True)


def test_online_metrics_equal_whole_trajectory_metrics(paper_results):
    sc = get_scenario("paper")
    for r in paper_results.values():
        tr = r.trajectories
        direct = metrics.summarize(tr["q"] - tr["qd"], tr["eps"], tr["tau"], sc.dt)
        for k in metrics.METRIC_NAMES:
            np.testing.assert_allclose(r.metrics[k], direct[k], rtol=1e-10)


def test_metrics_by_hand():
    e = np.array([[3.0, 0.0], [4.0, 1.0]])  # (T, 2)
    np.testing.assert_allclose(metrics.joint_rms(e), [np.sqrt(12.5), np.sqrt(0.5)])
    eps = np.array([-0.3, 0.1, 0.2])
    assert metrics.contour_max(eps) == pytest.approx(0.3)
    tau = np.array([[0.0, 1.0], [2.0, 1.0], [1.0, 1.0]])
    # Total variation 2 + 1 = 3 on joint 1 over 3 samples of 0.5 s.
    np.testing.assert_allclose(metrics.chattering(tau, 0.5), [3 / 1.5, 0.0])
    with pytest.raises(ValueError, match="dt must be > 0"):
        metrics.chattering(tau, 0.0)


def test_exact_contour_error_matches_the_recorded_path(paper_results):
    sc = get_scenario("paper")
    tr = paper_results["PID"].trajectories
    arm = TwoLinkArm(sc.params)
    p = arm.forward_kinematics(tr["q"][0])
    np.testing.assert_allclose(p, tr["p"][0])
    signed, _ = sc.contour.exact_error(p)
    np.testing.assert_allclose(tr["eps"][0], signed)
    # Mid-edge, close to the contour, the paper's estimate (eq. 40) is the exact distance; near
    # the corners (t = 1 s, 2 s) it is not (NOTES item 10).
    t = tr["t"]
    mid = (np.abs(t - np.round(t)) > 0.2) & (t > 0.5)
    np.testing.assert_allclose(tr["eps_est"][0][mid], tr["eps"][0][mid], atol=1e-12)
    near = np.abs(t - 1.0) < 0.05
    assert np.abs(tr["eps_est"][0][near] - tr["eps"][0][near]).max() > 3e-5


def test_paper_scenario_definition():
    sc = get_scenario("paper")
    assert sc.dt == 1e-3 and sc.n_ticks == 3000 and sc.q0 == (0.3, 0.3)
    p, _, _ = sc.contour.reference(np.array([0.0, 1.0, 2.0, 3.0]))
    np.testing.assert_allclose(p, [[0.3, 0.1], [0.1, 0.3], [0.1, 0.1], [0.3, 0.1]], atol=1e-12)
    sim = BatchSim(sc, make_controller("PID", TwoLinkArm(sc.params)))
    sim.reset([0])
    assert not sim.world.fault_active(1.499)[0] and sim.world.fault_active(1.5)[0]


def test_paper_ordering_pid_worst(paper_results):
    """The one ordering of Table 2 that our physics reproduces: PID has the largest contour RMS.

    (CCCANTSMC vs ANTSMC is a tie at Table 1's gains; see the README.)"""
    c = {k: float(v.metrics["contour_rms"][0]) for k, v in paper_results.items()}
    assert max(c, key=c.get) == "PID"
    imp = improvements(paper_results)
    assert imp["PID"] > 20.0
    assert set(PAPER_TABLE2) == set(CONTROLLERS)


def test_paper_table2_agrees_with_the_papers_own_improvement_figures():
    """The paper's improvements are 1 - CCCANTSMC's contour RMS over each other law's, so the
    transcribed contour column must give them (to their printed 0.1 %): a typo in it shows."""
    from contour_env.bench.paper import PAPER_IMPROVEMENT

    ours = PAPER_TABLE2["CCCANTSMC"][2]
    assert set(PAPER_IMPROVEMENT) == set(PAPER_TABLE2) - {"CCCANTSMC"}
    for name, claimed in PAPER_IMPROVEMENT.items():
        assert round(100 * (1 - ours / PAPER_TABLE2[name][2]), 1) == claimed, name


def test_paper_golden_values(paper_results):
    """Golden regression values of this implementation (not the paper's numbers); a change to
    the physics, the controllers or the scenario shows up here."""
    got = {k: float(v.metrics["contour_rms"][0]) for k, v in paper_results.items()}
    golden = {"PID": 7.70e-3, "NTSMC": 4.48e-3, "ANTSMC": 4.477e-3, "CCCANTSMC": 4.479e-3}
    for k, v in golden.items():
        assert got[k] == pytest.approx(v, rel=2e-3), (k, got[k])


@pytest.mark.parametrize("engine", ["auto", "numpy"])
def test_paper_golden_values_after_the_transient(engine):
    """Golden values of the paper run's contour RMS over t >= 0.5 s and over the fault window
    t >= 1.5 s (this implementation's, on both engines). 99.9 % of the whole run's squared
    contour error falls in its first 0.1 s, so the whole-run golden values above barely see
    the fault, the adaptation or the cross-coupling: these windows do."""
    res = run_paper_table("paper", record=True, engine=engine)
    golden = {  # [m]: (t >= 0.5 s, t >= 1.5 s)
        "PID": (4.7745e-4, 4.2778e-4),
        "NTSMC": (1.4765e-4, 9.7237e-6),
        "ANTSMC": (1.3730e-4, 1.1550e-5),
        "CCCANTSMC": (1.3774e-4, 1.1538e-5),
    }
    for name, (after_transient, fault_window) in golden.items():
        eps = np.asarray(res[name].trajectories["eps"])[0]
        t = np.arange(eps.size) * get_scenario("paper").dt
        got = [float(np.sqrt(np.mean(eps[t >= t0] ** 2))) for t0 in (0.5, 1.5)]
        assert got == pytest.approx([after_transient, fault_window], rel=2e-4), (name, got)


def test_batch_equals_single_with_random_scenario():
    sc = Scenario(
        name="random",
        contour=paper_triangle(),
        uncertainty=UncertaintySpec(mass_scale=(0.8, 1.2), payload_kg=(0.0, 0.5)),
        world=WorldSpec(disturbances=(NoiseDisturbanceSpec(std_nm=(0.5, 2.0)),)),
        sensor=SensorSpec(q_noise_std_rad=1e-4, delay_ticks=(0, 2)),
        actuator=ActuatorSpec(torque_limit_nm=500.0, time_constant_s=0.002),
        q0_spread_rad=0.05,
        duration_s=0.3,
    )
    model = TwoLinkArm(sc.params)
    seeds = [11, 12, 13]
    batch = simulate(sc, make_controller("CCCANTSMC", model), seeds, record=True)
    for i, s in enumerate(seeds):
        single = simulate(sc, make_controller("CCCANTSMC", model), [s], record=True)
        for k in ("q", "tau", "eps"):
            np.testing.assert_allclose(
                batch.trajectories[k][i], single.trajectories[k][0], rtol=0, atol=1e-12
            )
    # Different seeds give different episodes.
    assert not np.allclose(batch.trajectories["q"][0], batch.trajectories["q"][1])


def test_residual_zero_reproduces_base_and_override_replaces_it():
    sc = get_scenario("paper").replace(duration_s=0.2)
    model = TwoLinkArm(sc.params)
    base = simulate(sc, make_controller("ANTSMC", model), [0], record=True)
    sim = BatchSim(sc, make_controller("ANTSMC", model), record=True)
    r = sim.run([0], residual_fn=lambda s: np.zeros((s.n, 2)))
    np.testing.assert_array_equal(r.trajectories["q"], base.trajectories["q"])
    sim.reset([0])
    sim.tick(torque_override=np.array([[5000.0, -5000.0]]))
    np.testing.assert_array_equal(sim.last["tau"], [[1000.0, -1000.0]])  # clipped to the limit


def test_circle_scenario_runs_and_tracks():
    sc = Scenario(
        name="circle", contour=Circle((0.2, 0.1), 0.05, period_s=2.0), q0=(0.0, 1.5), duration_s=2.0
    )
    q0 = TwoLinkArm(sc.params).inverse_kinematics(sc.contour.reference(0.0)[0])
    sc = sc.replace(q0=tuple(q0))
    r = simulate(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params)), [0])
    assert r.metrics["contour_rms"][0] < 1e-3


def test_unreachable_scenario_rejected_when_built():
    with pytest.raises(ValueError, match=r"scenario 'far': contour .* outside the arm's reach"):
        Scenario(name="far", contour=Circle((0.3, 0.0), 0.2, period_s=2.0))


def test_unknown_scenario_lists_names():
    with pytest.raises(ValueError, match=r"unknown scenario 'papr' \(did you mean 'paper'\?\)"):
        get_scenario("papr")


def test_paper_command_prints_table_and_writes_figures(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "CCCANTSMC" in out and "0.0076" in out  # the paper's PID contour RMS beside ours
    for name in ("fig6_joint_tracking.png", "fig7_joint_error.png", "fig8_contour.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert main(["--scenario", "nope", "--no-plots"]) == 2


@pytest.mark.parametrize(
    "name,kind",
    [
        ("tri_nominal", "lanes"),  # straight pieces, ideal sensor
        ("tri_delay", "scalar"),  # sensing delay: v0.1 ran the scalar kernel
        ("circle_bias", "scalar"),  # an arc
        ("tri_noise", "numpy"),  # a noisy sensor: v0.1 had no compiled path for it
    ],
)
def test_engine_v01_picks_the_kernel_release_01_picked(name, kind):
    """engine="v0.1" (what --suite v1 scores with) runs each v1 scenario where v0.1 ran it, so
    the v1 suite's published numbers reproduce; "auto" runs them all on the lanes today."""
    from contour_env.engine import make_sim
    from contour_env.engine.compiled import FastBatchSim

    sc = get_scenario(name, suite="v1")
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
    sim = make_sim(sc, ctrl, engine="v0.1")
    if kind == "numpy":
        assert isinstance(sim, BatchSim)
        return
    assert isinstance(sim, FastBatchSim) and sim.lanes == "v0.1"
    sim.reset(list(range(2)))
    assert sim._use_lanes() == (kind == "lanes")
    auto = make_sim(sc, ctrl, engine="auto")
    auto.reset(list(range(2)))
    assert auto._use_lanes()


def test_engine_v01_reproduces_the_scalar_kernel_bitwise():
    """On a delay scenario "v0.1" is the scalar kernel exactly, not merely close to it."""
    from contour_env.engine.compiled import FastBatchSim

    sc = get_scenario("tri_delay", suite="v1").replace(duration_s=0.3)
    mk = lambda: make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)  # noqa: E731
    a = FastBatchSim(sc, mk(), lanes="v0.1").run([0, 1])
    b = FastBatchSim(sc, mk(), lanes=False).run([0, 1])
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k])


def test_bad_lanes_value_is_one_line():
    from contour_env.engine.compiled import FastBatchSim

    sc = get_scenario("tri_nominal", suite="v1")
    with pytest.raises(ValueError, match=r"lanes must be None, True, False or 'v0.1', got 'x'"):
        FastBatchSim(sc, make_controller("PID", TwoLinkArm(sc.params), sc.dt), lanes="x")


def test_env_engine_v01_resolves_as_release_01_did():
    """The agents' path (run_agent -> the env) takes "v0.1" too, so v1 agents are scored where
    v0.1 scored them: numpy for a noisy sensor, the compiled engine with v0.1's kernel choice."""
    from contour_env.envs.config import make_config

    assert make_config(scenario=get_scenario("tri_noise", suite="v1"), engine="v0.1").engine == (
        "numpy"
    )
    assert make_config(scenario=get_scenario("tri_delay", suite="v1"), engine="v0.1").engine == (
        "v0.1"
    )
