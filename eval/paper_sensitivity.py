"""How the paper-scenario comparison moves with the choices the paper leaves open.

Prints three tables (contour RMS [m] per controller):
1. the torque limit of the paper scenario (the paper gives none; docs/model.md, README);
2. the cross-coupling gains Kp, Kd of CCCANTSMC scaled up from Table 1's 500 / 100;
3. the RMS over t >= 0.5 s only, i.e. without the initial transient from q(0) = [0.3, 0.3].

    python eval/paper_sensitivity.py

Progress goes to stderr (a plain line every 10 s when stderr is not a terminal).
"""

from __future__ import annotations

import argparse

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from contour_env.bench.paper import run_paper_table
from contour_env.bench.runtime import Progress
from contour_env.control.laws import CONTROLLERS
from contour_env.model.scenarios import get_scenario
from contour_env.model.world import ActuatorSpec


def _table(title, header, rows):
    t = Table(title=escape(title))
    for h in header:
        t.add_column(escape(h), justify="right")
    for r in rows:
        t.add_row(*r)
    Console(width=120).print(t)


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(
        prog="python eval/paper_sensitivity.py",
        description=__doc__.split("\n\n")[0] + " Takes no options.",
    ).parse_args(argv)
    base = get_scenario("paper")
    names = tuple(CONTROLLERS)
    bar = Progress(11, "paper_sensitivity: runs").start()

    rows = []
    for limit in (100.0, 300.0, 1000.0, 5000.0):
        sc = base.replace(actuator=ActuatorSpec(torque_limit_nm=limit))
        res = run_paper_table(sc, record=False)
        bar.advance()
        c = {k: float(v.metrics["contour_rms"][0]) for k, v in res.items()}
        best = min(c, key=c.get)
        rows.append([f"{limit:g}", *[f"{c[k]:.5f}" for k in names], best])
    _table("contour RMS [m] vs torque limit [N m]", ["limit", *names, "best"], rows)

    rows = []
    for kp_scale, kd_scale in ((1, 1), (1, 0), (100, 0), (1000, 0), (1000, 10), (1000, 1000)):
        params = {"CCCANTSMC": {"kp_c": 500.0 * kp_scale, "kd_c": 100.0 * kd_scale}}
        res = run_paper_table(
            base, controllers=("ANTSMC", "CCCANTSMC"), record=False, controller_params=params
        )
        bar.advance()
        a = float(res["ANTSMC"].metrics["contour_rms"][0])
        c = float(res["CCCANTSMC"].metrics["contour_rms"][0])
        rows.append(
            [
                f"{500 * kp_scale:g}",
                f"{100 * kd_scale:g}",
                f"{a:.5f}",
                f"{c:.5f}",
                f"{100 * (1 - c / a):+.1f}",
            ]
        )
    _table("cross-coupling gains of CCCANTSMC", ["Kp", "Kd", "ANTSMC", "CCCANTSMC", "gain %"], rows)

    res = run_paper_table(base, record=True)
    bar.advance()
    bar.stop()
    rows = []
    for k, r in res.items():
        tr = r.trajectories
        late = tr["t"] >= 0.5
        e = tr["q"][0, late] - tr["qd"][0, late]
        rows.append(
            [
                k,
                *[f"{x:.5f}" for x in np.sqrt(np.mean(e**2, axis=0))],
                f"{np.sqrt(np.mean(tr['eps'][0, late] ** 2)):.6f}",
            ]
        )
    _table(
        "RMS over t >= 0.5 s (after the initial transient)",
        ["controller", "joint 1 [rad]", "joint 2 [rad]", "contour [m]"],
        rows,
    )


if __name__ == "__main__":
    main()
