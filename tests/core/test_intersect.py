"""core.intersect / core.self_intersections: planar curves with known crossings,
tangencies and loops."""
from core.budget import work_budget

import numpy as np
import pytest

from core import Spline, basis, intersect, self_intersections, zeros
from core.samples import nurbs_circle


def bezier(points, rational=False):
    points = np.asarray(points, dtype=float)
    k = len(points)
    return Spline([np.r_[np.zeros(k), np.ones(k)]], points, rational)


def circle(cx, cy, radius):
    """Exact circle: four rational quadratic arcs, parameter [0, 1]."""
    return nurbs_circle(radius, (cx, cy))


def assert_pairs(res, expected, tol=1e-9):
    expected = np.asarray(expected, dtype=float).reshape(-1, 2)
    assert res.params.shape == expected.shape, (res.params, expected)
    assert np.abs(res.params - expected[np.lexsort((expected[:, 1], expected[:, 0]))]).max() <= tol


def test_parabola_and_lines():
    par = bezier([[-1, 1], [0, -1], [1, 1]])  # x = 2t - 1, y = x^2
    res = intersect(par, bezier([[-1, 0.25], [1, 0.25]]))
    assert_pairs(res, [[0.25, 0.25], [0.75, 0.75]])
    assert not res.tangential.any()
    assert np.abs(res.points - [[-0.5, 0.25], [0.5, 0.25]]).max() <= 1e-14
    touch = intersect(par, bezier([[-1, 0.0], [1, 0.0]]))  # tangent at the vertex
    assert_pairs(touch, [[0.5, 0.5]])
    assert touch.tangential.all()
    assert len(intersect(par, bezier([[-1, -1e-6], [1, -1e-6]]))) == 0


def test_rational_circles_cross_and_touch():
    c1, c2 = circle(0, 0, 1), circle(1, 0.5, 1)
    res = intersect(c1, c2)
    assert len(res) == 2 and not res.tangential.any()
    for p in res.points:
        assert abs(np.hypot(*p) - 1) <= 1e-14 and abs(np.hypot(*(p - [1, 0.5])) - 1) <= 1e-14
    assert np.allclose(c1(res.params[:, 0]), c2(res.params[:, 1]), atol=1e-14)
    outer = intersect(c1, circle(2, 0, 1))
    assert len(outer) == 1 and outer.tangential.all()
    assert np.abs(outer.points[0] - [1, 0]).max() <= 1e-9
    inner = intersect(c1, circle(0.5, 0, 0.5))
    assert len(inner) == 1 and inner.tangential.all()
    assert np.abs(inner.points[0] - [1, 0]).max() <= 1e-9
    assert len(intersect(c1, circle(3.5, 0, 1))) == 0


@pytest.mark.parametrize("t0", [0.37, 0.5, 0.8125, 0.61803])
def test_interior_tangency_of_cubics(t0):
    """B(t) = A(t) + (0, c (t - t0)^2): the graphs touch at t = t0 with equal tangents."""
    a = np.array([0.3, -1.2, 0.8, 0.5])  # y of A, Bernstein, x = t
    q = np.array([t0 * t0, t0 * (t0 - 1), (1 - t0) ** 2])  # (t - t0)^2 in Bernstein
    q3 = np.array([q[0], (q[0] + 2 * q[1]) / 3, (2 * q[1] + q[2]) / 3, q[2]])  # elevated
    x = np.array([0, 1, 2, 3]) / 3
    A = bezier(np.c_[x, a])
    B = bezier(np.c_[x, a + 0.7 * q3])
    res = intersect(A, B)
    assert_pairs(res, [[t0, t0]])
    assert res.tangential.all()
    # lifted by 1e-6 they miss; crossing twice when lowered
    assert len(intersect(A, bezier(np.c_[x, a + 0.7 * q3 + 1e-6]))) == 0
    low = intersect(A, bezier(np.c_[x, a + 0.7 * q3 - 1e-6]))
    d = np.sqrt(1e-6 / 0.7)
    assert_pairs(low, [[t0 - d, t0 - d], [t0 + d, t0 + d]], tol=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_random_splines_against_a_line(seed):
    """Crossings with a line n . X = c are the zeros of the scalar n . C(t) - c, which is
    linear in the coefficients: an independent check through core.zeros."""
    rng = np.random.default_rng(seed)
    order = int(rng.integers(3, 6))
    n = order + int(rng.integers(2, 10))
    knots = basis.clamped_knots(0, 1, order, np.sort(rng.uniform(0.05, 0.95, n - order)))
    pts = rng.normal(size=(n, 2))
    curve = Spline([knots], pts)
    angle = rng.uniform(0, np.pi)
    normal = np.array([np.cos(angle), np.sin(angle)])
    c = float(rng.normal(scale=0.2))
    d = np.array([-normal[1], normal[0]])
    line = bezier([c * normal - 10 * d, c * normal + 10 * d])
    res = intersect(curve, line)
    expected = zeros(Spline([knots], pts @ normal - c)).roots
    assert len(res) == len(expected)
    assert np.abs(res.params[:, 0] - expected).max() <= 1e-9
    assert np.abs(curve(res.params[:, 0]) - line(res.params[:, 1])).max() <= 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_random_spline_pairs_against_polylines(seed):
    rng = np.random.default_rng(20 + seed)
    curves = []
    for _ in range(2):
        knots = basis.uniform_knots(0, 1, 4, 9)
        curves.append(Spline([knots], rng.normal(size=(9, 2))))
    res = intersect(*curves)
    assert np.abs(curves[0](res.params[:, 0]) - curves[1](res.params[:, 1])).max() <= 1e-12
    # dense polylines: crossings of segment pairs (proper ones only)
    t = np.linspace(0, 1, 2001)
    P, Q = curves[0](t), curves[1](t)
    count = _polyline_crossings(P, Q)
    assert len(res) == count


def _polyline_crossings(P, Q):
    """Proper crossings between the segments of two polylines (brute force, chunked)."""
    def cross(o, a, b):
        return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - \
            (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])
    A0, A1 = P[:-1, None], P[1:, None]
    total = 0
    for start in range(0, len(Q) - 1, 400):
        B0 = Q[start:min(start + 400, len(Q) - 1)][None]
        B1 = Q[start + 1:min(start + 401, len(Q))][None]
        hit = (cross(B0, B1, A0) * cross(B0, B1, A1) < 0) & \
            (cross(A0, A1, B0) * cross(A0, A1, B1) < 0)
        total += int(np.count_nonzero(hit))
    return total


def test_self_intersection_of_a_cubic_loop():
    loop = bezier([[0, 0], [3, 3], [-2, 3], [1, 0]])
    res = self_intersections(loop)
    assert len(res) == 1
    s, t = res.params[0]
    assert s < t
    assert np.abs(loop(np.array([s])) - loop(np.array([t]))).max() <= 1e-14
    # by symmetry (x -> 1 - x with t -> 1 - t) the pair is (s, 1 - s)
    assert abs(s + t - 1) <= 1e-12


def test_self_intersections_of_closed_curves():
    assert len(self_intersections(circle(0, 0, 1))) == 0  # the seam is no crossing
    # a figure-eight: closed periodic cubic through a lemniscate-like polygon
    th = np.linspace(0, 2 * np.pi, 17)[:-1]
    pts = np.c_[np.sin(th), np.sin(th) * np.cos(th)]
    order = 4
    pts = np.r_[pts, pts[:order - 1]]
    n = len(pts)
    knots = np.arange(n + order, dtype=float)
    closed = Spline([knots], pts)
    res = self_intersections(closed)
    assert len(res) == 1
    s, t = res.params[0]
    assert np.abs(closed(np.array([s])) - closed(np.array([t]))).max() <= 1e-13
    assert np.abs(closed(np.array([s]))[0]).max() <= 1e-9  # at the origin, by symmetry


@pytest.mark.parametrize("seed", range(4))
def test_self_intersections_against_polyline(seed):
    rng = np.random.default_rng(50 + seed)
    knots = basis.uniform_knots(0, 1, 4, 10)
    curve = Spline([knots], rng.normal(size=(10, 2)))
    res = self_intersections(curve)
    if len(res):
        assert np.all(res.params[:, 0] < res.params[:, 1])
        assert np.abs(curve(res.params[:, 0]) - curve(res.params[:, 1])).max() <= 1e-12
    t = np.linspace(0, 1, 2001)
    P = curve(t)
    total = _polyline_crossings(P, P)  # each crossing counted twice, no adjacent pairs
    assert len(res) == total // 2


def test_overlapping_curves_return_flagged():
    # the work budget's time limit turns a regression into a hang into a failure
    c = bezier([[0, 0], [1, 2], [2, -1], [3, 1]])
    for a, b in ((c, c), (circle(0, 0, 1), circle(0, 0, 1))):
        with work_budget(seconds=120):
            res = intersect(a, b)
        assert res.depth_limited


def test_bad_input():
    k = basis.uniform_knots(0, 1, 3, 4)
    with pytest.raises(ValueError, match="planar"):
        intersect(Spline([k], np.ones((4, 3))), Spline([k], np.ones((4, 2))))
    with pytest.raises(ValueError, match="planar"):
        self_intersections(Spline([k, k], np.ones((4, 4, 2))))
    with pytest.raises(ValueError, match="weights"):
        intersect(Spline([k], np.c_[np.ones((4, 2)), -np.ones(4)], rational=True),
                  Spline([k], np.ones((4, 2))))
