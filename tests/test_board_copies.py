"""The committed leaderboard copies (docs/data/leaderboard_v<N>.json) agree with their own
per-seed scores: every headline ratio, interval and per-scenario mean the docs' tables show is
what the statistics give from the ``raw`` scores the copy keeps (to 1e-12: the v2 copy was made
with numpy's AVX-512 kernels off, whose log and exp round a few results differently)."""

import json
from pathlib import Path

import numpy as np
import pytest

from contour_env.bench.stats import bootstrap_ci, relative_ci

ROOT = Path(__file__).resolve().parents[1]
COPIES = sorted((ROOT / "docs" / "data").glob("leaderboard_v*.json"))


@pytest.fixture(scope="module", params=[p.name for p in COPIES])
def copy(request):
    return json.loads((ROOT / "docs" / "data" / request.param).read_text())


def test_every_copy_keeps_its_per_seed_scores(copy):
    raw = copy["raw"]
    rows = copy["summary"]["per_scenario"]
    assert {r["method"] for r in rows} == set(raw)
    for r in rows:
        x = raw[r["method"]][r["scenario"]]
        assert len(x["contour_rms"]) == len(x["chattering"]) == r["n_seeds"]
        assert float(np.mean(x["contour_rms"])) == pytest.approx(r["contour_rms"], rel=1e-12)
        if r.get("contour_rms_lo") is not None:
            assert bootstrap_ci(np.asarray(x["contour_rms"])) == pytest.approx(
                (r["contour_rms_lo"], r["contour_rms_hi"]), rel=1e-12
            )


def test_the_headline_and_its_intervals_recompute_from_the_copy(copy):
    raw = copy["raw"]
    rows = copy["summary"]["per_scenario"]
    splits = {r["scenario"]: r["split"] for r in rows}
    groups = {"all": list(dict.fromkeys(r["scenario"] for r in rows))}
    for sp in ("train", "validation", "test"):
        groups[sp] = [n for n in groups["all"] if splits[n] == sp]
    bases = {m["name"]: m.get("base") for m in copy["provenance"]["methods"]}
    checked = 0
    for a in copy["summary"]["aggregate"]:
        names, ref = groups[a["group"]], a["reference"]
        for key, score in (("rel_contour", "contour_rms"), ("rel_chattering", "chattering")):
            got = relative_ci(
                [np.asarray(raw[a["method"]][n][score]) for n in names],
                [np.asarray(raw[ref][n][score]) for n in names],
            )
            want = (a[key], a[f"{key}_lo"], a[f"{key}_hi"])
            assert got == pytest.approx(want, rel=1e-12), (a["method"], a["group"], key)
            checked += 1
        base = bases.get(a["method"])
        if a.get("vs_base") is not None:
            got = relative_ci(
                [np.asarray(raw[a["method"]][n]["contour_rms"]) for n in names],
                [np.asarray(raw[base][n]["contour_rms"]) for n in names],
            )
            want = (a["vs_base"], a["vs_base_lo"], a["vs_base_hi"])
            assert got == pytest.approx(want, rel=1e-12), (a["method"], a["group"])
    assert checked >= 2 * 4 * 9
