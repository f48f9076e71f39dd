"""The observation history (``obs_history``, envs.history) and the ``saturation`` feature."""

from __future__ import annotations

import numpy as np
import pytest

from contour_env.envs.config import make_config, make_spaces
from contour_env.envs.env import ContourTrackingEnv
from contour_env.envs.history import ObsHistory, history_labels
from contour_env.envs.vector import ContourTrackingVectorEnv

SCENARIO = "tri_nominal_v2"  # v2 train split: a torque limit, lag, delay, quantised encoders


def test_frames_are_stacked_oldest_first_and_a_reset_repeats_the_first():
    h = ObsHistory(n=3, frame_dim=2, k=3)
    first = np.array([[1.0, 10.0], [2.0, 20.0]])
    out = h.reset([0, 2], first)
    np.testing.assert_array_equal(out, np.tile(first, 3))  # every frame the first obs
    a = np.array([[3.0, 30.0], [4.0, 40.0]])
    b = np.array([[5.0, 50.0], [6.0, 60.0]])
    h.push([0, 2], a)
    out = h.push([0, 2], b)
    np.testing.assert_array_equal(out[0], [1, 10, 3, 30, 5, 50])  # oldest .. newest
    np.testing.assert_array_equal(out[1], [2, 20, 4, 40, 6, 60])
    out = h.push([2], np.array([[7.0, 70.0]]))  # one slot only: the other keeps its frames
    np.testing.assert_array_equal(out[0], [4, 40, 6, 60, 7, 70])
    out = h.reset([2], np.array([[9.0, 90.0]]))  # a new episode forgets the old one
    np.testing.assert_array_equal(out[0], [9, 90] * 3)
    np.testing.assert_array_equal(h.push([0], np.array([[8.0, 80.0]]))[0], [3, 30, 5, 50, 8, 80])


def test_history_labels_name_each_frame_by_its_age():
    assert history_labels(["a", "b"], 3) == ["a@t-2", "b@t-2", "a@t-1", "b@t-1", "a", "b"]


def test_stacked_env_observation_is_the_last_k_plain_observations():
    """The same episode with and without history: the stacked observation at step t is the
    plain observations of steps t-2, t-1, t (the first one repeated before the start)."""
    k = 3
    plain = ContourTrackingEnv(SCENARIO, controller="CCCANTSMC-tuned")
    stacked = ContourTrackingEnv(SCENARIO, controller="CCCANTSMC-tuned", obs_history=k)
    d = plain.observation_space.shape[0]
    assert stacked.observation_space.shape == (k * d,)
    assert stacked.observation_space == make_spaces(stacked.config)[0]
    o, _ = plain.reset(seed=3)
    s, _ = stacked.reset(seed=3)
    seen = [o] * k
    np.testing.assert_array_equal(s, np.concatenate(seen))
    rng = np.random.default_rng(0)
    for _ in range(6):
        a = rng.uniform(-1, 1, size=2).astype(np.float32)
        o, r1, *_ = plain.step(a)
        s, r2, *_ = stacked.step(a)
        seen = seen[1:] + [o]
        assert r1 == r2
        assert stacked.observation_space.contains(s)
        np.testing.assert_array_equal(s, np.concatenate(seen))
        assert not np.array_equal(seen[-1], seen[-2])  # the frames differ: order is tested


def test_vector_env_slots_keep_their_own_history_across_autoreset():
    k = 2
    env = ContourTrackingVectorEnv(
        2,
        scenario=SCENARIO,
        obs_history=k,
        max_contour_error_m=1e-9,  # ends at the first step
    )
    obs, _ = env.reset(seed=0)
    d = env.single_observation_space.shape[0] // k
    assert obs.shape == (2, k * d)
    np.testing.assert_array_equal(obs[:, :d], obs[:, d:])
    obs, _, term, _, _ = env.step(np.zeros((2, 2)))
    assert np.all(term)
    obs, *_ = env.step(np.zeros((2, 2)))  # the autoreset step: a fresh episode per slot
    np.testing.assert_array_equal(obs[:, :d], obs[:, d:])


@pytest.mark.parametrize("value", [0, -1, 65, 2.5, "4", True])
def test_bad_obs_history_is_one_line_naming_it(value):
    with pytest.raises(ValueError) as err:
        make_config(scenario=SCENARIO, obs_history=value)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg == f"obs_history must be an integer in [1, 64], got {value!r}"


def test_saturation_flags_the_base_torque_at_the_limit():
    """saturation = |base torque| >= the limit, the base_torque feature being the base
    torque over the limit; the saturated v2 scenario reaches it."""
    env = ContourTrackingEnv(
        "tri_saturation_v2", controller="CCCANTSMC-tuned", obs_features=[
            "joint_error", "base_torque", "saturation"
        ]
    )  # fmt: skip
    obs, _ = env.reset(seed=0)
    sat, tau = env.obs_index["saturation"], env.obs_index["base_torque"]
    assert env.obs_labels[sat] == ["sat1", "sat2"]
    np.testing.assert_array_equal(obs[sat], 0.0)  # nothing has been applied yet
    flags = []
    for _ in range(200):
        obs, *_ = env.step(np.zeros(2))
        np.testing.assert_array_equal(obs[sat], (np.abs(obs[tau]) >= 1.0).astype(np.float32))
        flags.append(obs[sat])
    flags = np.array(flags)
    assert set(np.unique(flags)) <= {0.0, 1.0}
    assert flags.any(), "the base never saturated on tri_saturation_v2"


def test_saturation_needs_the_base_controller():
    with pytest.raises(ValueError, match="'saturation' observes the base controller"):
        make_config(scenario=SCENARIO, action_mode="torque", obs_features=["saturation"])


def test_run_agent_gives_a_history_agent_its_stacked_observation():
    """Evaluation (run_agent, which drives BatchCore directly) stacks as training does."""
    from gymnasium import spaces

    from contour_env.learn.agents import run_agent

    class Recorder:
        env_kwargs = {"controller": "CCCANTSMC-tuned", "obs_history": 4}
        name = "recorder"

        def __init__(self, shape):
            self.observation_space = spaces.Box(-10, 10, shape=shape, dtype=np.float32)
            self.action_space = spaces.Box(-1, 1, shape=(2,), dtype=np.float32)
            self.seen = []

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            self.seen.append(np.array(obs))
            return np.zeros((len(obs), 2), np.float32), state

    d = ContourTrackingEnv(SCENARIO).observation_space.shape[0]
    rec = Recorder((4 * d,))
    run_agent(rec, SCENARIO, [0, 1])
    first = rec.seen[0]
    assert first.shape == (2, 4 * d)
    np.testing.assert_array_equal(first[:, :d], first[:, 3 * d :])
    for t in range(1, 4):  # the newest frame moves back one place per step
        np.testing.assert_array_equal(
            rec.seen[t][:, 3 * d - d : 3 * d], rec.seen[t - 1][:, 3 * d :]
        )
    with pytest.raises(ValueError, match="expects observations of shape"):
        run_agent(Recorder((d,)), SCENARIO, [0])
