"""The leaderboard's tables: leaderboard.md, leaderboard.csv and the terminal summary.

Split out of :mod:`contour_env.bench.leaderboard` (which re-exports ``render_markdown``,
``render_csv`` and ``print_summary``); every function here reads the summary of
:func:`contour_env.bench.stats.summarize_results` and the run's provenance, nothing else.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence

from contour_env.bench.stats import HARM_THRESHOLD, SCORES, by_relative_contour

__all__ = ["render_markdown", "render_csv", "print_summary"]


def _hashes_markdown(prov: dict) -> str:
    """The provenance's file hashes as a ``sha256sum -c`` block (for leaderboard.md)."""
    lines = [
        f"{digest}  {name}"
        for files in prov.get("agent_files", {}).values()
        for name, digest in files.items()
    ]
    lines += [f"{d}  {n}" for n, d in prov.get("scenario_files", {}).items()]
    if not lines:
        return ""
    return (
        "## File hashes\n\n"
        "sha256 of every agent file scored and every scenario file passed "
        "(check with `sha256sum -c` from the repository root):\n\n"
        "```\n" + "\n".join(dict.fromkeys(lines)) + "\n```\n\n"
    )


def _fmt(x, nd=3, scale=1.0):
    return "-" if x is None else f"{x * scale:.{nd}f}"


def _ci(r: dict, key: str, nd: int = 3, scale: float = 1.0) -> str:
    """``r[key]`` with its interval ``r[key_lo]``, ``r[key_hi]``: ``value [lo, hi]``; a
    deterministic scenario's value (no interval) as ``value (det.)``, a random one's on one
    seed as ``value (1 seed)``."""
    if r.get("deterministic") and r.get(f"{key}_lo") is None and r.get(key) is not None:
        return f"{_fmt(r[key], nd, scale)} (det.)"
    if r.get("one_seed") and r.get(f"{key}_lo") is None and r.get(key) is not None:
        return f"{_fmt(r[key], nd, scale)} (1 seed)"
    return (
        f"{_fmt(r[key], nd, scale)} [{_fmt(r[f'{key}_lo'], nd, scale)}, "
        f"{_fmt(r[f'{key}_hi'], nd, scale)}]"
    )


def _scenario_table(w, scen, methods, row_of, cell, with_split: bool) -> None:
    """One line per scenario, one ``cell(row)`` per method, ⚠ where the agent does harm."""
    for s in scen:
        cells = [cell(row_of[s, m]) + (" ⚠" if row_of[s, m].get("harm") else "") for m in methods]
        split = f"{row_of[s, methods[0]]['split']} | " if with_split else ""
        det = " (deterministic, 1 seed)" if row_of[s, methods[0]].get("deterministic") else ""
        w(f"| {s}{det} | {split}" + " | ".join(cells) + " |\n")


def _vs_base(r: dict) -> str:
    """An agent's aggregate contour RMS over its base's with its interval; "-" for a method
    without a scored base."""
    return _ci(r, "vs_base") if r.get("vs_base") is not None else "-"


def _dominates(r: dict) -> str:
    """The dominance cell: "yes (CI)" when both paired intervals lie below 1."""
    if r.get("dominates_ref") is None:
        return "reference" if r["method"] == r["reference"] else "-"
    if not r["dominates_ref"]:
        return "no"
    if r.get("deterministic"):
        return "yes (det.)"
    if r.get("one_seed"):
        return "yes (1 seed)"
    return "yes (CI)" if r.get("dominates_ref_ci") else "yes"


def _scope_line(prov: dict, summary: dict) -> str:
    """What the board scored: the suite's scenarios, those of scenario files (split
    "custom"), or both."""
    custom = sorted(
        {r["scenario"] for r in summary.get("per_scenario", []) if r.get("split") == "custom"}
    )
    suite = [n for n in prov.get("scenario_hashes") or {} if n not in custom]
    if not custom:
        return f"Suite version {prov['suite_version']}"
    named = f"scenario files' scenarios ({', '.join(custom)})"
    if not suite:
        return f"Only {named}, no suite scenario"
    return f"Suite version {prov['suite_version']} ({len(suite)} of its scenarios) and {named}"


def _seeds_line(prov: dict) -> str:
    per = prov.get("seeds_per_scenario") or {}
    det = prov.get("deterministic_scenarios") or []
    counts = sorted({len(v) for k, v in per.items() if k not in det}) or [len(prov["seeds"])]
    n = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    out = f"{n} seed{'' if n == '1' else 's'} per scenario"
    if det:
        out += f" (deterministic, scored once: {', '.join(det)})"
    return out


def _timing_line(timing: dict | None) -> str:
    if not timing or not timing.get("acrobot_steps_per_s"):
        return ""
    return (
        f"Wall time {timing['wall_s']:.0f} s x Acrobot-v1 "
        f"{timing['acrobot_steps_per_s']:.0f} steps/s (measured in the same run) = "
        f"{timing['acrobot_step_equivalents'] / 1e6:.2f} M Acrobot-step equivalents "
        f"(goal: at most {timing['goal_acrobot_step_equivalents'] / 1e6:.1f} M"
        f"{_compiled_note(timing)}).\n\n"
    )


def _compiled_note(timing: dict) -> str:
    n = timing.get("compiled_jobs") or 0
    if not n:
        return ""
    workers = len(
        {
            pid
            for j in timing.get("jobs", [])
            if j.get("compiled")
            for pid in (j.get("compiled_pids") or [j["pid"]])
        }
    )
    who = "its worker" if workers == 1 else f"{workers} of its workers"
    return (
        f" for a warm run; {who} compiled the simulator first, which later runs load from "
        "numba's cache"
    )


_INTRO = (
    "Means over seeds (aggregates: mean over scenarios) with 95 % bootstrap intervals. "
    "Methods are sorted by their contour RMS relative to the reference, scenario by "
    "scenario, as a geometric mean over scenarios (robust to one scenario with errors of "
    "another order of magnitude; < 1 is better than the reference). Chattering / reference "
    "is the same paired geometric mean of the chattering. *Dominates* says whether the "
    "method is no worse than the reference on both ratios and better on one ('yes (CI)': "
    "both 95 % intervals lie below 1). Saturation share: the fraction of ticks with the "
    "drive's command at its torque limit (mean over scenarios; '-' where the engine does "
    "not report it). "
    "Contour in mm, joints in mrad, torque RMS in N m, chattering in kN m/s. Rank by contour "
    "RMS (1 = best), averaged over scenarios.\n\n"
)


def _aggregate_markdown(w, summary: dict) -> None:
    """One table per aggregate group (all, each split), methods sorted by relative contour."""
    for group in dict.fromkeys(r["group"] for r in summary["aggregate"]):
        rows = [r for r in summary["aggregate"] if r["group"] == group]
        rows.sort(key=by_relative_contour)
        w(f"## {group} ({rows[0]['n_scenarios']} scenarios)\n\n")
        w(
            f"| method | contour RMS / {rows[0]['reference']} (geo. mean) "
            f"| chattering / {rows[0]['reference']} (geo. mean) | dominates | saturation share "
            "| contour RMS [mm] | contour max [mm] | joint 1 [mrad] | joint 2 [mrad] | "
            "torque RMS | chattering | residual share | mean rank | contour RMS / its base "
            "(geo. mean) | do-no-harm |\n"
        )
        w("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            harm = (
                "-" if r["harm_scenarios"] is None else (", ".join(r["harm_scenarios"]) or "none")
            )
            w(
                f"| {r['method']} | {_ci(r, 'rel_contour')} | {_ci(r, 'rel_chattering')} | "
                f"{_dominates(r)} | {_fmt(r.get('saturation_share'), 3)} | "
                f"{_ci(r, 'contour_rms', 3, 1e3)} | "
                f"{_fmt(r['contour_max'], 2, 1e3)} | {_fmt(r['joint1_rms'], 2, 1e3)} | "
                f"{_fmt(r['joint2_rms'], 2, 1e3)} | {_fmt(r['torque_rms'], 1)} | "
                f"{_fmt(r['chattering'], 1, 1e-3)} | {_fmt(r['residual_share'], 3)} | "
                f"{r['mean_rank']:.2f} | {_vs_base(r)} | {harm} |\n"
            )
        w("\n")


def _per_scenario_markdown(w, summary: dict) -> None:
    """The per-scenario contour table and, when agents are scored, the do-no-harm table."""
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
            f"⚠ where the ratio of the means is above {1 + HARM_THRESHOLD:g})\n\n"
        )
        w("| scenario | " + " | ".join(agents) + " |\n")
        w("|---|" + "---|" * len(agents) + "\n")
        _scenario_table(w, scen, agents, row_of, lambda r: _ci(r, "vs_base"), False)
        w("\n")


def _paper_markdown(w, paper_rows: list[dict]) -> None:
    """The paper scenario's rows beside the paper's Table 2."""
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


def render_markdown(
    summary: dict,
    paper_rows: list[dict] | None,
    prov: dict,
    plots: Sequence[tuple[str, str]] = (),
    timing: dict | None = None,
) -> str:
    """leaderboard.md: aggregates per split, per-scenario table, do-no-harm table, the paper's
    Table 2, the plots written (``(file name, caption)``) and the run's Acrobot-step cost."""
    out = io.StringIO()
    w = out.write
    w("# contour-env leaderboard\n\n")
    w(
        f"{_scope_line(prov, summary)}, {_seeds_line(prov)}, "
        f"commit `{prov['git_commit']}`{' (dirty)' if prov['git_dirty'] else ''}, "
        f"{prov['date']}.\n\n"
    )
    w(_timing_line(timing))
    w(_INTRO)
    _aggregate_markdown(w, summary)
    _per_scenario_markdown(w, summary)
    if paper_rows:
        _paper_markdown(w, paper_rows)
    if plots:
        w("## Plots written\n\n")
        for name, caption in plots:
            w(f"- [`{name}`]({name}): {caption}\n")
        w("\n")
    w(_hashes_markdown(prov))
    return out.getvalue()


def render_csv(summary: dict) -> str:
    out = io.StringIO()
    cols = ["method", "scenario", "split", "rank", "n_seeds", "deterministic"]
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

    console = Console(width=max(Console().width, 200))
    for group in dict.fromkeys(r["group"] for r in summary["aggregate"]):
        rows = sorted(
            (r for r in summary["aggregate"] if r["group"] == group), key=by_relative_contour
        )
        t = Table(title=escape(f"{group}: {rows[0]['n_scenarios']} scenarios"))
        for col in (
            "method",
            "contour / ref. (95% CI)",
            "chattering / ref. (95% CI)",
            "dominates",
            "saturation share",
            "contour RMS [mm] (95% CI)",
            "joint 1 [mrad]",
            "joint 2 [mrad]",
            "chattering [kN m/s]",
            "mean rank",
            "contour / its base (95% CI)",
            "do-no-harm",
        ):
            t.add_column(escape(col), justify="left" if col == "method" else "right")
        for r in rows:
            harm = (
                "-" if r["harm_scenarios"] is None else (", ".join(r["harm_scenarios"]) or "none")
            )
            t.add_row(
                r["method"],
                _ci(r, "rel_contour"),
                _ci(r, "rel_chattering"),
                _dominates(r),
                _fmt(r.get("saturation_share"), 3),
                _ci(r, "contour_rms", 3, 1e3),
                _fmt(r["joint1_rms"], 2, 1e3),
                _fmt(r["joint2_rms"], 2, 1e3),
                _fmt(r["chattering"], 1, 1e-3),
                f"{r['mean_rank']:.2f}",
                _vs_base(r),
                harm,
            )
        console.print(t)
