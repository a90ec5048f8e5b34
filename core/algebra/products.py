"""Bernstein products of splines (core.algebra, thesis 2.1.3): Bezier pieces of both
factors, one batched Bernstein product, reduction to the minimal knot vector.

Products (2.1.3). Three ways to exact B-spline products were weighed, measured in
``bench/bench_algebra.py`` (bicubic 8x8 surface, this 2-core machine, shared with other
jobs, so medians moved by up to 2x between runs):

- Bezier decomposition + batched Bernstein product (eq. 2.12-2.14) + reduction to the
  minimal knot vector: the method used. Both factors are cut into Bezier pieces on the
  merged breaks (an Oslo map per axis, a plain gather when a factor is in Bezier form),
  all pieces are multiplied at once (``bezier.product``: the v index spread by a strided
  copy, one batched matrix product, anti-diagonal sums over u; no outer product is
  formed), and the result is brought to the minimal knot vector by dual functionals:
  each B-spline coefficient is the blossom of one Bezier piece under its support, the
  piece with the least rounding amplification (``bezier.reduction_rows``). That is exact
  knot removal (the continuity is known) as one banded map per axis, vectorised, with no
  sequential removal sweeps; where the multiplicity is the degree it is a gather.
  n^ = S_u x S_v 0.2 ms; l^11 * l^22 0.13-0.20 ms at 8.8e-16 relative error; the |L^|
  chain 1.2-1.8 ms (0.9-1.1 ms in Bezier form). Knot plans are cached by knot vector (as
  IRIT caches its alpha matrices); a cold first call costs ~3-5x more.
- Interpolation at the Greville nodes of the minimal knot vector (the thesis' way): the
  same knots, and with every collocation matrix and inverse cached it is about as fast
  (l^11 * l^22 0.10-0.18 ms, the |L^| chain 1.4-3.8 ms), but it is 4 orders of magnitude
  less accurate: the collocation systems of degree 14 are ill-conditioned, l^11 * l^22
  comes back with 5e-12 relative error and |L^| with 1e-11 (Bernstein: 9e-16, 6e-16),
  and the conditioning worsens with the degree (30 for k1^2 + k2^2). Cold, it also has
  to build and invert an n x n matrix per axis.
- Blossoming directly on the minimal knot vector (IRIT's continuity-keeping method)
  needs a blossom per coefficient and per product term: 100-2000x slower on surfaces in
  IRIT's own measurement; not implemented. (bspy's blossom chains, same minimal knots:
  l^11 * l^22 in 17-40 ms, 100-280x slower than here.)

So: Bernstein products per piece, reduced by dual functionals. ``minimal=False`` skips the
reduction and returns the C0 Bezier-form result (every interior break at multiplicity =
degree, except where the product is discontinuous); same geometry, 10-30% faster on the
property chains, more coefficients.

Both factors' coefficients are cut into Bezier pieces through the extraction maps of
``core.algebra.plans`` (``_pieces_of``), multiplied by a bilinear form of their columns
(``_form``, ``_sum_form``; ``bezier.product``), and assembled back to B-spline form by
the reduction maps (``_assemble``). Shapes: coefficients ``(n_0[, n_1], D)``, piece
batches ``(N, k_0[, k_1], C)``.
"""
from functools import lru_cache

import numpy as np

from ..spline import bezier as _bez
from .checks import _check_pair, _make
from .plans import _kb, _product_axis


# ------------------------------------------------------ piece batches
def _assemble(pieces, counts, reductions):
    """B-spline coefficients from Bezier pieces (N, K.., E) laid out over a grid of
    ``counts`` pieces, through the per-axis reduction maps."""
    nvar = len(counts)
    orders = pieces.shape[1:-1]
    E = pieces.shape[-1]
    if nvar == 1:
        X = pieces.reshape(counts[0] * orders[0], E)
    else:
        X = pieces.reshape(tuple(counts) + tuple(orders) + (E,))
        perm = []
        for a in range(nvar):
            perm += [a, nvar + a]
        X = X.transpose(perm + [2 * nvar]).reshape(
            tuple(c * o for c, o in zip(counts, orders)) + (E,))
    for axis, red in enumerate(reductions):
        X = red.apply(X, axis)
    return X


def _homogeneous(s):
    """Homogeneous coefficients with a weight column (ones for a polynomial spline)."""
    if s.rational:
        return s.coefs
    return np.concatenate([s.coefs, np.ones(s.coefs.shape[:-1] + (1,))], axis=-1)


def _bilinear(s_coefs, s, t_coefs, t, form, rational, minimal):
    """Exact product spline of coefficient arrays on s's and t's knots, combined by a
    bilinear ``form`` (C_s, C_t, E) of their columns (eq. 2.13/2.14 per Bezier piece)."""
    plans = [_product_axis(_kb(ks), os, _kb(kt), ot, bool(minimal))
             for ks, os, kt, ot in zip(s.knots, s.orders, t.knots, t.orders)]
    P = _pieces_of(s_coefs, [p[2] for p in plans], s.orders)
    Q = _pieces_of(t_coefs, [p[3] for p in plans], t.orders)
    R = _bez.product(P, Q, form)
    counts = [len(p[0]) - 1 for p in plans]
    coefs = _assemble(R, counts, [p[4] for p in plans])
    return _make([p[1] for p in plans], coefs, rational)


def _pieces_of(coefs, maps, orders):
    X = coefs
    for axis, m in enumerate(maps):
        X = m.apply(X, axis)
    nvar = len(orders)
    if nvar == 1:
        return X.reshape(-1, orders[0], X.shape[-1])
    shape = []
    for axis in range(nvar):
        shape += [X.shape[axis] // orders[axis], orders[axis]]
    X = X.reshape(shape + [X.shape[-1]])
    perm = [2 * a for a in range(nvar)] + [2 * a + 1 for a in range(nvar)] + [2 * nvar]
    return X.transpose(perm).reshape((-1,) + tuple(orders) + (X.shape[-1],))


# ------------------------------------------------------------- forms (cached)
@lru_cache(maxsize=256)
def _form(kind, ds, dt, homogeneous):
    """Bilinear form (C_s, C_t, E) of the columns for an operation on Cartesian
    dimensions ds, dt; homogeneous forms add the weight column (w_s * w_t last)."""
    if kind == "mul":
        dout = max(ds, dt)
        F = np.zeros((ds, dt, dout))
        for e in range(dout):
            F[0 if ds == 1 else e, 0 if dt == 1 else e, e] = 1.0
    elif kind == "dot":
        F = np.zeros((ds, dt, 1))
        F[np.arange(ds), np.arange(ds), 0] = 1.0
    elif kind == "cross":
        if ds == 3:
            F = np.zeros((3, 3, 3))
            for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
                F[a, b, c] = 1.0
                F[b, a, c] = -1.0
        else:
            F = np.zeros((2, 2, 1))
            F[0, 1, 0], F[1, 0, 0] = 1.0, -1.0
    else:
        raise AssertionError(kind)
    if homogeneous:
        H = np.zeros((ds + 1, dt + 1, F.shape[2] + 1))
        H[:ds, :dt, :-1] = F
        H[ds, dt, -1] = 1.0
        F = H
    F.setflags(write=False)
    return F


@lru_cache(maxsize=64)
def _sum_form(d, sign):
    """(X1 w2 + sign X2 w1, w1 w2) over homogeneous columns (eq. 2.11)."""
    F = np.zeros((d + 1, d + 1, d + 1))
    for e in range(d):
        F[e, d, e] = 1.0
        F[d, e, e] = sign
    F[d, d, d] = 1.0
    F.setflags(write=False)
    return F


def _product(s, t, kind, minimal, what):
    _check_pair(s, t, what)
    hom = s.rational or t.rational
    sc = _homogeneous(s) if hom else s.coefs
    tc = _homogeneous(t) if hom else t.coefs
    if kind == "mul" and not hom and s.dim == 1 and t.dim == 1:
        form = None
    else:
        form = _form(kind, s.dim, t.dim, hom)
    return _bilinear(sc, s, tc, t, form, hom, minimal)
