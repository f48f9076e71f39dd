"""The two contour errors side by side: the exact distance the scores use, and the paper's eq. 40.

Every score of this benchmark takes the exact contour error, the signed shortest distance from
the tip to the whole contour. The paper measures eq. 40, ``n . (P - Pd)``: the distance from the
tip to the line of the reference point's active edge (``n`` its normal), exact only while the
tip is beside that edge; the controllers' eq. 43 is its first-order form in joint space. The
two part at corners, on curves and wherever the tip lags along the contour. NOTES.md item 10
asks for both where they differ; this module measures them for the suite's classical methods
(the paper's gains and the suite's tuned laws) on every scenario of a suite, from the same
episodes (``eps`` and ``eps_est`` of a recorded run), and :func:`main` writes them to a JSON
file that ``eval/results.py`` turns into docs/model.md's table::

    python -m contour_env.bench.contour_estimate --out docs/data/contour_estimate_v2.json --force
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from contour_env.bench.runtime import Progress
from contour_env.learn.atomic import out_file_check, write_atomic

__all__ = ["estimate_rows", "main"]

SEEDS = 10
#: At most this many episodes per scenario and method: each is recorded whole.
MAX_SEEDS = 200


def estimate_rows(
    suite: int | str = 2,
    seeds: int = SEEDS,
    first_seed: int = 0,
    scenarios: Sequence[str] | None = None,
    methods: Sequence[str] | None = None,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Per (scenario, method): the contour RMS of the exact error and of eq. 40 [m], each the
    mean over ``seeds`` episodes (one for a deterministic scenario) from ``first_seed``, and
    their ratio (eq. 40 over exact). ``scenarios`` (default: the whole suite, in its order)
    and ``methods`` (default: the suite's classical methods) pick a part."""
    from contour_env.bench.leaderboard import _run_classical, classical_methods
    from contour_env.model.scenarios import get_suite

    chosen = get_suite(suite)
    pool = classical_methods(chosen.version)
    if methods is not None:
        known = {m.name: m for m in pool}
        for name in methods:
            if name not in known:
                raise ValueError(
                    f"method {name!r} is not a classical method of suite v{chosen.version}; "
                    f"expected one of {', '.join(known)}"
                )
        pool = [known[n] for n in methods]
    names = list(chosen.scenarios) if scenarios is None else list(scenarios)
    for n in names:
        if n not in chosen.scenarios:
            raise ValueError(f"scenario {n!r} is not in suite v{chosen.version}")
    engine = "v0.1" if chosen.version == 1 else "auto"  # the suite's board's (v1: release 0.1)
    rows = []
    bar = Progress(len(names) * len(pool), "contour_estimate: runs", enabled=progress).start()
    try:
        for n in names:
            sc = chosen.scenarios[n]
            det = bool(chosen.deterministic.get(n, False))
            ids = [first_seed] if det else list(range(first_seed, first_seed + seeds))
            for m in pool:
                res = _run_classical(m, sc, ids, record=True, engine=engine)
                tr = res.trajectories
                exact = np.sqrt(np.mean(tr["eps"] ** 2, axis=1))
                eq40 = np.sqrt(np.mean(tr["eps_est"] ** 2, axis=1))
                rows.append(
                    {
                        "scenario": n,
                        "split": chosen.splits[n],
                        "method": m.name,
                        "seeds": len(ids),
                        "exact_rms_m": float(np.mean(exact)),
                        "eq40_rms_m": float(np.mean(eq40)),
                        "ratio": float(np.mean(eq40) / np.mean(exact)),
                        "score_rms_m": float(np.mean(res.metrics["contour_rms"])),
                    }
                )
                bar.advance()
    finally:
        bar.stop()
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m contour_env.bench.contour_estimate",
        description="The exact contour error (the scores') beside the paper's eq. 40 (the "
        "distance to the active edge's line), for the suite's classical methods on every "
        "scenario.",
    )
    ap.add_argument("--suite", default="v2", help="suite version (default v2)")
    ap.add_argument(
        "--seeds", type=int, default=SEEDS, help=f"episodes per scenario (default {SEEDS})"
    )
    ap.add_argument("--out", help="also write the rows as JSON to this file")
    ap.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else None
    try:
        from contour_env.model.scenarios import get_suite

        suite = get_suite(args.suite)
        if not 1 <= args.seeds <= MAX_SEEDS:
            raise ValueError(
                f"--seeds must be in 1..{MAX_SEEDS} (every episode is recorded), got {args.seeds}"
            )
        if out is not None:
            out_file_check(args.out, args.force)
        rows = estimate_rows(suite.version, args.seeds, progress=True)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    _print(rows)
    if out is not None:
        doc = {
            "suite": {"version": suite.version, "hash": suite.hash},
            "seeds": args.seeds,
            "first_seed": 0,
            "command": _command(args, suite.version),
            "rows": rows,
        }
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, json.dumps(doc, indent=1) + "\n")
    return 0


def _print(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    t = Table(
        title=escape(
            "contour RMS [mm]: exact (the scores') / eq. 40 (the paper's), mean over seeds"
        )
    )
    for col in ("scenario", "split", "method", "exact", "eq. 40", "eq. 40 / exact"):
        t.add_column(col, justify="left" if col in ("scenario", "split", "method") else "right")
    for r in rows:
        t.add_row(
            r["scenario"],
            r["split"],
            r["method"],
            f"{1e3 * r['exact_rms_m']:.3f}",
            f"{1e3 * r['eq40_rms_m']:.3f}",
            f"{r['ratio']:.3f}",
        )
    Console(width=120).print(t)


def _command(args: argparse.Namespace, version: int) -> str:
    """The command line that makes the --out file again."""
    parts = ["python -m contour_env.bench.contour_estimate"]
    if version != 2:
        parts.append(f"--suite v{version}")
    if args.seeds != SEEDS:
        parts.append(f"--seeds {args.seeds}")
    parts.append(f"--out {args.out} --force")
    return " ".join(parts)


if __name__ == "__main__":
    raise SystemExit(main())
