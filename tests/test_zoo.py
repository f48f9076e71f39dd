"""An rl-baselines3-zoo run folder scores directly (trusted) or converts to the safe format.

The fake run is what ``python -m rl_zoo3.train --algo ppo --env ContourTracking-v0`` writes:
``<env>.zip`` in the run folder, ``args.yml`` and ``config.yml`` (``yaml.dump`` of OrderedDicts,
as the zoo's ExpManager._save_config does) and ``vecnormalize.pkl`` in ``<env>/``.
"""

import shutil
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.learn.agents import (
    UntrustedAgentError,
    agent_files,
    load_agent_config,
    run_agent,
)
from contour_env.learn.zoo import find_zoo_run, load_zoo_yaml
from contour_env.model.scenarios import paper_scenario

pytest.importorskip("stable_baselines3")
REPO = Path(__file__).resolve().parents[1]
ENV_ID = "ContourTracking-v0"
ENV_KWARGS = {"scenario": "paper", "action_mode": "residual", "agent_period": 10}


def short():
    return paper_scenario().replace(name="paper_short", duration_s=0.2)


def _dump(path: Path, data: dict) -> None:
    """As the zoo writes its files: yaml.dump (not safe_dump) of an OrderedDict, sorted."""
    path.write_text(yaml.dump(OrderedDict(sorted(data.items()))))


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory) -> Path:
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = tmp_path_factory.mktemp("logs") / "ppo" / f"{ENV_ID}_1"
    params = run / ENV_ID
    params.mkdir(parents=True)
    venv = VecNormalize(
        DummyVecEnv([lambda: gym.make(ENV_ID, **ENV_KWARGS)]), norm_obs=True, norm_reward=False
    )
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(32)
    model.save(run / ENV_ID)  # SB3 adds .zip
    venv.save(params / "vecnormalize.pkl")
    hyper = {"n_timesteps": 32, "policy": "MlpPolicy", "n_steps": 16, "batch_size": 16,
             "n_epochs": 1, "normalize": "{'norm_obs': True, 'norm_reward': False}"}  # fmt: skip
    args = {"algo": "ppo", "env": ENV_ID, "env_kwargs": dict(ENV_KWARGS), "seed": 0,
            "gym_packages": ["contour_env"], "n_timesteps": -1, "hyperparams": None,
            "log_folder": "logs", "trained_agent": "", "eval_freq": -1}  # fmt: skip
    _dump(params / "config.yml", hyper)
    _dump(params / "args.yml", args)
    return run


def test_the_zoo_files_are_read_safely(zoo_run, tmp_path):
    params = zoo_run / ENV_ID
    text = (params / "args.yml").read_text()
    assert "!!python/object/apply:collections.OrderedDict" in text  # the zoo's tag, kept
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load(text)  # why a plain safe_load is not enough
    assert load_zoo_yaml(params / "args.yml")["env_kwargs"] == ENV_KWARGS
    run = find_zoo_run(zoo_run)
    assert run.algo == "ppo" and run.env_id == ENV_ID and run.name == f"ppo-{ENV_ID}_1"
    assert run.model == zoo_run / f"{ENV_ID}.zip"
    assert run.vecnormalize == params / "vecnormalize.pkl"
    assert run.env_kwargs == {**ENV_KWARGS, "observe": "measured"}  # the env's default
    assert find_zoo_run(run.model) == run  # the zip stands for its run
    assert find_zoo_run(tmp_path) is None  # not a zoo layout
    # Any other Python tag is refused, and nothing runs.
    marker = tmp_path / "ran"
    evil = tmp_path / "evil.yml"
    evil.write_text(f"!!python/object/apply:os.system ['touch {marker}']\n")
    with pytest.raises(ValueError, match="not plain zoo YAML.*python/object/apply:os.system"):
        load_zoo_yaml(evil)
    assert not marker.exists()


def test_a_zoo_run_scores_directly_with_trust_as_a_config_yaml_folder_does(zoo_run, tmp_path):
    with pytest.raises(UntrustedAgentError, match="--convert"):
        run_agent(str(zoo_run), short(), [0])
    cfg = load_agent_config(str(zoo_run), trust_agent_code=True)
    assert cfg["name"] == f"ppo-{ENV_ID}_1" and cfg["algo"] == "ppo"
    names = sorted(f.name for f in agent_files(str(zoo_run)))
    assert names == sorted([f"{ENV_ID}.zip", "args.yml", "config.yml", "vecnormalize.pkl"])
    zoo = run_agent(str(zoo_run), short(), [0, 1], trust_agent_code=True)
    # The same model as a hand-written agent folder: model.zip, config.yaml, vecnormalize.pkl.
    manual = tmp_path / "manual"
    manual.mkdir()
    shutil.copy(zoo_run / f"{ENV_ID}.zip", manual / "model.zip")
    shutil.copy(zoo_run / ENV_ID / "vecnormalize.pkl", manual / "vecnormalize.pkl")
    env_kwargs = {**ENV_KWARGS, "observe": "measured"}
    (manual / "config.yaml").write_text(yaml.safe_dump({"algo": "ppo", "env_kwargs": env_kwargs}))
    ref = run_agent(str(manual / "model.zip"), short(), [0, 1], trust_agent_code=True)
    for k in ref.metrics:
        np.testing.assert_array_equal(zoo.metrics[k], ref.metrics[k], err_msg=k)
    np.testing.assert_array_equal(zoo.residual_share, ref.residual_share)
    # ... and without its VecNormalize statistics the agent acts differently (they are used).
    (manual / "vecnormalize.pkl").unlink()
    raw = run_agent(str(manual / "model.zip"), short(), [0, 1], trust_agent_code=True)
    assert not np.array_equal(raw.residual_share, ref.residual_share)
    from contour_env.bench.leaderboard import agent_method

    m = agent_method(str(zoo_run), trusted=True)
    assert (m.name, m.kind, m.controller) == (f"ppo-{ENV_ID}_1", "agent", "CCCANTSMC")


def test_a_space_mismatch_names_the_file_its_env_kwargs_came_from(zoo_run, tmp_path):
    # obs_history 4 widens the observation past the model's: the line says which file to check.
    run = tmp_path / "ppo" / f"{ENV_ID}_1"
    shutil.copytree(zoo_run, run)
    args = load_zoo_yaml(run / ENV_ID / "args.yml")
    args["env_kwargs"] = {**ENV_KWARGS, "obs_history": 4}
    _dump(run / ENV_ID / "args.yml", args)
    with pytest.raises(ValueError, match=r"expects observations of shape .*check env_kwargs in "
                       r"its zoo run's .*args\.yml$"):  # fmt: skip
        run_agent(str(run), short(), [0], trust_agent_code=True)
    manual = tmp_path / "manual"
    manual.mkdir()
    shutil.copy(zoo_run / f"{ENV_ID}.zip", manual / "model.zip")
    kwargs = {**ENV_KWARGS, "obs_history": 4}
    (manual / "config.yaml").write_text(yaml.safe_dump({"algo": "ppo", "env_kwargs": kwargs}))
    with pytest.raises(ValueError, match=r"check env_kwargs in its config\.yaml$"):
        run_agent(str(manual / "model.zip"), short(), [0], trust_agent_code=True)
    from contour_env.learn.agents import _check_spaces  # a module:object agent's own kwargs

    class Pol:
        observation_space = type("S", (), {"shape": (3,)})()

    obj = {"algo": None, "env_kwargs": {}, "object": Pol()}
    with pytest.raises(ValueError, match=r"check the object's env_kwargs$"):
        _check_spaces(Pol(), 5, 2, "mod:obj", obj)


def test_train_py_convert_writes_a_safe_agent_that_scores_the_same(zoo_run, tmp_path):
    run = tmp_path / f"{ENV_ID}_1"
    shutil.copytree(zoo_run, run)
    res = subprocess.run(
        [sys.executable, str(REPO / "train" / "train.py"), "--convert", str(run)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert (run / "agent.yaml").is_file()
    safe = run_agent(str(run), short(), [0, 1])  # no trust needed: the safe format is preferred
    trusted = run_agent(str(run / f"{ENV_ID}.zip"), short(), [0, 1], trust_agent_code=True)
    for k in trusted.metrics:
        np.testing.assert_array_equal(safe.metrics[k], trusted.metrics[k], err_msg=k)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"args": {"env": "CartPole-v1"}}, "trained env 'CartPole-v1', not 'ContourTracking-v0'"),
        ({"config": {"frame_stack": 4}}, "uses frame_stack = 4, which scoring here does not"),
        ({"drop_stats": True}, "normalised observations .* but has no"),
        ({"args": {"env_kwargs": [1, 2]}}, "env_kwargs must be a mapping"),
    ],
)
def test_a_zoo_run_scoring_cannot_reproduce_is_one_line(zoo_run, tmp_path, change, message):
    run = tmp_path / f"{ENV_ID}_1"
    shutil.copytree(zoo_run, run)
    params = run / ENV_ID
    for name in ("args", "config"):
        if name in change:
            data = load_zoo_yaml(params / f"{name}.yml")
            _dump(params / f"{name}.yml", {**data, **change[name]})
    if change.get("drop_stats"):
        (params / "vecnormalize.pkl").unlink()
    with pytest.raises(ValueError, match=message) as err:
        load_agent_config(str(run), trust_agent_code=True)
    assert "\n" not in str(err.value)


def _bare_run(tmp_path: Path, args_text: bytes) -> Path:
    """A zoo layout with an empty model file and the given args.yml (nothing is loaded)."""
    run = tmp_path / f"{ENV_ID}_1"
    (run / ENV_ID).mkdir(parents=True)
    (run / f"{ENV_ID}.zip").write_bytes(b"")
    (run / ENV_ID / "args.yml").write_bytes(args_text)
    return run


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # Not UTF-8: it was the codec's bare line ("'utf-8' codec can't decode byte 0xff ..."),
        # naming no file.
        (b"\xff\xfe\x00algo: ppo\n", "is not UTF-8 text (invalid start byte at byte 0); "
                                     "expected the YAML rl_zoo3 writes"),
        # A list as an OrderedDict key: it was a traceback (TypeError: unhashable type).
        (b"!!python/object/apply:collections.OrderedDict\n- [[[algo], ppo]]\n",
         "is not plain zoo YAML: an OrderedDict with the unhashable key ['algo']"),
        # No env at all: it said the run "trained env ''".
        (b"!!python/object/apply:collections.OrderedDict\n- [[algo, ppo]]\n",
         "names no env (expected env: ContourTracking-v0)"),
    ],
)  # fmt: skip
def test_a_broken_zoo_args_file_is_one_line_naming_it(tmp_path, text, message):
    run = _bare_run(tmp_path, text)
    where = str(run / ENV_ID / "args.yml")
    with pytest.raises(ValueError) as err:
        find_zoo_run(run)
    assert str(err.value).startswith(f"zoo file {where!r} ") and message in str(err.value)
    assert "\n" not in str(err.value)
