"""Symbolic spline algebra: derivatives, sums, products, composition (thesis 2.1, 6.2).

Every operator returns an exact ``Spline`` (polynomial or rational) of the result, so the
operators compose freely (the closure of 2.1). Shape conventions are those of
``core.spline``: coefficients ``(n_0[, n_1], D)``, homogeneous with the weight last when
rational. Bezier piece batches follow ``core.bezier``: ``(N, k_0[, k_1], C)``.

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

Rational results are kept in homogeneous form throughout: products multiply homogeneous
numerators and weights (one bilinear form over all columns, ``bezier.product``), sums use
the common denominator of eq. 2.11 (or add numerators when the weights are the same),
division and ``rational`` build quotients of polynomial splines, the derivative of a
rational spline is its quotient rule (X'w - Xw') / w^2.

Composition (6.2, ``compose``) splits the inner curve where it crosses the outer spline's
knot lines (one batched Bernstein root isolation over all (curve piece, knot line) pairs
of both directions, ``bezier.roots_split``) and composes the Bernstein bases of each
patch with each curve piece (``bezier.composed_bases``: one matrix product per degree),
contracted with the patches in two batched matrix products (``bezier.composed_patch``),
all sub-pieces at once; the knot-dependent parts (levels, extraction blocks, reduction
rows) are cached plans. Cubic uv-curve on the bicubic 8x8: 0.28-0.35 ms warm (was
0.8-1.1 ms with per-step Bernstein products and ``bezier.roots``), order 19, exact to
6e-16; cold ~1.2-1.6 ms, mostly the extraction and reduction plans.

Bad input raises ``ValueError`` saying what does not match: parameter counts, domains
(equal up to 1e-12 of their width; knot values that close are merged), dimensions,
zero weights of a rational operand, axes, orders (the constructor), curves leaving the
outer domain. Knot plans (maps per axis) are cached by knot vector, 256 of each kind.
"""
from functools import lru_cache

import numpy as np

from . import basis as _basis
from . import bezier as _bez
from .spline import Spline

__all__ = ["derivative", "elevate", "add", "subtract", "scale", "multiply", "dot",
           "cross", "component", "divide", "rational", "compose", "normal"]

# Knot values and domain ends closer than this (relative to the domain width) are equal.
_SNAP = 1e-12
_NO_KNOT = 1 << 30  # continuity where a factor has no knot


# ------------------------------------------------------------------ results
def _make(knots, coefs, rational=False):
    """A Spline from knots and coefficients this module computed (valid by construction)."""
    return Spline.trusted(knots, coefs, rational)


# ------------------------------------------------------------------ validation
def _require_spline(s, what):
    if not isinstance(s, Spline):
        raise ValueError(f"{what}: expected a Spline, got {type(s).__name__}")


def _check_weights(s, what):
    if s.rational:
        w = s.coefs[..., -1]
        zero = np.argwhere(w == 0.0)
        if zero.size:
            raise ValueError(
                f"{what}: rational spline has zero weight(s) at coefficient index "
                f"{tuple(int(i) for i in zero[0])}; weights must be non-zero")


def _check_axis(s, axis, what):
    if not isinstance(axis, (int, np.integer)) or not 0 <= axis < s.nvar:
        raise ValueError(f"{what}: axis {axis} out of range for a spline with "
                         f"{s.nvar} parameter(s)")


def _check_pair(s, t, what):
    _require_spline(s, what)
    _require_spline(t, what)
    if s.nvar != t.nvar:
        raise ValueError(f"{what}: parameter counts do not match: {s.nvar} vs {t.nvar}")
    for axis, ((a0, a1), (b0, b1)) in enumerate(zip(_domain(s), _domain(t))):
        tol = _SNAP * max(a1 - a0, b1 - b0)
        if abs(a0 - b0) > tol or abs(a1 - b1) > tol:
            raise ValueError(f"{what}: domains do not match on axis {axis}: "
                             f"[{a0}, {a1}] vs [{b0}, {b1}]")
    _check_weights(s, what)
    _check_weights(t, what)


def _is_constant(x):
    return not isinstance(x, Spline)


def _as_constant(c, what):
    arr = np.asarray(c, dtype=float)
    if arr.ndim > 1:
        raise ValueError(f"{what}: constants must be scalars or 1-D vectors, got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: constant has non-finite values")
    return arr


# --------------------------------------------------- knot structure (cached)
def _kb(k):
    return np.ascontiguousarray(k, dtype=float).tobytes()


def _arr(b):
    return np.frombuffer(b, dtype=float)


@lru_cache(maxsize=4096)
def _structure(kb, order):
    """(lo, hi, interior distinct values, their multiplicities) of a knot vector."""
    k = _arr(kb)
    n = len(k) - order
    lo, hi = float(k[order - 1]), float(k[n])
    values, counts = np.unique(k, return_counts=True)
    inside = (values > lo) & (values < hi)
    return lo, hi, values[inside], counts[inside]


def _domain(s):
    return [_structure(_kb(k), o)[:2] for k, o in zip(s.knots, s.orders)]


def _continuity(order, mults):
    return np.where(mults > 0, order - 1 - mults, _NO_KNOT)


def _merge(kb_s, order_s, kb_t, order_t):
    """Breaks of two knot vectors on s's domain: (breaks, mult_s, mult_t) over the
    merged interior values (t's values snapped onto s's within _SNAP)."""
    lo, hi, vs, ms = _structure(kb_s, order_s)
    _, _, vt, mt = _structure(kb_t, order_t)
    tol = _SNAP * (hi - lo)
    vt = vt.copy()
    if vs.size and vt.size:
        pos = np.clip(np.searchsorted(vs, vt), 1, len(vs)) - 1
        for shift in (0, 1):
            cand = np.clip(pos + shift, 0, len(vs) - 1)
            close = np.abs(vs[cand] - vt) <= tol
            vt = np.where(close, vs[cand], vt)
    keep = (vt > lo + tol) & (vt < hi - tol)
    vt, mt = vt[keep], mt[keep]
    values = np.union1d(vs, vt)
    mult_s = np.zeros(len(values), dtype=int)
    mult_t = np.zeros(len(values), dtype=int)
    mult_s[np.searchsorted(values, vs)] = ms
    np.add.at(mult_t, np.searchsorted(values, vt), mt)
    breaks = np.concatenate([[lo], values, [hi]])
    return breaks, mult_s, mult_t


def _snap(knots, values, tol):
    """Knot vector with every knot within ``tol`` of one of the sorted ``values`` moved
    onto it (so that knot vectors merged up to rounding refine exactly)."""
    if values.size == 0:
        return knots
    pos = np.clip(np.searchsorted(values, knots), 1, len(values)) - 1
    out = knots
    for shift in (0, 1):
        cand = np.clip(pos + shift, 0, len(values) - 1)
        close = (np.abs(values[cand] - out) <= tol) & (values[cand] != out)
        if np.any(close):
            out = np.where(close, values[cand], out)
    return out


def _knot_vector(breaks, mults, order):
    return np.concatenate([np.full(order, breaks[0]), np.repeat(breaks[1:-1], mults),
                           np.full(order, breaks[-1])])


# Maps with at most this many entries are applied as one dense matrix product (BLAS beats
# gathers there); larger ones by their band structure, so that big splines stay linear.
_DENSE_LIMIT = 1 << 16


class _Map:
    """A linear map (m, n) along one axis of a coefficient array, stored by structure:
    identity; a gather (``index``); or banded rows (row j = sum_k W[j, k] X[start_j + k])
    split into copy rows (one gather) and blend rows (a loop over the band width, at
    most the order). Oslo refinement, Bezier extraction and the dual-functional reduction
    all have this form; at knots of multiplicity >= the degree most rows are copies.
    Small maps also keep their dense matrix."""
    __slots__ = ("m", "n", "index", "identity", "dense", "copy_rows", "copy_cols",
                 "blend_rows", "start", "W")

    def __init__(self, n, start, W):
        self.m, K = W.shape
        self.n = n
        cols = start[:, None] + np.arange(K)[None, :]
        unit = (np.count_nonzero(W, axis=1) == 1) & (np.max(W, axis=1) == 1.0)
        self.copy_rows = np.flatnonzero(unit)
        self.copy_cols = cols[unit, np.argmax(W[unit], axis=1)] if unit.any() else \
            np.zeros(0, dtype=int)
        self.blend_rows = np.flatnonzero(~unit)
        self.start, self.W = start, W
        self.index = self.copy_cols if unit.all() else None
        self.identity = (self.index is not None and self.m == n
                         and np.array_equal(self.index, np.arange(n)))
        self.dense = None
        if self.index is None and self.m * n <= _DENSE_LIMIT:
            dense = np.zeros((self.m, n))
            np.put_along_axis(dense, np.minimum(cols, n - 1), W, axis=1)
            self.dense = dense

    @classmethod
    def from_dense(cls, mat):
        nz = mat != 0
        start = np.argmax(nz, axis=1)
        last = mat.shape[1] - 1 - np.argmax(nz[:, ::-1], axis=1)
        K = int(max(1, np.max(np.where(nz.any(axis=1), last - start + 1, 1))))
        start = np.clip(start, 0, max(mat.shape[1] - K, 0))
        cols = np.minimum(start[:, None] + np.arange(K)[None, :], mat.shape[1] - 1)
        W = np.take_along_axis(mat, cols, axis=1)
        # a clipped column repeated at the right edge would count twice
        W = np.where(start[:, None] + np.arange(K)[None, :] < mat.shape[1], W, 0.0)
        return cls(mat.shape[1], start, W)

    @classmethod
    def gather(cls, index, n):
        index = np.asarray(index)
        return cls(n, index, np.ones((len(index), 1)))

    def apply(self, X, axis):
        if self.identity:
            return X
        if self.index is not None:
            return np.take(X, self.index, axis=axis)
        if self.dense is not None:
            return _dense_apply(self.dense, X, axis)
        Xv = np.moveaxis(X, axis, 0)
        rest = Xv.shape[1:]
        X2 = Xv.reshape(self.n, -1)
        out = np.empty((self.m, X2.shape[1]))
        out[self.copy_rows] = X2[self.copy_cols]
        if self.blend_rows.size:
            s = self.start[self.blend_rows]
            Wb = self.W[self.blend_rows]
            acc = Wb[:, :1] * X2[s]
            for k in range(1, Wb.shape[1]):
                acc += Wb[:, k:k + 1] * X2[np.minimum(s + k, self.n - 1)]
            out[self.blend_rows] = acc
        return np.moveaxis(out.reshape((self.m,) + rest), 0, axis)


def _dense_apply(matrix, X, axis):
    shape = X.shape
    pre = int(np.prod(shape[:axis], dtype=int))
    post = int(np.prod(shape[axis + 1:], dtype=int))
    m = matrix.shape[0]
    if axis == 0:
        out = matrix @ X.reshape(shape[0], post)
    elif post == 1:
        out = X.reshape(pre, shape[axis]) @ matrix.T
    else:
        out = np.matmul(matrix, X.reshape(pre, shape[axis], post))
    return out.reshape(shape[:axis] + (m,) + shape[axis + 1:])


class _Block:
    """The same small matrix (k_out, k_in) on every Bezier piece of a stacked axis
    (S * k_in -> S * k_out): degree elevation of pieces, eq. 2.9."""
    __slots__ = ("block", "identity")

    def __init__(self, block):
        self.block = block
        self.identity = False

    def apply(self, X, axis):
        k_out, k_in = self.block.shape
        shape = X.shape
        S = shape[axis] // k_in
        Y = X.reshape(shape[:axis] + (S, k_in) + shape[axis + 1:])
        Y = np.moveaxis(np.tensordot(self.block, Y, axes=([1], [axis + 1])), 0, axis + 1)
        return Y.reshape(shape[:axis] + (S * k_out,) + shape[axis + 1:])


class _Chain:
    """Maps applied one after the other along the same axis."""
    __slots__ = ("maps", "identity")

    def __init__(self, maps):
        self.maps = [m for m in maps if not m.identity]
        self.identity = not self.maps

    def apply(self, X, axis):
        for m in self.maps:
            X = m.apply(X, axis)
        return X


@lru_cache(maxsize=256)
def _extraction(kb, order, breaks_b):
    """Map from B-spline coefficients to the stacked Bezier pieces (S*order rows) on
    ``breaks`` (a superset of the spline's interior knots): Oslo refinement to the knot
    vector with every break at multiplicity = order; a plain gather when the knots are
    already in Bezier form on these breaks (clamped, every break of multiplicity >= the
    degree: the coefficients of each span are its Bezier coefficients)."""
    breaks = _arr(breaks_b)
    knots = _snap(_arr(kb), breaks, _SNAP * (breaks[-1] - breaks[0]))
    n = len(knots) - order
    lo, hi, values, counts = _structure(knots.tobytes(), order)
    if (len(values) == len(breaks) - 2 and np.array_equal(values, breaks[1:-1])
            and np.all(counts >= order - 1) and _basis.is_clamped(knots, order)):
        mu = np.searchsorted(knots, breaks[:-1], side="right") - 1
        index = ((mu - (order - 1))[:, None] + np.arange(order)[None, :]).ravel()
        return _Map.gather(index, n)
    return _Map.from_dense(_basis.refinement_matrix(knots, order, np.repeat(breaks, order)))


@lru_cache(maxsize=256)
def _reduction(breaks_b, order, mults_b):
    breaks = _arr(breaks_b)
    mults = np.frombuffer(mults_b, dtype=int)
    knots = _knot_vector(breaks, mults, order)
    piece, W = _bez.reduction_rows(breaks, knots, order)
    return _Map((len(breaks) - 1) * order, piece * order, W), knots


@lru_cache(maxsize=256)
def _product_axis(kb_s, order_s, kb_t, order_t, minimal):
    breaks, ms, mt = _merge(kb_s, order_s, kb_t, order_t)
    order = order_s + order_t - 1
    cont = np.minimum(_continuity(order_s, ms), _continuity(order_t, mt))
    mults = np.clip(order - 1 - cont, 1, order)
    if not minimal:
        mults = np.maximum(mults, max(order - 1, 1))
    bb = breaks.tobytes()
    red, knots = _reduction(bb, order, mults.astype(int).tobytes())
    return breaks, knots, _extraction(kb_s, order_s, bb), _extraction(kb_t, order_t, bb), red


@lru_cache(maxsize=256)
def _elevation_axis(kb, order, times):
    """Map raising a B-spline by ``times`` degrees along one axis, and the new knots
    (clamped; every interior multiplicity + times, so the continuity is unchanged):
    Bezier extraction, eq. 2.9 on each piece, dual-functional reduction."""
    lo, hi, values, counts = _structure(kb, order)
    breaks = np.concatenate([[lo], values, [hi]])
    new_order = order + times
    ext = _extraction(kb, order, breaks.tobytes())
    E = _bez.elevation_matrix(order, times)
    mults = np.minimum(counts + times, new_order)
    red, knots = _reduction(breaks.tobytes(), new_order, mults.astype(int).tobytes())
    return _Chain([ext, _Block(E), red]), knots


@lru_cache(maxsize=256)
def _common_axis(kb_s, order_s, kb_t, order_t):
    """Maps bringing two splines to one order and knot vector along an axis (2.1.2):
    elevate the lower order, then refine both to the union of the knots (the higher
    multiplicity at each knot)."""
    order = max(order_s, order_t)
    maps, knots_list = [], []
    for kb, o in ((kb_s, order_s), (kb_t, order_t)):
        if o < order:
            m, k = _elevation_axis(kb, o, order - o)
        else:
            m, k = _Chain([]), _arr(kb)
        maps.append(m)
        knots_list.append(k)
    breaks, ms, mt = _merge(_kb(knots_list[0]), order, _kb(knots_list[1]), order)
    knots = _knot_vector(breaks, np.maximum(ms, mt), order)
    out = []
    tol = _SNAP * (knots[-1] - knots[0])
    for k, m in zip(knots_list, maps):
        k = _snap(k, breaks, tol)
        if len(k) == len(knots) and np.array_equal(k, knots):
            out.append(m)
        else:
            out.append(_Chain([m, _Map.from_dense(_basis.refinement_matrix(k, order, knots))]))
    return knots, out[0], out[1]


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


# ------------------------------------------------------------- derivative
def derivative(s, axis=0):
    """Partial derivative along ``axis`` as an exact spline.

    Polynomial: eq. 2.4/2.5, ``Q_i = p (P_{i+1} - P_i) / (t_{i+p+1} - t_{i+1})`` on the
    knot vector without its first and last knot (order p). Rational: the quotient rule
    (X'w - Xw') / w^2 as a rational spline (numerator raised one degree to the order of
    w^2), exact. Order-1 splines differentiate to zero (same knots)."""
    _require_spline(s, "derivative")
    _check_axis(s, axis, "derivative")
    _check_weights(s, "derivative")
    order = s.orders[axis]
    if order == 1:
        return _make(s.knots, np.zeros(s.shape + (s.dim,)))
    if s.rational:
        return _rational_derivative(s, axis)
    return _poly_derivative(s.knots, s.coefs, order, axis)


def _poly_derivative(knots, coefs, order, axis):
    k = knots[axis]
    n = coefs.shape[axis]
    P = np.moveaxis(coefs, axis, 0)
    denom = k[order:order + n - 1] - k[1:n]
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(denom > 0, (order - 1) / np.where(denom > 0, denom, 1.0), 0.0)
    Q = (P[1:] - P[:-1]) * factor.reshape((-1,) + (1,) * (P.ndim - 1))
    new_knots = list(knots)
    new_knots[axis] = k[1:-1]
    return _make(new_knots, np.moveaxis(Q, 0, axis))


def _rational_derivative(s, axis):
    d = s.dim
    H = s.coefs  # (X, w)
    Hd = _poly_derivative(s.knots, H, s.orders[axis], axis)  # (X', w')
    # numerator X'_e w - w' X_e : bilinear in (Hd, H)
    F = np.zeros((d + 1, d + 1, d))
    for e in range(d):
        F[e, d, e] = 1.0
        F[d, e, e] = -1.0
    num = _bilinear(Hd.coefs, Hd, H, s, F, False, True)
    w = _make(s.knots, H[..., -1:])
    den = _bilinear(w.coefs, w, w.coefs, w, None, False, True)
    return rational(num, den)


# ------------------------------------------------------------- elevation
def elevate(s, axis=0, times=1):
    """Degree elevation of a B-spline along ``axis`` by ``times`` (eq. 2.9 on every Bezier
    piece, back to B-spline form with every interior knot multiplicity + times, so the
    continuity is unchanged); the geometry is unchanged. Unclamped knot vectors come back
    clamped to the domain."""
    _require_spline(s, "elevate")
    _check_axis(s, axis, "elevate")
    if not isinstance(times, (int, np.integer)) or times < 0:
        raise ValueError(f"elevate: times must be a non-negative integer, got {times!r}")
    if times == 0:
        return s
    m, knots = _elevation_axis(_kb(s.knots[axis]), s.orders[axis], int(times))
    new_knots = list(s.knots)
    new_knots[axis] = knots
    return _make(new_knots, m.apply(s.coefs, axis), s.rational)


def _to_common(s, t):
    """Coefficient arrays of s and t on one order and knot vector per axis."""
    sc, tc = s.coefs, t.coefs
    knots = []
    for axis in range(s.nvar):
        ks, kt = s.knots[axis], t.knots[axis]
        if s.orders[axis] == t.orders[axis] and ks.shape == kt.shape and np.array_equal(ks, kt):
            knots.append(ks)
            continue
        k, ms, mt = _common_axis(_kb(ks), s.orders[axis], _kb(kt), t.orders[axis])
        sc, tc = ms.apply(sc, axis), mt.apply(tc, axis)
        knots.append(k)
    return knots, sc, tc


# ------------------------------------------------------------- sums
def add(s, t):
    """s + t for splines over the same domain (2.1.2: common order by elevation, common
    knots by refinement, then the coefficients add; rational: eq. 2.11 over a common
    denominator, or the numerators alone when the weights are the same), or s + constant
    (added to every coefficient, eq. 2.10; times the weights when rational)."""
    if isinstance(s, Spline) and _is_constant(t):
        return _add_constant(s, t)
    if isinstance(t, Spline) and _is_constant(s):
        return _add_constant(t, s)
    return _add(s, t, 1.0, "add")


def subtract(s, t):
    """s - t (see ``add``)."""
    if isinstance(s, Spline) and _is_constant(t):
        return _add_constant(s, -_as_constant(t, "subtract"))
    return _add(s, t, -1.0, "subtract")


def _add_constant(s, c):
    c = _as_constant(c, "add")
    _check_weights(s, "add")
    if c.ndim == 1 and c.shape[0] not in (1, s.dim):
        raise ValueError(f"add: a constant of {c.shape[0]} components does not fit a "
                         f"{s.dim}-D spline")
    if s.rational:
        coefs = s.coefs.copy()
        coefs[..., :-1] += c * s.coefs[..., -1:]
        return _make(s.knots, coefs, True)
    return _make(s.knots, s.coefs + c, False)


def _add(s, t, sign, what):
    _check_pair(s, t, what)
    if s.dim != t.dim:
        raise ValueError(f"{what}: dimensions do not match: {s.dim} vs {t.dim}")
    if s.rational or t.rational:
        if s.rational and t.rational and _same_weights(s, t):
            knots = s.knots
            coefs = s.coefs.copy()
            coefs[..., :-1] += sign * t.coefs[..., :-1]
            return _make(knots, coefs, True)
        return _bilinear(_homogeneous(s), s, _homogeneous(t), t, _sum_form(s.dim, sign),
                         True, True)
    knots, sc, tc = _to_common(s, t)
    return _make(knots, sc + sign * tc, False)


def _same_weights(s, t):
    if s.orders != t.orders:
        return False
    for ks, kt in zip(s.knots, t.knots):
        if ks.shape != kt.shape or not np.array_equal(ks, kt):
            return False
    return np.array_equal(s.coefs[..., -1], t.coefs[..., -1])


def scale(s, c):
    """c * s for a constant c: a scalar, a vector of s's dimension (componentwise), or a
    vector times a scalar spline (giving a vector spline)."""
    _require_spline(s, "scale")
    c = _as_constant(c, "scale")
    if c.ndim == 1 and c.shape[0] not in (1, s.dim) and s.dim != 1:
        raise ValueError(f"scale: a constant of {c.shape[0]} components does not fit a "
                         f"{s.dim}-D spline")
    if s.rational:
        num = s.coefs[..., :-1] * c
        return _make(s.knots, np.concatenate([num, s.coefs[..., -1:]], axis=-1), True)
    return _make(s.knots, s.coefs * c, False)


# ------------------------------------------------------------- products
def multiply(s, t, minimal=True):
    """s * t: scalar*scalar, scalar*vector, vector*scalar splines (exact B-spline product
    with the minimal knot vector of 2.1.3), or a spline times a constant. Rational
    factors multiply homogeneous numerators and weights. ``minimal=False`` returns the
    Bezier-form (C0) result instead of the minimal knot vector."""
    if _is_constant(t):
        return scale(s, t)
    if _is_constant(s):
        return scale(t, s)
    _require_spline(s, "multiply")
    _require_spline(t, "multiply")
    if s.dim != 1 and t.dim != 1:
        raise ValueError(f"multiply: a {s.dim}-D by a {t.dim}-D spline; one factor must "
                         "be scalar (use dot or cross for vectors)")
    return _product(s, t, "mul", minimal, "multiply")


def dot(s, t, minimal=True):
    """Inner product <s, t> as a scalar spline (exact, minimal knots)."""
    _require_spline(s, "dot")
    _require_spline(t, "dot")
    if s.dim != t.dim:
        raise ValueError(f"dot: dimensions do not match: {s.dim} vs {t.dim}")
    return _product(s, t, "dot", minimal, "dot")


def cross(s, t, minimal=True):
    """Cross product s x t of 3-D splines (a 3-D spline) or of 2-D splines (the scalar
    z component)."""
    _require_spline(s, "cross")
    _require_spline(t, "cross")
    if s.dim != t.dim or s.dim not in (2, 3):
        raise ValueError(f"cross: needs two 3-D (or two 2-D) splines, got {s.dim}-D and "
                         f"{t.dim}-D")
    return _product(s, t, "cross", minimal, "cross")


def component(s, key):
    """Components ``s[i]`` or ``s[i:j]`` (the weight is kept when rational)."""
    _require_spline(s, "component")
    idx = range(s.dim)
    try:
        chosen = [idx[key]] if isinstance(key, (int, np.integer)) else list(idx[key])
    except (IndexError, TypeError) as exc:
        raise ValueError(f"component: index {key!r} does not fit a {s.dim}-D spline") from exc
    if not chosen:
        raise ValueError(f"component: index {key!r} selects no component of a {s.dim}-D spline")
    if s.rational:
        chosen.append(s.dim)
    return _make(s.knots, s.coefs[..., chosen], s.rational)


def divide(s, t, minimal=True):
    """s / t: t a non-zero constant, or a scalar spline (polynomial or rational), giving
    a rational spline (x / y is the rational x over y, 2.1)."""
    _require_spline(s, "divide")
    if _is_constant(t):
        c = _as_constant(t, "divide")
        if np.any(c == 0):
            raise ValueError("divide: division by zero")
        return scale(s, 1.0 / c)
    _check_pair(s, t, "divide")
    if t.dim != 1:
        raise ValueError(f"divide: the divisor must be a scalar spline, got {t.dim}-D")
    if not np.any(t.coefs[..., 0] != 0):
        raise ValueError("divide: the divisor is identically zero")
    if not s.rational and not t.rational:
        return rational(s, t)
    # (X / w) / (y / v) = (X v) / (w y): one bilinear product over homogeneous columns
    d = s.dim
    F = np.zeros((d + 1, 2, d + 1))
    for e in range(d):
        F[e, 1, e] = 1.0
    F[d, 0, d] = 1.0
    return _bilinear(_homogeneous(s), s, _homogeneous(t), t, F, True, minimal)


def rational(numerator, denominator):
    """Rational spline numerator / denominator from two polynomial splines over the same
    domain (the denominator scalar); orders and knots are unified as for a sum."""
    what = "rational"
    _check_pair(numerator, denominator, what)
    if numerator.rational or denominator.rational:
        raise ValueError("rational: numerator and denominator must be polynomial splines "
                         "(use divide for rational operands)")
    if denominator.dim != 1:
        raise ValueError(f"rational: the denominator must be scalar, got {denominator.dim}-D")
    if not np.any(denominator.coefs != 0):
        raise ValueError("rational: the denominator is identically zero")
    knots, nc, dc = _to_common(numerator, denominator)
    return _make(knots, np.concatenate([nc, dc], axis=-1), True)


# ------------------------------------------------------------- helpers
def normal(s, minimal=True):
    """Normal surface n^ = S_u x S_v (eq. 4.1), exact. For a rational S = X / w it is
    (X_u x V - w_u X x X_v) / w^3 with V = w X_v - w_v X (the common factor w of the
    quotient-rule numerators cancels), three degrees below the plain cross product."""
    _require_spline(s, "normal")
    if s.nvar != 2 or s.dim != 3:
        raise ValueError(f"normal: needs a 3-D surface, got {s.nvar} parameter(s), "
                         f"{s.dim}-D")
    _check_weights(s, "normal")
    if not s.rational:
        return cross(derivative(s, 0), derivative(s, 1), minimal)
    X = s.numerator()
    w = s.denominator()
    Xu, Xv = derivative(X, 0), derivative(X, 1)
    wu, wv = derivative(w, 0), derivative(w, 1)
    V = subtract(multiply(w, Xv, minimal), multiply(wv, X, minimal))
    N = subtract(cross(Xu, V, minimal), multiply(wu, cross(X, Xv, minimal), minimal))
    w3 = multiply(multiply(w, w, minimal), w, minimal)
    return rational(N, w3)


# ------------------------------------------------------------- composition
def compose(f, g, minimal=True):
    """Exact composition f(g(t)) (6.2).

    ``f``: a spline of k parameters (a surface, k = 2, or a curve, k = 1); ``g``: a curve
    (polynomial or rational) of dimension k whose values lie in f's domain. The result is
    a curve over g's domain, of degree d * (m_0 + ... ) for g of degree d and f of degrees
    m_a (Table 6.1), rational when f or g is.

    g is split where it crosses f's knot lines (the roots of g_a(t) - knot w(t) for all
    pieces and knot lines of every axis in one batch, ``bezier.roots_split``: sub-interval
    isolation and Newton, full Bernstein subdivision ``bezier.roots`` for tangencies and
    multiple roots); on each piece the Bernstein basis of f's patch is composed with the
    piece through the recursion B^r_i(c) = (w - c) B^{r-1}_i + c B^{r-1}_{i-1} (eq.
    6.2/6.3 in homogeneous form, ``bezier.composed_bases``, batched over all pieces and
    axes), then contracted with the patch's coefficients (``bezier.composed_patch``).
    ``minimal`` reduces the knot vector to the continuity guaranteed by f and g at each
    break (min of both); otherwise the result is in C0 Bezier form.
    A curve that leaves f's domain raises ValueError (with the parameter where it does)."""
    _require_spline(f, "compose")
    _require_spline(g, "compose")
    if g.nvar != 1:
        raise ValueError(f"compose: the inner spline must be a curve, got {g.nvar} parameters")
    if g.dim != f.nvar:
        raise ValueError(f"compose: the inner curve is {g.dim}-D but the outer spline has "
                         f"{f.nvar} parameter(s)")
    if f.nvar > 2:
        raise ValueError(f"compose: the outer spline must be a curve or a surface, got "
                         f"{f.nvar} parameters")
    _check_weights(f, "compose")
    _check_weights(g, "compose")
    k = f.nvar
    go = g.orders[0]
    d = go - 1
    gbreaks, ext, c_g, tol_t = _compose_inner(_kb(g.knots[0]), go)
    ghi = gbreaks[-1]
    outer = _compose_outer(tuple(_kb(x) for x in f.knots), f.orders)
    levels, lev, lev_cont, lev_axis, offs, dlo, dhi, fpl = outer[:8]
    widths = dhi - dlo
    if ext.dense is not None:
        G = ext.dense @ g.coefs
    elif ext.index is not None:
        G = g.coefs[ext.index]
    else:
        G = ext.apply(g.coefs, 0)
    G = G.reshape(-1, go, g.coefs.shape[-1])  # (S, go, Dg)
    S = G.shape[0]
    # --- crossings of g_a(t) with the knot lines (and domain ends) of f, all axes and
    # pieces at once: batch (piece, level) of the coefficients of g_a - level * w
    ga = G[:, :, lev_axis]  # (S, go, L)
    if g.rational:
        W = G[..., -1]
        batch = ga - lev * W[:, :, None]
        wscale = np.max(np.abs(W))
    else:
        batch = ga - lev
        wscale = 1.0
    atol = _SNAP * widths[lev_axis] * wscale  # (L,)
    touch = (batch.min(axis=1) <= atol) & (batch.max(axis=1) >= -atol)
    pi, li = np.nonzero(touch)
    owner, r = _bez.roots_split(batch[pi, :, li], atol[li])
    # --- breaks: g's own breaks with its continuity, plus the crossings
    piece = pi[owner]
    t_r = gbreaks[piece] + r * (gbreaks[piece + 1] - gbreaks[piece])
    c_r = lev_cont[li[owner]]
    t_all = np.concatenate([gbreaks, t_r])
    c_all = np.concatenate([c_g, c_r])
    # stable sort by t: g's own breaks first among equal values
    order_idx = np.argsort(t_all, kind="stable")
    t_all, c_all = t_all[order_idx], c_all[order_idx]
    new_group = np.empty(len(t_all), dtype=bool)
    new_group[0] = True
    np.greater(t_all[1:] - t_all[:-1], tol_t, out=new_group[1:])
    breaks = t_all[new_group]  # first of each group: g's own break when there is one
    if len(breaks) == len(t_all):
        cont = c_all
    else:
        cont = np.minimum.reduceat(c_all, np.flatnonzero(new_group))
    breaks[-1] = ghi  # the domain end stays exact
    # --- g's pieces on the new breaks: blossoms of the original pieces (exact splits)
    M = len(breaks) - 1
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    src_piece = np.minimum(np.maximum(np.searchsorted(gbreaks, mids, side="right") - 1, 0),
                           S - 1)
    a0, a1 = gbreaks[src_piece], gbreaks[src_piece + 1]
    s0 = (breaks[:-1] - a0) / (a1 - a0)
    s1 = (breaks[1:] - a0) / (a1 - a0)
    if d > 0:
        # coefficient r of a sub-piece: the blossom at d - r arguments s0 and r at s1
        Gs = np.matmul(_bez.split_weights(s0, s1, go), G[src_piece])
    else:
        Gs = G[src_piece]
    # --- patch of f under every sub-piece (from its midpoint)
    mid = _half_basis(go) @ Gs  # (M, Dg)
    if g.rational:
        Ws = Gs[..., -1]
        mid = mid[:, :k] / mid[:, -1:]
    tol = 1e-9 * widths
    bad = (mid < dlo - tol) | (mid > dhi + tol)
    if bad.any():
        a = int(np.argmax(bad.any(axis=0)))
        i = int(np.argmax(bad[:, a]))
        raise ValueError(
            f"compose: the curve leaves the outer spline's domain on axis {a}: "
            f"g({mids[i]:.6g}) = {mid[i, a]:.6g} outside [{dlo[a]}, {dhi[a]}]")
    spans = np.empty((k, M), dtype=int)
    for a in range(k):
        np.subtract(np.searchsorted(levels[a], mid[:, a], side="right"), 1, out=spans[a])
    np.maximum(spans, 0, out=spans)
    np.minimum(spans, (offs[1:] - offs[:-1] - 2)[:, None], out=spans)
    blocks = outer[8]
    if blocks is not None:
        # only the patches under the sub-pieces: E_u[span_u] C E_v[span_v]^T
        Df = f.coefs.shape[-1]
        X = np.matmul(blocks[0][spans[0]], f.coefs.reshape(f.coefs.shape[0], -1))
        if k == 2:
            X = X.reshape(M, f.orders[0], f.coefs.shape[1], Df)
            P = np.matmul(blocks[1][spans[1]][:, None], X)  # (M, k_0, k_1, Df)
        else:
            P = X
    else:
        F = _pieces_of(f.coefs, fpl, f.orders)  # (prod S_a, k.., Df)
        flat = spans[0]
        if k == 2:
            flat = flat * (len(levels[1]) - 1) + spans[1]
        P = F[flat]  # (M, k_0[, k_1], Df)
    out_rational = f.rational or g.rational
    if g.rational and not f.rational:
        P = np.concatenate([P, np.ones(P.shape[:-1] + (1,))], axis=-1)
    # --- composed Bernstein bases per axis, U_a (M, m_a d + 1, m_a + 1), by the recursion
    # B^r_i = (w - c) B^{r-1}_i + c B^{r-1}_{i-1} (c = g_a mapped to [0, 1] of the patch,
    # homogeneous); axes of equal order share the batch
    idx = offs[:k, None] + spans
    lo, hi = lev[idx].T, lev[idx + 1].T  # (M, k)
    if g.rational:
        Wk = Ws[:, :, None]
        cbar = (Gs[:, :, :k] - lo[:, None, :] * Wk) / (hi - lo)[:, None, :]  # (M, go, k)
    else:
        Wk = 1.0
        cbar = (Gs[:, :, :k] - lo[:, None, :]) / (hi - lo)[:, None, :]
    XY = np.stack([Wk - cbar, cbar], axis=-1).transpose(2, 0, 1, 3)  # (k, M, go, 2)
    if k == 1 or f.orders[0] == f.orders[1]:
        B = _bez.composed_bases(XY.reshape(k * M, go, 2), f.orders[0])
        bases = [B[a * M:(a + 1) * M] for a in range(k)]
    else:
        bases = [_bez.composed_bases(XY[a], f.orders[a]) for a in range(k)]
    # --- contract with the patch coefficients: sum_ij P_ij U_i(t) V_j(t)
    if k == 2:
        R = _bez.composed_patch(bases[0], bases[1], P)  # (M, T, Df)
    else:
        R = np.matmul(bases[0], P)
    order = R.shape[1]
    D = order - 1
    mults = np.minimum(np.maximum(D - cont[1:-1], 1), D + 1)
    if not minimal:
        mults = np.maximum(mults, max(D, 1))
    knots, index, mat, piece, Wr = _compose_reduction(breaks.tobytes(), order,
                                                      mults.astype(int).tobytes())
    if index is not None:
        coefs = R.reshape(M * order, -1)[index]
    elif mat is not None:
        coefs = mat @ R.reshape(M * order, -1)
    else:
        coefs = np.einsum("nk,nkd->nd", Wr, R[piece])
    knots = knots.copy()
    return _make([knots], coefs, out_rational)


@lru_cache(maxsize=256)
def _compose_inner(kb, order):
    """Plan of an inner curve's knots for ``compose``: its breaks, the Bezier extraction
    map, the continuity at each break (domain ends unlimited), the break merging
    tolerance."""
    lo, hi, vals, mults = _structure(kb, order)
    breaks = np.concatenate([[lo], vals, [hi]])
    cont = np.concatenate([[_NO_KNOT], _continuity(order, mults), [_NO_KNOT]])
    return (_frozen(breaks), _extraction(kb, order, breaks.tobytes()), _frozen(cont),
            _SNAP * (hi - lo))


@lru_cache(maxsize=256)
def _compose_outer(kbs, orders):
    """Plan of an outer spline's knots for ``compose``: per axis its levels (domain ends
    and interior knot values), then all levels concatenated with their continuity and
    axis, the offsets of each axis in them, the domain ends, and the Bezier extraction
    maps per axis."""
    levels, conts, axes = [], [], []
    for a, (kb, o) in enumerate(zip(kbs, orders)):
        lo, hi, vals, mults = _structure(kb, o)
        levels.append(_frozen(np.concatenate([[lo], vals, [hi]])))
        conts.append(np.concatenate([[_NO_KNOT], _continuity(o, mults), [_NO_KNOT]]))
        axes.append(np.full(len(vals) + 2, a))
    offs = np.concatenate([[0], np.cumsum([len(x) for x in levels])])
    dlo = np.array([x[0] for x in levels])
    dhi = np.array([x[-1] for x in levels])
    fpl = tuple(_extraction(kb, o, x.tobytes()) for kb, o, x in zip(kbs, orders, levels))
    # the same maps as dense blocks (spans, order, n) when small, to extract only the
    # patches a composition needs
    blocks = []
    for m, o, x in zip(fpl, orders, levels):
        if m.m * m.n > _DENSE_LIMIT:
            blocks = None
            break
        dense = m.dense if m.dense is not None else m.apply(np.eye(m.n), 0)
        blocks.append(_frozen(np.ascontiguousarray(dense).reshape(len(x) - 1, o, m.n)))
    return (tuple(levels), _frozen(np.concatenate(levels)), _frozen(np.concatenate(conts)),
            _frozen(np.concatenate(axes)), _frozen(offs), _frozen(dlo), _frozen(dhi), fpl,
            None if blocks is None else tuple(blocks))


@lru_cache(maxsize=16)
def _half_basis(go):
    """Bernstein basis of order go at 1/2."""
    return _frozen(_bez.bernstein(go, [0.5])[0])


@lru_cache(maxsize=64)  # dense matrices up to _DENSE_LIMIT entries: <= 32 MB
def _compose_reduction(breaks_b, order, mults_b):
    """Knot vector and dual-functional rows (``bezier.reduction_rows``) of a composed
    curve, cached by its breaks and multiplicities (a knot plan, as in the products):
    (knots, index, matrix, piece, W): a gather ``index`` into the stacked pieces when
    every row is a copy, else the dense matrix when small, else the rows."""
    breaks = _arr(breaks_b)
    knots = _knot_vector(breaks, np.frombuffer(mults_b, dtype=int), order)
    piece, W = _bez.reduction_rows(breaks, knots, order)
    n = W.shape[0]
    cols = piece[:, None] * order + np.arange(order)[None, :]
    index = mat = None
    if np.all((W == 0.0) | (W == 1.0)) and np.all(np.count_nonzero(W, axis=1) == 1):
        index = _frozen(cols[np.arange(n), np.argmax(W, axis=1)])
    elif n * (len(breaks) - 1) * order <= _DENSE_LIMIT:
        mat = np.zeros((n, (len(breaks) - 1) * order))
        np.put_along_axis(mat, cols, W, axis=1)
        mat = _frozen(mat)
    return _frozen(knots), index, mat, _frozen(piece), _frozen(W)


def _frozen(x):
    x.setflags(write=False)
    return x


def _clear_caches():
    """Drop every cached knot plan and matrix (for cold-start timings and tests)."""
    for module in (globals(), vars(_bez)):
        for obj in list(module.values()):
            if hasattr(obj, "cache_clear") and obj is not _bez.binomials:
                obj.cache_clear()
