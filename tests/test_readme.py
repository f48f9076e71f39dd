"""The README is true to the code: its Python snippets run, the scripts and flags it names exist,
its observation table matches the env, and the generated tables of README.md and docs/ are up to
date with their sources (``eval/results.py --check``)."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SCRIPT = re.compile(r"python ((?:eval|train)/\w+\.py)")
MENTION = re.compile(r"(?<![\w/])((?:eval|train)/\w+\.py)")
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.M | re.S)


def _load_results():
    spec = importlib.util.spec_from_file_location("results", ROOT / "eval" / "results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


results = _load_results()


# ---------------------------------------------------------------- snippets
@pytest.mark.slow
@pytest.mark.parametrize("code", _python_blocks(README), ids=lambda c: c.split("\n")[0][:40])
def test_python_snippet_runs(code):
    """Each ```python block of the README runs as written, from the repository root."""
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, f"README snippet failed:\n{code}\n--- stderr:\n{proc.stderr}"


def test_yaml_snippets_are_scenario_files(tmp_path):
    """Each ```yaml block of the README is a scenario file the suite reader accepts."""
    from contour_env.model.scenarios import load_suite

    blocks = re.findall(r"^```yaml\n(.*?)^```", README, flags=re.M | re.S)
    assert blocks
    for i, text in enumerate(blocks):
        path = tmp_path / f"snippet{i}.yaml"
        path.write_text(text)
        suite = load_suite(path)
        name = re.search(r"^name: (\w+)", text, flags=re.M).group(1)
        assert list(suite.scenarios) == [name]
        assert suite.scenarios[name].duration_s == float(
            re.search(r"^duration_s: ([\d.]+)", text, flags=re.M).group(1)
        )


def test_readme_has_python_snippets():
    assert len(_python_blocks(README)) >= 3


# ---------------------------------------------------------------- commands
@cache
def _help(script: str) -> str:
    proc = subprocess.run(
        [sys.executable, script, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, f"{script} --help failed:\n{proc.stderr}"
    assert "usage:" in proc.stdout, f"{script} --help printed no usage:\n{proc.stdout}"
    return proc.stdout


def _flag_uses(text: str) -> list[tuple[str, str, str]]:
    """(script, flag, where) for every ``--flag`` the README writes next to one of its scripts.

    A flag belongs to the last script named before it in its paragraph or list item (in a code
    block, its command line, continuation lines joined), else to the script in the heading of
    its section; after ``python -m ...`` (another program) flags are not attributed."""
    uses = []
    section_script = None
    blocks = re.split(r"\n\s*\n", re.sub(r"\\\n", " ", text))
    for para in blocks:
        head = re.match(r"#+ .*", para)
        if head:
            m = re.search(r"`((?:eval|train)/\w+\.py)`", head.group(0))
            section_script = m.group(1) if m else None
        if para.lstrip().startswith("```") and not para.lstrip().startswith("```bash"):
            continue
        if para.lstrip().startswith("```bash"):
            lines = para.split("\n")
        else:  # a paragraph, or each item of a list
            lines = re.split(r"\n(?=\* )", para)
        for line in lines:
            current = section_script
            tokens = re.finditer(rf"{MENTION.pattern}|python -m [\w.]+|{FLAG.pattern}", line)
            for tok in tokens:
                t = tok.group(0)
                if t.startswith("python -m"):
                    current = None
                elif not t.startswith("--"):
                    current = tok.group(1)
                elif current is not None:
                    uses.append((current, t, line.strip()[:80]))
    return uses


SCRIPTS = sorted(set(SCRIPT.findall(README)))


def test_readme_names_scripts():
    assert {"eval/leaderboard.py", "train/train.py", "eval/results.py"} <= set(SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_named_script_exists_and_answers_help(script):
    assert (ROOT / script).is_file(), f"the README names {script}, which does not exist"
    _help(script)


def test_every_flag_the_readme_gives_a_script_is_in_its_help():
    uses = _flag_uses(README)
    assert len(uses) > 30  # the leaderboard's and the trainer's options are listed
    missing = [(s, f, w) for s, f, w in uses if f not in _help(s).split()]
    missing = [(s, f, w) for s, f, w in missing if not re.search(rf"{f}[\s,\]\[=]", _help(s))]
    assert not missing, "flags the README names that the script does not accept: " + "; ".join(
        f"{s} {f} (in: {w})" for s, f, w in missing
    )


def test_flag_attribution_catches_a_wrong_flag():
    """The check above would see a flag the script lacks (its negative case)."""
    text = "## The leaderboard (`eval/leaderboard.py`)\n\n* `--no-such-flag` and `--seeds 10`\n"
    uses = _flag_uses(text)
    assert ("eval/leaderboard.py", "--no-such-flag") in [(s, f) for s, f, _ in uses]
    assert "--no-such-flag" not in _help("eval/leaderboard.py")


def test_pip_extras_exist():
    """Every extra that a ``pip install -e ".[...]"`` of the README names is declared."""
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    named = {
        e
        for group in re.findall(r'pip install -e "\.\[([\w,]+)\]"', README)
        for e in group.split(",")
    }
    assert named and named <= set(extras), f"extras named but not declared: {named - set(extras)}"


def test_observation_table_matches_the_env():
    """The README's observation table has one row per entry of the default observation."""
    import gymnasium as gym

    import contour_env  # noqa: F401

    table = README.split("**Observation**", 1)[1].split("\n\n", 2)[1]
    last = 0
    for row in table.split("\n")[2:]:
        idx = row.split("|")[1].strip()
        last = max(last, *(int(x) for x in idx.split("-")))
    env = gym.make("ContourTracking-v0")
    assert last + 1 == env.observation_space.shape[0]


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("doc", results.DOCS)
def test_local_links_resolve(doc):
    """Every relative link of README.md and docs/ names a file that exists, and its #anchor a
    heading of that file."""
    text = (ROOT / doc).read_text()
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    bad = []
    for link in links:
        if re.match(r"[a-z]+://", link):
            continue
        path, _, anchor = link.partition("#")
        target = (ROOT / doc).parent / path if path else ROOT / doc
        if not target.exists():
            bad.append(link)
        elif anchor:
            heads = re.findall(r"^#+ (.*)$", target.read_text(), flags=re.M)
            if anchor not in {_slug(h) for h in heads}:
                bad.append(link)
    assert not bad, f"{doc}: links to nothing: {bad}"


def test_slug_matches_github():
    assert _slug("Measured speed (`eval/benchmark.py`)") == "measured-speed-evalbenchmarkpy"


# ---------------------------------------------------------------- generated tables
def test_results_renders_the_same_twice():
    first = results.render_all(ROOT)
    second = results.render_all(ROOT)
    assert first and {d: new for d, (_, new) in first.items()} == {
        d: new for d, (_, new) in second.items()
    }


def test_committed_docs_are_up_to_date():
    proc = subprocess.run(
        [sys.executable, "eval/results.py", "--check"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr


def test_every_generated_table_is_used():
    used = set()
    for doc in results.DOCS:
        markers = results.MARKER.findall((ROOT / doc).read_text())
        used |= {results.split_version(n)[0] for n, _ in markers}
    assert used == set(results.TABLES)


def _copy_tree(tmp_path: Path) -> Path:
    for doc in results.DOCS:
        (tmp_path / doc).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / doc, tmp_path / doc)
    (tmp_path / "docs" / "data").mkdir(parents=True, exist_ok=True)
    for pattern in (
        "leaderboard_v*.json",
        "resolution_v*.json",
        "resolution_probe_v*.*",
        "seeds_v*.json",
        "transfer_v*.json",
        "contour_estimate_v*.json",
        "revalidation_v*.json",
    ):
        for data in (ROOT / "docs" / "data").glob(pattern):
            shutil.copy(data, tmp_path / "docs" / "data" / data.name)
    for cfg in (ROOT / "agents").glob("*/config.yaml"):
        (tmp_path / "agents" / cfg.parent.name).mkdir(parents=True)
        shutil.copy(cfg, tmp_path / "agents" / cfg.parent.name / "config.yaml")
        (tmp_path / "agents" / cfg.parent.name / "model.zip").touch()
    shutil.copy(ROOT / "agents" / "cccantsmc_tuned.yaml", tmp_path / "agents")
    for suite in results.SUITE_FILES.values():  # the tables of --root's suites, not ROOT's
        (tmp_path / suite).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / suite, tmp_path / suite)
    return tmp_path


def test_check_finds_a_stale_table_and_a_rewrite_repairs_it(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    path = root / "docs" / "results.md"
    text = path.read_text()
    # Change a number inside a generated block (the shipped agents' table).
    block = text.split("results.py: agents begin -->", 1)[1].split("<!--", 1)[0]
    changed = re.sub(r"\d\.\d{3}", "9.999", block, count=1)
    assert changed != block
    path.write_text(text.replace(block, changed))
    assert results.main(["--root", str(root), "--check"]) == 1
    assert "stale: docs/results.md" in capsys.readouterr().err
    assert results.main(["--root", str(root)]) == 0
    assert path.read_text() == text
    assert results.main(["--root", str(root), "--check"]) == 0


def test_hand_written_text_is_kept(tmp_path):
    root = _copy_tree(tmp_path)
    path = root / "docs" / "benchmark.md"
    path.write_text(path.read_text() + "\nA hand-written line.\n")
    assert results.main(["--root", str(root), "--check"]) == 0


def test_a_broken_marker_is_one_line(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    path = root / "docs" / "speed.md"
    path.write_text(path.read_text() + "\n<!-- generated by eval/results.py: suite begin -->\n")
    assert results.main(["--root", str(root), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "docs/speed.md" in err and "'suite' begins and never ends" in err


def test_a_file_that_is_not_a_leaderboard_is_one_line(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    bad = tmp_path / "bench.json"
    bad.write_text(json.dumps({"acrobot_steps_per_s": 1.0}))
    before = (root / results.LEADERBOARD).read_text()
    assert results.main(["--root", str(root), "--leaderboard", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(bad) in err and "no 'provenance' key" in err
    assert (root / results.LEADERBOARD).read_text() == before  # nothing written


def _untrimmed_board(tmp_path: Path, version: int) -> tuple[Path, dict]:
    """The committed board of suite ``version`` as eval/leaderboard.py writes one (its
    per-episode scores under "raw", the provenance's methods in full)."""
    doc = json.loads((ROOT / "docs" / "data" / f"leaderboard_v{version}.json").read_text())
    for by in doc["raw"].values():  # every score per seed, as the board writes them
        for v in by.values():
            v["joint1_rms"] = list(v["contour_rms"])
    for m in doc["provenance"]["methods"]:
        m["params"] = {"gains": [1.0]}
    path = tmp_path / f"lb{version}.json"
    path.write_text(json.dumps(doc))
    return path, doc


def test_a_new_leaderboard_is_trimmed_and_rendered(tmp_path):
    """--leaderboard takes a leaderboard.json as eval/leaderboard.py writes it."""
    root = _copy_tree(tmp_path)
    given, doc = _untrimmed_board(tmp_path, 1)
    assert results.main(["--root", str(root), "--leaderboard", str(given)]) == 0
    trimmed = json.loads((root / results.LEADERBOARD).read_text())
    # Of the per-seed scores only those the headline resamples are kept.
    assert {k for by in trimmed["raw"].values() for v in by.values() for k in v} == set(
        results.RAW_KEYS
    )
    assert trimmed == results.trim_leaderboard(trimmed)
    readme = (root / "docs" / "results.md").read_text()  # the v1 headline, with the agents
    head = readme.split("results.py: headline begin -->", 1)[1].split("<!--", 1)[0]
    rows = [r for r in head.split("\n") if r.startswith("| `")]
    names = {r.split("`")[1] for r in rows}
    assert names == {m["name"] for m in doc["provenance"]["methods"]}
    ref = next(r for r in rows if r.startswith("| `CCCANTSMC`"))
    # The reference divided by itself, in every split.
    assert set(ref.split("|")[2:-2]) == {" 1.000 "}
    assert results.main(["--root", str(root), "--check"]) == 0


def test_a_partial_board_does_not_replace_the_suites_tables(tmp_path, capsys):
    """A board of a few scenarios, of other seeds or of a scenario file once replaced the
    committed copy and rewrote the README's suite tables from it."""
    root = _copy_tree(tmp_path)
    before = {d: (root / d).read_text() for d in results.DOCS}
    data = {p.name: p.read_text() for p in (root / "docs" / "data").iterdir()}
    small = ROOT / "tests" / "data" / "leaderboard_small.json"  # 3 v1 scenarios, 2 seeds
    assert results.main(["--root", str(root), "--leaderboard", str(small)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"error: --leaderboard {str(small)!r}: it misses scenario(s) ")
    assert "of suite v1 (src/contour_env/data/suite.yaml)" in err
    given, doc = _untrimmed_board(tmp_path, 2)
    for change, line in [
        (lambda p: p.update(scenario_files={"my_circle": "x.yaml"}), "it scores scenario files"),
        (
            lambda p: p["seeds_per_scenario"].update(tri_fast_v2=[0, 1]),
            "scenario 'tri_fast_v2' is scored on seeds [0, 1], the suite's protocol 0..49",
        ),
        (
            lambda p: p["scenario_hashes"].update(tri_fast_v2="0" * 16),
            "it scores changed scenario(s) tri_fast_v2 of suite v2",
        ),
    ]:
        bad = json.loads(json.dumps(doc))
        change(bad["provenance"])
        given.write_text(json.dumps(bad))
        assert results.main(["--root", str(root), "--leaderboard", str(given)]) == 2
        (err,) = capsys.readouterr().err.strip().splitlines()
        assert err.startswith(f"error: --leaderboard {str(given)!r}: {line}"), err
    assert {d: (root / d).read_text() for d in results.DOCS} == before  # nothing written
    assert {p.name: p.read_text() for p in (root / "docs" / "data").iterdir()} == data


def test_the_tables_read_the_suite_of_root(tmp_path, capsys):
    """``--root`` read the suite files of the script's own repository."""
    root = _copy_tree(tmp_path)
    suite = root / results.SUITE_FILES[2]
    text = suite.read_text()
    assert text.count("split: train") > 1
    edited = text.replace("split: train", "split: test", 1)
    suite.write_text(edited)  # a frozen suite edited in place: refused in one line
    assert results.main(["--root", str(root), "--check"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith("error: ") and "frozen_hash" in err and str(suite) in err
    suite.write_text(re.sub(r"(?m)^frozen_hash:.*\n", "", edited))  # a suite in the making
    assert results.main(["--root", str(root), "--check"]) == 1
    assert "stale: README.md" in capsys.readouterr().err


def test_a_marker_with_a_version_reads_that_versions_leaderboard(tmp_path):
    root = _copy_tree(tmp_path)
    given, doc = _untrimmed_board(tmp_path, 2)
    assert results.main(["--root", str(root), "--leaderboard", str(given)]) == 0
    assert (root / "docs" / "data" / "leaderboard_v2.json").exists()
    path = root / "docs" / "benchmark.md"
    path.write_text(
        path.read_text()
        + "\n<!-- generated by eval/results.py: headline-v2 begin -->\n"
        + "<!-- generated by eval/results.py: headline-v2 end -->\n"
    )
    assert results.main(["--root", str(root)]) == 0
    text = path.read_text()
    v2 = text.split("headline-v2 begin -->", 1)[1]
    assert "`docs/data/leaderboard_v2.json`: suite version 2" in v2
    names = {r.split("`")[1] for r in v2.split("\n") if r.startswith("| `")}
    assert names == {m["name"] for m in doc["provenance"]["methods"]}
    # The unversioned tables still read v1's copy, with the shipped agents in it (docs/results.md
    # has only unversioned ones; the README's suite-comparison reads v2's copy too).
    results_md = (root / "docs" / "results.md").read_text()
    assert results_md == (ROOT / "docs" / "results.md").read_text()


def test_the_committed_leaderboard_copy_is_trimmed():
    doc = json.loads((ROOT / results.LEADERBOARD).read_text())
    assert doc == results.trim_leaderboard(doc)
    assert doc["provenance"]["suite_version"] == 1


def test_seeds_boards_of_another_seed_count_get_their_own_table(tmp_path):
    """A later board scored at another seed count, even of the same configurations, is a table
    of its own (with its own base rows), after a line naming its count: the first table's rows
    and means are unchanged."""
    root = _copy_tree(tmp_path)
    for f in (root / "docs" / "data").glob("seeds_v2_*.json"):
        f.unlink()  # only the first board
    before = results.table_seeds(results.Sources(root, version=2))
    first = json.loads((ROOT / results.SEED_BOARDS.format(version=2)).read_text())
    later = json.loads(json.dumps(first))
    later["provenance"]["seeds"] = list(range(50))
    for r in later["summary"]["aggregate"]:
        r["rel_contour"] *= 0.5
    given = tmp_path / "later.json"
    given.write_text(json.dumps(later))
    argv = ["--root", str(root), "--seeds-leaderboard", str(given), "--seeds-name", "more"]
    assert results.main(argv) == 0
    after = results.table_seeds(results.Sources(root, version=2))
    head, tail = after.split("At 50 seeds per scenario:")
    assert "At 10 seeds per scenario:" in head
    table = [line for line in before.split("\n") if line.startswith("|")]
    assert [line for line in head.split("\n") if line.startswith("|")] == table
    halves = [line for line in tail.split("\n") if line.startswith("| `")]
    assert len(halves) == len([line for line in table if line.startswith("| `")])
    assert "`docs/data/seeds_v2_more.json`" in tail and "seeds_v2_more" not in head


def test_a_later_round_of_seeds_adds_its_configurations_to_the_seeds_table(tmp_path, capsys):
    """--seeds-name writes a further seeds board; the seeds table lists its configurations
    after the first board's, with the base rows once and both boards' source lines."""
    root = _copy_tree(tmp_path)
    first = json.loads((ROOT / results.SEED_BOARDS.format(version=2)).read_text())
    later = json.loads(json.dumps(first))
    for r in later["summary"]["aggregate"]:
        if results.SEED_NAME.fullmatch(r["method"]):
            r["method"] = "later_" + r["method"]
    given = tmp_path / "later.json"
    given.write_text(json.dumps(later))
    argv = ["--root", str(root), "--seeds-leaderboard", str(given), "--seeds-name", "round2"]
    assert results.main(argv) == 0
    assert (root / "docs" / "data" / "seeds_v2_round2.json").exists()
    text = (root / "docs" / "results_v2.md").read_text()
    block = text.split("results.py: seeds-v2 begin -->", 1)[1].split("<!--", 1)[0]
    rows = [r for r in block.split("\n") if r.startswith("| `")]
    names = [r.split("`")[1] for r in rows]
    orig = [n for n in dict.fromkeys(names) if not n.startswith("later_")]
    configs = [
        n for n in orig if any(n + "_seed" in m["method"] for m in first["summary"]["aggregate"])
    ]
    assert configs and all(names.count("later_" + c) == names.count(c) for c in configs)
    counts = {
        len(json.loads(f.read_text())["provenance"]["seeds"])
        for f in (root / "docs" / "data").glob("seeds_v2*.json")
    }
    # The base rows: once per seed count (each table's first board's).
    assert names.count("CCCANTSMC-tuned") == len(counts)
    for c in configs:  # the same scores under the later names
        assert [r.split("|")[2:] for r in rows if r.split("`")[1] == c] == [
            r.split("|")[2:] for r in rows if r.split("`")[1] == "later_" + c
        ]
    assert "`docs/data/seeds_v2.json`" in block and "`docs/data/seeds_v2_round2.json`" in block
    assert results.main(["--root", str(root), "--check"]) == 0
    # Bad uses: one line each, nothing written.
    assert results.main(["--root", str(root), "--seeds-name", "round3"]) == 2
    assert "--seeds-name needs --seeds-leaderboard" in capsys.readouterr().err
    argv[-1] = "Round 3"
    assert results.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--seeds-name 'Round 3': expected lower-case" in err
    assert not list((root / "docs" / "data").glob("seeds_v2_R*"))


def _revalidated_run(folder, name: str, train_score: float, score: float, guard=False):
    """A run folder with the two files --revalidations reads (as the tools write them);
    ``guard``: revalidated with --guard-shapes 4 (the training's choice harms a guard shape)."""
    folder.mkdir(parents=True)
    (folder / "config.yaml").write_text(yaml.safe_dump({"name": name, "suite_version": 2}))
    row = lambda model, steps, s: {  # noqa: E731
        "model": model, "timesteps": steps, "score": s, "harm": 1.01,
        "harm_scenario": "circle_nominal_v2", "chattering": 0.95,
    }  # fmt: skip
    choice, training = (
        row("checkpoints/model_200_steps.zip", 200, score),
        row("best_model.zip", 100, train_score),
    )
    doc = {
        "seeds": 30, "first_seed": 20000, "select": "no-harm", "chattering_tol": 0.0,
        "choice": choice, "training_choice": training, "models": [choice, choice, training],
    }  # fmt: skip
    if guard:
        choice.update(guard_harm=1.03, guard_harm_scenario="tri_loe_v2_guard1")
        training.update(guard_harm=1.5, guard_harm_scenario="tri_loe_v2_guard3", harm=1.5,
                        harm_scenario="tri_loe_v2_guard3")  # fmt: skip
        doc["guard"] = {"shapes": 4, "shape_seed": 1, "seeds": 10, "scenarios": {}}
    (folder / "revalidation.json").write_text(json.dumps(doc))


def test_revalidations_are_copied_and_rendered(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    a, b = tmp_path / "runs" / "a_seed0", tmp_path / "runs" / "b_seed1"
    _revalidated_run(a, "a_seed0", 0.150, 0.147)
    _revalidated_run(b, "b_seed1", 0.160, 0.160)
    path = root / "docs" / "results_v2.md"
    path.write_text(
        path.read_text()
        + "\n<!-- generated by eval/results.py: revalidation-v2 begin -->\n"
        + "<!-- generated by eval/results.py: revalidation-v2 end -->\n"
    )
    assert results.main(["--root", str(root), "--revalidations", str(a), str(b)]) == 0
    doc = json.loads((root / results.REVALIDATIONS.format(version=2)).read_text())
    assert [r["run"] for r in doc["runs"]] == ["a_seed0", "b_seed1"]
    assert doc["runs"][0]["models"] == 2  # the checkpoints, not best_model.zip
    block = path.read_text().split("revalidation-v2 begin -->", 1)[1].split("<!--", 1)[0]
    row_a = next(r for r in block.split("\n") if r.startswith("| `a_seed0`"))
    assert "0.0001M" not in row_a and f"{0.147 / 0.150:.3f}" in row_a  # 0.980
    assert "| 1.000 |" in next(r for r in block.split("\n") if r.startswith("| `b_seed1`"))
    capsys.readouterr()
    # A folder without a revalidation.json: one line, nothing written.
    before = (root / results.REVALIDATIONS.format(version=2)).read_text()
    assert results.main(["--root", str(root), "--revalidations", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--revalidations" in err and "revalidation.json" in err
    assert (root / results.REVALIDATIONS.format(version=2)).read_text() == before


def test_guarded_revalidations_go_to_their_own_file_and_table(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    a, b = tmp_path / "runs" / "g_seed0", tmp_path / "runs" / "plain_seed0"
    _revalidated_run(a, "g_seed0", 0.150, 0.155, guard=True)
    _revalidated_run(b, "plain_seed0", 0.160, 0.160)
    path = root / "docs" / "results_v2.md"  # which holds the revalidation-guard-v2 block
    plain = (root / results.REVALIDATIONS.format(version=2)).read_text()
    assert results.main(["--root", str(root), "--revalidations", str(a)]) == 0
    doc = json.loads((root / results.GUARDED_REVALIDATIONS.format(version=2)).read_text())
    assert doc["runs"][0]["guard"] == {"shapes": 4, "shape_seed": 1, "seeds": 10}
    assert doc["runs"][0]["training_choice"]["guard_harm"] == 1.5
    assert (root / results.REVALIDATIONS.format(version=2)).read_text() == plain  # kept
    block = path.read_text().split("revalidation-guard-v2 begin -->", 1)[1].split("<!--", 1)[0]
    row = next(r for r in block.split("\n") if r.startswith("| `g_seed0`"))
    assert "1.500 (tri_loe_v2_guard3)" in row and "| 1.030, 0.950 |" in row
    assert f"| {0.155 / 0.150:.3f} |" in row
    assert "4 generated contours (seed 1) x 10 seeds" in block
    capsys.readouterr()
    # Guarded and plain together: one line, nothing written.
    before = (root / results.GUARDED_REVALIDATIONS.format(version=2)).read_text()
    assert results.main(["--root", str(root), "--revalidations", str(a), str(b)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "some runs were revalidated with --guard-shapes" in err
    assert (root / results.GUARDED_REVALIDATIONS.format(version=2)).read_text() == before


def _data_files(root: Path) -> dict[str, str]:
    return {f.name: f.read_text() for f in sorted((root / "docs" / "data").iterdir())}


def test_a_failing_command_writes_nothing(tmp_path, capsys):
    """Every input is read, and the tables rendered from the new data, before any file is
    written: a command that fails on one input leaves the data and the docs as they were."""
    root = _copy_tree(tmp_path)
    data, docs = _data_files(root), {d: (root / d).read_text() for d in results.DOCS}
    small = ROOT / "tests" / "data" / "leaderboard_small.json"  # no <configuration>_seed<k>
    argv = ["--root", str(root), "--seeds-leaderboard", str(small)]
    assert results.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"--seeds-leaderboard {str(small)!r}: no agent named" in err
    # A good leaderboard with a bad run folder: the leaderboard is not copied either.
    argv = ["--root", str(root), "--leaderboard", str(_untrimmed_board(tmp_path, 1)[0])]
    assert results.main([*argv, "--revalidations", str(tmp_path / "nonexist")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--revalidations" in err and "nonexist" in err
    # A seeds board the seeds table cannot be rendered from.
    board = json.loads((ROOT / results.SEED_BOARDS.format(version=2)).read_text())
    for r in board["summary"]["aggregate"]:
        del r["rel_contour"]
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(board))
    assert results.main(["--root", str(root), "--seeds-leaderboard", str(broken)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "do not render from the new data" in err
    assert "docs/data/seeds_v2.json" in err and "nothing was written" in err
    # Not a leaderboard at all: one line, not a traceback.
    (tmp_path / "odd.json").write_text(json.dumps({"provenance": {}, "summary": {}}))
    assert results.main(["--root", str(root), "--leaderboard", str(tmp_path / "odd.json")]) == 2
    assert "not a leaderboard.json (KeyError: 'per_scenario')" in capsys.readouterr().err
    assert _data_files(root) == data
    assert {d: (root / d).read_text() for d in results.DOCS} == docs


@pytest.mark.parametrize("kind", ["missing", "file", "empty"])
def test_root_must_be_a_repository_root(tmp_path, capsys, kind):
    root = tmp_path / "root"
    if kind == "file":
        root.write_text("")
    elif kind == "empty":
        root.mkdir()
    small = ROOT / "tests" / "data" / "leaderboard_small.json"
    assert results.main(["--root", str(root), "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"--root {str(root)!r}: " in err and "repository root" in err
    assert results.main(["--root", str(root), "--leaderboard", str(small)]) == 2
    assert "repository root" in capsys.readouterr().err
    assert not root.is_dir() or not list(root.iterdir())  # nothing made


def test_a_run_given_twice_to_revalidations_is_one_line(tmp_path, capsys):
    root = _copy_tree(tmp_path)
    a = tmp_path / "runs" / "a_seed0"
    _revalidated_run(a, "a_seed0", 0.150, 0.147)
    before = _data_files(root)
    again = tmp_path / "runs" / ".." / "runs" / "a_seed0"
    assert results.main(["--root", str(root), "--revalidations", str(a), str(again)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"--revalidations {str(again)!r}: the same run folder as" in err
    assert _data_files(root) == before
