"""Joint space: the joint reference of a contour (inverse kinematics and its derivatives) and
the reachability check of a contour for an arm."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from contour_env.model.contours.base import Contour, _as_times, _positive
from contour_env.model.plant import TwoLinkArm

__all__ = ["joint_reference", "check_reachable"]


# ---------------------------------------------------------------------- joint space
def joint_reference(
    arm: TwoLinkArm, contour: Contour, t: ArrayLike, elbow: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint-space reference ``(qd, dqd, ddqd)`` of ``contour`` at time(s) ``t``.

    ``qd = IK(p_d)`` (with the arm's ``elbow`` branch), ``dqd = J^-1 v_d`` and
    ``ddqd = J^-1 (a_d - Jdot dqd)``, the 2x2 systems solved in closed form. Shapes (2,) for a
    float ``t``, (T, 2) for ``t`` of shape (T,). ``qd[..., 0]`` is wrapped into [-pi, pi) as by
    ``inverse_kinematics`` (a contour crossing the negative x axis gives a 2 pi jump there).

    Raises:
        ValueError: if a reference point is unreachable or the Jacobian is singular there.
    """
    tb, single = _as_times(t)
    p, v, a = contour.reference(tb)
    q = arm.inverse_kinematics(p, elbow=elbow)
    jac = arm.jacobian(q)
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    par = arm.params
    bad = np.abs(det) <= 1e-9 * par.L1 * par.L2
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(
            f"joint_reference: the arm is singular (q2 = {q[i, 1]:.6g} rad) at t = {tb[i]:.6g} s, "
            f"point {p[i].tolist()} of {contour.name}"
        )

    def solve(rhs: np.ndarray) -> np.ndarray:
        x0 = (jac[:, 1, 1] * rhs[:, 0] - jac[:, 0, 1] * rhs[:, 1]) / det
        x1 = (jac[:, 0, 0] * rhs[:, 1] - jac[:, 1, 0] * rhs[:, 0]) / det
        return np.stack([x0, x1], axis=1)

    dq = solve(v)
    jdot = arm.jacobian_dot(q, dq)
    ddq = solve(a - np.einsum("nij,nj->ni", jdot, dq))
    if single:
        return q[0], dq[0], ddq[0]
    return q, dq, ddq


def check_reachable(
    arm: TwoLinkArm,
    contour: Contour,
    elbow: int = 1,
    margin: float = 0.0,
    singular_margin: float = 0.05,
) -> None:
    """Reject a contour the arm cannot follow, when the scenario is built.

    Every point of the path (exactly for polylines and circles, by refined dense search for
    curves) must lie in the annulus ``|L1 - L2| + margin <= |p| <= L1 + L2 - margin`` and give
    ``singular_margin <= |q2| <= pi - singular_margin``, i.e. stay that far from the singular
    elbow angles 0 and pi. ``|q2|`` depends only on |p|, so the test is on the path's radius
    range and ``elbow`` (validated) gives the same answer for +1 and -1.

    Raises:
        ValueError: naming the contour, the offending point, its distance from the base and
            the arm's reach.
    """
    if elbow not in (1, -1):
        raise ValueError(f"elbow must be +1 or -1, got {elbow!r}")
    margin = _positive(margin, "margin", allow_zero=True)
    singular_margin = _positive(singular_margin, "singular_margin", allow_zero=True)
    if singular_margin >= math.pi / 2:
        raise ValueError(f"singular_margin must be < pi/2 rad, got {singular_margin!r}")
    par = arm.params
    lo, hi = par.reach

    def radius_at(q2: float) -> float:
        return math.sqrt(max(par.L1**2 + par.L2**2 + 2 * par.L1 * par.L2 * math.cos(q2), 0.0))

    r_lo = max(lo + margin, radius_at(math.pi - singular_margin))
    r_hi = min(hi - margin, radius_at(singular_margin))
    rmin, pmin, rmax, pmax = contour._radius_extremes()
    for r, pt in ((rmin, pmin), (rmax, pmax)):
        if r_lo - 1e-12 <= r <= r_hi + 1e-12:
            continue
        if r < lo or r > hi:
            why = "outside the arm's reach"
        elif r < lo + margin or r > hi - margin:
            why = f"within margin={margin:g} m of the edge of the reach"
        else:
            c2 = (r * r - par.L1**2 - par.L2**2) / (2 * par.L1 * par.L2)
            q2 = math.acos(min(max(c2, -1.0), 1.0))
            why = (
                f"too close to a singular elbow angle (|q2| = {q2:.4g} rad, "
                f"singular_margin={singular_margin:g} rad from 0 or pi)"
            )
        raise ValueError(
            f"contour {contour.name!r}: point [{pt[0]:.6g}, {pt[1]:.6g}] at distance {r:.6g} m "
            f"from the base is {why}; usable radii [{r_lo:.6g}, {r_hi:.6g}] m, arm reach "
            f"[|L1-L2|, L1+L2] = [{lo:.6g}, {hi:.6g}] m"
        )
