"""Every command-line front end answers --help without running anything (issue 15).

Each script runs in an empty working folder with a timeout: it must exit 0, print argparse's
usage, and leave the folder empty (a script that ignored --help would start its work, write
its outputs there or run into the timeout)."""

from __future__ import annotations

import importlib
import importlib.util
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
    "contour_env.bench.contour_estimate",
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


def test_paper_keeps_an_earlier_runs_figures_without_force(tmp_path, monkeypatch, capsys):
    """A second ``eval/paper.py`` into the same folder replaced its figures without a word."""
    from contour_env.bench import paper

    ran = []
    monkeypatch.setattr(paper, "run_paper_table", lambda *a, **k: ran.append(1) or {})
    monkeypatch.setattr(paper, "print_table", lambda *a, **k: None)
    monkeypatch.setattr(paper, "plot_figures", lambda *a, **k: [])
    (tmp_path / paper.FIGURES[1]).write_text("an earlier figure")
    assert paper.main(["--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        f"error: --out {tmp_path}: {paper.FIGURES[1]} exist(s) from an earlier run; pass --force "
        "to replace them\n"
    )
    assert not ran and (tmp_path / paper.FIGURES[1]).read_text() == "an earlier figure"
    assert paper.main(["--out", str(tmp_path), "--force"]) == 0 and ran == [1]


def test_paper_names_its_scenario_flag(capsys):
    from contour_env.bench import paper

    assert paper.main(["--scenario", "papr", "--no-plots"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith("error: --scenario: unknown scenario 'papr' (did you mean 'paper'")


def test_paper_usage_names_its_documented_entry_point(capsys):
    from contour_env.bench import paper

    with pytest.raises(SystemExit):
        paper.main(["--help"])
    assert capsys.readouterr().out.startswith("usage: python eval/paper.py ")


def _load_script(path: str):
    spec = importlib.util.spec_from_file_location(Path(path).stem, ROOT / path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _entry(name: str):
    if name.endswith(".py"):
        return _load_script(name).main
    return importlib.import_module(name).main


#: Each command that writes an output path, with ``{ro}`` for the read-only folder.
_WRITERS = [
    ("contour_env.bench.leaderboard", ["--out", "{ro}/lb", "--methods", "PID", "--scenarios",
                                       "paper", "--no-agents", "--quiet", "--acrobot", "0"]),
    ("contour_env.bench.paper", ["--out", "{ro}/paper"]),
    ("contour_env.bench.resolution", ["--out", "{ro}/res.json"]),
    ("contour_env.bench.transfer", ["--agent", "agents/v2/ppo_history_sq2g_v2", "--out",
                                    "{ro}/sub/t.json"]),
    ("contour_env.learn.tuning", ["--controller", "PID", "--trials", "1", "--out", "{ro}/t.yaml"]),
    ("contour_env.learn.training", ["--algo", "ppo", "--mode", "residual", "--timesteps", "10",
                                    "--out", "{ro}/runs"]),
    ("contour_env.learn.sweep", ["train/sweep_example.yaml", "--out", "{ro}/sweeps"]),
    ("eval/benchmark.py", ["--quick", "--out", "{ro}/bench.json"]),
    ("eval/plot_shapes.py", ["--out", "{ro}/shapes.png"]),
]  # fmt: skip


@pytest.mark.parametrize(("entry", "argv"), _WRITERS, ids=[e for e, _ in _WRITERS])
def test_an_output_path_that_cannot_be_written_is_one_line_before_any_work(
    entry, argv, read_only, capsys, monkeypatch
):
    """Each writer checks that it can make its output before it scores, trains or times
    anything (a read-only folder used to be found at the end, when writing): exit 2, and an
    error line naming the folder and the system's reason."""
    from contour_env.learn.atomic import unwritable

    monkeypatch.chdir(ROOT)
    why = unwritable(read_only)[1]
    main = _entry(entry)
    try:
        rc = main([a.replace("{ro}", str(read_only)) for a in argv])
    except SystemExit as exc:  # argparse's parser.error
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2
    last = err.strip().splitlines()[-1]
    assert "error: --out " in last  # argparse's prog: name first
    quote = "'" if f"'{read_only}'" in last else ""  # the flags quoted with !r
    assert f"{read_only}{quote} cannot be written ({why})" in last


def test_paper_refuses_out_with_no_plots(tmp_path, capsys):
    """``--out`` with ``--no-plots`` used to be ignored without a word: the folder stayed
    empty. Now it is one line, and nothing runs."""
    from contour_env.bench import paper

    assert paper.main(["--out", str(tmp_path / "figs"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"error: --out {tmp_path / 'figs'} names the figures' folder and --no-plots writes no "
        "figures; drop one of them\n"
    )
    assert not list(tmp_path.iterdir())


def test_benchmark_keeps_an_earlier_out_file_and_takes_only_v2_scenarios(tmp_path, capsys):
    """A second ``--out bench.json`` replaced the first run's figures without a word; a v1
    name (or paper, timed already) passed as --v2-scenario."""
    bench = _load_script("eval/benchmark.py")
    old = tmp_path / "bench.json"
    old.write_text("{}")
    for argv, line in [
        (["--out", str(old)], f"--out {old} exists (an earlier run's figures); --force replaces"),
        (["--v2-scenario", "tri_loe"], "--v2-scenario 'tri_loe': expected a scenario of suite v2"),
        (["--v2-scenario", "paper"], "--v2-scenario 'paper': expected a scenario of suite v2"),
    ]:
        with pytest.raises(SystemExit) as exc:
            bench._parse(["--quick", *argv])
        assert exc.value.code == 2
        last = capsys.readouterr().err.splitlines()[-1]  # after argparse's usage line
        assert last.split(": error: ", 1)[1].startswith(line)
    assert old.read_text() == "{}"
    assert bench._parse(["--quick", "--out", str(old), "--force", "--v2-scenario", "none"]).force
