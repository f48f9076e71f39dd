"""Controllers: numerical safety, sign conventions, adaptation and validation."""

import re

import numpy as np
import pytest

from contour_env.control.laws import (
    ANTSMC,
    CCCANTSMC,
    CONTROLLERS,
    NONSINGULAR,
    NTSMC,
    PID,
    Reference,
    make_controller,
    sig,
)
from contour_env.model.plant import DEFAULT_PARAMS, TwoLinkArm

ARM = TwoLinkArm(DEFAULT_PARAMS)
Q_STAR = ARM.inverse_kinematics(np.array([0.2, 0.15]), elbow=1)


def _static_ref(n, qd=Q_STAR, normal=(0.0, 1.0)):
    qd = np.broadcast_to(qd, (n, 2)).copy()
    z = np.zeros((n, 2))
    nrm = np.broadcast_to(np.asarray(normal, float), (n, 2)).copy()
    return Reference(qd, z, z.copy(), ARM.forward_kinematics(qd), nrm)


def _regulate(ctrl, q0, ticks, ref=None, plant=ARM):
    n = len(q0)
    ref = ref or _static_ref(n)
    ctrl.reset(n)
    q, dq = q0.copy(), np.zeros_like(q0)
    errs = []
    for _ in range(ticks):
        tau = ctrl.compute(q, dq, ref)
        q, dq = plant.rk4_step(q, dq, tau, 1e-3)
        errs.append(q - ref.qd)
    return np.array(errs)


@pytest.mark.parametrize(
    "name,boundary",
    [("PID", "sgn")] + [(n, b) for n in CONTROLLERS if n != "PID" for b in ("sgn", "sat", "tanh")],
)
def test_no_nan_or_inf_at_10000_states_with_edge_cases(name, boundary):
    rng = np.random.default_rng(7)
    n = 10_000
    qd = rng.uniform(-np.pi, np.pi, (n, 2))
    e = rng.uniform(-2, 2, (n, 2)) * 10.0 ** rng.uniform(-12, 0, (n, 2))
    de = rng.uniform(-20, 20, (n, 2))
    # Edge cases: e = 0 exactly with de != 0, de = 0, both zero, e tiny, s = 0 on one joint.
    e[:500] = 0.0
    de[500:1000] = 0.0
    e[1000:1100] = 0.0
    de[1000:1100] = 0.0
    e[1100:1200] = 1e-300
    e[1200:1300, 0] = -1e-16
    q = qd + e
    dq = de
    ref = Reference(
        qd,
        np.zeros((n, 2)),
        rng.normal(size=(n, 2)),
        None,
        np.stack([np.cos(qd[:, 0]), np.sin(qd[:, 0])], axis=1),
    )
    kwargs = {} if name == "PID" else {"boundary": boundary}
    ctrl = make_controller(name, ARM, **kwargs)
    ctrl.reset(n)
    for _ in range(3):  # a few ticks, so the integral / K_hat update is exercised too
        tau = ctrl.compute(q, dq, ref)
        assert np.all(np.isfinite(tau)), f"{name} produced non-finite torque"
    for v in ctrl.internals().values():
        assert np.all(np.isfinite(v))


def test_signed_power_is_odd_and_finite():
    x = np.array([-4.0, -1e-300, 0.0, 1e-300, 4.0])
    y = sig(x, 0.6)
    np.testing.assert_allclose(y, [-(4**0.6), -(1e-300**0.6), 0.0, 1e-300**0.6, 4**0.6])
    assert sig(np.array([0.0]), 0.5)[0] == 0.0 and np.all(sig(-x, 0.5) == -sig(x, 0.5))


def test_regularised_derivative_is_exact_above_delta():
    c = ANTSMC(ARM, delta=1e-3)
    e = np.array([[0.01, -0.2]])
    de = np.array([[0.3, -0.5]])
    expect = 0.6 * np.abs(e) ** (-0.4) * de
    np.testing.assert_allclose(c._dpow(e, de, 0.6), expect)
    # Below delta the gain is frozen at its value at delta.
    e_small = np.array([[1e-6, 0.0]])
    np.testing.assert_allclose(c._dpow(e_small, de, 0.6), 0.6 * 1e-3 ** (-0.4) * de)


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_each_controller_reduces_a_small_joint_error(name):
    q0 = np.array([Q_STAR + [0.02, -0.015], Q_STAR + [-0.01, 0.02]])
    errs = _regulate(make_controller(name, ARM), q0, 600)
    e0 = np.abs(q0 - Q_STAR).max()
    assert np.abs(errs[-100:]).max() < 0.1 * e0, name
    # The same law with its torque sign flipped drives the error away (the sign matters).
    flipped = make_controller(name, ARM)
    orig = flipped.compute
    flipped.compute = lambda q, dq, ref: 2 * ARM.gravity(q) - orig(q, dq, ref)
    with np.errstate(all="ignore"):
        errs_f = _regulate(flipped, q0, 300)
    worst = np.where(np.isfinite(errs_f), np.abs(errs_f), np.inf).max()
    assert worst > 5 * e0


def _sdot(c, q, dq, ref, tau, ab=0.6, eta=0.5):
    """ds/dt of the law's sliding variable s = de + c1 sig(e)^ab + c2 sig(e)^eta on the true
    arm under ``tau``, written here from the definition (|e| > delta: no regularisation)."""
    e, de = q - ref.qd, dq - ref.dqd
    dde = ARM.forward_dynamics(q, dq, tau) - ref.ddqd
    return dde + c.c1 * ab * np.abs(e) ** (ab - 1) * de + c.c2 * eta * np.abs(e) ** (eta - 1) * de


@pytest.mark.parametrize("name,upsilon", [("NTSMC", 0.0), ("ANTSMC", 0.0), ("NTSMC", None)])
def test_sliding_dynamics_on_the_nominal_arm_are_m_sdot_plus_c_s_equals_the_switching_term(
    name, upsilon
):
    """On the exact model (no fault, no disturbance, K_hat = 0), tau = M acc - C (s - dq) + G
    - M k sw(s) closes the loop to M ds/dt + C s = -M k sw(s), with sw(s) = s|s| +
    sgn(s)|s|^mu: 0 without the switching term. A flipped Coriolis term leaves 5 N m here, a
    flipped acceleration feed-forward 34 N m (neither is seen by the regulation tests)."""
    rng = np.random.default_rng(7)
    n = 64
    q = rng.uniform(-1.5, 1.5, (n, 2)) + [0.0, 0.2]
    dq = rng.uniform(-2.0, 2.0, (n, 2))
    e = rng.choice([-1, 1], (n, 2)) * rng.uniform(0.01, 0.3, (n, 2))  # |e| > delta = 1e-3
    ref = Reference(q - e, dq - rng.uniform(-1, 1, (n, 2)), rng.uniform(-5, 5, (n, 2)))
    kw = {} if upsilon is None else {"upsilon": upsilon}
    c = make_controller(name, ARM, **kw)
    c.reset(n)
    tau = c.compute(q, dq, ref)
    s = c.internals()["s"]
    np.testing.assert_allclose(
        s, (dq - ref.dqd) + c.c1 * sig(q - ref.qd, 0.6) + c.c2 * sig(q - ref.qd, 0.5)
    )
    lhs = np.einsum("nij,nj->ni", ARM.mass_matrix(q), _sdot(c, q, dq, ref, tau))
    lhs += np.einsum("nij,nj->ni", ARM.coriolis_matrix(q, dq), s)
    k = c.upsilon  # K_hat = 0 and k_bound = 0: k = upsilon
    sw = k * (s * np.abs(s) + np.sign(s) * np.abs(s) ** 0.5)
    rhs = -np.einsum("nij,nj->ni", ARM.mass_matrix(q), sw)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9)
    if upsilon == 0.0:
        assert np.abs(lhs).max() < 1e-9


def test_pid_integral_opposes_a_persistent_error_by_ki_e_dt_a_tick():
    """Held at a constant error e, PID's torque moves by -Ki e dt each tick (a forward rectangle
    sum: the first tick has no integral), so the integral pushes against the error."""
    pid = PID(ARM, dt=1e-3, kp=(4500.0, 4000.0), ki=(150.0, 120.0), kd=(650.0, 600.0))
    pid.reset(1)
    ref = _static_ref(1)
    e = np.array([[0.02, -0.03]])
    taus = np.array([pid.compute(ref.qd + e, np.zeros((1, 2)), ref)[0] for _ in range(5)])
    np.testing.assert_allclose(taus[0], -np.array([4500.0, 4000.0]) * e[0])
    np.testing.assert_allclose(
        np.diff(taus, axis=0), np.tile(-np.array([150.0, 120.0]) * e[0] * 1e-3, (4, 1))
    )


def _contour_offset_run(ctrl, offset=0.004, ticks=400):
    """Start at a pure contour offset: displaced along the contour normal from the reference."""
    normal = np.array([-np.sin(0.7), np.cos(0.7)])
    p_star = ARM.forward_kinematics(Q_STAR)
    q0 = ARM.inverse_kinematics(p_star + offset * normal, elbow=1)[None]
    ref = _static_ref(1, normal=normal)
    ctrl.reset(1)
    q, dq = q0.copy(), np.zeros_like(q0)
    eps = []
    for _ in range(ticks):
        tau = ctrl.compute(q, dq, ref)
        q, dq = ARM.rk4_step(q, dq, tau, 1e-3)
        eps.append(float(normal @ (ARM.forward_kinematics(q)[0] - p_star)))
    return np.array(eps)


def _rms(x):
    return float(np.sqrt(np.mean(x**2)))


def test_contour_term_reduces_a_pure_contour_offset_faster():
    base = _rms(_contour_offset_run(CCCANTSMC(ARM, kp_c=0.0, kd_c=0.0)))
    # Table 1's Kp = 500 alone: strictly faster, if only slightly (the term is ~1e3 times weaker
    # than the sliding-mode part at these gains, see the README).
    assert _rms(_contour_offset_run(CCCANTSMC(ARM, kd_c=0.0))) < base
    strong = _rms(_contour_offset_run(CCCANTSMC(ARM, kp_c=2e5, kd_c=2e3)))
    assert strong < 0.97 * base
    # With the paper's printed "+" sign (NOTES item 6) the contour error decays more slowly.
    wrong = CCCANTSMC(ARM, kp_c=2e5, kd_c=2e3)
    wrong_term = wrong._contour_term
    wrong._contour_term = lambda q, dq, ref, jac: -wrong_term(q, dq, ref, jac)
    assert _rms(_contour_offset_run(wrong)) > 1.03 * base


def test_contour_term_direction_is_minus_jt_n():
    """tau_c = -(Kp eps + Kd deps) J^T n: at a static offset +d along n it pushes back along -n."""
    c = CCCANTSMC(ARM, kp_c=1.0, kd_c=0.0)
    c.reset(1)
    normal = np.array([0.0, 1.0])
    q = Q_STAR[None] + np.array([[0.01, 0.0]])
    ref = _static_ref(1, normal=normal)
    tau_c = c._contour_term(q, np.zeros((1, 2)), ref, None)[0]
    jac = ARM.jacobian(q)[0]
    eps = normal @ jac @ (q[0] - Q_STAR)
    np.testing.assert_allclose(tau_c, -eps * jac.T @ normal)
    # The task-space force J^-T tau_c points against the offset.
    force = np.linalg.solve(jac.T, tau_c)
    assert np.sign(force @ normal) == -np.sign(eps)


def test_adaptive_estimate_learns_a_constant_disturbance():
    """A constant unmodelled torque d_ext on the plant: M ddq + C dq + G + phi = tau with
    phi = -d_ext; eq. 24 adds +K_hat to cancel K = phi, so K_hat must converge to -d_ext.
    (A wrong sign in eq. 27 would make K_hat run away from it.)"""
    d_ext = np.array([[8.0, -5.0]])
    ctrl = ANTSMC(ARM, xi=1000.0, upsilon=5.0)
    ref = _static_ref(1)
    ctrl.reset(1)
    q, dq = Q_STAR[None].copy(), np.zeros((1, 2))
    for _ in range(4000):
        tau = ctrl.compute(q, dq, ref)
        q, dq = ARM.rk4_step(q, dq, tau + d_ext, 1e-3)
    np.testing.assert_allclose(ctrl.k_hat[0], -d_ext[0], rtol=0.1)
    # NTSMC has no estimate.
    nt = NTSMC(ARM)
    nt.reset(1)
    nt.compute(q, dq, ref)
    assert np.all(nt.internals()["k_hat"] == 0)


def test_leakage_and_projection_bound_k_hat():
    ref = _static_ref(1)
    for kw, bound in [({"k_max": 3.0}, 3.0), ({"leakage": 50.0}, None)]:
        ctrl = ANTSMC(ARM, xi=500.0, **kw)
        ctrl.reset(1)
        q = Q_STAR[None] + 0.05
        for _ in range(200):
            ctrl.compute(q, np.zeros((1, 2)), ref)  # frozen error: K_hat ratchets without a bound
        if bound is not None:
            assert np.abs(ctrl.k_hat).max() <= bound + 1e-12
    free = ANTSMC(ARM, xi=500.0)
    free.reset(1)
    leak = ANTSMC(ARM, xi=500.0, leakage=50.0)
    leak.reset(1)
    for _ in range(200):
        free.compute(Q_STAR[None] + 0.05, np.zeros((1, 2)), ref)
        leak.compute(Q_STAR[None] + 0.05, np.zeros((1, 2)), ref)
    assert np.abs(leak.k_hat).max() < 0.7 * np.abs(free.k_hat).max()


def test_reset_clears_internal_state():
    for ctrl in (PID(ARM), ANTSMC(ARM)):
        ref = _static_ref(1)
        ctrl.reset(1)
        for _ in range(10):
            ctrl.compute(Q_STAR[None] + 0.1, np.zeros((1, 2)), ref)
        ctrl.reset(3)
        state = ctrl.integral if isinstance(ctrl, PID) else ctrl.k_hat
        assert state.shape == (3, 2) and np.all(state == 0)


def test_table1_defaults():
    p = PID(ARM)
    assert p.kp.tolist() == [4500, 4500] and p.ki.tolist() == [150, 150]
    assert p.kd.tolist() == [650, 650]
    c = CCCANTSMC(ARM)
    assert c.p.c1 == (10, 10) and c.p.c2 == (10, 13.5) and c.p.upsilon == (50, 165)
    assert (c.p.alpha, c.p.beta, c.p.eta, c.p.xi) == (3, 5, 0.5, 10)
    assert (c.kp_c, c.kd_c) == (500, 100)


def test_nonsingular_option_needs_no_regularisation():
    c = ANTSMC(ARM, **NONSINGULAR)
    assert 1 < c.p.alpha / c.p.beta < 2 and c.p.eta > 1
    e = np.array([[0.0, 1e-9]])
    de = np.array([[1.0, 1.0]])
    np.testing.assert_allclose(
        c._dpow(e, de, c.p.alpha / c.p.beta), [[0.0, 1.4 * 1e-9**0.4]], rtol=1e-9
    )


def test_batch_equals_single():
    rng = np.random.default_rng(3)
    q0 = Q_STAR + rng.normal(scale=0.05, size=(4, 2))
    for name in CONTROLLERS:
        batch = _regulate(make_controller(name, ARM), q0, 50)
        for i in range(4):
            single = _regulate(make_controller(name, ARM), q0[i : i + 1], 50)
            np.testing.assert_array_equal(batch[:, i], single[:, 0])


@pytest.mark.parametrize(
    "factory,pattern",
    [
        (lambda: PID(ARM, kp=-1), "kp must be > 0"),
        (lambda: PID(ARM, kd=[1, 2, 3]), "kd must be a finite scalar or a pair"),
        (lambda: ANTSMC(ARM, mu=1.5), r"mu must lie in \(0, 1\)"),
        (lambda: ANTSMC(ARM, c1=0), "c1 must be > 0"),
        (lambda: ANTSMC(ARM, xi=-1), "xi must lie in"),
        (lambda: ANTSMC(ARM, delta=0), "delta must lie in"),
        (lambda: ANTSMC(ARM, boundary="soft"), "boundary must be one of"),
        (lambda: ANTSMC(ARM, gamma=1), "unknown parameter 'gamma' for ANTSMC"),
        (lambda: CCCANTSMC(ARM, kp_c=-5), "kp_c must lie in"),
        (lambda: PID(ARM, dt=0), "dt must lie in"),
        (lambda: make_controller("CCANTSMC", ARM), "did you mean 'CCCANTSMC'"),
    ],
)
def test_invalid_parameters_raise(factory, pattern):
    with pytest.raises(ValueError, match=pattern):
        factory()


SMC_NAMES = "'alpha', 'beta', 'boundary', 'c1', 'c2', 'delta', 'eta', 'k_bound', 'k_max'"


@pytest.mark.parametrize(
    "name,msg",
    [
        ("PID", "unknown parameter 'bogus' for PID; expected one of ['kd', 'ki', 'kp']"),
        ("PID-tuned", "unknown parameter 'bogus' for PID; expected one of ['kd', 'ki', 'kp']"),
        (
            "NTSMC",
            f"unknown parameter 'bogus' for NTSMC; expected one of [{SMC_NAMES}, 'leakage', "
            "'mu', 'phi', 'upsilon', 'xi']",
        ),
        (
            "CCCANTSMC-tuned",
            f"unknown parameter 'bogus' for CCCANTSMC; expected one of [{SMC_NAMES}, 'kd_c', "
            "'kp_c', 'leakage', 'mu', 'phi', 'upsilon', 'xi']",
        ),
    ],
)
def test_an_unknown_parameter_is_one_line_naming_it_and_the_valid_ones(name, msg):
    """PID's was Python's raw TypeError from ``PID.__init__``; now every law says the same."""
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        make_controller(name, ARM, bogus=1)
    assert make_controller(name, ARM, dt=2e-3).dt == 2e-3  # make_controller's own dt


def test_paper_sensitivity_eq45_order_moves_the_gain_outside_m():
    """eval/paper_sensitivity.py's variant of the switching term (eq. 45 as printed):
    tau differs from the package's law by M (k sw) - k (M sw), computed here by hand; with
    equal gains on both joints (k a scalar per episode) the two orders are one law."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "eval" / "paper_sensitivity.py"
    spec = importlib.util.spec_from_file_location("paper_sensitivity", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(3)
    n = 16
    q = rng.uniform(-1.0, 1.0, (n, 2)) + [0.0, 1.2]
    dq = rng.uniform(-1.0, 1.0, (n, 2))
    ref = Reference(q - rng.uniform(-0.2, 0.2, (n, 2)), dq - 0.1, rng.uniform(-1, 1, (n, 2)))
    m = ARM.mass_matrix(q)
    for cls in (NTSMC, ANTSMC):
        for upsilon in ((50.0, 165.0), (80.0, 80.0)):
            ours, outer = cls(ARM, upsilon=upsilon), mod.gain_outside_m(cls)(ARM, upsilon=upsilon)
            ours.reset(n)
            outer.reset(n)
            ours.k_hat[:] = outer.k_hat[:] = rng.uniform(-20, 20, (n, 2))
            t_ours, t_outer = ours.compute(q, dq, ref), outer.compute(q, dq, ref)
            s = ours.internals()["s"]
            sw = s * np.abs(s) + np.sign(s) * np.sqrt(np.abs(s))
            kn = np.max(np.abs(outer.k_hat), axis=1, keepdims=True) if cls is ANTSMC else 0.0
            k = kn + np.asarray(upsilon) if cls is ANTSMC else np.asarray(upsilon) + 0 * s
            want = np.einsum("nij,nj->ni", m, k * sw) - k * np.einsum("nij,nj->ni", m, sw)
            np.testing.assert_allclose(t_outer - t_ours, want, rtol=1e-9, atol=1e-9)
            np.testing.assert_array_equal(outer.k_hat, ours.k_hat)  # the same update
            if upsilon[0] == upsilon[1]:
                np.testing.assert_allclose(want, 0.0, atol=1e-9)
            else:
                assert np.abs(want).max() > 1.0
