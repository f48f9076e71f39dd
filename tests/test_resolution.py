"""``python -m contour_env.bench.resolution``: what it refuses, in one line before any episode.

The check itself (its intervals, ``seeds_needed``, ``drive_r2``) is tested in
tests/test_leaderboard.py; these are the inputs a new user gets wrong.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from contour_env.bench import resolution
from contour_env.bench.runtime import usable_cpus
from contour_env.model.scenarios import MAX_SEEDS

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def no_runs(monkeypatch):
    """Fail if a single episode would be scored."""

    def evaluate(*a, **k):
        raise AssertionError("the check ran")

    monkeypatch.setattr(resolution, "evaluate", evaluate)


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        # 10^9 seeds used to build the seed lists until a MemoryError traceback (or the OOM
        # killer); the leaderboard's bound.
        (["--seeds", "1000000000"], f"--seeds must be at most {MAX_SEEDS}, got 1000000000"),
        # --split was ignored without a word beside --scenarios / --scenario-file (and
        # recorded in the --out file as if it had picked them).
        (["--scenarios", "paper", "--split", "train"],
         "--split train picks the suite's scenarios and --scenarios names them; give one of "
         "the two"),
        (["--scenario-file", "docs/data/resolution_probe_v2.yaml", "--split", "all"],
         "--split all picks the suite's scenarios and --scenario-file names them; give one "
         "of the two"),
        # One seed: a zero-width interval that "met" the +-5 % rule.
        (["--scenarios", "tri_saturation_v2", "--seeds", "1"],
         "scenario 'tri_saturation_v2' would have 1 seed(s): a paired interval needs 2 seeds "
         "at least (--seeds 2 or more)"),
        # A scenario twice: two rows of one score (two files' scenarios of one name: the
        # second's scores overwrote the first's).
        (["--scenarios", "paper,tri_loe_v2,paper"],
         "scenario 'paper' is named twice; each scenario is checked once"),
        (["--scenarios", "paper", "--method", "CCCANTSMC"],
         "the method and the reference are both 'CCCANTSMC': the ratio is 1 on every seed"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_before_any_episode(argv, line, capsys, no_runs, monkeypatch):
    monkeypatch.chdir(ROOT)  # the scenario file's path
    assert resolution.main(argv) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"error: {line}"]


def test_more_workers_than_cpus_is_refused(capsys, no_runs):
    """``--workers 100000`` forked that many processes at once (minutes of system time)."""
    n = usable_cpus() + 1
    assert resolution.main(["--scenarios", "paper", "--workers", str(n)]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == f"error: --workers must be at most {n - 1} (the CPUs this process may use), got {n}\n"
    )


def test_a_deterministic_scenario_still_takes_one_seed(no_runs):
    """The two-seed rule is for drawn scenarios: ``paper`` is scored once, as before."""
    with pytest.raises(AssertionError, match="the check ran"):
        resolution.seed_resolution(["paper"], n_seeds=1)


def test_an_interrupted_check_is_one_line_and_writes_no_out(tmp_path, capsys, monkeypatch):
    """Ctrl-C used to end in a traceback from the simulator."""

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(resolution, "seed_resolution", interrupted)
    out = tmp_path / "res.json"
    assert resolution.main(["--scenarios", "paper", "--out", str(out)]) == 130
    assert capsys.readouterr().err == f"error: interrupted; --out {out} not written\n"
    assert not list(tmp_path.iterdir())
