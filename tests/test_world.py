"""Tests of contour_env.model.world and contour_env.model.rng: fault profiles, the paper fault, the
fault
library, friction, disturbances, sensors, actuators, seeding and validation."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from contour_env.model import world as w
from contour_env.model.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm
from contour_env.model.rng import COMPONENTS, batch_generators, episode_generators

SEEDS = [11, 22, 33, 44, 55]


def gens(name: str, seeds=SEEDS):
    return [g[name] for g in batch_generators(seeds)]


def states(n: int, seed: int = 0):
    r = np.random.default_rng(seed)
    return r.uniform(-1.5, 1.5, (n, 2)), r.uniform(-3.0, 3.0, (n, 2)), r.uniform(-50, 50, (n, 2))


# ===================================================================== fault profile


def test_fault_profile_hand_points():
    tf, sigma = 1.5, 10.0
    assert w.fault_profile(1.0, tf, sigma) == 0.0
    assert w.fault_profile(tf, tf, sigma) == 0.0
    assert w.fault_profile(tf + 1.0 / sigma, tf, sigma) == pytest.approx(1.0 - math.exp(-1.0))
    assert w.fault_profile(tf + 0.3, tf, sigma) == pytest.approx(1.0 - math.exp(-3.0))
    assert w.fault_profile(100.0, tf, sigma) == 1.0


def test_fault_profile_vectorised():
    onset = np.array([0.5, 1.0, 2.0])
    sigma = np.array([1.0, 2.0, 4.0])
    got = w.fault_profile(1.5, onset, sigma)
    want = [1 - math.exp(-1.0 * 1.0), 1 - math.exp(-2.0 * 0.5), 0.0]
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
    t = np.array([0.0, 0.5, 0.75])
    np.testing.assert_allclose(w.fault_profile(t, 0.5, 4.0), [0.0, 0.0, 1 - math.exp(-1.0)])


def test_fault_shortcuts_match_formula():
    # Before every onset and after saturation the faults skip the formula: same numbers.
    f = w.BiasTorque([1.0, 1.2], [10.0, 50.0], (True, True), [[1.0, 2.0], [3.0, 4.0]])
    for t in (0.0, 0.99, 1.0, 1.1, 1.5, 5.0, 6.0, 100.0):
        want = w.fault_profile(t, f.onset_s, f.sigma_per_s)[:, None] * f.bias_nm
        np.testing.assert_array_equal(f.profile(t)[:, :1] * f.bias_nm, want)
        np.testing.assert_array_equal(f.force(t, np.zeros((2, 2)), np.zeros((2, 2))), want)


# ===================================================================== paper fault


def test_paper_fault_hand_value():
    assert w.DEFAULT_SIGMA_PER_S == 10.0
    fault = w.PaperFaultSpec().sample(gens("fault", [3]))
    q = np.array([[0.5, 0.4]])
    dq = np.array([[1.0, 2.0]])
    tau = np.array([[7.0, -3.0]])
    gamma = 1.0 - math.exp(-10.0 * (2.0 - 1.5))
    phi1 = 30.0 * math.sin(0.5 * 0.4) + 4.0 * math.cos(1.0 * 0.4) + 15.0 * math.cos(1.0 * 2.0)
    got = fault.force(2.0, q, dq, tau)
    assert got[0, 0] == pytest.approx(gamma * phi1, rel=1e-13)
    assert got[0, 1] == 0.0
    assert np.all(fault.force(1.49, q, dq, tau) == 0.0)
    assert not fault.fault_active(1.49)[0] and fault.fault_active(1.5)[0]


def test_world_callback_adds_force_to_tau_in_rk4():
    # A constant force (bias at full profile) through the callback = the same extra torque.
    arm = TwoLinkArm()
    bias = np.array([[3.0, -2.0], [1.0, 0.5]])
    world = w.World(faults=[w.BiasTorque([0.0, 0.0], [1e6, 1e6], (True, True), bias)])
    q, dq, tau = states(2, 1)
    qa, va = arm.rk4_step(q, dq, tau, 1e-3, t=1.0, external=world.callback(tau))
    qb, vb = arm.rk4_step(q, dq, tau + bias, 1e-3, t=1.0)
    np.testing.assert_array_equal(qa, qb)
    np.testing.assert_array_equal(va, vb)


# ===================================================================== friction


def test_friction_opposes_motion_and_value():
    spec = w.FrictionSpec(viscous_nm_s=(0.1, 2.0), coulomb_nm=(0.5, 3.0), v_eps_rad_s=0.05)
    fr = spec.sample(gens("friction"))
    q, dq, _ = states(5, 2)
    for scale in (1.0, 1e-3, 1e-2):
        f = fr.force(0.0, q, scale * dq)
        assert np.all(f * (scale * dq) <= 0.0)
        assert np.all(np.sign(f) == -np.sign(dq))
    f = fr.force(0.0, q, dq)
    want = -(fr.viscous_nm_s * dq + fr.coulomb_nm * np.tanh(dq / 0.05))
    np.testing.assert_allclose(f, want, rtol=1e-14)
    assert np.all(fr.force(0.0, q, np.zeros((5, 2))) == 0.0)


# ===================================================================== disturbances


def test_sinusoid_and_step_disturbance_values_and_sign():
    sin = w.SinusoidDisturbance([[2.0, 1.0]], [[0.5, 3.0]], [[0.1, -0.2]])
    z = np.zeros((1, 2))
    t = 0.37
    want = -np.array([2.0 * math.sin(2 * math.pi * 0.5 * t + 0.1), math.sin(6 * math.pi * t - 0.2)])
    np.testing.assert_allclose(sin.force(t, z, z)[0], want, rtol=1e-13)
    step = w.StepDisturbance([1.0], [[4.0, -1.0]])
    assert np.all(step.force(0.999, z, z) == 0.0)
    np.testing.assert_array_equal(step.force(1.0, z, z)[0], [-4.0, 1.0])


def test_noise_disturbance_band_limited_rms_deterministic():
    spec = w.NoiseDisturbanceSpec(std_nm=((2.0, 2.0), (0.5, 0.5)), cutoff_hz=4.0, n_components=16)
    nd = spec.sample(gens("disturbance", [1, 2]))
    assert np.all(nd.frequency_hz < 4.0) and np.all(nd.frequency_hz >= 0.0)
    # stratified: one frequency per band [k, k+1) * cutoff / K
    k = np.floor(nd.frequency_hz / 4.0 * 16).astype(int)
    assert np.all(k == np.arange(16))
    ts = np.arange(0.0, 400.0, 0.01)
    z = np.zeros((2, 2))
    vals = np.array([nd.torque(t) for t in ts[::4]])
    rms = np.sqrt(np.mean(vals**2, axis=0))
    np.testing.assert_allclose(rms, [[2.0, 0.5], [2.0, 0.5]], rtol=0.12)
    np.testing.assert_array_equal(nd.force(1.234, z, z), nd.force(1.234, z, z))
    np.testing.assert_array_equal(nd.force(1.234, z, z), -nd.torque(1.234))


# ===================================================================== fault library


def full(onset=0.5):
    return dict(onset_s=onset, sigma_per_s=1e6)  # profile exactly 1 after a few microseconds


def test_loss_of_effectiveness_scales_torque():
    spec = w.LossOfEffectivenessSpec(joints=(True, False), rho=0.3, **full())
    f = spec.sample(gens("fault"))
    q, dq, tau = states(5, 3)
    applied = tau + f.force(2.0, q, dq, tau)
    np.testing.assert_allclose(applied[:, 0], 0.7 * tau[:, 0], rtol=1e-14)
    np.testing.assert_array_equal(applied[:, 1], tau[:, 1])
    np.testing.assert_array_equal(f.force(0.4, q, dq, tau), np.zeros((5, 2)))


def test_bias_torque():
    f = w.BiasTorqueSpec(joints=(False, True), bias_nm=((1.0, 1.0), (-4.0, -4.0)), **full())
    f = f.sample(gens("fault"))
    q, dq, tau = states(5, 4)
    np.testing.assert_array_equal(f.force(1.0, q, dq, tau), np.tile([0.0, -4.0], (5, 1)))


def test_stuck_joint_freezes_output():
    f = w.StuckJointSpec(joints=(True, False), **full(onset=0.5)).sample(gens("fault"))
    q, dq, _ = states(5, 5)
    r = np.random.default_rng(9)
    tau_at = None
    for t in np.arange(0.0, 1.0, 0.001):
        tau = r.uniform(-20, 20, (5, 2))
        applied = tau + f.force(t, q, dq, tau)
        if t < 0.5:
            np.testing.assert_array_equal(applied, tau)
        else:
            if tau_at is None:
                tau_at = tau.copy()
            np.testing.assert_allclose(applied[:, 0], tau_at[:, 0], rtol=0, atol=1e-12)
            np.testing.assert_array_equal(applied[:, 1], tau[:, 1])
    f.reset()
    assert not f.recorded.any()
    tau = np.ones((5, 2))
    np.testing.assert_allclose((tau + f.force(2.0, q, dq, tau))[:, 0], 1.0)


def test_torque_limit_drop_clips():
    spec = w.TorqueLimitDropSpec(limit_nm=((100.0, 100.0), (40.0, 40.0)), fraction=0.25, **full())
    f = spec.sample(gens("fault"))
    tau = np.array([[50.0, 50.0], [-50.0, -5.0], [10.0, 9.0], [-30.0, 30.0], [0.0, -11.0]])
    z = np.zeros((5, 2))
    applied = tau + f.force(1.0, z, z, tau)
    np.testing.assert_array_equal(applied, np.clip(tau, [-25.0, -10.0], [25.0, 10.0]))


def test_dropout_zero_inside_windows():
    # period 0.2 s, duty 0.3, phase 0: dropped out in [1.0, 1.06), [1.2, 1.26), ...
    f = w.Dropout([1.0], [1e6], (True, True), [0.2], [0.3], [0.0])
    z = np.zeros((1, 2))
    tau = np.array([[5.0, -7.0]])
    for t, dropped in [(0.9, False), (1.01, True), (1.05, True), (1.1, False), (1.19, False),
                       (1.21, True), (1.3, False), (3.03, True)]:  # fmt: skip
        applied = tau + f.force(t, z, z, tau)
        assert f.in_window(t)[0] == dropped
        np.testing.assert_array_equal(applied, np.zeros((1, 2)) if dropped else tau)
    # sampled: the dropped-out fraction of time after onset is the duty
    g = w.DropoutSpec(period_s=0.1, duty=0.4, **full(0.0)).sample(gens("fault"))
    ts = np.arange(0.0, 50.0, 0.001)
    frac = np.mean([g.in_window(t) for t in ts], axis=0)
    np.testing.assert_allclose(frac, 0.4, atol=0.01)
    assert len(set(g.phase.tolist())) == 5


def test_faults_and_world_fault_active():
    spec = w.WorldSpec(
        faults=(
            w.BiasTorqueSpec(onset_s=(0.5, 2.5), bias_nm=1.0),
            w.NoFaultSpec(),
        )
    )
    world = spec.sample(batch_generators(SEEDS))
    onset = world.faults.items[0].onset_s
    for t in (0.4, 1.0, 2.0, 2.6):
        np.testing.assert_array_equal(world.fault_active(t), onset <= t)
    assert not w.World(n=3).fault_active(10.0).any()


# ===================================================================== uncertainty


def test_uncertainty_parameters():
    nom = DEFAULT_PARAMS
    spec = w.UncertaintySpec(
        mass_scale=((1.2, 1.2), (0.9, 0.9)), inertia_scale=1.1, com_scale=3.0, payload_kg=0.0
    )
    (p,) = spec.sample(gens("uncertainty", [1]), nominal=nom)
    assert p.m1 == pytest.approx(1.2 * nom.m1) and p.m2 == pytest.approx(0.9 * nom.m2)
    assert p.I1 == pytest.approx(1.1 * nom.I1) and p.I2 == pytest.approx(1.1 * nom.I2)
    assert p.r1 == nom.L1 and p.r2 == nom.L2  # 3 r_i > L_i: clamped to L_i
    (q,) = w.UncertaintySpec(payload_kg=0.5).sample(gens("uncertainty", [1]), nominal=nom)
    assert q == nom.with_payload(0.5)
    ps = w.UncertaintySpec(mass_scale=(0.8, 1.2), payload_kg=(0.0, 1.0)).sample(gens("uncertainty"))
    assert all(isinstance(x, ArmParams) for x in ps) and len({x.m1 for x in ps}) == 5


def test_integer_ranges_draw_both_ends_uniformly():
    """An integer range (lo, hi) (sensor delay ticks, encoder bits) is inclusive: every value
    from lo to hi is drawn, each about equally often (within 5 standard errors)."""
    from contour_env.model.world.specs import _Draws

    n = 3000
    for lo, hi in ((1, 2), (17, 19), (0, 5)):
        k = _Draws(gens("sensor", list(range(n))), "test").integer((lo, hi))
        values, counts = np.unique(k, return_counts=True)
        assert values.tolist() == list(range(lo, hi + 1))
        p = 1 / (hi - lo + 1)
        assert np.all(np.abs(counts / n - p) < 5 * np.sqrt(p * (1 - p) / n)), counts
    assert _Draws(gens("sensor", [1, 2]), "test").integer(4).tolist() == [4, 4]


def test_uncertainty_scales_each_link_by_its_own_draw():
    """Per-joint scales of every kind (a scalar or a joint-symmetric range would hide a link
    taking the other's draw): link i's mass, inertia and centre of mass by link i's scale."""
    nom = DEFAULT_PARAMS
    spec = w.UncertaintySpec(
        mass_scale=((0.7, 0.7), (1.3, 1.3)),
        inertia_scale=((1.2, 1.2), (0.8, 0.8)),
        com_scale=((0.9, 0.9), (0.6, 0.6)),
        payload_kg=0.0,
    )
    (p,) = spec.sample(gens("uncertainty", [1]), nominal=nom)
    assert (p.m1, p.m2) == pytest.approx((0.7 * nom.m1, 1.3 * nom.m2), rel=1e-12)
    assert (p.I1, p.I2) == pytest.approx((1.2 * nom.I1, 0.8 * nom.I2), rel=1e-12)
    assert (p.r1, p.r2) == pytest.approx((0.9 * nom.r1, 0.6 * nom.r2), rel=1e-12)
    # Drawn ranges: each link's scale lies in its own range, over many episodes.
    spec = w.UncertaintySpec(
        mass_scale=((0.5, 0.6), (1.4, 1.5)),
        inertia_scale=((1.4, 1.5), (0.5, 0.6)),
        com_scale=((0.5, 0.6), (0.8, 0.9)),
        payload_kg=0.0,
    )
    ps = spec.sample(gens("uncertainty", list(range(20))), nominal=nom)
    for p in ps:
        assert 0.5 <= p.m1 / nom.m1 <= 0.6 and 1.4 <= p.m2 / nom.m2 <= 1.5
        assert 1.4 <= p.I1 / nom.I1 <= 1.5 and 0.5 <= p.I2 / nom.I2 <= 0.6
        assert 0.5 <= p.r1 / nom.r1 <= 0.6 and 0.8 <= p.r2 / nom.r2 <= 0.9


# ===================================================================== sensors


def test_sensor_delay_returns_state_k_ticks_ago():
    n, k = 3, 4
    sensor = w.Sensor(delay_ticks=[k, 0, 2], n=n)
    r = np.random.default_rng(0)
    xs = [r.normal(size=(n, 2, 2)) for _ in range(12)]
    sensor.reset(xs[0][:, 0], xs[0][:, 1])
    for i, x in enumerate(xs):
        qm, dqm = sensor.measure(x[:, 0], x[:, 1])
        for e, d in enumerate([k, 0, 2]):
            src = xs[max(i - d, 0)]
            np.testing.assert_array_equal(qm[e], src[e, 0])
            np.testing.assert_array_equal(dqm[e], src[e, 1])


def test_sensor_quantisation():
    sensor = w.SensorSpec(q_quantum_rad=((0.001, 0.001), (0.01, 0.01))).sample(gens("sensor", [1]))
    q, dq = np.array([[0.01234, -0.0449]]), np.array([[0.123456, 2.0]])
    sensor.reset(q, dq)
    qm, dqm = sensor.measure(q, dq)
    np.testing.assert_allclose(qm, [[0.012, -0.04]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(dqm, dq)


def test_sensor_noise_std_and_chunk_invariance():
    a = w.SensorSpec(q_noise_std_rad=0.01, dq_noise_std_rad_s=0.1, noise_chunk=7)
    b = w.SensorSpec(q_noise_std_rad=0.01, dq_noise_std_rad_s=0.1, noise_chunk=256)
    sa, sb = a.sample(gens("sensor", [5])), b.sample(gens("sensor", [5]))
    z = np.zeros((1, 2))
    sa.reset(z, z)
    sb.reset(z, z)
    out = []
    for _ in range(3000):
        qa, va = sa.measure(z, z)
        qb, vb = sb.measure(z, z)
        np.testing.assert_array_equal(qa, qb)
        np.testing.assert_array_equal(va, vb)
        out.append(np.concatenate([qa[0], va[0]]))
    std = np.std(out, axis=0)
    np.testing.assert_allclose(std, [0.01, 0.01, 0.1, 0.1], rtol=0.08)


def test_sensor_ideal_by_default():
    s = w.SensorSpec().sample(gens("sensor"))
    q, dq, _ = states(5, 7)
    s.reset(q, dq)
    qm, dqm = s.measure(q, dq)
    np.testing.assert_array_equal(qm, q)
    np.testing.assert_array_equal(dqm, dq)
    assert qm is not q


# ===================================================================== actuators


def test_actuator_lag_step_response():
    tc, dt = 0.02, 0.001
    act = w.ActuatorSpec(time_constant_s=tc).sample(gens("actuator", [1]))
    act.reset()
    u = np.ones((1, 2))
    for n in range(1, 101):
        y = act.apply(u, dt)
        np.testing.assert_allclose(y, 1.0 - math.exp(-n * dt / tc), rtol=1e-12)


def test_actuator_saturation_and_ideal():
    act = w.ActuatorSpec(torque_limit_nm=((10.0, 10.0), (5.0, 5.0))).sample(gens("actuator", [1]))
    np.testing.assert_array_equal(act.apply(np.array([[30.0, -30.0]]), 0.001), [[10.0, -5.0]])
    ideal = w.ActuatorSpec().sample(gens("actuator"))
    tau = states(5, 8)[2]
    np.testing.assert_array_equal(ideal.apply(tau, 0.001), tau)
    lag = w.Actuator([[10.0, 5.0]], [[0.01, 0.01]])
    for _ in range(500):
        y = lag.apply(np.array([[100.0, -100.0]]), 0.001)
    assert np.all(np.abs(y) <= [10.0, 5.0]) and y[0, 0] == pytest.approx(10.0)


# ===================================================================== batch == single


def run_component(kind: str, seeds):
    """Sample one component for the given seeds and exercise it; return all outputs stacked."""
    # every episode gets its own state, the same whatever batch it runs in
    idx = [SEEDS.index(s) for s in seeds]
    q, dq, tau = (a[idx] for a in states(5, 42))
    ts = np.arange(0.0, 3.0, 0.0137)
    out = []
    if kind == "uncertainty":
        spec = w.UncertaintySpec(
            mass_scale=(0.8, 1.2), inertia_scale=(0.9, 1.1), com_scale=(0.5, 1.5),
            payload_kg=(0.0, 1.0),
        )  # fmt: skip
        ps = spec.sample(gens("uncertainty", seeds))
        return np.array([dataclasses.astuple(p) for p in ps])
    if kind == "sensor":
        spec = w.SensorSpec(
            q_noise_std_rad=(0.001, 0.01), dq_noise_std_rad_s=0.05,
            q_quantum_rad=(0.0, 0.002), delay_ticks=(0, 5), noise_chunk=16,
        )  # fmt: skip
        s = spec.sample(gens("sensor", seeds))
        s.reset(q, dq)
        for k in range(100):
            qm, dqm = s.measure(q + 0.01 * k, dq - 0.02 * k)
            out.append(np.concatenate([qm, dqm], axis=1))
        return np.stack(out, axis=1)
    if kind == "actuator":
        a = w.ActuatorSpec(torque_limit_nm=(10.0, 40.0), time_constant_s=(0.005, 0.05))
        a = a.sample(gens("actuator", seeds))
        for k in range(50):
            out.append(a.apply(tau * math.cos(0.1 * k), 0.001))
        return np.stack(out, axis=1)
    component = {
        "friction": lambda: w.FrictionSpec(viscous_nm_s=(0.0, 2.0), coulomb_nm=(0.0, 3.0)),
        "sinusoid": lambda: w.SinusoidDisturbanceSpec(
            amplitude_nm=(0.0, 5.0), frequency_hz=(0.1, 3.0), phase_rad=(0.0, 6.28)
        ),
        "step": lambda: w.StepDisturbanceSpec(onset_s=(0.2, 2.0), magnitude_nm=(-5.0, 5.0)),
        "noise": lambda: w.NoiseDisturbanceSpec(std_nm=(0.5, 2.0), cutoff_hz=(2.0, 8.0)),
        "paper": lambda: w.PaperFaultSpec(onset_s=(1.0, 2.0), sigma_per_s=(5, 50), scale=(0.5, 1)),
        "loe": lambda: w.LossOfEffectivenessSpec(onset_s=(0.5, 2.0), rho=(0.1, 0.9)),
        "bias": lambda: w.BiasTorqueSpec(onset_s=(0.5, 2.0), bias_nm=(-5.0, 5.0)),
        "stuck": lambda: w.StuckJointSpec(onset_s=(0.5, 2.0), joints=(True, True)),
        "limit": lambda: w.TorqueLimitDropSpec(limit_nm=(20.0, 60.0), fraction=(0.1, 0.9)),
        "dropout": lambda: w.DropoutSpec(period_s=(0.05, 0.3), duty=(0.1, 0.9)),
    }[kind]()
    stream = "friction" if kind == "friction" else "fault"
    if kind in ("sinusoid", "step", "noise"):
        stream = "disturbance"
    inst = component.sample(gens(stream, seeds))
    for t in ts:
        out.append(inst.force(t, q + 0.1 * t, dq * math.cos(t), tau * math.sin(3 * t)))
    return np.stack(out, axis=1)


KINDS = ["uncertainty", "sensor", "actuator", "friction", "sinusoid", "step", "noise", "paper",
         "loe", "bias", "stuck", "limit", "dropout"]  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
def test_batch_equals_single_bitwise(kind):
    batch = run_component(kind, SEEDS)
    for i, s in enumerate(SEEDS):
        single = run_component(kind, [s])
        assert np.array_equal(batch[i], single[0]), f"{kind}: episode {i} differs"


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_draws_different_seed_different(kind):
    a = run_component(kind, [11, 22])
    b = run_component(kind, [11, 22])
    assert np.array_equal(a, b)
    c = run_component(kind, [11, 33])
    assert np.array_equal(a[0], c[0]) and not np.array_equal(a[1], c[1])


def test_world_batch_equals_single_through_rk4():
    spec = w.WorldSpec(
        friction=w.FrictionSpec(viscous_nm_s=(0.0, 1.0), coulomb_nm=(0.0, 2.0)),
        disturbances=(w.NoiseDisturbanceSpec(std_nm=(0.5, 2.0)), w.StepDisturbanceSpec()),
        faults=(w.PaperFaultSpec(onset_s=(0.02, 0.05)), w.StuckJointSpec(onset_s=0.03)),
    )
    arm = TwoLinkArm()

    def run(seeds):
        world = spec.sample(batch_generators(seeds))
        q = np.tile([0.3, 0.3], (len(seeds), 1))
        dq = np.zeros_like(q)
        for k in range(80):
            tau = np.tile([5.0 * math.sin(0.05 * k), 2.0], (len(seeds), 1))
            q, dq = arm.rk4_step(q, dq, tau, 1e-3, t=k * 1e-3, external=world.callback(tau))
        return np.concatenate([q, dq], axis=1)

    batch = run(SEEDS)
    for i, s in enumerate(SEEDS):
        assert np.array_equal(batch[i], run([s])[0])


# ===================================================================== seeding


def test_component_streams_are_independent():
    # Changing the fault component's draws must not change the sensor stream.
    sensor_spec = w.SensorSpec(q_noise_std_rad=0.01, delay_ticks=(0, 3))
    z = np.zeros((len(SEEDS), 2))

    def sensor_stream(world_spec):
        batch = batch_generators(SEEDS)
        world_spec.sample(batch)
        s = sensor_spec.sample([g["sensor"] for g in batch])
        s.reset(z, z)
        return np.stack([s.measure(z, z)[0] for _ in range(50)])

    a = sensor_stream(w.WorldSpec(faults=(w.PaperFaultSpec(),)))
    b = sensor_stream(
        w.WorldSpec(
            faults=(w.PaperFaultSpec(onset_s=(1, 2), scale=(0.1, 3)), w.DropoutSpec()),
            disturbances=(w.NoiseDisturbanceSpec(std_nm=1.0, n_components=64),),
        )
    )
    np.testing.assert_array_equal(a, b)


def test_draw_layout_fixed_within_a_component():
    # Making onset random does not shift rho's draws: every Range slot takes one draw.
    a = w.LossOfEffectivenessSpec(onset_s=1.5, rho=(0.1, 0.9)).sample(gens("fault"))
    b = w.LossOfEffectivenessSpec(onset_s=(1.0, 2.0), rho=(0.1, 0.9)).sample(gens("fault"))
    np.testing.assert_array_equal(a.rho, b.rho)
    assert not np.array_equal(a.onset_s, b.onset_s)
    # a (lo, hi) JointRange draws each joint independently
    fr = w.FrictionSpec(viscous_nm_s=(0.0, 1.0)).sample(gens("friction"))
    assert np.all(fr.viscous_nm_s[:, 0] != fr.viscous_nm_s[:, 1])


def test_rng_fixed_order_and_subsets():
    full = episode_generators(7)
    assert tuple(full) == COMPONENTS
    sub = episode_generators(7, ("sensor", "fault"))
    spawned = np.random.SeedSequence(7).spawn(len(COMPONENTS))
    for name in ("sensor", "fault"):
        ref = np.random.Generator(np.random.PCG64(spawned[COMPONENTS.index(name)]))
        x = ref.random(4)
        np.testing.assert_array_equal(sub[name].random(4), x)
        np.testing.assert_array_equal(full[name].random(4), x)
    ss = np.random.SeedSequence(7)
    g1 = episode_generators(ss)["agent"].random(3)
    g2 = episode_generators(ss)["agent"].random(3)
    np.testing.assert_array_equal(g1, g2)  # a SeedSequence passed in is not consumed
    assert ss.n_children_spawned == 0
    assert not np.array_equal(
        episode_generators(7)["fault"].random(3), episode_generators(7)["sensor"].random(3)
    )
    extra = episode_generators(7, ("my_component",))["my_component"].random(3)
    assert not any(np.array_equal(extra, g.random(3)) for g in episode_generators(7).values())
    b = batch_generators([1, 2])
    np.testing.assert_array_equal(b[1]["fault"].random(2), episode_generators(2)["fault"].random(2))


# ===================================================================== serialisation


ALL_SPECS = [
    w.FrictionSpec(viscous_nm_s=w.per_joint(2.0, 1.0), coulomb_nm=(0.1, 0.5)),
    w.SinusoidDisturbanceSpec(amplitude_nm=((1.0, 2.0), 0.5), frequency_hz=2.0),
    w.StepDisturbanceSpec(onset_s=(0.5, 1.0), magnitude_nm=-2.0),
    w.NoiseDisturbanceSpec(std_nm=1.0, cutoff_hz=(2.0, 4.0), n_components=8),
    w.NoFaultSpec(),
    w.PaperFaultSpec(),
    w.LossOfEffectivenessSpec(rho=(0.2, 0.6), joints=(False, True)),
    w.BiasTorqueSpec(bias_nm=w.per_joint(-3.0, (1.0, 2.0))),
    w.StuckJointSpec(onset_s=(1.0, 2.0)),
    w.TorqueLimitDropSpec(limit_nm=50.0, fraction=(0.2, 0.5)),
    w.DropoutSpec(period_s=(0.1, 0.2)),
    w.UncertaintySpec(mass_scale=(0.9, 1.1), payload_kg=(0.0, 0.5)),
    w.SensorSpec(q_noise_std_rad=1e-3, delay_ticks=(1, 3)),
    w.ActuatorSpec(torque_limit_nm=(100.0, 200.0), time_constant_s=0.01),
    w.ActuatorSpec(),
    w.WorldSpec(
        friction=w.FrictionSpec(coulomb_nm=1.0),
        disturbances=(w.SinusoidDisturbanceSpec(amplitude_nm=1.0),),
        faults=(w.PaperFaultSpec(), w.BiasTorqueSpec()),
    ),
]


@pytest.mark.parametrize("spec", ALL_SPECS, ids=lambda s: type(s).__name__)
def test_spec_round_trip(spec):
    d = json.loads(json.dumps(spec.to_dict()))
    assert w.spec_from_dict(d) == spec
    assert type(spec).from_dict(d) == spec
    assert dataclasses.replace(spec) == spec  # canonical form is stable under re-validation


def test_joint_range_canonical_forms():
    assert w.FrictionSpec(viscous_nm_s=(0.3, 0.3)).viscous_nm_s == 0.3
    assert w.FrictionSpec(viscous_nm_s=[0.1, 0.3]).viscous_nm_s == (0.1, 0.3)
    assert w.per_joint(2.0, 1.0) == ((2.0, 2.0), (1.0, 1.0))
    fr = w.FrictionSpec(viscous_nm_s=w.per_joint(2.0, 1.0)).sample(gens("friction"))
    np.testing.assert_array_equal(fr.viscous_nm_s, np.tile([2.0, 1.0], (5, 1)))


# ===================================================================== validation

NAN = float("nan")

INVALID = [
    (lambda: w.SensorSpec(q_noise_std_rad=-0.1), r"SensorSpec\.q_noise_std_rad"),
    (lambda: w.SensorSpec(dq_noise_std_rad_s=(0.1, -0.1)), r"SensorSpec\.dq_noise_std_rad_s"),
    (lambda: w.SensorSpec(delay_ticks=-1), r"SensorSpec\.delay_ticks"),
    (lambda: w.SensorSpec(delay_ticks=1.5), r"SensorSpec\.delay_ticks"),
    (lambda: w.SensorSpec(q_quantum_rad=NAN), r"SensorSpec\.q_quantum_rad.*nan"),
    (lambda: w.ActuatorSpec(time_constant_s=0.0), r"ActuatorSpec\.time_constant_s"),
    (lambda: w.ActuatorSpec(time_constant_s=-0.01), r"ActuatorSpec\.time_constant_s"),
    (lambda: w.ActuatorSpec(torque_limit_nm=0.0), r"ActuatorSpec\.torque_limit_nm"),
    (lambda: w.ActuatorSpec(torque_limit_nm=(10.0, math.inf)), r"ActuatorSpec\.torque_limit_nm"),
    (lambda: w.LossOfEffectivenessSpec(rho=0.0), r"LossOfEffectivenessSpec\.rho.*\(0, 1\]"),
    (lambda: w.LossOfEffectivenessSpec(rho=1.5), r"LossOfEffectivenessSpec\.rho"),
    (lambda: w.LossOfEffectivenessSpec(rho=(0.5, 1.2)), r"LossOfEffectivenessSpec\.rho"),
    (lambda: w.BiasTorqueSpec(joints=(False, False)), r"BiasTorqueSpec\.joints"),
    (lambda: w.BiasTorqueSpec(joints=(1, 0)), r"BiasTorqueSpec\.joints"),
    (lambda: w.StuckJointSpec(joints=(True,)), r"StuckJointSpec\.joints"),
    (lambda: w.StepDisturbanceSpec(onset_s=(2.0, 1.0)), r"StepDisturbanceSpec\.onset_s.*lo <= hi"),
    (lambda: w.FrictionSpec(coulomb_nm=((0.5, 0.1), 0.0)), r"FrictionSpec\.coulomb_nm\[0\]"),
    (lambda: w.FrictionSpec(viscous_nm_s=NAN), r"FrictionSpec\.viscous_nm_s.*nan"),
    (lambda: w.FrictionSpec(v_eps_rad_s=0.0), r"FrictionSpec\.v_eps_rad_s"),
    (lambda: w.PaperFaultSpec(sigma_per_s=0.0), r"PaperFaultSpec\.sigma_per_s"),
    (lambda: w.PaperFaultSpec(onset_s=NAN), r"PaperFaultSpec\.onset_s.*nan"),
    (lambda: w.PaperFaultSpec(sigma_per_s=math.inf), r"PaperFaultSpec\.sigma_per_s"),
    (lambda: w.TorqueLimitDropSpec(limit_nm=50.0, fraction=1.0), r"TorqueLimitDropSpec\.fraction"),
    (lambda: w.DropoutSpec(duty=0.0), r"DropoutSpec\.duty"),
    (lambda: w.DropoutSpec(period_s=-1.0), r"DropoutSpec\.period_s"),
    (lambda: w.NoiseDisturbanceSpec(n_components=0), r"NoiseDisturbanceSpec\.n_components"),
    (lambda: w.NoiseDisturbanceSpec(std_nm=-1.0), r"NoiseDisturbanceSpec\.std_nm"),
    (lambda: w.UncertaintySpec(mass_scale=0.0), r"UncertaintySpec\.mass_scale"),
    (lambda: w.UncertaintySpec(payload_kg=-0.1), r"UncertaintySpec\.payload_kg"),
    (lambda: w.UncertaintySpec(com_scale="big"), r"UncertaintySpec\.com_scale.*'big'"),
    (lambda: w.Actuator([[10.0, 10.0]], [[0.0, 0.01]]), r"Actuator\.time_constant_s"),
    (lambda: w.Actuator([[10.0, 10.0]]).apply(np.zeros((1, 2)), 0.0), r"dt"),
    (lambda: w.Sensor(q_noise_std_rad=[[-1.0, 0.0]]), r"Sensor\.q_noise_std_rad"),
    (lambda: w.Sensor(delay_ticks=[-1, 2]), r"Sensor\.delay_ticks"),
    (lambda: w.Sensor(q_noise_std_rad=[[0.1, 0.0]]), r"Sensor\.generators"),
    (lambda: w.LossOfEffectiveness([1.0], [10.0], (True, True), 1.5), r"LossOfEffectiveness\.rho"),
    (lambda: w.Friction([[NAN, 0.0]], [[0.0, 0.0]]), r"Friction\.viscous_nm_s"),
    (lambda: w.Dropout([1.0], [10.0], (True, False), [0.1], [0.5], [1.0]), r"Dropout\.phase"),
    (lambda: w.PaperFaultSpec().sample(episode_generators(1)), r"PaperFaultSpec\.sample"),
    (lambda: w.PaperFaultSpec().sample([]), r"PaperFaultSpec\.sample"),
    (lambda: w.spec_from_dict({"type": "Bogus"}), r"unknown type 'Bogus'"),
    (lambda: w.FrictionSpec.from_dict({"viscous": 1.0}), r"unknown field 'viscous'"),
    (lambda: w.WorldSpec(faults=(w.FrictionSpec(),)), r"WorldSpec\.faults"),
    (lambda: episode_generators(-1), r"seed"),
    (lambda: episode_generators(1, ("fault", "fault")), r"names"),
]  # fmt: skip


@pytest.mark.parametrize("make, match", INVALID, ids=[m for _, m in INVALID])
def test_invalid_input_raises_value_error_naming_parameter(make, match):
    with pytest.raises(ValueError, match=match) as info:
        make()
    assert "\n" not in str(info.value)
