"""Bernstein products of small batches as convolutions of scaled coefficients (eq. 2.13).

With the scaled coefficients f̂_i = C(p, i) f_i of a polynomial f of degree p, f(t) =
Σ f̂_i t^i (1 − t)^(p − i) is a homogeneous polynomial in (t, 1 − t), so the product of two
is the plain convolution ĥ_m = Σ_(i+j=m) f̂_i ĝ_j, and h_m = ĥ_m / C(p + q, m). This is eq.
2.13 with its weights C(p, i) C(q, j) / C(p + q, m) folded into the factors and the result:
O(k l) products per row instead of ``bezier.multiply``'s dense (k l) x (k + l − 1) matrix
(which the batch engines keep for its bit-exact rows). The weights of each output
coefficient are a convex combination (they sum to one), so each coefficient carries a few
roundings relative to max |f| max |g|, as with ``bezier.multiply``: the rounding allowance
of ``approximate`` covers both.

Batches are (N, k[, ...]): rows first, the Bernstein index on axis 1, any trailing axes
(components) carried along.
"""
from functools import lru_cache

import numpy as np
from math import comb


@lru_cache(maxsize=128)
def binomials(order):
    """C(order − 1, i), i < order, shaped (order,)."""
    out = np.array([comb(order - 1, i) for i in range(order)], dtype=float)
    out.flags.writeable = False
    return out


@lru_cache(maxsize=128)
def _diagonals(ka, kb):
    """Index arrays (ka, kb): row i and column i + j of a (ka, ka + kb − 1) layout whose
    column sums are the convolution."""
    rows = np.broadcast_to(np.arange(ka)[:, None], (ka, kb))
    cols = np.arange(ka)[:, None] + np.arange(kb)[None, :]
    return rows, cols


def _shape(order, ndim):
    return (1, order) + (1,) * (ndim - 2)


def scale(f):
    """Scaled coefficients f̂ of a batch f (N, k[, ...])."""
    return f * binomials(f.shape[1]).reshape(_shape(f.shape[1], f.ndim))


def unscale(f):
    """Bernstein coefficients of a scaled batch (the inverse of ``scale``)."""
    return f / binomials(f.shape[1]).reshape(_shape(f.shape[1], f.ndim))


def anti_diagonal_sums(outer):
    """Sums along the anti-diagonals i + j = m of outer products (N, ka, kb[, ...]):
    (N, ka + kb − 1[, ...])."""
    n, ka, kb = outer.shape[:3]
    rows, cols = _diagonals(ka, kb)
    laid = np.zeros((n, ka, ka + kb - 1) + outer.shape[3:])
    laid[:, rows, cols] = outer
    return laid.sum(axis=1)


def convolve(a, b):
    """Product of scaled batches a (N, ka[, ...]) and b (N, kb[, ...]), scaled: the
    convolution along axis 1 (trailing axes broadcast elementwise)."""
    return anti_diagonal_sums(a[:, :, None] * b[:, None, :])


def squared_norm(e):
    """Scaled coefficients (N, 2 k − 1) of ‖e‖² for a scaled vector batch e (N, k, dim):
    Σ_d e_d * e_d, the sum over components taken inside the outer product."""
    return anti_diagonal_sums(e @ np.swapaxes(e, 1, 2))
