"""The leaderboard's PNG plots (matplotlib, Agg backend, each file written atomically).

The bar chart and the Pareto view use the headline's scale: a method's score divided by the
reference's (CCCANTSMC), scenario by scenario, seeds paired, as a geometric mean over the
scenarios of a split, with its paired 95 % bootstrap interval. Plain means over scenarios
would be decided by the one scenario with errors of another order of magnitude. The traces
show one episode in raw units, with a zoomed panel after the start-up transient and the joint
error on a log axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contour_env.bench.stats import HARM_THRESHOLD
from contour_env.model.scenarios import SCENARIOS, SPLITS, get_scenario

__all__ = ["plot_all", "zoom_start"]

#: The order of the split panels.
_GROUPS = ("all", "train", "validation", "test", "custom")


def zoom_start(t: np.ndarray, horizon_s: float | None = None) -> float:
    """Where the traces' zoomed panel starts: 0.5 s (the start-up transient from q(0) of the
    paper's scenario is over by then), or a quarter of a shorter episode."""
    horizon = float(t[-1]) if horizon_s is None else horizon_s
    return min(0.5, horizon / 4.0)


def _plain_log_labels(ax, axes: str = "xy") -> None:
    """Label log axes 0.5, 1, 2 rather than 5x10^-1, 10^0, 2x10^0 (minor ticks at 2 and 5)."""
    from matplotlib.ticker import FuncFormatter

    def major(v, _):
        return f"{v:g}"

    def minor(v, _):
        if not v > 0:
            return ""
        lead = round(v / 10 ** np.floor(np.log10(v)))
        return f"{v:g}" if lead in (2, 5) else ""

    for name in axes:
        axis = ax.xaxis if name == "x" else ax.yaxis
        axis.set_major_formatter(FuncFormatter(major))
        axis.set_minor_formatter(FuncFormatter(minor))


def _groups(summary: dict) -> list[str]:
    present = list(dict.fromkeys(r["group"] for r in summary["aggregate"]))
    return [g for g in _GROUPS if g in present] + [g for g in present if g not in _GROUPS]


def _rows(summary: dict, group: str) -> dict[str, dict]:
    return {r["method"]: r for r in summary["aggregate"] if r["group"] == group}


def _err(r: dict, key: str) -> tuple[float, float]:
    """Error-bar lengths below and above ``r[key]`` (0 where there is no interval: a split of
    deterministic scenarios only)."""
    lo, hi = r.get(f"{key}_lo"), r.get(f"{key}_hi")
    return (0.0 if lo is None else r[key] - lo), (0.0 if hi is None else hi - r[key])


def _bar(plt, summary: dict, out: Path, save) -> tuple[str, str]:
    groups = _groups(summary)
    allrows = _rows(summary, "all")
    names = sorted(allrows, key=lambda m: allrows[m]["rel_contour"])
    ref = allrows[names[0]]["reference"]
    width = 0.8 / len(groups)
    fig, ax = plt.subplots(figsize=(max(8, 1.1 * len(names) + 2), 4.5))
    x = np.arange(len(names))
    off_scale = []  # a diverged method's ratio (inf or nan): written at the top, not drawn
    for i, g in enumerate(groups):
        rows = _rows(summary, g)
        y = np.array([rows[m]["rel_contour"] for m in names], dtype=float)
        e = np.array([_err(rows[m], "rel_contour") for m in names], dtype=float).T
        n = rows[names[0]]["n_scenarios"]
        xs = x + (i - (len(groups) - 1) / 2) * width
        bad = ~np.isfinite(y)
        off_scale += [(xs[k], y[k]) for k in np.flatnonzero(bad)]
        y = np.where(bad, 1.0, y)
        e = np.where(bad | ~np.isfinite(e), 0.0, e)
        # Bars grow from 1 (the reference) up or down, so a log axis shows the ratio honestly.
        ax.bar(xs, y - 1.0, width, bottom=1.0, yerr=e, capsize=3,
               label=f"{g} ({n} scenarios)")  # fmt: skip
    ax.axhline(1.0, color="k", lw=1, ls="--")
    ax.set_yscale("log")
    for xk, v in off_scale:
        ax.text(xk, 0.98, f"{v}", transform=ax.get_xaxis_transform(), ha="center", va="top",
                fontsize=8, color="tab:red")  # fmt: skip
    _plain_log_labels(ax, "y")
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_ylabel(f"contour RMS / {ref} (geometric mean)")
    ax.set_title(
        f"contour RMS relative to {ref} (< 1: better), paired seeds,\n"
        "geometric mean over each split's scenarios, 95 % CI",
        fontsize=10,
    )
    ax.grid(axis="y", alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    name = "bar_contour_rms.png"
    save(fig, out / name)
    plt.close(fig)
    return name, (
        f"contour RMS / {ref} per method, geometric mean over scenarios with paired 95 % "
        "intervals, one bar per split (the headline's scale, log axis)"
    )


def _pareto(plt, summary: dict, out: Path, save) -> tuple[str, str]:
    groups = _groups(summary)
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 5), squeeze=False)
    ref = None
    for ax, g in zip(axes[0], groups, strict=True):
        rows = _rows(summary, g)
        for m, r in rows.items():
            ref = r["reference"]
            if not np.isfinite([r["rel_chattering"], r["rel_contour"]]).all():
                what = f"contour {r['rel_contour']}, chattering {r['rel_chattering']}"
                ax.plot([], [], "x", color="tab:red", label=f"{m} (diverged: {what}; not drawn)")
                continue
            xe, ye = _err(r, "rel_chattering"), _err(r, "rel_contour")
            ax.errorbar(r["rel_chattering"], r["rel_contour"], xerr=[[xe[0]], [xe[1]]],
                        yerr=[[ye[0]], [ye[1]]], fmt="o", capsize=3, label=m)  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log_labels(ax)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.axvline(1.0, color="k", lw=0.8, ls="--")
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        ax.fill_between([min(x0, 0.99), 1.0], min(y0, 0.99), 1.0, color="tab:green", alpha=0.08)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_xlabel(f"chattering / {ref} (geometric mean; lower is smoother)")
        ax.set_ylabel(f"contour RMS / {ref} (geometric mean)")
        ax.set_title(f"{g}: {next(iter(rows.values()))['n_scenarios']} scenarios", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(
        f"accuracy against smoothness relative to {ref} (paired 95 % CI; shaded: dominates {ref})",
        fontsize=11,
    )
    fig.tight_layout()
    name = "pareto_contour_vs_chattering.png"
    save(fig, out / name)
    plt.close(fig)
    return name, (
        f"contour RMS / {ref} against chattering / {ref}, one panel per split, paired 95 % "
        f"intervals; the shaded quadrant dominates {ref}"
    )


#: The do-no-harm bound the figure marks: the board's threshold over the base's score.
HARM_RATIO = 1.0 + HARM_THRESHOLD


def _vs_base(plt, summary: dict, out: Path, save) -> tuple[str, str] | None:
    """Each agent's contour RMS over its base's, scenario by scenario (paired 95 % intervals),
    one panel per split: the do-no-harm table as a figure. None if no agent was scored."""
    rows = [r for r in summary.get("per_scenario", ()) if r.get("vs_base") is not None]
    if not rows:
        return None
    agents = sorted({r["method"] for r in rows})
    present = {r["split"] for r in rows}
    splits = [g for g in _GROUPS if g in present] + sorted(present - set(_GROUPS))
    per = {g: sorted({r["scenario"] for r in rows if r["split"] == g}) for g in splits}
    heights = [max(len(per[g]), 1) for g in splits]
    band = 0.06 * len(agents) + 0.12  # inches per scenario
    size = (9, band * sum(heights) + 0.9 * len(splits) + 1)
    fig, axes = plt.subplots(len(splits), 1, figsize=size, squeeze=False, sharex=True,
                             height_ratios=heights)  # fmt: skip
    colors = plt.get_cmap("tab10" if len(agents) <= 10 else "tab20")
    by_key = {(r["method"], r["split"], r["scenario"]): r for r in rows}
    offsets = (np.arange(len(agents)) - (len(agents) - 1) / 2) * (0.8 / max(len(agents), 1))
    labelled: set[str] = set()
    off_scale = []  # a diverged episode's ratio (inf or nan): marked at the right edge
    for ax, g in zip(axes[:, 0], splits, strict=True):
        names = per[g]
        for i, m in enumerate(agents):
            for j, sname in enumerate(names):
                r = by_key.get((m, g, sname))
                if r is None:
                    continue
                y, v = j + offsets[i], r["vs_base"]
                label = None if m in labelled else m
                labelled.add(m)
                if not np.isfinite(v):
                    off_scale.append((ax, y, v, colors(i), label))
                    continue
                lo, hi = r.get("vs_base_lo"), r.get("vs_base_hi")
                finite = lo is not None and hi is not None and np.isfinite([lo, hi]).all()
                xerr = [[v - lo], [hi - v]] if finite else None
                ax.errorbar(v, y, xerr=xerr, fmt="D" if r.get("deterministic") else "o", ms=4,
                            capsize=2, lw=1, color=colors(i), label=label)  # fmt: skip
        ax.axvline(1.0, color="k", lw=1)
        ax.axvline(HARM_RATIO, color="tab:red", lw=1, ls=":")
        ax.set_yticks(np.arange(len(names)), names, fontsize=8)
        ax.set_ylim(len(names) - 0.5, -0.5)
        ax.set_title(f"{g} split ({len(names)} scenario{'' if len(names) == 1 else 's'})",
                     fontsize=10)  # fmt: skip
        ax.grid(axis="x", alpha=0.3, which="both")
    ax = axes[-1, 0]
    ax.set_xscale("log")
    x0, x1 = ax.get_xlim()
    for a, y, v, color, label in off_scale:
        a.plot([x1], [y], ">", color=color, ms=5, clip_on=False, label=label)
        a.annotate(f"{v}", (x1, y), xytext=(-6, 0), textcoords="offset points", ha="right",
                   va="center", fontsize=7, color=color)  # fmt: skip
    ax.set_xlim(x0, x1)
    ticks = [v for v in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0, 3.0, 5.0)
             if x0 <= v <= x1]  # fmt: skip
    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
    ax.xaxis.set_minor_formatter("")
    ax.set_xlabel(
        f"contour RMS / its base's (< 1: better; dotted: {HARM_RATIO:g}, the do-no-harm bound)"
    )
    found = {}
    for a in axes[:, 0]:  # each agent's first point, wherever it is
        for h, lab in zip(*a.get_legend_handles_labels(), strict=True):
            found.setdefault(lab, h)
    labels = sorted(found)
    handles = [found[lab] for lab in labels]
    fig.legend(handles, labels, loc="upper center", ncol=min(len(agents), 3), fontsize=8,
               bbox_to_anchor=(0.5, 1.0))  # fmt: skip
    fig.tight_layout(
        rect=(0, 0, 1, 1 - (0.2 + 0.17 * np.ceil(len(agents) / 3)) / fig.get_figheight())
    )
    name = "vs_base.png"
    save(fig, out / name)
    plt.close(fig)
    return name, (
        "each agent's contour RMS over its base's per scenario, paired 95 % intervals (diamonds: "
        f"deterministic scenarios, one episode), one panel per split; right of {HARM_RATIO:g}: "
        "harm"
    )


def _traces(
    plt, sname: str, trajs: dict, out: Path, save, seed: int, split: str | None = None
) -> tuple[str, str]:
    """``split``: the scenario's split in the run (the summary's; "custom" for a
    ``--scenario-file`` scenario), else the default suite's. The contour is the suite's
    scenario's, or for a custom one the reference the recorded episode tracked."""
    fig, axes = plt.subplots(2, 2, figsize=(14, 9))
    (a_path, a_eps), (a_zoom, a_joint) = axes
    split = split or SPLITS.get(sname, "custom")
    # Names are unique across the suites (v1's too), so a suite scenario is found by name.
    sc = get_scenario(sname) if split != "custom" and sname in SCENARIOS else None
    if sc is not None:
        c = sc.contour.sample(1500)
    else:
        pds = [per[sname]["pd"] for per in trajs.values() if "pd" in per.get(sname, {})]
        c = np.asarray(pds[0])[0] if pds else None
    if c is not None:
        a_path.plot(c[:, 0], c[:, 1], "k--", lw=1.5, label="contour")
    t_zoom, zoom_vals = None, []
    for mname, per in trajs.items():
        if sname not in per:
            continue
        tr = per[sname]
        t = np.asarray(tr["t"])
        if t_zoom is None:
            t_zoom = zoom_start(t, None if sc is None else sc.horizon_s)
        eps = 1e3 * tr["eps"][0]
        late = t >= t_zoom
        a_path.plot(tr["p"][0, :, 0], tr["p"][0, :, 1], lw=1, label=mname)
        a_eps.plot(t, eps, lw=1, label=mname)
        a_zoom.plot(t[late], eps[late], lw=1, label=mname)
        zoom_vals.append(eps[late])
        e = np.linalg.norm(tr["q"][0] - tr["qd"][0], axis=1)
        a_joint.plot(t, 1e3 * np.maximum(e, 1e-12), lw=1, label=mname)
    if zoom_vals:
        v = np.concatenate(zoom_vals)
        v = v[np.isfinite(v)]
        if v.size:
            lim = 1.1 * float(np.max(np.abs(v))) or 1.0
            a_zoom.set_ylim(-lim, lim)
    a_path.set_aspect("equal")
    a_path.set_title("tip path")
    a_eps.set_title("exact contour error [mm], whole episode")
    a_zoom.set_title(f"exact contour error [mm] from t = {t_zoom or 0:g} s (after the transient)")
    a_joint.set_yscale("log")
    a_joint.set_title("joint error norm [mrad], log axis")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    for ax in (a_eps, a_zoom, a_joint):
        ax.set_xlabel("t [s]")
    a_path.legend(fontsize=7)
    fig.suptitle(
        f"{sname} ({split} split): one episode, seed {seed}, raw units (not relative)",
        fontsize=11,
    )
    fig.tight_layout()
    name = f"traces_{sname}.png"
    save(fig, out / name)
    plt.close(fig)
    return name, (
        f"one episode of {sname} (seed {seed}) per method: tip path, contour error (whole "
        f"episode and zoomed from t = {t_zoom or 0:g} s), joint error norm on a log axis"
    )


_PAPER_CAPTIONS = {
    "fig6_joint_tracking.png": "the paper's Fig. 6 (joint tracking) on `paper`, the four "
    "controllers with Table 1 gains, one episode",
    "fig7_joint_error.png": "the paper's Fig. 7 (joint tracking error) on `paper`",
    "fig8_contour.png": "the paper's Fig. 8 (tip path and contour error) on `paper`",
}


def plot_all(
    summary: dict, scores: dict, trajs: dict, out: Path, paper_results, seed: int = 0
) -> list[tuple[str, str]]:
    """Write every plot into ``out``; returns ``(file name, caption)`` per plot written.

    ``scores`` is accepted for callers that pass it (the plots read the summary); ``seed`` is
    the seed of the recorded episodes in ``trajs``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from contour_env.bench.paper import _save_atomic, plot_figures

    out = Path(out)
    written = []
    if paper_results:
        for p in plot_figures(paper_results, get_scenario("paper"), out):
            written.append((p.name, _PAPER_CAPTIONS.get(p.name, "the paper scenario")))
    written.append(_bar(plt, summary, out, _save_atomic))
    written.append(_pareto(plt, summary, out, _save_atomic))
    vs_base = _vs_base(plt, summary, out, _save_atomic)
    if vs_base is not None:
        written.append(vs_base)
    splits = {r["scenario"]: r["split"] for r in summary.get("per_scenario", ())}
    for sname in sorted({s for m in trajs.values() for s in m}):
        written.append(_traces(plt, sname, trajs, out, _save_atomic, seed, splits.get(sname)))
    return written
