"""Plant checks against physical laws and an independent Lagrangian derivation."""

import re

import numpy as np
import pytest
import sympy as sp

from contour_env.model.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm

ARM = TwoLinkArm(DEFAULT_PARAMS)
RNG = np.random.default_rng(1234)


def _random_states(n=200):
    q = RNG.uniform(-np.pi, np.pi, (n, 2))
    dq = RNG.uniform(-5, 5, (n, 2))
    return q, dq


# ----------------------------------------------------------------- independent derivation
def _lagrange_model(p: ArmParams):
    """M, C dq and G from Lagrange's equations with positions of the centres of mass."""
    q1, q2, d1, d2 = sp.symbols("q1 q2 d1 d2", real=True)
    t = sp.symbols("t")
    f1, f2 = sp.Function("f1")(t), sp.Function("f2")(t)
    # Centres of mass in the vertical plane, angles from the horizontal, q2 relative.
    x1, y1 = p.r1 * sp.cos(f1), p.r1 * sp.sin(f1)
    x2 = p.L1 * sp.cos(f1) + p.r2 * sp.cos(f1 + f2)
    y2 = p.L1 * sp.sin(f1) + p.r2 * sp.sin(f1 + f2)
    w1, w2 = sp.diff(f1, t), sp.diff(f1, t) + sp.diff(f2, t)
    kin = (
        sp.Rational(1, 2) * p.m1 * (sp.diff(x1, t) ** 2 + sp.diff(y1, t) ** 2)
        + sp.Rational(1, 2) * p.m2 * (sp.diff(x2, t) ** 2 + sp.diff(y2, t) ** 2)
        + sp.Rational(1, 2) * p.I1 * w1**2
        + sp.Rational(1, 2) * p.I2 * w2**2
    )
    pot = p.m1 * p.g * y1 + p.m2 * p.g * y2
    lag = kin - pot
    dd1, dd2 = sp.symbols("dd1 dd2")
    subs = {
        sp.diff(f1, t, 2): dd1,
        sp.diff(f2, t, 2): dd2,
        sp.diff(f1, t): d1,
        sp.diff(f2, t): d2,
    }
    taus = []
    for f in (f1, f2):
        eq = sp.diff(sp.diff(lag, sp.diff(f, t)), t) - sp.diff(lag, f)
        eq = eq.subs(subs).subs({f1: q1, f2: q2})
        taus.append(sp.expand(eq))
    mass = sp.Matrix([[sp.diff(tq, dd) for dd in (dd1, dd2)] for tq in taus])
    grav = sp.Matrix([tq.subs({dd1: 0, dd2: 0, d1: 0, d2: 0}) for tq in taus])
    cor = sp.Matrix([tq.subs({dd1: 0, dd2: 0}) for tq in taus]) - grav
    args = (q1, q2, d1, d2)
    return (
        sp.lambdify(args, mass, "numpy"),
        sp.lambdify(args, cor, "numpy"),
        sp.lambdify(args, grav, "numpy"),
    )


@pytest.mark.parametrize(
    "params", [DEFAULT_PARAMS, ArmParams(1.3, 0.7, 0.4, 0.3, 0.25, 0.1, 0.05, 0.02)]
)
def test_matches_lagrange_derivation(params):
    arm = TwoLinkArm(params)
    mass_f, cor_f, grav_f = _lagrange_model(params)
    q, dq = _random_states(100)
    m = arm.mass_matrix(q)
    cdq = np.einsum("nij,nj->ni", arm.coriolis_matrix(q, dq), dq)
    g = arm.gravity(q)
    for i in range(len(q)):
        args = (q[i, 0], q[i, 1], dq[i, 0], dq[i, 1])
        m_ref = np.array(mass_f(*args), dtype=float)
        c_ref = np.array(cor_f(*args), dtype=float).ravel()
        g_ref = np.array(grav_f(*args), dtype=float).ravel()
        np.testing.assert_allclose(m[i], m_ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(cdq[i], c_ref, rtol=1e-10, atol=1e-10 * np.abs(c_ref).max())
        np.testing.assert_allclose(g[i], g_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(arm.coriolis_force(q, dq), cdq, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------- paper properties
def test_property1_mass_matrix_spd_and_bounded():
    q, _ = _random_states(5000)
    m = ARM.mass_matrix(q)
    np.testing.assert_array_equal(m, np.swapaxes(m, 1, 2))
    eig = np.linalg.eigvalsh(m)
    assert eig.min() > 0
    # Bounds computed another way: M depends on q2 only, so scan q2 densely.
    grid = np.stack([np.zeros(20001), np.linspace(-np.pi, np.pi, 20001)], axis=1)
    eg = np.linalg.eigvalsh(ARM.mass_matrix(grid))
    assert eig.min() >= eg.min() - 1e-9 and eig.max() <= eg.max() + 1e-9
    # The Table-1 PID (Kd = 650) at 1 ms needs Kd*T/lambda_min(M) < 2 (NOTES.md item 2).
    assert 650 * 1e-3 / eg.min() < 2.0


def test_property2_skew_symmetry_with_finite_difference_mdot():
    q, dq = _random_states(300)
    h = 1e-6
    mdot = (ARM.mass_matrix(q + h * dq) - ARM.mass_matrix(q - h * dq)) / (2 * h)
    n = mdot - 2 * ARM.coriolis_matrix(q, dq)
    np.testing.assert_allclose(n + np.swapaxes(n, 1, 2), 0.0, atol=1e-7)
    x = RNG.normal(size=(len(q), 2))
    np.testing.assert_allclose(np.einsum("ni,nij,nj->n", x, n, x), 0.0, atol=1e-6)


def test_paper_printed_coriolis_fails_property2():
    """The paper's printed B (NOTES item 1) is not skew-consistent; ours is. Guards the fix."""
    q, dq = _random_states(50)
    p = DEFAULT_PARAMS
    hh = p.m2 * p.L1 * p.r2 * np.sin(q[:, 1])
    b = np.zeros((len(q), 2, 2))
    b[:, 0, 0] = -2 * hh * dq[:, 1]
    b[:, 0, 1] = -2 * hh * dq[:, 1] - 2 * hh * dq[:, 0]
    b[:, 1, 0] = -2 * hh * dq[:, 0]
    eps = 1e-6
    mdot = (ARM.mass_matrix(q + eps * dq) - ARM.mass_matrix(q - eps * dq)) / (2 * eps)
    n = mdot - 2 * b
    assert np.abs(n + np.swapaxes(n, 1, 2)).max() > 1e-2


def test_forward_dynamics_inverts_the_equation_of_motion():
    q, dq = _random_states(100)
    tau = RNG.normal(scale=20, size=(100, 2))
    ddq = ARM.forward_dynamics(q, dq, tau)
    lhs = np.einsum("nij,nj->ni", ARM.mass_matrix(q), ddq) + ARM.coriolis_force(q, dq)
    np.testing.assert_allclose(lhs + ARM.gravity(q), tau, rtol=1e-10, atol=1e-9)


def test_gravity_is_gradient_of_potential_and_points_down():
    q, _ = _random_states(100)
    zero = np.zeros_like(q)
    h = 1e-6
    for j in range(2):
        dqj = np.zeros(2)
        dqj[j] = h
        grad = (ARM.energy(q + dqj, zero) - ARM.energy(q - dqj, zero)) / (2 * h)
        np.testing.assert_allclose(ARM.gravity(q)[:, j], grad, rtol=1e-6, atol=1e-7)
    # Arm horizontal, pointing along +x: gravity pulls the tip down, so G1 > 0 (tau must hold it).
    assert ARM.gravity(np.array([0.0, 0.0]))[0] > 0
    # Arm straight up: no gravity torque.
    np.testing.assert_allclose(ARM.gravity(np.array([np.pi / 2, 0.0])), 0.0, atol=1e-12)


def test_energy_conserved_free_motion_10s():
    q = np.array([0.4, -0.8])
    dq = np.array([1.5, -2.0])
    e0 = ARM.energy(q, dq)
    tau = np.zeros(2)
    qb, dqb = q[None], dq[None]
    taub = tau[None]
    energies = []
    for _ in range(10_000):
        qb, dqb = ARM.rk4_step(qb, dqb, taub, 1e-3)
        energies.append(ARM.energy(qb, dqb)[0])
    drift = np.max(np.abs(np.array(energies) - e0)) / abs(e0)
    assert drift < 1e-6, drift
    # The arm really moved (not a trivially static test).
    assert np.abs(qb[0] - q).max() > 0.5


def test_rk4_substeps_converge_fourth_order():
    q0, dq0, tau = np.array([0.3, 0.3]), np.zeros(2), np.array([5.0, -2.0])

    def run(dt, sub):
        q, dq = q0, dq0
        for _ in range(int(round(0.2 / dt))):
            q, dq = ARM.rk4_step(q, dq, tau, dt, substeps=sub)
        return q

    ref = run(1e-3, 8)
    e1 = np.abs(run(0.02, 1) - ref).max()
    e2 = np.abs(run(0.02, 2) - ref).max()
    assert 10 < e1 / e2 < 24  # 2^4 = 16 for a fourth-order method


# ----------------------------------------------------------------- kinematics
@pytest.mark.parametrize("elbow", [1, -1])
def test_fk_ik_round_trip(elbow):
    lo, hi = DEFAULT_PARAMS.reach
    r = RNG.uniform(lo + 1e-3, hi - 1e-3, 500)
    ang = RNG.uniform(-np.pi, np.pi, 500)
    p = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    q = ARM.inverse_kinematics(p, elbow=elbow)
    np.testing.assert_allclose(ARM.forward_kinematics(q), p, atol=1e-12)
    assert np.all(np.sign(q[:, 1]) == elbow)
    # And the other way round, from joint space.
    qs = np.stack([RNG.uniform(-np.pi, np.pi, 500), elbow * RNG.uniform(0.1, 3.0, 500)], axis=1)
    qr = ARM.inverse_kinematics(ARM.forward_kinematics(qs), elbow=elbow)
    np.testing.assert_allclose(np.angle(np.exp(1j * (qr - qs))), 0.0, atol=1e-9)


def test_jacobian_and_jacobian_dot_against_finite_differences():
    q, dq = _random_states(200)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        col = (ARM.forward_kinematics(q + e) - ARM.forward_kinematics(q - e)) / (2 * h)
        np.testing.assert_allclose(ARM.jacobian(q)[:, :, j], col, atol=1e-8)
    jd = (ARM.jacobian(q + h * dq) - ARM.jacobian(q - h * dq)) / (2 * h)
    np.testing.assert_allclose(ARM.jacobian_dot(q, dq), jd, atol=1e-7)


def test_shapes_single_and_batch():
    q, dq = np.array([0.1, 0.2]), np.array([0.3, 0.4])
    assert ARM.mass_matrix(q).shape == (2, 2)
    assert ARM.mass_matrix(q[None]).shape == (1, 2, 2)
    assert ARM.coriolis_matrix(q, dq).shape == (2, 2)
    assert ARM.gravity(q).shape == (2,)
    assert ARM.forward_dynamics(q, dq, dq).shape == (2,)
    assert ARM.forward_kinematics(np.zeros((7, 2))).shape == (7, 2)
    assert ARM.jacobian(np.zeros((7, 2))).shape == (7, 2, 2)
    assert ARM.jacobian_dot(q, dq).shape == (2, 2)
    assert ARM.inverse_kinematics(np.array([0.2, 0.1])).shape == (2,)
    qn, dqn = ARM.rk4_step(q, dq, np.zeros(2), 1e-3)
    assert qn.shape == (2,) and dqn.shape == (2,)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\) or \(N, 2\)"):
        ARM.mass_matrix(np.zeros(3))


# ----------------------------------------------------------------- payload and validation
def test_payload_lumping_matches_three_body_energy():
    mp = 0.5
    arm_p = TwoLinkArm(DEFAULT_PARAMS.with_payload(mp))
    q, dq = _random_states(50)
    # Kinetic + potential energy of the tip point mass computed directly.
    tip = ARM.forward_kinematics(q)
    vtip = np.einsum("nij,nj->ni", ARM.jacobian(q), dq)
    e_tip = 0.5 * mp * np.sum(vtip**2, axis=1) + mp * DEFAULT_PARAMS.g * tip[:, 1]
    np.testing.assert_allclose(arm_p.energy(q, dq), ARM.energy(q, dq) + e_tip, rtol=1e-12)


@pytest.mark.parametrize(
    "field,value,pattern",
    [
        ("m1", 0.0, "m1"),
        ("m2", -1.0, "m2"),
        ("L1", 0.0, "L1"),
        ("I2", -0.1, "I2"),
        ("r1", 0.0, r"r1 must lie in \(0, L1\]"),
        ("r2", 0.5, r"r2 must lie in \(0, L2\]"),
        ("m1", float("nan"), "m1"),
    ],
)
def test_invalid_params_raise(field, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        ArmParams(**{field: value})


def test_unreachable_point_names_point_and_reach():
    with pytest.raises(ValueError, match=r"point \[0\.5, 0\.0\].*reach is \[0\.05, 0\.35\]"):
        ARM.inverse_kinematics(np.array([0.5, 0.0]))
    with pytest.raises(ValueError, match="unreachable"):
        ARM.inverse_kinematics(np.array([[0.2, 0.1], [0.01, 0.0]]))
    with pytest.raises(ValueError, match="elbow"):
        ARM.inverse_kinematics(np.array([0.2, 0.1]), elbow=0)


@pytest.mark.parametrize("bad", [[np.nan, 0.1], [0.2, np.inf], [-np.inf, np.nan]])
def test_a_non_finite_point_is_refused_as_not_finite(bad):
    """It used to read "point [nan, 0.1] at distance nan m is unreachable"."""
    msg = f"point {[float(v) for v in bad]} must be finite (x, y in m)"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ARM.inverse_kinematics(np.array([[0.2, 0.1], bad]))
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ARM.inverse_kinematics(np.array(bad))
