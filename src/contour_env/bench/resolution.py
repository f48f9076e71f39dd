"""Can the suite's seeds resolve its scenarios? The check of issue 14, item 5.

For every scenario of a suite (the default one unless told), score ``CCCANTSMC-tuned`` and
``CCCANTSMC`` on the seeds the suite gives the scenario and report the paired 95 % bootstrap
interval of the ratio of their contour RMS (the leaderboard's ``relative_ci``). The rule: the
interval lies within +-5 % of the ratio (:func:`~contour_env.bench.stats.interval_within`). A
deterministic scenario is scored once and reported as deterministic: it has no interval and
nothing for seeds to resolve.

    python -m contour_env.bench.resolution [--suite v1|v2] [--split test | --scenarios a,b |
                                           --scenario-file FILE.yaml ...] [--seeds N]
                                           [--method M] [--reference R] [--workers N]
                                           [--out FILE.json [--force]]

prints the table and exits 1 when a scenario breaks the rule (2 on a bad argument, before
anything runs). An interval needs two seeds at least (``--seeds 1`` is refused), each scenario
is checked once (a name given twice is refused), and ``--split`` picks among the suite's
scenarios, so it goes with neither ``--scenarios`` nor ``--scenario-file``. Beside each
interval it gives the seed count the rule would need if the interval shrinks as 1/sqrt(seeds)
(``seeds_needed``), and how much of the seed-to-seed spread of the ratio the episode's drawn
drive chain explains (``drive_r2``: the adjusted R^2 of a linear fit of each seed's influence
on the ratio, ``x_i / mean(x) - r_i / mean(r)``, on the drawn log torque limits, drive lag,
sensing delay and log encoder step). A high ``drive_r2`` says the spread is the suite's own
draws (each law's error depends on the drive it gets), not chaos, and more seeds are the only
cure. ``--out`` writes the rows as JSON (atomically), the source of the table in
docs/benchmark.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from contour_env.bench.leaderboard import (
    classical_methods,
    evaluate,
    is_deterministic,
    seeds_per_scenario,
)
from contour_env.bench.runtime import usable_cpus
from contour_env.bench.stats import REFERENCE, RESOLUTION_TOL, interval_within, relative_ci
from contour_env.learn.atomic import file_problem, write_atomic
from contour_env.model.scenarios import MAX_SEEDS, Scenario, get_scenario, get_suite, load_suite

__all__ = ["seed_resolution", "main"]

METHOD = "CCCANTSMC-tuned"


def seeds_needed(n_seeds: int, half_width: float, tol: float = RESOLUTION_TOL) -> int:
    """Seeds for a +-``tol`` interval, from one of relative half width ``half_width`` at
    ``n_seeds`` seeds, if the width falls as 1/sqrt(seeds) (at least ``n_seeds`` if it is
    already wide, at most what it is when already within)."""
    return max(1, math.ceil(n_seeds * (half_width / tol) ** 2))


def drive_features(sc: Scenario, seeds: Sequence[int]) -> np.ndarray:
    """(seeds, k) the drive chain each episode draws: log torque limit per joint, the drive
    lag, the sensing delay and the log encoder step (columns that do not vary are dropped)."""
    from contour_env.engine.numpy_sim import sample_episodes

    ep = sample_episodes(sc, seeds)
    n = len(seeds)

    def cols(x) -> np.ndarray:
        if x is None:
            return np.zeros((n, 0))
        a = np.asarray(x, dtype=float)
        return np.broadcast_to(a.reshape(-1, 1) if a.ndim == 1 else a, (n, 2))

    with np.errstate(divide="ignore"):
        parts = [
            np.log(cols(ep.actuator.torque_limit_nm)),
            cols(ep.actuator.time_constant_s),
            cols(ep.sensor.delay_ticks),
            np.log(cols(ep.sensor._qstep)),
        ]
    f = np.concatenate([p for p in parts if p.size], axis=1)
    f = f[:, np.all(np.isfinite(f), axis=0)]
    return f[:, np.ptp(f, axis=0) > 0]


def drive_r2(x: np.ndarray, r: np.ndarray, features: np.ndarray) -> float | None:
    """Adjusted R^2 of the linear fit of each seed's influence on mean(x) / mean(r) on
    ``features`` (None with fewer than two more seeds than features, no spread to explain, or
    no feature: a scenario whose drive chain is not drawn)."""
    x, r = np.asarray(x, dtype=float), np.asarray(r, dtype=float)
    y = x / x.mean() - r / r.mean()
    n = y.size
    a = np.column_stack([np.ones(n), features])
    if a.shape[1] == 1 or n < a.shape[1] + 2 or not np.all(np.isfinite(y)) or y.var() == 0:
        return None
    beta, *_ = np.linalg.lstsq(a, y, rcond=None)
    r2 = 1.0 - np.var(y - a @ beta) / np.var(y)
    k = a.shape[1] - 1  # adjusted for the number of features (a null fit scores ~0)
    return float(1.0 - (1.0 - r2) * (n - 1) / (n - k - 1))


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
    (the larger relative distance of an end of the interval from the ratio), ``ok``, and
    ``seeds_needed`` and ``drive_r2`` (see the module docstring); the last four None when
    deterministic.
    """
    if scenarios is None:
        scs = _suite_scenarios(split, suite)
    else:
        scs = [get_scenario(s, suite=suite) for s in scenarios]
    seen: set[str] = set()
    for sc in scs:  # the scores are keyed by name: a second one would overwrite the first
        if sc.name in seen:
            raise ValueError(f"scenario {sc.name!r} is named twice; each scenario is checked once")
        seen.add(sc.name)
    pool = {m.name: m for m in classical_methods(suite)}
    missing = [n for n in (method, reference) if n not in pool]
    if missing:
        raise ValueError(f"method {missing[0]!r} is not available; valid: {', '.join(pool)}")
    if method == reference:
        raise ValueError(
            f"the method and the reference are both {method!r}: the ratio is 1 on every seed"
        )
    methods = [pool[reference], pool[method]]
    seeds = seeds_per_scenario(scs, n_seeds, first_seed)
    few = next((sc for sc in scs if len(seeds[sc.name]) < 2 and not is_deterministic(sc)), None)
    if few is not None:
        raise ValueError(
            f"scenario {few.name!r} would have {len(seeds[few.name])} seed(s): a paired "
            "interval needs 2 seeds at least (--seeds 2 or more)"
        )
    scores, _ = evaluate(methods, scs, seeds, workers=workers, progress=progress, engine=engine)
    rows = []
    for sc in scs:
        det = is_deterministic(sc)
        x = scores[method][sc.name]["contour_rms"]
        r = scores[reference][sc.name]["contour_rms"]
        ratio, lo, hi = relative_ci([x], [r])
        hw = None if det else max(hi / ratio - 1.0, 1.0 - lo / ratio)
        row = {
            "scenario": sc.name,
            "n_seeds": len(seeds[sc.name]),
            "deterministic": det,
            "ratio": ratio,
            "lo": None if det else lo,
            "hi": None if det else hi,
            "half_width": hw,
            "ok": None if det else interval_within(ratio, lo, hi, tol),
            "seeds_needed": None if det else seeds_needed(len(x), hw, tol),
            "drive_r2": None if det else drive_r2(x, r, drive_features(sc, seeds[sc.name])),
        }
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m contour_env.bench.resolution",
        description="Check that the default suite's seed counts resolve every scenario: the "
        f"paired 95 % interval of {METHOD} over {REFERENCE} within +-5 % of the ratio.",
    )
    ap.add_argument("--suite", default=None, help="suite version, v1 or v2 (default: v2)")
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: all)")
    ap.add_argument(
        "--scenario-file",
        action="append",
        default=[],
        help="a YAML file of your own scenario(s) to check instead of the suite's (repeatable; "
        "the --suite's tuned gains)",
    )
    ap.add_argument(
        "--split",
        choices=["all", "train", "validation", "test"],
        help="the suite's scenarios of this split (default: all); not with --scenarios or "
        "--scenario-file",
    )
    ap.add_argument("--seeds", type=int, help="seeds per scenario (default: the suite's)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--method", default=METHOD, help=f"the method (default {METHOD})")
    ap.add_argument(
        "--reference", default=REFERENCE, help=f"the reference (default {REFERENCE}, the rule's)"
    )
    ap.add_argument("--out", help="also write the rows as JSON to this file")
    ap.add_argument("--force", action="store_true", help="replace an existing --out file")
    args = ap.parse_args(argv)
    try:
        if args.seeds is not None and args.seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
        if args.seeds is not None and args.seeds > MAX_SEEDS:
            raise ValueError(f"--seeds must be at most {MAX_SEEDS}, got {args.seeds}")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        cpus = usable_cpus()
        if args.workers > cpus:  # each is a process, all started at once
            raise ValueError(
                f"--workers must be at most {cpus} (the CPUs this process may use), got "
                f"{args.workers}"
            )
        if args.split is not None and (args.scenarios is not None or args.scenario_file):
            given = "--scenarios" if args.scenarios is not None else "--scenario-file"
            raise ValueError(
                f"--split {args.split} picks the suite's scenarios and {given} names them; "
                "give one of the two"
            )
        args.split = args.split or "all"
        problem = file_problem(args.out) if args.out else None
        if problem is not None:
            raise ValueError(f"--out {args.out}: {problem}")
        if args.out and Path(args.out).exists() and not args.force:
            raise ValueError(f"--out {args.out} exists (an earlier check's rows); --force replaces")
        names = None if args.scenarios is None else [s.strip() for s in args.scenarios.split(",")]
        if names is not None and not any(names):
            raise ValueError(f"--scenarios {args.scenarios!r} names no scenario")
        if args.scenario_file:
            if names is not None:
                raise ValueError("give --scenarios or --scenario-file, not both")
            names = _file_scenarios(args.scenario_file)
        rows = seed_resolution(
            names,
            method=args.method,
            reference=args.reference,
            n_seeds=args.seeds,
            split=args.split,
            suite=args.suite,
            workers=args.workers,
            progress=True,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted" + (f"; --out {args.out} not written" if args.out else ""),
              file=sys.stderr)  # fmt: skip
        return 130
    if args.out:
        _write_json(Path(args.out), rows, args)
        print(f"wrote {args.out}")
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{args.method} / {args.reference}, contour RMS, paired 95 % CI")
    cols = ("scenario", "seeds", "ratio", "95 % CI", "half width", "within +-5 %", "seeds needed")
    for col in (*cols, "drive R^2"):
        t.add_column(col, justify="left" if col == "scenario" else "right")
    for r in rows:
        if r["deterministic"]:
            t.add_row(r["scenario"], "1", f"{r['ratio']:.3f}", "deterministic", *["-"] * 4)
            continue
        t.add_row(
            r["scenario"],
            str(r["n_seeds"]),
            f"{r['ratio']:.3f}",
            f"[{r['lo']:.3f}, {r['hi']:.3f}]",
            f"{100 * r['half_width']:.1f} %",
            "yes" if r["ok"] else "NO",
            str(r["seeds_needed"]),
            "-" if r["drive_r2"] is None else f"{r['drive_r2']:.2f}",
        )
    Console(width=120).print(t)
    return 0 if all(r["ok"] is not False for r in rows) else 1


def _file_scenarios(files: Sequence[str]) -> list[Scenario]:
    """The scenarios of ``--scenario-file`` files, each marked with its file so that worker
    processes load it from there (as the leaderboard's ``--scenario-file``)."""
    out = []
    for f in files:
        for n, sc in load_suite(f).scenarios.items():
            object.__setattr__(sc, "_ref", (n, str(Path(f).resolve())))
            out.append(sc)
    return out


def _write_json(path: Path, rows: list[dict], args: argparse.Namespace) -> None:
    """The rows and how they were made, written atomically (the package's writer)."""
    doc = {
        "method": args.method,
        "reference": args.reference,
        "tol": RESOLUTION_TOL,
        "suite": f"v{get_suite(args.suite).version}",
        "split": args.split,
        "seeds": args.seeds,
        "scenario_files": [_display(f) for f in args.scenario_file],
        "command": _command(args, path),
        "rows": rows,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, json.dumps(doc, indent=1) + "\n")


def _display(path: str) -> str:
    """A path relative to the working folder where it lies below it (the command's form)."""
    p = Path(path).resolve()
    return str(p.relative_to(Path.cwd())) if p.is_relative_to(Path.cwd()) else str(p)


def _command(args: argparse.Namespace, path: Path) -> str:
    """The command line that makes this file again."""
    parts = ["python -m contour_env.bench.resolution"]
    defaults = {"workers": 1, "method": METHOD, "reference": REFERENCE}
    for flag in ("suite", "scenarios", "seeds", "workers", "method", "reference"):
        value = getattr(args, flag)
        if value is not None and value != defaults.get(flag):
            parts.append(f"--{flag} {value}")
    for f in args.scenario_file:
        parts.append(f"--scenario-file {_display(f)}")
    if args.split != "all":
        parts.append(f"--split {args.split}")
    parts.append(f"--out {path}")
    return " ".join(parts)


if __name__ == "__main__":
    raise SystemExit(main())
