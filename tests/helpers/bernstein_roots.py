"""Scalar Bézier curves with known roots, for root-finder tests and benches."""
import math

import numpy as np


def bernstein_from_roots(roots, scale=1.0):
    """Bernstein coefficients on [0, 1] of scale * prod (t - r): products of linear
    factors (-r, 1 - r) by the Bernstein product formula (eq. 2.13), independent of
    core.algebra."""
    c = np.array([float(scale)])
    for r in roots:
        p = len(c) - 1
        new = np.zeros(p + 2)
        lin = (-r, 1.0 - r)
        for i in range(p + 1):
            for j in range(2):
                new[i + j] += c[i] * lin[j] * math.comb(p, i) / math.comb(p + 1, i + j)
        c = new
    return c
