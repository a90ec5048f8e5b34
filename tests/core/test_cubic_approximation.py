"""core.curves.cubic_approximation (Alg. 6.1): the proven bound against dense sampling
both ways, its sharpness, C¹ joins, exactness on cubics, the circle, bad input; and the
per-piece bound against an independent oracle (core.extrema on the symbolic difference
built with core.algebra)."""
from math import comb

import numpy as np
import pytest

from core import Spline, basis, extrema
from core.algebra import dot, subtract
from core.curves import CubicApproximation, cubic_approximation, fit_cubics
from core.samples import nurbs_circle

SAMPLES = 10_000
COARSE = 1000


def random_curve(rng, order, spans, dim, rational):
    """Clamped random curve with interior knots of random multiplicities (1 .. order-1:
    a knot of multiplicity order-1 is a C⁰ corner)."""
    interior = np.sort(rng.uniform(0.05, 0.95, spans - 1))
    mults = rng.integers(1, order, size=interior.size) if order > 1 else []
    knots = basis.clamped_knots(0.0, 1.0, order, np.repeat(interior, mults))
    n = len(knots) - order
    pts = rng.normal(size=(n, dim))
    if not rational:
        return Spline(knots, pts)
    w = rng.uniform(0.3, 3.0, size=n)
    return Spline(knots, np.concatenate([pts * w[:, None], w[:, None]], axis=1), rational=True)


def cubic_points(result, t):
    """Points of the cubics at source parameters t (global, through ``breaks``)."""
    pieces = np.asarray(result)
    brk = result.breaks
    i = np.clip(np.searchsorted(brk, t, side="right") - 1, 0, len(pieces) - 1)
    v = (t - brk[i]) / (brk[i + 1] - brk[i])
    b = np.stack([(1 - v) ** 3, 3 * v * (1 - v) ** 2, 3 * v ** 2 * (1 - v), v ** 3], axis=1)
    return np.einsum("mk,mkd->md", b, pieces[i])


def _bernstein(order, u):
    """Bernstein basis (M, order) at u (M,) (powers by running products)."""
    p = order - 1
    binomial = np.array([comb(p, j) for j in range(order)], dtype=float)
    up = np.ones((len(u), order))
    down = np.ones((len(u), order))
    for j in range(1, order):
        up[:, j] = up[:, j - 1] * u
        down[:, order - 1 - j] = down[:, order - j] * (1 - u)
    return binomial * up * down


class Piecewise:
    """A curve given by Bézier pieces (S, k, C) on ``breaks`` (homogeneous, weight last,
    when ``rational``): points and the first two derivatives at global parameters, by the
    Bernstein form (the oracle's own evaluator, checked against ``Spline.__call__``)."""

    def __init__(self, pieces, breaks, rational=False):
        self.pieces = np.asarray(pieces, dtype=float)
        self.breaks = np.asarray(breaks, dtype=float)
        self.rational = rational

    @classmethod
    def of_spline(cls, curve):
        pieces, (breaks,) = curve.bezier_pieces()
        return cls(pieces, breaks, curve.rational)

    @classmethod
    def of_cubics(cls, result):
        return cls(np.asarray(result), result.breaks)

    def __call__(self, t, derivatives=False, within=None):
        """Points (M, dim) at t (M,), with derivatives: (points, d/dt, d²/dt²); the piece
        is the one holding ``within`` (default t: a break belongs to its right piece)."""
        brk = self.breaks
        key = t if within is None else within
        i = np.clip(np.searchsorted(brk, key, side="right") - 1, 0, len(self.pieces) - 1)
        h = brk[i + 1] - brk[i]
        u = (t - brk[i]) / h
        P = self.pieces[i]                                          # (M, k, C)
        k = P.shape[1]
        val = np.einsum("mk,mkc->mc", _bernstein(k, u), P)
        if not derivatives:
            return val[:, :-1] / val[:, -1:] if self.rational else val
        if k >= 2:
            D1 = (k - 1) * np.diff(P, axis=1) / h[:, None, None]
            d1 = np.einsum("mk,mkc->mc", _bernstein(k - 1, u), D1)
        else:
            D1, d1 = None, np.zeros_like(val)
        if k >= 3:
            D2 = (k - 2) * np.diff(D1, axis=1) / h[:, None, None]
            d2 = np.einsum("mk,mkc->mc", _bernstein(k - 2, u), D2)
        else:
            d2 = np.zeros_like(val)
        if not self.rational:
            return val, d1, d2
        w, w1, w2 = val[:, -1:], d1[:, -1:], d2[:, -1:]
        c = val[:, :-1] / w
        c1 = (d1[:, :-1] - c * w1) / w
        c2 = (d2[:, :-1] - 2 * c1 * w1 - c * w2) / w
        return c, c1, c2


def _nearest_coarse(query, pc, count):
    """Indices (M, count) of the ``count`` coarse samples nearest each query point,
    nearest first (squared distances per block, then ``count`` argmins)."""
    out = np.empty((len(query), count), dtype=int)
    for start in range(0, len(query), 1000):
        q = query[start:start + 1000]
        d2 = (q[:, None, 0] - pc[None, :, 0]) ** 2
        for axis in range(1, pc.shape[1]):
            d2 += (q[:, None, axis] - pc[None, :, axis]) ** 2
        rows = np.arange(len(q))
        for m in range(count):
            j = np.argmin(d2, axis=1)
            out[start + rows, m] = j
            d2[rows, j] = np.inf
    return out


def _chord_distance(query, other, a, b, fine):
    """Distance from each query point to the polyline of ``fine`` samples of ``other``
    on [a, b] (below the true distance by at most the polyline's chordal error)."""
    t = a[:, None] + (b - a)[:, None] * np.linspace(0, 1, fine)[None, :]
    pts = other(t.ravel()).reshape(len(query), fine, -1)
    p0, p1 = pts[:, :-1], pts[:, 1:]
    q = query[:, None, :]
    ab = p1 - p0
    s = np.clip(np.einsum("mkd,mkd->mk", q - p0, ab) / np.maximum(
        np.einsum("mkd,mkd->mk", ab, ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(q - (p0 + s[..., None] * ab), axis=2).min(axis=1)


def nearest_distance(query, other, coarse=COARSE, newton=4, fallback=128):
    """Distance from each query point (M, dim) to the curve ``other`` (a ``Piecewise``).

    ``coarse`` samples equally spaced in arc length, plus the piece ends (so that no
    coarse interval holds a corner); the 4 nearest of them to each query point; then on
    the coarse intervals around them (two either side of the nearest, one either side of
    the others: near a self-crossing the nearest may be on the other branch, at a corner
    on the other leg) Newton on the foot-point condition (C(t) − q)·C'(t) = 0, from the
    best of the interval's ends and middle and kept in the interval. Every candidate is
    a point of the curve, so the result is never below the true distance, and equals it
    wherever an interval holds the foot point. Where Newton does not settle (a cusp),
    the distance to a ``fallback``-sample polyline on the interval is taken too (below
    the truth by at most its chordal error, ~1e-12 of the size here). An interval is
    skipped when the triangle inequality with its arc length puts it beyond the best
    distance found."""
    lo, hi = other.breaks[0], other.breaks[-1]
    # a parameter grid would leave gaps where the curve is fast: arc-length spacing
    tt = np.linspace(lo, hi, 20 * coarse)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(other(tt), axis=0), axis=1))])
    tc = np.union1d(np.interp(np.linspace(0.0, arc[-1], coarse), arc, tt), other.breaks)
    pc = other(tc)
    # arc length per coarse interval, with a margin for the polyline's shortfall
    length = 1.1 * np.maximum(np.diff(np.interp(tc, tt, arc)),
                              np.linalg.norm(np.diff(pc, axis=0), axis=1))
    n = len(tc)
    near = _nearest_coarse(query, pc, 4)
    best = np.linalg.norm(query - pc[near[:, 0]], axis=1)
    j0 = near[:, :1]
    cols = np.concatenate([j0 + np.arange(-2, 2), near[:, 1:] - 1, near[:, 1:]], axis=1)
    cols = np.sort(np.clip(cols, 0, n - 2), axis=1)
    cols[:, 1:][cols[:, 1:] == cols[:, :-1]] = -1          # each interval once per row
    for col in cols.T:
        rows = np.flatnonzero(col >= 0)
        i, q = col[rows], query[rows]
        da = np.linalg.norm(q - pc[i], axis=1)
        db = np.linalg.norm(q - pc[i + 1], axis=1)
        best[rows] = np.minimum(best[rows], np.minimum(da, db))
        # |q - C(s)| >= (|q - C(a)| + |q - C(b)| - arc(a, b)) / 2 on the interval
        keep = 0.5 * (da + db - length[i]) < best[rows]
        rows, i, q, da, db = rows[keep], i[keep], q[keep], da[keep], db[keep]
        if rows.size == 0:
            continue
        a, b = tc[i], tc[i + 1]
        mid = 0.5 * (a + b)
        dm = np.linalg.norm(other(mid) - q, axis=1)
        start = np.argmin(np.stack([da, dm, db], axis=1), axis=1)
        t = np.choose(start, [a, mid, b])
        dist = np.minimum(np.minimum(da, dm), db)
        for step in range(newton + 1):
            c, c1, c2 = other(t, derivatives=True, within=mid)  # the interval's piece
            diff = c - q
            dist = np.minimum(dist, np.linalg.norm(diff, axis=1))
            if step == newton:
                break
            g = np.einsum("md,md->m", diff, c1)
            dg = np.einsum("md,md->m", c1, c1) + np.einsum("md,md->m", diff, c2)
            new = np.clip(t - np.where(dg > 0, g / np.where(dg > 0, dg, 1.0), 0.0), a, b)
            # settled: a tiny step, or pressed against the interval end it points out of
            pressed = (new == a) & (t == a) | (new == b) & (t == b)
            settled = (dg > 0) & ((np.abs(new - t) <= 1e-12 * (b - a)) | pressed)
            t = new
        loose = ~settled
        if np.any(loose):
            dist[loose] = np.minimum(dist[loose], _chord_distance(
                q[loose], other, a[loose], b[loose], fallback))
        best[rows] = np.minimum(best[rows], dist)
    return best


def sampled_distances(curve, result):
    """Max distance from 10^4 samples of the curve to the cubics and back."""
    lo, hi = curve.domain[0]
    t = np.linspace(lo, hi, SAMPLES)
    source = Piecewise.of_spline(curve)
    points = curve(t)
    # the oracle's evaluator agrees with the spline's own (de Boor) evaluation
    np.testing.assert_allclose(source(t), points, rtol=0, atol=1e-11 * size(curve))
    cubics = Piecewise.of_cubics(result)
    to_cubics = nearest_distance(points, cubics)
    to_curve = nearest_distance(cubic_points(result, t), source)
    return float(to_cubics.max()), float(to_curve.max())


def check_joins(result, source=None):
    pieces = np.asarray(result)
    np.testing.assert_array_equal(pieces[1:, 0], pieces[:-1, 3])
    h = np.diff(result.knots)
    assert np.all(h > 0)
    out = 3 * (pieces[:-1, 3] - pieces[:-1, 2]) / h[:-1, None]
    into = 3 * (pieces[1:, 1] - pieces[1:, 0]) / h[1:, None]
    smooth = ~result.corners
    scale = np.maximum(np.linalg.norm(out, axis=1), np.linalg.norm(into, axis=1))[:, None]
    np.testing.assert_allclose((out - into)[smooth] / np.maximum(scale[smooth], 1e-300), 0,
                               atol=1e-8)
    if source is not None:  # the joins are where the source is G¹, with its tangent
        d = source.derivative()
        tj = result.breaks[1:-1][smooth]
        if tj.size:
            dl = d(tj - 1e-12 * 0)
            cos = np.einsum("md,md->m", dl, out[smooth]) / (
                np.linalg.norm(dl, axis=1) * np.linalg.norm(out[smooth], axis=1))
            assert np.all(cos > 1 - 1e-8)


def size(curve):
    pts = curve.cartesian_coefs()
    return float(np.linalg.norm(np.ptp(pts, axis=0)))


CASES = [(order, rational, dim) for order in range(2, 13) for rational in (False, True)
         for dim in (2, 3)]


@pytest.mark.parametrize("order,rational,dim", CASES)
def test_bound_is_proven_and_sharp_on_random_curves(order, rational, dim):
    rng = np.random.default_rng(1000 * order + 10 * dim + rational)
    curve = random_curve(rng, order, int(rng.integers(1, 4)), dim, rational)
    tol = size(curve) * 10 ** rng.uniform(-3.5, -2.0)
    result = cubic_approximation(curve, tol)
    assert isinstance(result, CubicApproximation)
    check_proven_and_sharp(curve, result, tol, dim)


def check_proven_and_sharp(curve, result, tol, dim):
    """The issue's proof on one result: shape, bound ≤ tol, sampled distances both ways ≤
    bound, bound ≤ 4× the sampled maximum (where that exceeds 5 % of tol), the curve's end
    points interpolated, C¹ joins."""
    assert np.asarray(result).shape == (len(result), 4, dim)
    assert 0 <= result.bound <= tol
    forward, backward = sampled_distances(curve, result)
    slack = 1e-7 * size(curve)  # the fine polylines' chordal error in the sampled distance
    assert forward <= result.bound + slack and backward <= result.bound + slack
    worst = max(forward, backward)
    if worst > 0.05 * tol:
        assert result.bound <= 4 * worst, (result.bound, worst)
    np.testing.assert_allclose(result[0][0], curve(np.array([0.0]))[0], atol=1e-12 * size(curve))
    np.testing.assert_allclose(result[-1][-1], curve(np.array([1.0]))[0], atol=1e-12 * size(curve))
    check_joins(result, curve)


@pytest.mark.parametrize("speeds", ["source", "optimal"])
def test_both_speed_choices_are_proven(speeds):
    rng = np.random.default_rng(7)
    curve = random_curve(rng, 7, 3, 2, True)
    tol = 1e-3 * size(curve)
    result = cubic_approximation(curve, tol, speeds=speeds)
    forward, backward = sampled_distances(curve, result)
    assert max(forward, backward) <= result.bound <= tol
    if speeds == "source":
        np.testing.assert_array_equal(result.speeds, 1.0)
    check_joins(result, curve)


FAST_CASES = [(order, dim) for order in range(5, 13) for dim in (2, 3)]


@pytest.mark.parametrize("order,dim", FAST_CASES)
def test_fast_method_is_proven_and_sharp_on_random_polynomial_curves(order, dim):
    rng = np.random.default_rng(1000 * order + 10 * dim)
    curve = random_curve(rng, order, int(rng.integers(1, 4)), dim, False)
    tol = size(curve) * 10 ** rng.uniform(-3.5, -2.0)
    result = cubic_approximation(curve, tol, method="fast")
    check_proven_and_sharp(curve, result, tol, dim)
    slack = 1e-7 * size(curve)
    source_speeds = cubic_approximation(curve, tol, method="fast", speeds="source")
    np.testing.assert_array_equal(source_speeds.speeds, 1.0)
    assert max(sampled_distances(curve, source_speeds)) <= source_speeds.bound + slack


def issue_curve():
    """Issue 13's speed case: order 8, P_k = (k/15, 0.5 + 0.3 sin(4 pi k / 15)), clamped
    uniform knots (as in bench/bench_curves.py)."""
    k = np.arange(16)
    pts = np.stack([k / 15, 0.5 + 0.3 * np.sin(4 * np.pi * k / 15)], axis=1)
    return Spline(basis.clamped_knots(0.0, 1.0, 8, np.linspace(0, 1, 10)[1:-1]), pts)


@pytest.mark.parametrize("tol, c_library", [(1e-4, 29), (1e-3, 17)])
def test_issue_curve_needs_no_more_cubics_than_the_c_library(tol, c_library):
    """Both methods reach the author's C library's counts (span by span) at the same
    proven tolerance: today 6 and 5 cubics ("fewest"), 23 and 13 ("fast")."""
    curve = issue_curve()
    for method in ("fewest", "fast"):
        result = cubic_approximation(curve, tol, method=method)
        assert len(result) <= c_library, (method, len(result))
        forward, backward = sampled_distances(curve, result)
        assert max(forward, backward) <= result.bound <= tol
        check_joins(result, curve)


def test_fast_method_takes_the_default_route_for_rational_curves():
    rng = np.random.default_rng(21)
    curve = random_curve(rng, 6, 2, 2, True)
    tol = 1e-3 * size(curve)
    fast = cubic_approximation(curve, tol, method="fast")
    default = cubic_approximation(curve, tol)
    np.testing.assert_array_equal(np.asarray(fast), np.asarray(default))
    assert fast.bound == default.bound


@pytest.mark.parametrize("order,rational,clamped", [(2, False, True), (5, True, True),
                                                     (8, False, False), (12, True, False)])
def test_source_pieces_match_the_splines_own_bezier_pieces(order, rational, clamped):
    """The blossom extraction of ``source.bezier_pieces`` against knot insertion
    (``Spline.bezier_pieces``): the same breaks, the coefficients to rounding."""
    from core.curves.source import bezier_pieces
    rng = np.random.default_rng(order)
    if clamped:
        curve = random_curve(rng, order, 5, 3, rational)
    else:
        knots = np.sort(rng.uniform(0.0, 1.0, 3 * order))
        knots[order + 1] = knots[order + 2]
        coefs = rng.normal(size=(len(knots) - order, 3))
        if rational:
            coefs[:, -1] = rng.uniform(0.3, 3.0, len(coefs))
        curve = Spline(knots, coefs, rational=rational)
    reference, (breaks,) = curve.bezier_pieces()
    pieces, ours = bezier_pieces(curve.knots[0], curve.coefs, order)
    np.testing.assert_array_equal(ours, breaks)
    np.testing.assert_allclose(pieces, reference, rtol=0, atol=1e-14 * np.abs(reference).max())


def test_piece_bound_matches_extrema_of_the_symbolic_difference():
    """Independent oracle: ‖C − B‖² built with core.algebra on one piece, bounded by
    core.extrema; our proven bound (here on the plain parametric distance, the one this
    oracle builds) lies above its maximum and within the tightness we ask for."""
    rng = np.random.default_rng(3)
    curve = random_curve(rng, 6, 1, 3, True)
    result = cubic_approximation(curve, 1e-2 * size(curve), speeds="optimal",
                                 reparametrize=False)
    assert len(result) > 1
    worst = 0.0
    for piece, (a, b) in zip(np.asarray(result), zip(result.breaks[:-1], result.breaks[1:])):
        cubic = Spline(np.r_[[a] * 4, [b] * 4], piece)
        diff = subtract(curve.subdomain(0, a, b), cubic)
        ext = extrema(dot(diff, diff))
        worst = max(worst, np.sqrt(ext.hi))
    assert worst <= result.bound <= 1.1 * worst + 1e-12


def test_cubic_source_comes_back_exact():
    rng = np.random.default_rng(11)
    curve = random_curve(rng, 4, 4, 3, False)
    result = cubic_approximation(curve, 1e-6)
    pieces, _ = curve.bezier_pieces()
    np.testing.assert_array_equal(np.asarray(result), pieces)
    assert result.bound == 0.0
    t = np.linspace(0, 1, 501)
    np.testing.assert_allclose(cubic_points(result, t), curve(t), atol=1e-14)


def test_quadratic_source_is_raised_exactly():
    rng = np.random.default_rng(12)
    curve = random_curve(rng, 3, 3, 2, False)
    result = cubic_approximation(curve, 1e-9)
    t = np.linspace(0, 1, 501)
    np.testing.assert_allclose(cubic_points(result, t), curve(t), atol=1e-14)
    assert result.bound <= 1e-14


def test_unit_circle_at_1e_4():
    circle = nurbs_circle()
    result = cubic_approximation(circle, 1e-4)
    assert len(result) >= 5          # a 72° arc is the widest one cubic holds to 1e-4
    assert len(result) <= 6          # reached: 5 (piecewise phi across the double knots)
    print(f"unit circle, tol 1e-4: {len(result)} cubics, bound {result.bound:.3g}")
    v = np.linspace(0, 1, 2001)
    b = np.stack([(1 - v) ** 3, 3 * v * (1 - v) ** 2, 3 * v ** 2 * (1 - v), v ** 3], 1)
    pts = np.einsum("mk,nkd->nmd", b, np.asarray(result))
    radial = np.abs(np.linalg.norm(pts, axis=2) - 1).max()
    assert radial <= result.bound <= 1e-4
    assert not np.any(result.corners)  # the double knots of the circle are tangent-continuous
    check_joins(result, circle)


def test_corner_stays_a_corner():
    knots = np.array([0, 0, 0, 0.5, 0.5, 1, 1, 1], float)
    pts = np.array([[0, 0], [0.5, 0.3], [1, 0], [1.2, 0.6], [1.0, 1.0]], float)
    curve = Spline(knots, pts)
    result = cubic_approximation(curve, 1e-4, )
    brk = list(result.breaks)
    assert 0.5 in brk
    k = brk.index(0.5) - 1
    assert result.corners[k]
    np.testing.assert_allclose(result[k][3], [1.0, 0.0])


def test_polyline_fit_is_proven():
    t = np.linspace(0, 2 * np.pi, 400)
    points = np.stack([np.cos(t) * (1 + 0.3 * np.cos(3 * t)), np.sin(t), 0.2 * t], 1)
    result = fit_cubics(points, 1e-3)
    assert 0 < result.bound <= 1e-3
    poly = Spline(_polyline_knots(points), points)  # the chord-length polyline
    forward, backward = sampled_distances(poly, result)
    assert max(forward, backward) <= result.bound
    assert len(result) < 60
    check_joins(result)


def _polyline_knots(points):
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return np.concatenate([[s[0]], s, [s[-1]]])


@pytest.mark.parametrize("tol", [0.0, -1.0, np.nan, np.inf, "x"])
def test_bad_tolerance(tol):
    with pytest.raises(ValueError, match="tol"):
        cubic_approximation(nurbs_circle(), tol)


def test_bad_method():
    with pytest.raises(ValueError, match="method"):
        cubic_approximation(nurbs_circle(), 1e-3, method="quick")


def test_bad_curves():
    with pytest.raises(ValueError, match="degenerate"):
        cubic_approximation(Spline(np.array([0, 0, 0, 1, 1, 1.0]), np.ones((3, 2))), 1e-3)
    bad = Spline.trusted([np.array([0, 0, 0, 1, 1, 1.0])], np.array([[0, 0], [np.nan, 1], [1, 0]]))
    with pytest.raises(ValueError, match="non-finite"):
        cubic_approximation(bad, 1e-3)
    surface = Spline([np.array([0, 0, 1, 1.0])] * 2, np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match="one parameter"):
        cubic_approximation(surface, 1e-3)
    with pytest.raises(ValueError, match="points"):
        fit_cubics(np.array([[0.0, 0.0]]), 1e-3)
    with pytest.raises(ValueError, match="degenerate"):
        fit_cubics(np.zeros((5, 2)), 1e-3)
