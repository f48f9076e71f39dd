"""Tests of the reference contours (contour_env.model.contours)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path

from contour_env.model.contours import (
    Circle,
    Lissajous,
    ParametricCurve,
    Polyline,
    check_reachable,
    joint_reference,
    paper_triangle,
)
from contour_env.model.plant import ArmParams, TwoLinkArm

CORNERS = (1.0, 2.0)


def paper_xy(t: np.ndarray) -> np.ndarray:
    """The paper's printed x(t), y(t) of the triangle, with its interval conventions."""
    x = np.select([t <= 1, t <= 2], [0.3 - 0.2 * t, 0.1], 0.2 * (t - 1) - 0.1)
    y = np.select([t <= 1, t <= 2], [0.2 * t + 0.1, 0.3 - 0.2 * (t - 1)], 0.1)
    return np.stack([x, y], axis=1)


def away_from(t: np.ndarray, knots, gap: float) -> np.ndarray:
    keep = np.ones(t.shape, dtype=bool)
    for k in knots:
        keep &= np.abs(t - k) > gap
    return t[keep]


def brute_distance(points: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest of the dense samples ``curve`` (M, 2)."""
    cx, cy = curve[:, 0].copy(), curve[:, 1].copy()
    out = np.empty(points.shape[0])
    for i in range(0, points.shape[0], 10):
        dx = points[i : i + 10, 0, None] - cx
        dy = points[i : i + 10, 1, None] - cy
        out[i : i + 10] = np.sqrt(np.min(dx * dx + dy * dy, axis=1))
    return out


def concave_polygon(ccw: bool = True) -> Polyline:
    """An L-shaped closed polygon with one concave corner."""
    v = np.array([[0.1, 0.1], [0.3, 0.1], [0.3, 0.15], [0.16, 0.15], [0.16, 0.3], [0.1, 0.3]])
    if not ccw:
        v = v[::-1]
    return Polyline(v, speed=0.2, closed=True, name="L")


# ---------------------------------------------------------------------- the paper's triangle
def test_paper_triangle_matches_paper_formulas():
    tri = paper_triangle()
    assert tri.duration_s == 3.0 and tri.closed
    rng = np.random.default_rng(0)
    t = np.concatenate([np.linspace(0.0, 3.0, 3001), rng.uniform(0, 3, 500), [1.0, 2.0, 3.0]])
    p, v, a = tri.reference(t)
    np.testing.assert_allclose(p, paper_xy(t), atol=1e-12)
    assert p.shape == v.shape == a.shape == (t.size, 2)
    np.testing.assert_allclose(tri.edge_lengths, [math.sqrt(0.08), 0.2, 0.2])
    np.testing.assert_allclose(tri.speeds, [math.sqrt(0.08), 0.2, 0.2])


def test_paper_triangle_velocity_is_finite_difference_and_acceleration_zero():
    tri = paper_triangle()
    t = away_from(np.random.default_rng(1).uniform(0.0, 3.0, 400), (0.0, *CORNERS, 3.0), 1e-3)
    h = 1e-6
    fd = (tri.reference(t + h)[0] - tri.reference(t - h)[0]) / (2 * h)
    _, v, a = tri.reference(t)
    np.testing.assert_allclose(v, fd, atol=1e-8)
    assert np.all(a == 0.0)
    # The per-edge velocities of the printed formulas.
    np.testing.assert_allclose(tri.reference(0.5)[1], [-0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(tri.reference(1.5)[1], [0.0, -0.2], atol=1e-12)
    np.testing.assert_allclose(tri.reference(2.5)[1], [0.2, 0.0], atol=1e-12)


def test_hold_outside_duration_and_active_edge_direction():
    tri = paper_triangle()
    p, v, a = tri.reference(np.array([-0.5, 3.0, 3.5, 10.0]))
    np.testing.assert_allclose(p, [[0.3, 0.1]] * 4, atol=1e-12)
    assert np.all(v[[0, 2, 3]] == 0) and np.all(a == 0)
    np.testing.assert_allclose(v[1], [0.2, 0.0], atol=1e-12)  # still on the last edge at 3 s
    s = 1 / math.sqrt(2)
    d = tri.direction(np.array([-1.0, 0.0, 0.999, 1.0, 1.5, 2.0, 3.0, 4.0]))
    expected = [[-s, s], [-s, s], [-s, s], [0, -1], [0, -1], [1, 0], [1, 0], [1, 0]]
    np.testing.assert_allclose(d, expected, atol=1e-12)
    # normal = [-sin theta, cos theta]
    theta = np.arctan2(d[:, 1], d[:, 0])
    np.testing.assert_allclose(
        tri.normal(np.array([-1.0, 0.0, 0.999, 1.0, 1.5, 2.0, 3.0, 4.0])),
        np.stack([-np.sin(theta), np.cos(theta)], axis=1),
        atol=1e-12,
    )
    # Scalar times give (2,) results.
    assert tri.reference(0.3)[0].shape == (2,) and tri.direction(0.3).shape == (2,)


# ---------------------------------------------------------------------- exact distance
def _contours():
    return {
        "triangle": paper_triangle(),
        "triangle_rounded": paper_triangle(corner_radius=0.02),
        "L_ccw": concave_polygon(True),
        "L_cw": concave_polygon(False),
        "open": Polyline([[0.1, 0.1], [0.25, 0.12], [0.2, 0.28], [0.3, 0.3]], speed=0.1),
        "circle": Circle([0.2, 0.15], 0.06, period_s=2.0),
        "arc_cw": Circle([0.2, 0.15], 0.06, period_s=2.0, duration_s=1.3, direction=-1),
        "ellipse": Lissajous([0.2, 0.15], [0.08, 0.05], [1.0, 1.0]),
        "figure8": Lissajous([0.2, 0.15], [0.08, 0.05], [1.0, 2.0], phase=(0.0, 0.0)),
    }


@pytest.mark.parametrize("key", list(_contours()))
def test_exact_distance_against_dense_sampling(key):
    c = _contours()[key]
    knots = getattr(c, "knot_times", np.zeros(0))  # corners must be among the samples
    dense = c.reference(np.union1d(np.linspace(0.0, c.duration_s, 200_001), knots))[0]
    rng = np.random.default_rng(abs(hash(key)) % 2**32)
    pts = rng.uniform([0.0, 0.0], [0.4, 0.35], size=(80, 2))
    signed, near = c.exact_error(pts)
    assert signed.shape == (80,) and near.shape == (80, 2)
    brute = brute_distance(pts, dense)
    dist = np.abs(signed)
    half = 0.5 * np.max(np.linalg.norm(np.diff(dense, axis=0), axis=1))  # ~2e-6 m
    assert np.all(dist <= brute + 1e-12)  # never worse than any sample of the contour
    # ... and as good as the sampling resolution allows.
    assert np.all(brute - dist <= np.sqrt(dist**2 + half**2) - dist + 1e-10)
    np.testing.assert_allclose(np.linalg.norm(pts - near, axis=1), dist, rtol=0, atol=1e-12)
    assert np.max(brute_distance(near, dense)) <= half + 1e-10  # the nearest point is on it
    if c.closed and key != "figure8":
        inside = Path(dense).contains_points(pts)
        clear = dist > 1e-6
        ccw = key != "L_cw"
        assert np.all((signed[clear] > 0) == (inside[clear] if ccw else ~inside[clear]))


@pytest.mark.parametrize("poly", [paper_triangle(), concave_polygon(True), concave_polygon(False)])
def test_sign_near_vertices_matches_inside_outside(poly):
    """Points around each corner, on both sides, where the corner is often the nearest point."""
    v = poly.vertices
    d = np.diff(v, axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
    a = np.linspace(0.02, math.pi / 2 - 0.02, 25)[:, None]
    pts = []
    for k in range(len(d)):
        n_in, n_out = n[k - 1], n[k]  # edges k - 1 and k meet at vertex k (cyclically)
        for s in (1.0, -1.0):
            dirs = s * (np.cos(a) * n_in + np.sin(a) * n_out)
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            pts.append(v[k] + 0.01 * dirs)
    pts = np.concatenate(pts)
    signed = poly.exact_error(pts)[0]
    inside = Path(v).contains_points(pts)
    ccw = np.sum(v[:-1, 0] * v[1:, 1] - v[1:, 0] * v[:-1, 1]) > 0
    np.testing.assert_array_equal(signed > 0, inside if ccw else ~inside)


@pytest.mark.parametrize("ccw", [True, False])
def test_sign_around_rounded_corners_matches_inside_outside(ccw):
    """The L's rounded corners, concave one included (where the arc turns right on a
    counter-clockwise contour, so the arc's signed distance takes the turn's sign): points on
    rings around each corner, inside and outside the rounded contour as its dense samples
    bound it."""
    v = concave_polygon(ccw).vertices
    c = Polyline(v, speed=0.2, closed=True, corner_radius=0.02)
    dense = c.reference(np.union1d(np.linspace(0.0, c.duration_s, 200_001), c.knot_times))[0]
    ang = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    pts = np.concatenate([x + r * ring for x in v[:-1] for r in (0.004, 0.012, 0.025)])
    signed = c.exact_error(pts)[0]
    inside = Path(dense).contains_points(pts)
    clear = brute_distance(pts, dense) > 1e-4
    assert clear.sum() > 0.9 * len(pts)
    np.testing.assert_array_equal((signed > 0)[clear], (inside if ccw else ~inside)[clear])


def test_exact_distance_of_parametric_curve_is_refined_beyond_sampling():
    ell = Lissajous([0.2, 0.15], [0.08, 0.05], [1.0, 1.0])
    pts = np.random.default_rng(3).uniform([0.0, 0.0], [0.4, 0.35], size=(200, 2))
    _, near = ell.exact_error(pts)
    # The nearest point is on the ellipse and the offset is normal to it.
    u = (near - ell.center) / ell.amplitude
    np.testing.assert_allclose(np.sum(u * u, axis=1), 1.0, atol=1e-12)
    tangent = np.stack([-u[:, 1] * ell.amplitude[0], u[:, 0] * ell.amplitude[1]], axis=1)
    cosang = np.sum(tangent * (pts - near), axis=1) / (
        np.linalg.norm(tangent, axis=1) * np.linalg.norm(pts - near, axis=1)
    )
    assert np.max(np.abs(cosang)) < 1e-7


def test_sign_convention_offsets_along_the_left_normal():
    tri = paper_triangle()
    for t_mid in (0.5, 1.5, 2.5):
        pd, n = tri.reference(t_mid)[0], tri.normal(t_mid)
        for d in (0.01, -0.01, 0.003):
            p = pd + d * n
            assert tri.exact_error(p)[0] == pytest.approx(d, abs=1e-12)
            assert tri.estimate(t_mid, p) == pytest.approx(d, abs=1e-12)
    # Counter-clockwise triangle: the left normal points inside.
    assert tri.exact_error([0.15, 0.15])[0] > 0 and tri.exact_error([0.35, 0.35])[0] < 0
    for direction in (1, -1):
        c = Circle([0.2, 0.15], 0.06, period_s=2.0, direction=direction)
        pd, n = c.reference(0.3)[0], c.normal(0.3)
        assert c.exact_error(pd + 0.01 * n)[0] == pytest.approx(0.01, abs=1e-12)
        assert c.exact_error(pd - 0.01 * n)[0] == pytest.approx(-0.01, abs=1e-12)
        # Inside is left for counter-clockwise travel, right for clockwise.
        assert np.sign(c.exact_error([0.21, 0.15])[0]) == direction


def test_estimate_equals_exact_mid_edge_and_differs_near_a_corner():
    tri = paper_triangle()
    rng = np.random.default_rng(4)
    t = rng.uniform(0.3, 0.7, 50) + rng.integers(0, 3, 50)
    p = tri.reference(t)[0] + rng.uniform(-0.01, 0.01, (50, 1)) * tri.normal(t)
    np.testing.assert_allclose(tri.estimate(t, p), tri.exact_error(p)[0], atol=1e-12)
    # Near the corner (0.1, 0.3), still on edge 1: the point is nearer to edge 2.
    p = np.array([0.12, 0.25])
    assert tri.exact_error(p)[0] == pytest.approx(0.02, abs=1e-12)
    assert tri.estimate(0.99, p) == pytest.approx(0.03 / math.sqrt(2), abs=1e-12)
    # Outside a convex corner at the corner time: the vertex is nearest.
    p = np.array([0.08, 0.32])
    assert tri.exact_error(p)[0] == pytest.approx(-math.hypot(0.02, 0.02), abs=1e-12)
    assert tri.estimate(1.0, p) == pytest.approx(-0.02, abs=1e-12)


def test_tangential_error_and_broadcasting():
    tri = paper_triangle()
    t = np.array([0.2, 1.4, 2.9])
    p = tri.reference(t)[0] + 0.004 * tri.direction(t) - 0.002 * tri.normal(t)
    np.testing.assert_allclose(tri.tangential_error(t, p), 0.004, atol=1e-12)
    np.testing.assert_allclose(tri.estimate(t, p), -0.002, atol=1e-12)
    assert tri.estimate(0.5, p).shape == (3,)
    assert tri.estimate(t, [0.2, 0.2]).shape == (3,)
    assert np.ndim(tri.estimate(0.5, [0.2, 0.2])) == 0
    with pytest.raises(ValueError, match="must match"):
        tri.estimate(t, p[:2])


def test_radius_range_and_sample():
    tri = paper_triangle()
    rmin, rmax = tri.radius_range()
    assert rmin == pytest.approx(math.sqrt(0.02), abs=1e-12)  # (0.1, 0.1)
    assert rmax == pytest.approx(math.sqrt(0.1), abs=1e-12)  # (0.1, 0.3) and (0.3, 0.1)
    c = Circle([0.2, 0.15], 0.06, period_s=2.0)
    assert c.radius_range() == pytest.approx((0.25 - 0.06, 0.25 + 0.06), abs=1e-12)
    arc = Circle([0.2, 0.0], 0.05, period_s=4.0, duration_s=1.0)  # quarter from (0.25, 0)
    assert arc.radius_range() == pytest.approx((0.25 * 0 + math.hypot(0.2, 0.05), 0.25))
    ell = Lissajous([0.2, 0.15], [0.08, 0.05], [1.0, 1.0])
    r = np.linalg.norm(ell.sample(200_001), axis=1)
    lo, hi = ell.radius_range()
    assert lo <= r.min() + 1e-12 and r.min() - lo < 1e-9
    assert hi >= r.max() - 1e-12 and hi - r.max() < 1e-9
    pts = tri.sample(301)
    assert pts.shape == (301, 2)
    for corner in ([0.3, 0.1], [0.1, 0.3], [0.1, 0.1]):
        assert np.min(np.linalg.norm(pts - corner, axis=1)) < 1e-12
    assert np.max(np.abs(tri.exact_error(pts)[0])) < 1e-12
    assert tri.length_m == pytest.approx(0.4 + math.sqrt(0.08))


# ---------------------------------------------------------------------- corner smoothing
def test_corner_smoothing_gives_continuous_velocity():
    sharp, smooth = paper_triangle(), paper_triangle(corner_radius=0.02)
    dt = 1e-5
    for c, jumps in ((sharp, True), (smooth, False)):
        t = np.arange(0.0, c.duration_s, dt)
        p, v, a = c.reference(t)
        dv = np.linalg.norm(np.diff(v, axis=0), axis=1)
        if jumps:
            assert dv.max() > 0.1  # 0.2 m/s and more at the sharp corners
        else:
            amax = np.max(np.linalg.norm(a, axis=1))
            assert dv.max() <= 1.01 * amax * dt + 1e-12
            assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) < 0.3 * dt
    # Smoothing shortens the path and the duration, keeps the start and end and edge speeds.
    assert smooth.duration_s < 3.0 and smooth.length_m < sharp.length_m
    np.testing.assert_allclose(smooth.reference(0.0)[0], [0.3, 0.1])
    np.testing.assert_allclose(smooth.reference(smooth.duration_s)[0], [0.3, 0.1], atol=1e-12)
    speed = np.linalg.norm(smooth.reference(np.linspace(0, smooth.duration_s, 5001))[1], axis=1)
    assert speed.min() >= 0.2 - 1e-12 and speed.max() <= math.sqrt(0.08) + 1e-12
    # Velocity and acceleration are the derivatives of p and v (away from the piece ends).
    t = away_from(np.linspace(0.01, smooth.duration_s - 0.01, 777), smooth.knot_times, 1e-4)
    h = 1e-6
    p1, v1, _ = smooth.reference(t + h)
    p0, v0, _ = smooth.reference(t - h)
    _, v, a = smooth.reference(t)
    np.testing.assert_allclose((p1 - p0) / (2 * h), v, atol=1e-8)
    np.testing.assert_allclose((v1 - v0) / (2 * h), a, atol=1e-5)
    # The rounded path is within the corner region of the sharp one, on the inside.
    d = sharp.exact_error(smooth.sample(5000))[0]
    assert d.min() >= -1e-12 and d.max() < 0.02


def test_corner_radius_too_large_rejected():
    with pytest.raises(ValueError, match="corner_radius"):
        paper_triangle(corner_radius=0.2)


# ---------------------------------------------------------------------- joint space
@pytest.mark.parametrize("elbow", [1, -1])
@pytest.mark.parametrize("key", ["triangle", "triangle_rounded", "circle", "ellipse"])
def test_joint_reference_consistent(key, elbow):
    arm = TwoLinkArm()
    c = _contours()[key]
    knots = getattr(c, "knot_times", (0.0, c.duration_s))
    t = away_from(np.linspace(0.0, c.duration_s, 601), knots, 1e-3)
    q, dq, ddq = joint_reference(arm, c, t, elbow=elbow)
    p, v, a = c.reference(t)
    assert q.shape == dq.shape == ddq.shape == (t.size, 2)
    assert np.all(elbow * q[:, 1] > 0)
    np.testing.assert_allclose(arm.forward_kinematics(q), p, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", arm.jacobian(q), dq), v, atol=1e-12)
    h = 1e-6
    dq1 = joint_reference(arm, c, t + h, elbow=elbow)[1]
    dq0 = joint_reference(arm, c, t - h, elbow=elbow)[1]
    np.testing.assert_allclose((dq1 - dq0) / (2 * h), ddq, atol=1e-5)
    # Task acceleration reconstructed from the joint one.
    jd = arm.jacobian_dot(q, dq)
    acc = np.einsum("nij,nj->ni", arm.jacobian(q), ddq) + np.einsum("nij,nj->ni", jd, dq)
    np.testing.assert_allclose(acc, a, atol=1e-10)
    # Scalar time.
    qs, dqs, ddqs = joint_reference(arm, c, float(t[3]), elbow=elbow)
    assert qs.shape == (2,)
    np.testing.assert_allclose(ddqs, ddq[3], atol=1e-12)


# ---------------------------------------------------------------------- reachability
def test_check_reachable():
    arm = TwoLinkArm()
    check_reachable(arm, paper_triangle())
    check_reachable(arm, paper_triangle(0.02), elbow=-1)
    far = Polyline([[0.1, 0.1], [0.4, 0.1]], speed=0.1, name="too_far")
    with pytest.raises(ValueError, match=r"'too_far'.*\[0\.4, 0\.1\].*0\.412311.*0\.05, 0\.35"):
        check_reachable(arm, far)
    near_base = Circle([0.1, 0.0], 0.07, period_s=1.0, name="ring")
    with pytest.raises(ValueError, match=r"'ring'.*\[0\.03, 0\]"):
        check_reachable(arm, near_base)
    # Reachable, but |q2| = 0.048 rad at (0.3499, 0), within 0.05 rad of 0 (stretched out).
    stretched = Polyline([[0.2, 0.0], [0.3499, 0.0]], speed=0.1, name="stretched")
    with pytest.raises(ValueError, match="singular"):
        check_reachable(arm, stretched)
    check_reachable(arm, stretched, singular_margin=0.0)
    with pytest.raises(ValueError, match="margin"):
        check_reachable(arm, paper_triangle(), margin=0.04)
    # Curves are checked too (this ellipse pokes beyond 0.35 m).
    with pytest.raises(ValueError, match="Lissajous"):
        check_reachable(arm, Lissajous([0.2, 0.15], [0.15, 0.05]))
    # A shorter arm cannot reach the triangle's far corners.
    short = TwoLinkArm(ArmParams(L1=0.15, L2=0.1, r2=0.05))
    with pytest.raises(ValueError, match="paper_triangle"):
        check_reachable(short, paper_triangle())


# ---------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Polyline([[0.1, 0.1]], speed=0.1), "vertices"),
        (lambda: Polyline([[0.1, 0.1], [np.nan, 0.2]], speed=0.1), "vertices"),
        (lambda: Polyline([[0.1, 0.1], [0.1, 0.1]], speed=0.1), "vertices 0 and 1"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]]), "durations and speed"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]], durations=1.0, speed=0.1), "speed"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]], speed=0.0), "speed"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]], speed=np.nan), "speed"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]], durations=[1.0, 1.0]), "durations"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2], [0.1, 0.3]], durations=[1, -1]), "durations"),
        (lambda: Polyline([[0.1, 0.1], [0.2, 0.2]], speed=1, corner_radius=-1), "corner_radius"),
        (lambda: Circle([0.2, 0.1], 0.0, 1.0), "radius"),
        (lambda: Circle([0.2, 0.1], 0.05, -1.0), "period_s"),
        (lambda: Circle([0.2, 0.1], 0.05, 1.0, duration_s=0.0), "duration_s"),
        (lambda: Circle([0.2, np.nan], 0.05, 1.0), "center"),
        (lambda: Circle([0.2, 0.1], 0.05, 1.0, direction=2), "direction"),
        (lambda: Lissajous([0.2, 0.1], [0.05, 0.0]), "amplitude"),
        (lambda: Lissajous([0.2, 0.1], [0.05, 0.05], freq=[1.0, -1.0]), "freq"),
        (lambda: Lissajous([0.2, 0.1], [0.05, 0.05], freq=[1.0, math.pi]), "duration_s"),
    ],
)
def test_invalid_arguments_raise(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_parametric_curve_rejects_inconsistent_derivatives():
    def bad(t):
        p = np.stack([np.cos(t), np.sin(t)], axis=1)
        return p, 2 * p, -p  # wrong velocity

    with pytest.raises(ValueError, match="inconsistent"):
        ParametricCurve(bad, duration_s=1.0, name="bad")

    def circle(t):
        u = np.stack([np.cos(t), np.sin(t)], axis=1)
        return 0.1 * u, 0.1 * np.stack([-u[:, 1], u[:, 0]], axis=1), -0.1 * u

    c = ParametricCurve(circle, duration_s=2 * math.pi)
    assert c.closed
    assert c.exact_error([0.05, 0.0])[0] == pytest.approx(0.05, abs=1e-12)
    assert c.length_m == pytest.approx(0.2 * math.pi, rel=1e-6)


def test_exact_error_is_vectorised_and_fast():
    import time

    tri = paper_triangle(corner_radius=0.01)
    pts = np.random.default_rng(5).uniform(0, 0.4, (20_000, 2))
    start = time.perf_counter()
    signed, _ = tri.exact_error(pts)
    assert time.perf_counter() - start < 1.0
    assert signed.shape == (20_000,) and np.all(np.isfinite(signed))
