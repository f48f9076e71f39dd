"""The training mix's fused step (contour_env.envs.mix_step) gives the per-scenario path's steps.

Two ``ScenarioMixVecEnv`` with the same seeds, one stepping every scenario in one compiled call
(``fused=True``, the default) and one stepping the scenarios one by one (``fused=False``, the
path ``tests/test_fast_step.py`` checks against the numpy engine), get the same actions; every
observation, reward, done and info (terminal observations, episode metrics) must be equal bit
for bit: the fused call runs the same compiled functions on the same arrays. The episodes are
short, end by truncation and by early termination (which splits a scenario's envs over
several simulators), cross the sensor's noise chunk (``tri_noise_v2``) and restart, so every
way out of the fused call is taken too; the counters prove the fused call did the work.
"""

import numpy as np
import pytest

pytest.importorskip("numba")
pytest.importorskip("stable_baselines3")

from contour_env.envs import mix_step  # noqa: E402
from contour_env.learn.vec import ScenarioMixVecEnv, engines_for  # noqa: E402
from contour_env.model.scenarios import get_scenario  # noqa: E402

NAMES = ("tri_loe_v2", "tri_noise_v2", "circle_bias_v2", "square_loe_v2")


def _mixes(n_envs, duration_s=0.25, threads=1, names=NAMES, **env_kwargs):
    scenarios = [get_scenario(s).replace(duration_s=duration_s) for s in names]
    engines = engines_for(list(names), env_kwargs, "auto")
    out = []
    for fused in (True, False):
        mix = ScenarioMixVecEnv(
            scenarios, n_envs, env_kwargs, engines, fused=fused, fused_threads=threads
        )
        mix.seed(7)
        out.append((mix, mix.reset()))
    return out


def _same(x, y, where):
    if isinstance(x, dict):
        assert isinstance(y, dict) and x.keys() == y.keys(), (where, x.keys(), y.keys())
        for k in x:
            _same(x[k], y[k], f"{where}/{k}")
    elif isinstance(x, tuple):
        assert isinstance(y, tuple) and len(x) == len(y), (where, x, y)
        for k, (a, b) in enumerate(zip(x, y, strict=True)):
            _same(a, b, f"{where}[{k}]")
    elif isinstance(x, np.ndarray):
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), where
    else:
        assert x == y or (x != x and y != y), (where, x, y)


def _run(n_envs, steps, act_scale=1.3, threads=1, names=NAMES, **env_kwargs):
    """Step both mixes side by side; returns the fused one and the dones seen."""
    (fused, o1), (plain, o2) = _mixes(n_envs, threads=threads, names=names, **env_kwargs)
    assert plain.mix_step is None and fused.mix_step is not None
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    dones = terminated = 0
    for t in range(steps):
        a = rng.uniform(-act_scale, act_scale, (n_envs, *fused.action_space.shape))
        a = a.astype(np.float32)
        res = []
        for mix in (fused, plain):
            mix.step_async(a)
            res.append(mix.step_wait())
        (ob1, r1, d1, i1), (ob2, r2, d2, i2) = res
        assert ob1.dtype == ob2.dtype == np.float32 and r1.dtype == r2.dtype == np.float32
        assert np.array_equal(ob1, ob2), f"step {t}: observations differ"
        assert np.array_equal(r1, r2), f"step {t}: rewards differ"
        assert np.array_equal(d1, d2), f"step {t}: dones differ"
        for j, (x, y) in enumerate(zip(i1, i2, strict=True)):
            _same(x, y, f"step {t} env {j}")
        dones += int(d1.sum())
        terminated += sum(
            bool(d and not i.get("TimeLimit.truncated")) for d, i in zip(d1, i1, strict=True)
        )
    return fused, dones, terminated


def test_fused_mix_equals_the_per_scenario_path_through_ends_splits_and_refills():
    # max_contour_error_m: some episodes end early, so a scenario's envs run on several
    # simulators; obs_history and a dead zone: the history push and residual_action in the
    # fused call.
    mix, dones, terminated = _run(
        12, 130, max_contour_error_m=0.004, obs_history=3, residual_deadzone=0.2
    )
    m = mix.mix_step
    assert terminated > 0 and dones > terminated  # early ends and truncations (50 steps)
    assert max(len(sub._core._cohorts) for sub in mix.subs) > 1  # a split scenario
    assert m.slow_steps > 0  # first steps after the resets, the noise refills
    assert m.fused_steps > 4 * 0.8 * 130  # the fused call took most of the work


def test_a_cohort_keeps_its_place_in_the_typed_lists(monkeypatch):
    # The typed lists are written (a compiled call of about 20 us, 0.5 ms at its first call in
    # a process) only for a cohort's new or rebuilt entry: not when another scenario takes the
    # per-scenario way for a step (a noise refill of tri_noise_v2, second of the four), which
    # once moved every later cohort to a new place and back the step after.
    writes, builds, live = [], [], []
    put, append = mix_step._put, mix_step._append
    build, step = mix_step.MixStep._build, mix_step.MixStep.step
    monkeypatch.setattr(mix_step, "_put", lambda *a: (writes.append(a[3]), put(*a))[1])
    monkeypatch.setattr(mix_step, "_append", lambda *a: (writes.append(-1), append(*a))[1])

    def counted(self, s, c):
        builds.append(s)
        return build(self, s, c)

    def stepped(self, *args):
        live.append(self.cohorts)
        return step(self, *args)

    monkeypatch.setattr(mix_step.MixStep, "_build", counted)
    monkeypatch.setattr(mix_step.MixStep, "step", stepped)
    mix, dones, terminated = _run(8, 130, max_contour_error_m=0.004)
    m = mix.mix_step
    assert terminated > 0 and m.slow_steps > 0  # splits, refills and restarts
    assert 0 < len(writes) <= len(builds), (len(writes), len(builds))
    # a cohort gone frees its place: no more places than cohorts were ever live at once
    assert len(m._at) <= max(live) < len(builds), (len(m._at), max(live), len(builds))


def test_fused_mix_equals_the_per_scenario_path_in_torque_mode_on_two_threads():
    mix, dones, _ = _run(8, 60, action_mode="torque", act_scale=0.3, threads=2)
    assert dones > 0 and mix.mix_step.fused_steps > 4 * 0.8 * 60


def test_fused_mix_takes_a_lissajous_contour():
    """The ellipse's distance (the kernels' table search) in the fused call, beside a polyline:
    the same steps as the per-scenario path, through the episodes' ends."""
    mix, dones, _ = _run(4, 60, names=("tri_loe_v2", "ellipse_paperfault_v2"))
    assert dones > 0 and mix.mix_step.fused_steps >= 0.8 * 2 * 60


def test_gains_mode_takes_the_per_scenario_path():
    mix, _, _ = _run(4, 6, action_mode="gains")
    assert mix.mix_step.fused_steps == 0 and mix.mix_step.slow_steps == 4 * 6


def test_bad_actions_fail_in_one_line():
    (mix, _), _ = _mixes(4)
    mix.step_async(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"action must have shape \(4, 2\), got \(3, 2\)"):
        mix.step_wait()
    with pytest.raises(RuntimeError, match="step_async"):
        mix.step_wait()


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_bad_fused_threads_fail_in_one_line(threads):
    with pytest.raises(ValueError, match=r"fused_threads must be an integer >= 1, got "):
        _mixes(4, threads=threads)


# ----------------------------------------------------------------------- the single env
def _env_pair(name, duration_s=0.25, **env_kwargs):
    """Two single envs on the same seeds: one on the fused call (envs.mix_step.OneStep, the
    default), one with it switched off (FastStep.step_raw)."""
    from contour_env.envs.env import ContourTrackingEnv
    from contour_env.envs.mix_step import OneStep

    sc = get_scenario(name).replace(duration_s=duration_s)
    fused, plain = (ContourTrackingEnv(sc, **env_kwargs) for _ in range(2))
    plain._core._one = OneStep(plain._core, plain.action_space.shape[0])
    plain._core._one.eligible = False
    return fused, plain


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("tri_loe_v2", dict(max_contour_error_m=0.004, residual_deadzone=0.2)),
        ("tri_noise_v2", {}),  # crosses the sensor's noise chunk
        ("circle_bias_v2", dict(action_mode="torque")),
        ("ellipse_paperfault_v2", dict(max_contour_error_m=0.003)),
    ],
)
def test_single_env_fused_step_equals_step_raw_through_episode_ends(name, kwargs):
    fused, plain = _env_pair(name, **kwargs)
    rng = np.random.default_rng(3)
    o1, i1 = fused.reset(seed=11)
    o2, i2 = plain.reset(seed=11)
    assert np.array_equal(o1, o2)
    steps = ends = terminated = 0
    while ends < 3:
        a = rng.uniform(-1.3, 1.3, fused.action_space.shape).astype(np.float32)
        r1, r2 = fused.step(a), plain.step(a)
        _same(r1, r2, f"step {steps}")
        steps += 1
        if r1[2] or r1[3]:
            ends += 1
            terminated += bool(r1[2])
            _same(fused.reset(), plain.reset(), f"reset after step {steps}")
    assert plain._core._one.fused_steps == 0
    # every step but each episode's first (and a noise refill's) took the fused call, after
    # its first through the compiled function itself (not numba's dispatcher)
    assert fused._core._one.fused_steps >= 0.8 * steps
    call = fused._core._one._call
    assert call is not None and call is not mix_step._mix_run
    if "max_contour_error_m" in kwargs:
        assert terminated > 0


def test_single_env_gains_mode_takes_step_raw():
    fused, plain = _env_pair("tri_loe_v2", action_mode="gains")
    fused.reset(seed=0)
    for _ in range(5):
        fused.step(np.zeros(fused.action_space.shape, np.float32))
    assert fused._core._one is not None and fused._core._one.fused_steps == 0


def test_a_stepped_single_env_copies_and_pickles():
    """The fused call's typed lists stay out of a copy; the copy builds its own and steps
    as the original does."""
    import copy
    import pickle

    from contour_env.envs.env import ContourTrackingEnv

    env = ContourTrackingEnv(get_scenario("tri_loe_v2").replace(duration_s=0.25))
    env.reset(seed=5)
    a = np.array([0.3, -0.2], np.float32)
    for _ in range(4):
        env.step(a)
    assert env._core._one.fused_steps > 0
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    for _ in range(20):
        r = env.step(a)
        for c in copies:
            _same(c.step(a), r, "copy")
    assert all(c._core._one.fused_steps >= 19 for c in copies)
    # A copy finds its own compiled function (the original's is not pickled)
    assert all(c._core._one._call is not None for c in copies)
    assert pickle.loads(pickle.dumps(env._core._one))._call is None
