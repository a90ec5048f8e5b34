"""The Spline type: evaluation against independent oracles, and knot operations that
must leave the geometry unchanged (to 1e-12 relative)."""
import math

import numpy as np
import pytest

from core import Spline
from core import basis
from tests.helpers import random_splines

RNG_SEED = 20261212


def random_knots(rng, order, n, lo=0.0, hi=1.0, clamped=True):
    """Non-uniform knot vector with random interior multiplicities up to the order,
    interior knots anywhere in (lo, hi)."""
    return random_splines.random_knots(rng, order, n, lo, hi, clamped, margin=0.0)


def random_spline(rng, nvar, rational=None, dim=None, max_order=8, clamped=True):
    return random_splines.random_spline(rng, nvar, dim=dim, rational=rational,
                                        max_order=max_order, extra=4, clamped=clamped,
                                        margin=0.0, weight_range=(0.3, 3.0))


def random_params(rng, spline, count):
    return [rng.uniform(lo, hi, count) for lo, hi in spline.domain]


def cox_de_boor(knots, order, i, t, hi):
    """Textbook recursive basis (scalar, independent of core), right-continuous with the
    domain end folded into the last non-empty span."""
    if order == 1:
        if knots[i] <= t < knots[i + 1]:
            return 1.0
        if t == hi and knots[i] < knots[i + 1] == hi:
            return 1.0
        return 0.0
    out = 0.0
    d1 = knots[i + order - 1] - knots[i]
    d2 = knots[i + order] - knots[i + 1]
    if d1 > 0:
        out += (t - knots[i]) / d1 * cox_de_boor(knots, order - 1, i, t, hi)
    if d2 > 0:
        out += (knots[i + order] - t) / d2 * cox_de_boor(knots, order - 1, i + 1, t, hi)
    return out


def naive_eval(spline, params):
    """Pointwise oracle: sum of products of recursive bases."""
    values = np.zeros(spline.coefs.shape[-1])
    bases = []
    for axis, t in enumerate(params):
        k, o, n = spline.knots[axis], spline.orders[axis], spline.shape[axis]
        hi = spline.domain[axis][1]
        bases.append(np.array([cox_de_boor(k, o, i, t, hi) for i in range(n)]))
    weights = bases[0]
    for b in bases[1:]:
        weights = np.multiply.outer(weights, b)
    values = np.tensordot(weights, spline.coefs, axes=spline.nvar)
    if spline.rational:
        return values[:-1] / values[-1]
    return values


def size_of(spline):
    pts = spline.cartesian_coefs().reshape(-1, spline.dim)
    return max(1.0, float(np.abs(pts).max()))


@pytest.mark.parametrize("nvar", [1, 2])
def test_evaluation_matches_recursive_oracle(nvar):
    rng = np.random.default_rng(RNG_SEED + nvar)
    for _ in range(40):
        s = random_spline(rng, nvar)
        params = random_params(rng, s, 6)
        got = s(*params)
        for j in range(6):
            want = naive_eval(s, [p[j] for p in params])
            np.testing.assert_allclose(got[j], want, rtol=1e-12, atol=1e-12 * size_of(s))


def test_evaluation_at_domain_ends_and_partition_of_unity():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(30):
        order = int(rng.integers(1, 9))
        n = order + int(rng.integers(0, 6))
        knots = random_knots(rng, order, n)
        t = np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 50), np.unique(knots)])
        mat = basis.basis_matrix(knots, order, t)
        np.testing.assert_allclose(mat.sum(axis=1), 1.0, atol=1e-13)
        assert np.all(mat >= -1e-15)


def test_evaluation_matches_splipy():
    splipy = pytest.importorskip("splipy")
    rng = np.random.default_rng(RNG_SEED + 7)
    for _ in range(20):
        s = random_spline(rng, 2, rational=False, dim=3)
        bases = [splipy.BSplineBasis(order=o, knots=k) for o, k in zip(s.orders, s.knots)]
        ref = splipy.Surface(bases[0], bases[1], s.coefs.transpose(1, 0, 2).reshape(-1, 3))
        us, vs = random_params(rng, s, 25)
        np.testing.assert_allclose(s(us, vs), ref(us, vs, tensor=False), rtol=1e-11, atol=1e-11)


def test_pointwise_broadcasting_and_grid():
    rng = np.random.default_rng(RNG_SEED + 3)
    s = random_spline(rng, 2, rational=True, dim=3)
    us, vs = random_params(rng, s, 9)
    grid = s.grid(us[:4], vs[:5])
    assert grid.shape == (4, 5, 3)
    np.testing.assert_allclose(grid, s(us[:4, None], vs[None, :5]), rtol=1e-12, atol=1e-12)
    assert s(float(us[0]), float(vs[0])).shape == (3,)
    assert s(us, float(vs[0])).shape == (9, 3)


def test_high_degree_evaluation_is_stable():
    # degree 30 Bezier of the constant 1 times x^15 (1-x)^15 scaled: compare with direct formula
    order = 31
    knots = np.concatenate([np.zeros(order), np.ones(order)])
    i = np.arange(order)
    coefs = np.where(i == 15, 1.0, 0.0)[:, None]
    s = Spline([knots], coefs)
    t = np.linspace(0, 1, 201)
    want = math.comb(30, 15) * t ** 15 * (1 - t) ** 15
    np.testing.assert_allclose(s(t)[:, 0], want, atol=1e-15, rtol=1e-12)


def _assert_same_geometry(a, b, rng, count=200):
    params = random_params(rng, a, count)
    for (lo, hi), (lo2, hi2) in zip(a.domain, b.domain):
        assert lo == pytest.approx(lo2, abs=0) and hi == pytest.approx(hi2, abs=0)
    np.testing.assert_allclose(b(*params), a(*params), rtol=0, atol=1e-12 * size_of(a))


@pytest.mark.parametrize("nvar", [1, 2])
def test_knot_insertion_keeps_geometry(nvar):
    rng = np.random.default_rng(RNG_SEED + 11 + nvar)
    for _ in range(40):
        s = random_spline(rng, nvar)
        axis = int(rng.integers(0, nvar))
        lo, hi = s.domain[axis]
        values = rng.uniform(lo, hi, int(rng.integers(1, 6)))
        values = np.concatenate([values, values[:1]])  # a repeated value too
        r = s.insert_knots(axis, values)
        assert r.shape[axis] == s.shape[axis] + len(values)
        _assert_same_geometry(s, r, rng)


def test_knot_insertion_matches_splipy():
    splipy = pytest.importorskip("splipy")
    rng = np.random.default_rng(RNG_SEED + 5)
    for _ in range(20):
        s = random_spline(rng, 1, rational=False, dim=2)
        values = np.sort(rng.uniform(0, 1, 3))
        ref = splipy.Curve(splipy.BSplineBasis(order=s.orders[0], knots=s.knots[0]), s.coefs)
        ref.insert_knot(list(values))
        ours = s.insert_knots(0, values)
        np.testing.assert_allclose(ours.knots[0], ref.knots(0, with_multiplicities=True))
        np.testing.assert_allclose(ours.coefs, ref.controlpoints, atol=1e-12)


@pytest.mark.parametrize("nvar", [1, 2])
def test_bezier_extraction(nvar):
    rng = np.random.default_rng(RNG_SEED + 21 + nvar)
    for _ in range(40):
        s = random_spline(rng, nvar)
        b = s.to_bezier()
        _assert_same_geometry(s, b, rng)
        for axis in range(nvar):
            values, counts = basis.distinct_interior(b.knots[axis], b.orders[axis])
            assert np.all(counts >= max(b.orders[axis] - 1, 1))
        pieces, breaks = s.bezier_pieces()
        assert pieces.shape[:nvar] == tuple(len(br) - 1 for br in breaks)
        assert pieces.shape[nvar:2 * nvar] == s.orders
        # each piece, as its own Bezier spline, reproduces the spline on its interval
        index = tuple(int(rng.integers(0, pieces.shape[a])) for a in range(nvar))
        knots = [np.concatenate([np.full(o, br[i]), np.full(o, br[i + 1])])
                 for o, br, i in zip(s.orders, breaks, index)]
        piece = Spline(knots, pieces[index], s.rational)
        params = random_params(rng, piece, 50)
        np.testing.assert_allclose(piece(*params), s(*params), atol=1e-12 * size_of(s))


def test_bezier_pieces_round_trip():
    rng = np.random.default_rng(RNG_SEED + 31)
    for _ in range(30):
        s = random_spline(rng, 2)
        pieces, breaks = s.bezier_pieces()
        back = Spline.from_bezier_pieces(pieces, breaks, s.rational)
        _assert_same_geometry(s, back, rng)


@pytest.mark.parametrize("nvar", [1, 2])
def test_split_and_subdomain(nvar):
    rng = np.random.default_rng(RNG_SEED + 41 + nvar)
    for _ in range(30):
        s = random_spline(rng, nvar)
        axis = int(rng.integers(0, nvar))
        lo, hi = s.domain[axis]
        t = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
        left, right = s.split(axis, t)
        assert left.domain[axis] == (lo, t) and right.domain[axis] == (t, hi)
        for part in (left, right):
            params = random_params(rng, part, 100)
            np.testing.assert_allclose(part(*params), s(*params), atol=1e-12 * size_of(s))
        a, b = sorted(rng.uniform(lo, hi, 2))
        sub = s.subdomain(axis, a, b)
        assert sub.domain[axis] == (a, b)
        params = random_params(rng, sub, 100)
        np.testing.assert_allclose(sub(*params), s(*params), atol=1e-12 * size_of(s))


def test_unclamped_knots_are_clamped_exactly():
    rng = np.random.default_rng(RNG_SEED + 51)
    for _ in range(30):
        s = random_spline(rng, 2, clamped=False)
        c = s.clamped()
        assert c.is_clamped()
        _assert_same_geometry(s, c, rng)


def test_isocurve():
    rng = np.random.default_rng(RNG_SEED + 61)
    for _ in range(20):
        s = random_spline(rng, 2)
        for axis in (0, 1):
            lo, hi = s.domain[axis]
            t = float(rng.uniform(lo, hi))
            curve = s.isocurve(axis, t)
            other = random_params(rng, s, 50)[1 - axis]
            args = (np.full(50, t), other) if axis == 0 else (other, np.full(50, t))
            np.testing.assert_allclose(curve(other), s(*args), atol=1e-12 * size_of(s))


def test_reverse_and_reparametrize():
    rng = np.random.default_rng(RNG_SEED + 71)
    for _ in range(20):
        s = random_spline(rng, 2)
        us, vs = random_params(rng, s, 50)
        (ulo, uhi), (vlo, vhi) = s.domain
        r = s.reverse(1)
        np.testing.assert_allclose(r(us, vlo + vhi - vs), s(us, vs), atol=1e-12 * size_of(s))
        p = s.reparametrize(0, -2.0, 5.0)
        mapped = -2.0 + (us - ulo) * 7.0 / (uhi - ulo)
        np.testing.assert_allclose(p(mapped, vs), s(us, vs), atol=1e-12 * size_of(s))


def test_coef_bounds_enclose_values():
    rng = np.random.default_rng(RNG_SEED + 81)
    for _ in range(20):
        s = random_spline(rng, 2)
        lo, hi = s.coef_bounds()
        values = s(*random_params(rng, s, 500))
        assert np.all(values >= lo - 1e-12) and np.all(values <= hi + 1e-12)


def test_constant_spline_and_greville():
    c = Spline.constant([1.0, 2.0], [(0, 1), (2, 3)])
    assert c.orders == (1, 1) and c.dim == 2
    np.testing.assert_allclose(c(np.array([0.3, 1.0]), np.array([2.5, 3.0])), [[1, 2], [1, 2]])
    knots = np.array([0, 0, 0, 1, 2, 2, 2.0])
    g = basis.greville(knots, 3)
    np.testing.assert_allclose(g, [0, 0.5, 1.5, 2])


def test_numerator_and_denominator():
    rng = np.random.default_rng(RNG_SEED + 91)
    s = random_spline(rng, 2, rational=True, dim=1)
    us, vs = random_params(rng, s, 30)
    np.testing.assert_allclose(s.numerator()(us, vs) / s.denominator()(us, vs), s(us, vs))


@pytest.mark.parametrize("bad, message", [
    (lambda: Spline([np.array([0, 0, 1, 1.0])], np.zeros((5, 1))), "order -1"),
    (lambda: Spline([np.array([1, 0, 0, 1.0])], np.zeros((2, 1))), "non-decreasing"),
    (lambda: Spline([np.array([0, 0, 1, 1.0])], np.full((2, 1), np.nan)), "non-finite"),
    (lambda: Spline([np.array([0, 0, 0, 0.0])], np.zeros((2, 1))), "empty domain"),
    (lambda: Spline([np.array([0, 0, 1, 1.0])], np.zeros((2, 3, 1))), "coefs must have"),
])
def test_bad_input_is_rejected_clearly(bad, message):
    with pytest.raises(ValueError, match=message):
        bad()


def test_split_outside_domain_is_rejected():
    s = Spline([np.array([0, 0, 1, 1.0])], np.array([[0.0], [1.0]]))
    with pytest.raises(ValueError, match="split value"):
        s.split(0, 1.0)
    with pytest.raises(ValueError, match="outside the domain"):
        s.insert_knots(0, [2.0])


def test_constant_divided_by_spline():
    s = Spline([np.array([0, 0, 1, 1.0])], np.array([[1.0], [3.0]]))
    r = 2.0 / s
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(r(t)[:, 0], 2.0 / (1.0 + 2.0 * t), rtol=1e-14)
    assert r.rational


def test_refinement_band_levels_at_once_equal_the_round_by_round_loop(monkeypatch):
    """refinement_band builds a low degree's weights all at once and a high degree's round by
    round (ticking the time limit): both give the same band bit for bit."""
    rng = np.random.default_rng(5)
    for order in (2, 3, 4, 6, 9):
        for _ in range(20):
            old = basis.uniform_knots(0.0, 1.0, order, int(rng.integers(order, order + 8)))
            extra = np.sort(rng.choice(np.r_[rng.uniform(0, 1, 6), old[order:-order]], 5))
            new = basis.merge_knots(old, extra)
            at_once = basis.refinement_band(old, order, new)
            monkeypatch.setattr(basis, "ALL_LEVELS_AT_ONCE", -1)
            by_round = basis.refinement_band(old, order, new)
            monkeypatch.undo()
            assert np.array_equal(at_once[0], by_round[0])
            assert np.array_equal(at_once[1], by_round[1])
