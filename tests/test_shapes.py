"""Generated training scenarios (``train.py --shapes``, contour_env.learn.shapes)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from contour_env.learn import training
from contour_env.learn.shapes import (
    MAX_SHAPES,
    guard_scenarios,
    random_contour,
    shape_scenarios,
)
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, contour_from_dict, get_scenario

ROOT = Path(__file__).resolve().parents[1]
TRAIN_V2 = [
    "tri_nominal_v2", "tri_loe_v2", "tri_bias_v2", "tri_mismatch_v2",
    "tri_payload_v2", "tri_noise_v2", "square_loe_v2", "circle_bias_v2",
]  # fmt: skip


def _bases():
    return [get_scenario(n) for n in TRAIN_V2]


def _world(sc: Scenario) -> dict:
    d = sc.to_dict()
    for key in ("name", "description", "contour", "q0"):
        d.pop(key)
    return d


def test_shapes_copy_each_bases_world_round_robin_and_start_on_the_contour():
    shapes = shape_scenarios(_bases(), 11, seed=3)
    assert list(shapes) == [f"{TRAIN_V2[i % 8]}_shape{i}" for i in range(11)]
    for i, sc in enumerate(shapes.values()):
        base = get_scenario(TRAIN_V2[i % 8])
        assert _world(sc) == _world(base)  # faults, drives, sensing, mismatch, q0 spread
        p0 = sc.contour.reference(0.0)[0]
        tip = TwoLinkArm(sc.params).forward_kinematics(np.asarray(sc.q0))
        np.testing.assert_allclose(np.ravel(tip)[:2], p0, atol=1e-12)
        # A closed lap (polygons 1.79-3.5 s, ellipses 2.5-3.5 s): it ends where it starts.
        assert 1.79 - 1e-9 <= sc.horizon_s <= 3.5 + 1e-9
        np.testing.assert_allclose(sc.contour.reference(sc.horizon_s)[0], p0, atol=1e-9)


def test_redrawing_the_unreachable_keeps_three_polygons_in_four():
    kinds = [type(sc.contour).__name__ for sc in shape_scenarios(_bases(), 256, 0).values()]
    assert 0.65 < kinds.count("Polyline") / 256 < 0.85  # a redraw keeps the draw's kind


def test_shapes_are_seeded_and_each_seed_draws_its_own():
    a = shape_scenarios(_bases(), 6, seed=0)
    b = shape_scenarios(_bases(), 6, seed=0)
    c = shape_scenarios(_bases(), 6, seed=1)
    assert [s.hash for s in a.values()] == [s.hash for s in b.values()]
    assert all(x.hash != y.hash for x, y in zip(a.values(), c.values(), strict=True))


def test_polygons_are_simple_with_edges_of_15_mm_and_ellipses_lie_in_their_box():
    rng = np.random.default_rng(0)
    kinds = {"polyline": 0, "lissajous": 0}
    for _ in range(400):
        d = random_contour(rng)
        kinds[d["type"]] += 1
        if d["type"] == "polyline":
            v = np.asarray(d["vertices"][:-1])
            assert 3 <= len(v) <= 8 and d["vertices"][-1] == d["vertices"][0]
            assert np.linalg.norm(np.roll(v, -1, 0) - v, axis=1).min() >= 0.015
            assert not _crosses(v)  # a simple polygon
            c = contour_from_dict(d)  # one lap at the constant speed
            per = float(np.sum(np.linalg.norm(np.roll(v, -1, 0) - v, axis=1)))
            assert d["speed"] * c.duration_s == pytest.approx(per, rel=1e-9)
            # The train split's polygon speeds (0.2-0.28 m/s) and sizes (perimeter 0.5-0.7 m),
            # up to the rounding of the lap to 10 ms and of the corners to 10 um.
            assert 0.2 * 0.99 <= d["speed"] <= 0.28 * 1.01
            assert 0.5 - 1e-3 <= per <= 0.7 + 1e-3
        else:
            assert d["freq"][0] == d["freq"][1] == pytest.approx(1 / d["duration_s"])
            assert all(0.03 <= a <= 0.08 for a in d["amplitude"])
            assert 0.15 <= d["center"][0] <= 0.25 and 0.10 <= d["center"][1] <= 0.20
    assert 0.65 < kinds["polyline"] / 400 < 0.85  # three in four
    # The crossing test itself: a bow tie crosses, a square does not.
    assert _crosses(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float))
    assert not _crosses(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))


def _crosses(v: np.ndarray) -> bool:
    """Whether two edges of the closed polygon ``v`` that share no corner intersect."""

    def orient(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    k = len(v)
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue  # adjacent through the closing edge
            a, b, c, d = v[i], v[(i + 1) % k], v[j], v[(j + 1) % k]
            if orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0:
                return True
    return False


def test_edge_timing_keeps_the_corners_and_the_lap_and_gives_each_edge_its_share():
    """--shape-timing edge: the same draws (corners, lap) as the constant speed, each edge the
    same time, so each edge's speed is its length over lap / k and changes at the corners."""
    by_speed = shape_scenarios(_bases(), 12, seed=3)
    by_edge = shape_scenarios(_bases(), 12, seed=3, timing="edge")
    assert list(by_speed) == list(by_edge)
    polygons = 0
    for name, sc in by_speed.items():
        a, b = sc.to_dict()["contour"], by_edge[name].to_dict()["contour"]
        assert a["type"] == b["type"]
        if a["type"] != "polyline":
            assert a == b  # ellipses have no edges to time
            continue
        polygons += 1
        assert a["vertices"] == b["vertices"]
        v = np.asarray(a["vertices"])
        lengths = np.linalg.norm(np.diff(v, axis=0), axis=1)
        lap = lengths.sum() / a["speed"]
        k = len(lengths)
        np.testing.assert_allclose(b["durations"], lap / k, rtol=1e-12)
        c = contour_from_dict(b)
        assert c.duration_s == pytest.approx(lap, rel=1e-9)
        assert sc.contour.duration_s == pytest.approx(lap, rel=1e-9)
        speeds = lengths / (lap / k)
        assert speeds.max() / speeds.min() > 1.01  # the speed changes at a corner
    assert polygons >= 6


def test_shape_timing_is_checked():
    with pytest.raises(ValueError, match="--shape-timing must be one of speed, edge, got 'x'"):
        shape_scenarios(_bases(), 0, timing="x")
    with pytest.raises(training.UsageError, match="--shape-timing edge needs --shapes N"):
        training.prepare(_args("--shape-timing", "edge"))


def _args(*argv):
    return training.build_parser().parse_args(["--algo", "ppo", *map(str, argv)])


def test_prepare_adds_the_shapes_to_the_mix_and_needs_an_env_for_each(tmp_path):
    v2 = ("--suite", "v2", "--conf-file", ROOT / "agents/hyperparams/v2/ppo_residual.yml")
    s = training.prepare(_args(*v2, "--shapes", "4", "--n-envs", "12", "--out", tmp_path))
    assert s["train"] == TRAIN_V2 + [f"{TRAIN_V2[i]}_shape{i}" for i in range(4)]
    assert list(s["shapes"]) == s["train"][8:]
    assert s["n_envs"] == 12 and sorted(s["env_scenarios"]) == sorted(s["train"])
    assert training.prepare(_args(*v2, "--out", tmp_path))["shapes"] == {}
    # The file's 8 envs are too few for 12 scenarios: one line that names the shapes.
    with pytest.raises(training.UsageError) as err:
        training.prepare(_args(*v2, "--shapes", "4", "--out", tmp_path))
    assert str(err.value) == (
        "--n-envs 8 is fewer than the 12 training scenarios, 4 of them --shapes (each env "
        "runs one scenario): raise --n-envs or pass fewer --scenarios or --shapes"
    )


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--shapes", "-1"], f"--shapes must be an integer in [0, {MAX_SHAPES}], got -1"),
        (
            ["--shapes", str(MAX_SHAPES + 1)],
            f"--shapes must be an integer in [0, {MAX_SHAPES}], got {MAX_SHAPES + 1}",
        ),
        (
            ["--shapes", "2", "--shape-seed", "-3"],
            "--shape-seed must be a non-negative integer, got -3",
        ),
    ],
)
def test_bad_shapes_count_or_seed_fails_in_one_line(tmp_path, flags, message):
    r = subprocess.run(
        [sys.executable, str(ROOT / "train" / "train.py"), "--algo", "ppo", *flags,
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == f"train.py: error: {message}"
    assert not any(tmp_path.iterdir())  # nothing written


def _tiny_run(tmp_path, *flags):
    """A tiny PPO run of train.py on ``tri_loe_v2`` (validated on ``circle_nominal_v2``, one
    seed) with ``flags``, into ``tmp_path``; it must succeed."""
    r = subprocess.run(
        [sys.executable, str(ROOT / "train" / "train.py"), "--algo", "ppo", "--suite", "v2",
         "--scenarios", "tri_loe_v2", "--val-scenarios", "circle_nominal_v2", *flags,
         "--eval-seeds", "1", "--checkpoint-freq", "100", "--no-progress-bar",
         "--out", str(tmp_path), "--hyperparams", "n_steps=50", "batch_size=50", "n_epochs=1",
         "policy_kwargs=dict(net_arch=[16])"],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_a_run_with_shapes_records_them_whole_and_they_rebuild_to_the_same_hashes(tmp_path):
    _tiny_run(tmp_path, "--shapes", "2", "--n-envs", "3", "--reward-scale", "base",
              "--timesteps", "150")  # fmt: skip
    cfg = yaml.safe_load((tmp_path / "ppo_residual_seed0" / "config.yaml").read_text())
    names = ["tri_loe_v2", "tri_loe_v2_shape0", "tri_loe_v2_shape1"]
    assert [t["name"] for t in cfg["train_scenarios"]] == names
    assert cfg["shapes"]["count"] == 2 and cfg["shapes"]["seed"] == 0
    rebuilt = [Scenario.from_dict(d) for d in cfg["shapes"]["scenarios"]]
    assert [sc.hash for sc in rebuilt] == [t["hash"] for t in cfg["train_scenarios"][1:]]
    assert [sc.hash for sc in rebuilt] == [
        sc.hash for sc in shape_scenarios([get_scenario("tri_loe_v2")], 2, 0).values()
    ]
    # Each shape has its own reward scale, the base controller's contour RMS on it.
    assert set(cfg["reward_scale_base_contour_rms_m"]) == set(names)
    assert cfg["suite_version"] == 2  # the suite's scenarios, the shapes beside them


# ---------------------------------------------------------------- the validator's guard
def test_guard_scenarios_are_the_shapes_under_their_own_names():
    guard = guard_scenarios(_bases(), 10, seed=1)
    same = shape_scenarios(_bases(), 10, seed=1)
    assert list(guard) == [f"{TRAIN_V2[i % 8]}_guard{i}" for i in range(10)]
    assert [sc.hash for sc in guard.values()] == [sc.hash for sc in same.values()]
    assert all(sc.name == n and "guard contour" in sc.description for n, sc in guard.items())
    with pytest.raises(
        ValueError, match=r"--guard-shapes must be an integer in \[0, 256\], got -1"
    ):
        guard_scenarios(_bases(), -1)
    # Every error names the guard's own options, not --shapes'.
    with pytest.raises(ValueError) as err:
        guard_scenarios(_bases(), 2, seed=-1)
    assert str(err.value) == "--guard-shape-seed must be a non-negative integer, got -1"
    with pytest.raises(ValueError) as err:
        guard_scenarios([], 2)
    assert str(err.value) == "--guard-shapes needs at least one training scenario to copy"


def test_prepare_builds_the_guard_apart_from_the_mix(tmp_path):
    v2 = ("--suite", "v2", "--conf-file", ROOT / "agents/hyperparams/v2/ppo_residual.yml",
          "--out", tmp_path, "--select", "no-harm")  # fmt: skip
    s = training.prepare(_args(*v2, "--guard-shapes", "3"))
    assert list(s["guard"]) == [f"{TRAIN_V2[i]}_guard{i}" for i in range(3)]
    assert s["train"] == TRAIN_V2 and s["guard_seeds"] == 3  # --eval-seeds' default
    assert (
        training.prepare(_args(*v2, "--guard-shapes", "3", "--guard-seeds", "5"))["guard_seeds"]
        == 5
    )
    mixed = training.prepare(_args(*v2, "--guard-shapes", "2", "--shapes", "2", "--n-envs", "10"))
    assert set(mixed["guard"]).isdisjoint(mixed["train"])


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--guard-shapes", "2"], "--guard-shapes guards --select no-harm's rule: give --select "
         "no-harm"),
        (["--select", "no-harm", "--guard-shapes", "2", "--guard-seeds", "0"],
         "--guard-seeds must be >= 1, got 0"),
        (["--guard-seeds", "2"], "--guard-seeds needs --guard-shapes N"),
        (["--select", "no-harm", "--guard-shapes", "2", "--eval-seeds", "0"],
         "--guard-shapes guards the validation: it needs --eval-seeds > 0"),
        (["--select", "no-harm", "--guard-shapes", "-2"],
         f"--guard-shapes must be an integer in [0, {MAX_SHAPES}], got -2"),
        (["--select", "no-harm", "--guard-shapes", "2", "--shapes", "2", "--guard-shape-seed",
          "0"], "--guard-shape-seed 0 is the seed of the shapes trained on (--shape-seed): the "
         "guard would be those shapes; give another"),
    ],
)  # fmt: skip
def test_bad_guard_fails_in_one_line(tmp_path, flags, message):
    with pytest.raises(training.UsageError) as err:
        training.prepare(_args("--mode", "residual", *flags, "--out", tmp_path))
    assert str(err.value) == message
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.slow
def test_a_guarded_run_records_its_guard_and_each_evaluation_its_ratios(tmp_path):
    import json

    _tiny_run(tmp_path, "--select", "no-harm", "--guard-shapes", "2", "--guard-seeds", "1",
              "--n-envs", "1", "--timesteps", "100", "--eval-freq", "50")  # fmt: skip
    run = tmp_path / "ppo_residual_seed0"
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    g = cfg["validation_guard"]
    names = ["tri_loe_v2_guard0", "tri_loe_v2_guard1"]
    assert g["count"] == 2 and g["seed"] == 1 and g["seeds"] == [10000]
    rebuilt = [Scenario.from_dict(d) for d in g["scenarios"]]
    assert [sc.name for sc in rebuilt] == names
    assert [sc.hash for sc in rebuilt] == [
        sc.hash for sc in guard_scenarios([get_scenario("tri_loe_v2")], 2, 1).values()
    ]
    assert [t["name"] for t in cfg["train_scenarios"]] == ["tri_loe_v2"]  # not trained on
    assert [v["name"] for v in cfg["validation_scenarios"]] == ["circle_nominal_v2"]
    evals = json.loads((run / "evaluations.json").read_text())
    assert evals
    for ev in evals:
        assert sorted(ev["guard_per_scenario"]) == names and list(ev["scenarios"]) == [
            "circle_nominal_v2"
        ]
        assert ev["harm"] == max(ev["guard_harm"], ev["harm_per_scenario"]["circle_nominal_v2"])
    with open(run / "learning_curve.csv") as f:
        rows = [r for r in csv.DictReader(f) if r.get("val_guard_harm")]
    assert [float(r["val_guard_harm"]) for r in rows] == [ev["guard_harm"] for ev in evals]


def test_plot_shapes_draws_a_png_and_refuses_a_bad_count(tmp_path):
    script = str(ROOT / "eval" / "plot_shapes.py")
    out = tmp_path / "shapes.png"
    r = subprocess.run(
        [sys.executable, script, "--shapes", "3", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically, nothing left behind
    r = subprocess.run(
        [sys.executable, script, "--shapes", "0", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2
    assert (
        r.stderr.strip()
        .splitlines()[-1]
        .endswith(f"--shapes must be an integer in [1, {MAX_SHAPES}], got 0")
    )


def test_plot_shapes_guard_draws_the_validators_guard_from_its_default_seed(tmp_path, monkeypatch):
    import importlib.util
    import inspect

    from contour_env.learn.revalidate import revalidate
    from contour_env.learn.settings import build_parser

    spec = importlib.util.spec_from_file_location("plot_shapes", ROOT / "eval" / "plot_shapes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    seen = []
    real = mod.guard_scenarios

    def spy(bases, n, seed):
        seen.append((n, seed))
        return real(bases, n, seed)

    monkeypatch.setattr(mod, "guard_scenarios", spy)
    out = tmp_path / "guard.png"
    assert mod.main(["--guard", "--shapes", "2", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The seed train.py and revalidate draw their guard from by default, not the shapes' own.
    parser = build_parser()
    default = parser.get_default("guard_shape_seed")
    assert inspect.signature(revalidate).parameters["guard_shape_seed"].default == default
    assert default != parser.get_default("shape_seed")
    assert seen == [(2, default)]
    seen.clear()
    argv = ["--guard", "--shapes", "2", "--shape-seed", "7", "--out", str(out), "--force"]
    assert mod.main(argv) == 0
    assert seen == [(2, 7)]
    # The suffix picks the format: a PDF under .pdf, an SVG under .svg (not a PNG by another name).
    pdf, svg = tmp_path / "g.pdf", tmp_path / "g.SVG"
    assert mod.main(["--guard", "--shapes", "2", "--out", str(pdf)]) == 0
    assert mod.main(["--guard", "--shapes", "2", "--out", str(svg)]) == 0
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in svg.read_bytes()[:2000]


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--out", "{tmp}"], "--out {tmp}: is a folder; expected the PNG file to write"),
        (["--out", "{tmp}/"], "--out {tmp}: is a folder; expected the PNG file to write"),
        (["--shape-seed", "-1"], "--shape-seed must be a non-negative integer, got -1"),
        (["--guard", "--shape-seed", "-5"], "--shape-seed must be a non-negative integer, got -5"),
        (["--out", "{tmp}/f/x.png"], "--out {tmp}/f/x.png: {tmp}/f is a file, not a folder"),
        (
            ["--out", "{tmp}/x.txt"],
            "--out {tmp}/x.txt: suffix '.txt' is not one of .png, .pdf, .svg; expected the "
            "figure's file",
        ),
        (
            ["--out", "{tmp}/shapes"],
            "--out {tmp}/shapes: suffix '(none)' is not one of .png, .pdf, .svg; expected the "
            "figure's file",
        ),
    ],
    ids=["out-folder", "out-slash", "seed", "guard-seed", "out-under-file", "txt", "no-suffix"],
)
def test_plot_shapes_refuses_bad_input_before_drawing(extra, message, tmp_path, capsys):
    """A folder as --out or a negative --shape-seed is argparse's one line (exit 2) before any
    drawing (they used to draw, then fail with a traceback)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("plot_shapes", ROOT / "eval" / "plot_shapes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)

    def no_draw(*a, **k):
        raise AssertionError("drew the shapes")

    mod.shape_scenarios = mod.guard_scenarios = no_draw
    (tmp_path / "f").write_text("kept")
    argv = ["--out", str(tmp_path / "x.png")] + [a.format(tmp=tmp_path) for a in extra]
    with pytest.raises(SystemExit) as exc:
        mod.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(f"error: {message.format(tmp=tmp_path)}")
    assert [p.name for p in tmp_path.iterdir()] == ["f"] and (tmp_path / "f").read_text() == "kept"


def test_plot_shapes_keeps_an_existing_figure_unless_forced(tmp_path, capsys):
    """An existing --out is refused with argparse's one line (exit 2) before any drawing and
    kept byte for byte; --force replaces it (it used to be overwritten silently)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("plot_shapes", ROOT / "eval" / "plot_shapes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    real = mod.shape_scenarios
    drawn = []

    def spy(*a, **k):
        drawn.append(a)
        return real(*a, **k)

    mod.shape_scenarios = spy
    out = tmp_path / "s.png"
    out.write_bytes(b"an earlier figure")
    with pytest.raises(SystemExit) as exc:
        mod.main(["--shapes", "2", "--out", str(out)])
    assert exc.value.code == 2 and not drawn
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(f"error: --out {out}: exists; pass --force to replace it")
    assert out.read_bytes() == b"an earlier figure"
    assert [p.name for p in tmp_path.iterdir()] == ["s.png"]
    assert mod.main(["--shapes", "2", "--out", str(out), "--force"]) == 0
    assert len(drawn) == 1 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["s.png"]  # no temporary file left


def test_the_guard_seed_check_train_and_revalidate_share():
    from contour_env.learn.shapes import check_guard_seed

    check_guard_seed(1, 0, "x")  # another seed
    check_guard_seed(0, None, "x")  # no shapes trained on
    with pytest.raises(ValueError) as err:
        check_guard_seed(2, 2, "'runs/a' trained on")
    assert str(err.value) == (
        "--guard-shape-seed 2 is the seed of the shapes 'runs/a' trained on: the guard would be "
        "those shapes; give another"
    )
