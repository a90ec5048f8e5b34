"""core.curves.scaled: Bernstein products as convolutions of scaled coefficients agree
with eq. 2.13 as ``core.spline.bezier.multiply`` evaluates it, and with pointwise
products of the factors."""
import numpy as np
import pytest

from core.curves import scaled
from core.spline import bezier


@pytest.mark.parametrize("ka, kb", [(1, 5), (4, 4), (8, 15), (22, 22)])
def test_product_matches_multiply_and_pointwise(ka, kb):
    rng = np.random.default_rng(ka * 100 + kb)
    f, g = rng.normal(size=(6, ka)), rng.normal(size=(6, kb))
    product = scaled.unscale(scaled.convolve(scaled.scale(f), scaled.scale(g)))
    reference = bezier.multiply(f, g)
    assert product.shape == reference.shape
    assert np.abs(product - reference).max() <= 1e-14 * np.abs(reference).max()
    t = np.linspace(0.0, 1.0, 7)
    values = lambda c: bezier.bernstein(c.shape[1], t) @ c.T          # (7, 6)
    assert np.allclose(values(product), values(f) * values(g), rtol=0, atol=1e-12)


def test_squared_norm_is_the_sum_of_component_squares():
    rng = np.random.default_rng(3)
    e = rng.normal(size=(5, 9, 3))
    sq = scaled.unscale(scaled.squared_norm(scaled.scale(e)))
    reference = sum(bezier.multiply(e[:, :, d], e[:, :, d]) for d in range(3))
    assert np.abs(sq - reference).max() <= 1e-14 * np.abs(reference).max()


def test_trailing_axes_broadcast():
    rng = np.random.default_rng(4)
    w, b = rng.normal(size=(4, 5, 1)), rng.normal(size=(4, 3, 2))
    product = scaled.unscale(scaled.convolve(scaled.scale(w), scaled.scale(b)))
    for d in range(2):
        reference = bezier.multiply(w[:, :, 0], b[:, :, d])
        assert np.abs(product[:, :, d] - reference).max() <= 1e-14 * np.abs(reference).max()
