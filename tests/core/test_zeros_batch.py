"""core.zeros on batches (a list of curves, or Bernstein rows with an owner index): one
subdivision and one Newton loop for all problems, and every answer bit for bit the one
of the one-curve call."""
import numpy as np
import pytest

from core import Spline, basis, zeros
from tests.helpers.bernstein_roots import bernstein_from_roots


def bezier(c):
    c = np.asarray(c, dtype=float)
    k = len(c)
    return Spline([np.r_[np.zeros(k), np.ones(k)]], c)


def assert_same(batch, single):
    assert len(batch) == len(single)
    for b, s in zip(batch, single):
        assert b.roots.dtype == s.roots.dtype and b.roots.tobytes() == s.roots.tobytes()
        assert b.tangential.tobytes() == s.tangential.tobytes()
        assert b.intervals == s.intervals and b.depth_limited == s.depth_limited


def mixed_curves():
    """Curves of several orders, rational ones, double roots, touches, root pairs 1e-6
    apart, identically zero pieces, and random B-splines."""
    out = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        inside = np.sort(rng.uniform(0.02, 0.98, 12))
        out.append(bezier(bernstein_from_roots(
            np.r_[inside, rng.uniform(-2, -0.2, 9), rng.uniform(1.2, 3, 9)],
            scale=rng.uniform(0.5, 50))))
    for d in (0.37, 0.0, 1.0, 0.8125):
        out.append(bezier(bernstein_from_roots([d, d, 0.1, 0.61, 1.5])))
    out.append(bezier(bernstein_from_roots([0.2, 0.2, 0.4, 0.4 + 1e-6, 0.9])))
    out.append(bezier(bernstein_from_roots([0.3, 0.3, 0.3, 0.8])))
    out.append(bezier(bernstein_from_roots([0.4, 0.4]) + 1e-12))
    out.append(bezier(bernstein_from_roots([0.5 - 5e-7, 0.5 + 5e-7, 0.05, 0.7, -0.5, 1.8])))
    knots = basis.uniform_knots(0.0, 1.0, 4, 10)
    out.append(Spline([knots], np.array([1.0, -2.0, 0.5, 0, 0, 0, 0, 3.0, -1.0, 2.0])))
    out.append(Spline([knots], np.zeros(10)))
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        order = int(rng.integers(2, 8))
        n = order + int(rng.integers(0, 12))
        kn = basis.clamped_knots(-1.0, 2.0, order, np.sort(rng.uniform(-1, 2, n - order)))
        out.append(Spline([kn], rng.normal(size=n)))
    for seed in range(4):
        rng = np.random.default_rng(7 + seed)
        kn = basis.uniform_knots(0.0, 1.0, 4, 9)
        x, w = rng.normal(size=9), rng.uniform(0.3, 3.0, size=9)
        out.append(Spline([kn], np.stack([x * w, w], axis=1), rational=True))
    return out


@pytest.mark.parametrize("level, tol", [(0.0, 1e-10), (0.2, 1e-10), (0.0, 1e-7)])
def test_list_of_curves_equals_single_calls(level, tol):
    curves = mixed_curves()
    single = [zeros(c, level, tol) for c in curves]
    assert_same(zeros(curves, level, tol), single)
    assert_same(zeros(tuple(curves[::-1]), level, tol), single[::-1])
    if level == 0.0:  # the cases do exercise the branches: double roots, intervals
        assert any(z.tangential.any() for z in single) and any(z.intervals for z in single)


def test_thousand_degree_6_rows_equal_single_calls():
    rng = np.random.default_rng(11)
    rows = rng.normal(size=(1000, 7))
    # a few touching and double-root rows among them
    for i, a in zip(range(0, 1000, 97), rng.uniform(0.1, 0.9, 11)):
        rows[i] = bernstein_from_roots([a, a, rng.uniform(-1, 2), rng.uniform(0, 1), 1.7, -0.4])
    batch = zeros(rows)
    assert_same(batch, [zeros(bezier(r)) for r in rows])
    assert sum(len(z) for z in batch) > 1000


def test_rows_with_owner_are_consecutive_pieces():
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(9, 5))
    owner = np.array([2, 0, 2, 0, 0, 2, 3, 3, 0])
    batch = zeros(rows, level=0.1, owner=owner)
    assert len(batch) == 4 and len(batch[1]) == 0 and not batch[1].intervals
    for o in (0, 2, 3):
        pieces = rows[owner == o]
        curve = Spline.from_bezier_pieces(pieces[..., None], [np.arange(len(pieces) + 1.0)])
        single = zeros(curve, level=0.1)
        assert_same([batch[o]], [single])
        if len(single):
            assert np.abs(curve(single.roots)[:, 0] - 0.1).max() < 1e-12


def test_batch_bad_input():
    with pytest.raises(ValueError, match="owner"):
        zeros(np.ones((3, 4)), owner=np.array([0, 1]))
    with pytest.raises(ValueError, match="owner"):
        zeros(bezier([1.0, -1.0]), owner=np.array([0]))
    with pytest.raises(ValueError, match="rows"):
        zeros(np.array([[np.nan, 1.0]]))
    with pytest.raises(ValueError, match="scalar"):
        zeros([bezier([1.0, -1.0]), Spline([np.r_[0, 0, 1, 1.]], np.ones((2, 2)))])
    assert zeros([]) == [] and zeros(np.zeros((0, 4))) == []


def test_row_zeros_flat_arrays_equal_the_per_owner_answers():
    """``row_zeros`` (the flat form the adaptive isocurves use) holds exactly the roots,
    flags, intervals and depth flags of ``zeros`` on each owner's curve alone."""
    from core.solve import row_zeros
    rng = np.random.default_rng(8)
    rows = rng.normal(size=(40, 6))
    rows[5] = bernstein_from_roots([0.3, 0.3, 0.7, -1.0, 2.0])  # a double root
    rows[11] = 0.0                                              # identically zero
    rows[12] = 0.0
    owner = rng.integers(0, 15, size=40)
    owner[[11, 12]] = 14
    flat = row_zeros(rows, owner=owner)
    assert flat.count == 15 and np.all(np.diff(flat.owner) >= 0)
    assert flat.tangential.any() and len(flat.intervals)
    for o in range(15):
        pieces = rows[owner == o]
        sel = flat.owner == o
        if not len(pieces):
            assert not sel.any()
            continue
        curve = Spline.from_bezier_pieces(pieces[..., None], [np.arange(len(pieces) + 1.0)])
        single = zeros(curve)
        assert flat.roots[sel].tobytes() == single.roots.tobytes()
        assert flat.tangential[sel].tobytes() == single.tangential.tobytes()
        ivs = flat.intervals[flat.intervals[:, 0] == o, 1:]
        assert [tuple(map(float, iv)) for iv in ivs] == single.intervals
        assert bool(flat.depth_limited[o]) == single.depth_limited
    one = row_zeros(rows)  # default: one problem per row
    assert_same(one.per_owner(), [zeros(bezier(r)) for r in rows])
