"""The tuner (contour_env.learn.tuning): its chattering constraint, its output file as the
leaderboard reads it, and the shipped tuned files' provenance (issue 14 item 6)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from contour_env.control import named
from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.learn import tuning
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario, get_suite

SC = "tri_nominal_v2"


def _chattering_from_torque(law: str, params: dict, seeds: list[int]) -> float:
    """Mean chattering (total variation of the applied torque per second, summed over the
    joints) from the numpy engine's recorded torque, not from the engine's metric."""
    sc = get_scenario(SC, suite=2)
    ctrl = make_controller(law, TwoLinkArm(sc.params), sc.dt, **params)
    tau = simulate(sc, ctrl, seeds, record=True, engine="numpy").trajectories["tau"]
    tv = np.abs(np.diff(tau, axis=1)).sum(axis=(1, 2)) / (tau.shape[1] * sc.dt)
    return float(np.mean(tv))


def test_the_constraint_rejects_a_trial_that_chatters_more(tmp_path):
    optuna = pytest.importorskip("optuna")
    seeds = [0, 1]
    ref = tuning.run_metrics("CCCANTSMC", {}, [SC], seeds, 2)
    untuned = tuning.run_metrics("PID", {}, [SC], seeds, 2)
    # Twice Table 1's Kd on a quantised, finite-difference velocity: more chattering.
    loud = tuning.params_from_trial_values(
        {"kp_scale": 1.0, "ki_scale": 1.0, "kd_scale": 2.0}, "PID"
    )
    value, ratio = tuning.score(loud, [SC], seeds, ref, "PID", untuned, 2)
    expect = _chattering_from_torque("PID", loud, seeds) / _chattering_from_torque("PID", {}, seeds)
    assert ratio == pytest.approx(expect, rel=1e-6)
    assert ratio > 1.0
    # In a study, the louder trial is never the one kept, even when it scores better.
    study = optuna.create_study(direction="minimize")
    for v, r in [(value, ratio), (value + 1.0, 1.0)]:
        t = optuna.trial.create_trial(
            params={"kd_scale": 1.0},
            distributions={"kd_scale": optuna.distributions.FloatDistribution(0.1, 10.0)},
            value=v,
            user_attrs={"chattering_ratio": r},
            system_attrs={"constraints:chattering": r - 1.0},
        )
        study.add_trial(t)
    assert tuning.constraint_of(study.trials[0])[0] > 0.0
    assert tuning.best_feasible(study).number == 1
    assert study.best_trial.number == 1  # Optuna reads the same constraint


def test_only_the_worker_that_creates_a_study_scores_the_paper_gains(tmp_path):
    """Two workers that start together both found the paper-gain trial missing and enqueued it
    twice (CI once saw two of them). Enqueued once, it was still a waiting trial that both could
    take from an sqlite storage (no row lock): both ran it, and the second one's result was
    refused ("Cannot tell a COMPLETE trial", seen in a full test run). Now nothing waits: the
    worker that creates the study scores the paper's gains itself and adds the finished trial,
    and a worker that joins adds nothing."""
    optuna = pytest.importorskip("optuna")
    storage = f"sqlite:///{tmp_path / 's.db'}"
    first, created = tuning.open_study(storage, "st", {"law": "x"}, 1)
    second, joined = tuning.open_study(storage, "st", {"law": "x"}, 2)
    assert (created, joined) == (True, False)
    assert second.trials == []  # no waiting trial for two workers to take
    assert tuning.sampler_seeds(second) == [1, 2]
    space, paper = tuning.search_space("PID")
    tuning._run_trials(first, "PID", space, [SC], [0], 2, 1, paper)
    (trial,) = second.trials
    assert trial.state == optuna.trial.TrialState.COMPLETE
    assert trial.params == paper == {"kp_scale": 1.0, "ki_scale": 1.0, "kd_scale": 1.0}
    # Its score, computed another way: PID's contour RMS over CCCANTSMC's, both untuned.
    pid = tuning.run_metrics("PID", {}, [SC], [0], 2)[SC]["contour_rms"]
    ref = tuning.run_metrics("CCCANTSMC", {}, [SC], [0], 2)[SC]["contour_rms"]
    assert trial.value == pytest.approx(float(np.mean(pid) / np.mean(ref)), rel=1e-9)
    assert abs(trial.value - 1.0) > 0.1  # PID's own score, not the reference's 1
    # The untuned law against itself: a chattering ratio of exactly 1, feasible, as the
    # sampler and best_feasible read it.
    assert trial.user_attrs["chattering_ratio"] == 1.0
    assert trial.system_attrs["constraints:chattering"] == 0.0
    assert tuning.best_feasible(second).number == trial.number


def test_a_two_trial_run_writes_a_file_the_leaderboard_loads(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    from contour_env.bench import leaderboard

    out = tmp_path / "pid_tuned.yaml"
    argv = ["--controller", "PID", "--trials", "2", "--seeds", "1", "--scenarios", SC]
    argv += ["--storage", f"sqlite:///{tmp_path / 's.db'}", "--out", str(out)]
    assert tuning.main(argv) == 0
    doc = yaml.safe_load(out.read_text())
    assert doc["name"] == "PID-tuned" and doc["controller"] == "PID"
    assert doc["tuning"]["trials"] == 2 and doc["tuning"]["chattering_ratio"] <= 1.0
    monkeypatch.setitem(named.NAMED_CONTROLLER_FILES_BY_SUITE, 2, (out,))
    methods = {m.name: m for m in leaderboard.classical_methods(2)}
    assert methods["PID-tuned"].controller == "PID"
    assert methods["PID-tuned"].params == doc["params"]
    assert "PID-tuned" not in {m.name for m in leaderboard.classical_methods(1)}
    # The leaderboard scores it: the file's gains, the same contour RMS as a direct run.
    sc = get_scenario(SC, suite=2)
    got = leaderboard._run_classical(methods["PID-tuned"], sc, [0], False).metrics
    direct = tuning.run_metrics("PID", doc["params"], [SC], [0], 2)[SC]
    assert got["contour_rms"] == pytest.approx(direct["contour_rms"], rel=1e-12)
    # A second run does not overwrite it without --force: one line saying so.
    assert tuning.main(argv) == 2


def test_the_default_study_goes_beside_out_not_into_the_current_folder(tmp_path, monkeypatch):
    """Without --storage the sqlite study is tune_<law>.db beside --out: a run from another
    folder writes nothing there (it used to write ./out/tune_<law>.db wherever it ran)."""
    pytest.importorskip("optuna")
    here, res = tmp_path / "here", tmp_path / "res"
    here.mkdir()
    monkeypatch.chdir(here)
    out = res / "x.yaml"
    argv = ["--controller", "PID", "--trials", "1", "--seeds", "1", "--scenarios", SC]
    assert tuning.main(argv + ["--out", str(out)]) == 0
    assert sorted(x.name for x in res.iterdir()) == ["tune_pid.db", "x.yaml"]
    assert not list(here.iterdir())
    assert yaml.safe_load(out.read_text())["tuning"]["storage"] == f"sqlite:///{res}/tune_pid.db"


def test_the_default_outs_study_stays_in_the_repositorys_out_folder(tmp_path):
    """The default --out is a shipped file (agents/v2/): its study is not put beside it but in
    the git-ignored out/ of the repository, as before, and the file records it as such."""
    for law, version in (("PID", 2), ("CCCANTSMC", 2), ("CCCANTSMC", 1)):
        url = tuning.default_storage(law, tuning.default_out(law, version))
        db = tuning.REPO_ROOT / "out" / f"tune_{law.lower()}.db"
        assert url == tuning.default_storage(law) == f"sqlite:///{db}"
        assert tuning._shown_storage(url) == f"sqlite:///out/tune_{law.lower()}.db"
    url = tuning.default_storage("PID", tmp_path / "x.yaml")
    assert url == f"sqlite:///{tmp_path / 'tune_pid.db'}" == tuning._shown_storage(url)


def test_a_bad_controller_or_suite_is_one_line(capsys):
    with pytest.raises(SystemExit):
        tuning.main(["--controller", "NTSMC"])
    assert "invalid choice: 'NTSMC'" in capsys.readouterr().err
    assert tuning.main(["--suite", "7", "--out", "/nonexistent/x.yaml"]) == 2
    assert "--suite: unknown suite version" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--out", "{tmp}/adir", "--force"], "--out {tmp}/adir is a folder; expected the YAML"),
        (["--out", "{tmp}/afile/x.yaml"], "--out {tmp}/afile/x.yaml: {tmp}/afile is a file, not"),
        (["--storage", "sqlite:///{tmp}/afile/x.db"], "afile/x.db': cannot create its folder"),
        (["--sampler-seed", "-1"], "--sampler-seed must be in [0, 2**32 - 1], got -1"),
        (["--sampler-seed", str(2**32)], f"--sampler-seed must be in [0, 2**32 - 1], got {2**32}"),
        (["--trials", "0"], "--trials must be >= 1, got 0"),
        (["--seeds", "-2"], "--seeds must be >= 1, got -2"),
        (["--scenarios", f"{SC},{SC}"], f"--scenarios '{SC}' is named twice"),
        (["--scenarios", ""], "--scenarios '' names no scenario; valid: tri_nominal_v2"),
        (["--scenarios", "nope"], "--scenarios 'nope' is not a scenario of the train split"),
    ],
    ids=["out-folder", "out-under-file", "storage-under-file", "seed-neg", "seed-big", "trials",
         "seeds", "scenario-twice", "scenarios-empty", "scenario-unknown"],
)  # fmt: skip
def test_bad_input_is_one_line_before_any_trial(extra, message, tmp_path, monkeypatch, capsys):
    """Each bad input is refused up front (one line, exit 2): no trial runs, no study is
    created, nothing is written (a bad --out used to surface only after every trial)."""
    pytest.importorskip("optuna")

    def no_trials(*a, **k):
        raise AssertionError("trials ran")

    monkeypatch.setattr(tuning, "_run_trials", no_trials)
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("")
    argv = ["--controller", "PID", "--seeds", "1", "--scenarios", SC, "--out"]
    argv += [str(tmp_path / "o.yaml"), "--storage", f"sqlite:///{tmp_path / 's.db'}"]
    argv += [a.format(tmp=tmp_path) for a in extra]  # a repeated option: the last one counts
    assert tuning.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert message.format(tmp=tmp_path) in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["adir", "afile"]
    assert not list((tmp_path / "adir").iterdir())


SHIPPED = [
    (v, f)
    for v, files in named.NAMED_CONTROLLER_FILES_BY_SUITE.items()
    for f in files
    if f.is_file()
]


@pytest.mark.parametrize("version,path", SHIPPED, ids=[f"v{v}-{f.stem}" for v, f in SHIPPED])
def test_shipped_tuned_files_were_tuned_on_their_suites_train_split(version, path):
    doc = yaml.safe_load(path.read_text())
    t = doc["tuning"]
    suite = get_suite(version)
    train = {n: sc.hash for n, sc in suite.scenarios.items() if suite.splits[n] == "train"}
    assert t["split"] == "train" and t["suite_version"] == version
    assert t["scenarios"] == train


V2 = [f for f in named.NAMED_CONTROLLER_FILES_BY_SUITE[2] if f.is_file()]


@pytest.mark.parametrize("path", V2, ids=[f.stem for f in V2])
def test_v2_tuned_files_score_and_chatter_as_recorded(path):
    """Re-score a shipped v2 file on its own seeds: the recorded score and chattering ratio
    come back, and the ratio meets the constraint."""
    doc = yaml.safe_load(path.read_text())
    t, law = doc["tuning"], doc["controller"]
    names, seeds = list(t["scenarios"]), t["seeds"]
    ref = tuning.run_metrics("CCCANTSMC", {}, names, seeds, 2)
    untuned = tuning.run_metrics(law, {}, names, seeds, 2)
    value, ratio = tuning.score(doc["params"], names, seeds, ref, law, untuned, 2)
    assert value == pytest.approx(t["best_value"], rel=1e-9)
    assert ratio == pytest.approx(t["chattering_ratio"], rel=1e-9)
    assert ratio <= 1.0
    assert named.named_controllers(2)[doc["name"]] == (law, doc["params"])
