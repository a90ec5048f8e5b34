"""Every public result type is the sequence it holds (core/solve/sequence.py): iterate,
index, len, np.asarray; the other fields are attributes."""
import numpy as np
import pytest

from core import (Spline, basis, bounds, contours, extrema, intersect, sign_regions,
                  zeros)
from core.analysis import build


def _curve(values):
    values = np.asarray(values, dtype=float)
    return Spline(basis.clamped_knots(0.0, 1.0, len(values)), values[:, None])


def _saddle():
    k = basis.clamped_knots(0.0, 1.0, 3)
    u, v = np.meshgrid([-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], indexing="ij")
    return Spline([k, k], (u * u - v * v + 0.1)[..., None])


def _line(a, b):
    return Spline(basis.clamped_knots(0.0, 1.0, 2), np.array([a, b], dtype=float))


def _check(result, items):
    assert len(result) == len(items)
    got = list(result)
    assert len(got) == len(items)
    for i, item in enumerate(items):
        assert np.array_equal(np.asarray(result[i]), np.asarray(item))
        assert np.array_equal(np.asarray(got[i]), np.asarray(item))
    arr = np.asarray(result)
    assert len(arr) == len(items)
    return arr


def test_zeros():
    z = zeros(_curve([1.0, -2.0, 2.0, -1.0]))
    arr = _check(z, z.roots)
    assert arr.dtype == float and np.array_equal(arr, z.roots) and len(z) == 3
    assert z.tangential.shape == (3,)


def test_contours_and_regions():
    c = contours(_saddle(), 0.0, 1e-3)
    arr = _check(c, c.polylines)
    assert arr.dtype == object and len(c) == 2 and c.closed.shape == (2,)
    r = sign_regions(_saddle(), 0.0, 1e-3)
    arr = _check(r, r.regions)
    assert arr.dtype == object and {x.sign for x in r} == {1, -1}
    assert r.contours is not None


def test_intersections():
    x = intersect(_line([0, 0], [1, 1]), _line([0, 1], [1, 0]))
    arr = _check(x, x.params)
    assert arr.shape == (1, 2) and np.allclose(arr, 0.5) and np.allclose(x.points, 0.5)


def test_extrema_bounds_and_true_range_are_the_enclosure():
    c = _curve([1.0, -2.0, 2.0, -1.0])
    e = extrema(c)
    arr = _check(e, (e.lo, e.hi))
    lo, hi = e
    assert (lo, hi) == bounds(c) and arr.shape == (2,) and e.min_value >= lo
    k = basis.clamped_knots(0.0, 1.0, 3)
    u, v = np.meshgrid([0.0, 0.5, 1.0], [0.0, 0.5, 1.0], indexing="ij")
    surface = Spline([k, k], np.stack([u, v, 0.3 * u * u - 0.2 * v * v], -1))
    tr = build("GAUSSIAN", surface).true_range()
    arr = _check(tr, (tr.lo, tr.hi))
    assert arr.shape == (2,) and tr.attained_lo >= tr.lo


@pytest.mark.parametrize("index", [slice(0, 1), -1])
def test_index_and_slice_like_the_sequence(index):
    z = zeros(_curve([1.0, -2.0, 2.0, -1.0]))
    assert np.array_equal(np.asarray(z[index]), z.roots[index])
