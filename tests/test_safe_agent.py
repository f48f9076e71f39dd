"""The safe agent format (issue 16): bitwise the SB3 model it was converted from, and hostile
files refused in one line without running their payload."""

import base64
import hashlib
import json
import pickle
import re
import shutil
import subprocess
import sys
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.learn.agents import (
    UntrustedAgentError,
    load_agent_config,
    load_policy,
    run_agent,
)
from contour_env.learn.safe_agent import (
    AGENT_FILE,
    convert,
    load_safe_agent,
    sha256_file,
)
from contour_env.model.scenarios import get_scenario, load_suite

ROOT = Path(__file__).resolve().parents[1]
KWARGS = {"action_mode": "residual", "controller": "CCCANTSMC", "agent_period": 5}


def _one_line(exc) -> str:
    msg = str(exc.value if hasattr(exc, "value") else exc)
    assert "\n" not in msg and msg
    return msg


def _venv(n=2):
    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv

    return ContourTrackingSB3VecEnv(n, scenario="tri_nominal", **KWARGS)


def _save(model, folder: Path, name: str, vecnorm=None) -> Path:
    folder.mkdir(parents=True)
    model.save(folder / "model.zip")
    if vecnorm is not None:
        vecnorm.save(str(folder / "vecnormalize.pkl"))
    algo = type(model).__name__.lower()
    cfg = {"algo": algo, "name": name, "env_kwargs": KWARGS}
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    return folder / "model.zip"


@pytest.fixture(scope="module")
def agents(tmp_path_factory):
    """Tiny SB3 agents saved as a training run saves them: PPO with observation
    normalisation (learned statistics), SAC (a squashing policy) and TD3 (untrained)."""
    from stable_baselines3 import PPO, SAC, TD3
    from stable_baselines3.common.vec_env import VecNormalize

    root = tmp_path_factory.mktemp("safe")
    venv = VecNormalize(_venv(), clip_obs=5.0)
    ppo = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    ppo.learn(32)
    out = {"ppo": (_save(ppo, root / "ppo_norm", "ppo_norm", venv), ppo, venv)}
    for cls in (SAC, TD3):
        m = cls("MlpPolicy", _venv(1), seed=0, device="cpu", policy_kwargs={"net_arch": [32]})
        name = cls.__name__.lower()
        out[name] = (_save(m, root / name, name), m, None)
    return out


def _recorded_observations(model, n_steps=40) -> np.ndarray:
    """Raw observations of episodes the model acts in (the env's, not random numbers)."""
    venv = _venv(2)
    obs = venv.reset()
    rows = []
    for _ in range(n_steps):
        rows.append(obs.copy())
        action = np.random.default_rng(len(rows)).uniform(-1, 1, (2, *venv.action_space.shape))
        obs, *_ = venv.step(action.astype(np.float32))
    return np.concatenate(rows)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_safe_agent_acts_bitwise_as_the_sb3_model(agents, algo):
    zip_path, model, venv = agents[algo]
    dest = zip_path.parent / "safe"
    convert(zip_path, dest)
    agent = load_safe_agent(dest)
    spec = yaml.safe_load((dest / AGENT_FILE).read_text())
    assert spec["converted_from"]["sha256"] == hashlib.sha256(zip_path.read_bytes()).hexdigest()
    obs = _recorded_observations(model)
    if venv is not None:
        normed = agent.normalizer.normalize_obs(obs)
        assert normed.dtype == np.float32
        np.testing.assert_array_equal(normed, venv.normalize_obs(obs))
        assert 0 < np.abs(normed - obs).max()  # the statistics are not the identity
        obs = normed
    # SB3's own model, one observation at a time, is what the leaderboard runs.
    theirs = np.stack([model.predict(o, deterministic=True)[0] for o in obs])
    ours = agent.predict(obs)[0]
    assert ours.dtype == theirs.dtype
    np.testing.assert_array_equal(ours, theirs)
    assert len(np.unique(ours[:, 0])) > 1  # the actions vary with the observation


def test_safe_folder_scores_exactly_as_the_trusted_zip(agents):
    zip_path, _, _ = agents["ppo"]
    dest = zip_path.parent / "scored"
    convert(zip_path, dest)
    sc = get_scenario("tri_loe").replace(duration_s=0.3)
    kw = {"engine": "numpy"}  # the agent is under test here, not the compiled engine
    trusted, share_t = run_agent(str(zip_path), sc, [0, 1], trust_agent_code=True, **kw)
    safe, share_s = run_agent(str(dest), sc, [0, 1], **kw)
    for k, v in trusted.metrics.items():
        np.testing.assert_array_equal(safe.metrics[k], v, err_msg=k)
    np.testing.assert_array_equal(share_s, share_t)


# ---------------------------------------------------------------- recurrent (sb3-contrib)
@pytest.fixture(scope="module")
def recurrent(tmp_path_factory):
    """A tiny RecurrentPPO (sb3-contrib's LSTM policy), saved as a training run saves it."""
    sb3c = pytest.importorskip("sb3_contrib")
    root = tmp_path_factory.mktemp("recurrent")
    model = sb3c.RecurrentPPO(
        "MlpLstmPolicy", _venv(), n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu",
        policy_kwargs={"net_arch": [16], "lstm_hidden_size": 8},
    )  # fmt: skip
    model.learn(32)
    return _save(model, root / "rppo", "rppo"), model


def test_recurrent_safe_agent_carries_its_lstm_state_as_the_model(recurrent):
    zip_path, model = recurrent
    dest = zip_path.parent / "safe"
    convert(zip_path, dest)
    spec = yaml.safe_load((dest / AGENT_FILE).read_text())
    assert spec["algo"] == "recurrentppo"
    assert spec["policy"]["class"] == "RecurrentActorCriticPolicy"
    kw = spec["policy"]["kwargs"]
    assert (kw["lstm_hidden_size"], kw["n_lstm_layers"], kw["net_arch"]) == (8, 1, [16])
    agent = load_safe_agent(dest)
    steps = 20
    obs = _recorded_observations(model, steps).reshape(steps, 2, -1)
    # SB3's own predict, one env at a time, its LSTM state carried from step to step.
    theirs = np.zeros((steps, 2, *model.action_space.shape), np.float32)
    for j in range(2):
        state = None
        for t in range(steps):
            start = np.array([t == 0])
            theirs[t, j], state = model.predict(obs[t, j], state, start, deterministic=True)
    ours, state = [], None
    for t in range(steps):
        a, state = agent.predict(obs[t], state, np.full(2, t == 0))
        ours.append(a)
    np.testing.assert_array_equal(np.stack(ours), theirs)
    assert state[0].shape == (1, 2, 8)
    # The state matters, and episode_start resets it: the same observation with the carried
    # state acts otherwise than from a fresh one, and a restart equals the fresh one.
    fresh = agent.predict(obs[10], None, np.ones(2, bool))[0]
    assert not np.array_equal(fresh, ours[10])
    np.testing.assert_array_equal(agent.predict(obs[10], state, np.ones(2, bool))[0], fresh)


def test_recurrent_safe_folder_scores_exactly_as_the_trusted_zip(recurrent):
    zip_path, _ = recurrent
    dest = zip_path.parent / "scored"
    convert(zip_path, dest)
    sc = get_scenario("tri_loe").replace(duration_s=0.3)
    kw = {"engine": "numpy"}
    trusted, _ = run_agent(str(zip_path), sc, [0, 1], trust_agent_code=True, **kw)
    safe, _ = run_agent(str(dest), sc, [0, 1], **kw)
    for k, v in trusted.metrics.items():
        np.testing.assert_array_equal(safe.metrics[k], v, err_msg=k)


@pytest.mark.parametrize(
    "key, value, pattern",
    [
        ("lstm_hidden_size", 10**6, r"lstm_hidden_size: expected an integer in 1\.\.4096"),
        ("n_lstm_layers", 0, r"n_lstm_layers: expected an integer in 1\.\.16"),
        ("shared_lstm", "yes", "shared_lstm: expected true or false"),
        ("lstm_kwargs", {"dropout": 0.5}, "'lstm_kwargs' cannot be read from a safe agent file"),
    ],
)
def test_hostile_lstm_fields_are_one_line(recurrent, tmp_path, key, value, pattern):
    folder = tmp_path / "agent"
    convert(recurrent[0], folder)
    _edit_spec(folder, lambda s: s["policy"]["kwargs"].update({key: value}))
    with pytest.raises(ValueError) as exc:
        load_safe_agent(folder)
    assert re.search(pattern, _one_line(exc)), str(exc.value)


SHIPPED = sorted((ROOT / "agents").glob(f"*/{AGENT_FILE}"))


def test_every_shipped_agent_is_in_the_safe_format():
    zips = sorted(p.parent for p in (ROOT / "agents").glob("*/model.zip"))
    assert zips and [p.parent for p in SHIPPED] == zips


@pytest.mark.parametrize("spec", SHIPPED, ids=lambda p: p.parent.name)
def test_shipped_safe_agent_acts_bitwise_as_its_zip(spec):
    from stable_baselines3 import PPO, SAC, TD3

    folder = spec.parent
    doc = yaml.safe_load(spec.read_text())
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    assert doc["env_kwargs"] == cfg["env_kwargs"] and doc["name"] == cfg["name"]
    assert doc.get("base") == cfg.get("base")
    assert doc["converted_from"]["sha256"] == sha256_file(folder / "model.zip")
    agent = load_safe_agent(folder)
    model = {"ppo": PPO, "sac": SAC, "td3": TD3}[doc["algo"]].load(folder / "model.zip")
    obs = np.random.default_rng(1).normal(size=(64, *model.observation_space.shape))
    obs = obs.astype(np.float32)
    theirs = np.stack([model.predict(o, deterministic=True)[0] for o in obs])
    np.testing.assert_array_equal(agent.predict(obs)[0], theirs)


# ---------------------------------------------------------------- what needs trust
@pytest.mark.parametrize("what", ["zip", "pkl", "module"])
def test_code_running_agents_need_the_trust_flag(agents, what):
    zip_path = agents["ppo"][0]
    path = {
        "zip": str(zip_path),
        "pkl": str(zip_path.parent / "vecnormalize.pkl"),
        "module": "contour_env.learn.agents:CCCANTSMC_POLICY",
    }[what]
    with pytest.raises(UntrustedAgentError) as exc:
        load_agent_config(path)
    msg = _one_line(exc)
    assert "--trust-agent-code" in msg and "runs code" in msg
    if what != "module":
        assert f"python train/train.py --convert {path}" in msg
    if what == "zip":
        cfg = load_agent_config(path, trust_agent_code=True)
        with pytest.raises(UntrustedAgentError):
            load_policy(path, cfg)
        with pytest.raises(UntrustedAgentError):
            run_agent(path, get_scenario("tri_loe"), [0])


class _Payload:
    """Unpickling this creates ``marker`` (``open(marker, "w")``): a stand-in for any code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _evil_zip(src: Path, dest_dir: Path, marker: Path) -> Path:
    """``src`` with one serialised field of its ``data`` replaced by the payload."""
    dest_dir.mkdir()
    shutil.copyfile(src.parent / "config.yaml", dest_dir / "config.yaml")
    out = dest_dir / "model.zip"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.namelist():
            blob = zin.read(item)
            if item == "data":
                data = json.loads(blob)
                payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
                data["lr_schedule"][":serialized:"] = payload
                blob = json.dumps(data).encode()
            zout.writestr(item, blob)
    return out


def test_malicious_pickle_in_the_zips_data_does_not_run(agents, tmp_path):
    marker = tmp_path / "pwned"
    evil = _evil_zip(agents["ppo"][0], tmp_path / "evil", marker)
    sc = get_scenario("tri_loe").replace(duration_s=0.1)
    for call in (lambda: load_agent_config(str(evil)), lambda: run_agent(str(evil), sc, [0])):
        with pytest.raises(UntrustedAgentError) as exc:
            call()
        _one_line(exc)
        assert not marker.exists()
    # The real command line, as the issue ran it, without the flag.
    r = subprocess.run(
        [sys.executable, str(ROOT / "eval" / "leaderboard.py"), "--agent", str(evil),
         "--scenarios", "paper_nofault", "--seeds", "1", "--no-agents", "--no-plots",
         "--quiet", "--out", str(tmp_path / "lb")],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 2 and not marker.exists()
    (line,) = r.stderr.strip().splitlines()
    assert "--trust-agent-code" in line and "train/train.py --convert" in line
    assert not (tmp_path / "lb").exists()
    # The payload is live: SB3's own loader runs it (so the checks above could fail).
    from stable_baselines3 import PPO

    PPO.load(evil, device="cpu")
    assert marker.exists()


def test_malicious_vecnormalize_pkl_is_never_read(agents, tmp_path):
    zip_path = agents["ppo"][0]
    marker = tmp_path / "pwned"
    evil_pkl = pickle.dumps(_Payload(marker))
    # Beside an SB3 zip: the zip is refused without the flag, the pickle is not opened.
    folder = tmp_path / "zipped"
    folder.mkdir()
    for f in ("model.zip", "config.yaml"):
        shutil.copyfile(zip_path.parent / f, folder / f)
    (folder / "vecnormalize.pkl").write_bytes(evil_pkl)
    with pytest.raises(UntrustedAgentError):
        run_agent(str(folder / "model.zip"), get_scenario("tri_loe"), [0])
    assert not marker.exists()
    # Beside a safe agent: the loader reads its own files only.
    safe = tmp_path / "safe"
    convert(zip_path, safe)
    (safe / "vecnormalize.pkl").write_bytes(evil_pkl)
    sc = get_scenario("tri_loe").replace(duration_s=0.1)
    res, _ = run_agent(str(safe), sc, [0], engine="numpy")
    assert np.isfinite(res.metrics["contour_rms"][0]) and not marker.exists()


def test_truncated_zip_is_one_line(agents, tmp_path):
    zip_path = agents["ppo"][0]
    folder = tmp_path / "cut"
    folder.mkdir()
    shutil.copyfile(zip_path.parent / "config.yaml", folder / "config.yaml")
    blob = zip_path.read_bytes()
    (folder / "model.zip").write_bytes(blob[: len(blob) // 2])
    cut = str(folder / "model.zip")
    cfg = load_agent_config(cut, trust_agent_code=True)
    with pytest.raises(ValueError, match="is not a readable SB3 model file") as exc:
        load_policy(cut, cfg, trust_agent_code=True)
    _one_line(exc)
    r = subprocess.run(
        [sys.executable, str(ROOT / "train" / "train.py"), "--convert", cut],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert "is not a readable SB3 model file" in line and cut in line
    assert not (folder / AGENT_FILE).exists()


def _copy_run(zip_path: Path, folder: Path, edit=None) -> Path:
    """The model, its config.yaml (``edit``ed) and vecnormalize.pkl copied to ``folder``."""
    folder.mkdir(parents=True)
    for name in ("model.zip", "config.yaml", "vecnormalize.pkl"):
        if (zip_path.parent / name).is_file():
            shutil.copyfile(zip_path.parent / name, folder / name)
    if edit is not None:
        cfg = yaml.safe_load((folder / "config.yaml").read_text())
        edit(cfg)
        (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    return folder / "model.zip"


def _drop_feature(cfg):
    from contour_env.envs.config import DEFAULT_OBS_FEATURES

    cfg["env_kwargs"]["obs_features"] = list(DEFAULT_OBS_FEATURES[:-1])  # no joint_state: 4 less


@pytest.mark.parametrize(
    ("edit", "pattern"),
    [
        (_drop_feature, r"its env_kwargs give observations of shape \(\d+,\), the model's"),
        (lambda c: c["env_kwargs"].update(agent_period=-1), "env_kwargs: agent_period must be"),
        (lambda c: c["env_kwargs"].update(bogus=1), "env_kwargs: .*bogus"),
        (lambda c: c.update(env_kwargs=[1]), "env_kwargs must be a mapping"),
        (
            lambda c: c.update(algo="sac"),
            "its algo 'sac' does not match the model: .* holds the policy class ActorCriticPolicy",
        ),
    ],
    ids=["obs_shape", "agent_period", "unknown_kwarg", "not_a_mapping", "algo"],
)
def test_a_config_that_does_not_describe_the_model_is_one_line(agents, tmp_path, edit, pattern):
    """The config's env and algo are checked against the model before anything is written."""
    zip_path = _copy_run(agents["ppo"][0], tmp_path / "run", edit)
    before = sorted(p.name for p in zip_path.parent.iterdir())
    with pytest.raises(ValueError, match=pattern) as exc:
        convert(zip_path)
    assert str(zip_path.parent / "config.yaml") in _one_line(exc)
    assert sorted(p.name for p in zip_path.parent.iterdir()) == before


def test_bad_convert_options_are_one_line(agents, tmp_path, capsys):
    from contour_env.learn.safe_agent import main as safe_main

    zip_path = _copy_run(agents["ppo"][0], tmp_path / "run")
    afile = tmp_path / "afile"
    afile.write_text("")
    for out, said in (
        (afile, f"--out {str(afile)!r} is not a folder"),
        (afile / "sub", f"--out {str(afile / 'sub')!r} is not a folder: {str(afile)!r} is a file"),
    ):
        assert safe_main(["--convert", str(zip_path), "--out", str(out)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line == f"train.py: error: --convert: {said}"
    assert safe_main(["--convert", str(zip_path), "--export-model", "bogus"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--export-model 'bogus' is for --export" in line
    assert safe_main(["--export", str(tmp_path / "run"), str(tmp_path / "a"), "--out", "x"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--out is for --convert" in line
    assert afile.read_text() == "" and not (tmp_path / "a").exists()
    assert not (zip_path.parent / AGENT_FILE).exists()


def test_convert_to_a_folder_that_cannot_be_written_is_one_line(
    agents, tmp_path, capsys, read_only
):
    """A read-only --out is named before the model is loaded or a file written."""
    from contour_env.learn.atomic import unwritable
    from contour_env.learn.safe_agent import main as safe_main

    zip_path = _copy_run(agents["ppo"][0], tmp_path / "run")
    before = sorted(p.name for p in zip_path.parent.iterdir())
    why = unwritable(read_only)[1]
    assert safe_main(["--convert", str(zip_path), "--out", str(read_only / "agent")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == (
        f"train.py: error: --convert: --out {str(read_only / 'agent')!r}: {str(read_only)!r} "
        f"cannot be written ({why})"
    )
    assert sorted(p.name for p in zip_path.parent.iterdir()) == before


def test_a_failed_conversion_check_leaves_no_file_and_no_folder(agents, tmp_path, monkeypatch):
    """The agent is written and checked aside, then moved in: a failing bitwise check (faked
    here) leaves the model's folder as it was and makes no --out folder (it used to leave
    policy.safetensors behind)."""
    import contour_env.learn.safe_agent as sa

    def differ(*a, **k):
        raise ValueError("conversion check failed: the rebuilt policy's actions differ")

    zip_path = _copy_run(agents["ppo"][0], tmp_path / "run")
    before = sorted(p.name for p in zip_path.parent.iterdir())
    monkeypatch.setattr(sa, "_check_same_actions", differ)
    for dest in (None, tmp_path / "new" / "agent"):
        with pytest.raises(ValueError, match="actions differ"):
            convert(zip_path, dest)
    assert sorted(p.name for p in zip_path.parent.iterdir()) == before
    assert not (tmp_path / "new").exists()
    monkeypatch.undo()  # the real check: the files arrive, and no work folder stays
    written = convert(zip_path, tmp_path / "new" / "agent")
    assert written == tmp_path / "new" / "agent" / AGENT_FILE
    names = sorted(p.name for p in written.parent.iterdir())
    assert AGENT_FILE in names and "policy.safetensors" in names
    assert not [n for n in names if n.startswith(".")]
    agent = load_safe_agent(written)
    obs = np.zeros((1, *agents["ppo"][1].observation_space.shape), np.float32)
    assert agent.predict(obs)[0].shape == (1, *agents["ppo"][1].action_space.shape)


def _rewrite_weights(folder: Path, change) -> None:
    """Replace the weights by ``change(tensors)`` and record the new file's sha256."""
    from safetensors.torch import load_file, save_file

    w = folder / "policy.safetensors"
    save_file(change(load_file(str(w))), str(w))
    spec = yaml.safe_load((folder / AGENT_FILE).read_text())
    spec["weights"]["sha256"] = sha256_file(w)
    (folder / AGENT_FILE).write_text(yaml.safe_dump(spec, sort_keys=False))


def _edit_spec(folder: Path, edit) -> None:
    spec = yaml.safe_load((folder / AGENT_FILE).read_text())
    edit(spec)
    (folder / AGENT_FILE).write_text(yaml.safe_dump(spec, sort_keys=False))


def _shrink_first(t: dict) -> dict:
    k = sorted(k for k in t if k.endswith("weight"))[0]
    return {**t, k: t[k][:-1].clone()}


def _truncate_weights(folder: Path) -> None:
    w = folder / "policy.safetensors"
    w.write_bytes(w.read_bytes()[:100])
    _edit_spec(folder, lambda s: s["weights"].update(sha256=sha256_file(w)))


HOSTILE = {
    "shapes": (lambda f: _rewrite_weights(f, _shrink_first), r"has shape \(\d+, \d+\).*expects"),
    "missing weight": (
        lambda f: _rewrite_weights(f, lambda t: dict(list(t.items())[1:])),
        "the weights file lacks",
    ),
    "changed weights": (
        lambda f: (f / "policy.safetensors").write_bytes(
            (f / "policy.safetensors").read_bytes()[:-4] + b"\0\0\0\0"
        ),
        "has sha256 .* agent.yaml says",
    ),
    "truncated weights": (_truncate_weights, "is not a readable safetensors file"),
    "policy class": (
        lambda f: _edit_spec(f, lambda s: s["policy"].update({"class": "builtins.eval"})),
        "policy class 'builtins.eval' is not one of",
    ),
    "activation": (
        lambda f: _edit_spec(f, lambda s: s["policy"]["kwargs"].update(activation_fn="os.system")),
        "activation_fn: 'os.system' is not one of",
    ),
    "extractor": (
        lambda f: _edit_spec(
            f, lambda s: s["policy"]["kwargs"].update(features_extractor_class="NatureCNN")
        ),
        "features_extractor_class: 'NatureCNN' is not one of",
    ),
    "optimizer": (
        lambda f: _edit_spec(
            f, lambda s: s["policy"]["kwargs"].update(optimizer_class="torch.optim.Adam")
        ),
        "'optimizer_class' is not an argument of ActorCriticPolicy",
    ),
    "huge network": (
        lambda f: _edit_spec(f, lambda s: s["policy"]["kwargs"].update(net_arch=[10**9])),
        "net_arch: expected a list of at most",
    ),
    "huge space": (
        lambda f: _edit_spec(f, lambda s: s["observation_space"].update(shape=[10**9])),
        "observation_space.shape: expected",
    ),
    "format": (lambda f: _edit_spec(f, lambda s: s.update(format="pickle")), "format 'pickle'"),
}


def _link_weights_elsewhere(folder: Path) -> None:
    """policy.safetensors as a symbolic link to an identical file outside the folder."""
    w = folder / "policy.safetensors"
    outside = folder.parent / "elsewhere.safetensors"
    outside.write_bytes(w.read_bytes())
    w.unlink()
    w.symlink_to(outside)


def _replace_weights(folder: Path, make) -> None:
    w = folder / "policy.safetensors"
    w.unlink()
    make(w)


def _rewrite_norm(folder: Path, change) -> None:
    """Replace obs_norm.safetensors' arrays by ``change(arrays)``, its sha256 recorded."""
    from safetensors.numpy import load_file, save_file

    n = folder / "obs_norm.safetensors"
    save_file(change(load_file(str(n))), str(n))
    _edit_spec(folder, lambda s: s["normalize"].update(sha256=sha256_file(n)))


def _bfloat16_norm(folder: Path) -> None:
    """obs_norm.safetensors' arrays as bfloat16 (a dtype numpy has no type for)."""
    import torch
    from safetensors.torch import save_file

    n = folder / "obs_norm.safetensors"
    save_file({k: torch.zeros(3, dtype=torch.bfloat16) for k in ("mean", "var")}, str(n))
    _edit_spec(folder, lambda s: s["normalize"].update(sha256=sha256_file(n)))


def _unknown_dtype_weights(folder: Path) -> None:
    """The weights with their first tensor in F8_E8M0 (a dtype safetensors parses and torch
    has no type for), the file written by hand with its sha256 recorded."""
    import struct

    from safetensors.numpy import load_file

    w = folder / "policy.safetensors"
    entries, blobs, off = {}, [], 0
    for i, (k, v) in enumerate(load_file(str(w)).items()):
        raw, dtype = (bytes(v.size), "F8_E8M0") if i == 0 else (v.tobytes(), "F32")
        entries[k] = {"dtype": dtype, "shape": list(v.shape), "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    head = json.dumps(entries).encode()
    head += b" " * (-len(head) % 8)
    w.write_bytes(struct.pack("<Q", len(head)) + head + b"".join(blobs))
    _edit_spec(folder, lambda s: s["weights"].update(sha256=sha256_file(w)))


def _edit_text(folder: Path, edit) -> None:
    f = folder / AGENT_FILE
    f.write_text(edit(f.read_text()))


def _nan_first(t: dict) -> dict:
    k = sorted(k for k in t if k.endswith("weight"))[0]
    w = t[k].clone()
    w.view(-1)[0] = float("nan")
    return {**t, k: w}


def _header_bomb(folder: Path) -> None:
    """A weights file whose header says it is 80 MB long (safetensors accepts 100 MB)."""
    w = folder / "policy.safetensors"
    w.write_bytes((80_000_000).to_bytes(8, "little") + b"{" + b" " * 1000)
    _edit_spec(folder, lambda s: s["weights"].update(sha256=sha256_file(w)))


#: A few hundred bytes naming 10**8 strings (YAML aliases: billion laughs).
_BOMB = "b0: &a0 [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"b{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]\n" for i in range(1, 8)
)

HOSTILE.update(
    {
        # Files that are not what they say, or not in the folder.
        "weights linked outside": (
            _link_weights_elsewhere,
            r"is a link to '.*elsewhere.safetensors', outside the agent",
        ),
        "agent.yaml linked outside": (
            lambda f: (
                (f.parent / "other.yaml").write_text((f / AGENT_FILE).read_text()),
                (f / AGENT_FILE).unlink(),
                (f / AGENT_FILE).symlink_to(f.parent / "other.yaml"),
            ),
            r"is a link to '.*other.yaml', outside the agent folder",
        ),
        "weights a folder": (
            lambda f: _replace_weights(f, Path.mkdir),
            r"policy.safetensors' is a folder",
        ),
        "weights a fifo": (
            lambda f: _replace_weights(f, __import__("os").mkfifo),
            "is not a regular file",
        ),
        "weights named outside": (
            lambda f: _edit_spec(f, lambda s: s["weights"].update(file="../x.safetensors")),
            r"weights.file: '../x.safetensors': expected a .safetensors file name beside",
        ),
        # Sizes that would take the memory (or the minutes) before a check.
        "yaml alias bomb": (
            lambda f: _edit_text(f, lambda t: _BOMB + t.replace("name: ppo_norm", "name: *a7")),
            r"more than \d+ values and characters once its aliases",
        ),
        "yaml nested deep": (
            lambda f: _edit_text(f, lambda t: t + "junk: " + "[" * 5000 + "]" * 5000 + "\n"),
            r"nested more than \d+ levels deep",
        ),
        "safetensors header bomb": (_header_bomb, r"has a header of 80000000 bytes, expected"),
        "network the file cannot hold": (
            lambda f: _edit_spec(
                f,
                lambda s: s["policy"]["kwargs"].update(
                    net_arch={"pi": [4096] * 8, "vf": [4096] * 8}
                ),
            ),
            r"has at least \d+ parameters, the weights file .* holds \d+",
        ),
        # Values that would score it as something it is not.
        "nan weight": (lambda f: _rewrite_weights(f, _nan_first), r"weight '.*' holds NaN values"),
        "negative var": (
            lambda f: _rewrite_norm(f, lambda a: {**a, "var": -a["var"]}),
            r"normalize 'var'\[0\] is -[\d.e+-]+, expected a finite number >= 0",
        ),
        "nan mean": (
            lambda f: _rewrite_norm(f, lambda a: {**a, "mean": a["mean"] * np.nan}),
            r"normalize 'mean'\[0\] is nan, expected a finite number",
        ),
        "count not a number": (
            lambda f: _edit_spec(f, lambda s: s["normalize"].update(count=[1])),
            r"normalize.count must be a number",
        ),
        "nan action bound": (
            lambda f: _edit_spec(f, lambda s: s["action_space"].update(high=float("nan"))),
            r"action_space.high: expected numbers .* got a NaN",
        ),
        "markdown name": (
            lambda f: _edit_spec(f, lambda s: s.update(name="x |\n| CCCANTSMC | 0.001 |")),
            r"name 'x \|\\n\| CCCANTSMC .*': expected a name of at most 100 letters",
        ),
        "unknown base": (
            lambda f: _edit_spec(f, lambda s: s.update(base="NoSuchMethod")),
            r"base 'NoSuchMethod' names no method the board scores; expected one of PID",
        ),
        "env_kwargs key": (
            lambda f: _edit_spec(f, lambda s: s["env_kwargs"].update(dt=0.01)),
            r"env_kwargs: unknown keyword argument 'dt'",
        ),
        "controller dt": (
            lambda f: _edit_spec(
                f, lambda s: s["env_kwargs"].update(controller_kwargs={"dt": 1.0})
            ),
            r"env_kwargs: controller_kwargs: 'dt' is not a parameter of the law: its control "
            r"period is the scenario's",
        ),
        "policy class a list": (
            lambda f: _edit_spec(f, lambda s: s["policy"].update({"class": ["x"]})),
            r"policy class \['x'\] is not one of",
        ),
        # An algo its policy class does not belong to (the board would label it so).
        "algo of another class": (
            lambda f: _edit_spec(f, lambda s: s.update(algo="sac")),
            r"policy class ActorCriticPolicy is not used by algo 'sac'",
        ),
        # Dtypes: checked where the policy is built, and numpy's for the normalisation.
        "bfloat16 weights": (
            lambda f: _rewrite_weights(f, lambda t: {k: v.bfloat16() for k, v in t.items()}),
            r"weight '.*' has shape \(.*\) \(torch.bfloat16\), the architecture expects .*"
            r"\(torch.float32\)",
        ),
        "weights of a dtype torch has no type for": (
            _unknown_dtype_weights,
            r"policy.safetensors' holds a tensor of a dtype torch has no type for \('F8_E8M0'\), "
            r"expected the architecture's float32 weights",
        ),
        "bfloat16 normalisation": (
            _bfloat16_norm,
            r"obs_norm.safetensors' holds a tensor of a dtype numpy has no type for \('BF16'\), "
            r"expected floating-point numbers",
        ),
    }
)


def test_the_weights_loaded_are_the_bytes_checked(agents, tmp_path, monkeypatch):
    """The weights are read once: a file replaced after its sha256 was checked (by a valid
    file of the same architecture) is not what the policy loads."""
    import contour_env.learn.safe_agent as sa

    folder = tmp_path / "agent"
    convert(agents["ppo"][0], folder)
    obs = np.linspace(-1.0, 1.0, agents["ppo"][1].observation_space.shape[0], dtype=np.float32)
    before = load_safe_agent(folder).predict(obs, deterministic=True)[0]
    check = sa.check_safe_agent

    def check_then_swap(path):
        c = check(path)
        _rewrite_weights(folder, lambda t: {k: v + 1.0 for k, v in t.items()})
        return c

    monkeypatch.setattr(sa, "check_safe_agent", check_then_swap)
    swapped = load_safe_agent(folder).predict(obs, deterministic=True)[0]
    monkeypatch.setattr(sa, "check_safe_agent", check)
    after = load_safe_agent(folder).predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(swapped, before)
    assert not np.array_equal(after, before)  # the swap does change the policy


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_safe_agent_files_are_one_line(agents, tmp_path, case):
    break_it, pattern = HOSTILE[case]
    folder = tmp_path / "agent"
    convert(agents["ppo"][0], folder)
    break_it(folder)
    with pytest.raises(ValueError) as exc:
        # Shapes are checked where the policy is built (load_policy), the rest before.
        load_policy(str(folder), load_agent_config(str(folder)))
    assert re.search(pattern, _one_line(exc)), str(exc.value)


def test_a_policy_giving_nan_is_one_line_naming_the_agent(agents, tmp_path):
    """Finite weights whose product overflows: SB3's distribution refuses the NaN mean."""
    folder = tmp_path / "agent"
    convert(agents["ppo"][0], folder)

    def overflow(t):
        w = t["action_net.weight"].clone()
        w[:] = 3e38
        w[:, ::2] = -3e38
        return {**t, "action_net.weight": w}

    _rewrite_weights(folder, overflow)
    with pytest.raises(ValueError) as exc:
        run_agent(str(folder), "tri_nominal", [0], engine="numpy")
    assert re.match(
        r"agent 'ppo_norm': no action at tick 0: Expected parameter loc", _one_line(exc)
    )


def test_object_constructing_yaml_tags_are_refused(agents, tmp_path):
    marker = tmp_path / "pwned"
    tag = f"!!python/object/apply:builtins.open [{str(marker)!r}, w]"
    folder = tmp_path / "agent"
    convert(agents["ppo"][0], folder)
    text = (folder / AGENT_FILE).read_text()
    (folder / AGENT_FILE).write_text(text.replace("name: ppo_norm", f"name: {tag}"))
    with pytest.raises(ValueError, match="is not plain YAML") as exc:
        load_agent_config(str(folder))
    _one_line(exc)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(f"name: evil\ncontour: {tag}\n")
    with pytest.raises(ValueError, match="is not valid YAML: could not determine a constructor"):
        load_suite(scenario)
    assert not marker.exists()


@pytest.mark.parametrize(
    "entry,pattern",
    [
        ("duration_s: 1.0e+9", r"an episode of 1000000000\.0 s .* more than \d+ ticks"),
        ("duration_s: 10.0\n  dt: 1.0e-9", r"more than \d+ ticks"),
        ("seeds: 10000000", r"seeds must be an integer in 1\.\.\d+, got 10000000"),
    ],
)
def test_absurd_scenario_sizes_are_refused_before_allocating(tmp_path, entry, pattern):
    f = tmp_path / "big.yaml"
    f.write_text(
        "version: 1\nscenarios:\n big:\n  contour: {type: circle, center: [0.2, 0.12], "
        f"radius: 0.06, period_s: 3.0}}\n  {entry}\n"
    )
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as exc:
            load_suite(f)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert re.search(pattern, _one_line(exc)), str(exc.value)
    assert peak < 20e6  # bytes: nothing sized by the request was allocated


def test_absurd_seed_count_on_the_command_line(tmp_path, capsys):
    from contour_env.bench.leaderboard import main

    tracemalloc.start()
    try:
        rc = main(["--seeds", "10000000", "--scenarios", "tri_loe", "--no-agents",
                   "--quiet", "--no-plots", "--out", str(tmp_path / "lb")])  # fmt: skip
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rc == 2 and peak < 50e6
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--seeds" in line and "10000000" in line


# ---------------------------------------------------------------- provenance
def test_leaderboard_records_the_sha256_of_every_file_it_scored(agents, tmp_path):
    folder = tmp_path / "submitted"
    convert(agents["ppo"][0], folder)
    scenario = tmp_path / "mine.yaml"
    scenario.write_text(
        "name: mine\ncontour: {type: circle, center: [0.2, 0.12], radius: 0.06, period_s: 3.0}\n"
        "q0: reference\nduration_s: 0.2\n"
    )
    out = tmp_path / "lb"
    r = subprocess.run(
        [sys.executable, str(ROOT / "eval" / "leaderboard.py"), "--agent", str(folder),
         "--scenario-file", str(scenario), "--methods", "CCCANTSMC", "--seeds", "1",
         "--no-agents", "--no-plots", "--quiet", "--engine", "numpy", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    prov = json.loads((out / "leaderboard.json").read_text())["provenance"]
    files = {folder / n for n in ("agent.yaml", "policy.safetensors", "obs_norm.safetensors")}
    expected = {str(f.resolve()): hashlib.sha256(f.read_bytes()).hexdigest() for f in files}
    ((name, recorded),) = prov["agent_files"].items()
    assert name.startswith("ppo_norm") and recorded == expected
    want_scn = {str(scenario.resolve()): hashlib.sha256(scenario.read_bytes()).hexdigest()}
    assert prov["scenario_files"] == want_scn
    md = (out / "leaderboard.md").read_text()
    block = md.split("## File hashes")[1].split("```")[1].strip()
    assert set(block.splitlines()) == {f"{d}  {n}" for n, d in {**expected, **want_scn}.items()}
    if shutil.which("sha256sum"):
        check = subprocess.run(
            ["sha256sum", "-c"], input=block + "\n", capture_output=True, text=True, cwd=ROOT
        )
        assert check.returncode == 0, check.stdout + check.stderr


def test_export_writes_a_run_as_a_safe_agent_folder(agents, tmp_path):
    zip_path = agents["ppo"][0]
    run = tmp_path / "runs" / "tiny_seed0"
    run.mkdir(parents=True)
    shutil.copyfile(zip_path, run / "best_model.zip")
    shutil.copyfile(zip_path.parent / "vecnormalize.pkl", run / "best_vecnormalize.pkl")
    cfg = yaml.safe_load((zip_path.parent / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump({**cfg, "status": "done", "best": {}}))
    dest = tmp_path / "agents" / "tiny"
    r = subprocess.run(
        [sys.executable, str(ROOT / "train" / "train.py"), "--export", str(run), str(dest)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    agent = load_safe_agent(dest)
    assert agent.name == "tiny" and agent.normalizer is not None
    spec = yaml.safe_load((dest / AGENT_FILE).read_text())
    assert spec["converted_from"]["sha256"] == sha256_file(run / "best_model.zip")


def test_export_to_a_folder_whose_name_is_no_agent_name_is_one_line_before_any_work(tmp_path):
    """The folder's name becomes the agent's, which the loader requires to be a plain name: an
    export to ``agents/my agent (v2)`` did the whole export, then failed naming a temporary
    file, and left an empty ``agents/``."""
    from contour_env.learn.safe_agent import export_safe_agent

    dest = tmp_path / "agents" / "my agent (v2)"
    with pytest.raises(ValueError) as exc:
        export_safe_agent(tmp_path / "no_run", dest)
    assert str(exc.value) == (
        f"agent folder {str(dest)!r}: name 'my agent (v2)': expected a name of at most 100 "
        "letters, digits, spaces and _.+=@- (starting with a letter or digit)"
    )
    assert list(tmp_path.iterdir()) == []


def test_force_may_replace_a_converted_agent_folder(tmp_path):
    """A folder that ``--convert --out DIR`` wrote holds agent.yaml and no config.yaml; the
    --force guard took it for someone else's folder. It passes the guard now (this export then
    fails on its missing run, one line), and a folder that is no agent folder still does not."""
    from contour_env.learn.safe_agent import export_safe_agent

    dest = tmp_path / "agent"
    dest.mkdir()
    (dest / "agent.yaml").write_text("{}")
    with pytest.raises(ValueError, match=r"has no best_model\.zip and config\.yaml"):
        export_safe_agent(tmp_path / "no_run", dest, force=True)
    (dest / "agent.yaml").unlink()
    (dest / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="holds no config.yaml or agent.yaml"):
        export_safe_agent(tmp_path / "no_run", dest, force=True)
    assert (dest / "notes.txt").read_text() == "mine"


def test_obs_normalizer_is_vecnormalize_s_own_where_epsilon_matters():
    """The safe format's normaliser against SB3's VecNormalize on the same statistics: small
    variances (where sqrt(var + eps) and sqrt(var) + eps part), a zero one, and values past
    the clip, bit for bit."""
    from stable_baselines3.common.vec_env import VecNormalize

    from contour_env.learn.safe_agent import ObsNormalizer

    venv = VecNormalize(_venv(1), clip_obs=3.0, epsilon=1e-6)
    dim = venv.observation_space.shape[0]
    rng = np.random.default_rng(12)
    venv.obs_rms.mean = rng.normal(size=dim)
    venv.obs_rms.var = np.abs(rng.normal(size=dim)) * np.logspace(-9, 1, dim)
    venv.obs_rms.var[0] = 0.0
    norm = ObsNormalizer(venv.obs_rms.mean, venv.obs_rms.var, clip_obs=3.0, epsilon=1e-6)
    obs = (venv.obs_rms.mean + rng.normal(size=(50, dim)) * 1e-4).astype(np.float32)
    obs[0] += 10.0  # past the clip
    np.testing.assert_array_equal(norm.normalize_obs(obs), venv.normalize_obs(obs))
    assert np.any(np.abs(norm.normalize_obs(obs)) == 3.0)
