"""Agents in the env: the controller policy wrapper, SB3 model files, the leaderboard path."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.control.laws import CONTROLLERS, make_controller
from contour_env.engine import simulate
from contour_env.learn.agents import ControllerPolicy, load_agent_config, run_agent
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_controller_policy_scores_exactly_like_the_controller(name):
    sc = get_scenario("tri_bias").replace(duration_s=0.5)
    res, share = run_agent(ControllerPolicy(name), sc, [3, 4])
    direct = simulate(sc, make_controller(name, TwoLinkArm(sc.params)), [3, 4], engine="auto")
    for k, v in direct.metrics.items():
        np.testing.assert_array_equal(res.metrics[k], v, err_msg=k)
    np.testing.assert_array_equal(share, 0.0)


def test_controller_policy_has_the_sb3_predict_signature():
    pol = ControllerPolicy("PID")
    action, state = pol.predict(
        np.zeros(24, np.float32), state=None, episode_start=None, deterministic=True
    )
    assert action.shape == (2,) and state is None
    action, _ = pol.predict(np.zeros((5, 24), np.float32))
    assert action.shape == (5, 2)


class _Constant:
    """A residual policy that always outputs ``action``."""

    def __init__(self, action, **env_kwargs):
        self.action = np.asarray(action, dtype=float)
        self.env_kwargs = {"action_mode": "residual", **env_kwargs}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tile(self.action, (len(obs), 1)), None


def test_residual_share_counts_the_residual_after_the_dead_zone():
    sc = get_scenario("tri_nominal").replace(duration_s=0.3)
    kw = dict(residual_fraction=0.01, residual_deadzone=0.5)
    inside, share_in = run_agent(_Constant([0.5, -0.4], **kw), sc, [0, 1])
    base, _ = run_agent(ControllerPolicy("CCCANTSMC"), sc, [0, 1])
    np.testing.assert_array_equal(share_in, 0.0)
    np.testing.assert_array_equal(inside.metrics["contour_rms"], base.metrics["contour_rms"])
    # Outside the zone: |u| = (0.75 - 0.5) / 0.5 = 0.5 on both joints, 5 N m of the 10 N m bound.
    res, share = run_agent(_Constant([0.75, -0.75], **kw), sc, [0, 1])
    np.testing.assert_allclose(share * res.metrics["torque_rms"], 5.0, rtol=1e-9)


def test_residual_share_counts_the_capped_bound():
    """residual_max_nm caps the bound the share is counted in: 0.5 x 1000 N m capped at 10 N m
    is the 10 N m bound of residual_fraction 0.01."""
    sc = get_scenario("paper").replace(duration_s=0.3)
    res, share = run_agent(
        _Constant([0.5, -0.5], residual_fraction=0.5, residual_max_nm=10.0), sc, [0]
    )
    ref, share_ref = run_agent(_Constant([0.5, -0.5], residual_fraction=0.01), sc, [0])
    np.testing.assert_array_equal(share, share_ref)
    np.testing.assert_array_equal(res.metrics["contour_rms"], ref.metrics["contour_rms"])
    np.testing.assert_allclose(share * res.metrics["torque_rms"], 5.0, rtol=1e-9)


@pytest.fixture(scope="module")
def sb3_agent(tmp_path_factory):
    from stable_baselines3 import PPO

    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    d = tmp_path_factory.mktemp("agent") / "tiny_ppo"
    d.mkdir()
    kwargs = {"action_mode": "residual", "controller": "CCCANTSMC", "agent_period": 5}
    venv = ContourTrackingSB3VecEnv(2, scenario="tri_nominal", **kwargs)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    model.save(d / "model.zip")
    (d / "config.yaml").write_text(yaml.safe_dump({"algo": "ppo", "env_kwargs": kwargs}))
    return d / "model.zip", model


def test_an_sb3_agents_episode_does_not_depend_on_the_batch_it_runs_in(sb3_agent):
    path, model = sb3_agent
    sc = get_scenario("tri_stuck").replace(duration_s=0.5)
    alone, _ = run_agent(str(path), sc, [3], trust_agent_code=True)
    batch, _ = run_agent(str(path), sc, list(range(12)), trust_agent_code=True)
    for k, v in alone.metrics.items():
        assert v[0] == batch.metrics[k][3], k
    # The row-wise predictor gives the model's own actions, to float32 rounding.
    from contour_env.learn.agents import RowwisePredictor, rowwise

    obs = np.random.default_rng(0).normal(size=(7, *model.observation_space.shape))
    obs = obs.astype(np.float32)
    ours = RowwisePredictor(model).predict(obs)[0]
    np.testing.assert_allclose(ours, model.predict(obs, deterministic=True)[0], atol=1e-6)
    assert RowwisePredictor(model).predict(obs[0])[0].shape == model.action_space.shape
    # Anything that is not an SB3 model keeps its own predict.
    pol = ControllerPolicy("PID")
    assert rowwise(pol) is pol and isinstance(rowwise(model), RowwisePredictor)


def test_sb3_model_file_runs_and_reproduces(sb3_agent):
    path, model = sb3_agent
    sc = get_scenario("tri_loe").replace(duration_s=0.3)
    r1, share = run_agent(str(path), sc, [0, 1], trust_agent_code=True)
    r2, _ = run_agent(str(path), sc, [0, 1], trust_agent_code=True)
    np.testing.assert_array_equal(r1.metrics["contour_rms"], r2.metrics["contour_rms"])
    assert np.all(np.isfinite(share)) and np.all(share >= 0)
    # The same policy object gives the same numbers as its file.
    model.env_kwargs = load_agent_config(str(path), trust_agent_code=True)["env_kwargs"]
    r3, _ = run_agent(model, sc, [0, 1])
    np.testing.assert_allclose(r3.metrics["contour_rms"], r1.metrics["contour_rms"], rtol=1e-6)


def test_mismatched_spaces_one_line(sb3_agent, tmp_path):
    path, _ = sb3_agent
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "model.zip").write_bytes(Path(path).read_bytes())
    (bad / "config.yaml").write_text(
        yaml.safe_dump(
            {"algo": "ppo", "env_kwargs": {"obs_features": ["joint_error", "joint_state"]}}
        )
    )
    with pytest.raises(
        ValueError,
        match=r"expects observations of shape \(24,\), the env "
        r"gives \(8,\)",
    ):
        run_agent(str(bad / "model.zip"), get_scenario("tri_loe"), [0], trust_agent_code=True)


@pytest.mark.parametrize(
    "spec,pattern",
    [
        ("nowhere.zip", "does not exist"),
        ("contour_env.learn.agents:NOPE", "cannot import it"),
        ("contour_env.model.plant:DEFAULT_PARAMS", "has no predict"),
    ],
)
def test_bad_agent_specs(spec, pattern):
    with pytest.raises(ValueError, match=pattern):
        load_agent_config(spec, trust_agent_code=True)


def test_leaderboard_scores_agents_with_do_no_harm(sb3_agent, tmp_path):
    path, _ = sb3_agent
    out = tmp_path / "lb"
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "eval" / "leaderboard.py"),
            "--quiet",
            "--no-plots",
            "--methods",
            "CCCANTSMC,tiny_ppo,CCCANTSMC-policy",
            "--suite",
            "v1",
            "--scenarios",
            "tri_bias",
            "--seeds",
            "2",
            "--agent",
            str(path),
            "--agent",
            "contour_env.learn.agents:CCCANTSMC_POLICY",
            "--agent",  # the same model again: scored under a second name
            str(path),
            "--trust-agent-code",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "leaderboard.json").read_text())
    raw = doc["raw"]
    # The wrapped controller scores exactly as the controller.
    assert (
        raw["CCCANTSMC-policy"]["tri_bias"]["contour_rms"]
        == raw["CCCANTSMC"]["tri_bias"]["contour_rms"]
    )
    # --agent files are scored whether or not --methods names them.
    twin = "tiny_ppo_model"
    assert twin in raw
    assert raw[twin]["tri_bias"]["contour_rms"] == raw["tiny_ppo"]["tri_bias"]["contour_rms"]
    agg = {(a["method"], a["group"]): a for a in doc["summary"]["aggregate"]}
    assert agg[("tiny_ppo", "all")]["harm_scenarios"] is not None
    assert agg[("CCCANTSMC-policy", "all")]["harm_scenarios"] == []
    assert agg[("tiny_ppo", "all")]["residual_share"] is not None
    # Per scenario the check reads agent / base with a paired bootstrap interval.
    row = next(
        r
        for r in doc["summary"]["per_scenario"]
        if r["method"] == "tiny_ppo" and r["scenario"] == "tri_bias"
    )
    ratio = np.mean(raw["tiny_ppo"]["tri_bias"]["contour_rms"]) / np.mean(
        raw["CCCANTSMC"]["tri_bias"]["contour_rms"]
    )
    assert row["vs_base"] == pytest.approx(ratio, rel=1e-12)
    assert row["vs_base_lo"] <= row["vs_base"] <= row["vs_base_hi"]
    assert row["harm"] == (ratio > 1.05)
    md = (out / "leaderboard.md").read_text()
    assert "## Do-no-harm: contour RMS / the base controller's" in md
    assert f"{ratio:.3f} [{row['vs_base_lo']:.3f}, {row['vs_base_hi']:.3f}]" in md
    assert "vs_base_lo" in (out / "leaderboard.csv").read_text().splitlines()[0]


SHIPPED = sorted((ROOT / "agents").glob("*/model.zip"))


@pytest.mark.parametrize("model", SHIPPED, ids=lambda p: p.parent.name)
def test_shipped_agent_was_trained_within_the_rules_and_runs(model):
    from contour_env.model.scenarios import scenarios_in_split

    cfg = yaml.safe_load((model.parent / "config.yaml").read_text())
    train = set(scenarios_in_split("train", suite=cfg.get("suite_version", 1)))
    assert cfg["train_scenarios"] and {s["name"] for s in cfg["train_scenarios"]} <= train
    assert 0 < cfg["wall_time_s"] <= 30 * 60  # the training budget, recorded by train.py
    assert model.stat().st_size < 1_000_000  # small enough to commit
    sc = get_scenario("tri_nominal").replace(name="tri_short", duration_s=0.05)
    res, share = run_agent(str(model.parent), sc, [0, 1])  # the safe format, by default
    assert np.all(np.isfinite(res.metrics["contour_rms"]))
    assert res.metrics["contour_rms"].shape == (2,)


def test_v01_module_paths_in_agent_specs_still_load():
    """v0.2 moved the flat modules into subpackages; a v0.1 spec resolves to the same object."""
    from contour_env.learn import agents

    old = load_agent_config("contour_env.agents:CCCANTSMC_POLICY", trust_agent_code=True)
    new = load_agent_config("contour_env.learn.agents:CCCANTSMC_POLICY", trust_agent_code=True)
    assert old["object"] is new["object"] is agents.CCCANTSMC_POLICY
