"""core.bounds / core.extrema: guaranteed range enclosures by branch and bound on the
coefficient hull, checked against 10^6 samples of random polynomial and rational splines."""
import numpy as np
import pytest

from core import Spline, basis, bounds, extrema


def random_surface(rng, orders, pieces, rational=False):
    knots, shape = [], []
    for o, s in zip(orders, pieces):
        mult = int(rng.integers(1, o))  # C^(o-1-mult) at the interior knots
        interior = np.repeat(np.sort(rng.uniform(0.05, 0.95, s - 1)), mult)
        knots.append(basis.clamped_knots(0.0, 1.0, o, interior))
        shape.append(len(knots[-1]) - o)
    values = rng.normal(size=shape)
    if not rational:
        return Spline(knots, values)
    w = rng.uniform(0.2, 3.0, size=shape)
    return Spline(knots, np.stack([values * w, w], axis=-1), rational=True)


CASES = [((15, 15), (1, 1), False), ((15, 15), (2, 3), False), ((4, 4), (5, 5), False),
         ((9, 6), (3, 2), True), ((15, 15), (2, 2), True), ((3, 12), (4, 1), True)]


@pytest.mark.parametrize("index", range(len(CASES)))
def test_bounds_enclose_a_million_samples(index):
    orders, pieces, rational = CASES[index]
    rng = np.random.default_rng(40 + index)
    s = random_surface(rng, orders, pieces, rational)
    tol = 1e-4
    ext = extrema(s, tol)
    lo, hi = ext.lo, ext.hi
    us = np.linspace(0, 1, 1000)
    vals = s.grid(us, us)[..., 0]
    smin, smax = vals.min(), vals.max()
    # guaranteed: the enclosure holds every sample
    assert lo <= smin and hi >= smax
    # tight: the achieved values are real values of the spline, within tol of the bounds
    assert ext.converged
    assert ext.min_value - lo <= tol and hi - ext.max_value <= tol
    fmin = s(np.array([ext.min_at[0]]), np.array([ext.min_at[1]]))[0, 0]
    fmax = s(np.array([ext.max_at[0]]), np.array([ext.max_at[1]]))[0, 0]
    assert abs(fmin - ext.min_value) <= 1e-12 * max(1.0, abs(fmin))
    assert abs(fmax - ext.max_value) <= 1e-12 * max(1.0, abs(fmax))
    # and within tol of the sampled extremes (the true extremes lie between)
    assert min(smin, ext.min_value) - lo <= tol
    assert hi - max(smax, ext.max_value) <= tol
    assert bounds(s, tol) == (lo, hi)


def test_curve_extrema_exact():
    # (t - 0.3)^2 on [0, 1]: Bernstein coefficients (0.09, -0.21, 0.49)
    s = Spline([np.r_[0, 0, 0, 1, 1, 1.]], np.array([0.09, -0.21, 0.49]))
    ext = extrema(s, 1e-12)
    assert abs(ext.min_value) <= 1e-12 and abs(ext.min_at[0] - 0.3) <= 2e-6
    assert ext.lo <= 0.0 <= ext.lo + 1e-12
    assert ext.max_value == pytest.approx(0.49) and ext.max_at[0] == 1.0
    assert ext.hi >= 0.49


def test_rational_range_uses_cartesian_values():
    # x / w with x = (1, 1, 1) and w = (1, 4, 1): constant 1, although x and w vary
    s = Spline([np.r_[0, 0, 0, 1, 1, 1.]], np.array([[1.0, 1.0], [4.0, 4.0], [1.0, 1.0]]),
               rational=True)
    lo, hi = bounds(s, 1e-12)
    assert lo == pytest.approx(1.0) and hi == pytest.approx(1.0)


def test_bad_input():
    k = basis.uniform_knots(0, 1, 3, 4)
    with pytest.raises(ValueError, match="scalar"):
        bounds(Spline([k], np.ones((4, 3))))
    with pytest.raises(ValueError, match="weights"):
        bounds(Spline([k], np.stack([np.ones(4), np.r_[1, -1, 1, 1.]], 1), rational=True))
    with pytest.raises(ValueError, match="tol"):
        bounds(Spline([k], np.ones(4)), tol=0.0)
