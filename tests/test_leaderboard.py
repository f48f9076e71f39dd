"""The leaderboard through its command line, in a subprocess, on a tiny selection."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from contour_env.bench.leaderboard import aggregate_ci, bootstrap_ci
from contour_env.control.laws import make_controller
from contour_env.engine import simulate
from contour_env.model import metrics
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import (
    SPLITS,
    Scenario,
    get_scenario,
    load_suite,
    paper_scenario,
    scenarios_in_split,
)

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, check=True):
    r = subprocess.run(
        [sys.executable, str(ROOT / "eval" / "leaderboard.py"), "--quiet", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if check and r.returncode != 0:
        raise AssertionError(r.stderr)
    return r


CUSTOM = """
name: my_circle
split: test
description: a user's own scenario
contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0}
q0: reference
world:
  faults: [{type: BiasTorqueSpec, bias_nm: [2.0, 4.0], onset_s: 0.5}]
duration_s: 1.0
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lb") / "board"
    custom = out.parent / "custom.yaml"
    custom.write_text(CUSTOM)
    _cli(
        "--methods",
        "PID,CCCANTSMC",
        "--scenarios",
        "tri_bias",
        "--scenario-file",
        str(custom),
        "--seeds",
        "2",
        "--out",
        str(out),
        "--workers",
        "2",
    )
    return out


def test_outputs_and_provenance(run):
    for name in (
        "leaderboard.md",
        "leaderboard.csv",
        "leaderboard.json",
        "bar_contour_rms.png",
        "pareto_contour_vs_chattering.png",
    ):
        assert (run / name).stat().st_size > 100, name
    doc = json.loads((run / "leaderboard.json").read_text())
    prov = doc["provenance"]
    for key in ("git_commit", "packages", "suite_version", "scenario_hashes", "seeds", "date"):
        assert prov[key] is not None, key
    assert prov["seeds"] == [0, 1]
    assert prov["scenario_hashes"]["tri_bias"] == get_scenario("tri_bias").hash
    assert set(prov["scenario_hashes"]) == {"tri_bias", "my_circle"}
    md = (run / "leaderboard.md").read_text()
    assert "my_circle" in md and "tri_bias" in md and "CCCANTSMC" in md


def test_json_metrics_equal_direct_computation(run):
    doc = json.loads((run / "leaderboard.json").read_text())
    sc = get_scenario("tri_bias")
    res = simulate(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params)), [0, 1], record=True)
    tr = res.trajectories
    direct = metrics.summarize(tr["q"] - tr["qd"], tr["eps"], tr["tau"], sc.dt)
    raw = doc["raw"]["CCCANTSMC"]["tri_bias"]
    for k in metrics.METRIC_NAMES:
        np.testing.assert_allclose(raw[k], direct[k], rtol=1e-9, err_msg=k)
    row = next(
        r
        for r in doc["summary"]["per_scenario"]
        if r["method"] == "CCCANTSMC" and r["scenario"] == "tri_bias"
    )
    assert row["contour_rms"] == pytest.approx(np.mean(direct["contour_rms"]), rel=1e-12)
    assert row["contour_rms_lo"] <= row["contour_rms"] <= row["contour_rms_hi"]


def test_custom_scenario_was_scored(run):
    doc = json.loads((run / "leaderboard.json").read_text())
    raw = doc["raw"]["PID"]["my_circle"]
    assert len(raw["contour_rms"]) == 2 and all(np.isfinite(raw["contour_rms"]))
    row = next(r for r in doc["summary"]["per_scenario"] if r["scenario"] == "my_circle")
    assert row["split"] == "custom"


def test_existing_folder_needs_force(run):
    r = _cli(
        "--methods",
        "PID",
        "--scenarios",
        "tri_bias",
        "--seeds",
        "1",
        "--out",
        str(run),
        "--no-plots",
        check=False,
    )
    assert r.returncode == 2
    assert "exists and is not empty; pass --force" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert (run / "leaderboard.json").exists()  # nothing lost


@pytest.mark.parametrize(
    "args,pattern",
    [
        (["--methods", "PIDD"], "unknown method 'PIDD' (did you mean 'PID'?)"),
        (["--scenarios", "papr"], "unknown scenario 'papr' (did you mean 'paper'?)"),
        (["--seeds", "0"], "--seeds must be >= 1"),
    ],
)
def test_bad_input_one_clear_line(tmp_path, args, pattern):
    r = _cli(*args, "--out", str(tmp_path / "x"), check=False)
    assert r.returncode == 2
    assert pattern in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_bootstrap_intervals():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    lo, hi = bootstrap_ci(x)
    assert 1.0 <= lo < 2.5 < hi <= 4.0
    assert bootstrap_ci(np.full(5, 2.0)) == (2.0, 2.0)
    mean, lo, hi = aggregate_ci([np.array([1.0, 1.0]), np.array([3.0, 5.0])])
    assert mean == pytest.approx(2.5) and lo < mean < hi


def test_suite_splits_and_hashes():
    train, test = set(scenarios_in_split("train")), set(scenarios_in_split("test"))
    assert train and test and not (train & test)

    # The test split holds contours and fault classes that the train split does not.
    def contour_kinds(names):
        return {
            tuple(sorted(get_scenario(n).to_dict()["contour"].items())).__repr__() for n in names
        }

    def fault_kinds(names):
        return {f["type"] for n in names for f in get_scenario(n).to_dict()["world"]["faults"]}

    assert contour_kinds(test) - contour_kinds(train)
    assert fault_kinds(test) - fault_kinds(train)
    # The YAML paper scenario is the Python one (same hash), and hashes are unique.
    assert get_scenario("paper").hash == paper_scenario().hash
    hashes = [get_scenario(n).hash for n in SPLITS]
    assert len(set(hashes)) == len(hashes)
    # Round trip through plain data keeps the hash.
    sc = get_scenario("pentagon_loe")
    assert Scenario.from_dict(sc.to_dict()).hash == sc.hash


def test_scenario_file_errors(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(
        "name: x\ncontour: {type: circle, center: [0.2, 0.1], radius: 0.04, "
        "period_s: 1.0}\nspeed: 3\n"
    )
    with pytest.raises(ValueError, match="unknown key 'speed'"):
        load_suite(f)
    with pytest.raises(ValueError, match="does not exist"):
        load_suite(tmp_path / "missing.yaml")


def test_method_selection_keeps_given_agents_and_their_bases():
    from contour_env.bench.leaderboard import Method, select_methods

    pool = [
        Method("PID", "classical", "PID"),
        Method("CCCANTSMC", "classical"),
        Method("CCCANTSMC-tuned", "classical"),
    ]
    a = Method(
        "run_seed0", "agent", "CCCANTSMC", {}, "runs/run_seed0/best_model.zip", "CCCANTSMC-tuned"
    )
    b = Method("run_seed0", "agent", "CCCANTSMC", {}, "runs/run_seed0/model.zip", "CCCANTSMC-tuned")
    got = select_methods(pool, [a, b], "PID")
    # The agents whatever --methods says, told apart by file name, and their base scored too.
    assert [m.name for m in got] == ["CCCANTSMC-tuned", "PID", "run_seed0", "run_seed0_model"]
    assert [m.name for m in select_methods(pool, [], None)] == [m.name for m in pool]
    with pytest.raises(ValueError, match="unknown method 'PIX'"):
        select_methods(pool, [a], "PIX")
    with pytest.raises(ValueError, match="a method named 'run_seed0_model' is already scored"):
        select_methods(pool, [a, b, b], None)
