"""The leaderboard's statistics: bootstrap intervals over seeds, paired ratios to a reference,
and the per-scenario and aggregate summary of a run (``summarize_results``).

Per scenario and method, each score is the mean over seeds with a 95 % percentile bootstrap
interval (resampling seeds, 2000 resamples, fixed generator). Aggregates (per split and over the
whole selection) are the mean over scenarios of the per-scenario means; their interval resamples
the seeds of every scenario jointly: one resample of the seed indices for every scenario with
as many seeds (the board scores each on seeds first_seed, first_seed + 1, ...), since seed k
draws the same world in every scenario (the same mismatch, noise, fault draws), and the
scenarios' scores are correlated through it. The interval is seed noise only: the scenarios are
the suite's, not resampled. Scenarios with different seed counts (a scenario file's own
``seeds``) are resampled apart, though their seeds overlap (0..n-1 is a prefix of 0..m-1); a
random scenario on one seed adds no variance to an aggregate that also holds others.

The headline is relative: the geometric mean over scenarios of a method's contour RMS divided
by the reference's (CCCANTSMC with the paper's gains), seeds paired. Beside it, on the same
scale: chattering relative to the reference, the saturation share (the fraction of ticks at the
torque limit, where the engine reports it), and whether the method dominates the reference on
(contour RMS, chattering).

Undefined values: a reference that diverged (inf) or gave no score (NaN) in a scenario makes
every method's ratio to it NaN in every group holding that scenario (a ratio of 0 would read
as perfect); a NaN mean ranks last (as inf does) and counts as harm against its base, since
it cannot be shown within 5 % of it.

A deterministic scenario (its episodes do not depend on the seed) is scored on one seed: its
rows carry ``deterministic: True`` and no interval (None), rather than a zero-width one. A random
scenario scored on one seed (``--seeds 1``) gets no interval either (``one_seed: True``), and an
aggregate none when every scenario in it has one episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from contour_env.model.metrics import METRIC_NAMES

__all__ = [
    "N_BOOT",
    "HARM_THRESHOLD",
    "REFERENCE",
    "SCORES",
    "bootstrap_ci",
    "aggregate_ci",
    "relative_ci",
    "dominance",
    "interval_within",
    "by_relative_contour",
    "summarize_results",
]

N_BOOT = 2000
HARM_THRESHOLD = 0.05
#: Relative scores are ratios to this method's contour RMS, scenario by scenario.
REFERENCE = "CCCANTSMC"

#: Scores reported per method and scenario (``residual_share`` only for residual agents,
#: ``saturation_share`` where the engine accumulates it; NaN otherwise).
SCORES = (*METRIC_NAMES, "saturation_share", "residual_share")
#: The paired interval of a ratio must lie within this relative distance of the ratio
#: (issue 14 item 5: CCCANTSMC-tuned over CCCANTSMC at the suite's seed count).
RESOLUTION_TOL = 0.05


@lru_cache(maxsize=64)
def _resamples(seed: int, n_boot: int, sizes: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """The bootstrap's resampled seed indices for scenarios of ``sizes`` seeds: one
    ``(n_boot, size)`` array per distinct size, drawn in turn from ``default_rng(seed)`` in the
    order the sizes first appear, and the same array for every scenario of that size (its
    seeds are the same seeds, resampled together: seed k is one draw of the world in every
    scenario). A run asks for the same ones hundreds of times (every score of every method of
    a scenario resamples its seeds alike), so they are cached (read-only)."""
    rng = np.random.default_rng(seed)
    drawn: dict[int, np.ndarray] = {}
    for n in sizes:
        if n not in drawn:
            drawn[n] = rng.integers(0, n, size=(n_boot, n))
            drawn[n].flags.writeable = False
    return tuple(drawn[n] for n in sizes)


def _percentiles(boots: np.ndarray) -> np.ndarray:
    """The 2.5 and 97.5 percentiles of the bootstrap means. A diverged episode (inf) makes
    them inf or nan without numpy's "invalid value" warning: the board names such scenarios
    in its own warning lines (``nonfinite_lines``)."""
    with np.errstate(invalid="ignore"):
        return np.percentile(boots, [2.5, 97.5])


def bootstrap_ci(x: np.ndarray, n_boot: int = N_BOOT, seed: int = 0) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean of ``x`` (over seeds)."""
    x = np.asarray(x, dtype=float)
    if x.size == 0 or np.all(np.isnan(x)):
        return (float("nan"), float("nan"))
    (idx,) = _resamples(seed, n_boot, (x.size,))
    means = np.mean(x[idx], axis=1)
    lo, hi = _percentiles(means)
    return float(lo), float(hi)


def aggregate_ci(per_scenario: list[np.ndarray], n_boot: int = N_BOOT, seed: int = 0):
    """Mean over scenarios of per-scenario means, with the seeds resampled jointly: the same
    resampled seed indices in every scenario with as many seeds (element k of each array is
    seed k's episode)."""
    boots = np.zeros(n_boot)
    for x, idx in zip(
        per_scenario, _resamples(seed, n_boot, tuple(x.size for x in per_scenario)), strict=True
    ):
        boots += np.mean(x[idx], axis=1)
    boots /= len(per_scenario)
    mean = float(np.mean([np.mean(x) for x in per_scenario]))
    lo, hi = _percentiles(boots)
    return mean, float(lo), float(hi)


def relative_ci(xs: list[np.ndarray], refs: list[np.ndarray], n_boot: int = N_BOOT, seed: int = 0):
    """Geometric mean over scenarios of mean(method) / mean(reference), with the seeds
    (paired: the same seed is the same episode for both) resampled jointly across the
    scenarios, as in :func:`aggregate_ci`."""
    xs = [np.asarray(x, dtype=float) for x in xs]
    refs = [np.asarray(r, dtype=float) for r in refs]
    if not xs or len(xs) != len(refs):
        raise ValueError(
            f"relative_ci needs one reference per scenario and at least one scenario, got "
            f"{len(xs)} and {len(refs)}"
        )
    logs = np.zeros(n_boot)
    point = 0.0
    for x, r in zip(xs, refs, strict=True):
        if x.shape != r.shape:
            raise ValueError(
                f"relative_ci pairs seeds: got {x.size} scores against {r.size} reference ones"
            )
    if not all(np.isfinite(np.mean(r)) and np.mean(r) > 0 for r in refs):
        # A diverged (inf), missing (NaN) or zero reference: a ratio to it says nothing
        # (x / inf = 0 read as a perfect score), so the ratio is undefined, not 0.
        return float("nan"), float("nan"), float("nan")
    with np.errstate(divide="ignore", invalid="ignore"):
        sizes = tuple(x.size for x in xs)
        for x, r, idx in zip(xs, refs, _resamples(seed, n_boot, sizes), strict=True):
            logs += np.log(np.mean(x[idx], axis=1) / np.mean(r[idx], axis=1))
            point += np.log(np.mean(x) / np.mean(r))
        n = len(xs)
        lo, hi = np.exp(_percentiles(logs / n))
    return float(np.exp(point / n)), float(lo), float(hi)


def dominance(rel_contour: float, rel_chattering: float) -> bool:
    """Pareto dominance over the reference on (contour RMS, chattering), from the ratios to it:
    no worse on both (ratio <= 1) and better on one (< 1)."""
    return bool(
        rel_contour <= 1.0 and rel_chattering <= 1.0 and (rel_contour < 1.0 or rel_chattering < 1.0)
    )


def by_relative_contour(row: dict) -> tuple[bool, float]:
    """Sort key of aggregate rows: by relative contour RMS, an undefined ratio (NaN, or None as
    JSON writes it) last."""
    x = row.get("rel_contour")
    undefined = x is None or x != x
    return undefined, 0.0 if undefined else x


def interval_within(ratio: float, lo: float, hi: float, tol: float = RESOLUTION_TOL) -> bool:
    """True when the interval [lo, hi] lies within ``ratio * (1 -+ tol)``: the seeds resolve
    the ratio to +-tol (the rule of issue 14 item 5, with tol = 5 %)."""
    return bool(ratio * (1.0 - tol) <= lo and hi <= ratio * (1.0 + tol))


def _score_cells(row: dict, s: dict, deterministic: bool) -> None:
    """Fill ``row`` with each score's mean over seeds and its bootstrap interval (None where the
    score is absent or all NaN; no interval for a deterministic scenario)."""
    for k in SCORES:
        x = s.get(k)
        if x is None or np.all(np.isnan(x)):
            row[k] = row[f"{k}_lo"] = row[f"{k}_hi"] = None
            continue
        lo, hi = (None, None) if deterministic or len(x) < 2 else bootstrap_ci(x)
        row[k], row[f"{k}_lo"], row[f"{k}_hi"] = float(np.mean(x)), lo, hi


def _scenario_rows(
    scores: dict, methods: Sequence, sname: str, splits: dict[str, str], deterministic: bool
) -> list[dict]:
    """One row per method on scenario ``sname``: rank by mean contour RMS, the scores with
    their intervals and, for a method with a scored base, the do-no-harm check."""
    means = {m.name: float(np.mean(scores[m.name][sname]["contour_rms"])) for m in methods}
    # NaN (a score the method did not produce) ranks last, as inf (a diverged run) does.
    order = sorted(means, key=lambda k: np.inf if np.isnan(means[k]) else means[k])
    ranks = {name: order.index(name) + 1 for name in means}
    rows = []
    for m in methods:
        s = scores[m.name][sname]
        row = {
            "method": m.name,
            "scenario": sname,
            "split": splits.get(sname, "custom"),
            "rank": ranks[m.name],
            "n_seeds": int(len(s["contour_rms"])),
            "deterministic": deterministic,
        }
        if not deterministic and row["n_seeds"] < 2:
            row["one_seed"] = True  # a random scenario on one episode: no interval
        _score_cells(row, s, deterministic)
        if m.base is not None and m.base in means:
            # Not shown to be within 5 % of its base: a NaN on either side counts as harm.
            worse = not means[m.name] <= (1 + HARM_THRESHOLD) * means[m.base]
            row["harm"] = bool(worse)
            # The ratio the check reads, with its paired bootstrap interval: how far the
            # seeds at hand can tell the agent from its base on this scenario.
            row["vs_base"], row["vs_base_lo"], row["vs_base_hi"] = relative_ci(
                [s["contour_rms"]], [scores[m.base][sname]["contour_rms"]]
            )
            if deterministic or row["n_seeds"] < 2:
                row["vs_base_lo"] = row["vs_base_hi"] = None
        rows.append(row)
    return rows


def _groups(scenario_names: Sequence[str], splits: dict[str, str]) -> dict[str, list[str]]:
    """The aggregate groups: "all", and each split that holds some but not all scenarios."""
    groups = {"all": list(scenario_names)}
    for sp in ("train", "validation", "test", "custom"):
        names = [n for n in scenario_names if splits.get(n, "custom") == sp]
        if names and len(names) < len(scenario_names):
            groups[sp] = names
    return groups


def _aggregate_row(
    scores: dict,
    m,
    gname: str,
    names: list[str],
    ref: str,
    per_scenario: list[dict],
    deterministic: set[str],
) -> dict:
    """Method ``m`` over the scenarios ``names`` of group ``gname``: ratios to ``ref``,
    dominance, aggregate scores, mean rank, the scenarios where it does harm and, for an agent
    with a scored base, its contour RMS over the base's (``vs_base``: the same paired
    geometric mean as the headline's)."""
    row = {"method": m.name, "group": gname, "n_scenarios": len(names), "reference": ref}
    row["rel_contour"], row["rel_contour_lo"], row["rel_contour_hi"] = relative_ci(
        [scores[m.name][n]["contour_rms"] for n in names],
        [scores[ref][n]["contour_rms"] for n in names],
    )
    # Effort on the headline's scale: the same paired geometric mean, of chattering.
    row["rel_chattering"], row["rel_chattering_lo"], row["rel_chattering_hi"] = relative_ci(
        [scores[m.name][n]["chattering"] for n in names],
        [scores[ref][n]["chattering"] for n in names],
    )
    if m.name == ref:
        row["dominates_ref"] = row["dominates_ref_ci"] = None
    else:
        row["dominates_ref"] = dominance(row["rel_contour"], row["rel_chattering"])
        # ... and the seeds resolve it: both intervals below 1.
        row["dominates_ref_ci"] = bool(
            row["rel_contour_hi"] < 1.0 and row["rel_chattering_hi"] < 1.0
        )
    if m.base is not None and m.base in scores:
        # The agent over its own base on the same scale, seeds paired: how far it beats (or
        # trails) the law it adds to, with the interval the headline's ratio has.
        row["vs_base"], row["vs_base_lo"], row["vs_base_hi"] = relative_ci(
            [scores[m.name][n]["contour_rms"] for n in names],
            [scores[m.base][n]["contour_rms"] for n in names],
        )
    for k in SCORES:
        xs = [scores[m.name][n].get(k, np.full(1, np.nan)) for n in names]
        if all(np.all(np.isnan(x)) for x in xs):
            row[k] = row[f"{k}_lo"] = row[f"{k}_hi"] = None
            continue
        row[k], row[f"{k}_lo"], row[f"{k}_hi"] = aggregate_ci(xs)
    mine = [r for r in per_scenario if r["method"] == m.name and r["scenario"] in names]
    row["mean_rank"] = float(np.mean([r["rank"] for r in mine]))
    harms = [r["scenario"] for r in mine if r.get("harm")]
    row["harm_scenarios"] = harms if m.base is not None else None
    row["deterministic"] = all(n in deterministic for n in names)
    single = all(n in deterministic or len(scores[m.name][n]["contour_rms"]) < 2 for n in names)
    if single and not row["deterministic"]:
        row["one_seed"] = True
    if single:  # one episode per scenario: no interval to give
        for key in [k for k in row if k.endswith(("_lo", "_hi"))]:
            row[key] = None
        row["dominates_ref_ci"] = None
    return row


def summarize_results(
    scores: dict,
    methods: Sequence,
    scenario_names: Sequence[str],
    splits: dict[str, str],
    deterministic: Sequence[str] = (),
) -> dict:
    """Per-scenario and aggregate statistics, ranks, effort and the do-no-harm check.

    ``methods`` are the leaderboard's ``Method`` entries (their ``name`` and ``base`` are read).
    ``deterministic`` names the scenarios scored on one seed because their episodes do not
    depend on it: their per-scenario rows get no interval (None).
    """
    deterministic = set(deterministic)
    per_scenario = []
    for sname in scenario_names:
        per_scenario += _scenario_rows(scores, methods, sname, splits, sname in deterministic)
    ref = REFERENCE if any(m.name == REFERENCE for m in methods) else methods[0].name
    aggregate = [
        _aggregate_row(scores, m, gname, names, ref, per_scenario, deterministic)
        for gname, names in _groups(scenario_names, splits).items()
        for m in methods
    ]
    return {"per_scenario": per_scenario, "aggregate": aggregate}
