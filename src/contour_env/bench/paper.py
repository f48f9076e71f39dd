"""The paper scenario side by side with the paper's Table 2, and its Figs. 6 to 8.

``run_paper_table()`` is the function the leaderboard reuses; ``python eval/paper.py`` (or
``python -m contour_env.bench.paper``) prints the table and writes the figures.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np

from contour_env.control.laws import CONTROLLERS, make_controller
from contour_env.engine import SimResult, simulate
from contour_env.learn.atomic import folder_problem, write_atomic
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import Scenario, get_scenario

__all__ = ["PAPER_TABLE2", "PAPER_IMPROVEMENT", "run_paper_table", "improvements", "main"]

log = logging.getLogger(__name__)

#: Table 2 of the paper: RMS of joint 1 [rad], joint 2 [rad] and contour [m].
PAPER_TABLE2 = {
    "PID": (0.0461, 0.0826, 0.0076),
    "NTSMC": (0.0467, 0.0715, 0.0051),
    "ANTSMC": (0.0387, 0.0651, 0.0044),
    "CCCANTSMC": (0.0297, 0.0482, 0.0029),
}
#: The paper's claimed contour improvement of CCCANTSMC over each other controller [%].
PAPER_IMPROVEMENT = {"PID": 61.8, "NTSMC": 43.1, "ANTSMC": 34.1}


def run_paper_table(
    scenario: Scenario | str = "paper",
    controllers: tuple[str, ...] = tuple(CONTROLLERS),
    record: bool = True,
    controller_params: dict[str, dict] | None = None,
    engine: str = "auto",
) -> dict[str, SimResult]:
    """Run each controller (Table 1 gains unless overridden) on the scenario, one episode.

    ``engine`` as in :func:`contour_env.engine.make_sim`: "auto" (the compiled simulator where
    it supports the scenario, the same episode as numpy's to ~1e-15) or "numpy".
    """
    sc = get_scenario(scenario)
    model = TwoLinkArm(sc.params)
    out = {}
    for name in controllers:
        ctrl = make_controller(name, model, sc.dt, **(controller_params or {}).get(name, {}))
        out[name] = simulate(sc, ctrl, seeds=[0], record=record, engine=engine)
    return out


def improvements(results: dict[str, SimResult], best: str = "CCCANTSMC") -> dict[str, float]:
    """Contour-RMS improvement of ``best`` over each other controller [%]."""
    ref = float(results[best].metrics["contour_rms"][0])
    return {
        name: 100.0 * (1.0 - ref / float(r.metrics["contour_rms"][0]))
        for name, r in results.items()
        if name != best
    }


def table_rows(results: dict[str, SimResult]) -> list[dict]:
    rows = []
    imp = improvements(results) if "CCCANTSMC" in results else {}
    for name, r in results.items():
        m = r.metrics
        paper = PAPER_TABLE2.get(name)
        rows.append(
            {
                "controller": name,
                "joint1_rms": float(m["joint1_rms"][0]),
                "joint2_rms": float(m["joint2_rms"][0]),
                "contour_rms": float(m["contour_rms"][0]),
                "paper_joint1": paper[0] if paper else None,
                "paper_joint2": paper[1] if paper else None,
                "paper_contour": paper[2] if paper else None,
                "improvement_pct": imp.get(name),
                "paper_improvement_pct": PAPER_IMPROVEMENT.get(name),
            }
        )
    return rows


def print_table(results: dict[str, SimResult], title: str = "paper scenario vs Table 2") -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    def f(x, nd=4):
        return "-" if x is None else f"{x:.{nd}f}"

    table = Table(title=escape(title))
    for col in (
        "controller",
        "joint 1 RMS [rad]",
        "paper",
        "joint 2 RMS [rad]",
        "paper",
        "contour RMS [m]",
        "paper",
        "CCCANTSMC gain [%]",
        "paper",
    ):
        table.add_column(escape(col), justify="right" if col != "controller" else "left")
    for r in table_rows(results):
        table.add_row(
            r["controller"],
            f(r["joint1_rms"]),
            f(r["paper_joint1"]),
            f(r["joint2_rms"]),
            f(r["paper_joint2"]),
            f(r["contour_rms"], 5),
            f(r["paper_contour"]),
            f(r["improvement_pct"], 1),
            f(r["paper_improvement_pct"], 1),
        )
    Console(width=max(Console().width, 120)).print(table)


def _save_atomic(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda p: fig.savefig(p, dpi=110, format="png"))


#: The figures :func:`plot_figures` writes, in its order.
FIGURES = ("fig6_joint_tracking.png", "fig7_joint_error.png", "fig8_contour.png")


def plot_figures(results: dict[str, SimResult], scenario: Scenario, out_dir: Path) -> list[Path]:
    """The paper's Fig. 6 (joint tracking), Fig. 7 (joint errors), Fig. 8 (tip path)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    paths = []
    any_r = next(iter(results.values()))
    t = any_r.trajectories["t"]
    fault_t = None
    fault = any_r.trajectories["fault"][0]
    if fault.any():
        fault_t = t[int(np.argmax(fault))]

    for fig_no, what in ((6, "tracking"), (7, "error")):
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for j, ax in enumerate(axes):
            if what == "tracking":
                ax.plot(t, any_r.trajectories["qd"][0, :, j], "k--", lw=1.5, label="reference")
            for name, r in results.items():
                tr = r.trajectories
                y = tr["q"][0, :, j] - (tr["qd"][0, :, j] if what == "error" else 0.0)
                ax.plot(t, y, lw=1, label=name)
            if fault_t is not None:
                ax.axvline(fault_t, color="grey", ls=":", lw=1)
            ax.set_ylabel(f"joint {j + 1} {'angle' if what == 'tracking' else 'error'} [rad]")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8, ncol=3)
        axes[-1].set_xlabel("t [s]")
        title = "joint tracking" if what == "tracking" else "joint tracking error"
        fig.suptitle(f"Fig. {fig_no}: {title} ({scenario.name})")
        fig.tight_layout()
        path = out_dir / FIGURES[fig_no - 6]
        _save_atomic(fig, path)
        plt.close(fig)
        paths.append(path)

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    c = scenario.contour.sample(2000)
    ax.plot(c[:, 0], c[:, 1], "k--", lw=1.5, label="contour")
    for name, r in results.items():
        p = r.trajectories["p"][0]
        ax.plot(p[:, 0], p[:, 1], lw=1, label=name)
        ax2.plot(t, 1e3 * r.trajectories["eps"][0], lw=1, label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("exact contour error [mm]")
    ax2.grid(alpha=0.3)
    if fault_t is not None:
        ax2.axvline(fault_t, color="grey", ls=":", lw=1)
    fig.suptitle(f"Fig. 8: end-effector path and contour error ({scenario.name})")
    fig.tight_layout()
    path = out_dir / FIGURES[2]
    _save_atomic(fig, path)
    plt.close(fig)
    paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python eval/paper.py",
        description="Run PID, NTSMC, ANTSMC and CCCANTSMC on the paper scenario and print "
        "Table 2 beside the paper's numbers; write Figs. 6-8 as PNG.",
    )
    ap.add_argument("--scenario", default="paper", help="scenario name (default: paper)")
    ap.add_argument("--out", help="folder for the PNG figures (default: out/paper)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--force", action="store_true", help="replace the figures of an earlier run")
    args = ap.parse_args(argv)
    try:
        sc = get_scenario(args.scenario)
    except ValueError as exc:
        print(f"error: --scenario: {exc}", file=sys.stderr)
        return 2
    if args.no_plots and args.out is not None:
        print(
            f"error: --out {args.out} names the figures' folder and --no-plots writes no figures; "
            "drop one of them",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out or "out/paper")
    problem = None if args.no_plots else folder_problem(out)  # checked before the four runs
    if problem is not None:
        print(f"error: --out {out}: {problem}", file=sys.stderr)
        return 2
    there = [] if args.no_plots or args.force else [f for f in FIGURES if (out / f).exists()]
    if there:
        print(
            f"error: --out {out}: {', '.join(there)} exist(s) from an earlier run; pass --force "
            "to replace them",
            file=sys.stderr,
        )
        return 2
    results = run_paper_table(sc, record=not args.no_plots)
    print_table(results, title=f"{sc.name}: ours vs the paper's Table 2")
    order = sorted(results, key=lambda k: results[k].metrics["contour_rms"][0])
    print("contour RMS ordering (best first): " + " < ".join(order))
    if not args.no_plots:
        for p in plot_figures(results, sc, out):
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
