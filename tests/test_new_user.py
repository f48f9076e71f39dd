"""What a new user hits (issue 15): the default engine, the one-line compile notice, one way
to name scenarios and controllers, run_agent's named result, and out-of-bounds actions."""

import logging
import os
import re
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest
import yaml

import contour_env  # noqa: F401 - registers ContourTracking-v0
from contour_env.control.laws import CCCANTSMC, make_controller
from contour_env.control.named import NAMED_CONTROLLER_FILES, named_controllers
from contour_env.engine import simulate
from contour_env.envs.env import ContourTrackingEnv
from contour_env.envs.vector import ContourTrackingVectorEnv
from contour_env.learn.agents import AgentRun, ControllerPolicy, run_agent
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario, paper_scenario

MODES = ("residual", "torque", "gains")


def short(duration_s=0.2):
    return paper_scenario().replace(name="paper_short", duration_s=duration_s)


def episode(env, actions, seed=0):
    """obs, rewards and infos of one episode; ``actions(i)`` is step i's action."""
    obs, info = env.reset(seed=seed)
    out = {"obs": [obs], "rew": [], "info": [info]}
    i = 0
    while True:
        obs, r, te, tr, info = env.step(actions(i))
        out["obs"].append(obs)
        out["rew"].append(r)
        out["info"].append(info)
        i += 1
        if te or tr:
            return out


def tuned_params():
    """CCCANTSMC-tuned's gains, read from its file (the default suite's)."""
    path = NAMED_CONTROLLER_FILES[0]
    if "CCCANTSMC-tuned" not in named_controllers() or not path.is_file():
        pytest.skip(f"{path} is not shipped in this checkout")
    spec = yaml.safe_load(path.read_text())
    assert spec["name"] == "CCCANTSMC-tuned" and spec["controller"] == "CCCANTSMC"
    return spec["params"]


# ---------------------------------------------------------------------------- default engine
def test_the_default_engine_is_the_compiled_one_where_it_supports_the_scenario(monkeypatch):
    fast = pytest.importorskip("contour_env.engine.compiled")
    env = gym.make("ContourTracking-v0").unwrapped
    assert fast.supports(env.scenario, env.config.make_controller())
    assert env.config.engine == "fast"
    env.reset(seed=0)
    assert all(isinstance(c.sim, fast.FastBatchSim) for c in env._core._cohorts)
    assert ContourTrackingVectorEnv(num_envs=2).config.engine == "fast"
    assert ContourTrackingEnv(engine="numpy").config.engine == "numpy"

    # A controller the compiled engine does not know: auto falls back to numpy, fast refuses.
    class MyLaw(CCCANTSMC):
        pass

    sc = short()
    mine = MyLaw(TwoLinkArm(sc.params), sc.dt)
    assert not fast.supports(sc, mine)
    assert ContourTrackingEnv(sc, controller=mine).config.engine == "numpy"
    with pytest.raises(ValueError, match="engine='fast' does not support the controller MyLaw"):
        ContourTrackingEnv(sc, controller=mine, engine="fast")
    # Without numba (the compiled module does not import), auto is numpy.
    monkeypatch.setitem(sys.modules, "contour_env.engine.compiled", None)
    assert ContourTrackingEnv(sc).config.engine == "numpy"


def test_the_default_env_gives_the_numpy_engines_episode():
    pytest.importorskip("contour_env.engine.compiled")
    runs = {}
    for name, kwargs in (("default", {}), ("numpy", {"engine": "numpy"})):
        env = gym.make("ContourTracking-v0", **kwargs).unwrapped
        rng = np.random.default_rng(7)
        runs[name] = episode(env, lambda i, rng=rng: rng.uniform(-1, 1, 2), seed=3)
        assert env.config.engine == ("fast" if name == "default" else "numpy")
    a, b = runs["default"], runs["numpy"]
    assert len(a["rew"]) == len(b["rew"]) == 600  # the full paper episode
    # The documented tolerance of the compiled engine (contour_env.engine.compiled): joint
    # angles and contour errors ~1e-15, torques ~1e-12 of their scale. Observations are
    # float32, so they agree to float32 rounding.
    for key, atol in (("q", 1e-12), ("dq", 1e-10), ("contour_error", 1e-13)):
        x = np.array([i[key] for i in a["info"]])
        y = np.array([i[key] for i in b["info"]])
        np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=key)
    tau_a = np.array([i["torque"] for i in a["info"][1:]])
    tau_b = np.array([i["torque"] for i in b["info"][1:]])
    np.testing.assert_allclose(tau_a, tau_b, rtol=0, atol=1e-9 * np.abs(tau_b).max())
    np.testing.assert_allclose(np.array(a["obs"]), np.array(b["obs"]), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(a["rew"], b["rew"], rtol=1e-9, atol=1e-12)
    ma, mb = a["info"][-1]["episode_metrics"], b["info"][-1]["episode_metrics"]
    assert ma.keys() == mb.keys()
    for k in ma:
        np.testing.assert_allclose(ma[k], mb[k], rtol=1e-9, err_msg=k)


# ---------------------------------------------------------------------------- compile notice
@pytest.fixture
def fresh_notice(monkeypatch):
    from contour_env.engine import notice

    monkeypatch.setattr(notice, "_seen", set())
    monkeypatch.setattr(notice, "_said", False)
    return notice


def _messages(caplog):
    return [r.getMessage() for r in caplog.records if r.name == "contour_env"]


def test_a_cold_cache_logs_one_compile_line_once(fresh_notice, monkeypatch, caplog):
    fast = pytest.importorskip("contour_env.engine.compiled")
    monkeypatch.setattr(fresh_notice, "cache_state", lambda kernel: "cold")
    sc = short(0.05)
    with caplog.at_level(logging.WARNING, logger="contour_env"):
        for _ in range(2):  # the env's kernel (serial lanes): no other kernel compiles here
            sim = fast.FastBatchSim(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params)),
                                    parallel=False)  # fmt: skip
            sim.reset([0, 1])
            sim.tick()
            sim.advance(3)
        # A second kernel in the same process says nothing more ("first run only").
        fresh_notice.first_call_notice(object())
        env = gym.make("ContourTracking-v0", scenario=sc)
        env.reset(seed=0)
        env.step(np.zeros(2))
    msgs = _messages(caplog)
    assert len(msgs) == 1, msgs
    assert msgs[0].startswith("contour_env: compiling the simulator, first run only, ~")
    assert f"~{fresh_notice.COMPILE_ESTIMATE_S} s" in msgs[0]


def test_a_leaderboard_job_that_compiles_says_so(fresh_notice, monkeypatch):
    # The board's timing line reads the goal as a warm run's: a job whose process compiled the
    # simulator (the notice fired during it) is flagged, and a later job there is not.
    pytest.importorskip("contour_env.engine.compiled")
    from contour_env.bench.leaderboard import Method, _job

    state = {"v": "cold"}
    monkeypatch.setattr(fresh_notice, "cache_state", lambda kernel: state["v"])
    job = (Method("PID", "classical", "PID"), short(0.05), [0], False, "fast")
    assert _job(job)[4]["compiled"] is True
    assert _job(job)[4]["compiled"] is False  # compiled already: this one did not
    for kind, engine in (("cached", "fast"), ("cold", "numpy")):  # a fresh process each
        monkeypatch.setattr(fresh_notice, "_seen", set())
        monkeypatch.setattr(fresh_notice, "_said", False)
        state["v"] = kind
        assert _job((*job[:4], engine))[4]["compiled"] is False, (kind, engine)


def test_a_warm_cache_logs_nothing(fresh_notice, monkeypatch, caplog):
    pytest.importorskip("contour_env.engine.compiled")
    monkeypatch.setattr(fresh_notice, "cache_state", lambda kernel: "cached")
    with caplog.at_level(logging.DEBUG, logger="contour_env"):
        env = gym.make("ContourTracking-v0", scenario=short(0.05))
        env.reset(seed=0)
        env.step(np.zeros(2))
    assert _messages(caplog) == []


def _run(code, env, cwd):
    res = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True, text=True, timeout=300, env=env, cwd=cwd,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return res


def test_cache_state_reads_numbas_cache_index(tmp_path):
    """cold before the first call, compiled after it, cached in the next process, cold again
    once the source changes (numba's index is stale)."""
    pytest.importorskip("numba")
    src = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + {}\n"
    (tmp_path / "h9_kernel.py").write_text(src.format(1))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(tmp_path)}
    code = """
        from contour_env.engine.notice import cache_state
        import h9_kernel
        print(cache_state(h9_kernel.f), end=" ")
        h9_kernel.f(1.0)
        print(cache_state(h9_kernel.f))
    """
    assert _run(code, env, tmp_path).stdout.split() == ["cold", "compiled"]
    assert _run(code, env, tmp_path).stdout.split() == ["cached", "compiled"]
    (tmp_path / "h9_kernel.py").write_text(src.format(2) + "\n# changed\n")
    assert _run(code, env, tmp_path).stdout.split() == ["cold", "compiled"]
    assert _run("from contour_env.engine.notice import cache_state\nprint(cache_state(len))",
                env, tmp_path).stdout.split() == ["unknown"]  # fmt: skip


def test_the_compile_line_reaches_a_users_stderr(tmp_path):
    """With logging unconfigured, the one line goes to stderr (Python's last-resort handler)."""
    pytest.importorskip("contour_env.engine.compiled")
    code = """
        import gymnasium as gym, numpy as np
        import contour_env.engine.notice as notice
        notice.cache_state = lambda kernel: "cold"  # as on a fresh install
        from contour_env.model.scenarios import paper_scenario
        env = gym.make("ContourTracking-v0", scenario=paper_scenario().replace(duration_s=0.05))
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(2))
    """
    res = _run(code, dict(os.environ), tmp_path)
    lines = [ln for ln in res.stderr.splitlines() if "compiling the simulator" in ln]
    assert lines == [
        f"contour_env: compiling the simulator, first run only, ~{_estimate()} s "
        f"(numba's cache: {_cache_dir()})"
    ]


def _estimate():
    from contour_env.engine.notice import COMPILE_ESTIMATE_S

    return COMPILE_ESTIMATE_S


def _cache_dir():
    from contour_env.engine import lanes

    return lanes._run_blocks_serial._cache.cache_path


# ---------------------------------------------------------------------------- named things
def test_the_env_takes_the_tuned_controller_by_name():
    params = tuned_params()
    sc = short(0.3)
    env = ContourTrackingEnv(sc, controller="CCCANTSMC-tuned", engine="numpy")
    got = env.config.make_controller().config()
    for k, v in params.items():
        np.testing.assert_array_equal(np.asarray(got[k], float), np.asarray(v, float), err_msg=k)
    # The same episode as CCCANTSMC with the file's gains given explicitly; not the paper's.
    explicit = ContourTrackingEnv(
        sc, controller="CCCANTSMC", controller_kwargs=params, engine="numpy"
    )
    plain = ContourTrackingEnv(sc, engine="numpy")
    zero = lambda i: np.zeros(2)  # noqa: E731
    a, b, c = (episode(e, zero)["info"] for e in (env, explicit, plain))
    np.testing.assert_array_equal([i["q"] for i in a], [i["q"] for i in b])
    assert not np.array_equal([i["q"] for i in a], [i["q"] for i in c])
    # Explicit gains override the file's, key by key.
    over = ContourTrackingEnv(sc, controller="CCCANTSMC-tuned", controller_kwargs={"xi": 50.0})
    cfg = over.config.make_controller().config()
    assert cfg["xi"] == 50.0 and cfg["kp_c"] == params["kp_c"]
    with pytest.raises(ValueError, match="did you mean 'CCCANTSMC-tuned'.*CCCANTSMC-tuned"):
        ContourTrackingEnv(sc, controller="CCCANTSMC-tunde")


def test_simulate_takes_scenario_and_controller_names():
    params = tuned_params()
    sc = get_scenario("tri_loe")
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt, **params)
    by_object = simulate(sc, ctrl, [0, 1]).metrics
    by_name = simulate("tri_loe", "CCCANTSMC-tuned", [0, 1]).metrics
    for k in by_object:
        np.testing.assert_array_equal(by_name[k], by_object[k], err_msg=k)
    with pytest.raises(ValueError, match="unknown scenario 'tri_lo'.*did you mean 'tri_loe'"):
        simulate("tri_lo", "CCCANTSMC")


def test_run_agent_takes_scenario_names_and_returns_a_named_result():
    out = run_agent(ControllerPolicy("CCCANTSMC"), "paper", [0, 1], engine="numpy")
    assert isinstance(out, AgentRun) and out._fields == ("result", "residual_share")
    res, share = out  # unpacks as the tuple it used to be
    assert res is out.result and share is out.residual_share and out.metrics is res.metrics
    assert res.seeds == [0, 1] and share.shape == (2,)
    ref = simulate("paper", "CCCANTSMC", [0, 1]).metrics  # the controller run directly
    for k in ref:
        np.testing.assert_array_equal(res.metrics[k], ref[k], err_msg=k)
    # A Scenario object and its registered name give the same run.
    obj = run_agent(ControllerPolicy("CCCANTSMC"), get_scenario("paper"), [0, 1], engine="numpy")
    np.testing.assert_array_equal(obj.metrics["contour_rms"], res.metrics["contour_rms"])
    with pytest.raises(ValueError, match="unknown scenario 'papper'"):
        run_agent(ControllerPolicy("CCCANTSMC"), "papper", [0])
    for field in AgentRun._fields:
        assert f"{field}:" in AgentRun.__doc__


def test_run_agent_runs_the_tuned_base_by_name():
    params = tuned_params()
    sc = short(0.3)
    res, _ = run_agent(ControllerPolicy("CCCANTSMC-tuned"), sc, [0, 1])
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt, **params)
    ref = simulate(sc, ctrl, [0, 1], engine="auto").metrics
    np.testing.assert_allclose(res.metrics["contour_rms"], ref["contour_rms"], rtol=1e-12)


# ---------------------------------------------------------------------------- out of bounds
@pytest.mark.parametrize("mode", MODES)
def test_out_of_bounds_actions_act_exactly_as_the_bound(mode):
    sc = short(0.1)
    envs = [ContourTrackingEnv(sc, action_mode=mode) for _ in range(2)]
    shape = envs[0].action_space.shape
    rng = np.random.default_rng(1)
    raw = rng.uniform(-5, 5, (200, *shape))
    raw[0] = 5.0  # +5 acts as +1, -5 as -1
    raw[1] = -5.0
    wild = episode(envs[0], lambda i: raw[i])
    bound = episode(envs[1], lambda i: np.clip(raw[i], -1, 1))
    np.testing.assert_array_equal(np.array(wild["obs"]), np.array(bound["obs"]))
    np.testing.assert_array_equal(wild["rew"], bound["rew"])
    for a, b in zip(wild["info"], bound["info"], strict=True):
        np.testing.assert_array_equal(a["q"], b["q"])
        np.testing.assert_array_equal(a.get("torque", 0), b.get("torque", 0))
    assert np.mean(np.abs(raw) > 1) > 0.5  # most actions were out of bounds
    with pytest.raises(ValueError, match="NaN"):
        envs[0].step(np.full(shape, np.nan))


def test_out_of_bounds_actions_are_clipped_in_the_vector_env_and_run_agent():
    sc = short(0.1)
    outs = []
    for a in ([5.0, -7.0], [1.0, -1.0]):
        venv = ContourTrackingVectorEnv(num_envs=2, scenario=sc)
        venv.reset(seed=0)
        outs.append(venv.step(np.tile(a, (2, 1)))[:2])
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])

    class Constant:
        env_kwargs = {"action_mode": "residual"}

        def __init__(self, a):
            self.a = np.asarray(a, np.float32)

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.tile(self.a, (len(obs), 1)), state

    wild, share_w = run_agent(Constant([5.0, -7.0]), sc, [0, 1])
    bound, share_b = run_agent(Constant([1.0, -1.0]), sc, [0, 1])
    np.testing.assert_array_equal(wild.metrics["contour_rms"], bound.metrics["contour_rms"])
    np.testing.assert_array_equal(share_w, share_b)


SEED_MSG = "seeds must be non-negative integers, got {!r}"


@pytest.mark.parametrize(
    "seeds,msg",
    [
        ([1.9], SEED_MSG.format(1.9)),
        ([0, 1.5], SEED_MSG.format(1.5)),
        ([True], SEED_MSG.format(True)),
        (["1"], SEED_MSG.format("1")),
        ([0, -1], SEED_MSG.format(-1)),
        ([np.int64(-2)], SEED_MSG.format(np.int64(-2))),
        (np.array([1.0]), SEED_MSG.format(np.float64(1.0))),
        (5, "seeds must be a sequence of seeds, e.g. [5], got the single seed 5"),
        ("12", "seeds must be a sequence of non-negative integers, e.g. [5], got '12'"),
        (None, "seeds must be a sequence of non-negative integers, e.g. [5], got None"),
        ([], "seeds must hold at least one seed, got []"),
        (range(0), "seeds must hold at least one seed, got range(0, 0)"),
    ],
)
def test_simulate_and_run_agent_refuse_a_seed_that_is_not_a_non_negative_integer(seeds, msg):
    """A float, bool or string seed used to run as ``int(seed)`` (1.9 as seed 1), a bare int
    failed with "'int' object is not iterable" and no seeds with an internal message."""
    for engine in ("numpy", "auto"):
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            simulate(short(0.01), "PID", seeds=seeds, engine=engine)
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        run_agent(ControllerPolicy("PID"), short(0.01), seeds, engine="numpy")


def test_numpy_integer_seeds_and_ranges_give_the_int_seeds_episodes_bit_for_bit():
    ref = simulate(short(0.05), "PID", seeds=[0, 3, 2**40], record=True)
    same = [
        [np.int64(0), np.int32(3), np.uint64(2**40)],
        np.array([0, 3, 2**40]),
        (0, 3, 2**40),
    ]
    for seeds in same:
        res = simulate(short(0.05), "PID", seeds=seeds, record=True)
        assert res.seeds == [0, 3, 2**40] and all(type(s) is int for s in res.seeds)
        for k, v in ref.metrics.items():
            np.testing.assert_array_equal(res.metrics[k], v)
        for k, v in ref.trajectories.items():
            np.testing.assert_array_equal(res.trajectories[k], v)
    a = run_agent(ControllerPolicy("PID"), short(0.05), [1, 2], engine="numpy")
    b = run_agent(ControllerPolicy("PID"), short(0.05), np.arange(1, 3), engine="numpy")
    for k, v in a.result.metrics.items():
        np.testing.assert_array_equal(b.result.metrics[k], v)
    np.testing.assert_array_equal(b.residual_share, a.residual_share)


@pytest.mark.parametrize("record", ["yes", 1, None])
def test_record_is_true_or_false_only(record):
    msg = f"record must be True or False, got {record!r}"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        simulate(short(0.01), "PID", seeds=[0], record=record)
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        run_agent(ControllerPolicy("PID"), short(0.01), [0], record=record)


@pytest.mark.parametrize("agent", [42, None, object()])
def test_run_agent_names_what_it_takes_for_something_that_is_no_agent(agent):
    """``run_agent(42, ...)`` was AttributeError: 'int' object has no attribute 'env_kwargs'."""
    msg = (
        "agent must be an agent path (a folder or a file, str or Path) or an object with "
        f"predict() and an env_kwargs dict, got {agent!r}"
    )
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        run_agent(agent, "paper", [0])


def test_run_agent_refuses_a_policy_without_env_kwargs():
    class Bare:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(2), state

    bare = Bare()
    msg = f"agent {bare!r} has no env_kwargs dict (the env it acts in), got None"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        run_agent(bare, "paper", [0])


@pytest.mark.parametrize(
    "args,kwargs,msg",
    [
        (
            ("bogus",),
            {},
            "unknown controller 'bogus'; valid names: PID, NTSMC, ANTSMC, CCCANTSMC, "
            + ", ".join(named_controllers()),
        ),
        (("PIDD",), {}, "unknown controller 'PIDD' (did you mean 'PID'?); valid names: "),
        (
            ("PID",),
            {"bogus": 1},
            "unknown parameter 'bogus' for PID; expected one of ['kd', 'ki', 'kp']",
        ),
        (("PID",), {"kp": -1}, "kp must be > 0"),
        ((42,), {}, "controller must be a controller name or a Controller, got 42"),
    ],
)
def test_controller_policy_refuses_a_bad_controller_when_it_is_built(args, kwargs, msg):
    """Both used to pass construction and fail inside run_agent (the second as a raw
    TypeError from ``PID.__init__``)."""
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}"):
        ControllerPolicy(*args, **kwargs)
    assert ControllerPolicy("PID-tuned", kp=5000.0).env_kwargs["controller_kwargs"] == {
        "kp": 5000.0
    }


def test_controller_policy_takes_a_controller_instance_as_the_env_does():
    """EnvConfig takes a Controller instance (copied per batch); so does ControllerPolicy, as
    it did before its names were checked when it is built (the transfer probe's base)."""
    from contour_env.control.laws import make_controller
    from contour_env.model.plant import TwoLinkArm

    sc = get_scenario("tri_loe_v2").replace(duration_s=0.2)
    law = make_controller("PID", TwoLinkArm(sc.params), sc.dt)
    by_name = run_agent(ControllerPolicy("PID"), sc, [3])
    by_instance = run_agent(ControllerPolicy(law), sc, [3])
    for k, v in by_name.metrics.items():
        np.testing.assert_array_equal(by_instance.metrics[k], v, err_msg=k)
    with pytest.raises(ValueError, match=r"^controller parameters \['kp'\] apply to a controller"):
        ControllerPolicy(law, kp=1.0)
