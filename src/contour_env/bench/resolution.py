"""Can the suite's seeds resolve its scenarios? The check of issue 14, item 5.

For every scenario of a suite (the default one unless told), score ``CCCANTSMC-tuned`` and
``CCCANTSMC`` on the seeds the suite gives the scenario and report the paired 95 % bootstrap
interval of the ratio of their contour RMS (the leaderboard's ``relative_ci``). The rule: the
interval lies within +-5 % of the ratio (:func:`~contour_env.bench.stats.interval_within`). A
deterministic scenario is scored once and reported as deterministic: it has no interval and
nothing for seeds to resolve.

    python -m contour_env.bench.resolution [--suite v1|v2] [--split test] [--scenarios a,b]
                                           [--seeds N]

prints the table and exits 1 when a scenario breaks the rule.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from contour_env.bench.leaderboard import (
    classical_methods,
    evaluate,
    is_deterministic,
    seeds_per_scenario,
)
from contour_env.bench.stats import REFERENCE, RESOLUTION_TOL, interval_within, relative_ci
from contour_env.model.scenarios import Scenario, get_scenario, get_suite

__all__ = ["seed_resolution", "main"]

METHOD = "CCCANTSMC-tuned"


def _suite_scenarios(split: str | None, suite: int | str | None = None) -> list[Scenario]:
    """The scenarios of suite ``suite`` (None: the default) of ``split`` (None, "all": all)."""
    suite = get_suite(suite)
    return [
        sc
        for n, sc in suite.scenarios.items()
        if split in (None, "all") or suite.splits.get(n) == split
    ]


def seed_resolution(
    scenarios: Sequence[str | Scenario] | None = None,
    method: str = METHOD,
    reference: str = REFERENCE,
    n_seeds: int | None = None,
    first_seed: int = 0,
    tol: float = RESOLUTION_TOL,
    split: str | None = None,
    suite: int | str | None = None,
    workers: int = 1,
    engine: str = "auto",
    progress: bool = False,
) -> list[dict]:
    """Per scenario: ``method`` over ``reference`` (contour RMS, seeds paired) with its 95 %
    interval at the suite's seed count (or ``n_seeds``), and whether it meets the +-``tol``
    rule.

    ``scenarios``: names or :class:`Scenario` objects (default: every scenario of the suite
    ``suite``, None: the default one, or of its ``split``); ``method`` and ``reference`` are
    that suite's classical methods (its own ``CCCANTSMC-tuned``). Rows: ``scenario``, ``n_seeds``,
    ``deterministic``, ``ratio``, ``lo``, ``hi`` (None when deterministic), ``half_width``
    (the larger relative distance of an end of the interval from the ratio) and ``ok``
    (None when deterministic).
    """
    if scenarios is None:
        scs = _suite_scenarios(split, suite)
    else:
        scs = [get_scenario(s, suite=suite) for s in scenarios]
    pool = {m.name: m for m in classical_methods(suite)}
    missing = [n for n in (method, reference) if n not in pool]
    if missing:
        raise ValueError(f"method {missing[0]!r} is not available; valid: {', '.join(pool)}")
    methods = [pool[reference], pool[method]]
    seeds = seeds_per_scenario(scs, n_seeds, first_seed)
    scores, _ = evaluate(methods, scs, seeds, workers=workers, progress=progress, engine=engine)
    rows = []
    for sc in scs:
        det = is_deterministic(sc)
        x = scores[method][sc.name]["contour_rms"]
        r = scores[reference][sc.name]["contour_rms"]
        ratio, lo, hi = relative_ci([x], [r])
        row = {
            "scenario": sc.name,
            "n_seeds": len(seeds[sc.name]),
            "deterministic": det,
            "ratio": ratio,
            "lo": None if det else lo,
            "hi": None if det else hi,
            "half_width": None if det else max(hi / ratio - 1.0, 1.0 - lo / ratio),
            "ok": None if det else interval_within(ratio, lo, hi, tol),
        }
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m contour_env.bench.resolution",
        description="Check that the default suite's seed counts resolve every scenario: the "
        f"paired 95 %% interval of {METHOD} over {REFERENCE} within +-5 %% of the ratio.",
    )
    ap.add_argument("--suite", default=None, help="suite version, v1 or v2 (default: v2)")
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: all)")
    ap.add_argument("--split", default="all", choices=["all", "train", "validation", "test"])
    ap.add_argument("--seeds", type=int, help="seeds per scenario (default: the suite's)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    args = ap.parse_args(argv)
    try:
        if args.seeds is not None and args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        names = None if args.scenarios is None else [s.strip() for s in args.scenarios.split(",")]
        rows = seed_resolution(
            names,
            n_seeds=args.seeds,
            split=args.split,
            suite=args.suite,
            workers=args.workers,
            progress=True,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{METHOD} / {REFERENCE}, contour RMS, paired 95 % CI")
    for col in ("scenario", "seeds", "ratio", "95 % CI", "half width", "within +-5 %"):
        t.add_column(col, justify="left" if col == "scenario" else "right")
    for r in rows:
        if r["deterministic"]:
            t.add_row(r["scenario"], "1", f"{r['ratio']:.3f}", "deterministic", "-", "-")
            continue
        t.add_row(
            r["scenario"],
            str(r["n_seeds"]),
            f"{r['ratio']:.3f}",
            f"[{r['lo']:.3f}, {r['hi']:.3f}]",
            f"{100 * r['half_width']:.1f} %",
            "yes" if r["ok"] else "NO",
        )
    Console(width=120).print(t)
    return 0 if all(r["ok"] is not False for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
