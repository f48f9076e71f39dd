"""The leaderboard through its command line, in a subprocess, on a tiny selection; its
statistics (effort beside accuracy, deterministic scenarios, the seed-resolution rule), its
progress lines, output permissions and the Acrobot-step figure."""

import io
import json
import os
import re
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from contour_env.bench.leaderboard import (
    aggregate_ci,
    bootstrap_ci,
    is_deterministic,
    relative_ci,
    seeds_per_scenario,
)
from contour_env.bench.runtime import Progress, usable_cpus
from contour_env.bench.stats import SCORES, dominance, interval_within, summarize_results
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
#: A stochastic train scenario of the default suite (v1's tri_bias, v2's tri_bias_v2).
STOCH = next(n for n, sp in load_suite().splits.items() if sp == "train" and "bias" in n)


def _cli(*args, check=True, quiet=True, cwd=None):
    r = subprocess.run(
        [sys.executable, str(ROOT / "eval" / "leaderboard.py"), *(["--quiet"] * quiet), *args],
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=lambda: os.umask(0o022),
        cwd=cwd,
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
def run_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("lb") / "board"
    custom = out.parent / "custom.yaml"
    custom.write_text(CUSTOM)
    r = _cli(
        "--methods",
        "PID,CCCANTSMC",
        "--scenarios",
        f"{STOCH},paper_nofault",
        "--scenario-file",
        str(custom),
        "--seeds",
        "2",
        "--out",
        str(out),
        "--workers",
        "2",
        "--acrobot",
        "300",
        quiet=False,
    )
    return out, r


@pytest.fixture(scope="module")
def run(run_result):
    return run_result[0]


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
    from contour_env.bench.leaderboard import numpy_simd

    assert prov["numpy_simd"] == numpy_simd()  # the math kernels the scores came from
    assert prov["scenario_hashes"][STOCH] == get_scenario(STOCH).hash
    assert set(prov["scenario_hashes"]) == {STOCH, "paper_nofault", "my_circle"}
    # Files inside the repository are recorded relative to it, as the committed copies in
    # docs/data/ must be (no machine's absolute path).
    assert prov["suite_file"] == "src/contour_env/data/suite_v2.yaml"
    for m in prov["methods"]:
        assert m["path"] is None or not Path(m["path"]).is_absolute(), m
    md = (run / "leaderboard.md").read_text()
    assert "my_circle" in md and STOCH in md and "CCCANTSMC" in md


def test_json_metrics_equal_direct_computation(run):
    doc = json.loads((run / "leaderboard.json").read_text())
    sc = get_scenario(STOCH)
    res = simulate(sc, make_controller("CCCANTSMC", TwoLinkArm(sc.params)), [0, 1], record=True)
    tr = res.trajectories
    direct = metrics.summarize(tr["q"] - tr["qd"], tr["eps"], tr["tau"], sc.dt)
    raw = doc["raw"]["CCCANTSMC"][STOCH]
    for k in metrics.METRIC_NAMES:
        np.testing.assert_allclose(raw[k], direct[k], rtol=1e-9, err_msg=k)
    row = next(
        r
        for r in doc["summary"]["per_scenario"]
        if r["method"] == "CCCANTSMC" and r["scenario"] == STOCH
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
        STOCH,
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


def test_force_never_deletes_the_working_folder_or_a_folder_that_is_no_board(tmp_path):
    """``--out . --force`` once deleted everything in the working folder and then crashed on
    the rename; ``--force`` on a folder with files but no ``leaderboard.json`` deleted them."""
    keep = tmp_path / "keep.txt"
    keep.write_text("precious")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    argv = ["--methods", "PID", "--scenarios", STOCH, "--seeds", "1", "--no-plots", "--force"]
    for out, line in [
        (".", "error: --out '.': it is the working folder, which replacing it would delete"),
        ("mine", "error: --out 'mine': it is not empty and holds no leaderboard.json, so it is "
         "not an earlier leaderboard's folder"),
    ]:  # fmt: skip
        r = _cli(*argv, "--acrobot", "0", "--out", out, check=False, cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        (err,) = r.stderr.strip().splitlines()
        assert err.startswith(line)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt", "mine"]
    assert keep.read_text() == "precious"
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize(
    "args,pattern",
    [
        (["--methods", "PIDD"], "unknown method 'PIDD' (did you mean 'PID'?)"),
        (["--scenarios", "papr"], "unknown scenario 'papr' (did you mean 'paper'?)"),
        (["--seeds", "0"], "--seeds must be"),
    ],
)
def test_bad_input_one_clear_line(tmp_path, args, pattern):
    r = _cli(*args, "--out", str(tmp_path / "x"), check=False)
    assert r.returncode == 2
    assert pattern in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args,line",
    [
        (["--methods", "", "--no-agents"], "--methods '' names no method, and no --agent is given"),
        (["--methods", " , ", "--no-agents"], "--methods ' , ' names no method, and no --agent"),
        (["--scenarios", ""], "--scenarios '' names no scenario, and no --scenario-file is given"),
        (["--first-seed", "-1"], "--first-seed must be a non-negative integer, got -1"),
        (["--acrobot", "-5"], "--acrobot must be >= 0 steps (0: not timed), got -5"),
        (
            ["--workers", str(usable_cpus() + 1)],
            f"--workers must be at most {usable_cpus()} (the CPUs this process may use), got "
            f"{usable_cpus() + 1}",
        ),
        (
            ["--ray", "--workers", str(usable_cpus() + 1)],  # a local Ray instance
            f"--workers must be at most {usable_cpus()} (the CPUs this process may use), got "
            f"{usable_cpus() + 1}",
        ),
        (
            ["--scenarios", "tri_loe_v2", "--split", "test"],
            "scenario 'tri_loe_v2' is in the train split of suite v2, not --split test: pass "
            "--split train or --split all",
        ),
        (["--trust-agent-code"], "--trust-agent-code applies to --agent files"),
    ],
)
def test_an_empty_selection_or_a_negative_count_is_one_line(tmp_path, capsys, args, line):
    """``--methods ''`` used to end in an IndexError and ``--scenarios ''`` in "max() arg is an
    empty sequence"; a negative ``--first-seed`` named no flag and ``--acrobot -5`` passed."""
    from contour_env.bench.leaderboard import main

    argv = ["--methods", "PID", "--scenarios", "paper", "--quiet", "--acrobot", "0", *args]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"error: {line}")
    assert not (tmp_path / "x").exists()


def test_workers_are_bounded_by_the_cpus_this_process_may_use(tmp_path, capsys, monkeypatch):
    """``taskset -c 0`` or a container's cpuset: the affinity mask, not the machine's count."""
    from contour_env.bench.leaderboard import main

    monkeypatch.delattr(os, "process_cpu_count", raising=False)  # Python 3.13's: the mask too
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    assert usable_cpus() == 1
    argv = ["--methods", "PID", "--scenarios", "paper", "--quiet", "--acrobot", "0"]
    assert main([*argv, "--workers", "2", "--out", str(tmp_path / "x")]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == "error: --workers must be at most 1 (the CPUs this process may use), got 2"
    monkeypatch.delattr(os, "sched_getaffinity")  # an OS with no mask: the count
    assert usable_cpus() == 64


def test_scenario_selection_twice_named_once_and_split_beside_a_file(tmp_path):
    """A scenario named twice in ``--scenarios`` was scored twice and weighed twice in the
    headline; ``--split`` beside ``--scenario-file`` (and no ``--scenarios``) was ignored."""
    from contour_env.bench.leaderboard import _resolve_scenarios, build_parser
    from contour_env.model.scenarios import get_suite, scenarios_in_split

    f = tmp_path / "c.yaml"
    f.write_text(
        "name: my_circle\ncontour: {type: circle, center: [0.2, 0.1], radius: 0.04, "
        "period_s: 1.0}\nq0: reference\nduration_s: 0.5\n"
    )
    chosen = get_suite("v2")

    def names(*argv):
        scenarios, splits = _resolve_scenarios(build_parser().parse_args(list(argv)), chosen)
        return [s.name for s in scenarios], splits

    got, _ = names("--scenarios", "paper,tri_fast_v2,paper")
    assert got == ["paper", "tri_fast_v2"]
    assert names("--scenario-file", str(f))[0] == ["my_circle"]  # the file alone
    got, splits = names("--split", "validation", "--scenario-file", str(f))
    assert got == [*scenarios_in_split("validation", suite=2), "my_circle"]
    assert splits["my_circle"] == "custom" and splits["paper_nofault"] == "validation"
    assert names()[0] == scenarios_in_split("all", suite=2)  # the default: the whole suite


def test_a_bad_name_is_reported_before_the_output_folder(run, tmp_path):
    """A typo is named even where the folder would also need --force; a file at --out is one
    line too (it once gave a NotADirectoryError), and stays as it was."""
    r = _cli("--methods", "PIDD", "--out", str(run), "--acrobot", "0", check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "unknown method 'PIDD' (did you mean 'PID'?)" in r.stderr
    (tmp_path / "file").write_text("kept")
    r = _cli("--methods", "PID", "--scenarios", STOCH, "--out", str(tmp_path / "file"),
             "--acrobot", "0", check=False)  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "is a file; expected a folder" in r.stderr
    r = _cli("--methods", "PID", "--scenarios", STOCH, "--out", str(tmp_path / "file" / "sub"),
             "--acrobot", "0", check=False)  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert f": {str(tmp_path / 'file')!r} is a file; expected a folder" in r.stderr
    assert (tmp_path / "file").read_text() == "kept"


def test_bootstrap_intervals():
    x = np.array([1.0, 2.0, 3.0, 4.0])
    lo, hi = bootstrap_ci(x)
    assert 1.0 <= lo < 2.5 < hi <= 4.0
    assert bootstrap_ci(np.full(5, 2.0)) == (2.0, 2.0)
    mean, lo, hi = aggregate_ci([np.array([1.0, 1.0]), np.array([3.0, 5.0])])
    assert mean == pytest.approx(2.5) and lo < mean < hi


def test_bootstrap_intervals_are_the_resamples_drawn_in_turn():
    """The intervals, whose resample indices are drawn once and cached, are the percentile
    bootstrap written out: fresh draws from default_rng(seed), one (n_boot, n) array per
    distinct seed count in the order the counts first appear, shared by every scenario of that
    count (its seeds are the same seeds), whatever was asked before (mixed sizes, repeated
    calls)."""
    rng = np.random.default_rng(7)
    xs = [rng.lognormal(size=n) for n in (5, 3, 5)]
    refs = [rng.lognormal(size=x.size) for x in xs]

    def draws(seed, sizes, n_boot=400):
        g = np.random.default_rng(seed)
        drawn = {}
        for n in sizes:
            drawn.setdefault(n, g.integers(0, n, size=(n_boot, n)))
        return [drawn[n] for n in sizes]

    xs.insert(1, np.array([2.5]))  # a deterministic scenario: one episode, no draw
    refs.insert(1, np.array([1.5]))
    for _ in range(2):  # the second round reads the cache
        (idx,) = draws(3, (5,))
        expect = tuple(np.percentile(np.mean(xs[0][idx], axis=1), [2.5, 97.5]))
        assert bootstrap_ci(xs[0], n_boot=400, seed=3) == expect
        sizes = (5, 1, 3, 5)
        boots = sum(np.mean(x[i], axis=1) for x, i in zip(xs, draws(1, sizes), strict=True))
        lo, hi = np.percentile(boots / 4, [2.5, 97.5])
        assert aggregate_ci(xs, n_boot=400, seed=1)[1:] == (lo, hi)
        logs = sum(
            np.log(np.mean(x[i], axis=1) / np.mean(r[i], axis=1))
            for x, r, i in zip(xs, refs, draws(2, sizes), strict=True)
        )
        lo, hi = np.exp(np.percentile(logs / 4, [2.5, 97.5]))
        assert relative_ci(xs, refs, n_boot=400, seed=2)[1:] == (lo, hi)


def test_seed_blocks_joined_keep_which_workers_compiled():
    from contour_env.bench.leaderboard import _join_blocks

    def part(compiled, pid):
        info = {"n_seeds": 2, "seconds": 1.0, "pid": pid, "compiled": compiled}
        return "m", "s", {"contour_rms": np.ones(2)}, None, info

    info = _join_blocks([part(False, 1), part(True, 2), part(True, 3)])[4]
    assert info["compiled"] is True and info["compiled_pids"] == [2, 3]
    assert info["n_seeds"] == 6 and info["tasks"] == 3
    assert _join_blocks([part(False, 1), part(False, 2)])[4]["compiled"] is False


def test_aggregate_rows_with_an_undefined_ratio_sort_last():
    from contour_env.bench.leaderboard import Method
    from contour_env.bench.report import _aggregate_markdown

    ok = np.array([1.0, 2.0, 3.0])
    methods = [Method(n, "classical") for n in ("CCCANTSMC", "PID", "A")]
    scores = {
        "CCCANTSMC": {"s": {k: ok for k in SCORES}},
        "PID": {"s": {k: np.full(3, np.nan) for k in SCORES}},  # no score: a NaN ratio
        "A": {"s": {k: ok / 2 for k in SCORES}},
    }
    summary = summarize_results(scores, methods, ["s"], {"s": "test"})
    out = []
    _aggregate_markdown(out.append, summary)
    names = [ln.split("|")[1].strip() for ln in "".join(out).splitlines() if ln.startswith("| ")]
    assert names[1:] == ["A", "CCCANTSMC", "PID"]  # after the header row


def test_aggregate_intervals_resample_the_seeds_jointly_across_scenarios():
    """Seed k is one draw of the world in every scenario, so scenarios' scores move together
    with it: an aggregate of two scenarios whose seeds score alike has the interval of either
    alone (independent resampling per scenario gave one about 1/sqrt(2) as wide), and two that
    move in opposite directions cancel to a point."""
    x = np.random.default_rng(4).lognormal(size=50)
    lo1, hi1 = bootstrap_ci(x)
    _, lo, hi = aggregate_ci([x, x])
    assert (lo, hi) == pytest.approx((lo1, hi1), rel=1e-12)
    _, lo, hi = aggregate_ci([x, 2 * x.mean() - x])
    assert hi - lo < 1e-12
    ref = np.random.default_rng(5).lognormal(size=50)
    r1 = relative_ci([x], [ref])
    r2 = relative_ci([x, x], [ref, ref])
    assert r2 == pytest.approx(r1, rel=1e-12)


def test_the_headline_ratio_is_the_geometric_mean_of_the_scenarios_ratios():
    """Ratios 2 and 0.5 on two scenarios: the geometric mean 1 (the arithmetic one, 1.25,
    would let one bad scenario outweigh a good one), inside its own interval."""
    rng = np.random.default_rng(8)
    ref = [rng.lognormal(size=20), rng.lognormal(size=20)]
    x = [2.0 * ref[0] * rng.lognormal(0, 0.1, 20), 0.5 * ref[1] * rng.lognormal(0, 0.1, 20)]
    point, lo, hi = relative_ci(x, ref)
    ratios = [np.mean(a) / np.mean(b) for a, b in zip(x, ref, strict=True)]
    assert point == pytest.approx(np.sqrt(ratios[0] * ratios[1]), rel=1e-12)
    assert lo < point < hi


def _board(scores, methods):
    return summarize_results(scores, methods, list(next(iter(scores.values()))), {})


def test_dominance_is_resolved_only_when_both_intervals_lie_below_one():
    """``dominates_ref_ci`` ("the seeds resolve it") needs each interval's upper end below 1;
    a point below 1 with an interval across it is dominance, not resolved."""
    from contour_env.bench.leaderboard import Method

    rng = np.random.default_rng(9)
    ref = {k: rng.lognormal(size=4) for k in SCORES}
    methods = [Method("CCCANTSMC", "classical"), Method("A", "classical")]
    for scale, noise, resolved in ((0.97, 0.3, False), (0.5, 0.01, True)):
        a = {k: scale * v * rng.lognormal(0, noise, 4) for k, v in ref.items()}
        row = next(
            r
            for r in _board({"CCCANTSMC": {"s": ref}, "A": {"s": a}}, methods)["aggregate"]
            if r["method"] == "A"
        )
        if not resolved:  # this draw's point lies below 1, its interval across it
            assert row["rel_contour"] < 1 < row["rel_contour_hi"], row
        assert row["dominates_ref"] == dominance(row["rel_contour"], row["rel_chattering"])
        assert row["dominates_ref_ci"] is resolved
        assert row["dominates_ref_ci"] == (
            row["rel_contour_hi"] < 1 and row["rel_chattering_hi"] < 1
        )


def test_do_no_harm_compares_an_agent_with_its_own_base_not_the_reference():
    """An agent on PID: 2 % above PID is no harm, though far above the reference CCCANTSMC;
    10 % above PID is harm on that scenario."""
    from contour_env.bench.leaderboard import Method

    rng = np.random.default_rng(10)
    ccc = {k: rng.lognormal(size=6) for k in SCORES}
    pid = {k: 3.0 * v for k, v in ccc.items()}
    methods = [
        Method("CCCANTSMC", "classical"),
        Method("PID", "classical"),
        Method("A", "agent", base="PID"),
    ]
    for factor, harm in ((1.02, False), (1.10, True)):
        a = {k: factor * v for k, v in pid.items()}
        out = _board({"CCCANTSMC": {"s": ccc}, "PID": {"s": pid}, "A": {"s": a}}, methods)
        row = next(r for r in out["per_scenario"] if r["method"] == "A")
        assert row["harm"] is harm and row["vs_base"] == pytest.approx(factor, rel=1e-12)
        agg = next(r for r in out["aggregate"] if r["method"] == "A")
        assert agg["harm_scenarios"] == (["s"] if harm else [])
        assert agg["rel_contour"] == pytest.approx(3.0 * factor, rel=1e-12)  # vs the reference


def test_each_group_ranks_and_splits_from_its_own_scenarios():
    """A beats B on the train and validation scenarios and B beats A on the test one: A's
    mean rank is 1 on train, 2 on test and 4/3 over all, and every split the board holds has
    its group (the held-out test split's among them)."""
    from contour_env.bench.leaderboard import Method

    one = {k: np.array([1.0, 1.1]) for k in SCORES}
    two = {k: 2 * v for k, v in one.items()}
    three = {k: 3 * v for k, v in one.items()}
    scores = {
        "CCCANTSMC": {"tr": three, "va": three, "te": three},  # last everywhere
        "A": {"tr": one, "va": one, "te": two},
        "B": {"tr": two, "va": two, "te": one},
    }
    splits = {"tr": "train", "va": "validation", "te": "test"}
    methods = [Method(n, "classical") for n in scores]
    out = summarize_results(scores, methods, list(splits), splits)
    rank = {(r["method"], r["group"]): r["mean_rank"] for r in out["aggregate"]}
    assert {g for _, g in rank} == {"all", "train", "validation", "test"}
    assert rank["A", "train"] == rank["A", "validation"] == 1 and rank["A", "test"] == 2
    assert rank["B", "train"] == 2 and rank["B", "test"] == 1
    assert rank["A", "all"] == pytest.approx(4 / 3) and rank["B", "all"] == pytest.approx(5 / 3)


def test_do_no_harm_is_within_five_percent_of_the_base():
    """The rule the README states (harm: a mean contour RMS more than 5 % above the base's),
    on both sides of its edge."""
    from contour_env.bench.leaderboard import Method
    from contour_env.bench.stats import HARM_THRESHOLD

    assert HARM_THRESHOLD == 0.05
    assert "more than 5 % worse" in (ROOT / "README.md").read_text().replace("\n", " ")
    base = {k: np.array([1.0, 2.0, 3.0]) for k in SCORES}
    methods = [Method("CCCANTSMC", "classical"), Method("A", "agent", base="CCCANTSMC")]
    for factor, harm in ((1.045, False), (1.055, True)):
        a = {k: factor * v for k, v in base.items()}
        out = _board({"CCCANTSMC": {"s": base}, "A": {"s": a}}, methods)
        assert next(r for r in out["per_scenario"] if r["method"] == "A")["harm"] is harm


def test_a_random_scenario_on_one_seed_gets_no_interval():
    """``--seeds 1`` on a random scenario printed a zero-width "95 %" interval and
    "yes (CI)": now no interval, marked "(1 seed)"."""
    from contour_env.bench.leaderboard import Method
    from contour_env.bench.report import _ci, _dominates

    methods = [Method("CCCANTSMC", "classical"), Method("A", "agent", base="CCCANTSMC")]
    score = {k: np.array([1.0]) for k in SCORES}
    scores = {"CCCANTSMC": {"s": dict(score)}, "A": {"s": {k: v / 2 for k, v in score.items()}}}
    out = summarize_results(scores, methods, ["s"], {"s": "test"})
    row = next(r for r in out["per_scenario"] if r["method"] == "A")
    assert row["one_seed"] and row["contour_rms_lo"] is None and row["vs_base_lo"] is None
    assert _ci(row, "contour_rms") == "0.500 (1 seed)"
    agg = next(r for r in out["aggregate"] if r["method"] == "A")
    assert agg["one_seed"] and agg["rel_contour_lo"] is None and agg["dominates_ref_ci"] is None
    assert _ci(agg, "rel_contour") == "0.500 (1 seed)" and _dominates(agg) == "yes (1 seed)"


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
    circle = "contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0}\n"
    for extra, line in (  # once a TypeError, numpy's "could not convert string to float: 'r'"
        ("name: x\nduration_s: abc\n", "Scenario.duration_s must be a number, got 'abc'"),
        ("name: x\ndt: true\n", "Scenario.dt must be a number, got True"),
        ("name: x\nq0: refrence\n", "q0 must be reference or two angles [rad], got 'refrence'"),
        ("name: x\nq0: [0.1, a]\n", "Scenario.q0 must be two finite numbers, got (0.1, 'a')"),
        ("name: my circle/x\n", "scenario name 'my circle/x': use letters, digits and _ . + -"),
        ("name: ..\n", "scenario name '..': use letters"),
    ):
        f.write_text(extra + circle)
        with pytest.raises(ValueError) as exc:
            load_suite(f)
        assert line in str(exc.value) and "\n" not in str(exc.value)


def test_a_scenario_file_may_not_reuse_a_scored_name(tmp_path, capsys):
    """The scores are kept by scenario name: a file's 'paper' beside the suite's would merge."""
    from contour_env.bench.leaderboard import main as board_main

    f = tmp_path / "paper.yaml"
    f.write_text(
        "name: paper\ncontour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0}\n"
    )
    argv = ["--scenarios", "paper", "--scenario-file", str(f), "--methods", "PID"]
    assert board_main([*argv, "--out", str(tmp_path / "o"), "--acrobot", "0"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == (
        f"error: --scenario-file {str(f)!r}: a scenario named 'paper' is scored already (from "
        "the suite or an earlier file); rename it"
    )
    assert not (tmp_path / "o").exists()


def test_method_selection_keeps_given_agents_and_their_bases(capsys):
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
    # the renamed agent is told, on stderr
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "note: --agent 'runs/run_seed0/model.zip': the name 'run_seed0' is taken; scored as "
        "'run_seed0_model'"
    )
    # a third time names both names taken (it named only 'run_seed0_model', a name the user
    # never gave)
    with pytest.raises(ValueError) as exc:
        select_methods(pool, [a, b, b], None)
    assert str(exc.value) == (
        "--agent 'runs/run_seed0/model.zip': methods named 'run_seed0' and 'run_seed0_model' "
        "(its name with its file's) are already scored; is it given a third time?"
    )


def test_bad_inputs_are_refused_before_acrobot_is_timed(tmp_path, monkeypatch, capsys):
    """The board timed Acrobot-v1 (about a second) before it looked at ``--agent``,
    ``--scenarios`` or ``--out``: a mistake is one line at once now."""
    from contour_env.bench import leaderboard

    def no_timing(steps):
        raise AssertionError("Acrobot-v1 timed before the inputs were checked")

    monkeypatch.setattr(leaderboard, "acrobot_steps_per_s", no_timing)
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    for argv, start in (
        (["--agent", str(tmp_path / "nope")], "error: agent file"),
        (["--scenarios", "papr"], "error: unknown scenario 'papr'"),
        (["--out", str(tmp_path / "taken")], f"error: output folder {str(tmp_path / 'taken')!r}"),
    ):
        out = [] if "--out" in argv else ["--out", str(tmp_path / "o")]
        assert leaderboard.main([*argv, *out, "--methods", "PID", "--quiet"]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(start), line
    assert not (tmp_path / "o").exists()


def test_an_agent_whose_base_the_board_does_not_score_is_one_line():
    """A v1 agent with ``base: PID-tuned`` (a tuned law of v2 only) was scored with do-no-harm
    "none": no base had been scored to compare with."""
    from contour_env.bench.leaderboard import Method, select_methods

    pool = [Method("PID", "classical", "PID"), Method("CCCANTSMC-tuned", "classical")]
    agent = Method("mine", "agent", "CCCANTSMC", {}, "agents/mine", "PID-tuned")
    with pytest.raises(ValueError) as exc:
        select_methods(pool, [agent], None)
    assert str(exc.value) == (
        "agent 'mine': its base 'PID-tuned' is not a method of this board, so its do-no-harm "
        "check would compare with nothing; this suite's methods: PID, CCCANTSMC-tuned"
    )


# ---------------------------------------------------------------- effort beside accuracy
def _agg(doc, method, group="all"):
    return next(
        r for r in doc["summary"]["aggregate"] if r["method"] == method and r["group"] == group
    )


def test_relative_chattering_is_the_paired_geometric_mean(run):
    doc = json.loads((run / "leaderboard.json").read_text())
    raw = doc["raw"]
    names = list(doc["provenance"]["scenario_hashes"])
    for key, rel in (("chattering", "rel_chattering"), ("contour_rms", "rel_contour")):
        logs = [
            np.log(np.mean(raw["PID"][n][key]) / np.mean(raw["CCCANTSMC"][n][key])) for n in names
        ]
        row = _agg(doc, "PID")
        assert row[rel] == pytest.approx(np.exp(np.mean(logs)), rel=1e-12), rel
        assert row[f"{rel}_lo"] <= row[rel] <= row[f"{rel}_hi"]
        assert _agg(doc, "CCCANTSMC")[rel] == pytest.approx(1.0)
    pid = _agg(doc, "PID")
    assert pid["dominates_ref"] == dominance(pid["rel_contour"], pid["rel_chattering"])
    assert _agg(doc, "CCCANTSMC")["dominates_ref"] is None  # the reference itself
    md = (run / "leaderboard.md").read_text()
    assert "chattering / CCCANTSMC (geo. mean)" in md and "saturation share" in md


def test_dominance_and_interval_rule():
    assert dominance(0.9, 0.8) and dominance(1.0, 0.5) and dominance(0.5, 1.0)
    assert not dominance(1.0, 1.0) and not dominance(0.5, 1.2) and not dominance(1.1, 0.2)
    assert interval_within(1.0, 0.96, 1.04) and interval_within(2.0, 1.91, 2.09)
    assert not interval_within(1.0, 0.94, 1.01) and not interval_within(2.0, 1.95, 2.2)


def test_relative_ci_needs_paired_seeds():
    with pytest.raises(ValueError, match="pairs seeds: got 3 scores against 2"):
        relative_ci([np.ones(3)], [np.ones(2)])
    with pytest.raises(ValueError, match="at least one scenario, got 0 and 0"):
        relative_ci([], [])


def test_a_diverged_reference_gives_no_ratio_and_nan_scores_rank_last_as_harm():
    """x / inf was 0, so a group holding a scenario where the reference diverged read 0.000
    (better than anything) for every method; NaN means compared false, so an agent whose
    scores were NaN did "no harm" and took an arbitrary rank."""
    from contour_env.bench.leaderboard import Method

    ok = np.array([1.0, 2.0])
    r = relative_ci([ok, ok], [ok, np.array([1.0, np.inf])])
    assert all(np.isnan(v) for v in r)
    assert relative_ci([np.array([1.0, np.inf])], [ok])[0] == np.inf  # the method diverged
    methods = [Method("CCCANTSMC", "classical"), Method("A", "agent", base="CCCANTSMC"),
               Method("B", "agent", base="CCCANTSMC")]  # fmt: skip
    base = {k: ok for k in SCORES}
    nan = {k: np.full(2, np.nan) for k in SCORES}
    scores = {"CCCANTSMC": {"s": base}, "A": {"s": nan}, "B": {"s": base}}
    rows = {r["method"]: r for r in summarize_results(scores, methods, ["s"], {"s": "test"})[
        "per_scenario"]}  # fmt: skip
    assert rows["A"]["harm"] is True and rows["B"]["harm"] is False
    assert rows["A"]["rank"] == 3


def test_saturation_share_online_equals_whole_trajectory():
    rng = np.random.default_rng(3)
    n, t, dt = 4, 200, 1e-3
    e, eps, tau = rng.normal(size=(n, t, 2)), rng.normal(size=(n, t)), rng.normal(size=(n, t, 2))
    sat = rng.random((n, t, 2)) > 0.8
    om = metrics.OnlineMetrics(n, dt)
    for k in range(t):
        om.update(e[:, k], eps[:, k], tau[:, k], saturated=sat[:, k])
    online, whole = om.result(), metrics.summarize(e, eps, tau, dt, saturated=sat)
    # Either joint at its limit counts the tick once: the share is the mean of the "any".
    np.testing.assert_allclose(whole["saturation_share"], np.mean(np.any(sat, axis=2), axis=1))
    for k in whole:
        np.testing.assert_allclose(online[k], whole[k], rtol=1e-12, err_msg=k)
    # Without the flags an engine gives no share (rather than a silent 0).
    om2 = metrics.OnlineMetrics(n, dt)
    om2.update(e[:, 0], eps[:, 0], tau[:, 0])
    assert "saturation_share" not in om2.result()


def test_scores_of_signals_whose_values_are_known():
    """Each score on a signal with a known value, whole-run and online: torque RMS over both
    joints (3 N m held on joint 1, 4 and 5 in turn on joint 2: sqrt((9 + 20.5) / 2)), contour
    RMS and maximum of a +-a square wave (a), per-joint RMS of constant errors, and
    chattering, the torque's total variation per second summed over the joints (joint 2's
    toggle: T - 1 unit steps in T ticks)."""
    n, t, dt, a = 1, 100, 1e-3, 0.002
    tau = np.zeros((n, t, 2))
    tau[..., 0] = 3.0
    tau[..., 1] = 4.0 + (np.arange(t) % 2)
    eps = a * np.where(np.arange(t) % 2, 1.0, -1.0)[None]
    e = np.broadcast_to([0.01, -0.03], (n, t, 2)).copy()
    om = metrics.OnlineMetrics(n, dt)
    for k in range(t):
        om.update(e[:, k], eps[:, k], tau[:, k])
    for got in (metrics.summarize(e, eps, tau, dt), om.result()):
        assert got["torque_rms"][0] == pytest.approx(np.sqrt((9.0 + (16.0 + 25.0) / 2) / 2))
        assert got["contour_rms"][0] == pytest.approx(a) and got["contour_max"][0] == a
        assert (got["joint1_rms"][0], got["joint2_rms"][0]) == pytest.approx((0.01, 0.03))
        assert got["chattering"][0] == pytest.approx((t - 1) / (t * dt))


def test_saturation_share_from_a_clipped_command():
    """A command pinned above the limit for the first 30 ticks of 100 is at the limit 30 %."""
    limit = 50.0
    cmd = np.zeros((1, 100, 2))
    cmd[0, :30, 1] = 80.0
    applied = np.clip(cmd, -limit, limit)
    share = metrics.saturation_share(np.abs(cmd) >= limit)
    assert share[0] == pytest.approx(0.3)
    assert np.max(np.abs(applied)) == limit


# ---------------------------------------------------------------- deterministic scenarios
def test_deterministic_scenario_scored_once_without_interval(run):
    doc = json.loads((run / "leaderboard.json").read_text())
    prov = doc["provenance"]
    assert prov["deterministic_scenarios"] == ["paper_nofault"]
    assert prov["seeds_per_scenario"]["paper_nofault"] == [0]
    assert len(doc["raw"]["PID"]["paper_nofault"]["contour_rms"]) == 1
    row = next(
        r
        for r in doc["summary"]["per_scenario"]
        if r["scenario"] == "paper_nofault" and r["method"] == "PID"
    )
    assert row["deterministic"] and row["n_seeds"] == 1
    assert row["contour_rms_lo"] is None and row["contour_rms_hi"] is None
    md = (run / "leaderboard.md").read_text()
    assert "paper_nofault (deterministic, 1 seed)" in md
    assert "scored once: paper_nofault" in md


def test_is_deterministic_by_the_episodes():
    assert is_deterministic(get_scenario("paper")) and is_deterministic(
        get_scenario("paper_nofault")
    )
    assert not is_deterministic(get_scenario(STOCH))
    seeds = seeds_per_scenario([get_scenario("paper"), get_scenario(STOCH)], 3, first_seed=5)
    assert seeds == {"paper": [5], STOCH: [5, 6, 7]}


def test_a_random_scenario_with_no_seed_count_gets_the_documented_ten(tmp_path):
    """A scenario file without ``seeds:`` is scored on 10 seeds (README: "default 10"), and
    one with ``seeds: 3`` on 3."""
    import yaml

    from contour_env.model.scenarios import load_suite

    base = get_scenario(STOCH).to_dict()
    for name, extra, n in (("mine", {}, 10), ("mine3", {"seeds": 3}, 3)):
        f = tmp_path / f"{name}.yaml"
        f.write_text(yaml.safe_dump({**base, "name": name, **extra}))
        (sc,) = load_suite(f).scenarios.values()
        assert seeds_per_scenario([sc], None) == {name: list(range(n))}
    assert "`seeds: 3` (scored on 3 seeds; default 10)" in (ROOT / "README.md").read_text()


# ---------------------------------------------------------------- the seed-resolution rule
def test_seed_resolution_matches_a_direct_computation():
    from contour_env.bench.resolution import seed_resolution
    from contour_env.learn.agents import named_controllers

    rows = {
        r["scenario"]: r
        for r in seed_resolution(["tri_bias", "paper_nofault"], n_seeds=4, suite="v1")
    }
    det = rows["paper_nofault"]
    assert det["deterministic"] and det["n_seeds"] == 1 and det["ok"] is None and det["lo"] is None
    sc = get_scenario("tri_bias")
    arm = TwoLinkArm(sc.params)
    ctrl, params = named_controllers("v1")["CCCANTSMC-tuned"]
    x = simulate(sc, make_controller(ctrl, arm, sc.dt, **params), range(4), engine="numpy")
    r = simulate(sc, make_controller("CCCANTSMC", arm, sc.dt), range(4), engine="numpy")
    ratio, lo, hi = relative_ci([x.metrics["contour_rms"]], [r.metrics["contour_rms"]])
    row = rows["tri_bias"]
    assert row["ratio"] == pytest.approx(ratio, rel=1e-9)
    assert (row["lo"], row["hi"]) == pytest.approx((lo, hi), rel=1e-9)
    assert row["ok"] == interval_within(ratio, lo, hi)
    assert row["half_width"] == pytest.approx(max(hi / ratio - 1, 1 - lo / ratio))


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="issue 14 item 5 is not met: at 50 seeds the paired intervals of CCCANTSMC-tuned / "
    "CCCANTSMC on v2 are +-6.5 % (tri_saturation_v2) to +-25 % (tri_stuck_v2), mostly the "
    "drawn drive chain, not chaos (docs/benchmark.md, 'Can the seeds resolve v2?'); strict, so "
    "this fails once the suite meets the rule and the mark must go",
)
def test_default_suite_seeds_resolve_every_scenario():
    """Issue 14 item 5: at the suite's seed counts, CCCANTSMC-tuned / CCCANTSMC has a paired
    95 % interval within +-5 % on every scenario of the default suite (v2 onwards; v1's
    tri_stuck is decided by chaos at the onset and stays as it was)."""
    from contour_env.bench.resolution import seed_resolution

    suite = load_suite()
    if suite.version < 2:
        pytest.skip("the +-5 % rule is v2's; the default suite is v1")
    rows = seed_resolution(workers=2)
    bad = [
        f"{r['scenario']}: {r['ratio']:.3f} [{r['lo']:.3f}, {r['hi']:.3f}] at {r['n_seeds']} seeds"
        for r in rows
        if r["ok"] is False
    ]
    assert not bad, "seeds do not resolve: " + "; ".join(bad)


def test_resolution_flags_v1_tri_stuck():
    """The check bites: v1's tri_stuck at 10 seeds is far outside +-5 % (issue 14 item 5)."""
    from contour_env.bench.resolution import seed_resolution

    (row,) = seed_resolution(["tri_stuck"], n_seeds=10, suite="v1")
    assert row["ok"] is False and row["half_width"] > 0.05


def test_seeds_needed_scales_as_the_square_of_the_width():
    from contour_env.bench.resolution import seeds_needed

    assert seeds_needed(10, 0.10) == 40  # twice as wide: four times the seeds
    assert seeds_needed(50, 0.05) == 50
    assert seeds_needed(20, 0.025) == 5  # already within: fewer would do


def test_drive_r2_sees_a_spread_made_by_the_draws():
    """Per-seed scores that follow a drawn feature are explained (R^2 near 1); scores that
    are noise independent of it are not (adjusted R^2 near 0)."""
    from contour_env.bench.resolution import drive_r2

    rng = np.random.default_rng(0)
    f = rng.uniform(size=(200, 2))
    r = np.ones(200)
    assert drive_r2(1.0 + 0.3 * f[:, 0], r, f) > 0.99
    assert abs(drive_r2(1.0 + 0.3 * rng.uniform(size=200), r, f)) < 0.05
    assert drive_r2(np.ones(3), np.ones(3), f[:3]) is None  # too few seeds for two features
    assert drive_r2(1.0 + 0.3 * f[:, 0], r, f[:, :0]) is None  # nothing drawn, nothing to fit


def test_resolution_of_a_scenario_file_equals_the_suites_scenario(tmp_path):
    """--scenario-file: a file's copy of tri_nominal_v2 checks exactly as the suite's does."""
    import json
    import subprocess
    import sys

    import yaml

    from contour_env.bench.resolution import seed_resolution

    probe = yaml.safe_load((ROOT / "docs/data/resolution_probe_v2.yaml").read_text())
    probe["scenarios"] = {"copy": probe["scenarios"]["probe_as_v2"]}
    f = tmp_path / "copy.yaml"
    f.write_text(yaml.safe_dump(probe))
    out = tmp_path / "res.json"
    r = subprocess.run(
        [sys.executable, "-m", "contour_env.bench.resolution", "--scenario-file", str(f),
         "--seeds", "6", "--out", str(out)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 1, r.stderr  # 6 seeds do not resolve it
    (row,) = json.loads(out.read_text())["rows"]
    (ref,) = seed_resolution(["tri_nominal_v2"], n_seeds=6, suite="v2")
    assert row["scenario"] == "copy"
    for k in ("ratio", "lo", "hi", "half_width", "seeds_needed", "drive_r2"):
        assert row[k] == ref[k], k
    assert "--scenario-file copy.yaml" in json.loads(out.read_text())["command"]


def test_drive_features_are_the_drawn_drive_chain():
    """On a v2 scenario the features are each episode's own draws (log torque limit, lag,
    delay, log encoder step), as the sampled actuator and sensor hold them."""
    from contour_env.bench.resolution import drive_features
    from contour_env.engine.numpy_sim import sample_episodes

    sc = get_scenario("tri_nominal_v2", suite="v2")
    seeds = list(range(12))
    f = drive_features(sc, seeds)
    ep = sample_episodes(sc, seeds)
    lim = np.broadcast_to(np.asarray(ep.actuator.torque_limit_nm, dtype=float), (12, 2))
    assert f.shape[0] == 12 and f.shape[1] >= 3
    assert any(np.allclose(f[:, j], np.log(lim[:, 0])) for j in range(f.shape[1]))
    assert np.all(np.ptp(f, axis=0) > 0)


# ---------------------------------------------------------------- what a user sees
def test_progress_lines_when_stderr_is_not_a_terminal():
    buf = io.StringIO()
    with Progress(3, "job", every_s=0.05, stream=buf) as bar:
        time.sleep(0.32)
        bar.advance(3)
    lines = buf.getvalue().splitlines()
    assert len(lines) >= 1 + 4  # the first line, one every 0.05 s over 0.32 s, the last
    assert lines[0].startswith("job: 0/3 (0 %)") and lines[-1].startswith("job: 3/3 (100 %)")
    with pytest.raises(ValueError, match="every_s must be > 0"):
        Progress(1, "x", every_s=0)


def test_cli_prints_plain_progress(run_result):
    _, r = run_result
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("leaderboard:")]
    assert re.match(r"leaderboard: .* 0/\d+ \(0 %\)", lines[0]), r.stderr
    assert "(100 %)" in lines[-1]


def test_output_folder_has_the_users_permissions(run):
    # Run with umask 022: the folder is 0755, like any folder the user makes, not 0700.
    assert stat.S_IMODE(run.stat().st_mode) == 0o755
    assert stat.S_IMODE((run / "leaderboard.md").stat().st_mode) == 0o644


def test_markdown_lists_every_plot_it_wrote(run):
    md = (run / "leaderboard.md").read_text()
    listed = set(re.findall(r"^- \[`([^`]+\.png)`\]", md, flags=re.M))
    written = {p.name for p in run.glob("*.png")}
    assert written and listed == written
    assert {"bar_contour_rms.png", "pareto_contour_vs_chattering.png"} <= written


def test_acrobot_step_figure(run):
    t = json.loads((run / "leaderboard.json").read_text())["timing"]
    assert t["acrobot_steps_per_s"] > 0 and t["wall_s"] > 0
    assert t["acrobot_step_equivalents"] == pytest.approx(t["wall_s"] * t["acrobot_steps_per_s"])
    assert sum(t["phases"].values()) <= t["wall_s"] + 1e-6
    assert len(t["jobs"]) == 2 * 3 and {j["engine"].split()[0] for j in t["jobs"]} <= {
        "fast",
        "numpy",
    }
    assert "Acrobot-step equivalents" in (run / "leaderboard.md").read_text()


def test_timing_line_reads_the_goal_as_a_warm_runs():
    from contour_env.bench.report import _timing_line
    from contour_env.bench.runtime import GOAL_ACROBOT_STEPS, run_timing

    goal = f"(goal: at most {GOAL_ACROBOT_STEPS / 1e6:.1f} M"

    def jobs(flags):
        return [
            {"kind": "classical", "engine": "fast", "pid": pid, "start": 0.0, "seconds": 1.0,
             "method": "PID", "scenario": "paper", "compiled": c}
            for pid, c in flags
        ]  # fmt: skip

    warm = run_timing(10.0, {}, jobs([(1, False), (2, False)]), 0.0, 0, acrobot_start=2e4)
    line = _timing_line(warm)
    assert warm["compiled_jobs"] == 0
    assert line.startswith("Wall time 10 s x Acrobot-v1 20000 steps/s") and "0.20 M" in line
    assert line.rstrip().endswith(goal + ").")
    one = _timing_line(run_timing(10.0, {}, jobs([(1, True), (2, False)]), 0.0, 0, 2e4))
    assert goal + " for a warm run; its worker compiled the simulator first" in one
    two = _timing_line(run_timing(10.0, {}, jobs([(1, True), (2, True), (2, False)]), 0.0, 0, 2e4))
    assert "2 of its workers compiled the simulator first" in two


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["--workers", "0"], "error: --workers must be >= 1, got 0"),
        (["--scenarios", " , "], "error: --scenarios ' , ' names no scenario"),
        (["--seeds", "0"], "error: --seeds must be >= 1, got 0"),
        (
            ["--out", str(Path(__file__).resolve())],
            f"error: --out {Path(__file__).resolve()} exists (an earlier check's rows); --force "
            "replaces",
        ),
    ],
)
def test_resolution_bad_input_is_one_line_before_any_run(argv, line, capsys, monkeypatch):
    """``--workers 0`` used to run (serially), ``--scenarios ''`` named an unknown '', and an
    existing ``--out`` was replaced without a word."""
    from contour_env.bench import resolution

    def no_runs(*a, **k):
        raise AssertionError("the check ran")

    monkeypatch.setattr(resolution, "seed_resolution", no_runs)
    assert resolution.main(argv) == 2
    assert capsys.readouterr().err.strip().splitlines() == [line]


def test_numpy_simd_records_the_targets_numpy_runs_on():
    """With its dispatch targets turned off (``NPY_DISABLE_CPU_FEATURES``), numpy runs on its
    baseline alone, and the provenance's ``numpy_simd`` says so: it reads what numpy runs,
    not what the CPU has."""
    from contour_env.bench.leaderboard import numpy_simd

    here = numpy_simd()
    umath = pytest.importorskip("numpy._core._multiarray_umath")
    base = list(umath.__cpu_baseline__)
    assert here[: len(base)] == base
    extra = here[len(base) :]
    if not extra:
        pytest.skip("numpy dispatches to no target beyond its baseline on this CPU")
    code = (
        "import json; from contour_env.bench.leaderboard import numpy_simd as f; "
        "print(json.dumps(f()))"
    )
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(extra)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == base


# ---------------------------------------------------------------- an agent's suite
V1_AGENT = ROOT / "agents" / "ppo_residual"  # agent.yaml records no suite; its config.yaml v1
V2_AGENT = ROOT / "agents" / "v2" / "ppo_residual_tuned_v2"  # agent.yaml records suite v2


def _copy_agent(src: Path, dest: Path, edit=None, config: bool = True) -> Path:
    """A copy of a shipped agent folder (without its model.zip), its agent.yaml's mapping
    passed through ``edit``; ``config``: keep the config.yaml beside it."""
    import yaml

    dest.mkdir(parents=True)
    for f in ["agent.yaml", "policy.safetensors"] + ["config.yaml"] * config:
        (dest / f).write_bytes((src / f).read_bytes())
    if edit is not None:
        spec = yaml.safe_load((dest / "agent.yaml").read_text())
        edit(spec)
        (dest / "agent.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    return dest


def _set_suite(**changes):
    def edit(spec):
        spec["suite"].update(changes)

    return edit


def _changed_scenario(spec):
    spec["suite"]["hash"] = "0123abcd0123abcd"
    spec["suite"]["scenario_hashes"]["tri_nominal_v2"] = "ffffffffffffffff"


_V2_HASH = load_suite(ROOT / "src" / "contour_env" / "data" / "suite_v2.yaml").hash


@pytest.mark.parametrize(
    ("src", "edit", "line"),
    [
        (V1_AGENT, None, "trained on suite v1 (its config.yaml records suite version 1); this "
         "run scores suite v2: pass --suite v1"),
        (V2_AGENT, _set_suite(version=1), "trained on suite v1 (its agent.yaml records suite "
         "version 1); this run scores suite v2: pass --suite v1"),
        (V2_AGENT, _set_suite(version=3), "trained on suite v3 (its agent.yaml records suite "
         "version 3); this run scores suite v2, and there is no suite v3 (valid: v1, v2)"),
        (V2_AGENT, _changed_scenario, "trained on suite v2 of hash 0123abcd0123abcd (its "
         f"agent.yaml records it); this run scores suite v2 of hash {_V2_HASH} (scenarios "
         "changed: tri_nominal_v2), not the scenarios it was trained on: retrain it on this "
         "suite, or score it with the suite file it was trained on"),
    ],
    ids=["v1-config", "v1-agent-yaml", "unknown-version", "changed-hash"],
)  # fmt: skip
def test_an_agent_of_another_suite_is_refused_before_scoring(
    tmp_path, capsys, monkeypatch, src, edit, line
):
    """The audit's bug: a v1 agent given with --agent was ranked on suite v2's scenarios."""
    from contour_env.bench import leaderboard as lb

    def no_scoring(*a, **k):
        raise AssertionError("scored")

    monkeypatch.setattr(lb, "evaluate", no_scoring)
    agent = str(_copy_agent(src, tmp_path / "agent", edit))
    argv = ["--agent", agent, "--no-agents", "--methods", "CCCANTSMC", "--scenarios",
            "tri_nominal_v2", "--seeds", "1", "--acrobot", "0", "--quiet"]  # fmt: skip
    assert lb.main([*argv, "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"error: --agent {agent!r}: {line}"]
    assert not (tmp_path / "out").exists()


def test_an_agent_of_the_scored_suite_is_scored(tmp_path, capsys):
    """A copy of a v2 agent is scored on v2; a v1 one (its record in config.yaml) passes the
    check on v1, and one recording no suite at all (older files) passes on either."""
    from contour_env.bench import leaderboard as lb

    v2 = str(_copy_agent(V2_AGENT, tmp_path / "v2"))
    argv = ["--agent", v2, "--no-agents", "--methods", "CCCANTSMC", "--scenarios",
            "tri_nominal_v2", "--seeds", "1", "--acrobot", "0", "--quiet", "--no-plots",
            "--workers", "1"]  # fmt: skip
    assert lb.main([*argv, "--out", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    doc = json.loads((tmp_path / "out" / "leaderboard.json").read_text())
    assert "ppo_residual_tuned_v2" in doc["raw"]
    v1 = str(_copy_agent(V1_AGENT, tmp_path / "v1"))
    bare = str(_copy_agent(V1_AGENT, tmp_path / "bare", config=False))
    for suite, agents in (("v1", [v1, bare]), ("v2", [bare])):
        args = lb.build_parser().parse_args(
            ["--suite", suite, "--no-agents", *(a for p in agents for a in ("--agent", p))]
        )
        assert [m.path for m in lb._resolve_methods(args) if m.kind == "agent"] == agents
    assert lb.agent_suite_record(bare) is None
    assert lb.agent_suite_record(v1) == (
        {"version": 1, "hash": None, "scenario_hashes": None},
        "config.yaml",
    )


def test_nonfinite_scores_get_one_warning_line_per_scenario():
    """A scenario file the controller cannot hold (the README's circle without its q0) gave
    nan and inf in the tables with exit 0 and only numpy's RuntimeWarning."""
    from contour_env.bench.leaderboard import nonfinite_lines

    nan, inf = float("nan"), float("inf")
    scores = {
        "PID": {"a": {"contour_rms": np.array([0.1, nan])}, "b": {"contour_rms": np.array([1.0])}},
        "CCCANTSMC": {"a": {"contour_rms": np.array([inf, inf])}, "b": {"contour_rms": [2.0]}},
    }
    assert nonfinite_lines(scores) == [
        "warning: scenario 'a': contour_rms is not finite in episodes of PID 1/2, CCCANTSMC 2/2 "
        "(the arm diverged; its tables show nan or inf: check the scenario's q0 and world)"
    ]
    assert nonfinite_lines({"PID": {"b": {"contour_rms": [1.0]}}}) == []


def test_a_diverged_episode_gives_inf_intervals_without_numpys_warning():
    """A diverged episode (inf) made numpy warn "invalid value encountered in subtract" from
    the percentiles; the board names such a scenario in its own warning line instead."""
    import warnings

    from contour_env.bench.stats import aggregate_ci, relative_ci

    x = np.array([1.0, np.inf, 2.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lo, hi = bootstrap_ci(x)
        mean, alo, ahi = aggregate_ci([x])
        rel = relative_ci([x], [np.array([1.0, 1.0, 1.0])])
    assert 1.0 <= lo <= 2.0 and not np.isfinite(hi)  # resamples without the inf, then with it
    assert mean == np.inf and not np.isfinite(ahi)
    assert np.isinf(rel[0]) or np.isnan(rel[0])


def test_the_boards_header_says_which_scenarios_it_scored():
    """A board of a scenario file alone was headed "Suite version 2", and "1 seeds"."""
    from contour_env.bench.report import _scope_line, _seeds_line

    prov = {"suite_version": 2, "scenario_hashes": {"paper": "a", "my_circle": "b"}}
    rows = [{"scenario": "paper", "split": "test"}, {"scenario": "my_circle", "split": "custom"}]
    assert _scope_line(prov, {"per_scenario": rows}) == (
        "Suite version 2 (1 of its scenarios) and scenario files' scenarios (my_circle)"
    )
    only = {"suite_version": 2, "scenario_hashes": {"my_circle": "b"}}
    assert _scope_line(only, {"per_scenario": rows[1:]}) == (
        "Only scenario files' scenarios (my_circle), no suite scenario"
    )
    assert _scope_line(prov, {"per_scenario": rows[:1]}) == "Suite version 2"
    assert _seeds_line({"seeds": [0], "seeds_per_scenario": {"a": [0]}}) == "1 seed per scenario"
    assert _seeds_line({"seeds": [0, 1], "seeds_per_scenario": {"a": [0, 1]}}) == (
        "2 seeds per scenario"
    )
