"""Scenario files as a user writes them: every bad input is one line naming the file, the field
and the value; nothing written is ignored; the shipped suites load exactly as they were frozen."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from contour_env.model import yamltext
from contour_env.model.contours import Circle, Lissajous, Polyline
from contour_env.model.plant import ArmParams
from contour_env.model.scenarios import SUITE_FILES, Scenario, get_suite, load_suite

CIRCLE = "contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0}\n"
SHORT = "duration_s: 0.2\n"

# ---------------------------------------------------------------- the shipped suites, frozen
#: Every shipped scenario's hash as frozen (v2: the hashes its frozen_hash was made of; v1: as
#: the shipped v1 agents recorded them). A change in how a file is read must change none.
SHIPPED = {
    1: {
        "circle_bias": "c0efe44770b8c8ee", "circle_nominal": "6c5e2e89a8a0e5a9",
        "ellipse_paperfault": "eaa2519d868ba2ef", "paper": "f2485b6ebaad264c",
        "paper_nofault": "013413d451430c4b", "pentagon_loe": "932ca2a7ffa0c6c4",
        "square_loe": "934b7e1d10768b5c", "square_mismatch": "78f2ac6f48010949",
        "tri_bias": "7b9444bd7af621a8", "tri_delay": "cfadf2f39f344d3f",
        "tri_dropout": "de3be170f9b58067", "tri_fast": "08c0fe149c09fbd3",
        "tri_lag": "39002dc1bd6f4d2f", "tri_limit_drop": "f6a11ba168210d72",
        "tri_loe": "73b0261b40e7118e", "tri_mismatch": "e73968cb576e9d2c",
        "tri_noise": "59e318580aaa0c3c", "tri_nominal": "7c2b3311534f8d48",
        "tri_paperfault": "976c3c4ca7e9c3e0", "tri_payload": "a752dc374ae0012e",
        "tri_saturation": "22624f4f668f550a", "tri_stuck": "b7a12bd276aaf0bd",
    },
    2: {
        "circle_bias_v2": "d8b280330fdac91c", "circle_nominal_v2": "6ac0d0ace026ca94",
        "ellipse_paperfault_v2": "df932417154224e0", "paper": "f2485b6ebaad264c",
        "paper_nofault": "013413d451430c4b", "pentagon_loe_v2": "a72bf1b810be564b",
        "slot_compound_v2": "c5368e82f48e22b7", "square_loe_v2": "3a5a318a0fb18be5",
        "square_mismatch_v2": "8a9eab56ca3748e7", "star_loe_v2": "5a94c1c308b69915",
        "tri_bias_v2": "a566f31ff7fd4348", "tri_dropout_v2": "d806c42124f0c5e9",
        "tri_fast_v2": "385bd88a31d5b1d0", "tri_limit_drop_v2": "90c503198543c1ea",
        "tri_loe_v2": "1d58cc90cff73e2a", "tri_mismatch_v2": "e2eed014ff28f4ba",
        "tri_noise_v2": "1147eca30d22fe2f", "tri_nominal_v2": "27447cf1771d445a",
        "tri_paperfault_v2": "3dd3517a16451825", "tri_payload_v2": "47cf7ee5c12ea46c",
        "tri_saturation_v2": "6578bfd42caf0b1e", "tri_slow_drive_v2": "3fdd0aab8331093f",
        "tri_stuck_v2": "eb241056d9b5e200",
    },
}  # fmt: skip
SHIPPED_SUITE_HASH = {1: "763c801af5d81f4b", 2: "1534b14ec2b76fb4"}


@pytest.mark.parametrize("version", [1, 2])
def test_every_shipped_scenario_keeps_its_hash(version):
    suite = get_suite(version)
    assert {n: sc.hash for n, sc in suite.scenarios.items()} == SHIPPED[version]
    assert suite.hash == SHIPPED_SUITE_HASH[version]
    # Read afresh from its file (not the copy loaded at import): the same, value for value.
    again = load_suite(SUITE_FILES[version])
    assert again.hash == suite.hash and again.splits == suite.splits
    for n, sc in suite.scenarios.items():
        assert again.scenarios[n].to_dict() == sc.to_dict()
    assert (again.seeds, again.deterministic) == (suite.seeds, suite.deterministic)


@pytest.mark.parametrize("version", [1, 2])
def test_shipped_suites_read_the_same_with_yaml_1_1_and_1_2_floats(version):
    """No value of a shipped suite is a number in exponent form without a dot (which YAML 1.1
    reads as a string): the loader of scenario files reads them exactly as safe_load did."""
    text = SUITE_FILES[version].read_text()
    old, new = yaml.safe_load(text), yamltext.load(text)
    assert json.dumps(old, sort_keys=True) == json.dumps(new, sort_keys=True)
    assert old == new


def test_v2_seed_protocol_travels_on_its_scenarios():
    v2 = get_suite(2)
    assert {getattr(sc, "n_seeds", None) for n, sc in v2.scenarios.items() if "paper" not in n} == {
        50
    }
    assert v2.scenarios["paper"].deterministic is True and v2.scenarios["paper"].n_seeds == 1
    assert all(not hasattr(sc, "n_seeds") for sc in get_suite(1).scenarios.values())


# ---------------------------------------------------------------- helpers
def _load(tmp_path, text, name="s.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return load_suite(f)


def _error(tmp_path, text, name="s.yaml") -> str:
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(ValueError) as info:
        load_suite(f)
    msg = str(info.value)
    assert "\n" not in msg, msg
    assert str(f) in msg, msg  # the file is named
    return msg


# ---------------------------------------------------------------- 1. seeds of a single file
def test_single_scenario_file_seeds_and_deterministic_are_honoured(tmp_path):
    s = _load(tmp_path, f"name: c\n{CIRCLE}seeds: 3\n")
    assert s.seed_count("c") == 3 and s.scenarios["c"].n_seeds == 3
    assert s.scenarios["c"].deterministic is False
    s = _load(tmp_path, f"name: c\n{CIRCLE}deterministic: true\n")
    assert s.scenarios["c"].deterministic is True and s.scenarios["c"].n_seeds == 1
    # The same in a suite-format file without a top-level seeds.
    s = _load(tmp_path, f"scenarios:\n  c:\n    {CIRCLE}    seeds: 4\n  d:\n    {CIRCLE}")
    assert s.scenarios["c"].n_seeds == 4 and not hasattr(s.scenarios["d"], "n_seeds")
    # A file that writes nothing leaves the leaderboard to find out (as v1 does).
    s = _load(tmp_path, f"name: c\n{CIRCLE}")
    assert getattr(s.scenarios["c"], "n_seeds", None) is None
    assert getattr(s.scenarios["c"], "deterministic", None) is None


def test_the_leaderboard_scores_a_single_files_seeds(tmp_path):
    from contour_env.bench.leaderboard import main as board_main

    a, b = tmp_path / "three.yaml", tmp_path / "once.yaml"
    a.write_text(f"name: three\n{CIRCLE}{SHORT}seeds: 3\n")
    b.write_text(f"name: once\n{CIRCLE}{SHORT}deterministic: true\n")
    out = tmp_path / "o"
    argv = ["--scenario-file", str(a), "--scenario-file", str(b), "--methods", "PID"]
    assert board_main([*argv, "--out", str(out), "--acrobot", "0"]) == 0
    prov = json.loads((out / "leaderboard.json").read_text())["provenance"]
    assert prov["seeds_per_scenario"] == {"three": [0, 1, 2], "once": [0]}
    assert prov["deterministic_scenarios"] == ["once"]


# ---------------------------------------------------------------- 2. duplicate keys
def test_a_key_given_twice_is_refused_naming_it_and_its_lines(tmp_path):
    msg = _error(tmp_path, f"scenarios:\n  circ_b:\n    {CIRCLE}  circ_b:\n    {CIRCLE}")
    assert msg.endswith(
        "is not valid YAML: duplicate key 'circ_b', first given on line 2 (line 4, column 3)"
    )
    msg = _error(tmp_path, f"name: c\n{CIRCLE}duration_s: 1.0\nduration_s: 0.5\n")
    assert "duplicate key 'duration_s', first given on line 3 (line 4, column 1)" in msg


def test_the_hand_written_yaml_loader_refuses_duplicates_and_reads_1e_3():
    from contour_env.learn import yamltext as learn_yamltext

    assert learn_yamltext.load is yamltext.load  # one loader
    with pytest.raises(yaml.YAMLError, match=r"duplicate key 'lr', first given on line 1"):
        yamltext.load("lr: 1e-3\nlr: 2e-3\n")
    with pytest.raises(yamltext.DuplicateKeyError) as info:
        yamltext.load("{a: 1, b: {x: 1, x: 2}}")
    assert str(info.value) == "duplicate key 'x', first given on line 1 (line 1, column 18)"
    # Keys merged in with << may be given again; different keys are fine.
    assert yamltext.load("base: &b {x: 1, y: 2}\nc: {<<: *b, x: 3}\n")["c"] == {"x": 3, "y": 2}
    assert yamltext.load("a: 1e-3\nb: 5E2\nc: '1e-3'\n") == {"a": 0.001, "b": 500.0, "c": "1e-3"}


def test_hyperparameter_files_refuse_a_duplicate_in_one_line(tmp_path):
    from contour_env.learn.errors import UsageError
    from contour_env.learn.hyperparams import load_hyperparams

    f = tmp_path / "hp.yaml"
    f.write_text("ContourTracking-v0:\n  learning_rate: 1e-3\n  learning_rate: 3e-4\n")
    with pytest.raises(UsageError) as info:
        load_hyperparams(f)
    msg = str(info.value)
    assert "\n" not in msg and "duplicate key 'learning_rate', first given on line 2" in msg


# ---------------------------------------------------------------- 3. top-level keys
def test_unknown_top_level_keys_are_refused_naming_the_known_ones(tmp_path):
    body = f"scenarios:\n  c:\n    {CIRCLE}"
    known = "a suite file has version, frozen_hash, seeds, defaults, scenarios"
    msg = _error(tmp_path, "defualts: {q0: reference}\n" + body)
    assert msg.endswith(f"unknown top-level key 'defualts' (did you mean 'defaults'?); {known}")
    assert "unknown top-level key 'seed' (did you mean 'seeds'?)" in _error(
        tmp_path, "seed: 3\n" + body
    )
    msg = _error(tmp_path, "defaults: {split: train}\n" + body)
    assert "defaults: unknown key 'split'; expected one of [" in msg
    assert "(split, seeds, deterministic, inherit_defaults and name go in each scenario)" in msg


def test_frozen_hash_is_checked_where_a_file_gives_one(tmp_path):
    body = f"scenarios:\n  c:\n    {CIRCLE}"
    right = _load(tmp_path, body).hash
    assert _load(tmp_path, f"frozen_hash: '{right}'\n" + body).frozen_hash == right
    msg = _error(tmp_path, "frozen_hash: deadbeef\n" + body)
    assert msg.endswith(
        f"frozen_hash 'deadbeef' is not the hash of the suite it defines ('{right}'); a frozen "
        "suite is not edited in place: bump its version and write the new hash"
    )
    msg = _error(tmp_path, "frozen_hash: 12345\n" + body)
    assert "frozen_hash must be a string (write it in quotes), got 12345" in msg
    # A copy of v2 with one scenario changed and the hash left as it was.
    text = SUITE_FILES[2].read_text().replace("q0_spread_rad: 0.02", "q0_spread_rad: 0.03")
    assert "frozen_hash '1534b14ec2b76fb4' is not the hash" in _error(tmp_path, text)


# ---------------------------------------------------------------- 4. one line, not a traceback
@pytest.mark.parametrize(
    "text,line",
    [
        (f"name: c\n{CIRCLE}q0: 5\n", "Scenario.q0 must be two finite numbers, got 5"),
        (f"name: c\n{CIRCLE}dq0: 0\n", "Scenario.dq0 must be two finite numbers, got 0"),
        (
            f"name: c\n{CIRCLE}params: {{l1x: 0.5}}\n",
            "scenario 'c': params: unknown field 'l1x'; expected one of ['m1', 'm2', 'L1', 'L2', "
            "'r1', 'r2', 'I1', 'I2', 'g']",
        ),
        (f"name: c\n{CIRCLE}params: 3\n", "scenario 'c': params must be a mapping of ArmParams"),
        (
            f"name: c\n{CIRCLE}params: {{m1: heavy}}\n",
            "scenario 'c': ArmParams.m1 must be a number, got 'heavy'",
        ),
        (
            f"name: [1, 2]\n{CIRCLE}",
            "name must be a string (letters, digits and _ . + -), got [1, 2]",
        ),
        (f"scenarios:\n  7:\n    {CIRCLE}", "scenario names must be strings (letters, digits"),
        (f"version: x\nscenarios:\n  c:\n    {CIRCLE}", "version must be an integer >= 0, got 'x'"),
        (
            f"version: true\nscenarios:\n  c:\n    {CIRCLE}",
            "version must be an integer >= 0, got True",
        ),
        (
            "name: c\ncontour: {type: paper_triangle, time_scale: fast}\n",
            "scenario 'c': contour time_scale must be a finite number > 0, got 'fast'",
        ),
    ],
)
def test_bad_values_are_one_line_naming_the_field(tmp_path, text, line):
    msg = _error(tmp_path, text)
    assert line in msg, msg


def test_a_directory_or_a_latin1_file_is_one_line(tmp_path):
    d = tmp_path / "somedir"
    d.mkdir()
    with pytest.raises(ValueError) as info:
        load_suite(d)
    assert str(info.value) == f"scenario file {str(d)!r} is a directory, not a file"
    f = tmp_path / "latin1.yaml"
    f.write_bytes(("name: c\ndescription: caf\xe9\n" + CIRCLE).encode("latin-1"))
    with pytest.raises(ValueError) as info:
        load_suite(f)
    assert str(info.value) == f"scenario file {str(f)!r} is not UTF-8 text: byte 0xe9 at offset 24"


def test_the_cli_prints_one_error_line_for_a_directory(tmp_path, capsys):
    from contour_env.bench.leaderboard import main as board_main

    argv = ["--scenario-file", str(tmp_path), "--methods", "PID", "--out", str(tmp_path / "o")]
    assert board_main([*argv, "--acrobot", "0"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"error: scenario file {str(tmp_path)!r} is a directory, not a file"


# ---------------------------------------------------------------- 5. no bool or string for a number
@pytest.mark.parametrize(
    "text,line",
    [
        (
            "contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: true}\n",
            "contour 'circle': period_s must be a finite number > 0, got True",
        ),
        (
            "contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0, "
            "phase: true}\n",
            "contour 'circle': phase must be a finite number, got True",
        ),
        (
            "contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0, "
            "direction: true}\n",
            "contour 'circle': direction must be +1 or -1, got True",
        ),
        (
            "contour: {type: circle, center: [true, 0.1], radius: 0.04, period_s: 1.0}\n",
            "contour 'circle': center must be a pair of finite numbers, got [True, 0.1]",
        ),
        (
            "contour: {type: circle, center: [0.2, 0.1], radius: '0.04', period_s: 1.0}\n",
            "contour 'circle': radius must be a finite number > 0, got '0.04'",
        ),
        (
            "contour: {type: lissajous, center: [0.2, 0.15], amplitude: [0.08, 0.05], "
            "freq: [0.5, 0.5], phase: [true, 0.0]}\n",
            "contour 'lissajous': phase must be a pair of finite numbers, got [True, 0.0]",
        ),
        (
            f"{CIRCLE}q0: [true, false]\n",
            "Scenario.q0 must be two finite numbers, got (True, False)",
        ),
        (
            "contour: {type: paper_triangle, time_scale: true}\n",
            "contour time_scale must be a finite number > 0, got True",
        ),
        (
            "contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2]], "
            "durations: 0.75, closed: 'no'}\n",
            "contour 'polyline': closed must be true or false, got 'no'",
        ),
        (
            "contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2]], "
            "durations: '0.75'}\n",
            "contour 'polyline': durations must be numbers, got '0.75'",
        ),
        (
            "contour: {type: polyline, vertices: [[0.25, 0.05], [0.25, 0.2], [0.1, 0.2]], "
            "durations: [0.5, true], time_scale: 0.5}\n",
            "contour 'polyline': durations must be numbers > 0, got [0.5, True]",
        ),
        (
            f"{CIRCLE}world: []\n",
            "scenario 'c': world must be a mapping of WorldSpec fields, got []",
        ),
        (f"{CIRCLE}world: 0\n", "scenario 'c': world must be a mapping of WorldSpec fields, got 0"),
        (f"{CIRCLE}sensor: false\n", "sensor must be a mapping of SensorSpec fields, got False"),
        (f"{CIRCLE}params: {{g: true}}\n", "ArmParams.g must be a number, got True"),
    ],
)
def test_a_bool_or_a_string_is_no_number(tmp_path, text, line):
    msg = _error(tmp_path, "name: c\n" + text)
    assert line in msg, msg


def test_suite_entry_flags_and_names(tmp_path):
    head = "defaults: {q0: reference}\nscenarios:\n  c:\n    " + CIRCLE
    msg = _error(tmp_path, head + "    inherit_defaults: 'no'\n")
    assert msg.endswith("scenario 'c': inherit_defaults must be true or false, got 'no'")
    msg = _error(tmp_path, head + "    name: d\n")
    assert msg.endswith(
        "scenario 'c': name 'd' differs from the scenario's key 'c'; the key names a suite's "
        "scenario (drop the name, or make them equal)"
    )
    assert list(_load(tmp_path, head + "    name: c\n").scenarios) == ["c"]
    msg = _error(tmp_path, head + "    sede: 3\n")
    assert "scenario 'c': unknown key 'sede'; expected one of [" in msg
    assert "'deterministic'" in msg and "'inherit_defaults'" in msg and "'seeds'" in msg
    # inherit_defaults: false is honoured (the arm starts at the default angles, not on the path)
    s = _load(tmp_path, head + "    inherit_defaults: false\n")
    assert s.scenarios["c"].q0 == (0.3, 0.3)
    assert _load(tmp_path, head).scenarios["c"].q0 != (0.3, 0.3)
    # `world:` with nothing under it is the default world.
    assert _load(tmp_path, f"name: c\n{CIRCLE}world:\n").scenarios["c"].world.faults == ()


def test_contour_classes_refuse_bools_and_strings_directly():
    with pytest.raises(ValueError, match=r"^radius must be a finite number > 0, got True$"):
        Circle((0.2, 0.1), True, 1.0)
    with pytest.raises(ValueError, match=r"^direction must be \+1 or -1, got True$"):
        Circle((0.2, 0.1), 0.04, 1.0, direction=True)
    with pytest.raises(ValueError, match=r"^closed must be true or false, got 'no'$"):
        Polyline([[0, 0.2], [0.1, 0.2]], durations=1.0, closed="no")
    with pytest.raises(ValueError, match=r"^vertices must be a \(K, 2\) array"):
        Polyline([["0", 0.2], [0.1, 0.2]], durations=1.0)
    with pytest.raises(ValueError, match=r"^phase must be a finite number, got '1'$"):
        Lissajous((0.2, 0.15), (0.08, 0.05), phase="1")
    # numbers of numpy's kinds are numbers
    c = Circle(np.array([0.2, 0.1]), np.float64(0.04), np.int64(1), direction=np.int64(-1))
    assert c.turn == -1.0 and c.radius == 0.04
    assert Polyline([[0, 0.2], [0.1, 0.2]], durations=1.0, closed=np.bool_(True)).closed
    assert math.isclose(Lissajous((0.2, 0.15), (0.08, 0.05), phase=np.float64(1.0)).phase[0], 1)


def test_arm_params_refuse_a_bool_or_a_string():
    for value in (True, "2.0", None):
        with pytest.raises(ValueError, match=rf"^ArmParams.m1 must be a number, got {value!r}$"):
            ArmParams(m1=value)
    assert ArmParams(m1=np.float64(2.0), m2=np.int64(1)).m2 == 1


# ---------------------------------------------------------------- 6. 1e-3 is a number
def test_exponent_numbers_without_a_dot_are_floats(tmp_path):
    s = _load(tmp_path, f"name: c\n{CIRCLE}dt: 1e-3\nq0_spread_rad: 2e-2\n")
    assert s.scenarios["c"].dt == 0.001 and s.scenarios["c"].q0_spread_rad == 0.02
    circle = CIRCLE.replace("0.04", "4e-2")
    a = _load(tmp_path, f"name: c\n{circle}").scenarios["c"]
    b = _load(tmp_path, f"name: c\n{CIRCLE}").scenarios["c"]
    assert a.contour.radius == 0.04 and a.hash == b.hash  # the same scenario, the same hash


# ---------------------------------------------------------------- 7. a file's scenario in gym
def test_a_files_scenario_runs_in_gym_make(tmp_path):
    import gymnasium as gym

    import contour_env  # noqa: F401

    f = tmp_path / "my_circle.yaml"
    f.write_text(f"name: my_circle\n{CIRCLE}q0: reference\n{SHORT}")
    sc = load_suite(f).scenarios["my_circle"]
    env = gym.make("ContourTracking-v0", scenario=sc)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.scenario.hash == sc.hash and np.all(np.isfinite(obs))
    with pytest.raises(ValueError, match="unknown scenario 'my_circle.yaml'"):
        gym.make("ContourTracking-v0", scenario=str(f.name))
    assert isinstance(Scenario.from_dict(yamltext.load(f.read_text())), Scenario)


def test_the_readmes_gym_snippet_runs_on_the_readmes_file(monkeypatch):
    """The README's scenario section: its file is tests/data/my_circle.yaml, byte for byte, and
    its Python snippet (load_suite, then gym.make with the Scenario) runs from the repository
    root as written."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    section = readme.split("## The scenario suites", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"^```yaml\n(.*?)^```", section, flags=re.M | re.S)
    assert (root / "tests" / "data" / "my_circle.yaml").read_text() == block
    (code,) = re.findall(r"^```python\n(.*?)^```", section, flags=re.M | re.S)
    assert "load_suite(" in code and "scenario=suite.scenarios" in code
    monkeypatch.chdir(root)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)  # noqa: S102 - the README's own snippet
    assert ns["env"].unwrapped.scenario.name == "my_circle"
    assert np.all(np.isfinite(ns["obs"]))
