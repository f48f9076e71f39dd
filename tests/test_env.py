"""The Gymnasium environment, its native vector version and the SB3 VecEnv."""

import re
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import contour_env
from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.envs.env import (
    DEFAULT_REWARD_WEIGHTS,
    OBS_CLIP,
    TERMINATION_REASONS,
    ContourTrackingEnv,
)
from contour_env.envs.vector import ContourTrackingVectorEnv
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario, paper_scenario
from contour_env.model.world import ActuatorSpec, SensorSpec, UncertaintySpec

MODES = ("residual", "torque", "gains")


def short(duration_s=0.2, **changes):
    """The paper scenario cut to ``duration_s`` (fast tests)."""
    return paper_scenario().replace(name="paper_short", duration_s=duration_s, **changes)


def randomized():
    return paper_scenario().replace(
        name="paper_random",
        duration_s=0.2,
        q0_spread_rad=0.05,
        uncertainty=UncertaintySpec(mass_scale=(0.9, 1.1), inertia_scale=(0.9, 1.1)),
    )


def run_episode(env, actions, seed=0):
    """Observations, rewards and infos of one episode; ``actions(i)`` gives step i's action."""
    obs, info = env.reset(seed=seed)
    out = {"obs": [obs], "rew": [], "info": [info], "term": [], "trunc": []}
    i = 0
    while True:
        obs, r, te, tr, info = env.step(actions(i))
        for k, v in zip(
            ("obs", "rew", "info", "term", "trunc"), (obs, r, info, te, tr), strict=True
        ):
            out[k].append(v)
        i += 1
        if te or tr:
            return out


@pytest.fixture(scope="module")
def base_run():
    sc = get_scenario("paper")
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
    return simulate(sc, ctrl, seeds=[0], record=True)


# ---------------------------------------------------------------------------- registration
def test_import_registers_the_env_and_make_works_without_the_import():
    assert contour_env.ENV_ID in gym.registry
    spec = gym.registry[contour_env.ENV_ID]
    assert spec.vector_entry_point == "contour_env.envs.vector:ContourTrackingVectorEnv"
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'contour_env' not in sys.modules\n"
        "env = gym.make('contour_env:ContourTracking-v0', scenario='paper_nofault')\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert 'stable_baselines3' not in sys.modules and 'torch' not in sys.modules\n"
        "print(env.unwrapped.scenario.name, obs.shape)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["paper_nofault", "(24,)"]


def test_defaults_are_the_paper_scenario_in_residual_mode_on_cccantsmc():
    env = gym.make("ContourTracking-v0").unwrapped
    assert env.scenario.name == "paper"
    assert env.config.action_mode == "residual"
    assert env.config.controller == "CCCANTSMC"
    assert env.config.agent_period == 5
    assert env.n_agent_steps == 600
    assert env.observation_space.shape == (24,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (2,)
    assert len(env.obs_labels) == 24 and env.obs_labels[19] == "t_corner"


# ---------------------------------------------------------------------------- base equivalence
@pytest.mark.parametrize("mode", ["residual", "gains"])
def test_zero_action_reproduces_the_base_controller_exactly(mode, base_run):
    env = ContourTrackingEnv(action_mode=mode, engine="numpy")  # bitwise: the same engine
    ep = run_episode(env, lambda i: np.zeros(env.action_space.shape, np.float32))
    assert len(ep["rew"]) == 600 and ep["trunc"][-1] and not any(ep["term"])
    tr = base_run.trajectories
    q = np.array([info["q"] for info in ep["info"]])  # state after 0, 5, 10, ... ticks
    np.testing.assert_array_equal(q[:-1], tr["q"][0, ::5])
    torque = np.array([info["torque"] for info in ep["info"][1:]])  # last tick of each step
    np.testing.assert_array_equal(torque, tr["tau"][0, 4::5])
    for k, v in base_run.metrics.items():
        assert ep["info"][-1]["episode_metrics"][k] == v[0]


def test_gain_actions_map_log_linearly_within_the_declared_bounds():
    env = ContourTrackingEnv(action_mode="gains")
    core = env.unwrapped._core
    assert env.config.gains == ("c1", "c2", "upsilon", "kp_c", "kd_c")
    lo, hi = core._gain_lo, core._gain_hi
    np.testing.assert_array_equal(core._gain_scale(np.zeros((1, 5)))[0], np.ones(5))
    np.testing.assert_allclose(core._gain_scale(np.ones((1, 5)))[0], hi, rtol=1e-14)
    np.testing.assert_allclose(core._gain_scale(-np.ones((1, 5)))[0], lo, rtol=1e-14, atol=0)
    half = core._gain_scale(np.full((1, 5), 0.5))[0]
    np.testing.assert_allclose(half, np.sqrt(hi), rtol=1e-14)  # log-linear above 1
    # kp_c has lo = 0: linear below 1.
    assert core._gain_scale(np.full((1, 5), -0.5))[0][3] == pytest.approx(0.5)
    # The action reaches the controller and changes the run (past the saturated start).
    env.reset(seed=0)
    a = np.array([1.0, -1.0, 0.0, 0.5, -0.25])
    for _ in range(60):
        _, _, _, _, info = env.step(a)
    ctrl = core._cohort[0].sim.controller
    for name, s in zip(env.config.gains, core._gain_scale(a[None])[0], strict=True):
        assert ctrl.gain_scale[name][0] == pytest.approx(s)
    ref = ContourTrackingEnv(action_mode="gains")
    ref.reset(seed=0)
    for _ in range(60):
        _, _, _, _, info0 = ref.step(np.zeros(5))
    assert np.max(np.abs(info["q"] - info0["q"])) > 1e-6


def test_gain_bounds_replace_the_declared_bounds():
    env = ContourTrackingEnv(action_mode="gains", gain_bounds={"kp_c": (0.1, 1000.0)})
    core = env.unwrapped._core
    i = env.config.gains.index("kp_c")
    a = np.zeros((1, 5))
    a[0, i] = 1.0
    assert core._gain_scale(a)[0][i] == pytest.approx(1000.0, rel=1e-14)
    a[0, i] = -0.5
    assert core._gain_scale(a)[0][i] == pytest.approx(0.1**0.5, rel=1e-14)  # log-linear
    others = [j for j in range(5) if j != i]
    ref = ContourTrackingEnv(action_mode="gains").unwrapped._core
    np.testing.assert_array_equal(core._gain_hi[others], ref._gain_hi[others])
    for bad, msg in (
        ({"kp_c": (2.0, 3.0)}, "must satisfy 0 <= lo <= 1 <= hi"),
        ({"kp": (0.5, 2.0)}, "'kp' is not one of the scheduled gains"),
        ({"kp_c": 3.0}, r"gain_bounds\['kp_c'\] must be \[lo, hi\]"),
        ([1, 2], "gain_bounds must be a dict"),
    ):
        with pytest.raises(ValueError, match=msg):
            ContourTrackingEnv(action_mode="gains", gain_bounds=bad)


def test_residual_and_torque_actions_set_the_applied_torque():
    env = ContourTrackingEnv(short(), action_mode="residual", residual_fraction=0.1)
    env.reset(seed=0)
    for _ in range(30):  # past the saturated start
        env.step(np.zeros(2))
    a = np.array([0.7, -0.4])
    env.step(a)
    last = env._core._cohort[0].sim.last
    expected = np.clip(last["tau_base"] + a * 0.1 * 1000.0, -1000.0, 1000.0)
    np.testing.assert_allclose(last["tau"], expected, rtol=0, atol=1e-9)
    env = ContourTrackingEnv(short(), action_mode="torque")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.25, -2.0]))  # out of range: clipped to -1
    np.testing.assert_array_equal(info["torque"], [250.0, -1000.0])


@pytest.mark.parametrize("engine", ["numpy", "fast"])
def test_residual_after_limit_acts_on_the_saturated_base_torque(engine):
    if engine == "fast":
        pytest.importorskip("numba")
    # At the paper's start (q0 = [0.3, 0.3], far off the contour) CCCANTSMC commands tens of
    # thousands of N m on both joints: the base torque is saturated.
    kw = dict(action_mode="residual", residual_fraction=0.3, engine=engine)
    a = np.array([-0.5, 0.5])
    torques = {}
    for after in (False, True):
        env = ContourTrackingEnv(short(), residual_after_limit=after, **kw)
        env.reset(seed=0)
        env.step(a)
        last = env._core._cohort[0].sim.last
        base = last["tau_base"]
        assert np.all(np.abs(base) > 5000.0)  # the premise: saturated far beyond the limit
        r = a * 0.3 * 1000.0
        if after:
            expected = np.clip(np.clip(base, -1000.0, 1000.0) + r, -1000.0, 1000.0)
        else:
            expected = np.clip(base + r, -1000.0, 1000.0)
        np.testing.assert_allclose(last["tau"], expected, rtol=0, atol=1e-9)
        torques[after] = last["tau"][0]
    # Clipped once, a 300 N m residual cannot move a saturated command; clipped after the
    # base, it takes 150 N m off the limit on the joint where it opposes the base.
    np.testing.assert_array_equal(np.abs(torques[False]), [1000.0, 1000.0])
    assert sorted(np.abs(torques[True]).tolist()) == [850.0, 1000.0]


def test_residual_after_limit_zero_action_is_the_base_and_fast_equals_numpy():
    pytest.importorskip("numba")

    def run(engine, after, random):
        env = ContourTrackingEnv(short(), residual_after_limit=after, engine=engine)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        act = (lambda: rng.uniform(-1, 1, 2)) if random else (lambda: np.zeros(2))
        return np.array([env.step(act())[4]["q"] for _ in range(40)])

    # A zero residual reproduces the base controller exactly with either clipping...
    np.testing.assert_array_equal(run("numpy", True, False), run("numpy", False, False))
    # ...the compiled engine runs the clipped-after-the-base residual like numpy...
    q_after = run("numpy", True, True)
    np.testing.assert_allclose(run("fast", True, True), q_after, rtol=0, atol=1e-10)
    # ...and during the saturated start the two clippings give different runs.
    assert np.max(np.abs(q_after - run("numpy", False, True))) > 1e-4


def test_residual_after_limit_must_be_a_bool():
    with pytest.raises(ValueError, match="residual_after_limit must be True or False, got 'yes'"):
        ContourTrackingEnv(residual_after_limit="yes")


@pytest.mark.parametrize("engine", ["numpy", "fast"])
def test_residual_deadzone_applies_nothing_inside_and_the_rescaled_residual_outside(engine):
    if engine == "fast":
        pytest.importorskip("numba")
    kw = dict(action_mode="residual", residual_fraction=0.3, residual_after_limit=True)
    env = ContourTrackingEnv(short(), residual_deadzone=0.2, engine=engine, **kw)
    env.reset(seed=0)
    env.step(np.array([-0.6, 0.15]))
    last = env._core._cohort[0].sim.last
    base = np.clip(last["tau_base"], -1000.0, 1000.0)
    assert np.all(np.abs(base) == 1000.0)  # saturated start: a residual shows in the torque
    # Joint 1: (0.6 - 0.2) / (1 - 0.2) = 0.5 of the 300 N m bound, with the action's sign;
    # joint 2: 0.15 lies inside the dead zone, so its torque is the base's exactly.
    expected = np.clip(base + np.array([-150.0, 0.0]), -1000.0, 1000.0)
    np.testing.assert_allclose(last["tau"], expected, rtol=0, atol=1e-9)
    assert last["tau"][0, 1] == base[0, 1]
    # Full action still reaches the bound.
    env.reset(seed=0)
    env.step(np.array([-1.0, -1.0]))
    last = env._core._cohort[0].sim.last
    base = np.clip(last["tau_base"], -1000.0, 1000.0)
    np.testing.assert_allclose(last["tau"], np.clip(base - 300.0, -1000, 1000), atol=1e-9)


def test_residual_deadzone_actions_inside_reproduce_the_base_run_exactly():
    def run(deadzone, lo, hi):
        env = ContourTrackingEnv(randomized(), residual_deadzone=deadzone, residual_fraction=0.5)
        env.reset(seed=3)
        rng = np.random.default_rng(0)
        return np.array([env.step(rng.uniform(lo, hi, 2))[4]["q"] for _ in range(40)])

    base = run(0.0, 0.0, 0.0)
    np.testing.assert_array_equal(run(0.25, -0.25, 0.25), base)
    # The same actions without the dead zone move the arm.
    assert np.max(np.abs(run(0.0, -0.25, 0.25) - base)) > 1e-6


@pytest.mark.parametrize("engine", ["numpy", "fast"])
def test_residual_max_nm_caps_the_bound_of_a_strong_drive(engine):
    """On the paper's 1000 N m drive, a bound of 0.5 of the limit capped at 75 N m is the
    bound 0.075 of the limit: the same episode, bit for bit; on a v2 drive of 50-150 N m the
    same cap never binds (0.5 x 150 = 75), so the episode is the uncapped one."""
    if engine == "fast":
        pytest.importorskip("numba")

    def run(sc, **kw):
        env = ContourTrackingEnv(sc, engine=engine, residual_after_limit=True, **kw)
        rng = np.random.default_rng(5)
        ep = run_episode(env, lambda i: rng.uniform(-1, 1, 2), seed=2)
        return np.array([i["torque"] for i in ep["info"][1:]]), np.array(ep["rew"])

    capped = run(short(), residual_fraction=0.5, residual_max_nm=75.0)
    for a, b in zip(capped, run(short(), residual_fraction=0.075), strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(capped[0] - run(short(), residual_fraction=0.5)[0])) > 1.0
    v2 = get_scenario("tri_loe_v2").replace(duration_s=0.2)
    for a, b in zip(
        run(v2, residual_fraction=0.5, residual_max_nm=75.0),
        run(v2, residual_fraction=0.5),
        strict=True,
    ):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bad", [0.0, -1.0, "x", float("inf"), float("nan")])
def test_residual_max_nm_must_be_a_positive_number(bad):
    with pytest.raises(ValueError, match=r"residual_max_nm must be a (finite )?number > 0"):
        ContourTrackingEnv(residual_max_nm=bad)


@pytest.mark.parametrize("bad", [1.0, -0.1, "x", True, float("nan")])
def test_residual_deadzone_must_lie_in_0_1(bad):
    with pytest.raises(ValueError, match=r"residual_deadzone must be a number in \[0, 1\), got"):
        ContourTrackingEnv(residual_deadzone=bad)


def test_residual_reward_term_is_the_squared_applied_residual_action():
    w = {"residual": 3.0}
    env = ContourTrackingEnv(short(), residual_deadzone=0.2, reward_weights=w)
    env.reset(seed=0)
    _, rew, _, _, info = env.step(np.array([0.6, -0.1]))
    terms = info["reward_terms"]
    assert terms["residual"] == pytest.approx(0.5**2, rel=1e-12)  # joint 2 inside the zone
    weights = {**DEFAULT_REWARD_WEIGHTS, **w}
    assert rew == pytest.approx(-sum(weights[k] * v for k, v in terms.items()), rel=1e-12)
    # Off by default; nothing to penalise outside residual mode.
    env = ContourTrackingEnv(short(), action_mode="gains", reward_weights=w)
    env.reset(seed=0)
    assert env.step(np.full(env.action_space.shape, 0.5))[4]["reward_terms"]["residual"] == 0.0
    assert DEFAULT_REWARD_WEIGHTS["residual"] == 0.0


# ---------------------------------------------------------------------------- vector env
def test_vector_env_equals_single_envs_with_the_same_seeds_through_autoresets():
    n, kw = 4, dict(scenario=randomized(), action_mode="torque")
    venv = gym.make_vec(
        "ContourTracking-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw
    )
    assert isinstance(venv.unwrapped, ContourTrackingVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    singles = [ContourTrackingEnv(**kw) for _ in range(n)]
    rng = np.random.default_rng(1)
    obs_v, info_v = venv.reset(seed=10)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=10 + i)
        np.testing.assert_allclose(obs, obs_v[i], rtol=0, atol=1e-12)
        assert info["episode_seed"] == info_v["episode_seed"][i]
    needs_reset = [False] * n
    ends = resets = 0
    for _ in range(120):
        actions = rng.uniform(-0.3, 0.3, (n, 2)) + 0.1
        obs_v, rew_v, term_v, trunc_v, info_v = venv.step(actions)
        for i, env in enumerate(singles):
            if needs_reset[i]:
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
                resets += 1
            else:
                obs, rew, term, trunc, info = env.step(actions[i])
            needs_reset[i] = term or trunc
            ends += term or trunc
            np.testing.assert_allclose(obs, obs_v[i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(info["q"], info_v["q"][i], rtol=0, atol=1e-12)
            assert rew == pytest.approx(rew_v[i], rel=1e-12, abs=1e-12)
            assert (term, trunc) == (term_v[i], trunc_v[i])
            assert info["termination_reason"] == info_v["termination_reason"][i]
    assert ends >= 4 and resets >= 4  # the comparison went through episode ends and resets


def test_vector_env_zero_residual_batch_equals_one_batchsim(base_run):
    venv = ContourTrackingVectorEnv(num_envs=3, engine="numpy")  # bitwise: the same engine
    obs, info = venv.reset(seed=0)
    q = [info["q"]]
    for _ in range(20):
        obs, rew, term, trunc, info = venv.step(np.zeros((3, 2)))
        q.append(info["q"])
    q = np.array(q)  # (steps, 3, 2): the paper scenario is deterministic
    for i in range(3):
        np.testing.assert_array_equal(q[:, i], base_run.trajectories["q"][0, :101:5])


# ---------------------------------------------------------------------------- checkers
def test_a_failed_first_reset_breaks_gymnasiums_passive_checker_as_the_readme_says():
    """gymnasium 1.4's PassiveEnvChecker marks its reset check done before the env's reset
    runs, so when that first reset raises, its first-step check unpacks None. The README tells
    users what to do; this fails once gymnasium mends it (then drop the README's line)."""
    import gymnasium as gym

    for checker in (True, False):
        env = gym.make("ContourTracking-v0", disable_env_checker=not checker)
        with pytest.raises(ValueError, match="options: unknown key 'episode'"):
            env.reset(options={"episode": 3})
        env.reset(seed=0)
        if checker:
            with pytest.raises(TypeError, match="cannot unpack non-iterable NoneType"):
                env.step(np.zeros(2, np.float32))
        else:  # without the checker the env itself is fine
            assert np.isfinite(env.step(np.zeros(2, np.float32))[1])


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_env_checker_passes(mode):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("ContourTracking-v0", action_mode=mode, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=False)


@pytest.mark.parametrize("mode", MODES)
def test_sb3_env_checker_passes(mode):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = ContourTrackingEnv(action_mode=mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(env, warn=True)


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(action_mode="residuals"), "action_mode"),
        (dict(agent_period=0), "agent_period"),
        (dict(agent_period=2.5), "agent_period"),
        (dict(obs_features=("joint_error", "nope")), "obs_features"),
        (dict(obs_features=("sliding",), controller="PID"), "obs_features"),
        (dict(obs_features=("base_torque",), action_mode="torque"), "obs_features"),
        (dict(preview_s=(0.01, -0.02)), "preview_s"),
        (dict(reward_weights={"contuor": 1.0}), "reward_weights"),
        (dict(reward_weights={"contour": -1.0}), "reward_weights"),
        (dict(residual_fraction=0.0), "residual_fraction"),
        (dict(residual_fraction=1.5), "residual_fraction"),
        (dict(action_mode="gains", gains=("kp",)), "gains"),
        (dict(torque_limit_nm=-5.0), "torque_limit_nm"),
        (dict(max_contour_error_m=0.0), "max_contour_error_m"),
        (dict(max_joint_error_rad="big"), "max_joint_error_rad"),
        (dict(max_joint_speed_rad_s=-1.0), "max_joint_speed_rad_s"),
        (dict(controller_kwargs=[1, 2]), "controller_kwargs"),
        (dict(controller_kwargs={"kp_cc": 1.0}), "kp_cc"),
        (dict(controller_kwargs={"dt": 0.01}), "'dt' is not a parameter of the law: its control"),
        (dict(controller="PID", controller_kwargs={"model": None}), "its nominal arm is the"),
        (dict(render_mode="human"), "render_mode"),
        (dict(render_size=3), "render_size"),
        (dict(agent_perod=3), "agent_period"),  # the unknown keyword and the nearest
    ],
)
def test_bad_keywords_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ContourTrackingEnv(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        # what only looks like a number: True read as 1.0, "0.1" as 0.1
        (dict(residual_fraction=True), "residual_fraction must be a number > 0, got True"),
        (dict(max_joint_speed_rad_s=True), "max_joint_speed_rad_s must be a number > 0, got True"),
        (dict(max_contour_error_m="0.1"), "max_contour_error_m must be a number > 0, got '0.1'"),
        (dict(torque_limit_nm=np.True_), "torque_limit_nm must be a number > 0, got "),
        (dict(residual_max_nm=b"5"), "residual_max_nm must be a number > 0, got b'5'"),
        (dict(residual_deadzone=True), "residual_deadzone must be a number in [0, 1), got True"),
        (dict(preview_s=(0.01, "0.1")), "preview_s must be a sequence of times > 0 [s], got "),
        (dict(reward_weights={"contour": True}), "reward_weights['contour'] must be a number"),
        (dict(reward_weights={"contour": "2"}), "reward_weights['contour'] must be a number"),
        (dict(controller_kwargs={"c1": True}), "c1 must be a finite scalar or a pair, got True"),
        (dict(controller_kwargs={"c1": "x"}), "c1 must be a finite scalar or a pair, got 'x'"),
        (dict(controller_kwargs={"c1": [1.0, True]}), "c1 must be a finite scalar or a pair"),
        (dict(controller_kwargs={"alpha": "0.6"}), "alpha must be a number, got '0.6'"),
        (
            dict(controller="PID", controller_kwargs={"kp": np.array(["1", "2"])}),
            "kp must be a finite scalar or a pair",
        ),
        (
            dict(action_mode="gains", gain_bounds={"kp_c": (True, 2.0)}),
            "gain_bounds['kp_c'] must be [lo, hi], got (True, 2.0)",
        ),
        # the gains' settings in another mode (they were checked, then dropped)
        (
            dict(gain_bounds={"kp_c": (5, 1)}),
            "gain_bounds applies in action_mode='gains' only, got gain_bounds={'kp_c': (5, 1)} "
            "with action_mode='residual'",
        ),
        (
            dict(action_mode="torque", gains=["c1"]),
            "gains applies in action_mode='gains' only, got gains=['c1'] with action_mode='torque'",
        ),
        # an empty list (it read "controller CCCANTSMC declares no schedulable gains")
        (
            dict(action_mode="gains", gains=[]),
            "gains: an empty list schedules nothing; name at least one of c1, c2, upsilon, kp_c, "
            "kd_c (or leave gains out: all of them)",
        ),
    ],
)
def test_values_that_only_look_right_raise_one_line(kwargs, message):
    with pytest.raises(ValueError) as exc:
        ContourTrackingEnv(**kwargs)
    assert str(exc.value).startswith(message)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("engine", ["numpy", "fast"])
@pytest.mark.parametrize(
    ("action", "joint", "sign"),
    [([0.0, 0.05], 1, 1.0), ([0.0, -0.05], 1, -1.0), ([-0.05, 0.0], 0, -1.0)],
)
def test_joint_speed_ends_the_episode_on_either_joint(engine, action, joint, sign):
    """Torque on one joint: that joint's speed crosses the bound first, with the torque's sign,
    and the episode ends there (termination_reason "joint_speed") with the other joint still
    within it; the step before, both were within it (every joint is checked, on both
    engines)."""
    if engine == "fast":
        pytest.importorskip("numba")
    limit = 0.5
    env = ContourTrackingEnv(
        action_mode="torque",
        agent_period=1,
        max_joint_speed_rad_s=limit,
        max_joint_error_rad=10.0,
        max_contour_error_m=10.0,
        engine=engine,
    )
    env.reset(seed=0)
    before = None
    for _ in range(200):
        _, _, terminated, truncated, info = env.step(np.array(action))
        if terminated or truncated:
            break
        before = info["dq"]
    assert terminated and info["termination_reason"] == "joint_speed"
    dq = info["dq"]
    assert sign * dq[joint] > limit and abs(dq[1 - joint]) <= limit
    assert before is not None and np.all(np.abs(before) <= limit)


def test_agent_period_is_at_most_the_episodes_ticks():
    """A period longer than the episode gave episodes of one agent step without a word."""
    sc = short(0.02)
    ticks = round(0.02 / sc.dt)
    assert sc.n_ticks == ticks
    assert ContourTrackingEnv(sc, agent_period=ticks).n_agent_steps == 1
    with pytest.raises(ValueError) as exc:
        ContourTrackingEnv(sc, agent_period=ticks + 1)
    assert str(exc.value) == (
        f"agent_period must be an integer in [1, {ticks}] (control ticks; the scenario's episode "
        f"has {ticks}), got {ticks + 1}"
    )


def test_empty_gain_settings_pass_in_every_mode():
    """A config's own gains and gain_bounds outside the gains mode are () and {}: passing them
    back (as a stored agent config does) is not refused."""
    for mode in ("residual", "torque"):
        env = ContourTrackingEnv(action_mode=mode, gains=(), gain_bounds={})
        assert env.config.gains == () and env.config.gain_bounds == {}
    cfg = ContourTrackingEnv(action_mode="gains").config
    again = ContourTrackingEnv(action_mode="gains", gains=cfg.gains, gain_bounds=cfg.gain_bounds)
    assert again.config == cfg


@pytest.mark.parametrize("options", [[1], "episode_seed", 3])
def test_options_that_are_not_a_dict_raise_one_line(options):
    env = ContourTrackingEnv(short())
    venv = ContourTrackingVectorEnv(num_envs=2, scenario=short())
    for e in (env, venv):
        with pytest.raises(ValueError) as exc:
            e.reset(seed=0, options=options)
        assert str(exc.value) == (
            f"options must be a dict such as {{'episode_seed': 3}}, got {options!r}"
        )


def test_sb3_set_attr_refuses_a_setting_and_sets_a_new_attribute():
    from contour_env.envs import sb3

    venv = sb3.ContourTrackingSB3VecEnv(num_envs=2, scenario=short(0.02))
    with pytest.raises(ValueError) as exc:
        venv.set_attr("agent_period", 3)
    assert str(exc.value) == (
        "set_attr: 'agent_period' is a setting of the env's configuration, fixed once the env is "
        "built; make a new env with agent_period=3"
    )
    assert venv.get_attr("agent_period") == [5, 5]
    venv.set_attr("my_tag", "run-7")  # as SB3's own VecEnvs do: a new attribute
    assert venv.get_attr("my_tag") == ["run-7", "run-7"]
    venv.set_attr("my_tag", "run-8")  # and again
    assert venv.get_attr("my_tag") == ["run-8", "run-8"]


def test_sb3_set_attr_refuses_the_scenario_and_the_simulators_state():
    """``set_attr("scenario", other)`` was accepted: the plant kept running the old contour
    while the observation's and the reward's contour error read the new one."""
    from contour_env.envs import sb3
    from contour_env.model.scenarios import get_scenario

    venv = sb3.ContourTrackingSB3VecEnv(num_envs=2, scenario="tri_nominal_v2")
    circle = get_scenario("circle_nominal_v2")
    with pytest.raises(ValueError) as exc:
        venv.set_attr("scenario", circle)
    assert str(exc.value).startswith(
        "set_attr: 'scenario' is a setting of the env's configuration, fixed once the env is "
        "built; make a new env with scenario=Scenario("
    )
    assert [s.name for s in venv.get_attr("scenario")] == ["tri_nominal_v2"] * 2
    for name, value in (("weights", np.zeros(4)), ("num_envs", 5), ("n_agent_steps", 3)):
        with pytest.raises(ValueError) as exc:
            venv.set_attr(name, value)
        assert str(exc.value) == (
            f"set_attr: {name!r} is part of the env itself (the VecEnv or its batched "
            "simulator), not a setting; set_attr sets only attributes of your own, as SB3's "
            "VecEnvs set them on their envs"
        )
    assert venv.num_envs == 2 and venv.get_attr("n_agent_steps") != [3, 3]
    with pytest.raises(ValueError) as exc:  # a long value: still one line, cut short
        venv.set_attr("agent_period", np.arange(100))
    assert "\n" not in str(exc.value) and len(str(exc.value)) < 250


def test_training_mix_set_attr_refuses_its_own_and_its_envs_state():
    from contour_env.learn.vec import ScenarioMixVecEnv, engines_for

    names = ["tri_nominal_v2", "circle_nominal_v2"]
    mix = ScenarioMixVecEnv(names, 4, {}, engines_for(names, {}, "numpy"))
    subs = mix.subs
    with pytest.raises(ValueError, match="'subs' is part of the training mix itself"):
        mix.set_attr("subs", [])
    assert mix.subs is subs
    with pytest.raises(ValueError, match="'scenario' is a setting of the env's configuration"):
        mix.set_attr("scenario", "paper")
    mix.set_attr("my_tag", 3)
    mix.set_attr("my_tag", 4)
    assert mix.get_attr("my_tag") == [4] * 4


def test_sb3_env_method_renders_per_env_and_refuses_batch_methods():
    """``env_method("reset", indices=[0])`` reset every sub-env (once per index)."""
    from contour_env.envs import sb3

    venv = sb3.ContourTrackingSB3VecEnv(num_envs=3, scenario=short(0.05), render_mode="rgb_array")
    venv.seed(0)
    venv.reset()
    zero = np.zeros((3, 2), np.float32)
    for _ in range(4):
        venv.step(zero)
    with pytest.raises(ValueError) as exc:
        venv.env_method("reset", indices=[0])
    assert str(exc.value) == (
        "env_method: 'reset' acts on the whole batch (the sub-environments share one "
        "simulator), not on one sub-env; call it on the VecEnv itself (env_method calls render "
        "per sub-env, and functions set with set_attr)"
    )
    assert venv.step(zero)[3][1]["t"] == pytest.approx(0.025)  # nothing was reset
    frames = venv.env_method("render", indices=[0, 2])
    assert len(frames) == 2 and frames[0].ndim == 3
    venv.set_attr("tag_of", lambda k: f"tag{k}")
    assert venv.env_method("tag_of", 7, indices=[1, 2]) == ["tag7", "tag7"]
    with pytest.raises(AttributeError, match="has no attribute 'no_such_method'"):
        venv.env_method("no_such_method")


def test_training_mix_honours_sb3_set_options():
    """SB3's ``set_options`` pins the next reset's episodes on the training mix too (it was
    dropped there), and only that reset's."""
    from contour_env.learn.vec import ScenarioMixVecEnv, engines_for

    names = ["tri_nominal_v2", "circle_nominal_v2"]
    venv = ScenarioMixVecEnv(names, 4, {}, engines_for(names, {}, "numpy"))
    venv.seed(5)
    venv.set_options([{"episode_seed": 4}, {}, {"episode_seed": 9}, {}])
    venv.reset()
    seeds = [i["episode_seed"] for i in venv.reset_infos]
    assert seeds[0] == 4 and seeds[2] == 9 and 4 not in seeds[1::2] and 9 not in seeds[1::2]
    venv.seed(5)
    venv.reset()
    assert [i["episode_seed"] for i in venv.reset_infos][0] != 4  # the options are used up


def test_unknown_scenario_and_controller_list_the_valid_names():
    with pytest.raises(ValueError, match=r"did you mean 'paper'.*valid names:.*paper_nofault"):
        ContourTrackingEnv("papr")
    with pytest.raises(ValueError, match=r"did you mean 'CCCANTSMC'.*valid names: PID"):
        ContourTrackingEnv(controller="CCCANTSM")
    with pytest.raises(ValueError, match="unknown keyword"):
        ContourTrackingVectorEnv(num_envs=2, scenaro="paper")


def test_an_infinite_torque_limit_needs_torque_limit_nm():
    sc = short(actuator=ActuatorSpec())
    with pytest.raises(ValueError, match="torque_limit_nm is required"):
        ContourTrackingEnv(sc, torque_limit_nm=None)
    env = ContourTrackingEnv(sc, action_mode="torque", torque_limit_nm=200.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, -0.5]))
    np.testing.assert_array_equal(info["torque"], [100.0, -100.0])


def test_nan_action_and_bad_shapes_raise():
    env = ContourTrackingEnv(short())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="episode_seed"):
        env.reset(options={"episode_seed": -1})
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"seed": 1})
    venv = ContourTrackingVectorEnv(num_envs=2, scenario=short())
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))


def test_check_actions_clips_as_numpy_and_returns_a_new_array():
    from contour_env.envs.config import check_actions

    tiny = np.finfo(float).tiny
    special = [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, 1 + 1e-16, -1 - 2e-16, tiny / 4, 1e300]
    rng = np.random.default_rng(0)
    x = np.concatenate([special, rng.normal(0.0, 2.0, 54)]).reshape(32, 2)
    got = check_actions(x, (32, 2))
    want = np.clip(x, -1.0, 1.0)
    assert got.dtype == np.float64 and got.shape == (32, 2)
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
    assert not np.shares_memory(got, x)
    # float32, a strided view, a read-only array and a list give the same clip
    f32 = x.clip(-3e38, 3e38).astype(np.float32)
    assert np.array_equal(check_actions(f32, (32, 2)), np.clip(f32.astype(float), -1, 1))
    view = x[::2, ::-1]
    assert np.array_equal(check_actions(view, (16, 2)), np.clip(view, -1.0, 1.0))
    ro = x[0].copy()
    ro.flags.writeable = False
    assert np.array_equal(check_actions(ro, (2,)), np.clip(ro, -1.0, 1.0))
    assert check_actions([3, -0.5], (2,)).tolist() == [1.0, -0.5]


def test_check_actions_names_the_bad_action():
    from contour_env.envs.config import check_actions

    with pytest.raises(ValueError, match=r"^action contains NaN: \[\[0.5, 0.0\], \[0.0, nan\]\]$"):
        check_actions(np.array([[0.5, 0.0], [0.0, np.nan]]), (2, 2))
    with pytest.raises(ValueError, match=r"^action must have shape \(2,\), got \(3,\)$"):
        check_actions(np.zeros(3), (2,))
    real = r"^action must be an array of real numbers of shape \(2,\), got "
    with pytest.raises(ValueError, match=real + "'x'$"):
        check_actions("x", (2,))
    # what numpy would convert: the imaginary part dropped with a warning, text parsed, bools
    # read as 0 and 1
    for bad in (np.array([1 + 1j, 0]), ["0.5", "0.1"], np.array([True, False]), [None, 0.0]):
        with pytest.raises(ValueError, match=real):
            check_actions(bad, (2,))
    for good in ([1, 0], np.array([0.5, -2], np.float32), np.array([3, -1], np.int8)):
        np.testing.assert_array_equal(check_actions(good, (2,)), np.clip(good, -1, 1))


# ---------------------------------------------------------------------------- episode end
@pytest.mark.parametrize("period, steps", [(5, 40), (7, 29)])
def test_truncation_at_the_end_of_the_scenario(period, steps):
    env = ContourTrackingEnv(short(0.2), agent_period=period)
    assert env.n_agent_steps == steps  # 200 ticks: ceil(200 / period)
    ep = run_episode(env, lambda i: np.zeros(2))
    assert len(ep["rew"]) == steps
    assert ep["trunc"] == [False] * (steps - 1) + [True] and not any(ep["term"])
    assert ep["info"][-1]["t"] == pytest.approx(0.2)
    assert ep["info"][-2]["t"] == pytest.approx((steps - 1) * period * 1e-3)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_full_torque_terminates_with_a_reason_and_finite_values():
    env = ContourTrackingEnv(action_mode="torque")
    ep = run_episode(env, lambda i: np.ones(2))
    assert ep["term"][-1] and not ep["trunc"][-1] and len(ep["rew"]) < 50
    info = ep["info"][-1]
    assert info["termination_reason"] in TERMINATION_REASONS
    assert all(r is None for r in (i["termination_reason"] for i in ep["info"][:-1]))
    assert info["reward_terms"]["termination"] == 600 - len(ep["rew"])
    assert np.all(np.isfinite(ep["obs"])) and np.all(np.isfinite(ep["rew"]))
    # Without a torque limit, a huge torque overflows the integrator: "diverged".
    sc = short(actuator=ActuatorSpec())
    env = ContourTrackingEnv(sc, action_mode="torque", torque_limit_nm=1e30)
    env.reset(seed=0)
    obs, rew, term, trunc, info = env.step(np.ones(2))
    assert term and info["termination_reason"] == "diverged"
    assert np.all(np.isfinite(obs)) and np.isfinite(rew)


# ---------------------------------------------------------------------------- reward
def test_reward_is_minus_the_weighted_sum_of_the_terms():
    weights = {
        "contour": 2.0,
        "joint": 0.3,
        "effort": 0.5,
        "action_rate": 0.7,
        "chattering": 0.9,
        "contour_sq": 0.4,
    }
    env = ContourTrackingEnv(short(), reward_weights=weights)
    w = {**DEFAULT_REWARD_WEIGHTS, **weights}
    rng = np.random.default_rng(0)
    ep = run_episode(env, lambda i: rng.uniform(-1, 1, 2))
    prev = np.zeros(2)
    for rew, info in zip(ep["rew"], ep["info"][1:], strict=True):
        terms = info["reward_terms"]
        assert set(terms) == set(DEFAULT_REWARD_WEIGHTS)
        assert rew == pytest.approx(-sum(w[k] * v for k, v in terms.items()), rel=1e-12)
    # action_rate: squared change of the action (0 before the first step).
    rng = np.random.default_rng(0)
    acts = [rng.uniform(-1, 1, 2) for _ in ep["rew"]]
    for i, info in enumerate(ep["info"][1:]):
        da = acts[i] - (acts[i - 1] if i else prev)
        assert info["reward_terms"]["action_rate"] == pytest.approx(np.sum(da * da), rel=1e-12)


@pytest.mark.parametrize("engine", ["fast", "numpy"])
def test_chattering_term_sums_to_the_episode_chattering_metric(engine):
    """Over an episode the chattering term, times the ticks per step and the torque limit,
    adds up to the leaderboard's chattering metric (total variation per second) times the
    duration: the term prices exactly what the board scores."""
    if engine == "fast":
        pytest.importorskip("numba")
    sc = short()
    env = ContourTrackingEnv(sc, engine=engine, reward_weights={"chattering": 1.0})
    rng = np.random.default_rng(2)
    ep = run_episode(env, lambda i: rng.uniform(-1, 1, 2))
    total = sum(i["reward_terms"]["chattering"] for i in ep["info"][1:]) * 5 * 1000.0
    met = ep["info"][-1]["episode_metrics"]["chattering"]
    assert total == pytest.approx(met * sc.n_ticks * sc.dt, rel=1e-9)
    assert total > 0


def test_reward_terms_match_the_recorded_trajectory(base_run):
    env = ContourTrackingEnv()
    env.reset(seed=0)
    tr = base_run.trajectories
    for i in range(40):
        _, _, _, _, info = env.step(np.zeros(2))
        ticks = slice(5 * i + 1, 5 * i + 6)  # the states after each tick of step i
        eps = tr["eps"][0, ticks]
        e = tr["q"][0, ticks] - tr["qd"][0, ticks]
        tau = tr["tau"][0, 5 * i : 5 * i + 5]
        terms = info["reward_terms"]
        assert terms["contour"] == pytest.approx(np.mean(np.abs(eps)) / 1e-3, rel=1e-10)
        assert terms["joint"] == pytest.approx(np.mean(np.abs(e).sum(1)) / 1e-2, rel=1e-10)
        assert terms["effort"] == pytest.approx(np.mean(((tau / 1000.0) ** 2).sum(1)), rel=1e-10)
        # chattering: the torque's total variation over the step's ticks (from the last tick
        # of the step before; the episode's first tick has none before it), per tick.
        tv = np.abs(np.diff(tr["tau"][0, max(5 * i - 1, 0) : 5 * i + 5], axis=0)).sum()
        assert terms["chattering"] == pytest.approx(tv / 1000.0 / 5, rel=1e-10)
        # contour_sq: the step's mean |eps| in mm, squared (not the mean of the squares,
        # which is larger unless |eps| is constant over the step).
        assert terms["contour_sq"] == pytest.approx((np.mean(np.abs(eps)) / 1e-3) ** 2, rel=1e-10)
        assert terms["contour_sq"] <= np.mean((eps / 1e-3) ** 2) * (1 + 1e-12)
        assert info["contour_error"] == pytest.approx(tr["eps"][0, 5 * i + 5], abs=1e-15)


# ---------------------------------------------------------------------------- observation
def test_observation_features_by_index():
    sc = get_scenario("paper")
    env = ContourTrackingEnv(obs_features=(*ContourTrackingEnv().config.obs_features, "time"))
    obs, info = env.reset(seed=0)
    arm = TwoLinkArm(sc.params)
    p = arm.forward_kinematics(np.array(sc.q0))
    for j, h in enumerate((0.01, 0.025, 0.05)):
        pd, _, _ = sc.contour.reference(h)
        np.testing.assert_allclose(obs[13 + 2 * j : 15 + 2 * j], (pd - p) / 0.02, rtol=1e-6)
    np.testing.assert_allclose(obs[11:13], sc.contour.direction(0.0), rtol=1e-6)
    np.testing.assert_allclose(obs[20:22], np.array(sc.q0) / np.pi, rtol=1e-6)
    assert obs[10] == pytest.approx(info["contour_error"] / 0.01, rel=1e-6)
    assert obs[19] == 1.0  # the first corner is 1 s away
    for _ in range(180):
        obs, *_ = env.step(np.zeros(2))
    assert obs[19] == pytest.approx(0.4, rel=1e-6)  # t = 0.9 s: 0.1 s / 0.25 s
    assert obs[env.obs_index["time"]][0] == pytest.approx(0.3, rel=1e-6)


def test_observation_is_finite_and_bounded_under_random_actions():
    env = ContourTrackingEnv(
        obs_features=(
            *ContourTrackingEnv().config.obs_features,
            "base_torque",
            "sliding",
            "k_hat",
            "prev_action",
            "time",
            "fault",
        )
    )
    assert env.observation_space.shape == (34,)
    rng = np.random.default_rng(3)
    ep = run_episode(env, lambda i: rng.uniform(-1, 1, 2))
    obs = np.array(ep["obs"])
    assert ep["trunc"][-1] and len(obs) == 601
    assert np.all(np.isfinite(obs)) and obs.dtype == np.float32
    assert all(env.observation_space.contains(o) for o in obs)
    # Roughly unit scale: past the start transient every feature stays well inside the clip.
    assert np.abs(obs[20:]).max() < 0.5 * OBS_CLIP
    assert np.median(np.abs(obs[20:])) < 1.0
    np.testing.assert_array_equal(
        obs[1:, env.obs_index["fault"]].ravel() > 0.5, [i["fault_active"] for i in ep["info"][1:]]
    )


# ---------------------------------------------------------------------------- seeding
def test_seeding_is_deterministic_and_seeds_differ_on_a_random_scenario():
    def episode(seed, options=None):
        env = ContourTrackingEnv(randomized())
        obs, info = env.reset(seed=seed, options=options)
        rng = np.random.default_rng(7)
        seq = [obs]
        for _ in range(10):
            seq.append(env.step(rng.uniform(-1, 1, 2))[0])
        return np.array(seq), info["episode_seed"]

    a, sa = episode(5)
    b, sb = episode(5)
    c, sc_ = episode(6)
    np.testing.assert_array_equal(a, b)
    assert sa == sb != sc_
    assert not np.allclose(a, c)
    d, sd = episode(6, options={"episode_seed": sa})
    assert sd == sa
    np.testing.assert_array_equal(a, d)
    # Successive resets without a seed draw new episodes from np_random.
    env = ContourTrackingEnv(randomized())
    o1, i1 = env.reset(seed=1)
    o2, i2 = env.reset()
    assert i1["episode_seed"] != i2["episode_seed"] and not np.allclose(o1, o2)


# ---------------------------------------------------------------------------- render
def test_render_returns_frames_that_follow_the_arm():
    env = gym.make("ContourTracking-v0", scenario=short(), render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    assert f0.shape == (400, 400, 3) and f0.dtype == np.uint8
    for _ in range(20):
        env.step(np.zeros(2))
    f1 = env.render()
    assert f1.shape == f0.shape and np.count_nonzero(np.any(f0 != f1, axis=2)) > 100
    assert len({tuple(c) for c in f1.reshape(-1, 3)[::7]}) >= 4  # several colours drawn
    with pytest.warns(UserWarning, match="render mode"):
        assert ContourTrackingEnv(short()).render() is None
    venv = ContourTrackingVectorEnv(num_envs=2, scenario=short(), render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and frames[0].shape == (400, 400, 3)


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make("ContourTracking-v0", scenario=short(0.05), render_mode="rgb_array")
    folder = tmp_path / "videos"  # a new folder (RecordVideo warns about an existing one)
    env = RecordVideo(env, str(folder), episode_trigger=lambda e: True, disable_logger=True)
    run_episode(env, lambda i: np.zeros(2))
    env.close()
    assert list(folder.glob("*.mp4"))


# ---------------------------------------------------------------------------- SB3
def test_sb3_vecenv_autoresets_with_terminal_observation():
    sb3 = pytest.importorskip("contour_env.envs.sb3")
    venv = sb3.ContourTrackingSB3VecEnv(num_envs=2, scenario=short(0.02))  # 4 agent steps
    venv.seed(3)
    obs0 = venv.reset()
    assert obs0.shape == (2, 24) and obs0.dtype == np.float32
    single = ContourTrackingEnv(short(0.02))
    ref0, _ = single.reset(seed=4)
    np.testing.assert_array_equal(obs0[1], ref0)
    for _ in range(4):
        obs, rew, dones, infos = venv.step(np.zeros((2, 2)))
        ref, ref_rew, *_ = single.step(np.zeros(2))
        assert rew.shape == (2,) and dones.dtype == bool
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    np.testing.assert_array_equal(infos[1]["terminal_observation"], ref)
    assert rew[1] == pytest.approx(ref_rew, rel=1e-6)
    assert "episode_metrics" in infos[0]
    # The returned observation is the next episode's first (seed drawn from the same stream).
    np.testing.assert_array_equal(obs[1], single.reset()[0])
    assert venv.get_attr("render_mode") == [None, None]
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False]


@pytest.mark.parametrize("bad", [-3, 1.5, "7", True])
def test_every_vecenv_refuses_a_bad_seed_when_it_is_given(bad):
    """``seed(-3)`` used to pass and fail at the next ``reset()`` with gymnasium's message
    (a float was truncated); now the seed call itself is one line naming the value, and the
    env keeps its earlier seeds."""
    sb3 = pytest.importorskip("contour_env.envs.sb3")
    msg = f"seed: expected a non-negative integer or None, got {bad!r}"
    venv = sb3.ContourTrackingSB3VecEnv(num_envs=2, scenario=short(0.02))
    venv.seed(3)
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        venv.seed(bad)
    first = venv.reset()  # the seeds of seed(3) still hold
    np.testing.assert_array_equal(first[1], ContourTrackingEnv(short(0.02)).reset(seed=4)[0])
    vec = ContourTrackingVectorEnv(num_envs=2, scenario=short(0.02))
    if isinstance(bad, int):
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            vec.reset(seed=bad)
    else:
        with pytest.raises(ValueError, match=r"^seed: expected a non-negative integer, one per"):
            vec.reset(seed=bad)
    with pytest.raises(
        ValueError,
        match=re.escape(f"seed[1]: expected a non-negative integer or None, got {bad!r}"),
    ):
        vec.reset(seed=[0, bad])
    vec.reset(seed=[0, None])  # None leaves a sub-env's generator as it is


def test_get_attr_scenario_name_names_each_envs_scenario():
    """The single env, the SB3 VecEnv and the training mix all answer ``scenario_name``."""
    sb3 = pytest.importorskip("contour_env.envs.sb3")
    from contour_env.learn.vec import ScenarioMixVecEnv

    env = gym.make("ContourTracking-v0", scenario="tri_loe_v2")
    assert env.unwrapped.scenario_name == env.get_wrapper_attr("scenario_name") == "tri_loe_v2"
    venv = sb3.ContourTrackingSB3VecEnv(num_envs=2, scenario="circle_bias_v2")
    assert venv.get_attr("scenario_name") == ["circle_bias_v2"] * 2
    names = ["tri_loe_v2", "circle_bias_v2"]
    kw = {"action_mode": "residual"}
    mix = ScenarioMixVecEnv(names, 3, kw, {n: "numpy" for n in names}, fused=False)
    assert mix.get_attr("scenario_name") == ["tri_loe_v2", "circle_bias_v2", "tri_loe_v2"]
    assert [s.get_attr("scenario_name")[0] for s in mix.subs] == names
    with pytest.raises(
        ValueError, match=r"^seed: expected a non-negative integer or None, got -1$"
    ):
        mix.seed(-1)


@pytest.mark.slow
def test_sb3_ppo_and_sac_train_on_the_vecenv():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO, SAC

    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    venv = ContourTrackingSB3VecEnv(num_envs=2, scenario=short(0.1))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    assert model.num_timesteps >= 64
    venv = ContourTrackingSB3VecEnv(num_envs=2, scenario=short(0.1), action_mode="gains")
    model = SAC("MlpPolicy", venv, learning_starts=10, batch_size=16, seed=0, device="cpu")
    model.learn(40)
    assert model.num_timesteps >= 40
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 5) and np.all(np.abs(action) <= 1)


# ---------------------------------------------------------------------------- fast engine
def test_fast_engine_gives_the_numpy_engines_episodes():
    pytest.importorskip("numba")
    fast = pytest.importorskip("contour_env.engine.compiled")
    with pytest.raises(ValueError, match="engine"):
        ContourTrackingEnv(engine="numba")
    for mode in ("residual", "gains"):
        runs = []
        for engine in ("numpy", "fast"):
            env = ContourTrackingEnv(short(0.3), action_mode=mode, engine=engine)
            rng = np.random.default_rng(2)
            shape = env.action_space.shape
            ep = run_episode(env, lambda i, rng=rng, shape=shape: rng.uniform(-1, 1, shape))
            runs.append(ep)
        a, b = runs
        assert len(a["rew"]) == len(b["rew"]) == 60
        np.testing.assert_allclose(np.array(a["obs"]), np.array(b["obs"]), rtol=0, atol=1e-9)
        np.testing.assert_allclose(a["rew"], b["rew"], rtol=1e-9, atol=1e-9)
    sc = short(sensor=SensorSpec(q_noise_std_rad=1e-4))
    if fast.unsupported_reason(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params))):
        with pytest.raises(ValueError, match="engine='fast' does not support"):
            ContourTrackingEnv(sc, engine="fast")


@pytest.mark.parametrize("bad", [True, False, -3, 1.5, "7", np.float64(2.0)])
def test_the_single_env_refuses_a_bad_seed_as_the_vector_env_does(bad):
    """``reset(seed=True)`` ran as seed 1 (the vector env refused it)."""
    msg = f"seed: expected a non-negative integer or None, got {bad!r}"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ContourTrackingEnv(short(0.02)).reset(seed=bad)


def test_the_single_env_takes_a_numpy_integer_seed_as_that_int():
    """``reset(seed=np.int64(3))`` was gymnasium's "Seed must be a python integer"."""

    def run(seed):
        env = ContourTrackingEnv(short(0.02))
        out = [env.reset(seed=seed)[0]]
        for _ in range(4):
            obs, r, *_ = env.step(np.full(2, 0.3, dtype=np.float32))
            out += [obs, np.float64(r)]
        return out

    for np_seed in (np.int64(3), np.uint8(3)):
        for a, b in zip(run(np_seed), run(3), strict=True):
            np.testing.assert_array_equal(a, b)
