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
    assert s.name == "tiny"
    assert len(ids) == 4 and all(i.startswith("tiny_") for i in ids)
    pruned = sw.load_sweep(_write(tmp_path, {**doc, "pruning": {}}, "p.yaml"))
    assert pruned.name == "tiny"  # the pruning checks keep the sweep's name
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
        # the audit's: values that gave two trials one folder, or were lost or misread
        (
            {"space": {"hyperparams.learning_rate": [1.0e-3, 0.001]}},
            ": space hyperparams.learning_rate lists 0.001 twice (grid values compare as YAML "
            "reads them: 1.0e-3 is 0.001): the two trials would share one run folder",
        ),
        (
            {"space": {"hyperparams.n_epochs": {"choice": [1, 2, 1]}}},
            ": space hyperparams.n_epochs: choice lists 1 twice (choices compare",
        ),
        ({"algo": ["ppo", "ppo"]}, ": space algo lists 'ppo' twice"),
        (
            {"options": {"zero_init": False}},  # zero_init: off
            ": options: zero_init False is a YAML boolean (unquoted on/off/yes/no/true/false), "
            "but train.py's --zero-init takes one of auto, on, off (quote it: 'off')",
        ),
        (
            {"options": {"zero_init": True}},
            "--zero-init takes one of auto, on, off (quote it: 'on')",
        ),
        (
            {"options": {"eval_freq": False}},
            ": options: eval_freq False is a YAML boolean (unquoted on/off/yes/no/true/false), "
            "but train.py's --eval-freq takes an integer",
        ),
        (
            {"options": {"eval_freq": None}},
            ": options: eval_freq is null (no value): train.py's --eval-freq takes an integer; "
            "leave the key out for its default (25000)",
        ),
        (
            {"options": {"eval_freq": [1, 2]}},
            ": options: eval_freq takes one value (train.py's --eval-freq), got the list [1, 2] "
            "(a grid goes under space:)",
        ),
        (
            {"options": {"progress_bar": "yes"}},
            ": options: progress_bar is an on/off flag (--progress-bar): give true or false, "
            "got 'yes'",
        ),
        (
            {"options": {"eval_frq": 0}},
            ": options: unknown train.py option 'eval_frq' (did you mean 'eval_freq'?)",
        ),
        ({"space": {"eval_frq": [0, 1]}}, ": space: unknown train.py option 'eval_frq' (did you"),
        (
            {"space": {"zero_init": ["on", False]}},
            ": space: zero_init False is a YAML boolean",
        ),
        (
            {"options": {"hyperparams": {"n_steps": 64}}},
            ": options: give hyperparams as the sweep file's top-level hyperparams: mapping "
            "(searched: space hyperparams.KEY), not as a train.py option: beside the top-level "
            "one it would be lost",
        ),
        (
            {"options": {"env-kwargs": ["residual_fraction=0.2"]}},
            ": options: give env_kwargs as the sweep file's top-level env_kwargs: mapping",
        ),
        (
            {"search": {"samples": 8, "seed": 3}},
            ": search (samples, seed) is for Optuna, but this space is a grid (lists only, every "
            "configuration runs): remove search, or give a distribution in space",
        ),
        (
            {"options": {**TINY["options"], "eval_freq": 0}, "pruning": {"grace_period": 256}},
            ": pruning needs validations during training, but options eval_freq is 0 "
            "(validations: only before and after training), so ASHA would never see a result to "
            "prune by: set eval_freq > 0 or remove pruning",
        ),
        (
            {"options": {**TINY["options"], "eval_seeds": 0}, "pruning": {}},
            "but options eval_seeds is 0 (validations: none)",
        ),
        (
            {"space": {**TINY.get("space", {}), "eval_freq": [0, 4096]}, "pruning": {}},
            ": pruning needs validations during training, but space eval_freq [0, 4096] can "
            "give 0 (validations: only before and after training)",
        ),
        (
            {"space": {"eval-seeds": {"randint": [0, 3]}}, "pruning": {}},
            "but space eval-seeds {'randint': [0, 3]} can give 0 (validations: none)",
        ),
        (
            {"space": {"eval_freq": {"choice": ["x", 0]}}, "pruning": {}},
            "but space eval_freq {'choice': ['x', 0]} can give 0",
        ),
        (  # as text: train.py's command line reads "0" as 0
            {"space": {"eval_freq": ["0", 4096]}, "pruning": {}},
            "but space eval_freq ['0', 4096] can give 0",
        ),
        (
            {"options": {**TINY["options"], "eval_freq": "0"}, "pruning": {}},
            "but options eval_freq is '0' (validations: only before and after training)",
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


# ---------------------------------------------------------------- the new-user audit's findings
def test_on_off_flags_and_one_line_values_in_the_trial_command_line(tmp_path):
    """A bool is train.py's on/off flag (false: --no-X); a scalar's YAML has no newline."""
    for value, flag in ((True, "--progress-bar"), (False, "--no-progress-bar")):
        doc = {**TINY, "options": {**TINY["options"], "progress_bar": value}}
        s = sw.load_sweep(_write(tmp_path, doc))
        argv = sw.trial_argv(s, sw.trial_configs(s)[0], 0, tmp_path / "runs")
        assert flag in argv
        assert build_parser().parse_args(argv).progress_bar is value
    i = argv.index("--hyperparams")
    assert argv[i + 1 : i + 5] == [
        "n_steps=128",
        "batch_size=64",
        "n_epochs=1",
        "learning_rate=0.0001",
    ]
    assert sw._yaml_value("a") == "a" and sw._yaml_value([1, 2]) == "[1, 2]"


def test_check_trials_probes_both_ends_and_every_choice(tmp_path):
    """Values train.py refuses at a distribution's high end or at a later choice are caught
    before Ray starts (the low end and choice[0] alone were checked before)."""
    for space, said in (
        (
            {"env_kwargs.residual_fraction": {"uniform": [0.1, 7]}},
            "residual_fraction must lie in (0, 1], got 7",
        ),
        ({"eval_freq": {"choice": [256, -1]}}, "--eval-freq must be >= 0, got -1"),
        ({"eval_seeds": {"randint": [1, 3]}, "eval_freq": {"randint": [-3, 9]}}, "got -3"),
    ):
        s = sw.load_sweep(_write(tmp_path, {**TINY, "space": space}))
        with pytest.raises(UsageError) as err:
            sw.check_trials(s, tmp_path / "runs")
        assert said in str(err.value) and "\n" not in str(err.value)
    assert sw._probes({"randint": [1, 3]}) == [1, 2]  # high excluded
    assert sw._probes({"loguniform": [1e-4, 1e-3]}) == [1e-4, 1e-3]
    assert sw._probes({"uniform": [0.5, 0.5]}) == [0.5]


def _resumable(tmp_path, monkeypatch, doc):
    """A sweep folder Tune could restore, started with ``doc``: (OUT, the sweep file)."""
    from ray import tune

    monkeypatch.setattr(tune.Tuner, "can_restore", staticmethod(lambda path: True))
    out = tmp_path / "out"
    (out / doc["name"]).mkdir(parents=True)
    (out / doc["name"] / "sweep.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return out, _write(tmp_path, doc)


def test_resume_refuses_an_edited_sweep_file(tmp_path, monkeypatch, no_ray, capsys):
    pytest.importorskip("ray.tune")
    out, f = _resumable(tmp_path, monkeypatch, TINY)
    copy = out / "tiny" / "sweep.yaml"
    edits = (
        ({**TINY, "budget": {"timesteps": 800, "minutes": 5}}, "'budget.timesteps' (800, it "
         "started with 512)"),
        ({**TINY, "space": {**TINY["space"], "hyperparams.n_epochs": [1, 2]}},
         "'space.hyperparams.n_epochs' ([1, 2], it started without it)"),
        ({k: v for k, v in TINY.items() if k != "hyperparams"},
         "'hyperparams' (not given, it started with {n_steps: 128, batch_size: 64, n_epochs: 1})"),
    )  # fmt: skip
    for doc, where in edits:
        _write(tmp_path, doc)
        assert sw.main([str(f), "--out", str(out), "--resume"]) == 2
        (err,) = capsys.readouterr().err.strip().splitlines()
        assert err == (
            f"sweep.py: error: --resume: sweep file {f.resolve()} differs from the sweep's own "
            f"copy {copy.resolve()} at {where}: resume with the file it started with, or start "
            "anew with --force"
        )
    assert sw.main([str(f), "--out", str(out), "--resume", "--force"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == (
        "sweep.py: error: give --resume or --force, not both: --resume continues the sweep, "
        "--force deletes it and starts anew"
    )
    copy.unlink()
    _write(tmp_path, TINY)
    with pytest.raises(UsageError, match=r"--resume: cannot read the sweep's own copy .*sweep\.y"):
        sw.run_sweep(sw.load_sweep(f), out, resume=True)


def test_resume_with_the_same_file_reaches_ray(tmp_path, monkeypatch, no_ray):
    pytest.importorskip("ray.tune")
    out, f = _resumable(tmp_path, monkeypatch, TINY)
    with pytest.raises(AssertionError, match="Ray was started"):
        sw.run_sweep(sw.load_sweep(f), out, resume=True)


def test_a_trial_larger_than_any_node_is_refused(tmp_path, monkeypatch, capsys):
    """Ray would wait forever for a node that can hold such a trial."""
    ray = pytest.importorskip("ray")
    doc = {**TINY, "resources": {"cpus_per_trial": 3}}
    f = _write(tmp_path, doc)

    def fail(*a, **kw):
        raise AssertionError("Ray was started")

    monkeypatch.setattr(sw, "_init_ray", fail)
    assert sw.main([str(f), "--out", str(tmp_path / "o"), "--num-cpus", "2"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == (
        f"sweep.py: error: {f.resolve()}: resources cpus_per_trial 3 is more than --num-cpus 2 "
        "gives the local Ray instance: no trial could start; lower it or raise --num-cpus"
    )
    # without --num-cpus: checked against the nodes once Ray runs, and Ray is shut down
    shut = []
    monkeypatch.setattr(sw, "_init_ray", lambda address, num_cpus: True)
    monkeypatch.setattr(sw, "_largest_node_cpus", lambda: 2.0)
    monkeypatch.setattr(ray, "shutdown", lambda: shut.append(1))
    assert sw.main([str(f), "--out", str(tmp_path / "o")]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == (
        f"sweep.py: error: {f.resolve()}: resources cpus_per_trial 3 is more than the largest "
        "node of the local Ray instance has (2 CPUs): no trial could start; lower it or raise "
        "--num-cpus"
    )
    assert shut == [1] and not (tmp_path / "o" / "tiny").exists()


def test_address_auto_without_a_cluster_is_one_line(monkeypatch):
    ray = pytest.importorskip("ray")

    def no_cluster(**kw):
        raise ConnectionError(
            "Could not find any running Ray instance. Please specify the one to connect to by "
            "setting `--address` flag or `RAY_ADDRESS` environment variable."
        )

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", no_cluster)
    with pytest.raises(UsageError) as err:
        sw._init_ray("auto", None)
    assert str(err.value) == (
        "--address 'auto': no Ray cluster found (Could not find any running Ray instance); "
        "start one with ray start --head, or give its address"
    )


def test_startup_cost_refuses_sweep_arguments(tmp_path, no_ray, capsys):
    pytest.importorskip("ray.tune")
    f = _write(tmp_path, TINY)
    for argv, what in (
        ([str(f)], "a sweep file"),
        (["--out", str(tmp_path)], "--out"),
        (["--address", "auto"], "--address"),
        (["--resume"], "--resume"),
    ):
        assert sw.main(["--startup-cost", *argv]) == 2
        (err,) = capsys.readouterr().err.strip().splitlines()
        assert err == (
            "sweep.py: error: --startup-cost times a local Ray instance and runs no sweep: "
            f"{what} is not for it (only --num-cpus is)"
        )


class _Result:
    """A stand-in for one of Tune's trial results."""

    def __init__(self, config, metrics=None, error=None):
        self.config, self.metrics, self.error = config, metrics, error


def test_the_table_lists_every_expected_trial_and_the_exit_status_counts_them(
    tmp_path, monkeypatch, no_ray, capsys
):
    pytest.importorskip("ray.tune")
    doc = {**TINY, "seeds": [0, 1]}
    f = _write(tmp_path, doc)
    s = sw.load_sweep(f)
    runs = tmp_path / "runs"
    cfg0, cfg1 = sw.trial_configs(s)
    done = runs / f"{sw.config_id(s, cfg0)}_seed0"
    done.mkdir(parents=True)
    (done / "config.yaml").write_text(
        yaml.safe_dump({"status": "done", "best": {"val_score": 0.9}})
    )
    (done / "trial.json").write_text(json.dumps({"status": "done"}))
    grid = [
        _Result({"cfg": cfg0, "seed": 0}, {"run_folder": str(done)}),
        _Result({"cfg": cfg1, "seed": 1}, error=RuntimeError("Ray says\nValueError: lr < 0")),
    ]
    rows = sw.results_table(grid, s, runs)
    assert [(r["run"], r["seed"], r["status"]) for r in rows] == [
        (done.name, 0, "done"),
        *sorted(
            [
                (f"{sw.config_id(s, cfg1)}_seed1", 1, "error"),
                (f"{sw.config_id(s, cfg0)}_seed1", 1, "not run"),
                (f"{sw.config_id(s, cfg1)}_seed0", 0, "not run"),
            ]
        ),
    ]
    errored = next(r for r in rows if r["status"] == "error")
    assert errored["hyperparams.learning_rate"] == cfg1["hyperparams.learning_rate"]
    assert errored["error"] == "ValueError: lr < 0"
    assert sw.trial_counts(rows) == (1, 1, 2)

    monkeypatch.setattr(sw, "run_sweep", lambda *a, **kw: rows)
    assert sw.main([str(f), "--out", str(tmp_path / "o")]) == 1
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last == (
        "sweep tiny: of 4 trials, 1 finished, 1 errored, 2 did not run or finish; run the same "
        "command with --resume to run them"
    )
    monkeypatch.setattr(sw, "run_sweep", lambda *a, **kw: rows[:1])
    assert sw.main([str(f), "--out", str(tmp_path / "o")]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == (
        "sweep tiny: of 1 trials, 1 finished, 0 errored, 0 did not run or finish"
    )

    # Ctrl-C: Tune stops the running trial (its folder says pruned) and keeps the rest pending
    # (their results name no configuration); Tune's own trial states say which is which
    class Trial:
        def __init__(self, path, status, config):
            self.path, self.status, self.config = path, status, config

    class Grid(list):
        pass

    grid = Grid(
        [
            _Result({"cfg": cfg0, "seed": 0}, {"run_folder": str(done)}),
            _Result(None),
            _Result(None),
            _Result(None),
        ]
    )
    states = ("PENDING", "PENDING", "PENDING", "PENDING")
    configs = [{"cfg": c, "seed": k} for k in (0, 1) for c in (cfg0, cfg1)]
    for i, r in enumerate(grid):
        r.path = str(tmp_path / f"trial{i}")
    grid._experiment_analysis = type("EA", (), {})()
    grid._experiment_analysis.trials = [
        Trial(r.path, st, c) for r, st, c in zip(grid, states, configs, strict=True)
    ]
    (done / "trial.json").write_text(json.dumps({"status": "pruned"}))
    rows = sw.results_table(grid, s, runs)
    assert [(r["run"], r["status"]) for r in rows] == [
        (done.name, "interrupted"),
        *sorted((f"{sw.config_id(s, c['cfg'])}_seed{c['seed']}", "not run") for c in configs[1:]),
    ]
    assert all(r["seed"] is not None for r in rows)
    assert sw.trial_counts(rows) == (0, 0, 4)
    # fit's own states call the stopped trial TERMINATED; Tune's saved state, PENDING
    for t in grid._experiment_analysis.trials:
        t.status = "TERMINATED"
    assert sw.results_table(grid, s, runs)[0]["status"] == "pruned"
    saved = {r.path: "PENDING" for r in grid}
    assert sw.results_table(grid, s, runs, saved)[0]["status"] == "interrupted"

    # with Optuna the missing trials are counted (their configurations were never sampled)
    space = {"hyperparams.learning_rate": {"loguniform": [1e-4, 1e-3]}}
    o = sw.load_sweep(_write(tmp_path, {**doc, "space": space, "search": {"samples": 3}}))
    rows = sw.results_table([], o, runs)
    assert len(rows) == 6 and {r["status"] for r in rows} == {"not run"}


def test_export_best_writes_a_safe_agent_folder_the_leaderboard_loads(tmp_path):
    """The leaderboard loads it without --trust-agent-code (as train.py --export's)."""
    from stable_baselines3 import PPO

    from contour_env.bench.leaderboard import agent_method
    from contour_env.envs.sb3 import ContourTrackingSB3VecEnv
    from contour_env.learn.safe_agent import AGENT_FILE

    kwargs = {"action_mode": "residual", "controller": "CCCANTSMC", "agent_period": 5}
    venv = ContourTrackingSB3VecEnv(1, scenario="tri_nominal", **kwargs)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu")
    run = tmp_path / "runs" / "tiny_abc_seed0"
    run.mkdir(parents=True)
    model.save(run / "best_model.zip")
    cfg = {"algo": "ppo", "name": "tiny_abc", "env_kwargs": kwargs, "status": "done", "best": {}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    dest = tmp_path / "agents" / "best"
    assert sw.export_agent(run, dest) == dest
    assert (dest / AGENT_FILE).is_file() and (dest / "policy.safetensors").is_file()
    method = agent_method(str(dest))  # untrusted: the safe format only
    assert method.name == "best" and not method.trusted
    assert sorted(p.name for p in dest.parent.iterdir()) == ["best"]  # no leftovers
    with pytest.raises(UsageError, match="exists"):
        sw.export_agent(run, dest)


def test_the_documented_schema_loads_and_checks_as_a_grid_and_as_optuna(tmp_path):
    """The schema of sweep.py's docstring and docs/cluster.md is a valid sweep file as written
    (its `search:` once made it a grid with search given, which load_sweep refuses), and with
    its commented distribution line in, an Optuna sweep."""
    import re

    doc = sw.__doc__.split("Sweep file schema", 1)[1].split("::\n\n", 1)[1]
    block = "\n".join(line[4:] for line in doc.split("\n\n", 1)[0].splitlines())
    md = (Path(__file__).resolve().parents[1] / "docs" / "cluster.md").read_text()
    assert block.strip() in md  # the two copies agree
    grid = sw.load_sweep(_write(tmp_path, yaml.safe_load(block), "grid.yaml"))
    assert not grid.optuna and len(sw.trial_configs(grid)) == 2
    optuna_text = re.sub(r"(?m)^  # (env_kwargs)", r"  \1", block).replace("# search:", "search:")
    opt = sw.load_sweep(_write(tmp_path, yaml.safe_load(optuna_text), "optuna.yaml"))
    assert opt.optuna and opt.samples == 8
