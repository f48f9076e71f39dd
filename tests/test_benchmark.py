"""eval/benchmark.py runs and writes its figures (a smoke run: nothing here is timed)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_quick_benchmark_writes_every_figure_as_a_ratio(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "eval" / "benchmark.py"),
            "--quick",
            "--batch",
            "16",
            "--env-steps",
            "50",
            "--vec-n",
            "8",
            "--vec-steps",
            "5",
            "--policy-calls",
            "2",
            "--out",
            str(out),
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    # The counts given on the command line hold under --quick; the others take its values.
    settings = data["settings"]
    assert (settings["env_steps"], settings["vec_steps"], settings["policy_calls"]) == (50, 5, 2)
    assert (settings["repeat"], settings["acrobot_steps"], settings["numpy_ticks"]) == (1, 3000, 50)
    acro = data["acrobot_steps_per_s"]
    assert acro > 0
    paths = {row["path"] for row in data["rows"] if row["figure"] == "batch"}
    assert paths == {"numpy", "fast scalar serial", "fast scalar prange", "fast lanes serial",
                     "fast lanes prange (default)"}  # fmt: skip
    # The batches of a v2 scenario (the whole drive chain) beside paper's, on both kernels.
    v2 = {
        row["path"]
        for row in data["rows"]
        if row.get("scenario") == "tri_loe_v2" and row["figure"] == "batch"
    }
    assert v2 == {"numpy", "fast scalar prange", "fast lanes prange (default)"}
    # The batched envs in env steps: the lane kernel alone on the training's mix and on the v2
    # scenario (their ceiling), the training's scenario mix (fused, with its compiled call's
    # share timed apart, and one scenario at a time),
    # one SB3 VecEnv per infos option and the gymnasium vector env, N = --vec-n.
    vec = [row for row in data["rows"] if row["unit"] == "env steps/s"]
    assert sorted(row["path"] for row in vec) == [
        "ContourTrackingSB3VecEnv", "ContourTrackingSB3VecEnv", "ContourTrackingVectorEnv",
        "FastBatchSim.advance_sums", "FastBatchSim.advance_sums", "ScenarioMixVecEnv",
        "ScenarioMixVecEnv compiled call", "ScenarioMixVecEnv(fused=False)",
        "ScenarioMixVecEnv(fused_threads=2)", "ScenarioMixVecEnv(fused_threads=2) compiled call",
        "ScenarioMixVecEnv, settled", "ScenarioMixVecEnv, settled compiled call",
    ]  # fmt: skip
    # The compiled call's rate is of the same steps' time inside it: never below the whole's.
    rate = {row["path"]: row["rate"] for row in vec}
    for path in ("ScenarioMixVecEnv", "ScenarioMixVecEnv(fused_threads=2)",
                 "ScenarioMixVecEnv, settled"):  # fmt: skip
        assert rate[f"{path} compiled call"] >= rate[path]
    # The settled mix ran --vec-settle steps (--quick's 200) first, and counts its cohorts: at
    # least one per scenario (8 envs over the 8 train scenarios: exactly one each).
    settled = [row for row in vec if row["path"].startswith("ScenarioMixVecEnv, settled")]
    assert settings["vec_settle"] == 200
    assert all(row["cohorts"] == 8 for row in settled)
    assert settled[0]["figure"] == "SB3 VecEnv, v2 train mix, after 200 steps (8 cohorts)"
    assert all(row["n"] == 8 for row in vec)
    # The shipped agent's policy row by row, as the leaderboard runs it, three ways.
    policy = [row for row in data["rows"] if row["unit"] == "rows/s"]
    assert sorted(row["path"] for row in policy) == [
        "RowwisePredictor (default: BLAS path)", "RowwisePredictor(blas=False)",
        "RowwisePredictor(direct=False)",
    ]  # fmt: skip
    assert all(row["n"] == 50 and row["scenario"] == "ppo_history_sq2g_v2" for row in policy)
    # Each ratio is to the mean of the Acrobot-v1 rates timed just before and after its group
    # of figures: the first row is that anchor's first rate, and every row's anchor is the
    # mean of two neighbours among the rates, in the order the groups ran.
    rates = data["acrobot_rates"]
    assert rates[0] == acro == data["rows"][0]["rate"] == data["rows"][0]["acrobot"]
    means = [(a + b) / 2 for a, b in zip(rates[:-1], rates[1:], strict=True)]
    anchors = [row["acrobot"] for row in data["rows"][1:]]
    assert all(a in means for a in anchors) and anchors == sorted(anchors, key=means.index)
    assert len(set(anchors)) == len(means) >= 12  # one anchor per group, each group its own
    for row in data["rows"]:
        assert row["rate"] > 0
        assert abs(row["x_acrobot"] - row["rate"] / row["acrobot"]) <= 1e-9 * row["x_acrobot"]
    # No N = 1024 batch and no 64-env mix in this run: those targets are not reported.
    assert set(data["targets"]) == {"single_episode_x_acrobot", "env_step_x_acrobot"}
    assert "wrote" in r.stdout


@pytest.mark.parametrize(
    "flag", ["--repeat", "--env-steps", "--vec-steps", "--vec-settle", "--acrobot-steps"]
)
def test_a_count_below_one_is_refused_in_one_line(tmp_path, flag):
    r = subprocess.run(
        [sys.executable, str(ROOT / "eval" / "benchmark.py"), "--quick", flag, "0",
         "--out", str(tmp_path / "b.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].endswith(f"{flag} must be an integer >= 1, got 0")
    assert not (tmp_path / "b.json").exists()


def test_block_sweep_without_a_v2_scenario_is_refused_before_any_timing(capsys):
    """``--block-sweep --v2-scenario none`` ran the whole benchmark and then skipped the sweep
    with a note; it is one line before anything is timed."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("benchmark", ROOT / "eval" / "benchmark.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    for argv in (["--block-sweep"], ["--block-sweep", "8"]):
        with pytest.raises(SystemExit) as exc:
            bench._parse(["--quick", "--v2-scenario", "none", *argv])
        assert exc.value.code == 2
        last = capsys.readouterr().err.splitlines()[-1]
        assert last.split(": error: ", 1)[1] == (
            "--block-sweep times the --v2-scenario's blocks, and --v2-scenario is none; give a "
            "v2 scenario (default tri_loe_v2) or drop --block-sweep"
        )
    assert bench._parse(["--quick", "--block-sweep", "8"]).block_sweep == [8]


def test_block_sweep_times_one_block_at_most_and_its_whole_call(capsys, monkeypatch):
    """A size above the lane kernel's block would time several blocks as one: refused in one
    line that names the block. The default sizes stop at the block, and each size gives the
    marginal tick and the whole call of 5 ticks (the fixed cost the marginal tick hides)."""
    import importlib.util

    from contour_env.engine import lanes

    spec = importlib.util.spec_from_file_location("benchmark", ROOT / "eval" / "benchmark.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    with pytest.raises(SystemExit) as exc:
        bench._parse(["--quick", "--block-sweep", "8", str(lanes.BLOCK + 1)])
    assert exc.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].split(": error: ", 1)[1] == (
        f"--block-sweep sizes must be within [1, {lanes.BLOCK}] (one block), got {lanes.BLOCK + 1}"
    )
    sizes = bench._parse(["--quick", "--block-sweep"]).block_sweep
    assert sizes and max(sizes) == lanes.BLOCK and all(1 <= b <= lanes.BLOCK for b in sizes)
    # Each size is one block: the simulator's kernel call runs the B episodes as one.
    from contour_env.engine import compiled

    seen = []
    real = compiled.lane_block
    monkeypatch.setattr(compiled, "lane_block", lambda n, p: seen.append(real(n, p)) or real(n, p))
    sc, make = bench._sim_parts("tri_loe_v2")
    rows = bench.bench_blocks(sc, make, [3], 1)
    assert [(r["figure"], r["n"], r["unit"]) for r in rows] == [
        ("lane kernel, one block, marginal tick", 3, "episode-ticks/s"),
        ("lane kernel, one block, a call of 5 ticks", 3, "env steps/s"),
    ]
    assert all(math.isfinite(r["rate"]) and r["rate"] > 0 for r in rows)
    assert seen and all(b >= 3 for b in seen)
