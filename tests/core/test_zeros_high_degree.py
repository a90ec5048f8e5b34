"""core.zeros on degree-30 curves (the finer first cut of high degrees, issue 15): every
root in [0, 1] found to rounding accuracy, double roots reported once and flagged
tangential, and the batch answer equal to the lone call bit for bit."""
import numpy as np
import pytest

from core import Spline, zeros
from tests.helpers.bernstein_roots import bernstein_from_roots


def bezier(c):
    k = len(c)
    return Spline([np.r_[np.zeros(k), np.ones(k)]], np.asarray(c, dtype=float))


def unit(c):
    return c / np.abs(c).max()


@pytest.mark.parametrize("seed", range(4))
def test_twelve_roots_inside_eighteen_outside(seed):
    rng = np.random.default_rng(seed)
    inside = np.sort(np.linspace(0.04, 0.96, 12) + rng.uniform(-0.01, 0.01, 12))
    c = unit(bernstein_from_roots(np.r_[inside, rng.uniform(-2, -0.2, 9),
                                        rng.uniform(1.2, 3, 9)]))
    z = zeros(bezier(c))
    assert len(z) == 12 and not z.tangential.any()
    assert np.abs(z.roots - inside).max() < 1e-9


def test_double_roots_of_degree_30_are_found_once_and_flagged():
    rng = np.random.default_rng(5)
    simple = np.array([0.05, 0.15, 0.3, 0.42, 0.55, 0.68, 0.8, 0.95])
    double = np.array([0.23, 0.61])
    outside = np.r_[rng.uniform(-2, -0.2, 9), rng.uniform(1.2, 3, 9)]
    c = unit(bernstein_from_roots(np.r_[simple, double, double, outside]))
    assert len(c) == 31
    z = zeros(bezier(c))
    expected = np.sort(np.r_[simple, double])
    assert len(z) == len(expected)
    assert np.abs(z.roots - expected).max() < 1e-5   # a double root: ~sqrt(eps)
    is_double = np.isin(np.round(z.roots, 4), np.round(double, 4))
    assert z.tangential[is_double].all() and not z.tangential[~is_double].any()
    assert np.abs(z.roots[~is_double] - simple).max() < 1e-9
    batch = zeros([bezier(c), bezier(-c)])
    assert batch[0].roots.tobytes() == z.roots.tobytes()
    assert batch[0].tangential.tobytes() == z.tangential.tobytes()
