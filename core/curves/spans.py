"""The fast route of Alg. 6.1 for polynomial curves (``cubic_approximation(...,
method="fast")``): span by span, halving at the middle, the speeds in closed form and
the plain parametric distance proven on the error's Bézier coefficients. A few array
operations per level for all pieces at once, on the branch-and-bound engine of
``core.solve`` (a ``BoxBatch`` of the source's Bézier pieces, halved by de Casteljau).

On a piece of one source span, with the source restricted to it (C(v), Bézier
coefficients of order n ≥ 5 in the local parameter v) and the Hermite cubic
B = [P0, P0 + a T0 / 3, P3 − b T1 / 3, P3] (sec. 6.1), raised to order n (eq. 2.9), the
error

    e(v) = C(v) − B(v) = R(v) − a k_1(v) T0 / 3 + b k_2(v) T1 / 3

is a vector Bézier polynomial affine in the speeds (a, b): k_j the coefficients of the
raised cubic basis function β_j, R those of C − B at a = b = 0. The speeds minimise
Σ_m ‖e_m‖² over its coefficients (a 2 x 2 solve per piece: the thesis' open question
answered in closed form, clipped to ``hermite.SPEED_RANGE``); then, on each of
``_PARTS`` equal sub-intervals (``bezier.split_uniform``), the convex hull (sec. 2.2)
gives ‖C − B‖ ≤ max_m ‖e_m‖: a proven bound of the parametric distance, which bounds
the distance both ways (every point of either curve has the point of the other at the
same parameter within it), here within a few per cent of the sampled parametric
maximum. Pieces above the tolerance are halved; the halves interpolate the source at
the cut, so pieces join where the source is G¹ with its tangent direction (C¹ under
``result.knots``).

Rational curves take the reparametrised route (``approximate``): the speed of N / w
varies along a piece, which a Hermite cubic with bounded speeds cannot follow, and
their plain parametric distance can exceed the distance several times over (5.7x on
one of the random test curves), more than the issue's sharpness allows (4x).

Shapes: N rows (pieces), n the source order, dim the dimension.
"""
from functools import lru_cache

import numpy as np

from ..solve import BoxBatch, branch_and_bound
from ..spline import bezier
from . import hermite

_PARTS = 8        # equal sub-intervals of the error for its hull bound
_MAX_DEPTH = 40   # halvings of a span


@lru_cache(maxsize=32)
def _raised_basis(order):
    """The cubic Bernstein basis raised to ``order`` (eq. 2.9) as columns (order, 1):
    β_0 + β_1 and β_2 + β_3 (the cubic at a = b = 0 is P0 (β_0 + β_1) + P3 (β_2 + β_3)),
    β_1 and β_2; the rows (2, order) of β_1, β_2; and the Gram entries Σ_m k1_m²,
    Σ k1_m k2_m, Σ k2_m² of k1 = β_1, k2 = β_2."""
    K = bezier.elevation_matrix(4, order - 4)
    k1, k2 = K[:, 1], K[:, 2]
    columns = tuple(np.ascontiguousarray(c[:, None])
                    for c in (K[:, 0] + k1, k2 + K[:, 3], k1, k2))
    return columns, np.ascontiguousarray(K[:, 1:3].T), (float(k1 @ k1), float(k1 @ k2),
                                                        float(k2 @ k2))


def fit_and_bound(rows, optimise=True):
    """The Hermite cubics (N, 4, dim) of the polynomial Bézier rows (N, n, dim) (n ≥ 5),
    their speeds (N, 2) and the proven bound (N,) of the parametric distance between
    each cubic and its row."""
    n = rows.shape[1]
    (start, end, k1, k2), k12, (s11, s12, s22) = _raised_basis(n)
    p0, p3 = rows[:, 0], rows[:, -1]
    u = rows[:, 1] - p0
    u *= (n - 1) / 3.0                                  # T0 / 3, T0 = d/dv at v = 0
    v = rows[:, -2] - p3
    v *= (n - 1) / 3.0                                  # −T1 / 3
    R = rows - start * p0[:, None] - end * p3[:, None]
    if optimise:   # normal equations of min Σ_m ‖R_m − a k1_m T0 / 3 + b k2_m T1 / 3‖²
        A11, A22 = s11 * hermite.dot(u, u), s22 * hermite.dot(v, v)
        A12 = s12 * hermite.dot(u, v)
        kr = k12 @ R                                     # (N, 2, dim)
        r1, r2 = hermite.dot(u, kr[:, 0]), hermite.dot(v, kr[:, 1])
        speeds = hermite.solve_speeds(A11, A12, A22, r1, r2, 1e-12 * (A11 + A22) + 1e-300)
    else:
        speeds = np.ones((len(rows), 2))
    err = R - (speeds[:, None, :1] * k1) * u[:, None] - (speeds[:, None, 1:] * k2) * v[:, None]
    parts = _split_rows(n) @ err                        # (N, parts n, dim)
    squares = hermite.dot(parts, parts)
    cubics = np.stack([p0, p0 + speeds[:, :1] * u, p3 + speeds[:, 1:] * v, p3], axis=1)
    return cubics, speeds, np.sqrt(squares.max(axis=1))


@lru_cache(maxsize=32)
def _split_rows(order):
    """The matrix (_PARTS order, order) of ``bezier.split_uniform``: a row's coefficients
    on each of the _PARTS equal sub-intervals, all components in one product."""
    return np.ascontiguousarray(
        bezier.split_uniform(np.eye(order), _PARTS).reshape(order, -1).T)


def approximate(source, limit, optimise=True, max_pieces=200_000, tol=None):
    """Cubics within the distance ``limit`` of ``source`` (``source.Source`` of a
    polynomial curve of order ≥ 5), span by span: (t0, t1, cubics, speeds, bounds)
    ordered along the curve.
    Raises ValueError (naming ``tol``, default ``limit``) when the halvings or the piece
    count run out."""
    tol = limit if tol is None else tol
    found = []
    count = [0]

    def assess(batch, _fresh, depth):
        (hom,) = batch.arrays
        cub, speeds, bound = fit_and_bound(hom, optimise)
        ok = bound <= limit
        found.append((batch.box[ok, 0, 0], batch.box[ok, 0, 1], cub[ok], speeds[ok],
                       bound[ok]))
        count[0] += int(ok.sum())
        if ok.all():
            return None
        if depth == _MAX_DEPTH:
            raise ValueError(f"tol {tol:.3g} not reached after {_MAX_DEPTH} halvings of a "
                             f"span")
        if count[0] + 2 * int((~ok).sum()) > max_pieces:
            raise ValueError(f"tol {tol:.3g} needs more than {max_pieces} cubics")
        return ~ok, None

    brk = source.breaks
    box = np.stack([brk[:-1], brk[1:]], axis=1)[:, None, :]
    branch_and_bound(BoxBatch([source.pieces], box), assess)
    t0 = np.concatenate([f[0] for f in found])
    order = np.argsort(t0, kind="stable")
    return [t0[order]] + [np.concatenate([f[i] for f in found])[order] for i in range(1, 5)]
