"""Knot plans of the composition (core.algebra.compose, thesis 6.2), cached by knot
vector like the products' plans (``plans``): the inner curve's breaks and Bezier
extraction, the outer spline's levels (knot lines) and extraction blocks, and the
reduction of the composed Bezier pieces to the minimal knot vector.

The reduction uses the dual functionals of ``bezier.reduction_rows`` (coefficient j is
the blossom of one piece under the support of B_j at the knots t_{j+1..j+p}). A composed
curve's knot vector has few distinct values per window of p knots (its interior
multiplicities are p minus the small continuity at each break), so
``window_reduction_rows`` builds the same rows from the knot groups directly: a copy where the window's knots are
the two ends of one piece, else (three groups) the blossom with one repeated argument,
the de Casteljau weights of ``reduction_rows`` (same piece choice: least rounding
amplification, the left piece on ties), in a few array operations instead of a search
over candidate pieces and arguments; other knot vectors use ``reduction_rows``.
"""
from functools import lru_cache

import numpy as np

from ..spline import basis as _basis
from ..spline import bezier as _bez
from .plans import (_DENSE_LIMIT, _NO_KNOT, _SNAP, _arr, _continuity, _extraction,
                    _frozen, _knot_vector, _structure)


class _Extraction:
    """Bezier extraction of one knot vector on its own breaks for ``compose``: the dense
    matrix (S * order, n) when small, a gather ``index`` when the knots are in Bezier
    form already, else the banded map (``plans._Map``)."""
    __slots__ = ("dense", "index", "map", "n")

    def __init__(self, n, dense=None, index=None, map_=None):
        self.n, self.dense, self.index, self.map = n, dense, index, map_

    def apply(self, coefs):
        if self.dense is not None:
            return self.dense @ coefs
        if self.index is not None:
            return coefs[self.index]
        return self.map.apply(coefs, 0)

    def blocks(self, spans, order):
        """The dense matrix as blocks (spans, order, n): None when it is not small."""
        if self.dense is None and self.index is None:
            return None
        dense = self.dense
        if dense is None:
            dense = np.zeros((len(self.index), self.n))
            dense[np.arange(len(self.index)), self.index] = 1.0
        return _frozen(np.ascontiguousarray(dense).reshape(spans, order, self.n))


@lru_cache(maxsize=256)
def _own_extraction(kb, order):
    """``plans._extraction(kb, order, breaks)`` for ``breaks``, the knots' own domain
    ends and interior values: the same matrix, built without the map's bookkeeping (the
    knots need no snapping onto their own values when those are further apart than the
    snapping tolerance; otherwise, and for large matrices, ``_extraction`` itself)."""
    knots = _arr(kb)
    n = len(knots) - order
    lo, hi, vals, counts = _structure(kb, order)
    breaks = np.concatenate([[lo], vals, [hi]])
    S = len(breaks) - 1
    tol = _SNAP * (breaks[-1] - breaks[0])
    if S * order * n > _DENSE_LIMIT or np.min(breaks[1:] - breaks[:-1]) <= tol:
        m = _extraction(kb, order, breaks.tobytes())
        if m.m * m.n > _DENSE_LIMIT:
            return _Extraction(n, map_=m)
        return _Extraction(n, dense=_frozen(m.dense if m.dense is not None
                                         else m.apply(np.eye(m.n), 0)))
    if np.all(counts >= order - 1) and _basis.is_clamped(knots, order):
        # Bezier form: the coefficients of each span are its Bezier coefficients
        mu = np.searchsorted(knots, breaks[:-1], side="right") - 1
        index = ((mu - (order - 1))[:, None] + np.arange(order)[None, :]).ravel()
        return _Extraction(n, index=_frozen(index))
    start, W = _basis.refinement_band(knots, order, np.repeat(breaks, order))
    dense = np.zeros((S * order, n))
    dense[np.arange(S * order)[:, None], start[:, None] + np.arange(order)[None, :]] = W
    return _Extraction(n, dense=_frozen(dense))


@lru_cache(maxsize=256)
def _compose_inner(kb, order):
    """Plan of an inner curve's knots for ``compose``: its breaks, the Bezier extraction
    (``_Extraction``), the continuity at each break (domain ends unlimited), the break
    merging tolerance."""
    lo, hi, vals, mults = _structure(kb, order)
    breaks = np.concatenate([[lo], vals, [hi]])
    cont = np.concatenate([[_NO_KNOT], _continuity(order, mults), [_NO_KNOT]])
    return (_frozen(breaks), _own_extraction(kb, order), _frozen(cont),
            _SNAP * (hi - lo))


@lru_cache(maxsize=256)
def _compose_outer(kbs, orders):
    """Plan of an outer spline's knots for ``compose``: per axis its levels (domain ends
    and interior knot values), then all levels concatenated with their continuity and
    axis, the offsets of each axis in them, the domain ends, the Bezier extraction maps
    per axis (``plans._extraction``, for large splines) and the same as dense blocks
    (spans, order, n) when small, to extract only the patches a composition needs; then
    the zero tolerance of each level, the domain bounds with a margin of 1e-9 widths and
    the last span index of each axis."""
    levels, conts, axes = [], [], []
    for a, (kb, o) in enumerate(zip(kbs, orders)):
        lo, hi, vals, mults = _structure(kb, o)
        levels.append(_frozen(np.concatenate([[lo], vals, [hi]])))
        conts.append(np.concatenate([[_NO_KNOT], _continuity(o, mults), [_NO_KNOT]]))
        axes.append(np.full(len(vals) + 2, a))
    offs = np.concatenate([[0], np.cumsum([len(x) for x in levels])])
    dlo = np.array([x[0] for x in levels])
    dhi = np.array([x[-1] for x in levels])
    blocks = []
    for kb, o, x in zip(kbs, orders, levels):
        block = _own_extraction(kb, o).blocks(len(x) - 1, o)
        if block is None:
            blocks = None
            break
        blocks.append(block)
    fpl = None
    if blocks is None:
        fpl = tuple(_extraction(kb, o, x.tobytes()) for kb, o, x in zip(kbs, orders, levels))
    widths = dhi - dlo
    axis = np.concatenate(axes)
    inside = 1e-9 * widths  # a sub-piece's middle this far outside is still inside
    return (tuple(levels), _frozen(np.concatenate(levels)), _frozen(np.concatenate(conts)),
            _frozen(axis), _frozen(offs), _frozen(dlo), _frozen(dhi), fpl,
            None if blocks is None else tuple(blocks),
            # derived once: the zero tolerance per level, the domain with its margin,
            # the last span index per axis
            _frozen(_SNAP * widths[axis]), _frozen(dlo - inside), _frozen(dhi + inside),
            _frozen((offs[1:] - offs[:-1] - 2)[:, None]))


@lru_cache(maxsize=16)
def _half_basis(go):
    """Bernstein basis of order go at 1/2: C(d, i) / 2^d (``bezier.bernstein`` there,
    exact in both: powers of two)."""
    return _frozen(_bez.binomials(go - 1) * 0.5 ** (go - 1))


@lru_cache(maxsize=64)
def _compose_reduction(breaks_b, order, mults_b):
    """Knot vector and dual-functional rows of a composed curve, cached by its breaks and
    multiplicities: (knots, index, blend, blend_cols, blend_w): coefficient j is the
    stacked pieces' row ``index[j]`` (a copy: the dual functional at a piece's ends),
    except for the rows ``blend``, ``blend_w[b] @ rows[blend_cols[b]]`` (few: near
    knots of higher continuity), so that applying it is one gather and one small
    product."""
    breaks = _arr(breaks_b)
    mults = np.frombuffer(mults_b, dtype=int)
    knots = _knot_vector(breaks, mults, order)
    rows = window_reduction_rows(breaks, mults, order)
    if rows is None:
        piece, W = _bez.reduction_rows(breaks, knots, order)
        cols = piece[:, None] * order + np.arange(order)[None, :]
        copy = (np.count_nonzero(W, axis=1) == 1) & (np.max(W, axis=1) == 1.0)
        index = cols[np.arange(len(W)), np.argmax(W, axis=1)]
        blend = np.flatnonzero(~copy)
        rows = index, blend, cols[blend], np.ascontiguousarray(W[blend])
    return (_frozen(knots),) + tuple(_frozen(x) for x in rows)


def window_reduction_rows(breaks, mults, order):
    """The rows of ``bezier.reduction_rows(breaks, knots, order)`` as (index, blend,
    blend_cols, blend_w) (``_compose_reduction``) for the clamped knot vector with
    interior multiplicities ``mults`` (each <= the degree p), from the knot groups of
    each row's window t_{j+1..j+p}: one group (a knot of multiplicity p, or a domain
    end) or two (g, g+1): a copy from piece g (the left one at an interior knot of
    multiplicity p, as the candidates' order makes it); three (g-1, g, g+1, x + mu_g + z
    = p knots, not reaching beyond): the blossom of piece g-1 (z arguments sigma outside
    it) or of piece g (x arguments rho), whichever amplifies rounding less,
    (|1 - s| + |s|)^count, the left one on ties. None when a window holds more groups,
    or a row's support reaches a further piece (then ``reduction_rows`` decides)."""
    p = order - 1
    S = len(breaks) - 1
    if p < 1 or S < 1 or (mults.size and mults.max() > p):
        return None
    mu = np.concatenate([[order], mults, [order]])
    start = np.concatenate([[0], np.cumsum(mu)])  # first knot index of each group
    n = int(start[-1]) - order
    group = np.repeat(np.arange(S + 1), mu)
    g0 = group[1:n + 1]  # the groups of each row's first and last argument
    spread = group[p:p + n] - g0
    if spread.max() > 2:
        return None
    # two groups g0, g0 + 1: coefficient (arguments at g0 + 1) of piece g0; one group g:
    # piece 0's first coefficient at the left end, else the last one of the piece ending
    # at g, (g - 1) * order + p
    index = g0 * order + (np.arange(p + 1, n + p + 1) - start[g0 + 1])
    index = np.where(spread == 0, np.maximum(g0 * order - 1, 0), index)
    three = np.flatnonzero(spread == 2)
    if three.size == 0:
        return index, three, np.zeros((0, order), dtype=int), np.zeros((0, order))
    g = g0[three] + 1
    x = start[g] - (three + 1)
    z = three + (p + 1) - start[g + 1]
    if ((x >= mu[g - 1]) | (z >= mu[g + 1])).any():
        return None
    lo, mid, hi = breaks[g - 1], breaks[g], breaks[g + 1]
    sigma = (hi - lo) / (mid - lo)  # the right knot on the left piece
    rho = (lo - mid) / (hi - mid)  # the left knot on the right piece
    fl = np.abs(1.0 - sigma) + np.abs(sigma)
    fr = np.abs(1.0 - rho) + np.abs(rho)
    amp_l, amp_r = fl, fr  # x, z >= 1: the products of the factors, as reduction_rows
    for level in range(1, int(max(x.max(), z.max()))):
        amp_l = np.where(level < z, amp_l * fl, amp_l)
        amp_r = np.where(level < x, amp_r * fr, amp_r)
    right = amp_r < amp_l
    count = np.where(right, x, z)
    shift = np.where(right, z, mu[g])
    s_val = np.where(right, rho, sigma)
    blend_piece = g - 1 + right
    # de Casteljau on the weights (as ``bezier.blossom_weights``: rows with fewer
    # arguments padded with s = 0, exactly)
    nb = len(g)
    w = np.ones((nb, 1))
    for r in range(int(count.max())):
        sr = np.where(r < count, s_val, 0.0)[:, None]
        new = np.zeros((nb, r + 2))
        new[:, :-1] = w * (1.0 - sr)
        new[:, 1:] += w * sr
        w = new
    k = np.arange(w.shape[1])[None, :]
    keep = k <= count[:, None]
    blend_w = np.zeros((nb, order))
    blend_w[np.broadcast_to(np.arange(nb)[:, None], keep.shape)[keep],
            (shift[:, None] + k)[keep]] = w[keep]
    blend_cols = blend_piece[:, None] * order + np.arange(order)[None, :]
    return index, three, blend_cols, blend_w
