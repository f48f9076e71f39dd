"""Suite v2 (issue 14): the drive chain in every scenario, the encoder velocity estimate, the
suite versions and their seeds, and the freeze of v2."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.control.laws import make_controller
from contour_env.engine import make_sim, simulate
from contour_env.engine.numpy_sim import BatchSim, sample_episodes
from contour_env.model.plant import TwoLinkArm
from contour_env.model.rng import batch_generators
from contour_env.model.scenarios import (
    DEFAULT_SUITE_VERSION,
    SCENARIOS,
    SPLITS,
    SUITE_FILES,
    SUITE_VERSION,
    get_scenario,
    get_suite,
    load_suite,
    paper_scenario,
    scenarios_in_split,
)
from contour_env.model.world import Sensor, SensorSpec

REPO = Path(__file__).resolve().parents[1]
V1, V2 = get_suite(1), get_suite(2)
DRIVE_CHAIN = [n for n in V2.scenarios if n not in ("paper", "paper_nofault")]


def _lohi(r):
    return (float(r), float(r)) if np.ndim(r) == 0 else (float(r[0]), float(r[1]))


def _joint_bounds(jr):
    """(lo, hi) over both joints of a JointRange."""
    if np.ndim(jr) == 0 or all(np.ndim(v) == 0 for v in jr):
        return _lohi(jr)
    a, b = _lohi(jr[0]), _lohi(jr[1])
    return min(a[0], b[0]), max(a[1], b[1])


# ---------------------------------------------------------------- versions and lookup
def test_default_suite_is_v2_and_v1_stays_selectable():
    assert DEFAULT_SUITE_VERSION == SUITE_VERSION == 2 == V2.version
    assert V1.version == 1 and get_suite("v1") is V1 and get_suite("2") is V2
    assert set(scenarios_in_split("all")) == set(V2.scenarios) == set(SPLITS)
    assert set(scenarios_in_split("train", suite="v1")) == {
        n for n, s in V1.splits.items() if s == "train"
    }
    # Names are unique across versions: each registered name is one scenario.
    for suite in (V1, V2):
        for n, sc in suite.scenarios.items():
            assert SCENARIOS[n].hash == sc.hash
    assert set(V1.scenarios) & set(V2.scenarios) == {"paper", "paper_nofault"}
    with pytest.raises(ValueError, match=r"unknown suite version 'v3'; valid: v1, v2"):
        get_suite("v3")
    with pytest.raises(ValueError, match="in suite v1"):
        get_scenario("tri_nominal_v2", suite=1)


def test_v1_scenarios_keep_the_hashes_their_agents_recorded():
    """suite.yaml is untouched: the hashes recorded by the shipped v1 runs still match."""
    recorded = yaml.safe_load((REPO / "agents" / "cccantsmc_tuned.yaml").read_text())["tuning"]
    assert recorded["suite_version"] == 1
    for name, h in recorded["scenarios"].items():
        assert get_scenario(name, suite=1).hash == h
    n_checked = 0
    for cfg_file in sorted((REPO / "agents").glob("*/config.yaml")):
        cfg = yaml.safe_load(cfg_file.read_text())
        spread = cfg.get("q0_spread_rad")  # a run trained from wider starts (Scenario.replace)
        for key in ("train_scenarios", "val_scenarios"):
            for entry in cfg.get(key) or []:
                if isinstance(entry, dict) and "hash" in entry:
                    sc = get_scenario(entry["name"], suite=1)
                    if key == "train_scenarios" and spread is not None:
                        sc = sc.replace(q0_spread_rad=spread)
                    assert sc.hash == entry["hash"], (cfg_file, entry["name"])
                    n_checked += 1
    assert n_checked > 0
    assert SUITE_FILES[1].name == "suite.yaml" and "version: 1" in SUITE_FILES[1].read_text()


def test_v2_is_frozen():
    """Any edit of suite_v2.yaml that changes a scenario, a split or a deterministic flag
    changes the suite's hash: it must come with a new ``version`` and ``frozen_hash``. The
    seed counts (the scoring protocol) are outside it."""
    assert V2.frozen_hash is not None
    assert V2.hash == V2.frozen_hash, (
        f"suite_v2.yaml changed (hash {V2.hash}, frozen at {V2.frozen_hash}): bump its version "
        "and frozen_hash, never edit a frozen suite in place"
    )
    # The hash sees what defines the episodes and the scoring protocol.
    name = "tri_nominal_v2"
    changed = dict(V2.scenarios)
    changed[name] = changed[name].replace(q0_spread_rad=0.021)
    assert type(V2)(2, changed, V2.splits, V2.path, V2.seeds, V2.deterministic).hash != V2.hash
    moved = {**V2.splits, name: "validation"}
    assert type(V2)(2, V2.scenarios, moved, V2.path, V2.seeds, V2.deterministic).hash != V2.hash
    flags = {**V2.deterministic, name: True}
    assert type(V2)(2, V2.scenarios, V2.splits, V2.path, V2.seeds, flags).hash != V2.hash
    more = {**V2.seeds, name: V2.seeds[name] + 1}
    assert type(V2)(2, V2.scenarios, V2.splits, V2.path, more, V2.deterministic).hash == V2.hash


# ---------------------------------------------------------------- the drive chain
@pytest.mark.parametrize("name", DRIVE_CHAIN)
def test_every_v2_scenario_has_the_whole_drive_chain(name):
    sc = V2.scenarios[name]
    assert name.endswith("_v2")
    a, s = sc.actuator, sc.sensor
    lo, hi = _joint_bounds(a.torque_limit_nm)
    assert 50.0 <= lo <= hi <= 150.0 and lo < hi
    lo, hi = _joint_bounds(a.time_constant_s)
    assert 0.5e-3 <= lo <= hi <= 2e-3 and lo < hi
    lo, hi = _lohi(s.delay_ticks)
    assert 1 <= lo <= hi <= 2
    lo, hi = _lohi(s.encoder_bits)
    assert 17 <= lo <= hi <= 19
    assert s.estimates_velocity and s.dq_noise_std_rad_s == 0.0
    # Drawn per episode: 20 episodes see more than one value of each magnitude.
    ep = sample_episodes(sc, range(20))
    assert len(np.unique(ep.actuator.torque_limit_nm)) > 1
    assert len(np.unique(ep.actuator.time_constant_s)) > 1
    assert len(np.unique(ep.sensor.velocity_cutoff_hz)) > 1
    assert np.all((ep.actuator.torque_limit_nm >= 50) & (ep.actuator.torque_limit_nm <= 150))
    bits = np.log2(2 * np.pi / ep.sensor.q_quantum_rad)
    assert np.allclose(bits, np.rint(bits)) and np.all((bits >= 17 - 1e-9) & (bits <= 19 + 1e-9))


def test_paper_is_the_exact_reproduction_in_both_versions():
    for suite in (V1, V2):
        assert suite.scenarios["paper"].hash == paper_scenario().hash
        assert suite.scenarios["paper_nofault"].hash == paper_scenario(faults=False).hash
    assert V2.is_deterministic("paper") and V2.is_deterministic("paper_nofault")
    assert V2.seeds_for("paper", first_seed=3) == [3]


@pytest.mark.parametrize("name", sorted(V2.scenarios))
def test_seeds_are_written_and_deterministic_means_seed_free(name):
    sc = V2.scenarios[name].replace(duration_s=0.05)
    ctrl = make_controller("PID", TwoLinkArm(sc.params), sc.dt)
    m = simulate(sc, ctrl, [0, 7]).metrics["contour_rms"]
    if V2.is_deterministic(name):
        assert V2.seed_count(name) == 1 and m[0] == m[1]
    else:
        assert V2.seed_count(name) >= 10 and m[0] != m[1]


def test_train_validation_test_design():
    train = set(scenarios_in_split("train"))
    val, test = set(scenarios_in_split("validation")), set(scenarios_in_split("test"))
    assert train and val and test and not (train & test) and not (train & val)

    def contours(suite, names):
        return {repr(sorted(suite.scenarios[n].to_dict()["contour"].items())) for n in names}

    def fault_sets(suite, names):
        return {
            tuple(sorted(f["type"] for f in suite.scenarios[n].to_dict()["world"]["faults"]))
            for n in names
        }

    def fault_classes(suite, names):
        return {c for fs in fault_sets(suite, names) for c in fs}

    # v1's held-out design is kept: contours and fault classes that train does not hold.
    assert contours(V2, test) - contours(V2, train)
    assert fault_classes(V2, test) - fault_classes(V2, train)
    assert fault_classes(V1, V1.scenarios) <= fault_classes(V2, V2.scenarios)
    # At least two held-out families new in v2: a contour or a fault combination in no v1
    # scenario and in no v2 train scenario.
    v1_all = set(V1.scenarios)
    new = [
        n
        for n in test
        if contours(V2, [n]) - contours(V1, v1_all) - contours(V2, train)
        or fault_sets(V2, [n]) - fault_sets(V1, v1_all) - fault_sets(V2, train)
    ]
    assert len(new) >= 2, new


# ---------------------------------------------------------------- the velocity estimate
def _run_sensor(sensor, q, dq):
    out_q, out_dq = [], []
    for k in range(len(q)):
        qm, dqm = sensor.measure(q[k], dq[k])
        out_q.append(qm)
        out_dq.append(dqm)
    return np.array(out_q), np.array(out_dq)


def test_velocity_estimate_is_the_filtered_difference_of_the_quantised_angle():
    """Computed another way: the filter's impulse response alpha (1 - alpha)**k convolved with
    the difference of the delayed, quantised angles, plus the decay of the initial state."""
    dt, n = 1e-3, 400
    t = np.arange(n) * dt
    q = np.stack([0.3 + 0.4 * np.sin(2 * np.pi * 1.3 * t), -0.2 + 0.3 * t**2], axis=1)[:, None]
    dq = np.stack([0.4 * 2 * np.pi * 1.3 * np.cos(2 * np.pi * 1.3 * t), 0.6 * t], axis=1)
    dq = dq[:, None]
    quantum = 2 * np.pi / 2**17
    fc = np.array([[150.0, 400.0]])
    sen = Sensor(0.0, 0.0, quantum, np.array([2]), velocity_cutoff_hz=fc, n=1)
    sen.reset(q[0], dq[0], dt=dt)
    qm, dqm = _run_sensor(sen, q, dq)
    delayed = np.concatenate([np.repeat(q[:1], 2, axis=0), q[:-2]])[:, 0]
    quant = quantum * np.rint(delayed / quantum)
    assert np.array_equal(qm[:, 0], quant)
    prev = np.concatenate([quant[:1] - dq[0] * dt, quant[:-1]])
    raw = (quant - prev) / dt
    for j in range(2):
        alpha = 1 - math.exp(-2 * math.pi * fc[0, j] * dt)
        decay = (1 - alpha) ** np.arange(n)
        ref = np.convolve(raw[:, j], alpha * decay)[:n] + (1 - alpha) * decay * dq[0, 0, j]
        np.testing.assert_allclose(dqm[:, 0, j], ref, rtol=0, atol=1e-9)
    # It is not Gaussian noise on the true velocity: the error lags the true velocity.
    err = dqm[50:, 0, 0] - dq[50:, 0, 0]
    ddq = np.gradient(dq[50:, 0, 0], dt)
    assert np.corrcoef(err, ddq)[0, 1] < -0.9


def test_velocity_filter_is_the_exact_discretisation_and_tracks_a_ramp():
    """A step of the raw difference gives 1 - exp(-2 pi f_c t) at the ticks (the continuous
    filter's step response, exactly); a ramp's velocity is recovered without bias."""
    dt, fc, w = 1e-3, 200.0, 0.7
    sen = Sensor(0.0, 0.0, 0.0, np.array([0]), velocity_cutoff_hz=np.array([[fc, fc]]), n=1)
    sen.reset(np.zeros((1, 2)), np.zeros((1, 2)), dt=dt)
    k = np.arange(1, 40)
    q = (w * k * dt)[:, None, None] * np.ones((1, 1, 2))
    _, dqm = _run_sensor(sen, q, np.zeros_like(q))
    np.testing.assert_allclose(dqm[:, 0, 0], w * (1 - np.exp(-2 * np.pi * fc * k * dt)), rtol=1e-9)
    assert abs(dqm[-1, 0, 0] - w) < 1e-6 * w


def test_peek_is_the_next_measurement_and_changes_nothing():
    spec = SensorSpec(
        q_noise_std_rad=(1e-5, 5e-5),
        delay_ticks=(0, 2),
        encoder_bits=(17, 19),
        velocity_cutoff_hz=(150.0, 400.0),
        noise_chunk=7,
    )
    seeds = list(range(6))

    def make():
        s = spec.sample([g["sensor"] for g in batch_generators(seeds)])
        s.reset(np.full((6, 2), 0.3), np.zeros((6, 2)), dt=1e-3)
        return s

    a, b = make(), make()
    rng = np.random.default_rng(0)
    for _ in range(30):
        q, dq = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
        pq, pdq = a.peek(q, dq)
        a.peek(q, dq)
        mq, mdq = a.measure(q, dq)
        bq, bdq = b.measure(q, dq)
        assert np.array_equal(pq, mq) and np.array_equal(pdq, mdq)
        assert np.array_equal(mq, bq) and np.array_equal(mdq, bdq)


@pytest.mark.parametrize(
    "kw, pattern",
    [
        ({"encoder_bits": 40}, r"SensorSpec.encoder_bits: expected an integer in \[8, 32\]"),
        ({"encoder_bits": 17, "q_quantum_rad": 1e-5}, "give either encoder_bits or q_quantum"),
        ({"velocity_cutoff_hz": 0.0}, r"SensorSpec.velocity_cutoff_hz: expected a finite"),
        ({"velocity_cutoff_hz": 200.0, "dq_noise_std_rad_s": 1e-3}, "must be 0 when velocity"),
    ],
)
def test_sensor_spec_errors_name_the_field(kw, pattern):
    with pytest.raises(ValueError, match=pattern) as info:
        SensorSpec(**kw)
    assert "\n" not in str(info.value)


def test_new_sensor_fields_round_trip_and_leave_old_hashes_alone():
    s = SensorSpec(delay_ticks=(1, 2), encoder_bits=(17, 19), velocity_cutoff_hz=(150.0, 400.0))
    assert SensorSpec.from_dict(s.to_dict()) == s
    assert "encoder_bits" not in SensorSpec().to_dict()
    assert "velocity_cutoff_hz" not in SensorSpec().to_dict()
    sc = V2.scenarios["slot_compound_v2"]
    assert type(sc).from_dict(sc.to_dict()).hash == sc.hash


def test_sensor_without_dt_is_refused_with_a_velocity_estimate():
    sen = Sensor(0.0, 0.0, 0.0, np.array([1]), velocity_cutoff_hz=np.array([[200.0, 200.0]]), n=1)
    with pytest.raises(ValueError, match="Sensor.reset: dt must be a finite number > 0"):
        sen.reset(np.zeros((1, 2)), np.zeros((1, 2)))


# ---------------------------------------------------------------- engines
@pytest.mark.parametrize("name", sorted(V2.scenarios))
def test_engines_agree_or_the_compiled_one_declines(name):
    """Where the compiled engine supports a v2 scenario it gives numpy's episodes; where it
    does not, ``auto`` runs numpy (never a silently different episode)."""
    from contour_env.engine import compiled

    sc = V2.scenarios[name].replace(duration_s=0.3)
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
    seeds = [0, 1, 2]
    ref = simulate(sc, ctrl, seeds, engine="numpy")
    if compiled.supports(sc, ctrl):
        got = simulate(sc, ctrl, seeds, engine="fast")
        for k, v in ref.metrics.items():
            np.testing.assert_allclose(got.metrics[k], v, rtol=1e-9, atol=1e-12, err_msg=k)
    else:
        assert isinstance(make_sim(sc, ctrl, engine="auto"), BatchSim)


def test_scenario_file_seed_errors(tmp_path):
    body = "  x:\n    contour: {type: paper_triangle}\n"
    for text, pattern in [
        (f"seeds: 0\nscenarios:\n{body}", r"seeds must be an integer in 1\.\.\d+, got 0"),
        (f"scenarios:\n{body}    seeds: 2.5\n", r"scenario 'x': seeds must be an integer"),
        (f"scenarios:\n{body}    deterministic: yes please\n", "deterministic must be true"),
        (
            f"scenarios:\n{body}    deterministic: true\n    seeds: 5\n",
            "a deterministic scenario is scored once",
        ),
    ]:
        f = tmp_path / "s.yaml"
        f.write_text(text)
        with pytest.raises(ValueError, match=pattern) as info:
            load_suite(f)
        assert "\n" not in str(info.value)


def test_scenario_file_shape_errors(tmp_path):
    """A suite file whose scenarios or defaults are not mappings gets one line naming them."""
    for text, pattern in [
        ("scenarios: 3\n", r"scenarios must be a non-empty mapping of name -> scenario, got 3"),
        ("scenarios: {}\n", r"scenarios must be a non-empty mapping .* got \{\}"),
        ("scenarios: [a, b]\n", r"scenarios must be a non-empty mapping .* got \['a', 'b'\]"),
        (
            "defaults: 7\nscenarios:\n  x:\n    contour: {type: paper_triangle}\n",
            "defaults must be a mapping, got 7",
        ),
    ]:
        f = tmp_path / "s.yaml"
        f.write_text(text)
        with pytest.raises(ValueError, match=pattern) as info:
            load_suite(f)
        assert "\n" not in str(info.value)
        assert str(f) in str(info.value)


# ---------------------------------------------------------------- the fair observation
def _env_and_sim(observe, name="tri_slow_drive_v2", steps=7, seed=3):
    from contour_env.envs.env import ContourTrackingEnv

    sc = V2.scenarios[name]
    feats = ("joint_error", "joint_state")  # numpy: the engine of the BatchSim below
    env = ContourTrackingEnv(sc, observe=observe, obs_features=feats, engine="numpy")
    obs, _ = env.reset(options={"episode_seed": seed})
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    # The same episode outside the env: a zero residual is exactly the base controller.
    sim = BatchSim(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt))
    sim.reset([seed])
    for _ in range(steps * env.config.agent_period):
        sim.tick()
    return env, obs, sim


def test_observation_is_the_measured_state_by_default():
    """With delay, quantisation and the velocity estimate, the agent observes the state the
    base controller measures at this tick (computed here by a separate simulator), not the
    true state."""
    from contour_env.envs.config import OBS_SCALES

    env, obs, sim = _env_and_sim("measured")
    assert env.config.observe == "measured"
    k = sim.k
    qm, dqm = sim.measured()
    ref = sim.ref
    want = np.concatenate(
        [
            (qm[0] - ref.qd[k]) / OBS_SCALES["e"],
            (dqm[0] - ref.dqd[k]) / OBS_SCALES["de"],
            qm[0] / OBS_SCALES["q"],
            dqm[0] / OBS_SCALES["dq"],
        ]
    )
    np.testing.assert_array_equal(obs, want.astype(np.float32))
    true = np.concatenate([sim.q[0] / OBS_SCALES["q"], sim.dq[0] / OBS_SCALES["dq"]])
    assert np.max(np.abs(obs[4:] - true)) > 1e-4
    # The controller's next tick uses exactly that measurement.
    nq, ndq = sim.sensor.measure(sim.q, sim.dq)
    assert np.array_equal(nq, qm) and np.array_equal(ndq, dqm)


def test_observe_true_is_the_privileged_true_state():
    from contour_env.envs.config import OBS_SCALES

    env, obs, sim = _env_and_sim("true")
    true = np.concatenate([sim.q[0] / OBS_SCALES["q"], sim.dq[0] / OBS_SCALES["dq"]])
    np.testing.assert_array_equal(obs[4:], true.astype(np.float32))
    # The dynamics do not depend on what the agent observes.
    env_m, obs_m, _ = _env_and_sim("measured")
    assert not np.array_equal(obs, obs_m)
    np.testing.assert_array_equal(env._core._cohort[0].sim.q, env_m._core._cohort[0].sim.q)


def test_ideal_sensor_observes_the_same_either_way():
    _, obs_m, _ = _env_and_sim("measured", name="paper")
    _, obs_t, _ = _env_and_sim("true", name="paper")
    np.testing.assert_array_equal(obs_m, obs_t)


def test_bad_observe_value_is_one_line():
    from contour_env.envs.env import ContourTrackingEnv

    with pytest.raises(ValueError, match=r"^observe must be one of 'measured', 'true', got 'x'$"):
        ContourTrackingEnv("paper", observe="x")


def test_shipped_v1_agents_still_observe_the_true_state(tmp_path):
    """A config.yaml from before ``observe`` existed runs as ``observe="true"`` (what the env
    did then), so the v1 agents keep their numbers; written as "measured" it differs."""
    import inspect
    import shutil

    from contour_env.learn.agents import run_agent

    src = REPO / "agents" / "ppo_gains"
    cfg = yaml.safe_load((src / "config.yaml").read_text())
    assert "observe" not in cfg["env_kwargs"]
    trust = "trust_agent_code" in inspect.signature(run_agent).parameters
    kw = {"trust_agent_code": True} if trust else {}
    sc = get_scenario("tri_delay", suite=1).replace(duration_s=0.2)

    def run(folder):
        result, _ = run_agent(str(folder / "model.zip"), sc, [0, 1], engine="numpy", **kw)
        return result.metrics["contour_rms"]

    runs = {}
    for observe in ("true", "measured"):
        dst = tmp_path / observe
        shutil.copytree(src, dst)
        cfg_o = {**cfg, "env_kwargs": {**cfg["env_kwargs"], "observe": observe}}
        (dst / "config.yaml").write_text(yaml.safe_dump(cfg_o))
        runs[observe] = run(dst)
    legacy = run(src)
    np.testing.assert_array_equal(legacy, runs["true"])
    assert not np.array_equal(legacy, runs["measured"])
