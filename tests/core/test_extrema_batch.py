"""core.extrema on a list of splines: one branch and bound for all of them, each answer
bit for bit the one of the lone call (curves and surfaces, polynomial and rational)."""
import numpy as np
import pytest

from core import Spline, basis, extrema
from tests.helpers.random_splines import random_spline


def as_array(e):
    return np.r_[e.lo, e.min_value, e.min_at, e.hi, e.max_value, e.max_at, e.tol,
                 e.converged]


def splines():
    rng = np.random.default_rng(40)
    out = [random_spline(rng, nvar, dim=1, max_order=order, extra=extra)
           for nvar, order, extra in [(2, 6, 4), (2, 15, 2), (2, 4, 8), (1, 8, 5)] * 3]
    for seed in range(25):
        rng = np.random.default_rng(seed)
        order = int(rng.integers(2, 9))
        n = order + int(rng.integers(0, 8))
        knots = basis.clamped_knots(0, 1, order, np.sort(rng.uniform(0, 1, n - order)))
        out.append(Spline([knots], rng.normal(size=n)))
    # equal values in several pieces (ties go to the first piece, as in a lone call)
    knots = basis.clamped_knots(0, 1, 3, [0.25, 0.5, 0.75])
    out.append(Spline([knots], np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])))
    return out


@pytest.mark.parametrize("tol", [None, 1e-6])
def test_batch_equals_single_calls(tol):
    items = splines()
    single = [as_array(extrema(s, tol)) for s in items]
    batch = [as_array(e) for e in extrema(items, tol)]
    assert all(a.tobytes() == b.tobytes() for a, b in zip(single, batch))
    rev = [as_array(e) for e in extrema(tuple(items[::-1]), tol)]
    assert all(a.tobytes() == b.tobytes() for a, b in zip(single[::-1], rev))


def test_batch_tolerances_per_spline_and_bad_input():
    items = splines()[6:10]
    tols = [1e-3, 1e-5, 1e-7, 1e-9]
    batch = extrema(items, tols)
    for s, t, e in zip(items, tols, batch):
        assert as_array(extrema(s, t)).tobytes() == as_array(e).tobytes()
    with pytest.raises(ValueError, match="tol"):
        extrema(items, [1e-3, 1e-3])
    with pytest.raises(ValueError, match="scalar"):
        extrema([items[0], Spline([basis.uniform_knots(0, 1, 3, 4)], np.ones((4, 2)))])
    assert extrema([]) == []
