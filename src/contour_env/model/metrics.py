"""The one definition of every score. Everything else (env, leaderboard, tests) uses it.

Whole-trajectory functions take a leading batch axis (N, T, ...) or a single run (T, ...);
``OnlineMetrics`` accumulates the same quantities tick by tick in O(N) memory and gives the
same numbers (to rounding), so a batch of thousands of episodes never stores trajectories.

Definitions (eq. 46 of the paper for the RMS):

* joint RMS: sqrt(mean_k e_j(k)^2) per joint j, e = q - q_d [rad];
* contour RMS and max: of the exact signed distance from the tip to the contour [m];
* torque RMS: sqrt(mean_k tau_j(k)^2) per joint [N m] of the applied torque;
* chattering: total variation of the applied torque per second,
  sum_k |tau_j(k+1) - tau_j(k)| / (T dt) [N m / s], per joint;
* saturation share (``saturation_share``, in [0, 1]): the fraction of ticks at which the drive's
  command was at its torque limit on either joint, i.e. the command before the clip had
  |tau_cmd_j| >= limit_j. It is reported only where the engine passes ``saturated`` (the clip's
  input is not visible from the applied torque once a drive lag filters it); it is not in
  ``METRIC_NAMES``, so a result without it is still complete.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "joint_rms",
    "contour_rms",
    "contour_max",
    "torque_rms",
    "chattering",
    "saturation_share",
    "summarize",
    "OnlineMetrics",
    "METRIC_NAMES",
]

METRIC_NAMES = (
    "joint1_rms",
    "joint2_rms",
    "contour_rms",
    "contour_max",
    "torque_rms",
    "chattering",
)


def _batched(x: np.ndarray, core_ndim: int) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=float)
    if a.ndim == core_ndim:
        return a[None], True
    if a.ndim == core_ndim + 1:
        return a, False
    raise ValueError(f"expected an array with {core_ndim} or {core_ndim + 1} dims, got {a.shape}")


def _ret(a: np.ndarray, single: bool):
    return a[0] if single else a


def joint_rms(e: np.ndarray) -> np.ndarray:
    """Per-joint RMS of the joint error, e of shape (T, 2) or (N, T, 2) -> (2,) or (N, 2)."""
    a, single = _batched(e, 2)
    return _ret(np.sqrt(np.mean(a * a, axis=1)), single)


def contour_rms(eps: np.ndarray) -> np.ndarray:
    """RMS of the contour error, eps of shape (T,) or (N, T) -> () or (N,)."""
    a, single = _batched(eps, 1)
    return _ret(np.sqrt(np.mean(a * a, axis=1)), single)


def contour_max(eps: np.ndarray) -> np.ndarray:
    """Largest absolute contour error, (T,) or (N, T) -> () or (N,)."""
    a, single = _batched(eps, 1)
    return _ret(np.max(np.abs(a), axis=1), single)


def torque_rms(tau: np.ndarray) -> np.ndarray:
    """Per-joint RMS of the applied torque, (T, 2) or (N, T, 2) -> (2,) or (N, 2)."""
    a, single = _batched(tau, 2)
    return _ret(np.sqrt(np.mean(a * a, axis=1)), single)


def chattering(tau: np.ndarray, dt: float) -> np.ndarray:
    """Total variation of the torque per second, (T, 2) or (N, T, 2) -> (2,) or (N, 2)."""
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt!r}")
    a, single = _batched(tau, 2)
    tv = np.sum(np.abs(np.diff(a, axis=1)), axis=1)
    return _ret(tv / (a.shape[1] * dt), single)


def saturation_share(saturated: np.ndarray) -> np.ndarray:
    """Fraction of ticks at the torque limit on either joint: ``saturated`` (T,) or (N, T) of
    bools (one per tick), or (T, 2) / (N, T, 2) (one per joint) -> () or (N,)."""
    a = np.asarray(saturated, dtype=bool)
    if a.ndim >= 2 and a.shape[-1] == 2 and a.ndim in (2, 3):
        a = np.any(a, axis=-1)
    b, single = _batched(a, 1)
    return _ret(np.mean(b, axis=1), single)


def summarize(
    e: np.ndarray,
    eps: np.ndarray,
    tau: np.ndarray,
    dt: float,
    saturated: np.ndarray | None = None,
) -> dict:
    """All scores of whole trajectories as a dict of arrays of shape (N,) (or scalars);
    ``saturation_share`` too when ``saturated`` (per tick, as for :func:`saturation_share`)
    is given."""
    jr = joint_rms(e)
    tr = torque_rms(tau)
    ch = chattering(tau, dt)
    return {
        "joint1_rms": jr[..., 0],
        "joint2_rms": jr[..., 1],
        "contour_rms": contour_rms(eps),
        "contour_max": contour_max(eps),
        # One figure per run: RMS over both joints, and chattering summed over the joints.
        "torque_rms": np.sqrt(np.mean(tr * tr, axis=-1)),
        "chattering": np.sum(ch, axis=-1),
    } | ({} if saturated is None else {"saturation_share": saturation_share(saturated)})


class OnlineMetrics:
    """Running sums for the scores of ``summarize``, O(N) memory for N episodes.

    ``sat`` counts the ticks at the torque limit; an engine that passes ``saturated`` to
    :meth:`update` (or, for a compiled kernel, adds to ``sat`` in place and sets
    ``sat_known = True``) gets ``saturation_share`` in :meth:`result`.
    """

    def __init__(self, n: int, dt: float) -> None:
        self.n, self.dt = n, dt
        self.count = 0
        self.e2 = np.zeros((n, 2))
        self.eps2 = np.zeros(n)
        self.eps_max = np.zeros(n)
        self.tau2 = np.zeros((n, 2))
        self.tv = np.zeros((n, 2))
        self.sat = np.zeros(n)
        self.sat_known = False
        self._last_tau: np.ndarray | None = None

    def update(
        self,
        e: np.ndarray,
        eps: np.ndarray,
        tau: np.ndarray,
        saturated: np.ndarray | None = None,
    ) -> None:
        """Add one tick: e (n, 2), eps (n,), tau (n, 2); ``saturated`` (n,) or (n, 2) bools:
        the command was at the torque limit (on either joint)."""
        self.count += 1
        if saturated is not None:
            s = np.asarray(saturated, dtype=bool)
            self.sat += np.any(s, axis=1) if s.ndim == 2 else s
            self.sat_known = True
        self.e2 += e * e
        self.eps2 += eps * eps
        np.maximum(self.eps_max, np.abs(eps), out=self.eps_max)
        self.tau2 += tau * tau
        if self._last_tau is not None:
            self.tv += np.abs(tau - self._last_tau)
        self._last_tau = np.array(tau, dtype=float)

    def result(self) -> dict:
        if self.count == 0:
            raise ValueError("OnlineMetrics.result() needs at least one update")
        c = self.count
        jr = np.sqrt(self.e2 / c)
        tr = np.sqrt(self.tau2 / c)
        return {
            "joint1_rms": jr[:, 0],
            "joint2_rms": jr[:, 1],
            "contour_rms": np.sqrt(self.eps2 / c),
            "contour_max": self.eps_max.copy(),
            "torque_rms": np.sqrt(np.mean(tr * tr, axis=-1)),
            "chattering": np.sum(self.tv / (c * self.dt), axis=-1),
        } | ({"saturation_share": self.sat / c} if self.sat_known else {})
