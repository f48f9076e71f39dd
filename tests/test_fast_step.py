"""The env's fast step (contour_env.envs.fast_step) gives the numpy path's episodes.

Whole episodes on v2 scenarios with sensing delay, an encoder grid and its filtered velocity
(tri_loe_v2), sensor noise crossing the noise chunk (tri_noise_v2), a circle with a bias fault
(circle_bias_v2), a square with a loss of effectiveness (square_loe_v2) and a Lissajous ellipse
with the paper's fault (ellipse_paperfault_v2: its distance from the table the kernels search,
engine.lissajous), in all three
action modes, observing measured and true states: every observation, reward, termination,
info entry and the episode metrics agree with ``engine="numpy"`` to the tolerances the engines
agree to elsewhere (tests/test_env.py: observations 1e-9, rewards 1e-9). The single env, the
vector env (autoreset NEXT_STEP) and the SB3 VecEnv (reset in the step) over several episodes
with early terminations.
"""

import numpy as np
import pytest

pytest.importorskip("numba")

from contour_env.envs.env import ContourTrackingEnv  # noqa: E402
from contour_env.envs.fast_step import KNOWN_FEATURES  # noqa: E402
from contour_env.envs.vector import ContourTrackingVectorEnv  # noqa: E402
from contour_env.model.scenarios import get_scenario  # noqa: E402

SCENARIOS = (
    "tri_loe_v2",
    "tri_noise_v2",
    "circle_bias_v2",
    "square_loe_v2",
    "ellipse_paperfault_v2",
)
MODES = ("residual", "torque", "gains")
_CTRL_FEATURES = ("base_torque", "sliding", "k_hat", "saturation")


def _scenario(name, duration_s=0.3):
    return get_scenario(name).replace(duration_s=duration_s)


def _features(mode):
    """Every feature group the fast step computes (those the mode allows)."""
    from contour_env.envs.config import OBS_FEATURES

    feats = [f for f in KNOWN_FEATURES if f in OBS_FEATURES]
    return [f for f in feats if mode != "torque" or f not in _CTRL_FEATURES]


def _kwargs(mode, observe, **extra):
    # Every reward term weighted, the chattering and squared contour terms included.
    w = {"residual": 0.3, "chattering": 0.7, "contour_sq": 0.2}
    return dict(
        action_mode=mode, observe=observe, obs_features=_features(mode), reward_weights=w, **extra
    )


def _episode(env, seed, act_seed, scale=1.0):
    rng = np.random.default_rng(act_seed)
    obs, info = env.reset(seed=seed)
    steps = [(obs, 0.0, False, False, info)]
    while True:
        a = scale * rng.uniform(-1, 1, env.action_space.shape)
        obs, r, te, tr, info = env.step(a)
        steps.append((obs, r, te, tr, info))
        if te or tr:
            return steps


def _close(a, b, key, rtol=1e-9, atol=1e-9):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol, atol, err_msg=key)


def _same_info(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        if k == "reward_terms" or k == "episode_metrics":
            assert set(a[k]) == set(b[k])
            for kk in a[k]:
                _close(a[k][kk], b[k][kk], f"{k}[{kk}]")
        elif k in ("termination_reason", "episode_seed"):
            assert a[k] == b[k], k
        else:
            _close(a[k], b[k], k, rtol=0, atol=1e-9)


def _same_steps(fast, ref) -> None:
    assert len(fast) == len(ref)
    for (o, r, te, tr, i), (o2, r2, te2, tr2, i2) in zip(fast, ref, strict=True):
        _close(o, o2, "obs", rtol=0)
        _close(r, r2, "reward")
        assert (te, tr) == (te2, tr2)
        _same_info(i, i2)


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("observe", ["measured", "true"])
def test_fast_step_gives_the_numpy_episode(name, mode, observe):
    runs = []
    for engine in ("fast", "numpy"):
        env = ContourTrackingEnv(_scenario(name), engine=engine, **_kwargs(mode, observe))
        runs.append(_episode(env, seed=3, act_seed=1))
        if engine == "fast":
            env.reset(seed=0)
            assert env.unwrapped._core._cohorts[0].fast is not None  # the fast step ran
    _same_steps(*runs)
    assert runs[0][-1][3]  # a whole episode, to its truncation
    assert "episode_metrics" in runs[0][-1][4]


@pytest.mark.parametrize(
    "mode, extra",
    [("torque", {}), ("residual", {"residual_fraction": 0.5, "max_contour_error_m": 2e-4})],
)
def test_fast_step_terminates_as_the_numpy_path(mode, extra):
    """Full torque drives the arm out; a large residual leaves a tight contour tube: the same
    step and reason on both paths."""
    kw = _kwargs(mode, "measured", **extra)
    runs = []
    for engine in ("fast", "numpy"):
        env = ContourTrackingEnv(_scenario("tri_loe_v2", 1.0), engine=engine, **kw)
        obs, info = env.reset(seed=5)
        steps = [(obs, 0.0, False, False, info)]
        while not (steps[-1][2] or steps[-1][3]):
            steps.append(env.step(np.ones(2)))
        runs.append(steps)
    _same_steps(*runs)
    last = runs[0][-1]
    assert last[2] and last[4]["termination_reason"] is not None
    assert all(s[4]["termination_reason"] is None for s in runs[0][:-1])
    assert last[4]["reward_terms"]["termination"] > 0


def _vector_run(engine, n, steps, mode="torque"):
    env = ContourTrackingVectorEnv(
        num_envs=n, scenario=_scenario("tri_noise_v2", 0.1), engine=engine, action_mode=mode
    )
    rng = np.random.default_rng(4)
    out = [env.reset(seed=7)]
    for i in range(steps):
        a = rng.uniform(-1, 1, (n, 2)) * (1.0 if i % 7 else 0.2)
        a[0] = 1.0  # env 0 saturates and fails early, again and again
        out.append(env.step(a))
    return out


def test_vector_env_fast_step_equals_numpy_through_autoresets():
    fast, ref = _vector_run("fast", 4, 50), _vector_run("numpy", 4, 50)
    ends = 0
    for a, b in zip(fast[1:], ref[1:], strict=True):
        _close(a[0], b[0], "obs", rtol=0)
        _close(a[1], b[1], "reward")
        np.testing.assert_array_equal(a[2], b[2])
        np.testing.assert_array_equal(a[3], b[3])
        ends += int(np.sum(a[2] | a[3]))
        ia, ib = a[4], b[4]
        assert set(ia) == set(ib)
        for k in ia:
            if k.startswith("_") or k == "episode_seed":
                continue
            if isinstance(ia[k], dict):
                for kk in ia[k]:
                    if not kk.startswith("_"):
                        _close(ia[k][kk], ib[k][kk], f"{k}[{kk}]")
            elif ia[k].dtype == object:
                assert list(ia[k]) == list(ib[k]), k
            else:
                _close(ia[k], ib[k], k, rtol=0)
    assert ends >= 3  # several episodes ended (terminations and truncations)


@pytest.mark.parametrize("infos", ["step", "episode"])
def test_sb3_vecenv_fast_step_equals_numpy_through_autoresets(infos):
    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    def run(engine):
        venv = ContourTrackingSB3VecEnv(
            3, scenario=_scenario("tri_loe_v2", 0.1), engine=engine, action_mode="torque",
            infos=infos,
        )  # fmt: skip
        venv.seed(11)
        rng = np.random.default_rng(5)
        out = [venv.reset()]
        for _ in range(45):
            a = rng.uniform(-1, 1, (3, 2))
            a[1] = 1.0
            venv.step_async(a)
            out.append(venv.step_wait())
        return out

    fast, ref = run("fast"), run("numpy")
    _close(fast[0], ref[0], "obs", rtol=0)
    done_steps = 0
    for (o, r, d, inf), (o2, r2, d2, inf2) in zip(fast[1:], ref[1:], strict=True):
        _close(o, o2, "obs", rtol=0)
        _close(r, r2, "reward", rtol=1e-6, atol=1e-6)  # float32 rewards
        np.testing.assert_array_equal(d, d2)
        for i in range(3):
            assert set(inf[i]) == set(inf2[i])
            if infos == "episode" and not d[i]:
                assert inf[i] == {}
            if d[i]:
                done_steps += 1
                _close(inf[i]["terminal_observation"], inf2[i]["terminal_observation"], "term")
                assert inf[i]["TimeLimit.truncated"] == inf2[i]["TimeLimit.truncated"]
                assert inf[i]["termination_reason"] == inf2[i]["termination_reason"]
                for k, v in inf[i]["episode_metrics"].items():
                    _close(v, inf2[i]["episode_metrics"][k], k)
    assert done_steps >= 4


def test_sb3_vecenv_infos_must_be_step_or_episode():
    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    with pytest.raises(ValueError, match="infos must be one of 'step', 'episode', got 'all'"):
        ContourTrackingSB3VecEnv(2, infos="all")


def test_engines_without_the_fast_step_keep_the_numpy_observation():
    """The numpy engine, the v0.1 engine and the scalar kernel step without FastStep."""
    for engine in ("numpy", "v0.1"):
        env = ContourTrackingEnv(_scenario("tri_loe_v2"), engine=engine)
        env.reset(seed=0)
        assert env.unwrapped._core._cohorts[0].fast is None


@pytest.mark.parametrize("name", ["tri_noise_v2", "tri_loe_v2"])
def test_advance_sums_is_advance_with_the_rewards_sums(name):
    """FastBatchSim.advance_sums runs the ticks advance runs (bit for bit: state, metrics,
    controller once synced) and its sums are those of the ticks' own signals: |eps| and
    |e1| + |e2| after ticks 1..n-1, tau_j^2 of every tick (across a noise-chunk refill)."""
    from contour_env.control.laws import make_controller
    from contour_env.engine.compiled import FastBatchSim
    from contour_env.model.plant import TwoLinkArm

    sc = get_scenario(name)

    def sim():
        s = FastBatchSim(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt))
        s.reset([1, 2, 3])
        return s

    a, b = sim(), sim()
    r = np.random.default_rng(0).uniform(-20, 20, (3, 2))
    for step in range(60):  # 300 ticks: past the 256-tick noise chunk
        sums = np.zeros((3, 4))
        a.advance_sums(5, 1, r, sums)
        want = np.zeros((3, 4))
        for j in range(5):
            last = b.tick(residual=r)
            if j > 0:
                want[:, 0] += np.abs(last["eps"])
                want[:, 1] += np.abs(last["e"][:, 0]) + np.abs(last["e"][:, 1])
            want[:, 2:] += last["tau"] ** 2
        np.testing.assert_allclose(sums, want, rtol=1e-14, atol=0, err_msg=f"step {step}")
        np.testing.assert_array_equal(a._X, b._X)
    a.sync_controller()
    np.testing.assert_array_equal(a.controller.k_hat, b.controller.k_hat)
    for k, v in a.result().metrics.items():
        np.testing.assert_array_equal(v, b.result().metrics[k], err_msg=k)
    np.testing.assert_array_equal(a.last["tau"], b.last["tau"])
