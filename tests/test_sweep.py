"""Training sweeps (contour_env.learn.sweep): the sweep file, the trials' train.py command
lines, early stopping of one trial, and a 2-trial sweep on a local Ray instance (with resume).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")
from contour_env.learn import sweep as sw  # noqa: E402
from contour_env.learn.training import UsageError, build_parser, prepare  # noqa: E402

TINY = {
    "name": "tiny",
    "algo": "ppo",
    "mode": "residual",
    "seeds": [0],
    "budget": {"timesteps": 512, "minutes": 5},
    "options": {
        "scenarios": ["tri_nominal_v2"],
        "val_scenarios": ["tri_slow_drive_v2"],
        "n_envs": 1,
        "eval_freq": 256,
        "eval_seeds": 1,
        "checkpoint_freq": 0,
    },
    "hyperparams": {"n_steps": 128, "batch_size": 64, "n_epochs": 1},
    "space": {"hyperparams.learning_rate": [1.0e-4, 3.0e-4]},
}


def _write(tmp: Path, doc: dict, name: str = "s.yaml") -> Path:
    p = tmp / name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def test_grid_trials_are_train_py_command_lines(tmp_path):
    doc = {**TINY, "mode": ["residual", "gains"], "seeds": [3, 4]}
    s = sw.load_sweep(_write(tmp_path, doc))
    configs = sw.trial_configs(s)
    assert len(configs) == 2 * 2  # modes x learning rates
    assert sw.check_trials(s, tmp_path / "runs") == 4 * 2  # x seeds
    ids = {sw.config_id(s, c) for c in configs}
    assert len(ids) == 4 and all(i.startswith("tiny_") for i in ids)
    c = configs[-1]
    argv = sw.trial_argv(s, c, 4, tmp_path / "runs")
    args = build_parser().parse_args(argv)
    st = prepare(args)
    assert st["mode"] == "gains" and st["seeds"] == [4]
    assert st["folders"] == [tmp_path / "runs" / f"{sw.config_id(s, c)}_seed4"]
    assert st["hp"]["algo_kwargs"]["learning_rate"] == 3.0e-4
    assert st["hp"]["algo_kwargs"]["n_steps"] == 128
    assert st["timesteps"] == 512 and args.max_minutes == 5.0
    assert st["train"] == ["tri_nominal_v2"] and st["val"] == ["tri_slow_drive_v2"]
    # the same configuration, another sweep name: another run name
    other = sw.load_sweep(_write(tmp_path, {**doc, "name": "other"}))
    assert sw.config_id(other, c) != sw.config_id(s, c)


def test_optuna_space_samples_configurations_and_repeats_seeds(tmp_path):
    tune = pytest.importorskip("ray.tune")
    space = {
        "hyperparams.learning_rate": {"loguniform": [1.0e-5, 1.0e-3]},
        "env_kwargs.residual_fraction": [0.1, 0.2],
    }
    s = sw.load_sweep(_write(tmp_path, {**TINY, "seeds": [5, 7], "space": space}))
    assert s.optuna
    ps = sw._param_space(s)
    assert isinstance(ps["hyperparams.learning_rate"], tune.search.sample.Float)
    assert ps["hyperparams.learning_rate"].lower == 1.0e-5
    assert ps["env_kwargs.residual_fraction"].categories == [0.1, 0.2]
    assert ps["algo"].categories == ["ppo"]
    # Tune's Repeater numbers the repeats of a configuration; each is one of the seeds
    assert [sw.trial_seed(s, {"__trial_index__": i}) for i in (0, 1)] == [5, 7]
    assert sw.trial_seed(s, {"seed": 3}) == 3
    # train.py's checks run with each distribution at its low end
    assert sw.check_trials(s, tmp_path / "runs") == 1 * 2  # search.samples x seeds
    argv = sw.trial_argv(
        s, {"algo": "ppo", "mode": "residual", **{k: 0.2 for k in space}}, 5, tmp_path
    )
    st = prepare(build_parser().parse_args(argv))
    assert st["env_kwargs"]["residual_fraction"] == 0.2
    assert st["hp"]["algo_kwargs"]["learning_rate"] == 0.2


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        ({"colour": 1}, "unknown key 'colour'"),
        ({"seeds": [0, 0]}, "seeds must be a list of distinct integers"),
        ({"budget": {"hours": 1}}, "budget: unknown key 'hours'"),
        ({"budget": {"minutes": -1}}, "budget minutes must be > 0 and finite, got -1"),
        ({"options": {"seed": 3}}, "options: 'seed' is set by the sweep"),
        ({"space": {"lr": {"uniform": [1]}}}, "space lr: uniform expects [low, high]"),
        ({"space": {"lr": {"loguniform": [0, 1]}}}, "loguniform needs 0 < low < high"),
        ({"space": {"lr": 3}}, "space lr must be a non-empty list (grid)"),
        ({"space": {"algo": ["sac"]}}, "give algo at the top level"),
        ({"space": {"hyperparams.": [1]}}, "names no hyperparams entry"),
        ({"pruning": {"grace_period": 0}}, "pruning grace_period must be an integer > 0"),
        ({"pruning": {"reduction_factor": 1}}, "pruning reduction_factor must be > 1"),
        ({"name": "a b"}, "name 'a b': use letters"),
        ({"name": "."}, "name '.': use letters, digits and _ . + - only (not . or ..)"),
        ({"name": ".."}, "name '..': use letters"),
        (
            {"search": {"seed": "abc"}},
            "search seed must be an integer in [0, 2**32 - 1], got 'abc'",
        ),
        ({"search": {"seed": 1.7}}, "search seed must be an integer in [0, 2**32 - 1], got 1.7"),
        ({"search": {"seed": -1}}, "search seed must be an integer in [0, 2**32 - 1], got -1"),
        ({"search": {"seed": 2**32}}, "search seed must be an integer in [0, 2**32 - 1]"),
        ({"search": {"seed": True}}, "search seed must be an integer in [0, 2**32 - 1], got True"),
        ({"search": {"samples": True}}, "search samples must be an integer >= 1, got True"),
        ({"search": {"samplez": 3}}, "search: unknown key 'samplez'; valid: samples, seed"),
        (
            {"space": {"lr": {"uniform": [1e-3, 1e-4]}}},
            "space lr: uniform needs finite numbers low <= high, got [0.001, 0.0001]",
        ),
        ({"space": {"lr": {"uniform": ["a", "b"]}}}, "space lr: uniform needs finite numbers"),
        ({"space": {"lr": {"uniform": [math.nan, 1]}}}, "uniform needs finite numbers"),
        ({"space": {"lr": {"uniform": [True, 2]}}}, "uniform needs finite numbers"),
        ({"space": {"lr": {"loguniform": [1e-4, math.inf]}}}, "loguniform needs 0 < low < high"),
        (
            {"space": {"n": {"randint": [1.5, 0.2]}}},
            "space n: randint needs integers low < high (high excluded), got [1.5, 0.2]",
        ),
        ({"space": {"n": {"randint": [3, 3]}}}, "randint needs integers low < high"),
        (
            {"resources": {"cpus_per_trial": math.nan}},
            "resources cpus_per_trial must be > 0 and finite, got nan",
        ),
        ({"resources": {"cpus_per_trial": math.inf}}, "cpus_per_trial must be > 0 and finite"),
        ({"resources": {"cpus_per_trial": True}}, "cpus_per_trial must be > 0 and finite"),
        (
            {"resources": {"max_concurrent": True}},
            "resources max_concurrent must be an integer >= 1, got True",
        ),
        ({"budget": {"minutes": True}}, "budget minutes must be > 0 and finite, got True"),
        ({"budget": {"minutes": math.inf}}, "budget minutes must be > 0 and finite, got inf"),
        ({"budget": {"timesteps": True}}, "budget timesteps must be an integer > 0, got True"),
        (
            {"pruning": {"grace_period": True}},
            "pruning grace_period must be an integer > 0 (env steps), got True",
        ),
        (
            {"pruning": {"reduction_factor": math.inf}},
            "pruning reduction_factor must be > 1 and finite, got inf",
        ),
    ],
)
def test_bad_sweep_file_is_one_line(tmp_path, patch, message):
    with pytest.raises(UsageError) as err:
        sw.load_sweep(_write(tmp_path, {**TINY, **patch}))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_bad_train_option_is_caught_before_ray_starts(tmp_path):
    doc = {**TINY, "options": {**TINY["options"], "eval_freq": -1}}
    s = sw.load_sweep(_write(tmp_path, doc))
    with pytest.raises(UsageError, match="--eval-freq must be >= 0, got -1"):
        sw.check_trials(s, tmp_path / "runs")
    rc = sw.main([str(_write(tmp_path, {**TINY, "seeds": "x"})), "--out", str(tmp_path)])
    assert rc == 2


def test_good_search_entries_still_load(tmp_path):
    space = {
        "hyperparams.learning_rate": {"uniform": [1e-4, 1e-4]},  # Optuna allows low == high
        "hyperparams.n_epochs": {"randint": [1, 3]},
    }
    doc = {**TINY, "space": space, "search": {"samples": 2, "seed": 2**32 - 1}}
    s = sw.load_sweep(_write(tmp_path, doc))
    assert s.search_seed == 2**32 - 1 and s.samples == 2 and s.optuna


@pytest.fixture
def no_ray(monkeypatch):
    """Ray must not start: a test that reached it fails (instead of starting it)."""

    def fail(*a, **kw):
        raise AssertionError("Ray was started")

    monkeypatch.setattr(sw, "_init_ray", fail)


def _old_sweeps(out: Path) -> list[Path]:
    """Two sweep folders under OUT with a results file each; returns the files."""
    files = []
    for name in ("tiny", "other"):
        (out / name).mkdir(parents=True)
        files.append(out / name / "sweep_results.json")
        files[-1].write_text("[]")
    return files


@pytest.mark.parametrize("name", [".", ".."])
def test_dot_name_with_force_deletes_nothing(tmp_path, no_ray, capsys, name):
    out = tmp_path / "sweeps"
    files = _old_sweeps(out)
    f = _write(tmp_path, {**TINY, "name": name})
    assert sw.main([str(f), "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sweep.py: error: ") and f"name {name!r}: use letters" in err
    assert all(p.is_file() for p in files)


def test_force_keeps_the_old_sweep_when_ray_does_not_start(tmp_path, monkeypatch):
    pytest.importorskip("ray.tune")

    def unreachable(address, num_cpus):
        raise ConnectionError(f"no Ray at {address}")

    monkeypatch.setattr(sw, "_init_ray", unreachable)
    out = tmp_path / "sweeps"
    files = _old_sweeps(out)
    s = sw.load_sweep(_write(tmp_path, TINY))
    with pytest.raises(ConnectionError):
        sw.run_sweep(s, out, address="127.0.0.1:1", force=True)
    assert all(p.is_file() for p in files)
    assert sorted(p.name for p in (out / "tiny").iterdir()) == ["sweep_results.json"]


def test_out_or_export_best_under_a_file_is_one_line(tmp_path, no_ray, capsys):
    pytest.importorskip("ray.tune")
    f = _write(tmp_path, TINY)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        assert sw.main([str(f), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("sweep.py: error: --out ") and "is not a folder" in err
        assert err.count("\n") == 1
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "tiny").write_text("x")  # the sweep's own folder is a file
    assert sw.main([str(f), "--out", str(tmp_path / "out"), "--force"]) == 2
    assert "sweep folder " in capsys.readouterr().err
    assert (tmp_path / "out" / "tiny").read_text() == "x"
    dest = blocker / "agent"
    assert sw.main([str(f), "--out", str(tmp_path / "o"), "--export-best", str(dest)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sweep.py: error: --export-best ") and "is not a folder" in err
    assert blocker.read_text() == "x" and not (tmp_path / "o").exists()


def test_verbose_is_0_to_3(capsys):
    assert sw.build_cli().parse_args(["--verbose", "3"]).verbose == 3
    with pytest.raises(SystemExit) as exc:
        sw.build_cli().parse_args(["--verbose", "9"])
    assert exc.value.code == 2
    assert "argument --verbose: invalid choice: 9" in capsys.readouterr().err


@pytest.mark.slow
def test_a_stopped_trial_ends_like_a_time_limit(tmp_path):
    """The scheduler's stop: training ends at the next step; the run folder is complete."""
    s = sw.load_sweep(_write(tmp_path, {**TINY, "budget": {"timesteps": 100_000}}))
    c = sw.trial_configs(s)[0]
    trial = sw.TrialRun(sw.trial_argv(s, c, 0, tmp_path / "runs"), {"seed": 0}).start()
    kind, row = trial.next_result()
    assert kind == "result" and row["timesteps"] == 0  # the untrained policy's validation
    trial.stop(timeout=600)
    assert trial.status == "pruned"
    folder = trial.folder
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    assert cfg["status"] == "done"
    assert 0 < cfg["num_timesteps"] < 100_000
    assert cfg["cli"]["argv"][:2] == ["--algo", "ppo"]  # the equivalent train.py command
    assert any("pruned" in n for n in cfg["notes"])
    assert (folder / "model.zip").is_file() and (folder / "best_model.zip").is_file()
    info = json.loads((folder / "trial.json").read_text())
    assert info["status"] == "pruned" and info["num_timesteps"] == cfg["num_timesteps"]
    # every validation came out of the queue, the final one included
    rows = [row]
    while not trial.results.empty():
        kind, item = trial.next_result()
        if kind == "result":
            rows.append(item)
    assert kind == "done"
    assert rows[-1]["timesteps"] == cfg["num_timesteps"]
    assert min(r["val_score"] for r in rows) == cfg["best"]["val_score"]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.tune")
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_two_trial_sweep_on_local_ray_and_resume(local_ray, tmp_path):
    doc = {**TINY, "pruning": {"grace_period": 256, "reduction_factor": 2}}
    s = sw.load_sweep(_write(tmp_path, doc))
    rows = sw.run_sweep(s, tmp_path / "out", verbose=0)
    exp = tmp_path / "out" / "tiny"
    assert len(rows) == 2
    assert {r["status"] for r in rows} <= {"done", "pruned"}
    for r in rows:
        folder = Path(r["folder"])
        assert folder.parent == exp / "runs"
        cfg = yaml.safe_load((folder / "config.yaml").read_text())
        assert cfg["status"] == "done"
        assert (folder / "model.zip").is_file()
        assert r["best_val_score"] == cfg["best"]["val_score"]
        assert r["num_timesteps"] == cfg["num_timesteps"]
        lr = cfg["hyperparameters"]["learning_rate"]
        assert r["hyperparams.learning_rate"] == lr
        # Tune got every validation: the last best_val_score it saw is the run's (a pruned
        # trial's final validation comes after Tune stopped listening)
        if r["status"] == "done":
            assert r["tune_best_val_score"] == cfg["best"]["val_score"]
        else:
            assert r["tune_best_val_score"] >= cfg["best"]["val_score"]
        info = json.loads((folder / "trial.json").read_text())
        assert info["best_val_score"] == cfg["best"]["val_score"]
    scores = [r["best_val_score"] for r in rows]
    assert scores == sorted(scores) and all(math.isfinite(x) for x in scores)
    saved = json.loads((exp / "sweep_results.json").read_text())
    assert [r["run"] for r in saved] == [r["run"] for r in rows]

    # A finished sweep resumed: the same trials, none trained again.
    def started(r):
        return yaml.safe_load((Path(r["folder"]) / "config.yaml").read_text())["started"]

    before = {r["run"]: started(r) for r in rows}
    again = sw.run_sweep(s, tmp_path / "out", resume=True, verbose=0)
    assert [r["run"] for r in again] == [r["run"] for r in rows]
    assert {r["run"]: started(r) for r in again} == before
    with pytest.raises(UsageError, match="exists; pass --resume to continue it or --force"):
        sw.run_sweep(s, tmp_path / "out")


def test_a_ray_address_where_nothing_listens_is_one_line_at_once():
    """ray.init retries such an address for minutes; the sweep and the leaderboard ask first."""
    import socket

    from contour_env.bench.leaderboard import main as board_main

    with socket.socket() as srv:  # something listens here
        srv.bind(("127.0.0.1", 0))
        srv.listen()
        port = srv.getsockname()[1]
        sw.check_ray_address(f"127.0.0.1:{port}", "--address")
        sw.check_ray_address(f"ray://127.0.0.1:{port}", "--address")
    sw.check_ray_address("auto", "--address")  # Ray's own lookup
    with pytest.raises(sw.UsageError, match=r"^--address '127.0.0.1:\d+': no Ray cluster answers"):
        sw.check_ray_address(f"127.0.0.1:{port}", "--address")  # closed now
    for bad in ("nohost", "host:", "host:port"):
        with pytest.raises(sw.UsageError, match="expected HOST:PORT, ray://HOST:PORT or auto"):
            sw.check_ray_address(bad, "--address")
    assert board_main(["--ray", f"127.0.0.1:{port}", "--acrobot", "0"]) == 2


def test_force_refuses_a_folder_that_is_no_sweep(tmp_path, no_ray, capsys):
    """``--force`` deletes the sweep's folder before writing it anew: one holding neither a
    ``sweep.yaml`` nor a ``sweep_results.json`` is someone's own folder, kept as it is."""
    pytest.importorskip("ray.tune")
    out = tmp_path / "sweeps"
    (out / "tiny").mkdir(parents=True)
    (out / "tiny" / "notes.txt").write_text("mine")
    f = _write(tmp_path, TINY)
    assert sw.main([str(f), "--out", str(out), "--force"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert "it is not empty and holds no sweep.yaml or sweep_results.json" in err
    assert (out / "tiny" / "notes.txt").read_text() == "mine"
