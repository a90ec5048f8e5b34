"""Composition (core.compose, thesis 6.2) against direct evaluation S(u(t), v(t)), the
orders of Table 6.1, curves that cross, follow, touch or start on knot lines, and the
Bernstein root finder that locates the crossings (core/bezier.py)."""
import numpy as np
import pytest

from core import Spline, basis, bezier, compose
from tests.helpers.random_splines import random_knots, random_spline


def random_curve_in(rng, domain, order, n=None, rational=False, margin=0.0):
    """Curve whose control points (hence, by the convex hull, the curve) lie in the box."""
    n = n or order + int(rng.integers(0, 5))
    knots = random_knots(rng, order, n, max_mult=max(1, order - 1))
    pts = np.stack([rng.uniform(lo + margin * (hi - lo), hi - margin * (hi - lo), n)
                    for lo, hi in domain], axis=-1)
    if rational:
        w = rng.uniform(0.5, 2.0, (n, 1))
        return Spline([knots], np.concatenate([pts * w, w], axis=1), True)
    return Spline([knots], pts)


def direct(S, C, t):
    uv = C(t)
    return S(*[uv[:, a] for a in range(uv.shape[1])])


def close(got, want, rtol=1e-10):
    scale = max(1.0, float(np.max(np.abs(want))))
    err = float(np.max(np.abs(np.asarray(got) - want))) / scale
    assert err <= rtol, f"relative error {err:.2e} > {rtol:.0e}"


@pytest.mark.parametrize("seed", range(16))
def test_surface_curve_composition_matches_direct_evaluation(seed):
    rng = np.random.default_rng(700 + seed)
    S = random_spline(rng, 2, dim=3, rational=bool(seed % 2), max_order=5,
                      domain=[(0.0, 1.0), (-1.0, 2.0)], clamped=seed % 3 > 0)
    C = random_curve_in(rng, S.domain, int(rng.integers(1, 5)), rational=bool(seed % 4 >= 2))
    t = rng.uniform(0, 1, 300)
    for minimal in (True, False):
        R = compose(S, C, minimal)
        close(R(t), direct(S, C, t))
        d = C.orders[0] - 1
        assert R.orders == (d * (S.orders[0] - 1 + S.orders[1] - 1) + 1,)
        assert R.rational == (S.rational or C.rational)
        assert R.domain == C.domain


@pytest.mark.parametrize("surface_orders, curve_order, composed", [
    ((3, 3), 2, 5), ((3, 3), 3, 9), ((3, 3), 4, 13),
    ((4, 4), 2, 7), ((4, 4), 3, 13), ((4, 4), 4, 19),
    ((3, 4), 2, 6), ((3, 4), 3, 11), ((3, 4), 4, 16)])
def test_orders_follow_table_6_1(surface_orders, curve_order, composed):
    rng = np.random.default_rng(sum(surface_orders) * 10 + curve_order)
    S = random_spline(rng, 2, dim=3, orders=list(surface_orders), rational=True)
    C = random_curve_in(rng, S.domain, curve_order, rational=True)
    R = compose(S, C)
    assert R.orders == (composed,)
    t = rng.uniform(0, 1, 200)
    close(R(t), direct(S, C, t))


@pytest.mark.parametrize("seed", range(8))
def test_curve_reparametrisation(seed):
    """C(c(t)) for a scalar c (eq. 6.4), polynomial and rational, across C's knots."""
    rng = np.random.default_rng(800 + seed)
    C = random_spline(rng, 1, dim=2, rational=bool(seed % 2), max_order=6,
                      domain=[(1.0, 3.0)])
    c = random_curve_in(rng, C.domain, int(rng.integers(1, 5)), rational=seed % 4 >= 2)
    R = compose(C, c)
    t = rng.uniform(0, 1, 300)
    close(R(t), C(c(t)[:, 0]))
    assert R.orders == ((c.orders[0] - 1) * (C.orders[0] - 1) + 1,)


def test_reparametrisation_by_t_squared_keeps_the_arc():
    """Figure 6.5: an arc reparametrised by c(t) = t^2 is the same arc, slower at t=0."""
    w = np.array([1.0, np.sqrt(0.5), 1.0])
    pts = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    arc = Spline([basis.clamped_knots(0, 1, 3)], np.concatenate([pts * w[:, None], w[:, None]], 1),
                 True)
    square = Spline([basis.clamped_knots(0, 1, 3)], np.array([[0.0], [0.0], [1.0]]))
    R = compose(arc, square)
    t = np.linspace(0, 1, 101)
    np.testing.assert_allclose(np.linalg.norm(R(t), axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(R(t), arc(t ** 2), atol=1e-14)
    assert R.rational and R.orders == (5,)


def test_curve_on_rational_sphere_stays_on_sphere():
    """A rational (exact) sphere octant: any uv-curve composes onto the sphere exactly."""
    w = np.array([1.0, np.sqrt(0.5), 1.0])
    arc = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    # S(u, v) = (cos v cos u, cos v sin u, sin v) as a tensor product of two arcs
    P = np.zeros((3, 3, 3))
    for i in range(3):
        for j in range(3):
            P[i, j] = [arc[j, 0] * arc[i, 0], arc[j, 0] * arc[i, 1], arc[j, 1]]
    W = np.outer(w, w)[..., None]
    k = basis.clamped_knots(0, 1, 3)
    S = Spline([k, k], np.concatenate([P * W, W], axis=-1), True)
    rng = np.random.default_rng(5)
    C = random_curve_in(rng, S.domain, 4, n=7)
    R = compose(S, C)
    t = np.linspace(0, 1, 400)
    np.testing.assert_allclose(np.linalg.norm(R(t), axis=1), 1.0, atol=1e-13)
    close(R(t), direct(S, C, t))


def special_surface(rng):
    kn = np.array([0, 0, 0, 0, 0.25, 0.5, 0.5, 0.75, 1, 1, 1, 1.0])
    return Spline([kn, kn], rng.normal(size=(8, 8, 3)))


@pytest.mark.parametrize("pts", [
    [[0.5, 0.0], [0.5, 1.0]],                       # along a double knot line u = 0.5
    [[0.0, 0.0], [1.0, 1.0]],                       # through every knot-grid vertex
    [[0.0, 0.25], [0.5, 0.25], [1.0, 0.25]],        # along a simple knot line v = 0.25
    [[0.25, 0.0], [0.75, 0.5], [0.25, 1.0]],        # starts and ends on knot lines
    [[0.1, 0.3], [0.75, 0.4], [0.1, 0.5]],          # tangent to the knot line u = 0.425
    [[1.0, 1.0], [0.0, 0.3], [1.0, 0.0]],           # from a corner, back to the boundary
])
def test_curves_on_and_across_knot_lines(pts):
    rng = np.random.default_rng(9)
    S = special_surface(rng)
    pts = np.array(pts, dtype=float)
    C = Spline([basis.clamped_knots(0, 1, len(pts))], pts)
    t = np.concatenate([np.linspace(0, 1, 301), rng.uniform(0, 1, 200)])
    for minimal in (True, False):
        close(compose(S, C, minimal)(t), direct(S, C, t))


def test_isocurve_on_a_knot_line_equals_isocurve():
    rng = np.random.default_rng(10)
    S = special_surface(rng)
    C = Spline([basis.clamped_knots(0, 1, 2)], np.array([[0.5, 0.0], [0.5, 1.0]]))
    t = np.linspace(0, 1, 200)
    close(compose(S, C)(t), S.isocurve(0, 0.5)(t))


def test_composed_knots_carry_the_guaranteed_continuity():
    """A straight line crossing simple knots of a bicubic (C2 there) gives, at each
    crossing, a knot of multiplicity D - 2 in the degree-D composed curve."""
    kn = basis.uniform_knots(0, 1, 4, 7)  # interior knots 0.25, 0.5, 0.75 (simple)
    rng = np.random.default_rng(11)
    S = Spline([kn, kn], rng.normal(size=(7, 7, 1)))
    C = Spline([basis.clamped_knots(0, 1, 2)], np.array([[0.1, 0.2], [0.9, 0.3]]))
    R = compose(S, C)
    D = R.degrees[0]
    assert D == 6
    values, mults = basis.distinct_interior(R.knots[0], R.orders[0])
    # crossings of u(t) = 0.1 + 0.8 t with 0.25, 0.5, 0.75 (v stays in one span)
    np.testing.assert_allclose(values, (np.array([0.25, 0.5, 0.75]) - 0.1) / 0.8, atol=1e-15)
    np.testing.assert_array_equal(mults, D - 2)
    t = np.linspace(0, 1, 100)
    close(R(t), direct(S, C, t))


def test_compose_rejects_bad_input():
    rng = np.random.default_rng(12)
    S = random_spline(rng, 2, dim=3, rational=False, orders=[3, 3])
    out = Spline([basis.clamped_knots(0, 1, 3)], np.array([[0.5, 0.5], [1.8, 0.5], [0.5, 0.5]]))
    with pytest.raises(ValueError, match="leaves the outer spline's domain on axis 0"):
        compose(S, out)
    with pytest.raises(ValueError, match="inner curve is 3-D but the outer spline has 2"):
        compose(S, random_spline(rng, 1, dim=3))
    with pytest.raises(ValueError, match="inner spline must be a curve"):
        compose(S, S)
    peak = Spline([basis.clamped_knots(0, 1, 3)], np.array([[0.0, 0.5], [0.5, 1.6], [1.0, 0.5]]))
    with pytest.raises(ValueError, match="axis 1"):  # v(0.5) = 1.05
        compose(S, peak)
    # a hull that leaves the domain while the curve stays inside is fine
    hull = Spline([basis.clamped_knots(0, 1, 3)], np.array([[0.0, 0.5], [0.5, 1.3], [1.0, 0.5]]))
    assert hull(np.array([0.5]))[0, 1] == pytest.approx(0.9)
    t = np.linspace(0, 1, 50)
    close(compose(S, hull)(t), direct(S, hull, t))


# ----------------------------------------------------------------- root finding
def bernstein_of_roots(roots, extra_degree=0, scale=1.0):
    """Bernstein coefficients on [0, 1] of scale * prod (t - r) (by sampling + solve:
    an independent construction)."""
    d = len(roots) + extra_degree
    t = np.linspace(0, 1, d + 1)
    vals = scale * np.prod([t - r for r in roots], axis=0) * (1 + 0.5 * t) ** extra_degree
    from math import comb
    B = np.array([[comb(d, i) * x ** i * (1 - x) ** (d - i) for i in range(d + 1)] for x in t])
    return np.linalg.solve(B, vals)


def test_roots_simple_and_at_ends():
    cases = [
        ([0.3], [0.3]),
        ([0.1, 0.5, 0.9], [0.1, 0.5, 0.9]),
        ([0.0, 0.6], [0.0, 0.6]),
        ([0.2, 1.0], [0.2, 1.0]),
        ([-0.5, 1.5], []),                # outside [0, 1]
        ([0.45, 0.4, 0.5], [0.4, 0.45, 0.5]),
    ]
    batch = [bernstein_of_roots(r, extra_degree=4 - len(r)) for r, _ in cases]
    owner, t = bezier.roots(np.array(batch), atol=1e-13)
    for i, (_, want) in enumerate(cases):
        np.testing.assert_allclose(t[owner == i], want, atol=1e-14)


def test_multiple_roots():
    """A double root (the curve touches a knot line) is reported at most once, near the
    root; within atol it counts as touching (no crossing, nothing to split); a triple
    root crosses and is reported."""
    double = bernstein_of_roots([0.4, 0.4], extra_degree=2)
    triple = bernstein_of_roots([0.7, 0.7, 0.7], extra_degree=1)
    pair = bernstein_of_roots([0.5, 0.5 + 1e-7], extra_degree=2)
    owner, t = bezier.roots(np.array([double, triple, pair]), atol=0.0)
    assert 1 <= np.count_nonzero(owner == 0) <= 2 and np.all(np.abs(t[owner == 0] - 0.4) < 1e-6)
    assert 1 <= np.count_nonzero(owner == 1) and np.all(np.abs(t[owner == 1] - 0.7) < 1e-4)
    assert 1 <= np.count_nonzero(owner == 2) <= 2 and np.all(np.abs(t[owner == 2] - 0.5) < 1e-6)
    owner, t = bezier.roots(np.array([double, triple]), atol=1e-12)
    assert np.all(np.abs(t[owner == 0] - 0.4) < 1e-5)
    assert 1 <= np.count_nonzero(owner == 1) and np.all(np.abs(t[owner == 1] - 0.7) < 1e-3)


def test_roots_random_batches_are_accurate():
    rng = np.random.default_rng(13)
    want = np.sort(rng.uniform(0.02, 0.98, size=(200, 3)), axis=1)
    batch = np.array([bernstein_of_roots(r, extra_degree=2) for r in want])
    owner, t = bezier.roots(batch)
    assert np.array_equal(np.bincount(owner, minlength=200), np.full(200, 3))
    np.testing.assert_allclose(t.reshape(200, 3), want, atol=1e-12)


def test_subdivision_and_evaluation():
    rng = np.random.default_rng(14)
    c = rng.normal(size=(5, 7))
    s = rng.uniform(0, 1, 5)
    left, right = bezier.subdivide(c, s)
    x = rng.uniform(0, 1, 5)
    np.testing.assert_allclose(bezier.evaluate(left, x), bezier.evaluate(c, s * x), atol=1e-14)
    np.testing.assert_allclose(bezier.evaluate(right, x),
                               bezier.evaluate(c, s + (1 - s) * x), atol=1e-14)


def test_split_roots_agree_with_subdivision_roots():
    rng = np.random.default_rng(4242)
    for k in range(1, 9):
        c = rng.normal(size=(400, k))
        c[:40] = c[:40].round(1)  # exact zeros, roots at ends and double roots
        c[40:60, 0] = 0.0
        c[60:80] = np.outer(rng.normal(size=20), [1.0, -1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0][:k])
        o1, t1 = bezier.roots(c, 1e-14)
        o2, t2 = bezier.roots_split(c, 1e-14)
        assert np.array_equal(o1, o2)
        assert np.max(np.abs(t1 - t2), initial=0.0) <= 1e-12
    o, t = bezier.roots_split(np.zeros((0, 4)))
    assert o.size == 0 and t.size == 0
    # a tangency and a double root go through the full subdivision
    c = np.array([[0.25, -0.25, 0.25], [1.0, -0.5, 0.25], [1.0, -1.0, 1.0]])
    o1, t1 = bezier.roots(c)
    o2, t2 = bezier.roots_split(c)
    assert list(o2) == list(o1) and list(o2)[:1] == [0]
    assert np.allclose(t1, t2, rtol=0.0, atol=1e-12)


def test_composed_bases_and_patch_match_pointwise_evaluation():
    rng = np.random.default_rng(99)
    ts = np.linspace(0.0, 1.0, 11)
    for go in (1, 2, 4):
        for order in (1, 2, 3, 5):
            c = rng.uniform(0.0, 1.0, (6, go))
            XY = np.stack([1.0 - c, c], axis=-1)
            U = bezier.composed_bases(XY, order)
            assert U.shape == (6, (order - 1) * (go - 1) + 1, order)
            got = np.einsum("sa,nai->nsi", bezier.bernstein(U.shape[1], ts), U)
            cv = np.einsum("sa,na->ns", bezier.bernstein(go, ts), c)
            want = np.stack([bezier.bernstein(order, row) for row in cv])
            assert np.max(np.abs(got - want)) <= 1e-13
    U, V = rng.normal(size=(3, 7, 3)), rng.normal(size=(3, 10, 4))
    P = rng.normal(size=(3, 3, 4, 2))
    R = bezier.composed_patch(U, V, P)
    Uv = np.einsum("sa,nai->nsi", bezier.bernstein(7, ts), U)
    Vv = np.einsum("sb,nbj->nsj", bezier.bernstein(10, ts), V)
    want = np.einsum("nsi,nsj,nije->nse", Uv, Vv, P)
    assert np.max(np.abs(np.einsum("sk,nke->nse", bezier.bernstein(16, ts), R) - want)) <= 1e-12


@pytest.mark.parametrize("rational", [False, True])
def test_large_surface_and_many_crossings(rational):
    """Sizes past the dense fast paths: patch extraction by the banded maps, and the
    reduction of hundreds of sub-pieces."""
    rng = np.random.default_rng(31 + rational)
    nu, nv = 300, 6
    ku = basis.uniform_knots(0.0, 1.0, 4, nu)
    kv = basis.uniform_knots(0.0, 1.0, 3, nv)
    coefs = rng.normal(size=(nu, nv, 3))
    if rational:
        coefs = np.concatenate([coefs, rng.uniform(0.5, 2.0, (nu, nv, 1))], axis=-1)
    S = Spline([ku, kv], coefs, rational)
    n = 40
    pts = np.stack([np.linspace(0.02, 0.98, n), np.where(np.arange(n) % 2, 0.95, 0.05)], -1)
    C = Spline([basis.uniform_knots(0.0, 1.0, 4, n)], pts)
    t = rng.uniform(0, 1, 400)
    for minimal in (True, False):
        R = compose(S, C, minimal)
        close(R(t), direct(S, C, t))
        assert R.orders == (3 * (3 + 2) + 1,)


def test_window_reduction_rows_equal_the_dual_functional_rows():
    """The reduction rows of a composed curve built from the knot groups of each window
    (``composition_plans.window_reduction_rows``) are ``bezier.reduction_rows``' rows
    bit for bit (copies, blend rows, their pieces and weights) wherever they apply."""
    from core.algebra import composition_plans
    rng = np.random.default_rng(77)
    applied = 0
    for case in range(600):
        order = int(rng.integers(2, 20))
        p = order - 1
        S = int(rng.integers(1, 10))
        breaks = (np.linspace(0.0, 1.0, S + 1) if case % 3 == 0 else
                  np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, S - 1)])))
        cont = rng.integers(0, max(1, min(p, 4)), S - 1)
        mults = np.minimum(np.maximum(p - cont, 1), p).astype(int)
        rows = composition_plans.window_reduction_rows(breaks, mults, order)
        if rows is None:
            continue
        applied += 1
        index, blend, blend_cols, blend_w = rows
        knots = np.concatenate([np.zeros(order), np.repeat(breaks[1:-1], mults), np.ones(order)])
        piece, W = bezier.reduction_rows(breaks, knots, order)
        copy = np.setdiff1d(np.arange(len(W)), blend)
        assert np.all(np.count_nonzero(W[copy], axis=1) == 1)
        assert np.all(W[copy].max(axis=1) == 1.0)
        assert np.array_equal(index[copy], piece[copy] * order + np.argmax(W[copy], axis=1))
        assert np.array_equal(blend_cols, piece[blend][:, None] * order + np.arange(order))
        assert np.array_equal(blend_w, W[blend])
    assert applied > 400
