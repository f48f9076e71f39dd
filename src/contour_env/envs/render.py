"""Headless numpy rasteriser for the contour-tracking environment (``render_mode="rgb_array"``).

One frame shows the contour (grey), the path the tip has traced since the reset (blue), the
arm (dark links, black joints, green tip), the reference point p_d(t) (red disk under the tip)
and, while a fault is active, a red border. The view is a square around the contour, the base
and the elbow positions along the reference, so the arm stays in view while it tracks. The
static part (background and contour) is drawn once per environment.
"""

from __future__ import annotations

import numbers

import numpy as np

from contour_env.model.contours import Contour
from contour_env.model.plant import ArmParams

__all__ = ["ArmRenderer"]

#: The frame sizes drawn [px] (the env's ``render_size`` takes the same range).
MIN_SIZE, MAX_SIZE = 32, 4096

_WHITE = (255, 255, 255)
_CONTOUR = (190, 190, 190)
_PATH = (30, 110, 220)
_LINK = (60, 60, 70)
_JOINT = (0, 0, 0)
_REF = (220, 30, 30)
_TIP = (20, 160, 60)
_FAULT = (220, 30, 30)


def _disk(radius: int) -> np.ndarray:
    r = int(radius)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    keep = xx * xx + yy * yy <= r * r + r
    return np.stack([xx[keep], yy[keep]], axis=1)


class ArmRenderer:
    """Draws frames of one arm tracking one contour.

    Args:
        params: the arm (link lengths).
        contour: the reference path.
        qd: joint reference on the tick grid (K, 2), to frame the elbow positions.
        size: image width and height [px], an integer in [32, 4096] (the env's
            ``render_size``); anything else raises ValueError naming it.
    """

    def __init__(self, params: ArmParams, contour: Contour, qd: np.ndarray, size: int = 400):
        if (
            isinstance(size, bool)
            or not isinstance(size, numbers.Integral)
            or not MIN_SIZE <= size <= MAX_SIZE
        ):
            raise ValueError(
                f"size must be an integer in [{MIN_SIZE}, {MAX_SIZE}] px, got {size!r}"
            )
        self.size = int(size)
        self.L1, self.L2 = params.L1, params.L2
        path = contour.sample(600)
        step = max(1, len(qd) // 200)
        elbows = self.L1 * np.stack([np.cos(qd[::step, 0]), np.sin(qd[::step, 0])], axis=1)
        pts = np.vstack([path, elbows, [[0.0, 0.0]]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = 0.5 * (lo + hi)
        half = 0.5 * float(np.max(hi - lo)) + 0.04 * (self.L1 + self.L2)
        self._origin = centre - half
        self._scale = (self.size - 1) / (2.0 * half)
        self._disks = {r: _disk(r) for r in (1, 2, 3, 4, 5)}
        bg = np.empty((self.size, self.size, 3), dtype=np.uint8)
        bg[:] = _WHITE
        self._polyline(bg, self.to_px(path), 2, _CONTOUR)
        self._stamp(bg, self.to_px(np.zeros((1, 2))), 5, _LINK)
        self._background = bg

    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """Metres (M, 2) to pixel coordinates (M, 2) as (column, row), y up."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        px = (xy - self._origin) * self._scale
        return np.stack([px[:, 0], self.size - 1 - px[:, 1]], axis=1)

    def _stamp(self, img: np.ndarray, pts: np.ndarray, radius: int, color) -> None:
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if pts.size == 0:
            return
        c = np.rint(np.clip(pts, -10 * self.size, 11 * self.size)).astype(np.int64)
        xy = (c[:, None, :] + self._disks[radius][None]).reshape(-1, 2)
        keep = (xy[:, 0] >= 0) & (xy[:, 0] < self.size) & (xy[:, 1] >= 0) & (xy[:, 1] < self.size)
        xy = xy[keep]
        img[xy[:, 1], xy[:, 0]] = color

    def _polyline(self, img: np.ndarray, pts: np.ndarray, radius: int, color) -> None:
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) < 2:
            self._stamp(img, pts, radius, color)
            return
        pts = np.clip(pts, -2 * self.size, 3 * self.size)
        a, b = pts[:-1], pts[1:]
        d = b - a
        n = np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / 0.7)).astype(np.int64)
        seg = np.repeat(np.arange(len(a)), n)
        start = np.repeat(np.cumsum(n) - n, n)
        frac = (np.arange(int(n.sum())) - start) / np.repeat(n, n)
        samples = a[seg] + d[seg] * frac[:, None]
        self._stamp(img, np.vstack([samples, pts[-1:]]), radius, color)

    def frame(
        self,
        q: np.ndarray,
        path: np.ndarray | None = None,
        pd: np.ndarray | None = None,
        fault: bool = False,
    ) -> np.ndarray:
        """One RGB frame (size, size, 3) uint8 of the arm at joint angles ``q`` (2,).

        ``path`` (M, 2) is the traced tip path [m], ``pd`` (2,) the reference point.
        """
        img = self._background.copy()
        if path is not None and len(path) > 0:
            self._polyline(img, self.to_px(path), 1, _PATH)
        q = np.asarray(q, dtype=float)
        elbow = self.L1 * np.array([np.cos(q[0]), np.sin(q[0])])
        tip = elbow + self.L2 * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])
        joints = self.to_px(np.stack([np.zeros(2), elbow, tip]))
        self._polyline(img, joints, 3, _LINK)
        self._stamp(img, joints[:2], 5, _JOINT)
        if pd is not None:
            self._stamp(img, self.to_px(pd), 5, _REF)
        self._stamp(img, joints[2:], 2, _TIP)
        if fault:
            w = max(2, self.size // 100)
            img[:w], img[-w:], img[:, :w], img[:, -w:] = _FAULT, _FAULT, _FAULT, _FAULT
        return img
