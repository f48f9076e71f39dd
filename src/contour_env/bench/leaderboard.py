"""The evaluation leaderboard: every method, one scenario suite, honest statistics, pictures.

``python eval/leaderboard.py`` (or ``python -m contour_env.bench.leaderboard``) scores the classical
controllers with the paper's gains, ``CCCANTSMC-tuned`` when its configuration is shipped, and
every shipped agent, on the whole suite with 10 seeds per scenario, and writes
``leaderboard.md``, ``leaderboard.csv``, ``leaderboard.json`` and PNG plots to the output
folder.

Statistics: per scenario and method, each score is the mean over seeds with a 95 % percentile
bootstrap confidence interval (resampling seeds, 2000 resamples, fixed generator). Aggregates
(per split and over the whole selection) are the mean over scenarios of the per-scenario
means; their interval resamples the seeds of every scenario jointly. Because one scenario can
have errors an order of magnitude above the rest (a stuck drive), the headline aggregate is
relative: the geometric mean over scenarios of a method's contour RMS divided by the
reference's (CCCANTSMC with the paper's gains), seeds paired. Ranks are by mean contour
RMS within each scenario (1 = best); the aggregate rank is the mean of those ranks.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime as _dt
import importlib
import io
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from contour_env.bench.plots import plot_all
from contour_env.bench.stats import (
    HARM_THRESHOLD,
    N_BOOT,
    REFERENCE,
    SCORES,
    aggregate_ci,
    bootstrap_ci,
    relative_ci,
    summarize_results,
)
from contour_env.control.laws import CONTROLLERS, make_controller
from contour_env.engine import simulate
from contour_env.learn.agents import AGENTS_DIR, REPO_ROOT
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import (
    SPLITS,
    SUITE_VERSION,
    Scenario,
    get_scenario,
    load_suite,
    scenarios_in_split,
)

log = logging.getLogger(__name__)

# The statistics (bench.stats) and the plots (bench.plots) are re-exported here.
__all__ = [
    "Method",
    "classical_methods",
    "evaluate",
    "summarize_results",
    "main",
    "HARM_THRESHOLD",
    "N_BOOT",
    "REFERENCE",
    "SCORES",
    "aggregate_ci",
    "bootstrap_ci",
    "relative_ci",
    "plot_all",
]


@dataclasses.dataclass(frozen=True)
class Method:
    """One entry of the leaderboard.

    ``kind`` is "classical" (a controller of ``contour_env.control.laws`` with ``params``) or
    "agent" (an SB3 model file or a Python object with ``predict``, acting in the env).
    ``base`` names the method a do-no-harm check compares against (agents only).
    """

    name: str
    kind: str
    controller: str = "CCCANTSMC"
    params: dict = dataclasses.field(default_factory=dict)
    path: str | None = None
    base: str | None = None


def classical_methods() -> list[Method]:
    """The four controllers with Table 1 gains, and CCCANTSMC-tuned if it is shipped."""
    from contour_env.learn.agents import named_controllers

    out = [Method(name, "classical", name) for name in CONTROLLERS]
    for name, (controller, params) in named_controllers().items():
        out.append(Method(name, "classical", controller, params))
    return out


def shipped_agents() -> list[Method]:
    """Every ``agents/<name>/model.zip`` that has a ``config.yaml`` beside it."""
    out = []
    if AGENTS_DIR.is_dir():
        for model in sorted(AGENTS_DIR.glob("*/model.zip")):
            out.append(agent_method(str(model)))
    return out


def agent_method(path: str) -> Method:
    """A Method for ``--agent PATH``: an SB3 ``.zip`` (with ``config.yaml`` beside it, giving
    the env's keyword arguments) or ``module:attribute`` naming an object with ``predict``."""
    from contour_env.learn.agents import load_agent_config

    cfg = load_agent_config(path)
    base = cfg.get("base") or cfg.get("env_kwargs", {}).get("controller", "CCCANTSMC")
    if not isinstance(base, str):
        base = getattr(base, "name", "CCCANTSMC")
    name = cfg.get("name") or Path(path).parent.name or path
    return Method(str(name), "agent", base, {}, path, base)


def select_methods(pool: list[Method], given: list[Method], picked: str | None) -> list[Method]:
    """The methods to score: those of ``pool`` named in ``picked`` (comma-separated, None:
    all), every agent of ``given`` (``--agent``; one whose name is taken gets its file name
    appended, as when both files of a run are scored), and the base controller of every agent
    scored, so that its do-no-harm column is computed."""
    taken = {m.name for m in pool}
    extra: list[Method] = []
    for m in given:
        if m.name in taken and m.path:
            m = dataclasses.replace(m, name=f"{m.name}_{Path(m.path).stem}")
        if m.name in taken:
            raise ValueError(f"--agent {m.path!r}: a method named {m.name!r} is already scored")
        taken.add(m.name)
        extra.append(m)
    names = set(_pick(picked, [m.name for m in pool + extra], "method"))
    out = [m for m in pool if m.name in names] + extra
    bases = {m.base for m in out if m.kind == "agent" and m.base}
    scored = {m.name for m in out}
    return [m for m in pool if m.name in bases - scored] + out


# ---------------------------------------------------------------- running
def _run_classical(
    method: Method, scenario: Scenario, seeds: Sequence[int], record: bool, engine: str = "auto"
):
    ctrl = make_controller(
        method.controller, TwoLinkArm(scenario.params), scenario.dt, **method.params
    )
    return simulate(scenario, ctrl, seeds, record=record, engine=engine)


def _resolve(ref) -> Scenario:
    """Scenarios travel to worker processes by reference: (name, file or None)."""
    if isinstance(ref, Scenario):
        return ref
    name, file = ref
    return get_scenario(name) if file is None else load_suite(file).scenarios[name]


def _job(args) -> tuple[str, str, dict, dict | None]:
    method, ref, seeds, record, engine = args
    scenario = _resolve(ref)
    if method.kind == "classical":
        res = _run_classical(method, scenario, seeds, record, engine)
        m = {k: np.asarray(v, dtype=float) for k, v in res.metrics.items()}
        m["residual_share"] = np.full(len(seeds), np.nan)
    else:
        from contour_env.learn.agents import run_agent

        res, share = run_agent(method.path, scenario, seeds, record=record, engine=engine)
        m = {k: np.asarray(v, dtype=float) for k, v in res.metrics.items()}
        m["residual_share"] = np.asarray(share, dtype=float)
    traj = None
    if record and res.trajectories is not None:
        traj = {k: v[:1] for k, v in res.trajectories.items() if k != "t"}
        traj["t"] = res.trajectories["t"]
    return method.name, scenario.name, m, traj


def evaluate(
    methods: Sequence[Method],
    scenarios: Sequence[Scenario],
    seeds: Sequence[int],
    workers: int = 1,
    record_scenarios: Sequence[str] = (),
    progress: bool = True,
    engine: str = "auto",
) -> tuple[dict, dict]:
    """Run every method on every scenario with the given seeds.

    Returns ``(scores, trajectories)``: ``scores[method][scenario][metric]`` is an array over
    seeds; ``trajectories[method][scenario]`` holds the first seed's recorded run for the
    scenarios in ``record_scenarios``.
    """
    refs = [getattr(sc, "_ref", (sc.name, None)) for sc in scenarios]
    jobs = [
        (m, ref, list(seeds), sc.name in record_scenarios, engine)
        for sc, ref in zip(scenarios, refs, strict=True)
        for m in methods
    ]
    scores: dict = {m.name: {} for m in methods}
    trajs: dict = {m.name: {} for m in methods}

    def consume(it):
        if progress:
            from rich.progress import Progress

            with Progress(transient=False) as bar:
                task = bar.add_task(
                    f"{len(methods)} methods x {len(scenarios)} scenarios", total=len(jobs)
                )
                for r in it:
                    bar.advance(task)
                    yield r
        else:
            yield from it

    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for mname, sname, m, tr in consume(pool.map(_job, jobs)):
                scores[mname][sname] = m
                if tr is not None:
                    trajs[mname][sname] = tr
    else:
        for mname, sname, m, tr in consume(map(_job, jobs)):
            scores[mname][sname] = m
            if tr is not None:
                trajs[mname][sname] = tr
    return scores, trajs


# ---------------------------------------------------------------- provenance and output
def provenance(methods, scenarios, seeds, suite_path: str) -> dict:
    def git(*a):
        try:
            return (
                subprocess.run(
                    ["git", *a], cwd=REPO_ROOT, capture_output=True, text=True, timeout=10
                ).stdout.strip()
                or None
            )
        except (OSError, subprocess.SubprocessError):
            return None

    versions = {}
    for pkg in ("contour_env", "numpy", "gymnasium", "stable_baselines3", "torch", "matplotlib"):
        try:
            versions[pkg] = importlib.import_module(pkg).__version__
        except Exception:  # noqa: BLE001 - a missing optional package is recorded as absent
            versions[pkg] = None
    return {
        "git_commit": git("rev-parse", "HEAD"),
        "git_dirty": bool(git("status", "--porcelain")),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "packages": versions,
        "suite_version": SUITE_VERSION,
        "suite_file": suite_path,
        "scenario_hashes": {sc.name: sc.hash for sc in scenarios},
        "seeds": list(seeds),
        "methods": [dataclasses.asdict(m) for m in methods],
        "command": " ".join(sys.argv),
    }


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def _fmt(x, nd=3, scale=1.0):
    return "-" if x is None else f"{x * scale:.{nd}f}"


def _ci(r: dict, key: str, nd: int = 3, scale: float = 1.0) -> str:
    """``r[key]`` with its interval ``r[key_lo]``, ``r[key_hi]``: ``value [lo, hi]``."""
    return (
        f"{_fmt(r[key], nd, scale)} [{_fmt(r[f'{key}_lo'], nd, scale)}, "
        f"{_fmt(r[f'{key}_hi'], nd, scale)}]"
    )


def _scenario_table(w, scen, methods, row_of, cell, with_split: bool) -> None:
    """One line per scenario, one ``cell(row)`` per method, ⚠ where the agent does harm."""
    for s in scen:
        cells = [cell(row_of[s, m]) + (" ⚠" if row_of[s, m].get("harm") else "") for m in methods]
        split = f"{row_of[s, methods[0]]['split']} | " if with_split else ""
        w(f"| {s} | {split}" + " | ".join(cells) + " |\n")


def render_markdown(summary: dict, paper_rows: list[dict] | None, prov: dict) -> str:
    out = io.StringIO()
    w = out.write
    w("# contour-env leaderboard\n\n")
    w(
        f"Suite version {prov['suite_version']}, {len(prov['seeds'])} seeds per scenario, "
        f"commit `{prov['git_commit']}`{' (dirty)' if prov['git_dirty'] else ''}, "
        f"{prov['date']}.\n\n"
    )
    w(
        "Means over seeds (aggregates: mean over scenarios) with 95 % bootstrap intervals. "
        "Methods are sorted by their contour RMS relative to the reference, scenario by "
        "scenario, as a geometric mean over scenarios (robust to one scenario with errors of "
        "another order of magnitude; < 1 is better than the reference). "
        "Contour in mm, joints in mrad, torque RMS in N m, chattering in kN m/s. Rank by contour "
        "RMS (1 = best), averaged over scenarios.\n\n"
    )
    for group in dict.fromkeys(r["group"] for r in summary["aggregate"]):
        rows = [r for r in summary["aggregate"] if r["group"] == group]
        rows.sort(key=lambda r: r["rel_contour"])
        w(f"## {group} ({rows[0]['n_scenarios']} scenarios)\n\n")
        w(
            f"| method | contour RMS / {rows[0]['reference']} (geo. mean) "
            "| contour RMS [mm] | contour max [mm] | joint 1 [mrad] | joint 2 [mrad] | "
            "torque RMS | chattering | residual share | mean rank | do-no-harm |\n"
        )
        w("|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            harm = (
                "-" if r["harm_scenarios"] is None else (", ".join(r["harm_scenarios"]) or "none")
            )
            w(
                f"| {r['method']} | {_ci(r, 'rel_contour')} | {_ci(r, 'contour_rms', 3, 1e3)} | "
                f"{_fmt(r['contour_max'], 2, 1e3)} | {_fmt(r['joint1_rms'], 2, 1e3)} | "
                f"{_fmt(r['joint2_rms'], 2, 1e3)} | {_fmt(r['torque_rms'], 1)} | "
                f"{_fmt(r['chattering'], 1, 1e-3)} | {_fmt(r['residual_share'], 3)} | "
                f"{r['mean_rank']:.2f} | {harm} |\n"
            )
        w("\n")
    w("## Per scenario (contour RMS [mm], 95 % CI; rank)\n\n")
    methods = list(dict.fromkeys(r["method"] for r in summary["per_scenario"]))
    w("| scenario | split | " + " | ".join(methods) + " |\n")
    w("|---|---|" + "---|" * len(methods) + "\n")
    scen = list(dict.fromkeys(r["scenario"] for r in summary["per_scenario"]))
    row_of = {(r["scenario"], r["method"]): r for r in summary["per_scenario"]}
    _scenario_table(
        w, scen, methods, row_of, lambda r: f"{_ci(r, 'contour_rms', 3, 1e3)} ({r['rank']})", True
    )
    w("\n")
    agents = [m for m in methods if "vs_base" in row_of[scen[0], m]]
    if agents:
        w(
            "## Do-no-harm: contour RMS / the base controller's (paired 95 % CI; "
            f"⚠ above {1 + HARM_THRESHOLD:g})\n\n"
        )
        w("| scenario | " + " | ".join(agents) + " |\n")
        w("|---|" + "---|" * len(agents) + "\n")
        _scenario_table(w, scen, agents, row_of, lambda r: _ci(r, "vs_base"), False)
        w("\n")
    if paper_rows:
        w("## The paper scenario beside the paper's Table 2\n\n")
        w(
            "| controller | joint 1 [rad] | paper | joint 2 [rad] | paper | contour [m] | paper | "
            "CCCANTSMC gain [%] | paper |\n|---|---|---|---|---|---|---|---|---|\n"
        )
        for r in paper_rows:
            w(
                f"| {r['controller']} | {_fmt(r['joint1_rms'], 4)} | "
                f"{_fmt(r['paper_joint1'], 4)} | "
                f"{_fmt(r['joint2_rms'], 4)} | {_fmt(r['paper_joint2'], 4)} | "
                f"{_fmt(r['contour_rms'], 5)} | {_fmt(r['paper_contour'], 4)} | "
                f"{_fmt(r['improvement_pct'], 1)} | {_fmt(r['paper_improvement_pct'], 1)} |\n"
            )
        w("\n")
    return out.getvalue()


def render_csv(summary: dict) -> str:
    out = io.StringIO()
    cols = ["method", "scenario", "split", "rank", "n_seeds"]
    for k in SCORES:
        cols += [k, f"{k}_lo", f"{k}_hi"]
    cols += ["harm", "vs_base", "vs_base_lo", "vs_base_hi"]
    wr = csv.DictWriter(out, fieldnames=cols, extrasaction="ignore")
    wr.writeheader()
    for r in summary["per_scenario"]:
        wr.writerow(r)
    return out.getvalue()


def print_summary(summary: dict) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console(width=max(Console().width, 150))
    for group in dict.fromkeys(r["group"] for r in summary["aggregate"]):
        rows = sorted(
            (r for r in summary["aggregate"] if r["group"] == group), key=lambda r: r["rel_contour"]
        )
        t = Table(title=escape(f"{group}: {rows[0]['n_scenarios']} scenarios"))
        for col in (
            "method",
            "contour / ref. (95% CI)",
            "contour RMS [mm] (95% CI)",
            "joint 1 [mrad]",
            "joint 2 [mrad]",
            "chattering [kN m/s]",
            "mean rank",
            "do-no-harm",
        ):
            t.add_column(escape(col), justify="left" if col == "method" else "right")
        for r in rows:
            harm = (
                "-" if r["harm_scenarios"] is None else (", ".join(r["harm_scenarios"]) or "none")
            )
            t.add_row(
                r["method"],
                f"{_fmt(r['rel_contour'], 3)} [{_fmt(r['rel_contour_lo'], 3)}, "
                f"{_fmt(r['rel_contour_hi'], 3)}]",
                f"{_fmt(r['contour_rms'], 3, 1e3)} [{_fmt(r['contour_rms_lo'], 3, 1e3)}, "
                f"{_fmt(r['contour_rms_hi'], 3, 1e3)}]",
                _fmt(r["joint1_rms"], 2, 1e3),
                _fmt(r["joint2_rms"], 2, 1e3),
                _fmt(r["chattering"], 1, 1e-3),
                f"{r['mean_rank']:.2f}",
                harm,
            )
        console.print(t)


# ---------------------------------------------------------------- command line
def _pick(names: str | None, valid: Sequence[str], what: str) -> list[str]:
    import difflib

    if names is None:
        return list(valid)
    out = []
    for n in [x.strip() for x in names.split(",") if x.strip()]:
        if n not in valid:
            near = difflib.get_close_matches(n, list(valid), n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(f"unknown {what} {n!r}{hint}; valid: {', '.join(valid)}")
        out.append(n)
    return out


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python eval/leaderboard.py",
        description="Score every method on the scenario suite and write the leaderboard.",
    )
    ap.add_argument(
        "--methods",
        help="comma-separated method names (default: all); --agent files are always scored",
    )
    ap.add_argument("--scenarios", help="comma-separated scenario names (default: the split)")
    ap.add_argument(
        "--split",
        default="all",
        choices=["all", "train", "validation", "test"],
        help="suite split to score (default: all)",
    )
    ap.add_argument(
        "--scenario-file",
        action="append",
        default=[],
        help="a YAML file of your own scenario(s) to score (repeatable)",
    )
    ap.add_argument("--seeds", type=int, default=10, help="seeds per scenario (default 10)")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed (default 0)")
    ap.add_argument(
        "--agent",
        action="append",
        default=[],
        help="an SB3 model .zip (with config.yaml beside it) or module:object with "
        "predict(); repeatable",
    )
    ap.add_argument("--no-agents", action="store_true", help="skip the shipped agents")
    ap.add_argument("--out", default="out/leaderboard", help="output folder")
    ap.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    ap.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: up to 2)",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument(
        "--engine",
        default="auto",
        choices=["auto", "numpy", "fast"],
        help="simulator: the compiled one where it supports the scenario (auto, "
        "default), numpy only, or compiled only",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _main(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _main(args) -> int:
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.force:
        raise ValueError(
            f"output folder {str(out)!r} exists and is not empty; pass --force to overwrite it"
        )

    methods = classical_methods()
    if not args.no_agents:
        methods += shipped_agents()
    methods = select_methods(methods, [agent_method(p) for p in args.agent], args.methods)

    splits = dict(SPLITS)
    scenarios: list[Scenario] = []
    if args.scenarios is not None or not args.scenario_file:
        pool = scenarios_in_split(args.split)
        scenarios = [get_scenario(n) for n in _pick(args.scenarios, pool, "scenario")]
    for f in args.scenario_file:
        suite = load_suite(f)
        for n, sc in suite.scenarios.items():
            object.__setattr__(sc, "_ref", (n, str(Path(f).resolve())))
            scenarios.append(sc)
            splits[n] = "custom"
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    record = ["paper"] if any(s.name == "paper" for s in scenarios) else [scenarios[0].name]

    scores, trajs = evaluate(
        methods,
        scenarios,
        seeds,
        workers=args.workers,
        record_scenarios=() if args.no_plots else record,
        progress=not args.quiet,
        engine=args.engine,
    )
    summary = summarize_results(scores, methods, [s.name for s in scenarios], splits)

    paper_rows, paper_results = None, None
    if any(s.name == "paper" for s in scenarios) and get_scenario("paper").hash == next(
        s.hash for s in scenarios if s.name == "paper"
    ):
        from contour_env.bench.paper import run_paper_table, table_rows

        paper_results = run_paper_table("paper", record=not args.no_plots)
        paper_rows = table_rows(paper_results)

    prov = provenance(methods, scenarios, seeds, str(load_suite().path))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        doc = {
            "provenance": prov,
            "summary": summary,
            "paper_table2": paper_rows,
            "raw": {
                m: {s: {k: v.tolist() for k, v in d.items()} for s, d in per.items()}
                for m, per in scores.items()
            },
        }
        _write_atomic(tmp / "leaderboard.json", json.dumps(doc, indent=1, allow_nan=True))
        _write_atomic(tmp / "leaderboard.md", render_markdown(summary, paper_rows, prov))
        _write_atomic(tmp / "leaderboard.csv", render_csv(summary))
        if not args.no_plots:
            plot_all(summary, scores, trajs, tmp, paper_results)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    print_summary(summary)
    print(
        f"wrote {out}/leaderboard.md, leaderboard.csv, leaderboard.json"
        + ("" if args.no_plots else " and PNG plots")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
