"""The leaderboard's PNG plots (matplotlib, Agg backend, each file written atomically)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contour_env.model.scenarios import SPLITS, get_scenario

__all__ = ["plot_all"]

#: The seed whose run the trace plots show (the first of the leaderboard's seeds).
trajs_seed = 0


def plot_all(summary: dict, scores: dict, trajs: dict, out: Path, paper_results) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from contour_env.bench.paper import _save_atomic, plot_figures

    paths = []
    if paper_results:
        paths += plot_figures(paper_results, get_scenario("paper"), out)
    agg = [r for r in summary["aggregate"] if r["group"] == "all"]
    agg.sort(key=lambda r: r["contour_rms"])
    names = [r["method"] for r in agg]
    mean = np.array([r["contour_rms"] for r in agg]) * 1e3
    err = (
        np.array(
            [
                [r["contour_rms"] - r["contour_rms_lo"], r["contour_rms_hi"] - r["contour_rms"]]
                for r in agg
            ]
        ).T
        * 1e3
    )
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.bar(names, mean, yerr=err, capsize=4, color="tab:blue")
    ax.set_ylabel("contour RMS [mm], mean over scenarios")
    ax.set_title("contour RMS with 95 % bootstrap intervals")
    ax.grid(axis="y", alpha=0.3)
    fig.autofmt_xdate(rotation=20)
    fig.tight_layout()
    p = out / "bar_contour_rms.png"
    _save_atomic(fig, p)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(figsize=(7, 5))
    for r in agg:
        ax.errorbar(
            r["chattering"] * 1e-3,
            r["contour_rms"] * 1e3,
            yerr=[
                [1e3 * (r["contour_rms"] - r["contour_rms_lo"])],
                [1e3 * (r["contour_rms_hi"] - r["contour_rms"])],
            ],
            fmt="o",
            capsize=3,
            label=r["method"],
        )
    ax.set_xlabel("chattering [kN m / s] (lower is smoother)")
    ax.set_ylabel("contour RMS [mm]")
    ax.set_title("accuracy against smoothness (Pareto view)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / "pareto_contour_vs_chattering.png"
    _save_atomic(fig, p)
    plt.close(fig)
    paths.append(p)

    # Per-method paths and errors over time on every recorded scenario.
    for sname in sorted({s for m in trajs.values() for s in m}):
        fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
        sc = get_scenario(sname) if sname in SPLITS else None
        if sc is not None:
            c = sc.contour.sample(1500)
            axes[0].plot(c[:, 0], c[:, 1], "k--", lw=1.5, label="contour")
        for mname, per in trajs.items():
            if sname not in per:
                continue
            tr = per[sname]
            axes[0].plot(tr["p"][0, :, 0], tr["p"][0, :, 1], lw=1, label=mname)
            axes[1].plot(tr["t"], 1e3 * tr["eps"][0], lw=1, label=mname)
            e = tr["q"][0] - tr["qd"][0]
            axes[2].plot(tr["t"], 1e3 * np.linalg.norm(e, axis=1), lw=1, label=mname)
        axes[0].set_aspect("equal")
        axes[0].set_title(f"{sname}: tip path (seed {trajs_seed})")
        axes[1].set_title("exact contour error [mm]")
        axes[2].set_title("joint error norm [mrad]")
        for ax in axes:
            ax.grid(alpha=0.3)
        axes[1].set_xlabel("t [s]")
        axes[2].set_xlabel("t [s]")
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        p = out / f"traces_{sname}.png"
        _save_atomic(fig, p)
        plt.close(fig)
        paths.append(p)
    return paths
