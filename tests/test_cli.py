"""Every command-line front end answers --help without running anything (issue 15).

Each script runs in an empty working folder with a timeout: it must exit 0, print argparse's
usage, and leave the folder empty (a script that ignored --help would start its work, write
its outputs there or run into the timeout)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(
    str(p.relative_to(ROOT)) for d in ("eval", "train") for p in (ROOT / d).glob("*.py")
)
MODULES = [
    "contour_env.bench.leaderboard",
    "contour_env.bench.paper",
    "contour_env.bench.resolution",
    "contour_env.bench.transfer",
    "contour_env.learn.revalidate",
]


def _help(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *cmd, "--help"], cwd=cwd, capture_output=True, text=True, timeout=180
    )


def test_every_script_is_listed():
    assert "eval/leaderboard.py" in SCRIPTS and "train/train.py" in SCRIPTS
    assert "eval/paper_sensitivity.py" in SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS)
def test_script_help_runs_nothing(script, tmp_path):
    r = _help([str(ROOT / script)], tmp_path)
    assert r.returncode == 0, f"{script} --help failed:\n{r.stderr}"
    assert r.stdout.startswith("usage:"), f"{script} --help printed no usage:\n{r.stdout[:500]}"
    assert not list(tmp_path.iterdir()), f"{script} --help wrote {list(tmp_path.iterdir())}"


@pytest.mark.parametrize("module", MODULES)
def test_module_help_runs_nothing(module, tmp_path):
    r = _help(["-m", module], tmp_path)
    assert r.returncode == 0, f"{module} --help failed:\n{r.stderr}"
    assert r.stdout.startswith("usage:"), r.stdout[:500]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("sub", ["", "sub"])
def test_paper_refuses_an_out_under_a_file_before_running(sub, tmp_path, monkeypatch, capsys):
    """``eval/paper.py --out`` naming a file (or a folder under one) is one line, exit 2,
    before the four control laws run (it used to fail writing the first figure)."""
    from contour_env.bench import paper

    def no_runs(*a, **k):
        raise AssertionError("the control laws ran")

    monkeypatch.setattr(paper, "run_paper_table", no_runs)
    (tmp_path / "afile").write_text("x")
    out = tmp_path / "afile" / sub if sub else tmp_path / "afile"
    assert paper.main(["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --out {out}: {tmp_path / 'afile'} is a file, not a folder\n"
    assert (tmp_path / "afile").read_text() == "x"


def test_paper_usage_names_its_documented_entry_point(capsys):
    from contour_env.bench import paper

    with pytest.raises(SystemExit):
        paper.main(["--help"])
    assert capsys.readouterr().out.startswith("usage: python eval/paper.py ")
