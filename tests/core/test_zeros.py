"""core.zeros: roots of scalar curves (Alg. 2.2), built from known roots in Bernstein form."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core import Spline, basis, zeros
from tests.helpers.bernstein_roots import bernstein_from_roots


def bezier(c, lo=0.0, hi=1.0):
    c = np.asarray(c, dtype=float)
    k = len(c)
    return Spline([np.r_[np.full(k, lo), np.full(k, hi)]], c)


def assert_roots(found, expected, tol=1e-9):
    found = np.asarray(found)
    expected = np.sort(np.asarray(expected, dtype=float))
    assert found.shape == expected.shape, f"found {found}, expected {expected}"
    assert np.all(np.abs(found - expected) <= tol), np.abs(found - expected).max()


@pytest.mark.parametrize("seed", range(6))
def test_degree_30_known_roots(seed):
    rng = np.random.default_rng(seed)
    inside = np.sort(rng.uniform(0.02, 0.98, 12))
    while np.diff(inside).min() < 0.03:
        inside = np.sort(rng.uniform(0.02, 0.98, 12))
    outside = np.r_[rng.uniform(-2.0, -0.2, 9), rng.uniform(1.2, 3.0, 9)]
    c = bernstein_from_roots(np.r_[inside, outside], scale=rng.uniform(0.5, 50))
    assert len(c) == 31
    z = zeros(bezier(c))
    assert_roots(z.roots, inside)
    assert not z.tangential.any() and not z.intervals and not z.depth_limited


def test_degree_30_thirty_roots():
    """30 roots in [0, 1] at Chebyshev points (the representation itself then limits the
    accuracy to about 1e-9)."""
    r = 0.5 - 0.5 * np.cos((2 * np.arange(30) + 1) / 60 * np.pi)
    z = zeros(bezier(bernstein_from_roots(r)))
    assert_roots(z.roots, r, tol=5e-9)


@pytest.mark.parametrize("centre", [0.3, 0.5, 0.123456, 0.999])
def test_pairs_1e6_apart(centre):
    pair = [centre - 5e-7, centre + 5e-7]
    others = [0.05, 0.7 if centre < 0.6 else 0.4, -0.5, 1.8]
    inside = [r for r in pair + others if 0 <= r <= 1]
    z = zeros(bezier(bernstein_from_roots(pair + others, scale=3.0)))
    assert_roots(z.roots, inside)
    assert not z.tangential.any()


@pytest.mark.parametrize("double", [0.37, 0.5, 0.0, 1.0, 0.8125])
def test_double_root_found_once(double):
    simple = [0.1, 0.61]
    c = bernstein_from_roots([double, double] + simple + [1.5])
    z = zeros(bezier(c))
    expected = np.sort([double] + simple)
    assert_roots(z.roots, expected)
    assert z.tangential[np.argmin(np.abs(z.roots - double))]


def test_double_root_next_to_pair():
    roots = [0.2, 0.2, 0.4, 0.4 + 1e-6, 0.9]
    z = zeros(bezier(bernstein_from_roots(roots)))
    assert_roots(z.roots, [0.2, 0.4, 0.4 + 1e-6, 0.9])
    assert list(z.tangential) == [True, False, False, False]


def test_triple_root_is_one_root():
    # a triple root is only determined to eps^(1/3) by the coefficients
    z = zeros(bezier(bernstein_from_roots([0.3, 0.3, 0.3, 0.8])))
    assert len(z.roots) == 2
    assert abs(z.roots[0] - 0.3) < 1e-4 and abs(z.roots[1] - 0.8) < 1e-12


def test_touching_within_tol_is_a_root_and_a_near_miss_is_not():
    c = bernstein_from_roots([0.4, 0.4])
    assert_roots(zeros(bezier(c + 1e-12), tol=1e-10).roots, [0.4])
    assert zeros(bezier(c + 1e-8), tol=1e-10).roots.size == 0
    assert zeros(bezier(c + 1e-8), tol=1e-7).roots.size == 1


def test_identically_zero_pieces_are_intervals():
    # cubic B-spline with three coefficient-zero pieces in the middle
    knots = basis.uniform_knots(0.0, 1.0, 4, 10)  # 7 pieces
    c = np.array([1.0, -2.0, 0.5, 0.0, 0.0, 0.0, 0.0, 3.0, -1.0, 2.0])
    curve = Spline([knots], c)
    z = zeros(curve)
    brk = np.unique(knots)
    assert z.intervals == [(brk[3], brk[4])]
    # no root inside or at the ends of the interval, and every root is a real zero
    assert not np.any((z.roots >= brk[3]) & (z.roots <= brk[4]))
    assert np.abs(curve(z.roots)[:, 0]).max() < 1e-14
    ts = np.linspace(0, 1, 20001)
    vals = curve(ts)[:, 0]
    outside = (ts < brk[3] - 1e-3) | (ts > brk[4] + 1e-3)
    s = np.sign(vals[outside])
    assert len(z.roots) == np.count_nonzero(s[1:] * s[:-1] < 0)
    assert zeros(Spline([knots], np.zeros(10))).intervals == [(0.0, 1.0)]


@pytest.mark.parametrize("seed", range(5))
def test_bspline_against_dense_sign_changes(seed):
    rng = np.random.default_rng(100 + seed)
    order = int(rng.integers(2, 8))
    n = order + int(rng.integers(0, 12))
    interior = np.sort(rng.uniform(-1, 2, n - order))
    knots = basis.clamped_knots(-1.0, 2.0, order, interior)
    curve = Spline([knots], rng.normal(size=n))
    level = float(rng.normal(scale=0.3))
    z = zeros(curve, level)
    ts = np.linspace(-1, 2, 200001)
    s = np.sign(curve(ts)[:, 0] - level)
    assert len(z.roots) == np.count_nonzero(s[1:] * s[:-1] < 0)
    assert np.abs(curve(z.roots)[:, 0] - level).max() < 1e-12
    assert np.all(np.diff(z.roots) > 0)


def test_level_and_rational_numerator():
    rng = np.random.default_rng(7)
    knots = basis.uniform_knots(0.0, 1.0, 4, 9)
    x = rng.normal(size=9)
    w = rng.uniform(0.3, 3.0, size=9)
    curve = Spline([knots], np.stack([x * w, w], axis=1), rational=True)
    level = 0.2
    z = zeros(curve, level)
    assert np.abs(curve(z.roots)[:, 0] - level).max() < 1e-12
    ts = np.linspace(0, 1, 100001)
    s = np.sign(curve(ts)[:, 0] - level)
    assert len(z.roots) == np.count_nonzero(s[1:] * s[:-1] < 0)
    # the same roots as the polynomial numerator x - level w (eq. 2.15)
    num = Spline([knots], x * w - level * w)
    assert np.allclose(zeros(num).roots, z.roots, atol=1e-12)


def test_bad_input():
    knots = basis.uniform_knots(0.0, 1.0, 3, 5)
    with pytest.raises(ValueError, match="scalar"):
        zeros(Spline([knots], np.ones((5, 2))))
    with pytest.raises(ValueError, match="curve"):
        zeros(Spline([knots, knots], np.ones((5, 5))))
    with pytest.raises(ValueError, match="weights"):
        zeros(Spline([knots], np.stack([np.ones(5), -np.ones(5)], 1), rational=True))
    with pytest.raises(ValueError):
        zeros(Spline([knots], np.ones(5)), level=np.nan)
    with pytest.raises(ValueError, match="non-finite"):
        Spline([knots], np.full(5, np.nan))


def test_level_outside_range_is_empty():
    # its speed is measured in bench/bench_solve.py, not here
    c = np.random.default_rng(3).normal(size=(31,))
    z = zeros(bezier(c), 100.0)
    assert z.roots.size == 0 and not z.intervals


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.02, 0.98), min_size=1, max_size=10),
       st.floats(-3.0, 3.0).filter(lambda s: abs(s) > 0.1))
def test_hypothesis_separated_roots(roots, scale):
    roots = np.sort(roots)
    keep = np.r_[True, np.diff(roots) > 0.02]
    roots = roots[keep]
    z = zeros(bezier(bernstein_from_roots(roots, scale)))
    assert_roots(z.roots, roots)
