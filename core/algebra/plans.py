"""Knot plans of the spline algebra (core.algebra, thesis 2.1): knot structure, linear
maps along one axis of a coefficient array, and the cached per-axis plans built from them.

Knot vectors are keyed by their bytes (``_kb``); ``_structure`` gives the domain, interior
breaks and multiplicities. A map (``_Map``: identity, gather, banded rows, dense when
small; ``_Block``: one matrix per Bezier piece; ``_Chain``) acts along one axis of a
coefficient array ``(n_0[, n_1], D)``. The plans: Bezier extraction (Oslo refinement,
a gather in Bezier form), dual-functional reduction to a knot vector
(``bezier.reduction_rows``), the per-axis plan of a product (2.1.3), degree elevation
(eq. 2.9) and the common order and knots of a sum (2.1.2). Plans are cached by knot
vector, 256 of each kind (as IRIT caches its alpha matrices).
"""
from functools import lru_cache

import numpy as np

from ..spline import basis as _basis
from ..spline import bezier as _bez

# Knot values and domain ends closer than this (relative to the domain width) are equal.
_SNAP = 1e-12
_NO_KNOT = 1 << 30  # continuity where a factor has no knot


# --------------------------------------------------- knot structure (cached)
def _kb(k):
    return np.ascontiguousarray(k, dtype=float).tobytes()


def _arr(b):
    return np.frombuffer(b, dtype=float)


@lru_cache(maxsize=4096)
def _structure(kb, order):
    """(lo, hi, interior distinct values, their multiplicities) of a knot vector (sorted,
    as every spline's: the runs of equal values directly, ``np.unique`` without its
    sort, the same values and counts)."""
    k = _arr(kb)
    n = len(k) - order
    lo, hi = float(k[order - 1]), float(k[n])
    new_value = np.empty(len(k), dtype=bool)
    new_value[0] = True
    np.not_equal(k[1:], k[:-1], out=new_value[1:])
    first = np.flatnonzero(new_value)
    values = k[first]
    counts = np.diff(first, append=len(k))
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
    found = np.searchsorted(values, knots)
    # the common case, every knot one of the values and those further apart than tol:
    # nothing moves (the loop below would leave every knot as it is)
    hit = values[np.minimum(found, len(values) - 1)] == knots
    if hit.all() and (values.size == 1 or np.min(values[1:] - values[:-1]) > tol):
        return knots
    # np.minimum/np.maximum rather than np.clip: the same integers, a fraction of the
    # call overhead (knot plans are built on cold calls)
    pos = np.minimum(np.maximum(found, 1), len(values)) - 1
    out = knots
    for shift in (0, 1):
        cand = np.minimum(pos + shift, len(values) - 1)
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
    def from_band(cls, n, start, W):
        """From a band (``basis.refinement_band``): row j is ``W[j] . X[start_j:]``; its
        zeros add exactly nothing, so the map equals ``from_dense`` of its matrix."""
        return cls(n, np.asarray(start), np.asarray(W, dtype=float))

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
    return _Map.from_band(n, *_basis.refinement_band(knots, order, np.repeat(breaks, order)))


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
            out.append(_Chain([m, _Map.from_band(len(k) - order,
                                                 *_basis.refinement_band(k, order, knots))]))
    return knots, out[0], out[1]


def _frozen(x):
    x.setflags(write=False)
    return x
