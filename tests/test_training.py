"""The training command (train/train.py, contour_env.learn.training): smoke runs, resume, reload,
the zero-initialised policy and the one-line errors.

The CLI runs are subprocesses of a few hundred steps with tiny networks on one training and one
validation scenario; the four smoke runs start together (module fixture) to use both cores.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from contour_env.control.laws import make_controller  # noqa: E402
from contour_env.engine import simulate  # noqa: E402
from contour_env.learn import training  # noqa: E402
from contour_env.learn.agents import load_agent_config, run_agent  # noqa: E402
from contour_env.model.plant import TwoLinkArm  # noqa: E402
from contour_env.model.scenarios import (  # noqa: E402
    SUITE_VERSION,
    get_scenario,
    scenarios_in_split,
)

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ROOT / "train" / "train.py"
TINY_OFF = [
    "learning_starts=50",
    "batch_size=32",
    "buffer_size=2000",
    "policy_kwargs=dict(net_arch=[16])",
]
TINY_PPO = ["n_steps=50", "batch_size=50", "n_epochs=1", "policy_kwargs=dict(net_arch=[16])"]
COMMON = [
    "--timesteps", "200", "--n-envs", "2", "--scenarios", "tri_nominal",
    "--val-scenarios", "circle_nominal", "--eval-seeds", "1",
    "--checkpoint-freq", "100", "--no-progress-bar",
]  # fmt: skip
SMOKE = {
    ("sac", "residual"): ["--warmup-steps", "60", "--hyperparams", *TINY_OFF],
    ("td3", "gains"): ["--engine", "numpy", "--hyperparams", *TINY_OFF],
    ("ppo", "torque"): ["--engine", "numpy", "--hyperparams", *TINY_PPO],
    ("ppo", "residual"): ["--engine", "numpy", "--hyperparams", *TINY_PPO],
    # sb3-contrib's RecurrentPPO (an LSTM policy), on the compiled engine's mix.
    ("recurrentppo", "residual"): [
        "--hyperparams",
        *TINY_PPO[:3],
        "policy_kwargs=dict(net_arch=[16], lstm_hidden_size=8)",
    ],  # fmt: skip
}


#: The shipped hyperparameter files: the shared ones and suite v2's (agents/hyperparams/v2/).
HYPERPARAM_FILES = sorted((ROOT / "agents" / "hyperparams").glob("*.yml")) + sorted(
    (ROOT / "agents" / "hyperparams" / "v2").glob("*.yml")
)


def cli(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TRAIN), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The smoke runs, started together; {(algo, mode): run folder}."""
    out = tmp_path_factory.mktemp("runs")
    procs = {}
    for (algo, mode), extra in SMOKE.items():
        args = ["--algo", algo, "--mode", mode, *COMMON, "--out", out, *extra]
        procs[algo, mode] = subprocess.Popen(
            [sys.executable, str(TRAIN), *map(str, args)],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    folders = {}
    for key, p in procs.items():
        stdout, stderr = p.communicate(timeout=300)
        assert p.returncode == 0, f"{key}: {stdout}\n{stderr}"
        folders[key] = out / f"{key[0]}_{key[1]}_seed0"
    return folders


def _fast_or_numpy():
    try:
        import contour_env.engine.compiled  # noqa: F401
    except ImportError:
        return "numpy"
    return "fast"


def _algo(name):
    return training.algorithms()[name]


# ---------------------------------------------------------------- smoke runs
@pytest.mark.slow
@pytest.mark.parametrize("key", list(SMOKE), ids=lambda k: "-".join(k))
def test_smoke_run_writes_a_complete_run_folder(runs, key):
    algo, mode = key
    folder = runs[key]
    for f in ("model.zip", "best_model.zip", "config.yaml", "learning_curve.csv"):
        assert (folder / f).is_file(), f
    assert (folder / "checkpoints" / "model_200_steps.zip").is_file()
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    assert cfg["status"] == "done" and cfg["algo"] == algo and cfg["mode"] == mode
    kw = cfg["env_kwargs"]
    assert kw["action_mode"] == mode and kw["controller"] == "CCCANTSMC"
    for k in ("agent_period", "obs_features", "residual_fraction"):
        assert k in kw
    assert "engine" not in kw and "scenario" not in kw
    # tri_nominal and circle_nominal are suite v1's: the run records the suite they belong to.
    assert cfg["seed"] == 0 and cfg["suite_version"] == 1 == cfg["suite"]["version"]
    (train,) = cfg["train_scenarios"]
    assert train["name"] == "tri_nominal" and train["hash"] == get_scenario("tri_nominal").hash
    assert train["engine"] == ("numpy" if "--engine" in SMOKE[key] else _fast_or_numpy())
    assert cfg["validation_scenarios"][0]["name"] == "circle_nominal"
    assert cfg["hyperparameters"]["policy_kwargs"]["net_arch"] == [16]
    assert set(cfg["versions"]) >= {"python", "numpy", "torch", "stable_baselines3", "gymnasium"}
    assert "commit" in cfg["git"] and cfg["wall_time_s"] > 0 and cfg["cli"]["algo"] == algo
    loaded = load_agent_config(str(folder / "model.zip"), trust_agent_code=True)  # our own
    assert loaded["algo"] == algo and loaded["name"] == f"{algo}_{mode}_seed0"
    model = _algo(algo).load(folder / "model.zip", device="cpu")
    assert model.num_timesteps == 200 == cfg["num_timesteps"]
    with open(folder / "learning_curve.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows] == [0, 200]
    assert {"ep_rew_mean", "val_score", "val_contour_rms_mm"} <= set(rows[0])
    if mode in ("residual", "gains"):  # untrained: the base controller itself
        assert float(rows[0]["val_score"]) == 1.0


@pytest.mark.slow
def test_resume_continues_the_step_count_and_the_replay_buffer(runs, tmp_path):
    first = runs["sac", "residual"] / "checkpoints" / "model_200_steps.zip"
    assert (first.parent / "model_replay_buffer_200_steps.pkl").is_file()
    r = cli(
        "--algo", "sac", "--mode", "residual", "--timesteps", "100", "--n-envs", "2",
        "--scenarios", "tri_nominal", "--eval-seeds", "0", "--engine", "numpy",
        "--checkpoint-freq", "0", "--out", tmp_path, "--name", "resumed", "--resume", first,
        "--hyperparams", *TINY_OFF,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    folder = tmp_path / "resumed_seed0"
    model = _algo("sac").load(folder / "model.zip", device="cpu")
    assert model.num_timesteps == 200 + 100
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    assert cfg["resumed"]["num_timesteps"] == 200 and cfg["resumed"]["replay_buffer"]
    model.load_replay_buffer(str(folder / "checkpoints" / "model_replay_buffer_300_steps.pkl"))
    assert model.replay_buffer.size() == 300 // 2  # rows of 2 envs: the old buffer continued


def test_resume_refuses_another_algorithm_or_action_mode_in_one_line(runs, tmp_path):
    """A PPO residual checkpoint resumed as SAC was a 28-line AttributeError from SB3 (and a
    run folder left behind); resumed as torque it went on as a torque policy without a word."""
    run = runs["ppo", "residual"]
    ckpt = run / "model.zip"
    common = ("--timesteps", "10", "--eval-seeds", "0", "--out", tmp_path / "r")
    for argv, said in (
        (("--algo", "sac", "--mode", "residual"), "trained algo 'ppo', this one --algo 'sac'; "
         "resume it with --algo ppo"),
        (("--algo", "ppo", "--mode", "torque"), "trained mode 'residual', this one --mode "
         "'torque'; resume it with --mode residual"),
    ):  # fmt: skip
        r = cli(*argv, "--resume", ckpt, *common)
        assert r.returncode == 2
        assert r.stderr.strip().splitlines() == [
            f"train.py: error: --resume {str(ckpt)!r}: its run "
            f"({str(run / 'config.yaml')!r}) {said}"
        ]
    assert not (tmp_path / "r").exists()
    # A checkpoint away from its run folder is checked when it loads: still one line, and
    # no run folder left
    lone = tmp_path / "lone.zip"
    lone.write_bytes(ckpt.read_bytes())
    r = cli("--algo", "sac", "--mode", "residual", "--resume", lone, *common)
    assert r.returncode == 2
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        f"train.py: error: --resume {str(lone)!r}: not a model sac can continue ("
    )
    assert not list((tmp_path / "r").glob("*"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--device", "cuda9"],
         "--device 'cuda9' is not a torch device; e.g. cpu, cuda, cuda:0, auto"),
        (["--hyperparams", "n_steps=abc"],
         "hyperparameter 'n_steps' must be a number (PPO's default is 2048), got 'abc'"),
        (["--hyperparams", "batch_size=true"],
         "hyperparameter 'batch_size' must be a number (PPO's default is 64), got True"),
    ],
)  # fmt: skip
def test_bad_device_and_hyperparameter_types_are_one_line_before_any_folder(
    argv, message, tmp_path
):
    r = cli_here("--algo", "ppo", "--mode", "residual", "--out", tmp_path / "r", *argv)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [f"train.py: error: {message}"]
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--seed", "0", "--seeds", "1", "2"],
         "give --seed or --seeds, not both: got --seed 0 and --seeds 1 2"),
        (["--export-model", "final"], "--export-model 'final' is for --export RUN_DIR AGENT_DIR"),
    ],
)  # fmt: skip
def test_options_a_run_would_drop_are_refused(argv, message, tmp_path):
    """--seed beside --seeds was dropped, --export-model without --export ignored."""
    with pytest.raises(training.UsageError) as exc:
        training.prepare(_args("--out", tmp_path, *argv))
    assert str(exc.value) == message
    assert training.prepare(_args("--out", tmp_path, "--seed", "3"))["seeds"] == [3]
    assert training.prepare(_args("--out", tmp_path))["seeds"] == [0]


def test_a_cuda_device_on_a_machine_without_one_is_one_line(tmp_path):
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    with pytest.raises(training.UsageError, match=r"^--device 'cuda': this torch has no CUDA"):
        training.prepare(_args("--out", tmp_path, "--device", "cuda"))


@pytest.mark.slow
def test_saved_model_reproduces_its_evaluation_exactly(runs):
    folder = runs["sac", "residual"]
    evals = json.loads((folder / "evaluations.json").read_text())
    assert evals[-1]["timesteps"] == 200
    recorded = evals[-1]["scenarios"]["circle_nominal"]["contour_rms"]
    sc = get_scenario("circle_nominal")
    a, _ = run_agent(str(folder / "model.zip"), sc, [10_000], trust_agent_code=True)
    b, _ = run_agent(str(folder / "model.zip"), sc, [10_000], trust_agent_code=True)
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    assert a.metrics["contour_rms"].tolist() == recorded


@pytest.mark.slow
def test_existing_run_folder_fails_in_one_line(runs):
    folder = runs["ppo", "residual"]
    r = cli("--algo", "ppo", "--mode", "residual", "--out", folder.parent, "--timesteps", "10")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "exists" in r.stderr and "--force" in r.stderr and str(folder) in r.stderr


@pytest.mark.slow
def test_recurrent_run_exports_as_a_safe_agent_that_scores_as_its_zip(runs, tmp_path):
    from contour_env.learn.safe_agent import load_safe_agent

    run = runs["recurrentppo", "residual"]
    dest = tmp_path / "agents" / "rppo"
    r = cli("--export", run, dest)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in dest.iterdir()) == [
        "agent.yaml", "config.yaml", "model.zip", "policy.safetensors",
    ]  # fmt: skip
    assert [p.name for p in dest.parent.iterdir()] == ["rppo"]  # no work folder left behind
    assert load_safe_agent(dest).spec["policy"]["kwargs"]["lstm_hidden_size"] == 8
    sc = get_scenario("circle_nominal").replace(duration_s=0.3)
    a, _ = run_agent(str(run / "best_model.zip"), sc, [3, 4], trust_agent_code=True)
    b, _ = run_agent(str(dest), sc, [3, 4])
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    again = cli("--export", run, dest)  # an existing folder is kept, in one line
    assert again.returncode == 2 and "exists; pass --force" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------- revalidation
@pytest.mark.slow
def test_revalidation_scores_every_checkpoint_and_ships_its_choice(runs, tmp_path):
    """contour_env.learn.revalidate: every checkpoint and best_model.zip on new seeds, the
    run's rule applied, the choice copied and exported; the scores are the validator's."""
    import shutil

    from contour_env.learn import revalidate as rv
    from contour_env.learn.validation import Validator
    from contour_env.learn.vec import engines_for

    run = tmp_path / "run"
    shutil.copytree(runs["ppo", "residual"], run)  # the module's run stays as it was
    assert rv.main([str(run), "--seeds", "2", "--first-seed", "30", "--write-model"]) == 0
    doc = json.loads((run / rv.OUT_FILE).read_text())
    names = [m["model"] for m in doc["models"]]
    assert names == [
        "checkpoints/model_100_steps.zip", "checkpoints/model_200_steps.zip", "best_model.zip",
    ]  # fmt: skip
    assert doc["seeds"] == 2 and doc["first_seed"] == 30 and doc["select"] == "score"
    # The same validator, run here on the final model (the 200-step checkpoint's weights).
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    kw = cfg["env_kwargs"]
    base = {"controller": kw["controller"], "controller_kwargs": kw.get("controller_kwargs")}
    val = Validator(["circle_nominal"], [30, 31], kw, engines_for(["circle_nominal"], kw, "fast"),
                    base=base)  # fmt: skip
    direct = val.evaluate(_algo("ppo").load(run / "model.zip", device="cpu"))
    assert doc["models"][1]["score"] == direct["score"]
    assert doc["models"][1]["chattering"] == direct["chattering"]
    # --select score: the lowest score of all, best_model.zip (the training's choice) included.
    low = min(doc["models"], key=lambda m: m["score"])
    assert doc["choice"] == low and doc["training_choice"]["model"] == "best_model.zip"
    assert doc["choice"]["score"] <= doc["training_choice"]["score"]
    assert (run / rv.MODEL_FILE).read_bytes() == (run / low["model"]).read_bytes()
    dest = tmp_path / "agent"
    r = cli("--export", run, dest, "--export-model", "revalidated")
    assert r.returncode == 0, r.stderr
    exported = yaml.safe_load((dest / "config.yaml").read_text())["exported"]
    assert exported["model"] == rv.MODEL_FILE and exported["timesteps"] == low["timesteps"]
    assert exported["revalidation"]["seeds"] == 2 and exported["val_score"] == low["score"]
    # Again without --force: one line, the file kept.
    before = (run / rv.OUT_FILE).read_text()
    again = subprocess.run(
        [sys.executable, "-m", "contour_env.learn.revalidate", str(run)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert again.returncode == 2 and len(again.stderr.strip().splitlines()) == 1
    assert "exists; give --force" in again.stderr and (run / rv.OUT_FILE).read_text() == before


@pytest.mark.slow
def test_validator_guard_counts_in_harm_alone(runs, tmp_path):
    """A Validator's guard scenarios: the score and chattering are the validation scenarios'
    alone; each guard ratio is the model's mean contour RMS over the base's, run apart; harm
    is the worst of both; and the revalidation's --guard-shapes is that guard."""
    import shutil

    from contour_env.learn import revalidate as rv
    from contour_env.learn.agents import ControllerPolicy
    from contour_env.learn.shapes import guard_scenarios
    from contour_env.learn.validation import Validator, _EvalPolicy
    from contour_env.learn.vec import engines_for

    run = runs["ppo", "residual"]
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    kw = cfg["env_kwargs"]
    base = {"controller": kw["controller"], "controller_kwargs": kw.get("controller_kwargs")}
    guard = list(guard_scenarios([get_scenario("tri_nominal")], 2, seed=1).values())
    engines = engines_for(["circle_nominal", *guard], kw, "fast")
    plain = Validator(["circle_nominal"], [30, 31], kw, engines, base=base)
    guarded = Validator(["circle_nominal"], [30, 31], kw, engines, base=base, guard=guard,
                        guard_seeds=[40])  # fmt: skip
    model = _algo("ppo").load(run / "model.zip", device="cpu")
    a, b = plain.evaluate(model), guarded.evaluate(model)
    assert b["score"] == a["score"] and b["chattering"] == a["chattering"]
    assert "guard_harm" not in a and sorted(b["guard_per_scenario"]) == [g.name for g in guard]
    law = ControllerPolicy(base["controller"], **(base["controller_kwargs"] or {}))
    for sc in guard:
        mine, _ = run_agent(_EvalPolicy(model, kw), sc, [40], engine=engines[sc.name])
        theirs, _ = run_agent(law, sc, [40], engine=engines[sc.name])
        ratio = np.mean(mine.metrics["contour_rms"]) / np.mean(theirs.metrics["contour_rms"])
        assert b["guard_per_scenario"][sc.name] == pytest.approx(ratio, rel=1e-12)
    assert b["guard_harm"] == max(b["guard_per_scenario"].values())
    assert b["harm"] == max(a["harm"], b["guard_harm"])
    worst = b["guard_harm_scenario"] if b["guard_harm"] > a["harm"] else a["harm_scenario"]
    assert b["harm_scenario"] == worst
    with pytest.raises(ValueError, match="guard scenarios need its base"):
        Validator(["circle_nominal"], [30], kw, engines, guard=guard)
    with pytest.raises(ValueError, match="are validation scenarios too"):
        Validator(["circle_nominal"], [30], kw, engines, base=base, guard=["circle_nominal"])
    # The revalidation: the same shapes (the run's train world, seed 1), in every row's harm.
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    args = [str(copy), "--seeds", "2", "--first-seed", "30", "--every", "2"]
    with pytest.raises(rv.UsageError, match="selects by --select score, which reads no harm"):
        rv.revalidate(copy, guard_shapes=2)  # the guard would change nothing
    cfg["cli"]["select"] = "no-harm"  # as if trained with --select no-harm
    (copy / "config.yaml").write_text(yaml.safe_dump(cfg))
    assert rv.main([*args, "--guard-shapes", "2", "--guard-seeds", "1", "--write-model"]) == 0
    doc = json.loads((copy / rv.OUT_FILE).read_text())
    assert doc["guard"]["shapes"] == 2 and doc["guard"]["seeds"] == 1
    assert sorted(doc["guard"]["scenarios"]) == sorted(g.name for g in guard)
    for row in doc["models"]:
        assert row["harm"] >= row["guard_harm"] and len(row["guard_per_scenario"]) == 2
    assert "--guard-shapes 2 --guard-seeds 1" in doc["command"]
    r = cli("--export", copy, tmp_path / "agent", "--export-model", "revalidated")
    assert r.returncode == 0, r.stderr
    rec = yaml.safe_load((tmp_path / "agent" / "config.yaml").read_text())["exported"]
    worst = doc["choice"]["guard_harm"], doc["choice"]["guard_harm_scenario"]
    assert rec["revalidation"]["guard"] == {
        "shapes": 2, "shape_seed": 1, "seeds": 1, "worst": worst[0], "worst_scenario": worst[1],
    }  # fmt: skip
    with pytest.raises(rv.UsageError, match="--guard-shapes must be an integer >= 0, got -1"):
        rv.revalidate(copy, guard_shapes=-1)
    cfg["shapes"] = {"count": 1, "seed": 3, "scenarios": []}
    cfg["cli"]["shape_seed"] = 3
    (copy / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(rv.UsageError, match="--guard-shape-seed 3 is the seed of the shapes"):
        rv.revalidate(copy, guard_shapes=2, guard_shape_seed=3)


def test_revalidation_rule_is_the_runs_own():
    from contour_env.learn.revalidate import choose

    rows = [
        {"model": "a", "score": 0.10, "harm": 1.20, "chattering": 0.9},  # harms
        {"model": "b", "score": 0.12, "harm": 1.01, "chattering": 1.02},  # chatters
        {"model": "c", "score": 0.13, "harm": 1.02, "chattering": 0.95},
    ]
    assert choose(rows, "score", 0.05, None)["model"] == "a"
    assert choose(rows, "no-harm", 0.05, None)["model"] == "b"
    assert choose(rows, "no-harm", 0.05, 0.0)["model"] == "c"
    # None within the bounds: the one that misses them by the least.
    assert choose(rows[:2], "no-harm", 0.05, 0.0)["model"] == "b"


def test_revalidation_refuses_what_it_cannot_do_in_one_line(tmp_path):
    from contour_env.learn import revalidate as rv

    with pytest.raises(rv.UsageError, match=r"^run folder '.*nonexist' does not exist$"):
        rv.revalidate(tmp_path / "nonexist")
    with pytest.raises(rv.UsageError, match="no config.yaml"):
        rv.revalidate(tmp_path)
    (tmp_path / "config.yaml").write_text(
        yaml.safe_dump({"algo": "ppo", "env_kwargs": {}, "validation_scenarios": [{"name": "x"}]})
    )
    with pytest.raises(rv.UsageError, match="saved no checkpoints.*--checkpoint-freq"):
        rv.revalidate(tmp_path)
    with pytest.raises(rv.UsageError, match="--seeds must be an integer >= 1, got 0"):
        rv.revalidate(tmp_path, n_seeds=0)
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"normalize": True}))
    with pytest.raises(rv.UsageError, match="normalises its observations"):
        rv.revalidate(tmp_path)
    r = cli("--export", tmp_path, tmp_path / "agent", "--export-model", "revalidated")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


_GOOD = "algo: ppo\nenv_kwargs: {}\nvalidation_scenarios: [{name: x}]\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a: [\n", "is not valid YAML: while parsing"),
        ("- 1\n- 2\n", "is not a mapping (got list); expected the config train/train.py"),
        ("algo: ppo\nvalidation_scenarios: [{name: x}]\n", "has no env_kwargs"),
        (_GOOD.replace("{}", "[1]"), "its env_kwargs is not a mapping (got list)"),
        (_GOOD.replace("ppo", "ppx"), "unknown algorithm 'ppx'"),
        (_GOOD.replace("{name: x}", "x"), "its validation_scenarios is not a list of mappings"),
        (_GOOD + "cli: 3\n", "its cli is not a mapping (got int)"),
    ],
)
def test_a_broken_run_config_is_one_line(tmp_path, capsys, text, message):
    from contour_env.learn import revalidate as rv

    (tmp_path / "config.yaml").write_text(text)
    assert rv.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"error: {str(tmp_path / 'config.yaml')!r}")
    assert message in err
    assert not (tmp_path / rv.OUT_FILE).exists()


def test_revalidation_names_a_negative_first_seed(tmp_path, capsys):
    from contour_env.learn import revalidate as rv

    (tmp_path / "config.yaml").write_text(_GOOD)
    assert rv.main([str(tmp_path), "--first-seed", "-5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --first-seed must be an integer >= 0, got -5"


def test_revalidation_names_a_file_given_for_its_run_folder(tmp_path):
    """A run's best_model.zip (or config.yaml) given for the run folder: it used to say the
    run folder 'does not exist'."""
    from contour_env.learn import revalidate as rv

    (tmp_path / "config.yaml").write_text(_GOOD)
    (tmp_path / "best_model.zip").write_bytes(b"PK")
    with pytest.raises(rv.UsageError) as err:
        rv.revalidate(tmp_path / "best_model.zip")
    assert str(err.value) == (
        f"{str(tmp_path / 'best_model.zip')!r} is a file, not a run folder; give the run folder "
        f"it lies in ({str(tmp_path)!r}?)"
    )


@pytest.mark.parametrize("flag", ["--seeds", "--guard-seeds"])
def test_revalidation_refuses_more_seeds_than_the_suite_allows(tmp_path, capsys, flag):
    """``--seeds 1000000000`` used to build the seed lists and run out of memory (the kernel
    killed it); now it is one line, as the leaderboard's --seeds, before anything is read."""
    from contour_env.learn import revalidate as rv
    from contour_env.model.scenarios import MAX_SEEDS

    (tmp_path / "config.yaml").write_text(_GOOD)
    argv = [str(tmp_path), flag, str(10**9)] + (["--guard-shapes", "1"] if "guard" in flag else [])
    assert rv.main(argv) == 2
    assert capsys.readouterr().err == f"error: {flag} must be at most {MAX_SEEDS}, got {10**9}\n"
    assert not (tmp_path / rv.OUT_FILE).exists()


@pytest.mark.parametrize("flag", ["--guard-seeds", "--guard-shape-seed"])
def test_revalidation_guard_options_need_guard_shapes(tmp_path, capsys, flag):
    """``--guard-seeds 5`` without ``--guard-shapes`` was ignored without a word (no guard ran),
    as train.py refuses it."""
    from contour_env.learn import revalidate as rv

    (tmp_path / "config.yaml").write_text(_GOOD)
    assert rv.main([str(tmp_path), flag, "5"]) == 2
    assert capsys.readouterr().err == f"error: {flag} 5 needs --guard-shapes N\n"


def test_revalidation_keeps_an_earlier_revalidated_model(tmp_path, capsys):
    """An existing revalidated_model.zip was replaced by --write-model without --force, and a
    revalidation without --write-model left it beside a revalidation.json naming another
    choice (which --export-model revalidated then recorded as its own)."""
    from contour_env.learn import revalidate as rv

    (tmp_path / "config.yaml").write_text(_GOOD)
    model = tmp_path / rv.MODEL_FILE
    model.write_bytes(b"an earlier choice")
    assert rv.main([str(tmp_path), "--write-model"]) == 2
    assert capsys.readouterr().err == f"error: {str(model)!r} exists; give --force to replace it\n"
    for argv in ([], ["--force"]):
        assert rv.main([str(tmp_path), *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {str(model)!r} is an earlier revalidation's choice")
        assert err.endswith("give --write-model --force to replace both, or move it away\n")
    assert model.read_bytes() == b"an earlier choice" and not (tmp_path / rv.OUT_FILE).exists()


def test_revalidation_skips_a_folder_named_like_a_checkpoint(tmp_path):
    """A folder ``checkpoints/model_3_steps.zip`` was taken for a checkpoint (a traceback,
    IsADirectoryError, after the others were scored)."""
    from contour_env.learn import revalidate as rv

    (tmp_path / "checkpoints" / "model_3_steps.zip").mkdir(parents=True)
    (tmp_path / "checkpoints" / "model_2_steps.zip").write_bytes(b"PK")
    assert rv._models(tmp_path, 1) == [("checkpoints/model_2_steps.zip", 2)]


def test_revalidation_names_a_checkpoint_it_cannot_load(tmp_path, capsys, monkeypatch):
    """A truncated checkpoint was ``error: Error: the file ... wasn't a zip-file`` (or, for
    other load failures, a traceback); now the line names the file and the algorithm."""
    from contour_env.learn import revalidate as rv
    from contour_env.learn import validation, vec

    class _Validator:  # nothing is simulated: the load fails first
        def __init__(self, *a, **k):
            pass

    monkeypatch.setattr(validation, "Validator", _Validator)
    monkeypatch.setattr(vec, "engines_for", lambda names, kw, engine: {})
    (tmp_path / "config.yaml").write_text(_GOOD)
    (tmp_path / "checkpoints").mkdir()
    bad = tmp_path / "checkpoints" / "model_10_steps.zip"
    bad.write_bytes(b"PK\x03\x04 truncated")
    assert rv.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {str(bad)!r} cannot be loaded as a ppo model: ")
    assert len(err.splitlines()) == 1 and not (tmp_path / rv.OUT_FILE).exists()


def test_revalidation_interrupted_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """Ctrl-C used to end in a traceback of whatever torch or the simulator was doing."""
    from contour_env.learn import revalidate as rv

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rv, "revalidate", interrupted)
    (tmp_path / "config.yaml").write_text(_GOOD)
    assert rv.main([str(tmp_path), "--write-model"]) == 130
    assert capsys.readouterr().err == f"error: interrupted; nothing written in {str(tmp_path)!r}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]


# ---------------------------------------------------------------- the base controller
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo", "recurrentppo"])
@pytest.mark.parametrize("mode", ["residual", "gains"])
def test_untrained_deterministic_policy_outputs_exactly_zero(algo, mode):
    cls = _algo(algo)
    tiny = TINY_PPO if "ppo" in algo else TINY_OFF
    file = training.hyperparams_file(algo, mode)  # none for recurrentppo: SB3's defaults
    raw = training.apply_overrides(training.load_hyperparams(file) if file.is_file() else {}, tiny)
    venv = training.make_train_env(
        ["tri_nominal"], 1, {"action_mode": mode}, {"tri_nominal": "numpy"}, seed=0
    )
    hp = training.resolve_hyperparams(algo, cls, raw, venv.action_space.shape[0])
    model = training.build_model(algo, venv, hp, seed=3, zero_init=True)
    obs = np.random.default_rng(1).uniform(-10, 10, (256, venv.observation_space.shape[0]))
    action, _ = model.predict(obs.astype(np.float32), deterministic=True)
    assert action.shape == (256, venv.action_space.shape[0])
    assert np.all(action == 0.0)


@pytest.mark.parametrize("mode", ["residual", "gains"])
def test_untrained_saved_model_scores_exactly_like_the_base_controller(tmp_path, mode):
    rc = training.main(
        ["--algo", "td3" if mode == "gains" else "sac", "--mode", mode, "--timesteps", "0",
         "--n-envs", "1", "--scenarios", "tri_nominal", "--eval-seeds", "0", "--engine", "numpy",
         "--checkpoint-freq", "0", "--out", str(tmp_path), "--name", "untrained",
         "--seeds", "0", "1", "--hyperparams", "policy_kwargs=dict(net_arch=[8])"]
    )  # fmt: skip
    assert rc == 0
    for seed in (0, 1):  # one run folder per seed
        cfg = yaml.safe_load((tmp_path / f"untrained_seed{seed}" / "config.yaml").read_text())
        assert cfg["seed"] == seed and cfg["status"] == "done"
    model = tmp_path / "untrained_seed1" / "model.zip"
    sc = get_scenario("tri_bias").replace(duration_s=0.5)
    res, share = run_agent(str(model), sc, [3, 4], trust_agent_code=True)  # trained here
    ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params))
    direct = simulate(sc, ctrl, [3, 4], engine="auto")  # as the leaderboard runs CCCANTSMC
    for k, v in direct.metrics.items():
        np.testing.assert_array_equal(res.metrics[k], v, err_msg=k)
    if mode == "residual":
        np.testing.assert_array_equal(share, 0.0)


# ---------------------------------------------------------------- bad arguments
def cli_here(*args) -> subprocess.CompletedProcess:
    """:func:`cli` in this process (``training.main``, what train/train.py calls for these
    options), for the bad-input lines: a new interpreter costs seconds to import torch and SB3.
    ``test_unknown_algorithm_fails_in_one_line_listing_the_valid_ones`` keeps the script."""
    import contextlib
    import io

    argv = list(map(str, args))
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = training.main(argv)
            except SystemExit as exc:  # argparse's own errors
                code = exc.code
    finally:
        os.chdir(cwd)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def _one_line_error(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def test_unknown_algorithm_fails_in_one_line_listing_the_valid_ones(tmp_path):
    line = _one_line_error(cli("--algo", "dqn", "--out", tmp_path))
    assert "'dqn'" in line and all(a in line for a in ("sac", "td3", "ppo"))
    assert not list(tmp_path.iterdir())


def test_yaml_key_sb3_does_not_accept_fails_in_one_line(tmp_path):
    conf = tmp_path / "bad.yml"
    conf.write_text("ContourTracking-v0:\n  n_timesteps: 100\n  learning_rat: 0.001\n")
    line = _one_line_error(cli_here("--algo", "sac", "--conf-file", conf, "--out", tmp_path / "r"))
    assert "'learning_rat'" in line and "SAC" in line and "learning_rate" in line
    assert not (tmp_path / "r").exists()


def test_cli_hyperparameter_override_is_checked_too(tmp_path):
    line = _one_line_error(
        cli_here("--algo", "ppo", "--hyperparams", "n_step=64", "--out", tmp_path / "r")
    )
    assert "'n_step'" in line and "PPO" in line


# ---------------------------------------------------------------- pieces
def test_policy_kwargs_literal_parser_needs_no_eval():
    import torch

    got = training.parse_literal(
        "dict(net_arch=dict(pi=[64, 64], vf=[32]), activation_fn=nn.ReLU, log_std_init=-2)"
    )
    assert got == {
        "net_arch": {"pi": [64, 64], "vf": [32]},
        "activation_fn": torch.nn.ReLU,
        "log_std_init": -2,
    }
    assert training.parse_literal("{'net_arch': [8], 'optimizer_class': th.optim.Adam}") == {
        "net_arch": [8],
        "optimizer_class": torch.optim.Adam,
    }
    for bad in ("__import__('os').system('true')", "dict(**x)", "open('f')", "os.system", "1 + 1"):
        with pytest.raises(training.UsageError):
            training.parse_literal(bad)


def test_overrides_are_yaml_and_reach_into_mappings():
    hp = {"policy_kwargs": "dict(net_arch=[64, 64])", "gamma": 0.99}
    out = training.apply_overrides(
        hp,
        [
            "gamma=0.9",
            "learning_rate=3e-4",
            "policy_kwargs.log_std_init=-1",
            "train_freq=[1, episode]",
        ],
    )
    assert out["gamma"] == 0.9 and out["policy_kwargs"] == {
        "net_arch": [64, 64],
        "log_std_init": -1,
    }
    res = training.resolve_hyperparams("sac", _algo("sac"), out, 2)
    assert res["algo_kwargs"]["learning_rate"] == 3e-4
    assert res["algo_kwargs"]["train_freq"] == (1, "episode")
    with pytest.raises(training.UsageError, match="key=value"):
        training.apply_overrides({}, ["gamma"])


@pytest.mark.parametrize(
    "path", HYPERPARAM_FILES, ids=lambda p: str(p.relative_to(ROOT / "agents" / "hyperparams"))
)
def test_shipped_hyperparameter_files_resolve(path):
    algo, mode = path.stem.split("_")
    if algo not in training.algorithms():
        pytest.skip(f"{algo} needs sb3-contrib")
    doc = yaml.safe_load(path.read_text())
    assert list(doc) == ["ContourTracking-v0"]
    entry = doc["ContourTracking-v0"]
    assert "env_kwargs" not in entry  # rl_zoo3 would hand it to the algorithm
    res = training.resolve_hyperparams(algo, _algo(algo), training.load_hyperparams(path), 2)
    assert res["n_timesteps"] > 0 and res["n_envs"] >= 1


def _zoo_resolution(path, algo, act_dim, log_folder):
    """What rl-baselines3-zoo itself hands the algorithm for a hyperparameter file: its
    ExperimentManager's reading and preprocessing (with its eval() of policy_kwargs, fine for
    the project's own files in a test), as ``python -m rl_zoo3.train --conf-file`` runs it."""
    import argparse
    import types

    from gymnasium import spaces
    from rl_zoo3.exp_manager import ExperimentManager

    em = ExperimentManager(
        argparse.Namespace(), algo, "ContourTracking-v0", str(log_folder), config=str(path)
    )
    hp, _ = em.read_hyperparameters()
    hp, env_wrapper, callbacks, vec_wrapper = em._preprocess_hyperparams(hp)
    assert env_wrapper is None and callbacks == [] and vec_wrapper is None
    env = types.SimpleNamespace(action_space=spaces.Box(-1.0, 1.0, (act_dim,)))
    hp = em._preprocess_action_noise(hp, {}, env)
    return em, hp


def _same_value(ours, zoo):
    if hasattr(zoo, "_sigma"):  # action noise
        assert type(ours) is type(zoo)
        np.testing.assert_array_equal(ours._mu, zoo._mu)
        np.testing.assert_array_equal(ours._sigma, zoo._sigma)
    elif callable(ours) or callable(zoo):  # schedules: the zoo makes constants ConstantSchedule
        for progress in (1.0, 0.5, 0.0):
            got = ours(progress) if callable(ours) else ours
            assert got == zoo(progress), progress
    else:
        assert ours == zoo and type(ours) is type(zoo)


@pytest.mark.parametrize(
    "path", HYPERPARAM_FILES, ids=lambda p: str(p.relative_to(ROOT / "agents" / "hyperparams"))
)
def test_shipped_hyperparameter_files_resolve_as_rl_zoo_resolves_them(path, tmp_path):
    from contour_env.envs.env import make_config

    algo, mode = path.stem.split("_")
    act_dim = (
        len(make_config(scenario="tri_nominal", action_mode=mode).gains) if mode == "gains" else 2
    )
    em, zoo = _zoo_resolution(path, algo, act_dim, tmp_path)
    ours = training.resolve_hyperparams(algo, _algo(algo), training.load_hyperparams(path), act_dim)
    assert ours["policy"] == zoo.pop("policy")
    assert set(ours["algo_kwargs"]) == set(zoo)
    for key, value in zoo.items():
        _same_value(ours["algo_kwargs"][key], value)
    assert (ours["n_timesteps"], ours["n_envs"]) == (em.n_timesteps, em.n_envs)
    assert ours["normalize"] == em.normalize is False
    assert not list(tmp_path.iterdir())  # the zoo's manager wrote nothing


def test_lin_schedules_are_rl_zoos_and_reach_the_model(tmp_path):
    conf = tmp_path / "lin.yml"
    conf.write_text(
        "ContourTracking-v0:\n  learning_rate: lin_7.5e-4\n  clip_range: lin_0.2\n"
        "  n_steps: 16\n  batch_size: 16\n  policy_kwargs: dict(net_arch=[4])\n"
    )
    hp = training.resolve_hyperparams("ppo", _algo("ppo"), training.load_hyperparams(conf), 2)
    lr = hp["algo_kwargs"]["learning_rate"]
    assert type(lr).__module__ == "rl_zoo3.utils"
    assert lr(0.5) == 0.5 * 7.5e-4 and lr(1.0) == 7.5e-4 and lr(0.0) == 0.0
    venv = training.make_train_env(["tri_nominal"], 1, {}, {"tri_nominal": "numpy"}, seed=0)
    model = training.build_model("ppo", venv, hp, seed=0)
    assert model.lr_schedule(0.25) == pytest.approx(0.25 * 7.5e-4, rel=1e-12)
    assert model.clip_range(0.5) == pytest.approx(0.1, rel=1e-12)
    config = training._resolved_algo_kwargs(_algo("ppo"), model, hp)
    assert config["learning_rate"] == "lin_0.00075" and config["clip_range"] == "lin_0.2"
    for bad in ("lin_fast", "lin_1_2"):
        with pytest.raises(training.UsageError, match=f"'learning_rate': bad schedule '{bad}'"):
            training.resolve_hyperparams("ppo", _algo("ppo"), {"learning_rate": bad}, 2)


def test_scenarios_are_spread_round_robin_and_seeded():
    engines = {"tri_nominal": "numpy", "tri_loe": "numpy"}
    make = lambda: training.make_train_env(["tri_nominal", "tri_loe"], 3, {}, engines, seed=5)  # noqa: E731
    a, b = make(), make()
    assert a.venv.env_scenario == ["tri_nominal", "tri_loe", "tri_nominal"]
    assert a.get_attr("scenario_name") == a.venv.env_scenario
    oa, ob = a.reset(), b.reset()
    np.testing.assert_array_equal(oa, ob)
    act = np.full((3, 2), 0.1, np.float32)
    for _ in range(3):
        sa, sb = a.step(act), b.step(act)
    np.testing.assert_array_equal(sa[0], sb[0])
    np.testing.assert_array_equal(sa[1], sb[1])
    assert not np.array_equal(oa[0], oa[2])  # different seeds of one scenario
    with pytest.raises(training.UsageError, match="fewer than"):
        training.make_train_env(["tri_nominal", "tri_loe"], 1, {}, engines, seed=0)


def _args(*argv):
    return training.build_parser().parse_args(["--algo", "ppo", *map(str, argv)])


def test_named_base_controller_is_expanded_into_the_env_kwargs(tmp_path):
    from contour_env.bench.leaderboard import agent_method
    from contour_env.learn.agents import named_controllers

    named = named_controllers(1)  # tri_nominal, circle_nominal: suite v1's, so its tuned gains
    if "CCCANTSMC-tuned" not in named:
        pytest.skip("agents/cccantsmc_tuned.yaml is not shipped")
    controller, params = named["CCCANTSMC-tuned"]
    args = _args("--controller", "CCCANTSMC-tuned", "--out", tmp_path, "--scenarios",
                 "tri_nominal", "--val-scenarios", "circle_nominal")  # fmt: skip
    s = training.prepare(args)
    assert s["base"] == "CCCANTSMC-tuned"
    assert s["env_kwargs"]["controller"] == controller
    assert s["env_kwargs"]["controller_kwargs"] == params  # copied exactly
    # An explicit controller_kwargs entry wins over the named configuration.
    args = _args("--controller", "CCCANTSMC-tuned", "--out", tmp_path,
                 "--env-kwargs", "controller_kwargs={kp_c: 7.0}")  # fmt: skip
    assert training.prepare(args)["env_kwargs"]["controller_kwargs"]["kp_c"] == 7.0
    # The leaderboard's do-no-harm base of such an agent is the named configuration.
    folder = tmp_path / "agent"
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"")
    cfg = {"name": "x", "algo": "ppo", "base": "CCCANTSMC-tuned", "env_kwargs": s["env_kwargs"]}
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    assert agent_method(str(folder / "model.zip"), trusted=True).base == "CCCANTSMC-tuned"


def test_the_default_hyperparameter_file_is_the_runs_suites_own(tmp_path):
    """On v2 a run reads agents/hyperparams/v2/<algo>_<mode>.yml where there is one (the shipped
    v2 agents' file: one env per v2 train scenario), else the common file; on v1 the common."""
    hp_dir = training.HYPERPARAMS_DIR
    own = hp_dir / "v2" / "ppo_residual.yml"
    assert own.is_file() and training.hyperparams_file("ppo", "residual", 2) == own
    assert training.hyperparams_file("ppo", "residual", 1) == hp_dir / "ppo_residual.yml"
    assert training.hyperparams_file("sac", "residual", 2) == hp_dir / "sac_residual.yml"
    s = training.prepare(_args("--out", tmp_path))  # default suite: v2
    assert Path(s["conf_file"]) == own
    n_train = len(scenarios_in_split("train", suite=2))
    assert s["hp"]["n_envs"] == n_train == training.load_hyperparams(own)["n_envs"]
    s1 = training.prepare(_args("--out", tmp_path, "--suite", "v1"))
    assert Path(s1["conf_file"]) == hp_dir / "ppo_residual.yml"
    rec = training.prepare(_args("--out", tmp_path, "--algo", "recurrentppo"))
    assert Path(rec["conf_file"]) == hp_dir / "v2" / "recurrentppo_residual.yml"


def test_env_kwargs_read_exponent_numbers_as_numbers(tmp_path):
    """PyYAML reads 1e-3 as the string '1e-3' (YAML 1.1 floats need a dot), which the env
    refuses where a number goes; the hand-written inputs read it as 0.001."""
    from contour_env.learn import yamltext

    assert yamltext.load("1e-3") == 0.001 and yamltext.load("-5E+2") == -500.0
    assert yamltext.load("{a: [1e-3, 2, '1e-3', 1e, true]}") == {
        "a": [0.001, 2, "1e-3", "1e", True]
    }
    assert yaml.safe_load("1e-3") == "1e-3"  # what the plain loader does
    args = _args("--out", tmp_path, "--env-kwargs", "max_contour_error_m=4e-3",
                 "reward_weights={contour: 2e0}")  # fmt: skip
    kw = training.prepare(args)["env_kwargs"]
    assert kw["max_contour_error_m"] == 0.004 and kw["reward_weights"]["contour"] == 2.0
    hp = training.apply_overrides({}, ["learning_rate=3e-4", "env_kwargs.residual_max_nm=5e1"])
    assert hp == {"learning_rate": 3e-4, "env_kwargs": {"residual_max_nm": 50.0}}
    f = tmp_path / "hp.yml"
    f.write_text("ContourTracking-v0:\n  learning_rate: 1e-3\n")
    assert training.load_hyperparams(f) == {"learning_rate": 0.001}


def test_a_key_given_twice_in_an_inline_mapping_is_one_line(tmp_path):
    """``{contour: 1, contour: 2}`` once kept the last value (PyYAML), and then, with duplicate
    keys refused by the loader, fell back to the text itself."""
    with pytest.raises(training.UsageError) as exc:
        training.prepare(
            _args("--out", tmp_path, "--env-kwargs", "reward_weights={contour: 1, contour: 2}")
        )
    assert str(exc.value) == (
        "--env-kwargs 'reward_weights={contour: 1, contour: 2}': duplicate key 'contour', "
        "first given on line 1 (line 1, column 14)"
    )
    with pytest.raises(training.UsageError, match=r"^--hyperparams 'policy_kwargs=\{a: 1, a: 2\}'"):
        training.apply_overrides({}, ["policy_kwargs={a: 1, a: 2}"])


def test_reward_scale_base_divides_each_scenarios_reward_by_the_base_rms():
    engines = {"tri_nominal": "numpy", "tri_lag": "numpy"}
    names = list(engines)
    rms = training.base_contour_rms(names, {}, engines)
    # The base controller's contour RMS, computed directly.
    for n in names:
        sc = get_scenario(n)
        ctrl = make_controller("CCCANTSMC", TwoLinkArm(sc.params), sc.dt)
        res = simulate(sc, ctrl, training.REWARD_SCALE_SEEDS, engine="numpy")
        assert rms[n] == pytest.approx(float(np.mean(res.metrics["contour_rms"])), rel=1e-12)
    from contour_env.envs.env import DEFAULT_REWARD_WEIGHTS

    per = {
        n: {"reward_weights": {k: v / (rms[n] * 1e3) for k, v in DEFAULT_REWARD_WEIGHTS.items()}}
        for n in names
    }
    plain = training.make_train_env(names, 2, {}, engines, seed=3)
    scaled = training.make_train_env(names, 2, {}, engines, seed=3, per_scenario=per)
    plain.reset(), scaled.reset()
    act = np.full((2, 2), 0.2, np.float32)
    for _ in range(4):
        r0 = plain.step(act)[1]
        r1 = scaled.step(act)[1]
    f = np.array([1.0 / (rms[n] * 1e3) for n in names])
    np.testing.assert_allclose(r1, r0 * f, rtol=3e-7)  # SB3 VecEnv rewards are float32
    assert abs(f[0] - f[1]) > 0.1 * f[0]  # the two scenarios really are scaled differently
    # The squared contour term (mm^2) is scaled by the square: a reward of S alone comes out
    # as (C / the base's RMS in mm)^2.
    sq = {k: 0.0 for k in DEFAULT_REWARD_WEIGHTS}
    sq["contour_sq"] = 1.0
    kw = {"reward_weights": sq}
    per = {n: {"reward_weights": training.base_scaled_weights(sq, rms[n])} for n in names}
    plain = training.make_train_env(names, 2, kw, engines, seed=3)
    scaled = training.make_train_env(names, 2, kw, engines, seed=3, per_scenario=per)
    plain.reset(), scaled.reset()
    for _ in range(4):
        r0 = plain.step(act)[1]
        r1 = scaled.step(act)[1]
    assert np.all(r0 < 0)
    np.testing.assert_allclose(r1, r0 * f * f, rtol=3e-7)
    w = training.base_scaled_weights({"contour": 1.0, "joint": 0.1, "contour_sq": 1.0}, 2e-3)
    assert w == pytest.approx({"contour": 0.5, "joint": 0.05, "contour_sq": 0.25}, rel=1e-15)


def test_unknown_reward_scale_fails_in_one_line(tmp_path):
    r = cli_here("--algo", "ppo", "--reward-scale", "mean", "--out", tmp_path)
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.endswith("--reward-scale 'mean' is unknown; valid: none, base")


def test_a_rollout_shorter_than_an_episode_is_warned_about(tmp_path):
    # The training envs start together and run in step, so n_steps below the episode's agent
    # steps gives every rollout the same slice of every episode (PPO learned nothing so).
    period = training.prepare(_args("--out", tmp_path))["env_kwargs"]["agent_period"]
    train = scenarios_in_split("train", suite=SUITE_VERSION)
    length = max(-(-get_scenario(n).n_ticks // period) for n in train)
    short = training.prepare(_args("--out", tmp_path, "--hyperparams", f"n_steps={length - 1}"))
    (note,) = [n for n in short["notes"] if n.startswith("warning: n_steps")]
    assert f"n_steps {length - 1} is shorter than an episode ({length} agent steps" in note
    assert f"prefer n_steps = {length}" in note
    for argv in (
        ("--hyperparams", f"n_steps={length}"),
        ("--hyperparams", f"n_steps={2 * length}", "--n-envs", "16"),
    ):
        assert not [n for n in training.prepare(_args("--out", tmp_path, *argv))["notes"]
                    if "n_steps" in n]  # fmt: skip
    sac = training.build_parser().parse_args(["--algo", "sac", "--out", str(tmp_path)])
    assert not [n for n in training.prepare(sac)["notes"] if "n_steps" in n]  # n-step returns
    # --shapes: episodes of several lengths; the note counts the scenarios whose are longer.
    mixed = training.prepare(_args("--out", tmp_path, "--shapes", "8", "--n-envs", "16"))
    lengths = [-(-sc.n_ticks // period) for sc in mixed["shapes"].values()]
    lengths += [-(-get_scenario(n).n_ticks // period) for n in train]
    assert len(set(lengths)) > 1
    n_steps = min(lengths)
    argv = ("--shapes", "8", "--n-envs", "16", "--hyperparams", f"n_steps={n_steps}")
    (note,) = [n for n in training.prepare(_args("--out", tmp_path, *argv))["notes"]
               if n.startswith("warning: n_steps")]  # fmt: skip
    longer = sum(v > n_steps for v in lengths)
    assert f"({max(lengths)} agent steps of" in note
    assert f"{longer} of the {len(lengths)} training scenarios have longer episodes" in note


def test_q0_spread_widens_the_training_starts_only(tmp_path):
    s = training.prepare(_args("--q0-spread", "0.25", "--out", tmp_path))
    assert s["q0_spread"] == 0.25
    assert training.prepare(_args("--out", tmp_path))["q0_spread"] is None
    sc = get_scenario("tri_nominal")
    wide = [sc.replace(q0_spread_rad=0.25)]
    engines = {"tri_nominal": "numpy"}
    venv = training.make_train_env(wide, 8, {}, engines, seed=0)
    e0 = venv.reset()[:, 0:2] * 0.1  # joint error at t = 0: q0 - the reference's start [rad]
    assert np.max(np.abs(e0)) <= 0.25 + 1e-6
    assert np.max(np.abs(e0)) > 0.1  # the suite's own spread is 0.02 rad
    narrow = training.make_train_env(["tri_nominal"], 8, {}, engines, seed=0).reset()[:, 0:2]
    assert np.max(np.abs(narrow * 0.1)) <= 0.02 + 1e-6
    # The reward scale is measured on the scenarios trained on.
    rms_wide = training.base_contour_rms(wide, {}, engines)["tri_nominal"]
    rms = training.base_contour_rms(["tri_nominal"], {}, engines)["tri_nominal"]
    assert rms_wide > 3 * rms


@pytest.mark.parametrize("value", ["-0.1", "1.5", "nan"])
def test_bad_q0_spread_fails_in_one_line(tmp_path, value):
    r = cli_here("--algo", "ppo", "--q0-spread", value, "--out", tmp_path)
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.endswith(f"--q0-spread must lie in [0, 1] rad, got {float(value)}")


# ---------------------------------------------------------------- the suite of a run
def test_suite_picks_the_splits_and_the_tuned_base_and_is_recorded(tmp_path):
    from contour_env.learn.agents import named_controllers
    from contour_env.model.scenarios import get_suite, scenarios_in_split

    for version in (1, 2):
        args = _args("--suite", f"v{version}", "--controller", "CCCANTSMC-tuned", "--out", tmp_path)
        s = training.prepare(args)
        assert s["train"] == scenarios_in_split("train", suite=version)
        assert s["val"] == scenarios_in_split("validation", suite=version)
        assert (
            s["env_kwargs"]["controller_kwargs"] == named_controllers(version)["CCCANTSMC-tuned"][1]
        )  # that suite's tuned gains
        rec, suite = s["suite"], get_suite(version)
        assert rec["version"] == version and rec["hash"] == suite.hash
        assert rec["scenario_hashes"] == {n: sc.hash for n, sc in suite.scenarios.items()}
    assert named_controllers(1)["CCCANTSMC-tuned"] != named_controllers(2)["CCCANTSMC-tuned"]
    # Without --suite: the default suite (v2), or the one suite holding the named scenarios.
    assert training.prepare(_args("--out", tmp_path))["suite"]["version"] == SUITE_VERSION == 2
    args = _args("--out", tmp_path, "--scenarios", "tri_loe", "--val-scenarios", "tri_lag")
    assert training.prepare(args)["suite"]["version"] == 1
    args = _args(
        "--out", tmp_path, "--scenarios", "tri_loe", "--val-scenarios", "tri_slow_drive_v2"
    )
    assert training.prepare(args)["suite"] is None  # spans suites: none recorded


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--suite", "v3"], "--suite 'v3' is unknown; valid: v1, v2"),
        (
            ["--suite", "v1", "--scenarios", "tri_nominal_v2"],
            "--scenarios: 'tri_nominal_v2' is a scenario of suite v2, not of --suite v1",
        ),
    ],
)
def test_bad_suite_fails_in_one_line(tmp_path, argv, expected):
    r = cli_here("--algo", "ppo", "--out", tmp_path, *argv)
    assert _one_line_error(r) == f"train.py: error: {expected}"


@pytest.mark.slow
def test_history_agent_trains_exports_and_evaluates_with_its_stacked_observation(tmp_path):
    """train.py with obs_history and the optional features: the model sees K frames, the
    exported safe agent records them and the suite, and run_agent scores it like the zip."""
    from contour_env.envs.env import ContourTrackingEnv
    from contour_env.learn.safe_agent import main as safe_main
    from contour_env.model.scenarios import get_suite

    feats = "[joint_error, contour_error, k_hat, sliding, base_torque, saturation]"
    r = cli(
        "--algo", "ppo", "--mode", "residual", "--suite", "v2", "--timesteps", "100",
        "--n-envs", "1", "--scenarios", "tri_nominal_v2", "--val-scenarios", "tri_slow_drive_v2",
        "--eval-seeds", "1", "--checkpoint-freq", "0", "--no-progress-bar", "--out", tmp_path,
        "--name", "hist", "--engine", "numpy", "--eval-engine", "numpy", "--hyperparams", *TINY_PPO,
        "--env-kwargs", "obs_history=3", f"obs_features={feats}",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    run = tmp_path / "hist_seed0"
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["env_kwargs"]["obs_history"] == 3 and cfg["suite"]["version"] == 2
    frame = ContourTrackingEnv(
        "tri_nominal_v2", obs_features=cfg["env_kwargs"]["obs_features"], engine="numpy"
    ).observation_space.shape[0]
    model = _algo("ppo").load(run / "model.zip", device="cpu")
    assert model.observation_space.shape == (3 * frame,)
    agent = tmp_path / "agent"
    assert safe_main(["--export", str(run), str(agent), "--export-model", "final"]) == 0
    spec = yaml.safe_load((agent / "agent.yaml").read_text())
    assert spec["env_kwargs"]["obs_history"] == 3
    assert spec["suite"]["version"] == 2 and spec["suite"]["hash"] == get_suite(2).hash
    sc = get_scenario("tri_slow_drive_v2").replace(duration_s=0.2)
    safe = run_agent(str(agent), sc, [0, 1], engine="numpy")
    trusted = run_agent(str(run / "model.zip"), sc, [0, 1], trust_agent_code=True, engine="numpy")
    for k, v in trusted.metrics.items():
        np.testing.assert_array_equal(safe.metrics[k], v, err_msg=k)


@pytest.mark.slow
def test_gains_agent_trains_on_v2_with_the_fused_step(tmp_path):
    """The v2 gains path as shipped (agents/hyperparams/v2/ppo_gains.yml, the v2 tuned base) on
    the compiled engine, whose env step is the fused one: a smoke run that writes a run folder
    recording suite v2, gains mode and the tuned base's gains."""
    from contour_env.learn.agents import named_controllers

    r = cli(
        "--algo", "ppo", "--mode", "gains", "--suite", "v2",
        "--conf-file", str(ROOT / "agents" / "hyperparams" / "v2" / "ppo_gains.yml"),
        "--controller", "CCCANTSMC-tuned", "--timesteps", "64", "--n-envs", "2",
        "--scenarios", "tri_nominal_v2", "circle_bias_v2", "--val-scenarios", "tri_slow_drive_v2",
        "--eval-seeds", "1", "--checkpoint-freq", "0", "--no-progress-bar", "--out", tmp_path,
        "--name", "gains", "--engine", "fast", "--eval-engine", "fast", "--hyperparams", *TINY_PPO,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    cfg = yaml.safe_load((tmp_path / "gains_seed0" / "config.yaml").read_text())
    assert cfg["suite"]["version"] == 2
    assert cfg["env_kwargs"]["action_mode"] == "gains"
    assert cfg["env_kwargs"]["controller_kwargs"] == named_controllers(2)["CCCANTSMC-tuned"][1]
    assert (tmp_path / "gains_seed0" / "model.zip").exists()


# ---------------------------------------------------------------- --select no-harm
class _FakeModel:
    """What Run._validate needs of a model: num_timesteps and save()."""

    def __init__(self):
        self.num_timesteps = 0
        self.saved: list[int] = []

    def save(self, path):
        self.saved.append(self.num_timesteps)


class _ScriptedValidator:
    """Returns the given (score, harm[, chattering]) tuples, one per evaluation."""

    seeds = [0]
    seconds = 0.0

    def __init__(self, pairs):
        self.pairs = list(pairs)

    def evaluate(self, model, vecnorm=None):
        score, harm, *chat = self.pairs.pop(0)
        ev = {"score": score, "contour_rms_mean": 1e-3, "scenarios": {"a": {}}, "eval_s": 0.0,
              "harm": harm, "harm_scenario": "a"}  # fmt: skip
        return ev | ({"chattering": chat[0]} if chat else {})


@pytest.mark.parametrize(
    ("select", "picked"),
    [
        ("score", [0, 2]),  # every new lowest score, harm or not
        ("no-harm", [0, 1, 3]),  # step 2 scores best but is 8 % worse than the base somewhere
    ],
)
def test_select_no_harm_skips_models_worse_than_the_base_on_a_scenario(tmp_path, select, picked):
    from contour_env.learn.runs import Run

    # (score, worst-scenario ratio to the base): an ineligible model first (while none is
    # eligible, the smallest ratio wins), an eligible one (beats any ineligible one), a better
    # but ineligible one, a better eligible one (at the 5 % limit) and a worse eligible one.
    pairs = [(0.20, 1.10), (0.21, 1.04), (0.15, 1.08), (0.19, 1.05), (0.25, 1.01)]
    run = Run(tmp_path, _ScriptedValidator(pairs), 0.0, select=select)
    model = _FakeModel()
    for step in range(len(pairs)):
        model.num_timesteps = step
        run.evaluate(model)
    assert model.saved == picked
    assert run.best_step == picked[-1]
    rows = list(csv.DictReader((tmp_path / "learning_curve.csv").open()))
    assert [float(r["val_harm"]) for r in rows] == [p[1] for p in pairs]


@pytest.mark.parametrize(
    ("tol", "picked"),
    [
        (None, [0, 2, 3]),  # chattering not required: every new lowest score
        (0.0, [0, 1, 3]),  # step 2 scores better but chatters 4 % more than the base
        (0.05, [0, 1, 2, 3]),
    ],
)
def test_chattering_tol_also_requires_the_base_s_chattering(tmp_path, tol, picked):
    from contour_env.learn.runs import Run

    # (score, worst ratio, chattering / base): an ineligible one (chattering 1.3; while none
    # is eligible, the least excess over either bound wins), an eligible one, a better one
    # that chatters 4 % more than the base, a better one at the bound, a worse one.
    trips = [(0.20, 1.00, 1.30), (0.21, 1.00, 0.99), (0.15, 1.01, 1.04), (0.14, 1.05, 1.00),
             (0.25, 1.0, 0.9)]  # fmt: skip
    run = Run(tmp_path, _ScriptedValidator(trips), 0.0, select="no-harm", chattering_tol=tol)
    model = _FakeModel()
    for step in range(len(trips)):
        model.num_timesteps = step
        run.evaluate(model)
    assert model.saved == picked
    assert run.best_chattering == trips[picked[-1]][2]
    rows = list(csv.DictReader((tmp_path / "learning_curve.csv").open()))
    assert [float(r["val_chattering"]) for r in rows] == [t[2] for t in trips]


@pytest.mark.parametrize("select", ["score", "no-harm"])
def test_a_tie_keeps_the_earlier_model(tmp_path, select):
    """Equal keys: training keeps the first model, as the revalidation's ``min`` does (one
    rule for both)."""
    from contour_env.learn.revalidate import choose
    from contour_env.learn.runs import Run

    pairs = [(0.2, 1.0), (0.2, 1.0), (0.3, 1.0)]
    run = Run(tmp_path, _ScriptedValidator(pairs), 0.0, select=select)
    model = _FakeModel()
    for step in range(len(pairs)):
        model.num_timesteps = step
        run.evaluate(model)
    assert model.saved == [0] and run.best_step == 0
    rows = [{"model": i, "score": s, "harm": h} for i, (s, h) in enumerate(pairs)]
    assert choose(rows, select, 0.05, None)["model"] == 0


def test_validations_fall_every_eval_freq_timesteps():
    """``--eval-freq N``: a validation each time N more timesteps have passed since the last
    one (at N, 2N, ...; with 2 envs a step adds 2), not one step late."""
    from contour_env.learn.runs import TrainingMonitor

    class _Run:
        at: list[int] = []

        def evaluate(self, model, logger=None):
            self.at.append(model.num_timesteps)

    run, model = _Run(), _FakeModel()
    model.logger = None  # what the callback hands the run's evaluate
    mon = TrainingMonitor(run, eval_freq=4, deadline=None)
    mon.model = model  # no SB3 model: only what _on_step reads
    mon.num_timesteps = 0
    mon._on_training_start()
    for _ in range(8):
        model.num_timesteps += 2
        mon.num_timesteps = model.num_timesteps
        assert mon._on_step()
    assert run.at == [4, 8, 12, 16]


def test_select_no_harm_and_env_weights_smoke_run(tmp_path):
    """A short run with both options; zero-init makes the untrained policy the base, so its
    worst ratio to the base is exactly 1."""
    rc = training.main(
        ["--algo", "ppo", "--mode", "residual", "--suite", "v2", "--controller", "CCCANTSMC-tuned",
         "--scenarios", "tri_nominal_v2", "circle_bias_v2", "--env-weights", "circle_bias_v2=2",
         "--val-scenarios", "tri_loe_v2", "circle_nominal_v2", "--timesteps", "128",
         "--n-envs", "3", "--eval-seeds", "2", "--select", "no-harm", "--checkpoint-freq", "0",
         "--chattering-tol", "0", "--out", str(tmp_path), "--name", "nh", "--hyperparams",
         "n_steps=64", "batch_size=64"]
    )  # fmt: skip
    assert rc == 0
    cfg = yaml.safe_load((tmp_path / "nh_seed0" / "config.yaml").read_text())
    assert cfg["status"] == "done" and cfg["num_timesteps"] == 192  # one rollout of 3 x 64
    assert cfg["env_scenarios"] == ["tri_nominal_v2", "circle_bias_v2", "circle_bias_v2"]
    assert cfg["env_weights"] == {"circle_bias_v2": 2}
    assert cfg["best"]["select"] == "no-harm" and cfg["best"]["chattering_tol"] == 0.0
    evals = json.loads((tmp_path / "nh_seed0" / "evaluations.json").read_text())
    assert evals[0]["timesteps"] == 0 and evals[0]["harm"] == 1.0
    assert evals[0]["chattering"] == 1.0  # the untrained policy is the base
    for name, per in evals[0]["scenarios"].items():
        assert per["contour_rms"] == per["base_contour_rms"], name
        assert per["chattering"] == per["base_chattering"], name
        assert evals[0]["harm_per_scenario"][name] == 1.0
    # The chattering figure is the leaderboard's scale: the geometric mean of the ratios.
    last = evals[-1]
    ratios = [np.mean(p["chattering"]) / np.mean(p["base_chattering"])
              for p in last["scenarios"].values()]  # fmt: skip
    assert last["chattering"] == pytest.approx(float(np.exp(np.mean(np.log(ratios)))), rel=1e-12)
    rows = list(csv.DictReader((tmp_path / "nh_seed0" / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [0, 192]
    assert all(float(r["val_harm"]) > 0 for r in rows)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--select", "best"], "--select 'best' is unknown; valid: score, no-harm"),
        (["--select", "no-harm", "--mode", "torque"], "--select no-harm needs a base controller"),
        (["--harm-tol", "-0.1"], "--harm-tol must be a number >= 0, got -0.1"),
        (["--chattering-tol", "0.1"], "--chattering-tol needs --select no-harm"),
        (
            ["--select", "no-harm", "--mode", "residual", "--chattering-tol", "-1"],
            "--chattering-tol must be a number >= 0, got -1.0",
        ),  # fmt: skip
        (["--max-minutes", "0"], "--max-minutes must be a number > 0, got 0.0"),
        (["--max-minutes", "-1"], "--max-minutes must be a number > 0, got -1.0"),
        (["--max-minutes", "nan"], "--max-minutes must be a number > 0, got nan"),
        (["--name", ""], "--name '': use letters, digits and _ . + - only"),
    ],
)
def test_bad_selection_budget_and_name_options_fail_in_one_line(tmp_path, argv, needle):
    line = _one_line_error(cli_here("--algo", "ppo", *argv, "--out", tmp_path))
    assert needle in line
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--seed", "-1"], "--seed must be an integer in [0, 2**32 - 1], got -1"),
        (["--seed", str(2**32)], f"--seed must be an integer in [0, 2**32 - 1], got {2**32}"),
        (["--seeds", "0", "-2"], "--seeds must be an integer in [0, 2**32 - 1], got -2"),
        (["--n-envs", "0"], "--n-envs must be >= 1, got 0"),
        (["--eval-first-seed", "-5"], "--eval-first-seed must be >= 0, got -5"),
    ],
)
def test_bad_seeds_and_counts_are_refused_before_anything_is_built(argv, needle):
    """These once reached numpy's seeding (a traceback, after the run folder was made) or, for
    --n-envs 0, silently meant the default."""
    with pytest.raises(training.UsageError) as exc:
        training.prepare(_args(*argv))
    assert str(exc.value) == needle


def test_a_bad_seed_leaves_no_run_folder_and_out_must_be_a_folder(tmp_path):
    line = _one_line_error(cli_here("--algo", "ppo", "--seed", "-1", "--out", tmp_path))
    assert line.endswith("--seed must be an integer in [0, 2**32 - 1], got -1")
    assert not list(tmp_path.iterdir())
    (tmp_path / "file").write_text("kept")
    with pytest.raises(training.UsageError, match=r"^--out '.*file' is a file; expected the"):
        training.prepare(_args("--out", tmp_path / "file"))
    sub = tmp_path / "file" / "sub"
    with pytest.raises(training.UsageError) as exc:
        training.prepare(_args("--out", sub))
    assert str(exc.value) == (
        f"--out {str(sub)!r}: {str(tmp_path / 'file')!r} is a file; expected the folder of the "
        "run folders"
    )
    assert (tmp_path / "file").read_text() == "kept"


# ---------------------------------------------------------------- --env-weights
def test_env_weights_give_a_scenario_k_envs_per_round_with_the_same_episodes():
    """A weighted mix: each env runs what an env of the same scenario and seed runs alone."""
    s = training.prepare(
        _args("--algo", "ppo", "--suite", "v2", "--scenarios", "tri_nominal_v2",
              "circle_bias_v2", "--env-weights", "circle_bias_v2=2", "--n-envs", "6")
    )  # fmt: skip
    ring = ["tri_nominal_v2", "circle_bias_v2", "circle_bias_v2"]
    assert s["env_scenarios"] == ring * 2 and s["env_weights"] == {"circle_bias_v2": 2}
    engines = {"tri_nominal_v2": "fast", "circle_bias_v2": "fast"}
    venv = training.make_train_env(
        ["tri_nominal_v2", "circle_bias_v2"], 6, {}, engines, seed=3,
        env_scenarios=s["env_scenarios"],
    )  # fmt: skip
    assert venv.get_attr("scenario_name") == ring * 2
    obs = venv.reset()
    from contour_env.envs.env import ContourTrackingEnv

    for i, name in enumerate(ring * 2):  # env i: its scenario, seed 3 + i
        alone = ContourTrackingEnv(scenario=name, engine="fast")
        np.testing.assert_array_equal(obs[i], alone.reset(seed=3 + i)[0], err_msg=str(i))


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--env-weights", "circle_bias_v2=0"], "SCENARIO=K with K an integer >= 1, got"),
        (["--env-weights", "circle_nominal_v2=2"], "'circle_nominal_v2' is not a training"),
        (["--env-weights", "circle_bias_v2=2", "circle_bias_v2=3"], "gives 'circle_bias_v2' twice"),
        (["--env-weights", "circle_bias_v2=2", "--n-envs", "8"],
         "--n-envs 8 is not a multiple of the 9 envs of one round"),
    ],
)  # fmt: skip
def test_bad_env_weights_fail_in_one_line(tmp_path, argv, needle):
    line = _one_line_error(cli_here("--algo", "ppo", "--suite", "v2", *argv, "--out", tmp_path))
    assert needle in line
    assert not list(tmp_path.iterdir())


class _ConstantModel:
    """A model that always acts ``action`` (no SB3 policy, so run as it is)."""

    def __init__(self, env, action):
        self.observation_space, self.action_space = env.observation_space, env.action_space
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        rows = np.shape(observation)[:-1]
        return np.broadcast_to(self.action, (*rows, self.action.size)).copy(), state


def _episode_rms(scenario, action, seed) -> float:
    """One episode's contour RMS, stepped by hand through the env with a constant action, run
    to its end as evaluations run it (no early termination)."""
    from contour_env.envs.env import ContourTrackingEnv

    inf = float("inf")
    env = ContourTrackingEnv(
        scenario,
        engine="numpy",
        max_contour_error_m=inf,
        max_joint_error_rad=inf,
        max_joint_speed_rad_s=inf,
    )
    env.reset(options={"episode_seed": seed})
    while True:
        *_, terminated, truncated, info = env.step(np.asarray(action))
        if terminated or truncated:
            return float(info["episode_metrics"]["contour_rms"])


def test_validator_score_and_harm_are_the_models_over_the_reference_worst_scenario_first():
    """The Validator's score is the geometric mean over its scenarios of the model's mean
    contour RMS over the reference's (lower is better), not its inverse, and its harm is the
    worst scenario's ratio to the base: both recomputed here from episodes of a constant
    residual stepped by hand (the residual mode's zero action is its base law, CCCANTSMC)."""
    from contour_env.envs.env import ContourTrackingEnv
    from contour_env.learn.validation import Validator

    scs = [
        get_scenario(n).replace(name=f"{n}_short", duration_s=0.4)
        for n in ("tri_loe_v2", "circle_nominal_v2")
    ]
    seeds = [3, 4]
    bad = [0.8, -0.6]
    base = {"controller": "CCCANTSMC", "controller_kwargs": None}
    kw: dict = {}
    v = Validator(scs, seeds, kw, {sc.name: "numpy" for sc in scs}, base=base)
    ev = v.evaluate(_ConstantModel(ContourTrackingEnv(scs[0], **kw), bad))
    ratio = {
        sc.name: np.mean([_episode_rms(sc, bad, k) for k in seeds])
        / np.mean([_episode_rms(sc, [0.0, 0.0], k) for k in seeds])
        for sc in scs
    }
    # (a batch of episodes and one at a time agree to rounding: 1e-9 here)
    assert ev["score"] == pytest.approx(np.exp(np.mean(np.log(list(ratio.values())))), rel=1e-6)
    assert abs(np.log(ev["score"])) > 1e-3  # far enough from 1 to tell its orientation
    assert ev["harm_per_scenario"] == pytest.approx(ratio, rel=1e-6)
    worst = max(ratio, key=ratio.get)
    assert ratio[worst] > min(ratio.values())  # the two scenarios differ, so the pick shows
    assert ev["harm_scenario"] == worst and ev["harm"] == ev["harm_per_scenario"][worst]


def test_run_agent_starts_each_episode_once_and_carries_the_state():
    """A recurrent policy's ``episode_start`` is True on the first step only, and the state it
    returns comes back on the next step (an LSTM keeps its memory within an episode)."""

    class _Recording(_ConstantModel):
        def __init__(self, env):
            super().__init__(env, [0.0, 0.0])
            self.calls: list[tuple] = []
            self.env_kwargs: dict = {}  # the env it acts in: the default one

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.calls.append((np.array(episode_start), state))
            action, _ = super().predict(observation)
            return action, len(self.calls)  # the state: the number of this call

    from contour_env.envs.env import ContourTrackingEnv

    sc = get_scenario("tri_loe_v2").replace(name="short", duration_s=0.05)
    pol = _Recording(ContourTrackingEnv(sc))
    run_agent(pol, sc, [1, 2], engine="numpy")
    starts = [c[0] for c in pol.calls]
    assert len(starts) == 10 and starts[0].tolist() == [True, True]
    assert not any(s.any() for s in starts[1:])
    assert [c[1] for c in pol.calls] == [None, *range(1, len(pol.calls))]
