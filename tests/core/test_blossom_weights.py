"""core.spline.bezier.blossom_weights skips the exact levels (arguments at the piece
ends): the weights equal full de Casteljau on every argument, bit for bit (up to the sign
of zeros), and reproduce the blossom of pieces given by their roots."""
import numpy as np

from core.spline import bezier
from tests.helpers.bernstein_roots import bernstein_from_roots


def full_casteljau(a, b, args):
    """de Casteljau on the weights at every argument, one level each (the textbook
    recursion the skipping must reproduce)."""
    s = (args - a[:, None]) / (b - a)[:, None]
    n, p = s.shape
    w = np.ones((n, 1))
    for r in range(p):
        sr = s[:, r:r + 1]
        new = np.zeros((n, r + 2))
        new[:, :-1] = w * (1.0 - sr)
        new[:, 1:] += w * sr
        w = new
    return w


def test_weights_equal_full_de_casteljau():
    rng = np.random.default_rng(4)
    for trial in range(400):
        p, n = int(rng.integers(1, 20)), int(rng.integers(1, 10))
        a = rng.uniform(-1, 1, n)
        b = a + rng.uniform(0.1, 2, n)
        choices = np.stack([a, b, a - rng.uniform(0, 1, n), b + rng.uniform(0, 1, n),
                            a + (b - a) * rng.uniform(0, 1, n)], axis=1)
        pick = rng.integers(0, 5 if trial % 3 else 2, size=(n, p))
        args = np.take_along_axis(choices, pick, axis=1)
        if trial % 2:
            args = np.sort(args, axis=1)
        fast, full = bezier.blossom_weights(a, b, args), full_casteljau(a, b, args)
        assert np.array_equal(fast + 0.0, full + 0.0)  # + 0.0: -0 and +0 alike


def test_blossom_at_ends_and_outside():
    # a degree-5 polynomial with known roots on [0, 1]: its blossom at (t, ..., t) is
    # its value at t, at any mix of end values and outside points included
    c = bernstein_from_roots([0.2, 0.5, 0.9, -0.4, 1.7])
    roots = np.array([0.2, 0.5, 0.9, -0.4, 1.7])
    for t in (0.0, 1.0, 0.3, -0.5, 1.5):
        w = bezier.blossom_weights(np.zeros(1), np.ones(1), np.full((1, 5), t))
        assert np.isclose(w[0] @ c, np.prod(t - roots) * c[0] / np.prod(-roots), atol=1e-12)
