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
