"""Spline algebra (core/algebra.py, thesis 2.1): every operator against an independent
computation at many random parameters (pointwise sums/products of evaluated factors,
central differences, splipy), over orders 1-8, polynomial and rational, non-uniform knots
with multiplicities, curves and surfaces; plus the knot vectors (minimal products,
elevation multiplicities) and the clear rejection of bad input."""
import numpy as np
import pytest

try:  # test-only oracle (requirements-dev.txt); the numpy-2 core run goes without it
    import splipy
except ImportError:
    splipy = None
needs_splipy = pytest.mark.skipif(splipy is None, reason="splipy (test oracle) not installed")

from core import Spline, algebra, basis, normal, rational
from tests.helpers.random_splines import random_knots, random_spline

SEEDS = range(12)


def params(rng, spline, count=150):
    return [rng.uniform(lo, hi, count) for lo, hi in spline.domain]


def close(got, want, rtol=1e-10):
    got, want = np.asarray(got), np.asarray(want)
    scale = max(1.0, float(np.max(np.abs(want))))
    err = float(np.max(np.abs(got - want))) / scale
    assert err <= rtol, f"relative error {err:.2e} > {rtol:.0e}"


def distinct_interior(spline, axis):
    return basis.distinct_interior(spline.knots[axis], spline.orders[axis])


def continuity_at(spline, axis, value):
    """Continuity of a factor at a knot value (large where it has no knot)."""
    m = basis.multiplicity(spline.knots[axis], value)
    return spline.orders[axis] - 1 - m if m else 10 ** 6


# ----------------------------------------------------------------- derivatives
def away_from_knots(rng, spline, count, h):
    """Random parameters at least 3h from every knot (central differences are only
    valid where the spline is smooth)."""
    out = []
    for axis, (lo, hi) in enumerate(spline.domain):
        knots = np.unique(spline.knots[axis])
        t = rng.uniform(lo + 3 * h, hi - 3 * h, 20 * count)
        dist = np.min(np.abs(t[:, None] - knots[None, :]), axis=1)
        out.append(t[dist > 3 * h])
    n = min(count, *[len(t) for t in out])
    return [t[:n] for t in out]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_derivative_matches_central_differences(seed, nvar):
    rng = np.random.default_rng(100 + seed + 50 * nvar)
    s = random_spline(rng, nvar, rational=bool(seed % 2), max_mult=3)
    h = 1e-5
    for axis in range(nvar):
        d = s.derivative(axis)
        pts = away_from_knots(rng, s, 60, h)
        if len(pts[0]) == 0:
            continue
        plus = [p + (h if a == axis else 0.0) for a, p in enumerate(pts)]
        minus = [p - (h if a == axis else 0.0) for a, p in enumerate(pts)]
        fd = (s(*plus) - s(*minus)) / (2 * h)
        close(d(*pts), fd, rtol=1e-5)
        assert d.rational == (s.rational and s.orders[axis] > 1)


@needs_splipy
@pytest.mark.parametrize("seed", SEEDS)
def test_polynomial_derivative_matches_splipy(seed):
    """Exact check (eq. 2.4) against splipy's derivative basis, everywhere, knots too."""
    rng = np.random.default_rng(200 + seed)
    s = random_spline(rng, 1, rational=False)
    if s.orders[0] == 1:
        return
    t = np.sort(rng.uniform(0, 1, 200))
    b = splipy.BSplineBasis(s.orders[0], s.knots[0])
    want = b.evaluate(t, d=1) @ s.coefs
    close(s.derivative(0)(t), want, rtol=1e-11)
    assert s.derivative(0).orders == (s.orders[0] - 1,)


def test_order_one_differentiates_to_zero():
    rng = np.random.default_rng(3)
    s = random_spline(rng, 2, dim=2, orders=[1, 3])
    d = s.derivative(0)
    assert d.orders == s.orders and not np.any(d.coefs)
    r = random_spline(rng, 1, dim=2, orders=[1], rational=True)
    assert not np.any(r.derivative(0).coefs)


def test_rational_derivative_is_exact_quotient_rule():
    """A circle arc as a rational quadratic: its derivative is exact (not sampled) and
    has the orders of X'w - Xw' over w^2."""
    w = np.array([1.0, np.sqrt(0.5), 1.0])
    pts = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    arc = Spline(basis.clamped_knots(0, 1, 3), np.concatenate([pts * w[:, None], w[:, None]], 1),
                 True)
    d = arc.derivative()
    assert d.rational and d.orders == (5,)
    t = np.linspace(0, 1, 101)
    p, v = arc(t), d(t)
    np.testing.assert_allclose(np.sum(p * v, axis=1), 0.0, atol=1e-14)  # tangent _|_ radius
    h = 1e-6
    np.testing.assert_allclose(v[1:-1], (arc(t[1:-1] + h) - arc(t[1:-1] - h)) / (2 * h),
                               atol=1e-8)


# ----------------------------------------------------------------- elevation
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_elevation_keeps_geometry_and_continuity(seed, nvar):
    rng = np.random.default_rng(300 + seed + 50 * nvar)
    s = random_spline(rng, nvar, clamped=bool(seed % 3))
    pts = params(rng, s)
    for axis in range(nvar):
        times = int(rng.integers(1, 4))
        e = s.elevate(axis, times)
        close(e(*pts), s(*pts), rtol=1e-12)
        assert e.orders[axis] == s.orders[axis] + times
        v0, m0 = distinct_interior(s, axis)
        v1, m1 = distinct_interior(e, axis)
        np.testing.assert_array_equal(v0, v1)
        np.testing.assert_array_equal(m1, np.minimum(m0 + times, e.orders[axis]))
        assert basis.is_clamped(e.knots[axis], e.orders[axis])


@needs_splipy
@pytest.mark.parametrize("seed", range(6))
def test_elevation_matches_splipy(seed):
    rng = np.random.default_rng(350 + seed)
    # splipy raises order by interpolation, singular for order 1 or repeated knots
    order = int(rng.integers(2, 7))
    s = random_spline(rng, 1, rational=False, dim=2, orders=[order], max_mult=1)
    c = splipy.Curve(splipy.BSplineBasis(s.orders[0], s.knots[0]), s.coefs)
    c.raise_order(2)
    e = s.elevate(0, 2)
    np.testing.assert_allclose(e.knots[0], c.bases[0].knots, atol=1e-14)
    np.testing.assert_allclose(e.coefs, c.controlpoints, atol=1e-12)


def test_bicubic_bezier_elevation_is_eq_2_9():
    P = np.arange(4.0)[:, None] ** 2
    s = Spline([basis.clamped_knots(0, 1, 4)], P)
    e = s.elevate(0, 1)
    n = 3
    want = [P[0]] + [(i / (n + 1)) * P[i - 1] + (1 - i / (n + 1)) * P[i]
                     for i in range(1, n + 1)] + [P[n]]
    np.testing.assert_allclose(e.coefs, np.array(want), atol=1e-14)


# ----------------------------------------------------------------- sums
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_sum_and_difference_pointwise(seed, nvar):
    rng = np.random.default_rng(400 + seed + 50 * nvar)
    dim = int(rng.integers(1, 4))
    s = random_spline(rng, nvar, dim=dim, clamped=bool(seed % 2))
    t = random_spline(rng, nvar, dim=dim)
    pts = params(rng, s)
    close((s + t)(*pts), s(*pts) + t(*pts))
    close((s - t)(*pts), s(*pts) - t(*pts))
    close(algebra.subtract(t, s)(*pts), t(*pts) - s(*pts))
    if not (s.rational or t.rational):
        u = s + t
        assert u.orders == tuple(max(a, b) for a, b in zip(s.orders, t.orders))


def test_rational_sum_with_same_weights_adds_numerators():
    rng = np.random.default_rng(5)
    s = random_spline(rng, 2, dim=3, rational=True)
    t = s.with_coefs(np.concatenate([rng.normal(size=s.shape + (3,)) * s.coefs[..., -1:],
                                     s.coefs[..., -1:]], axis=-1))
    u = s + t
    assert u.orders == s.orders and u.shape == s.shape
    pts = params(rng, s)
    close(u(*pts), s(*pts) + t(*pts))


def test_constants_add_and_scale():
    rng = np.random.default_rng(6)
    for rat in (False, True):
        s = random_spline(rng, 2, dim=3, rational=rat)
        pts = params(rng, s)
        v = s(*pts)
        close((s + 2.0)(*pts), v + 2.0)
        close((2.0 + s)(*pts), v + 2.0)
        close((s - 1.5)(*pts), v - 1.5)
        close((1.5 - s)(*pts), 1.5 - v)
        close((s * 3.0)(*pts), 3.0 * v)
        close((3.0 * s)(*pts), 3.0 * v)
        close((-s)(*pts), -v)
        close((s / 4.0)(*pts), v / 4.0)
        c = np.array([1.0, -2.0, 0.5])
        close((s + c)(*pts), v + c)
        close(algebra.scale(s, c)(*pts), v * c)
        close((s * np.float64(2.0))(*pts), 2.0 * v)
    x = random_spline(rng, 1, dim=1, rational=False)
    t = np.linspace(0, 1, 50)
    close(algebra.scale(x, np.array([1.0, 2.0, 3.0]))(t), x(t) * np.array([1.0, 2.0, 3.0]))


# ----------------------------------------------------------------- products
def check_minimal_knots(p, s, t):
    """The product knot vector is the minimal one of 2.1.3: every distinct knot of either
    factor, with multiplicity O - 1 - min(continuity of the factors there)."""
    for axis in range(p.nvar):
        order = s.orders[axis] + t.orders[axis] - 1
        assert p.orders[axis] == order
        want_values = np.union1d(distinct_interior(s, axis)[0], distinct_interior(t, axis)[0])
        values, mults = distinct_interior(p, axis)
        np.testing.assert_allclose(values, want_values, rtol=0, atol=1e-12)
        for value, mult in zip(values, mults):
            cont = min(continuity_at(s, axis, value), continuity_at(t, axis, value))
            assert mult == min(order, order - 1 - cont), (axis, value, mult, cont)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_scalar_products_pointwise_with_minimal_knots(seed, nvar):
    rng = np.random.default_rng(500 + seed + 50 * nvar)
    s = random_spline(rng, nvar, dim=1, clamped=bool(seed % 3), max_order=8)
    t = random_spline(rng, nvar, dim=int(rng.integers(1, 4)), max_order=8)
    pts = params(rng, s)
    p = s * t
    close(p(*pts), s(*pts) * t(*pts))
    check_minimal_knots(p, s, t)
    q = t * s  # vector * scalar
    close(q(*pts), s(*pts) * t(*pts))
    b = algebra.multiply(s, t, minimal=False)  # Bezier-form fast path, same geometry
    close(b(*pts), s(*pts) * t(*pts))
    assert b.orders == p.orders and b.shape[0] >= p.shape[0]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("nvar", [1, 2])
def test_dot_and_cross_pointwise(seed, nvar):
    rng = np.random.default_rng(600 + seed + 50 * nvar)
    s = random_spline(rng, nvar, dim=3, max_order=6)
    t = random_spline(rng, nvar, dim=3, max_order=6)
    pts = params(rng, s)
    a, b = s(*pts), t(*pts)
    d = s.dot(t)
    close(d(*pts)[..., 0], np.sum(a * b, axis=-1))
    check_minimal_knots(d, s, t)
    c = s.cross(t)
    close(c(*pts), np.cross(a, b))
    check_minimal_knots(c, s, t)
    assert d.rational == c.rational == (s.rational or t.rational)
    s2, t2 = s[:2], t[0:2]
    close(s2.cross(t2)(*pts)[..., 0], a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def test_product_of_bezier_curves_is_eq_2_13():
    rng = np.random.default_rng(7)
    P, Q = rng.normal(size=(4, 1)), rng.normal(size=(3, 1))
    s = Spline([basis.clamped_knots(0, 1, 4)], P)
    t = Spline([basis.clamped_knots(0, 1, 3)], Q)
    m, n = 3, 2
    from math import comb
    R = [sum(P[i, 0] * Q[k - i, 0] * comb(m, i) * comb(n, k - i) / comb(m + n, k)
             for i in range(max(0, k - n), min(k, m) + 1)) for k in range(m + n + 1)]
    np.testing.assert_allclose((s * t).coefs[:, 0], R, atol=1e-15)


def test_cubic_times_cubic_keeps_continuity():
    """IRIT's example: cubic x cubic with simple knots has C2 at the knots, so the
    degree-6 product carries each interior knot 4 times (not 6)."""
    k = basis.uniform_knots(0, 1, 4, 8)
    rng = np.random.default_rng(8)
    s, t = Spline([k], rng.normal(size=(8, 1))), Spline([k], rng.normal(size=(8, 1)))
    p = s * t
    assert p.orders == (7,)
    assert p.shape == (7 + 4 * 4,)  # 4 interior knots of multiplicity 4
    assert algebra.multiply(s, t, minimal=False).shape == (5 * 6 + 1,)


def test_rational_products_multiply_numerators_and_weights():
    rng = np.random.default_rng(9)
    s = random_spline(rng, 2, dim=1, rational=True, max_order=4)
    t = random_spline(rng, 2, dim=3, rational=True, max_order=4)
    p = s * t
    assert p.rational
    np.testing.assert_allclose(p.denominator().coefs, (s.denominator() * t.denominator()).coefs,
                               atol=1e-13)
    pts = params(rng, s)
    close(p(*pts), s(*pts) * t(*pts))


def test_component_extraction():
    rng = np.random.default_rng(10)
    for rat in (False, True):
        s = random_spline(rng, 2, dim=3, rational=rat)
        pts = params(rng, s)
        v = s(*pts)
        close(s[1](*pts), v[..., 1:2])
        close(s[-1](*pts), v[..., 2:3])
        close(s[0:2](*pts), v[..., 0:2])
        close(s[::2](*pts), v[..., ::2])
        assert s[1].rational == rat and s[1].dim == 1


def test_lhat_of_a_bicubic_has_degree_14():
    """Thesis 4.3: |L^| = l11 l22 - l12^2 of a bicubic surface is of degree 14 in each
    direction; checked pointwise against the evaluated partials."""
    rng = np.random.default_rng(11)
    k = [basis.uniform_knots(0, 1, 4, 6), random_knots(rng, 4, 7, max_mult=2)]
    S = Spline(k, rng.normal(size=(6, 7, 3)))
    su, sv = S.derivative(0), S.derivative(1)
    n = normal(S)
    l11, l12, l22 = su.derivative(0).dot(n), su.derivative(1).dot(n), sv.derivative(1).dot(n)
    L = l11 * l22 - l12 * l12
    assert L.degrees == (14, 14)
    u, v = params(rng, S)
    nn = np.cross(su(u, v), sv(u, v))
    want = (np.sum(su.derivative(0)(u, v) * nn, 1) * np.sum(sv.derivative(1)(u, v) * nn, 1)
            - np.sum(su.derivative(1)(u, v) * nn, 1) ** 2)
    close(L(u, v)[:, 0], want)


# ----------------------------------------------------------------- rational scalars
def test_rational_scalar_from_numerator_and_denominator():
    rng = np.random.default_rng(12)
    num = random_spline(rng, 2, dim=1, rational=False, max_order=5)
    den = random_spline(rng, 2, dim=1, rational=False, max_order=5)
    den = den.with_coefs(np.abs(den.coefs) + 0.5)
    r = rational(num, den)
    assert r.rational and r.dim == 1
    u, v = params(rng, num)
    close(r(u, v), num(u, v) / den(u, v))
    close(r.numerator()(u, v), num(u, v))
    close(r.denominator()(u, v), den(u, v))
    close((num / den)(u, v), num(u, v) / den(u, v))


def test_gaussian_curvature_as_rational_scalar():
    """K = |L^| / ||n^||^4 (|G| = ||n^||^2): numerator and denominator readable apart,
    values equal to the classical K of the evaluated partials."""
    rng = np.random.default_rng(13)
    S = random_spline(rng, 2, dim=3, rational=False, orders=[4, 3])
    su, sv = S.derivative(0), S.derivative(1)
    n = normal(S)
    l12 = su.derivative(1).dot(n)
    L = su.derivative(0).dot(n) * sv.derivative(1).dot(n) - l12 * l12
    nn = n.dot(n)
    K = L / (nn * nn)
    assert K.rational
    u, v = params(rng, S)
    a, b = su(u, v), sv(u, v)
    E, F, G = np.sum(a * a, 1), np.sum(a * b, 1), np.sum(b * b, 1)
    N = np.cross(a, b)
    N /= np.linalg.norm(N, axis=1)[:, None]
    e = np.sum(su.derivative(0)(u, v) * N, 1)
    f = np.sum(su.derivative(1)(u, v) * N, 1)
    g = np.sum(sv.derivative(1)(u, v) * N, 1)
    close(K(u, v)[:, 0], (e * g - f * f) / (E * G - F * F), rtol=1e-8)
    close(K.numerator()(u, v)[:, 0], L(u, v)[:, 0])


def test_divide_by_rational_and_rational_by_polynomial():
    rng = np.random.default_rng(14)
    s = random_spline(rng, 1, dim=2, rational=True)
    t = random_spline(rng, 1, dim=1, rational=True)
    t = t.with_coefs(np.concatenate([np.abs(t.coefs[:, :1]) + 0.3, t.coefs[:, 1:]], 1))
    x = np.linspace(0, 1, 77)
    close((s / t)(x), s(x) / t(x))
    y = random_spline(rng, 1, dim=1, rational=False)
    y = y.with_coefs(np.abs(y.coefs) + 0.3)
    close((s / y)(x), s(x) / y(x))


# ----------------------------------------------------------------- normal surface
@pytest.mark.parametrize("rat", [False, True])
def test_normal_surface(rat):
    rng = np.random.default_rng(15 + rat)
    S = random_spline(rng, 2, dim=3, rational=rat, max_order=5)
    if min(S.orders) < 2:
        S = S.elevate(0, 1).elevate(1, 1)
    n = normal(S)
    u, v = params(rng, S)
    close(n(u, v), np.cross(S.derivative(0)(u, v), S.derivative(1)(u, v)), rtol=1e-9)
    if rat:  # three degrees below the plain quotient-rule cross product
        p, q = S.degrees
        assert n.degrees == (3 * p, 3 * q)


# ----------------------------------------------------------------- spline helpers
def test_reverse_reparametrize_constant_coef_bounds():
    rng = np.random.default_rng(16)
    s = random_spline(rng, 2, dim=2)
    u, v = params(rng, s)
    close(s.reverse(0)(1 - u, v), s(u, v), rtol=1e-12)
    close(s.reverse(1)(u, 1 - v), s(u, v), rtol=1e-12)
    r = s.reparametrize(0, 2.0, 5.0)
    close(r(2.0 + 3.0 * u, v), s(u, v), rtol=1e-12)
    # sums and products need matching domains, and work after reparametrising back
    c = Spline.constant([2.0, -1.0], s.domain, orders=[2, 3])
    close((s + c)(u, v), s(u, v) + np.array([2.0, -1.0]))
    lo, hi = s.coef_bounds()
    vals = s.grid(np.linspace(0, 1, 30), np.linspace(0, 1, 30)).reshape(-1, 2)
    assert np.all(vals >= lo - 1e-12) and np.all(vals <= hi + 1e-12)
    with pytest.raises(ValueError, match="domains do not match"):
        r + s


@pytest.mark.parametrize("seed", range(6))
def test_knot_insertion_and_bezier_extraction_keep_geometry(seed):
    rng = np.random.default_rng(17 + seed)
    s = random_spline(rng, 2)
    u, v = params(rng, s)
    ins = s.insert_knots(0, rng.uniform(0, 1, 3)).insert_knots(1, [0.5, 0.5])
    close(ins(u, v), s(u, v), rtol=1e-12)
    pieces, breaks = s.bezier_pieces()
    back = Spline.from_bezier_pieces(pieces, breaks, s.rational)
    close(back(u, v), s(u, v), rtol=1e-12)


@needs_splipy
@pytest.mark.parametrize("seed", range(6))
def test_knot_insertion_matches_splipy(seed):
    rng = np.random.default_rng(17 + seed)
    s = random_spline(rng, 2)
    c = splipy.Curve(splipy.BSplineBasis(s.orders[0], s.knots[0]), s.coefs[:, 0])
    c.insert_knot([0.25, 0.75])
    want = s.insert_knots(0, [0.25, 0.75])
    np.testing.assert_allclose(want.coefs[:, 0], c.controlpoints, atol=1e-12)


# ----------------------------------------------------------------- bad input
def test_bad_input_is_rejected_clearly():
    rng = np.random.default_rng(18)
    s = random_spline(rng, 2, dim=3, rational=False)
    t = random_spline(rng, 2, dim=2, rational=False)
    c = random_spline(rng, 1, dim=3, rational=False)
    other = random_spline(rng, 2, dim=3, rational=False, domain=[(0, 2), (0, 1)])
    cases = [
        (lambda: s + t, "dimensions do not match: 3 vs 2"),
        (lambda: s.dot(t), "dimensions do not match"),
        (lambda: s.cross(t), "cross: needs two 3-D"),
        (lambda: s * s, "one factor must be scalar"),
        (lambda: s + c, "parameter counts do not match"),
        (lambda: s + other, "domains do not match on axis 0"),
        (lambda: s * other[0], "domains do not match on axis 0"),
        (lambda: s.derivative(2), "axis 2 out of range"),
        (lambda: s.elevate(0, -1), "non-negative integer"),
        (lambda: s[3], "does not fit a 3-D spline"),
        (lambda: s / 0.0, "division by zero"),
        (lambda: s / s, "divisor must be a scalar"),
        (lambda: s + np.ones(2), "does not fit a 3-D spline"),
        (lambda: rational(s, s[0] * 0.0), "identically zero"),
        (lambda: normal(t), "needs a 3-D surface"),
        (lambda: s + "a", "could not convert"),
    ]
    zero_w = s.coefs.copy()
    zero_w = np.concatenate([zero_w, np.ones(s.shape + (1,))], axis=-1)
    zero_w[1, 1, -1] = 0.0
    bad = Spline(s.knots, zero_w, True)
    cases += [(lambda: bad + s, "zero weight"), (lambda: bad.derivative(0), "zero weight"),
              (lambda: bad * s[0], "zero weight")]
    for fn, message in cases:
        with pytest.raises(ValueError, match=message):
            fn()
    with pytest.raises(ValueError, match="order 0 < 1"):
        Spline([np.array([0.0, 1.0, 2.0])], np.zeros((3, 1)))


# ----------------------------------------------------------------- kernels
@pytest.mark.parametrize("sizes", [(3, 4, 4, 3), (7, 9, 9, 7), (13, 13, 13, 13),
                                   (25, 5, 7, 20), (1, 1, 4, 2)])
def test_bernstein_product_kernel_is_eq_2_14(sizes):
    """Batched surface kernel (both of its paths) against the double sum of eq. 2.14."""
    from math import comb
    from core.spline import bezier
    k0, k1, l0, l1 = sizes
    rng = np.random.default_rng(sum(sizes))
    P, Q = rng.normal(size=(3, k0, k1, 2)), rng.normal(size=(3, l0, l1, 3))
    F = rng.normal(size=(2, 3, 2))
    want = np.zeros((3, k0 + l0 - 1, k1 + l1 - 1, 2))
    for i in range(k0):
        for j in range(k1):
            for k in range(l0):
                for m in range(l1):
                    w = (comb(k0 - 1, i) * comb(l0 - 1, k) / comb(k0 + l0 - 2, i + k)
                         * comb(k1 - 1, j) * comb(l1 - 1, m) / comb(k1 + l1 - 2, j + m))
                    want[:, i + k, j + m] += w * np.einsum("nc,nd,cde->ne", P[:, i, j],
                                                           Q[:, k, m], F)
    np.testing.assert_allclose(bezier.product(P, Q, F), want, atol=1e-13)
    curve = bezier.product(P[:, :, 0], Q[:, :, 0], F)
    want1 = np.zeros((3, k0 + l0 - 1, 2))
    for i in range(k0):
        for k in range(l0):
            w = comb(k0 - 1, i) * comb(l0 - 1, k) / comb(k0 + l0 - 2, i + k)
            want1[:, i + k] += w * np.einsum("nc,nd,cde->ne", P[:, i, 0], Q[:, k, 0], F)
    np.testing.assert_allclose(curve, want1, atol=1e-13)


def test_trivariate_products_and_sums():
    rng = np.random.default_rng(19)
    s = random_spline(rng, 3, dim=1, rational=False, max_order=3, extra=2)
    t = random_spline(rng, 3, dim=2, rational=False, max_order=3, extra=2)
    pts = params(rng, s, 60)
    close((s * t)(*pts), s(*pts) * t(*pts))
    close((s + t[0])(*pts), s(*pts) + t(*pts)[:, :1])
    close(s.derivative(2).elevate(1, 2)(*pts), s.derivative(2)(*pts))


def test_knots_equal_up_to_rounding_are_merged():
    """Factors built separately (0.3 vs 0.1 * 3) share the knot: no sliver pieces."""
    rng = np.random.default_rng(20)
    k1 = np.array([0, 0, 0, 0.3, 1, 1, 1.0])
    k2 = np.array([0, 0, 0.1 * 3, 1, 1.0])
    assert k1[3] != k2[2]
    s, t = Spline([k1], rng.normal(size=(4, 1))), Spline([k2], rng.normal(size=(3, 1)))
    x = np.linspace(0, 1, 101)
    for r in (s * t, s + t):
        assert len(basis.distinct_interior(r.knots[0], r.orders[0])[0]) == 1
        close(r(x), (s(x) * t(x)) if r.orders[0] == 4 else s(x) + t(x))


def test_products_with_clustered_knots_stay_accurate():
    """The minimal-knot reduction blends pieces under each support; with spans of 1e-6
    next to wide ones it picks the least amplifying piece: errors stay at rounding."""
    rng = np.random.default_rng(21)
    for _ in range(20):
        o1, o2 = rng.integers(2, 9, 2)
        def knots(o):
            inner = np.sort(np.concatenate([rng.uniform(0, 1, 2), [0.5, 0.5 + 1e-6]]))
            return np.concatenate([np.zeros(o), inner, np.ones(o)])
        s = Spline([knots(o1)], rng.normal(size=(o1 + 4, 1)))
        t = Spline([knots(o2)], rng.normal(size=(o2 + 4, 2)))
        x = rng.uniform(0, 1, 300)
        close((s * t)(x), s(x) * t(x), rtol=1e-12)
        close(s.elevate(0, 3)(x), s(x), rtol=1e-12)
