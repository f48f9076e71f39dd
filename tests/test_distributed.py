"""Beyond one process: the tuner's shared Optuna storage and the leaderboard on Ray.

The Ray test starts a local instance (2 CPUs, no dashboard) and shuts it down after; it needs
the ``[distributed]`` extra.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TUNER = ROOT / "train" / "tune_cccantsmc.py"


def _tuner(tmp: Path, storage: str, out: str, seed: int, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, str(TUNER), "--trials", "2", "--seeds", "1"]
    cmd += ["--scenarios", "tri_nominal_v2", "--storage", storage, "--out", str(tmp / out)]
    cmd += ["--sampler-seed", str(seed), *extra]
    return subprocess.Popen(
        cmd, cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


@pytest.mark.slow
def test_two_tuner_workers_join_one_sqlite_study(tmp_path):
    optuna = pytest.importorskip("optuna")
    db = tmp_path / "study.db"
    storage = f"sqlite:///{db}"
    procs = [_tuner(tmp_path, storage, f"w{k}.yaml", k) for k in (1, 2)]
    logs = [p.communicate(timeout=900)[0] for p in procs]
    for p, log in zip(procs, logs, strict=True):
        assert p.returncode == 0, log[-2000:]
    names = optuna.study.get_all_study_names(storage)
    assert len(names) == 1, names  # both joined one study
    study = optuna.load_study(study_name=names[0], storage=storage)
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(done) == 4  # 2 trials each, the paper-gain trial counted once
    workers = {t.user_attrs["worker"] for t in done}
    assert len(workers) == 2, workers
    paper = [t for t in done if t.params["xi"] == 10.0 and t.params["kp_c"] == 500.0]
    assert len(paper) == 1  # scored once, by the worker that created the study
    from contour_env.learn.tuning import sampler_seeds

    assert sampler_seeds(study) == [1, 2]  # each worker's own key: none lost to the other
    # The worker that finished last wrote the best feasible trial of all four (a trial that
    # chatters more than the untuned law is infeasible, however accurate: learn.tuning).
    from contour_env.learn.tuning import constraint_of

    docs = [yaml.safe_load((tmp_path / f"w{k}.yaml").read_text()) for k in (1, 2)]
    last = max(docs, key=lambda d: d["tuning"]["trials"])
    assert last["tuning"]["trials"] == 4
    feasible = [t for t in done if constraint_of(t)[0] <= 0.0]
    assert feasible  # the paper-gain trial has a ratio of exactly 1
    assert last["tuning"]["trials_infeasible"] == len(done) - len(feasible)
    assert last["tuning"]["best_value"] == min(t.value for t in feasible)
    best = min(feasible, key=lambda t: t.value)
    assert last["tuning"]["best_trial"] == best.number
    assert last["params"]["xi"] == best.params["xi"]


def test_tuner_refuses_a_study_of_another_objective(tmp_path):
    pytest.importorskip("optuna")
    from contour_env.learn.tuning import open_study

    storage = f"sqlite:///{tmp_path / 's.db'}"
    ident = {"split": "train", "scenarios": {"a": "h1"}, "seeds": [0], "suite_version": "v"}
    study, created = open_study(storage, "s", ident, 0)
    assert created and study.trials == []  # the paper's gains: scored by _run_trials
    _, created = open_study(storage, "s", ident, 1)
    assert not created and study.trials == []
    with pytest.raises(ValueError, match=r"another objective \(seeds: \[0\], here \[0, 1\]\)"):
        open_study(storage, "s", {**ident, "seeds": [0, 1]}, 2)


def test_tuner_bad_storage_is_one_line(tmp_path):
    pytest.importorskip("optuna")
    p = _tuner(tmp_path, "nosuchdb://x", "o.yaml", 0)
    out = p.communicate(timeout=300)[0]
    assert p.returncode == 2
    line = out.strip().splitlines()[-1]
    assert line.startswith("error: --storage 'nosuchdb://x': "), out
    bad = _tuner(tmp_path, f"sqlite:///{tmp_path / 'x.db'}", "o.yaml", 0, "--scenarios", "paper")
    out = bad.communicate(timeout=300)[0]
    assert bad.returncode == 2
    assert "--scenarios 'paper' is not a scenario of the train split" in out


# ---------------------------------------------------------------- the leaderboard on Ray
@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_leaderboard_on_ray_equals_the_local_run(local_ray, tmp_path):
    from contour_env.bench.leaderboard import main

    common = ["--methods", "CCCANTSMC,PID", "--scenarios", "tri_nominal_v2", "--seeds", "2"]
    common += ["--no-agents", "--no-plots", "--quiet", "--workers", "1"]
    assert main([*common, "--out", str(tmp_path / "local")]) == 0
    # Ray: one task per (method, scenario, seed): the finest blocks.
    assert main([*common, "--out", str(tmp_path / "ray"), "--ray", "--seed-block", "1"]) == 0
    a = json.loads((tmp_path / "local" / "leaderboard.json").read_text())
    b = json.loads((tmp_path / "ray" / "leaderboard.json").read_text())
    assert a["raw"].keys() == b["raw"].keys() == {"CCCANTSMC", "PID"}
    for m in a["raw"]:
        for s in a["raw"][m]:
            for k, v in a["raw"][m][s].items():
                x, y = np.asarray(v, float), np.asarray(b["raw"][m][s][k], float)
                assert x.shape == (2,)
                # bitwise: the same float64 values (NaN where the local run has NaN)
                assert np.array_equal(x.view(np.int64), y.view(np.int64)), (m, s, k)
    assert a["summary"] == b["summary"]
    assert b["provenance"]["ray"] == {"address": "local", "seed_block": 1}
    assert "ray" not in a["provenance"]


def test_leaderboard_seed_block_needs_ray(tmp_path, capsys):
    from contour_env.bench.leaderboard import main

    assert main(["--seed-block", "2", "--out", str(tmp_path / "x"), "--no-agents"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --seed-block must be >= 1 and needs --ray, got 2"


def test_leaderboard_ray_auto_without_a_cluster_is_one_line(tmp_path, capsys, monkeypatch):
    """``--ray auto`` where no cluster runs was Ray's 28-line ConnectionError; Ray's own
    failure is faked here (no cluster is started or looked for)."""
    ray = pytest.importorskip("ray")
    from contour_env.bench.leaderboard import main

    def no_cluster(*a, **k):
        raise ConnectionError("Could not find any running Ray instance.")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", no_cluster)
    argv = ["--methods", "PID", "--scenarios", "paper", "--no-agents", "--no-plots", "--quiet"]
    assert main([*argv, "--acrobot", "0", "--ray", "auto", "--out", str(tmp_path / "x")]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == (
        "error: --ray 'auto': Ray finds no running cluster here; start one with ray start "
        "--head, or give its address (HOST:PORT)"
    )
    assert not (tmp_path / "x").exists()
