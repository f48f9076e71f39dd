"""The exact contour error beside the paper's eq. 40 (contour_env.bench.contour_estimate)."""

import json

import numpy as np
import pytest

from contour_env.bench.contour_estimate import estimate_rows, main
from contour_env.bench.leaderboard import _run_classical, classical_methods


def test_rows_are_the_scores_error_and_eq40_of_the_same_episodes():
    rows = estimate_rows(2, seeds=2, scenarios=["paper", "tri_nominal_v2"],
                         methods=["PID", "CCCANTSMC-tuned"])  # fmt: skip
    assert [(r["scenario"], r["method"], r["seeds"]) for r in rows] == [
        ("paper", "PID", 1),  # deterministic: one episode
        ("paper", "CCCANTSMC-tuned", 1),
        ("tri_nominal_v2", "PID", 2),
        ("tri_nominal_v2", "CCCANTSMC-tuned", 2),
    ]
    for r in rows:  # the exact error is the one the leaderboard scores
        assert r["exact_rms_m"] == pytest.approx(r["score_rms_m"], rel=1e-12)
        assert r["ratio"] == pytest.approx(r["eq40_rms_m"] / r["exact_rms_m"], rel=1e-12)
    # PID on the paper triangle keeps the tip beside its edge: the two agree; the tuned law's
    # cross-coupling drives eq. 43 (and with it eq. 40) well below the exact error.
    assert rows[0]["ratio"] == pytest.approx(1.0, abs=1e-3)
    assert rows[3]["ratio"] < 0.9


def test_eq40_is_the_distance_to_the_active_edges_line():
    """Recomputed by hand from the recorded tip and reference point: n . (P - Pd), with n the
    left unit normal of the reference's direction of travel (the paper's edges, 1 s each),
    sign included."""
    from contour_env.model.scenarios import get_scenario

    sc = get_scenario("paper")
    pid = next(m for m in classical_methods(2) if m.name == "PID")
    tr = _run_classical(pid, sc, [0], record=True).trajectories
    p, pd, t = tr["p"][0], tr["pd"][0], tr["t"]
    corners = np.array([[0.3, 0.1], [0.1, 0.3], [0.1, 0.1], [0.3, 0.1]])
    edge = np.minimum((t // 1.0).astype(int), 2)
    d = corners[edge + 1] - corners[edge]
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1, keepdims=True)
    eq40 = np.sum(n * (p - pd), axis=1)
    inside = np.abs(t - np.round(t)) > 2e-3  # away from the switch of edge at 1 s and 2 s
    np.testing.assert_allclose(eq40[inside], tr["eps_est"][0][inside], atol=1e-12)
    assert np.abs(eq40[inside]).max() > 1e-3  # not a trivially zero comparison
    rms = estimate_rows(2, scenarios=["paper"], methods=["PID"])[0]["eq40_rms_m"]
    assert rms == pytest.approx(np.sqrt(np.mean(tr["eps_est"][0] ** 2)), rel=1e-12)


@pytest.mark.parametrize(
    ("kw", "line"),
    [
        ({"methods": ["SAC"]}, "method 'SAC' is not a classical method of suite v2; expected"),
        ({"scenarios": ["nope"]}, "scenario 'nope' is not in suite v2"),
    ],
)
def test_a_bad_selection_is_one_line(kw, line):
    with pytest.raises(ValueError, match=f"^{line}"):
        estimate_rows(2, **kw)


def test_cli_writes_its_json_and_keeps_an_earlier_file(tmp_path, capsys):
    out = tmp_path / "est.json"
    assert main(["--seeds", "1", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["suite"]["version"] == 2 and doc["seeds"] == 1
    assert (
        doc["command"]
        == f"python -m contour_env.bench.contour_estimate --seeds 1 --out {out} --force"
    )
    assert len({r["scenario"] for r in doc["rows"]}) == 23 and len(doc["rows"]) == 23 * 6
    before = out.read_text()
    capsys.readouterr()
    assert main(["--seeds", "1", "--out", str(out)]) == 2
    assert (
        capsys.readouterr().err == f"error: --out {str(out)!r} exists; give --force to replace it\n"
    )
    assert out.read_text() == before
    assert main(["--seeds", "0"]) == 2
    assert capsys.readouterr().err.startswith("error: --seeds must be in 1..")
    assert main(["--seeds", "201"]) == 2
    assert "(every episode is recorded), got 201" in capsys.readouterr().err
    assert main(["--out", str(tmp_path)]) == 2  # a folder: said so, not "give --force"
    assert (
        capsys.readouterr().err
        == f"error: --out {tmp_path}: {tmp_path} is a folder; expected a file\n"
    )
    assert main(["--suite", "v9"]) == 2
    assert capsys.readouterr().err.startswith("error: unknown suite version 'v9'")
