"""How the paper-scenario comparison moves with the choices the paper leaves open.

Prints seven tables (contour RMS [m] per controller):
1. the torque limit of the paper scenario (the paper gives none; docs/model.md, README);
2. the cross-coupling gains Kp, Kd of CCCANTSMC scaled up from Table 1's 500 / 100;
3. the RMS over t >= 0.5 s only, i.e. without the initial transient from q(0) = [0.3, 0.3];
4. the RMS over the fault window t >= 1.5 s, with the fault (`paper`) and without it
   (`paper_nofault`), beside what the paper says of it;
5. the order of the switching gain and M: eq. 21/24 print M (k (s|s| + sgn(s)|s|^mu)), the
   law every sliding-mode controller here uses, eq. 45 prints k (M s|s| + M sgn(s)|s|^mu);
   with upsilon = (50, 165) the two differ (run on the numpy engine, a variant of this script);
6. NTSMC's fixed switching gain: eq. 21 adds the unknown K and its bound ||K||max, which the
   NTSMC here takes as 0 (``k_bound``); other bounds beside ANTSMC's adaptive one;
7. the ``NONSINGULAR`` exponents (alpha/beta = 7/5, eta = 1.5) beside Table 1's.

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
from contour_env.control import laws
from contour_env.control.laws import CONTROLLERS, NONSINGULAR
from contour_env.engine import simulate
from contour_env.model.plant import TwoLinkArm
from contour_env.model.scenarios import get_scenario
from contour_env.model.world import ActuatorSpec

SMC = ("NTSMC", "ANTSMC", "CCCANTSMC")


def gain_outside_m(cls: type) -> type:
    """``cls`` (a sliding-mode law) with eq. 45's order of the switching term,
    k (M sw(s)) in place of M (k sw(s)): for table 5 only, on the numpy engine (the compiled
    one knows the laws by kind and would run the package's order)."""

    class Outer(cls):
        def compute(self, q, dq, ref):
            p = self.p
            e, de = q - ref.qd, dq - ref.dqd
            s = de + self.c1 * laws.sig(e, p.alpha / p.beta) + self.c2 * laws.sig(e, p.eta)
            if self.adaptive:  # K_hat before this tick's update, as compute reads it
                k_norm = np.max(np.abs(self.k_hat), axis=1, keepdims=True)
            else:
                k_norm = np.full((self.n, 1), p.k_bound)
            k = k_norm + np.asarray(self.upsilon)
            m = self.model.mass_matrix(q)
            sw = self._switch(s)
            tau = super().compute(q, dq, ref)  # ... - M (k sw)
            return tau + np.einsum("nij,nj->ni", m, k * sw) - k * np.einsum("nij,nj->ni", m, sw)

    Outer.__name__ = f"{cls.__name__}_eq45_order"
    return Outer


def _window_rms(res, t0: float) -> dict[str, float]:
    out = {}
    for k, r in res.items():
        tr = r.trajectories
        out[k] = float(np.sqrt(np.mean(tr["eps"][0, tr["t"] >= t0] ** 2)))
    return out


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
    bar = Progress(23, "paper_sensitivity: runs").start()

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
    nofault = run_paper_table("paper_nofault", record=True)
    bar.advance()
    model = TwoLinkArm(base.params)
    order = {}
    for name in SMC:
        for key, cls in (("eq. 24", getattr(laws, name)), ("eq. 45", None)):
            cls = cls or gain_outside_m(getattr(laws, name))
            r = simulate(base, cls(model, base.dt), seeds=[0], engine="numpy")
            order[name, key] = {m: float(r.metrics[m][0]) for m in r.metrics}
            bar.advance()
    bounds = {}
    for k_bound in (0.0, 25.0, 50.0, 100.0):
        r = run_paper_table(
            base, ("NTSMC",), record=False, controller_params={"NTSMC": {"k_bound": k_bound}}
        )
        bounds[k_bound] = float(r["NTSMC"].metrics["contour_rms"][0])
        bar.advance()
    nonsingular = run_paper_table(
        base, SMC, record=False, controller_params={k: dict(NONSINGULAR) for k in SMC}
    )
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

    late, late_nf = _window_rms(res, 1.5), _window_rms(nofault, 1.5)
    rows = [[k, f"{late[k]:.7f}", f"{late_nf[k]:.7f}", f"{late[k] / late_nf[k]:.3f}"] for k in res]
    _table(
        "contour RMS [m] over the fault window t >= 1.5 s (the paper: PID 'decreases "
        "remarkably', NTSMC 'converges after a slight fluctuation')",
        ["controller", "paper (fault)", "paper_nofault", "ratio"],
        rows,
    )

    rows = []
    for name in SMC:
        a, b = order[name, "eq. 24"], order[name, "eq. 45"]
        rows.append([name, *[f"{a[m]:.5f} / {b[m]:.5f}" for m in ("joint1_rms", "joint2_rms")]])
        rows[-1].append(f"{a['contour_rms']:.5f} / {b['contour_rms']:.5f}")
    _table(
        "the switching term: M (k sw) (eq. 24, ours) / k (M sw) (eq. 45 as printed)",
        ["controller", "joint 1 [rad]", "joint 2 [rad]", "contour [m]"],
        rows,
    )

    ant = float(res["ANTSMC"].metrics["contour_rms"][0])
    rows = [[f"{b:g}", f"{c:.5f}", f"{ant:.5f}"] for b, c in bounds.items()]
    _table(
        "NTSMC's fixed bound ||K||max (k_bound; 0 here, the paper's K unknown) beside ANTSMC",
        ["k_bound [N m]", "NTSMC", "ANTSMC"],
        rows,
    )

    rows = [
        [k, f"{float(res[k].metrics['contour_rms'][0]):.5f}",
         f"{float(v.metrics['contour_rms'][0]):.5f}"]
        for k, v in nonsingular.items()
    ]  # fmt: skip
    _table(
        "Table 1's exponents (a/b = 3/5, eta = 0.5) / NONSINGULAR (a/b = 7/5, eta = 1.5), contour "
        "RMS [m]",
        ["controller", "Table 1", "NONSINGULAR"],
        rows,
    )


if __name__ == "__main__":
    main()
