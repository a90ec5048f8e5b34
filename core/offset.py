"""Offsets of planar curves and of surfaces with a guaranteed error bound (thesis, ch. 3).

The offset approximation moves every control point P_i along the unit normal at its node
value (Greville abscissa) t_i: O_i = P_i + d(t_i) N(t_i), keeping the weights (sec. 3.1,
"direct polygon transformation"). Its error is measured between corresponding points,
δ(t) = O(t) − C(t), through the symbolic ε = ‖δ‖² − d² (eq. 3.5-3.8), a scalar (rational)
spline whose Bernstein coefficients bound it; the bound is turned into distance units
rigorously (see :func:`_distance_bound`). Regions whose bound exceeds the tolerance are
refined (Alg. 3.1) or the control points are perturbed first (Alg. 3.2).

Shapes (kept throughout this module):

- ``work``: the geometry being offset, a :class:`Spline` in working coordinates: plane
  coordinates (dim 2) for curves, space (dim 3) for surfaces; coefs ``(n_0[, n_1], D)``.
- ``disp``: ``(n_0[, n_1], dim)``, the Cartesian displacement δ_i of every control point;
  the offset has control points P_i + δ_i and the source's weights w_i, so
  δ(t) = Σ w_i δ_i B_i(t) / w(t) shares the source's denominator.
- Bézier pieces are flattened: a scalar over pieces is ``(P, k_0[, k_1])``, one row per
  piece (patch), with ``box`` ``(P, nvar, 2)`` its parameter box and ``span`` ``(P, nvar)``
  its knot-span index along each axis (into ``breaks``).

The Bernstein kernels below (products, elevation, halving) are batched over pieces; no
Python loop runs per point or per piece.
"""
from functools import lru_cache
from math import comb

import numpy as np

from . import basis as _basis
from .spline import Spline

__all__ = ["offset", "OffsetError", "trimmed_offset", "offset_self_intersection",
           "OffsetSelfIntersection"]

_EPS = np.finfo(float).eps


class OffsetError(RuntimeError):
    """The offset did not reach the tolerance within the work limits."""


# =================================================================== Bernstein kernels
@lru_cache(maxsize=None)
def _product_matrix(ka, kb):
    """(ka*kb, ka+kb-1): coefficient i*kb+j of f_i g_j in the product's Bernstein
    coefficient i+j (degree raising by binomial scaling, eq. 2.13)."""
    pa, pb = ka - 1, kb - 1
    mat = np.zeros((ka, kb, ka + kb - 1))
    for i in range(ka):
        for j in range(kb):
            mat[i, j, i + j] = comb(pa, i) * comb(pb, j) / comb(pa + pb, i + j)
    return mat.reshape(ka * kb, ka + kb - 1)


@lru_cache(maxsize=None)
def _elevation_matrix(k, k_new):
    """(k, k_new): degree raising of a Bernstein polynomial (product with the constant 1
    written at order k_new - k + 1)."""
    if k_new == k:
        return np.eye(k)
    mat = _product_matrix(k, k_new - k + 1).reshape(k, k_new - k + 1, k_new)
    return mat.sum(axis=1)


@lru_cache(maxsize=None)
def _halving_matrices(k):
    """(k, k) matrices (left, right): de Casteljau subdivision at the middle."""
    p = k - 1
    left = np.zeros((k, k))
    right = np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1):
            left[j, i] = comb(i, j) / 2.0 ** i
        for j in range(i, k):
            right[j, i] = comb(p - i, j - i) / 2.0 ** (p - i)
    return left, right  # used as f @ mat along an axis


def _along(f, mat, axis):
    """Apply ``mat`` (k_in, k_out) along coefficient axis ``axis`` of pieces ``f``."""
    if f.ndim == 2:
        return f @ mat
    moved = np.moveaxis(f, axis + 1, -1) @ mat
    return np.moveaxis(moved, -1, axis + 1)


def _mul(f, g):
    """Product of batched Bernstein pieces f (P, k...) and g (P, l...)."""
    if f.ndim == 2:
        ka, kb = f.shape[1], g.shape[1]
        if kb == 1:
            return f * g
        if ka == 1:
            return g * f
        outer = f[:, :, None] * g[:, None, :]
        return outer.reshape(f.shape[0], ka * kb) @ _product_matrix(ka, kb)
    (ka, la), (kb, lb) = f.shape[1:], g.shape[1:]
    outer = f[:, :, None, :, None] * g[:, None, :, None, :]
    outer = outer.reshape(f.shape[0], ka * kb, la * lb)
    out = _product_matrix(ka, kb).T @ outer
    return out @ _product_matrix(la, lb)


def _elevate(f, shape):
    """Raise batched pieces f to the coefficient shape ``shape`` (per-axis orders)."""
    for axis, k_new in enumerate(shape):
        k = f.shape[axis + 1]
        if k != k_new:
            if k == 1:
                f = np.repeat(f, k_new, axis=axis + 1)
            else:
                f = _along(f, _elevation_matrix(k, k_new), axis)
    return f


def _common(*arrays):
    shape = tuple(max(a.shape[axis + 1] for a in arrays) for axis in range(arrays[0].ndim - 1))
    return [_elevate(a, shape) for a in arrays]


def _halve(f, axis):
    left, right = _halving_matrices(f.shape[axis + 1])
    return _along(f, left, axis), _along(f, right, axis)


def _corners(f):
    """Values of the pieces at their box corners: (P, 2**nvar)."""
    if f.ndim == 2:
        return f[:, [0, -1]]
    return f[:, [0, 0, -1, -1], [0, -1, 0, -1]]


def _derivative_pieces(f, axis, length):
    """Derivative of pieces along ``axis`` (lengths of the boxes along it: (P,))."""
    k = f.shape[axis + 1]
    if k == 1:
        return np.zeros_like(f)
    scale = ((k - 1) / length).reshape((-1,) + (1,) * (f.ndim - 1))
    return np.diff(f, axis=axis + 1) * scale


# ========================================================================= pieces
def _pieces(spline):
    """Flattened Bézier pieces of ``spline``: ``(pieces (P, k..., D), breaks, box, span)``
    (local extraction, memory linear in the number of coefficients)."""
    breaks = [_basis.breakpoints(k, o) for k, o in zip(spline.knots, spline.orders)]
    locs, firsts = zip(*[_local_extraction(k, o, b)
                         for k, o, b in zip(spline.knots, spline.orders, breaks)])
    flat = _extract(spline.coefs, locs, firsts)
    counts = [len(b) - 1 for b in breaks]
    nvar = spline.nvar
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"),
                   axis=-1).reshape(-1, nvar)
    box = np.stack([np.stack([breaks[a][idx[:, a]], breaks[a][idx[:, a] + 1]], axis=-1)
                    for a in range(nvar)], axis=1)
    return flat, breaks, box, idx


def _extract(coefs, locs, firsts):
    """Flattened Bézier pieces (P, k..., D) of a coefficient array (n_0[, n_1], D) from
    per-axis local extraction operators."""
    if len(locs) == 1:
        local = _gather(coefs, firsts[0], locs[0].shape[2], 0)      # (S, k_local, D)
        return np.einsum("sjl,sld->sjd", locs[0], local)
    (lu, lv), (fu, fv) = locs, firsts
    local = _gather(coefs, fu, lu.shape[2], 0)                      # (Su, k, nv, D)
    out = np.einsum("sjl,slnd->sjnd", lu, local)                    # (Su, ku, nv, D)
    local = _gather(out, fv, lv.shape[2], 2)                        # (Su, ku, Sv, k, D)
    out = np.einsum("tjl,sktld->stkjd", lv, local)                  # (Su, Sv, ku, kv, D)
    return out.reshape((-1,) + out.shape[2:])


# =============================================================== distance functions
class _Distance:
    """Offset distance: a constant or a scalar spline d(t) / d(u, v) (sec. 3.3)."""

    def __init__(self, distance, source):
        if isinstance(distance, Spline):
            if distance.dim != 1 or distance.nvar != source.nvar:
                raise ValueError(
                    f"a variable distance must be a scalar spline with {source.nvar} "
                    f"parameter(s), got dim={distance.dim}, nvar={distance.nvar}")
            for axis, ((a, b), (c, e)) in enumerate(zip(distance.domain, source.domain)):
                if abs(a - c) > 1e-12 * (1 + abs(c)) or abs(b - e) > 1e-12 * (1 + abs(e)):
                    raise ValueError(
                        f"distance spline axis {axis} has domain [{a}, {b}], the geometry "
                        f"[{c}, {e}]: they must match")
            if distance.rational and np.any(distance.coefs[..., -1] <= 0):
                raise ValueError("distance spline needs positive weights")
            self.spline = distance
            self.value = None
            self.max_abs = float(np.abs(distance.cartesian_coefs()).max())
        else:
            value = float(distance)
            if not np.isfinite(value):
                raise ValueError(f"offset distance must be finite, got {distance}")
            self.spline = None
            self.value = value
            self.max_abs = abs(value)

    def at_nodes(self, nodes):
        """Distance at the node grid (tuple of per-axis node arrays): (n_0[, n_1])."""
        shape = tuple(len(n) for n in nodes)
        if self.spline is None:
            return np.full(shape, self.value)
        return self.spline.grid(*nodes)[..., 0]


# ===================================================================== error model
class _Error:
    """ε = E / D over flattened pieces, with the distance d = dn / dw on the same pieces.

    All arrays have P rows; ``box`` (P, nvar, 2), ``span`` (P, nvar)."""

    def __init__(self, E, D, dn, dw, box, span, breaks):
        self.E, self.D, self.dn, self.dw = E, D, dn, dw
        self.box, self.span, self.breaks = box, span, breaks

    @property
    def nvar(self):
        return self.box.shape[1]

    def _axes(self, f):
        return tuple(range(1, f.ndim))

    def bounds(self, start=0):
        """Per-piece guaranteed bound of |‖δ‖ − d| (distance units): (P - start,)."""
        ratio = self.E[start:] / self.D[start:]
        axes = self._axes(ratio)
        e_lo, e_hi = ratio.min(axis=axes), ratio.max(axis=axes)
        dn, dw = self.dn[start:], self.dw[start:]
        if dn.size == dn.shape[0]:   # constant pieces (constant distance)
            return _distance_bound(e_lo, e_hi, None, np.abs(dn.ravel() / dw.ravel()))
        q = dn / dw
        q_lo, q_hi = q.min(axis=self._axes(q)), q.max(axis=self._axes(q))
        a_lo = np.where(q_lo > 0, q_lo, np.where(q_hi < 0, -q_hi, 0.0))
        a_hi = np.maximum(np.abs(q_lo), np.abs(q_hi))
        return _distance_bound(e_lo, e_hi, a_lo, a_hi)

    def corner_errors(self, start=0):
        """Actual errors |‖δ‖ − |d|| at the piece corners (exact values): (P, 2**nvar)."""
        eps = _corners(self.E[start:]) / _corners(self.D[start:])
        dist = np.abs(_corners(self.dn[start:]) / _corners(self.dw[start:]))
        return np.abs(np.sqrt(np.maximum(0.0, dist * dist + eps)) - dist)

    def subdivide(self, mask):
        """Halve the pieces in ``mask`` along every axis (in place)."""
        if not np.any(mask):
            return ~mask, int(mask.size)
        keep = ~mask
        parts = [(self.E[mask], self.D[mask], self.dn[mask], self.dw[mask],
                  self.box[mask], self.span[mask])]
        for axis in range(self.nvar):
            nxt = []
            for E, D, dn, dw, box, span in parts:
                halves = [_halve(a, axis) for a in (E, D, dn, dw)]
                mid = 0.5 * (box[:, axis, 0] + box[:, axis, 1])
                lbox, rbox = box.copy(), box.copy()
                lbox[:, axis, 1] = mid
                rbox[:, axis, 0] = mid
                nxt.append(tuple(h[0] for h in halves) + (lbox, span))
                nxt.append(tuple(h[1] for h in halves) + (rbox, span))
            parts = nxt
        cols = list(zip(*parts))
        kept = int(keep.sum())
        self.E = np.concatenate([self.E[keep]] + list(cols[0]))
        self.D = np.concatenate([self.D[keep]] + list(cols[1]))
        self.dn = np.concatenate([self.dn[keep]] + list(cols[2]))
        self.dw = np.concatenate([self.dw[keep]] + list(cols[3]))
        self.box = np.concatenate([self.box[keep]] + list(cols[4]))
        self.span = np.concatenate([self.span[keep]] + list(cols[5]))
        return keep, kept   # the kept pieces come first, their children after them

    def classify(self, tol, depth=4):
        """Per-piece bounds after subdividing the pieces undecided against ``tol``
        (bound above it, actual corner errors below it), at most ``depth`` times."""
        bound = self.bounds()
        corner = self.corner_errors().max(axis=1)
        for _ in range(depth):
            undecided = (bound > tol) & (corner <= tol)
            if not np.any(undecided) or self.E.shape[0] > _MAX_PIECES:
                break
            keep, kept = self.subdivide(undecided)
            bound = np.concatenate([bound[keep], self.bounds(kept)])
            corner = np.concatenate([corner[keep], self.corner_errors(kept).max(axis=1)])
        return bound

    def tight_bound(self, rtol=0.1, depth=12, floor=0.0):
        """Global bound, subdividing until it is within (1 + rtol) of the largest actual
        error found (so within that factor of the true maximum) or ``depth`` runs out;
        pieces bounded by ``floor`` (the rounding allowance) are not subdivided."""
        bound = self.bounds()
        lower = float(self.corner_errors().max())
        for _ in range(depth):
            loose = bound > max((1.0 + rtol) * lower, floor)
            if not np.any(loose) or self.E.shape[0] > _MAX_PIECES:
                break
            keep, kept = self.subdivide(loose)
            bound = np.concatenate([bound[keep], self.bounds(kept)])
            lower = max(lower, float(self.corner_errors(kept).max()))
        return float(bound.max())


_MAX_PIECES = 200_000


def _distance_bound(e_lo, e_hi, a_lo, a_hi):
    """Rigorous bound of |‖δ‖ − d| from ε = ‖δ‖² − d² ∈ [e_lo, e_hi] and |d| ∈ [a_lo, a_hi].

    ‖δ‖ = sqrt(d² + ε) is monotone in ε, so with d fixed the error lies in
    [sqrt(max(0, d² + e_lo)) − d, sqrt(d² + e_hi) − d]:

    - above: sqrt(d² + e_hi) − d = e_hi / (sqrt(d² + e_hi) + d) decreases with d, so its
      largest value is at d = a_lo;
    - below: d − sqrt(max(0, d² + e_lo)) grows as d up to d = sqrt(−e_lo) and then falls
      (= −e_lo / (d + sqrt(d² + e_lo))), so its largest value on [a_lo, a_hi] is at d
      clipped into that interval.

    For a constant d (``a_lo`` None, |d| = ``a_hi``) this is the exact image of the ε
    range; it never
    exceeds |ε| / (d + sqrt(max(0, d² + e_lo))), and unlike |ε| / 2d (eq. 3.7 without
    the ε² term) it is never below the true error.
    """
    pos_e = np.maximum(e_hi, 0.0)
    neg_e = np.maximum(-e_lo, 0.0)
    if a_lo is None:   # constant |d| = a_hi on every piece
        d = a_hi
        above = pos_e / np.maximum(np.sqrt(d * d + pos_e) + d, 1e-300)
        inside = d * d - neg_e
        below = np.where(inside > 0, neg_e / np.maximum(d + np.sqrt(np.maximum(inside, 0.0)),
                                                        1e-300), d)
        return np.maximum(above, np.where(neg_e > 0, below, 0.0))
    root = np.sqrt(a_lo * a_lo + pos_e)
    above = pos_e / np.maximum(root + a_lo, 1e-300)
    star = np.clip(np.sqrt(neg_e), a_lo, a_hi)
    inside = star * star - neg_e
    below = np.where(inside > 0,
                     neg_e / np.maximum(star + np.sqrt(np.maximum(inside, 0.0)), 1e-300), star)
    below = np.where(neg_e > 0, below, 0.0)
    return np.maximum(above, below)


def _bernstein(k, s):
    """Bernstein basis of order k at local parameters s: (len(s), k)."""
    p = k - 1
    i = np.arange(k)
    binom = np.array([comb(p, j) for j in i], float)
    s = s[:, None]
    return binom * s ** i * (1.0 - s) ** (p - i)


def _local_extraction(knots, order, breaks):
    """Local Bézier extraction of one knot vector onto ``breaks`` (its breakpoints, or a
    refinement of them): ``(loc (S, k, k), first (S,))`` with piece e's Bernstein
    coefficients loc[e] @ coefs[first[e] : first[e] + k].

    Coefficient j of the piece on [a, b] is the blossom f(a^(k-1-j), b^j) of the
    polynomial on the knot span holding [a, b]: the row vector R_1(x_1) ... R_p(x_p) of
    the B-spline matrix form (the recursion of ``basis.refinement_matrix``), vectorised
    over pieces and j; loops over the degree only."""
    p = order - 1
    k = order
    a, b = breaks[:-1], breaks[1:]
    mu = _basis.find_spans(knots, order, a)
    j = np.arange(k)
    alpha = np.ones((len(a), k, 1))
    for r in range(1, p + 1):
        x = np.where(r <= p - j[None, :], a[:, None], b[:, None])      # (S, k)
        i = np.arange(1, r + 1)
        hi = knots[mu[:, None] + i]                                     # (S, r)
        lo = knots[mu[:, None] + i - r]
        w = (x[:, :, None] - lo[:, None, :]) / (hi - lo)[:, None, :]   # (S, k, r)
        new = np.zeros((len(a), k, r + 1))
        new[..., :r] += alpha * (1.0 - w)
        new[..., 1:] += alpha * w
        alpha = new
    return alpha, mu - p


def _gather(coefs, first, k, axis):
    """coefs[first[e] : first[e] + k] along ``axis`` for every e: axis -> (S, k)."""
    index = first[:, None] + np.arange(k)
    return np.take(coefs, index, axis=axis)


def _insert_banded(knots, order, coefs, axis, values):
    """Knot insertion (Oslo algorithm, the banded form of basis.refinement_matrix):
    ``(new_knots, new_coefs)``; memory linear in the number of coefficients."""
    tau = knots
    t = _basis.merge_knots(knots, values)
    n_new = len(t) - order
    p = order - 1
    j = np.arange(n_new)
    mu = _basis.find_spans(tau, order, t[j])
    alpha = np.ones((n_new, 1))
    for r in range(1, p + 1):
        x = t[j + r][:, None]
        i = np.arange(1, r + 1)[None, :]
        hi = tau[mu[:, None] + i]
        lo = tau[mu[:, None] + i - r]
        dd = hi - lo
        w = np.where(dd > 0, (x - lo) / np.where(dd > 0, dd, 1.0), 0.0)
        new = np.zeros((n_new, r + 1))
        new[:, :r] += alpha * (1.0 - w)
        new[:, 1:] += alpha * w
        alpha = new
    moved = np.moveaxis(coefs, axis, 0)
    local = _gather(moved, mu - p, order, 0)            # (n_new, k, ...)
    out = np.einsum("jl,jl...->j...", alpha, local)
    return t, np.moveaxis(out, 0, axis)


class _Layout:
    """Everything about one knot configuration of ``work`` that the iterations reuse:
    the local Bézier extraction operators per axis (``loc`` (S_a, k_a, k_a), ``first``
    (S_a,)), the pieces' boxes and spans, the node values, the local basis weights at the
    nodes, and the distance's pieces on the same breaks."""

    def __init__(self, work, dist):
        self.nvar = work.nvar
        self.loc, self.first, self.orders, self.breaks = [], [], [], []
        self.dloc, self.dfirst = [], []
        for axis in range(self.nvar):
            k, o = work.knots[axis], work.orders[axis]
            brk = _basis.breakpoints(k, o)
            if dist.spline is not None:
                dk, do = dist.spline.knots[axis], dist.spline.orders[axis]
                brk = np.union1d(brk, _basis.breakpoints(dk, do))
                loc, first = _local_extraction(dk, do, brk)
                self.dloc.append(loc)
                self.dfirst.append(first)
            loc, first = _local_extraction(k, o, brk)
            self.loc.append(loc)
            self.first.append(first)
            self.orders.append(o)
            self.breaks.append(brk)
        self.counts = [len(b) - 1 for b in self.breaks]
        idx = np.stack(np.meshgrid(*[np.arange(c) for c in self.counts], indexing="ij"),
                       axis=-1).reshape(-1, self.nvar)
        self.span = idx
        self.box = np.stack([np.stack([self.breaks[a][idx[:, a]],
                                       self.breaks[a][idx[:, a] + 1]], axis=-1)
                             for a in range(self.nvar)], axis=1)
        self.nodes = tuple(work.greville(a) for a in range(self.nvar))
        self.node_basis = [self.basis(a, t) for a, t in enumerate(self.nodes)]
        self.count = int(np.prod(self.counts))
        if dist.spline is None:
            one = np.ones((self.count,) + (1,) * self.nvar)
            self.dn, self.dw = one * dist.value, one
        else:
            flat = _extract(dist.spline.coefs, self.dloc, self.dfirst)
            self.dn = flat[..., 0]
            self.dw = flat[..., 1] if dist.spline.rational else np.ones_like(flat[..., 0])

    def basis(self, axis, t, deriv=0):
        """Local B-spline basis weights (or their first derivatives) of ``axis`` at
        parameters ``t``: ``(weights (m, k), first (m,))``, through the Bernstein bases
        of the pieces holding the parameters."""
        t = np.asarray(t, float)
        brk = self.breaks[axis]
        k = self.orders[axis]
        piece = np.clip(np.searchsorted(brk, t, side="right") - 1, 0, len(brk) - 2)
        a, b = brk[piece], brk[piece + 1]
        s = (t - a) / (b - a)
        if deriv == 0:
            bern = _bernstein(k, s)
        else:
            low = _bernstein(k - 1, s) if k > 1 else np.zeros((len(t), 0))
            bern = np.zeros((len(t), k))
            bern[:, 1:] += low
            bern[:, :-1] -= low
            bern *= ((k - 1) / (b - a))[:, None]
        return np.einsum("mj,mjl->ml", bern, self.loc[axis][piece]), self.first[axis][piece]

    def grid(self, coefs, params, derivs=None):
        """Tensor-grid values of a coefficient array (n_0[, n_1], D) at per-axis
        parameters, with optional per-axis derivative orders (0 or 1)."""
        derivs = derivs or (0,) * self.nvar
        val = coefs
        if self.nvar == 1:
            t, der = params[0], derivs[0]
            weights, first = self.node_basis[0] if (der == 0 and t is self.nodes[0]) \
                else self.basis(0, t, der)
            local = _gather(val, first, self.orders[0], 0)               # (m, k, D)
            return np.einsum("mk,mkd->md", weights, local)
        for axis, (t, der) in enumerate(zip(params, derivs)):
            weights, first = self.node_basis[axis] if (der == 0 and t is self.nodes[axis]) \
                else self.basis(axis, t, der)
            local = _gather(val, first, self.orders[axis], axis)   # axis -> (m, k)
            local = np.moveaxis(local, (axis, axis + 1), (0, 1))
            val = np.moveaxis(np.einsum("mk,mk...->m...", weights, local), 0, axis)
        return val

    def pieces(self, coefs):
        """Flattened Bézier pieces of a coefficient array (n_0[, n_1], D): (P, k..., D)."""
        return _extract(coefs, self.loc, self.first)

    def at_nodes(self, coefs):
        """Values of a coefficient array (n_0[, n_1], ...) at the node grid."""
        return self.grid(coefs, self.nodes)


def _error_model(layout, work, disp, dist):
    """Symbolic ε = ‖δ‖² − d² (eq. 3.5, 3.6, 3.8) over the Bézier pieces of ``work``:
    ψ = Σ_c Δ_c² / w² with Δ = w δ the numerator of δ (shared denominator w)."""
    nvar, dim = work.nvar, work.dim
    if work.rational:
        w = work.weights
        flat = layout.pieces(np.concatenate([disp * w[..., None], w[..., None]], axis=-1))
    else:
        flat = layout.pieces(disp)
    count = flat.shape[0]
    psi = _mul(flat[..., 0], flat[..., 0])
    for c in range(1, dim):
        psi = psi + _mul(flat[..., c], flat[..., c])
    if work.rational:
        ww = _mul(flat[..., dim], flat[..., dim])
    else:
        ww = np.ones((count,) + (1,) * nvar)
    dn, dw = layout.dn, layout.dw
    if dist.spline is None:
        E, D = _common(psi - dist.value ** 2 * _elevate(ww, psi.shape[1:]), ww)
    else:
        dw2 = _mul(dw, dw)
        left, right = _common(_mul(psi, dw2), _mul(_mul(dn, dn), ww))
        E, D = _common(left - right, _mul(ww, dw2))
    return _Error(E, D, dn, dw, layout.box, layout.span, layout.breaks)


# ========================================================================= helpers
def _check_tol(tol):
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tolerance must be a positive number, got {tol!r}") from None
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tolerance must be positive and finite, got {tol}")
    return tol


def _knot_difference(refined, knots):
    """The knot values (with multiplicity) that ``refined`` has beyond ``knots``."""
    values, counts = np.unique(refined, return_counts=True)
    have = np.array([np.count_nonzero(knots == v) for v in values]) if len(values) < 64 \
        else np.searchsorted(knots, values, side="right") - np.searchsorted(knots, values)
    return np.repeat(values, counts - have)


def _scale(work):
    return float(np.abs(work.cartesian_coefs()).max()) + 1e-300


# ================================================================= curve geometry
class _CurveGeometry:
    """A planar curve in plane coordinates: ``work`` (dim 2), lifted back by ``lift``.

    The offset normal is N_o = B_o × T (Definition 3.1): the left normal (−T_y, T_x) in
    plane coordinates (e_1, e_2) with e_1 × e_2 = B_o."""

    nvar = 1

    def __init__(self, curve, binormal=None):
        if curve.dim not in (2, 3):
            raise ValueError(f"planar offsets need a 2-D or 3-D curve, got dim={curve.dim}")
        if curve.rational and np.any(curve.coefs[..., -1] <= 0):
            raise ValueError("rational curve needs positive weights")
        curve = curve.clamped()   # same geometry; every node value inside the domain
        self.source = curve
        cart = curve.cartesian_coefs()
        if curve.dim == 2:
            if binormal is not None and np.asarray(binormal, float).shape != ():
                raise ValueError("binormal is a sign (+1/-1) for 2-D curves")
            self.sign = 1.0 if binormal is None else float(np.sign(binormal))
            self.origin = np.zeros(2)
            self.frame = np.diag([1.0, self.sign])  # rows e1, e2: flipping e2 flips B_o
            plane = cart
        else:
            self.origin, self.frame = _curve_plane(curve, cart, binormal)
            plane = (cart - self.origin) @ self.frame.T
        w = curve.weights
        coefs = np.concatenate([plane * w[:, None], w[:, None]], axis=1) if curve.rational \
            else plane
        self.work = Spline(curve.knots, coefs, curve.rational)
        _check_curve_tangents(self.work)

    def lift(self, work, disp):
        """Offset spline in the source's space: work's control points plus δ, lifted."""
        src = self.source
        if len(work.knots[0]) != len(src.knots[0]):
            # refined: refine the source the same way to keep its out-of-plane residue
            extra = _knot_difference(work.knots[0], src.knots[0])
            src = Spline(*_insert_banded(src.knots[0], src.orders[0], src.coefs, 0, extra),
                         src.rational)
        cart = src.cartesian_coefs() + disp @ self.frame
        if work.rational:
            w = src.weights
            return Spline(src.knots, np.concatenate([cart * w[:, None], w[:, None]], axis=1),
                          True)
        return Spline(src.knots, cart)

    def normals(self, work, layout, params):
        """Unit offset normals N_o at the parameters: (m, 2)."""
        t = params[0]
        hom = layout.grid(work.coefs, params)
        dhom = layout.grid(work.coefs, params, (1,))
        if work.rational:   # C' times w², the exact direction
            tangent = dhom[:, :2] * hom[:, 2:] - hom[:, :2] * dhom[:, 2:]
        else:
            tangent = dhom
        length = np.linalg.norm(tangent, axis=1)
        bad = length <= 1e-14 * _scale(work)
        if np.any(bad):
            raise ValueError(f"curve tangent vanishes at t={t[np.argmax(bad)]:.9g}")
        tangent = tangent / length[:, None]
        return np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


def _curve_plane(curve, cart, binormal):
    """Origin and frame (rows e1, e2) of a planar 3-D curve; e1 × e2 = B_o."""
    origin = cart.mean(axis=0)
    centred = cart - origin
    size = float(np.abs(centred).max()) + 1e-300
    _, sing, vt = np.linalg.svd(centred, full_matrices=True)
    sing = np.concatenate([sing, np.zeros(3 - len(sing))])
    if binormal is not None:
        normal = np.asarray(binormal, float)
        if normal.shape != (3,) or not np.linalg.norm(normal) > 0:
            raise ValueError(f"binormal must be a non-zero 3-vector, got {binormal!r}")
        normal = normal / np.linalg.norm(normal)
    elif sing[1] <= 1e-12 * size:
        if np.ptp(cart[:, 2]) <= 1e-12 * size:
            normal = np.array([0.0, 0.0, 1.0])
        else:
            raise ValueError("the curve is a straight line out of the x-y plane: its plane "
                             "is undetermined; pass binormal=")
    else:
        normal = vt[2]
        for axis in (2, 1, 0):
            if abs(normal[axis]) > 1e-12:
                normal = normal * np.sign(normal[axis])
                break
    off = centred @ normal
    worst = int(np.argmax(np.abs(off)))
    if abs(off[worst]) > 1e-9 * size:
        node = curve.greville(0)[worst]
        raise ValueError(
            f"curve is not planar: control point {worst} (node t={node:.9g}) lies "
            f"{off[worst]:.3g} off the plane through the others; planar offsets need a "
            f"planar curve")
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(helper, normal)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    return origin, np.stack([e1, e2])


def _check_curve_tangents(work):
    """Bad input: a vanishing tangent or a corner (tangent jump) makes N_o undefined.

    ‖C'‖² (times w⁴) is bounded below on its Bézier pieces (subdividing where the hull
    is not decisive); the joints of C0 pieces are checked for tangent continuity."""
    flat, breaks, box, _ = _pieces(work)
    length = box[:, 0, 1] - box[:, 0, 0]
    num = flat[..., :2]
    dnum = np.stack([_derivative_pieces(num[..., c], 0, length) for c in range(2)], axis=-1)
    if work.rational:
        w = flat[..., 2]
        dw = _derivative_pieces(w, 0, length)
        comps = [_common(_mul(dnum[..., c], w), _mul(num[..., c], dw)) for c in range(2)]
        tang = [a - b for a, b in comps]
    else:
        tang = [dnum[..., 0], dnum[..., 1]]
    speed = _mul(tang[0], tang[0]) + _mul(tang[1], tang[1])
    where = _vanishing(speed, box)
    if where is not None:
        raise ValueError(f"curve tangent vanishes at t={where[0]:.9g}: the offset normal is "
                         f"undefined there (degenerate parametrisation or cusp)")
    # tangent continuity at the piece joints (directions of the end derivatives)
    t_end = np.stack([tang[0][:, -1], tang[1][:, -1]], axis=1)[:-1]
    t_start = np.stack([tang[0][:, 0], tang[1][:, 0]], axis=1)[1:]
    if len(t_end):
        a = t_end / np.linalg.norm(t_end, axis=1, keepdims=True)
        b = t_start / np.linalg.norm(t_start, axis=1, keepdims=True)
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        dot = np.sum(a * b, axis=1)
        bad = (np.abs(cross) > 1e-7) | (dot < 0)
        if np.any(bad):
            i = int(np.argmax(bad))
            angle = np.degrees(np.arctan2(cross[i], dot[i]))
            raise ValueError(
                f"curve has a corner at t={breaks[0][i + 1]:.9g} (tangent turns by "
                f"{angle:.3g} degrees): the offset would break there; split the curve at "
                f"this parameter and offset the pieces")


def _vanishing(f, box, depth=10, rel=1e-20):
    """A parameter where the non-negative scalar pieces ``f`` (P, k...) vanish, or None.

    The hull minimum > 0 proves positivity; pieces it cannot decide are halved. A corner
    value at or below ``rel`` times the largest coefficient counts as a zero."""
    scale = float(np.abs(f).max()) + 1e-300
    nvar = box.shape[1]
    for _ in range(depth):
        axes = tuple(range(1, f.ndim))
        corners = _corners(f)
        small = corners <= rel * scale
        if np.any(small):
            piece, corner = np.unravel_index(np.argmax(small), small.shape)
            bits = [(corner >> (nvar - 1 - a)) & 1 for a in range(nvar)]
            return tuple(float(box[piece, a, bits[a]]) for a in range(nvar))
        undecided = f.min(axis=axes) <= 0.0
        if not np.any(undecided):
            return None
        f, box = f[undecided], box[undecided]
        if f.shape[0] > _MAX_PIECES:
            break
        for axis in range(nvar):
            left, right = _halve(f, axis)
            mid = 0.5 * (box[:, axis, 0] + box[:, axis, 1])
            lbox, rbox = box.copy(), box.copy()
            lbox[:, axis, 1] = mid
            rbox[:, axis, 0] = mid
            f = np.concatenate([left, right])
            box = np.concatenate([lbox, rbox])
    # undecided after the depth limit: report the smallest value if it is tiny
    corners = _corners(f)
    piece, corner = np.unravel_index(np.argmin(corners), corners.shape)
    if corners[piece, corner] <= 1e-12 * scale:
        bits = [(corner >> (nvar - 1 - a)) & 1 for a in range(nvar)]
        return tuple(float(box[piece, a, bits[a]]) for a in range(nvar))
    return None


# =============================================================== surface geometry
class _SurfaceGeometry:
    """A surface offset along its unit normal S_u × S_v / ‖S_u × S_v‖ (eq. 3.3).

    Boundary edges collapsed to a point (poles, as on a sphere of revolution) are
    allowed: the normal there is the limit S_u × S_uv (or S_uv × S_v)."""

    nvar = 2

    def __init__(self, surface):
        if surface.dim != 3:
            raise ValueError(f"surface offsets need a 3-D surface, got dim={surface.dim}")
        if surface.rational and np.any(surface.coefs[..., -1] <= 0):
            raise ValueError("rational surface needs positive weights")
        surface = surface.clamped()   # same geometry; every node value inside the domain
        self.source = surface
        self.work = surface
        self.collapsed = _collapsed_edges(surface)
        _check_surface_normals(surface, self.collapsed)

    def lift(self, work, disp):
        cart = work.cartesian_coefs() + disp
        if work.rational:
            w = work.weights
            return Spline(work.knots, np.concatenate([cart * w[..., None], w[..., None]],
                                                     axis=-1), True)
        return Spline(work.knots, cart)

    def normals(self, work, layout, params):
        return _surface_unit_normals(work, layout, params, self.collapsed)


def _collapsed_edges(s):
    """Which boundary edges are collapsed to a point: dict (axis, end) -> bool."""
    cart = s.cartesian_coefs()
    size = float(np.abs(cart).max()) + 1e-300
    out = {}
    for axis in range(2):
        for end, index in ((0, 0), (1, -1)):
            row = np.take(cart, index, axis=axis)  # (n_other, 3)
            out[(axis, end)] = bool(np.ptp(row, axis=0).max() <= 1e-12 * size)
    return out


def _surface_normal_parts(work, layout, params):
    """Grids of the direction numerators needed for the unit normal, each (mu, mv, 3):
    M ∝ S_u × S_v, and the factors of the limit normals on collapsed edges."""
    h = layout.grid(work.coefs, params)
    hu = layout.grid(work.coefs, params, (1, 0))
    hv = layout.grid(work.coefs, params, (0, 1))
    huv = layout.grid(work.coefs, params, (1, 1))
    if work.rational:
        p, w = h[..., :3], h[..., 3:]
        pu, wu = hu[..., :3], hu[..., 3:]
        pv, wv = hv[..., :3], hv[..., 3:]
        puv, wuv = huv[..., :3], huv[..., 3:]
        a_u = pu * w - p * wu          # ∝ S_u
        a_v = pv * w - p * wv          # ∝ S_v
        g_uv = puv * w + pv * wu - pu * wv - p * wuv   # ∝ S_uv where S_u or S_v = 0
    else:
        a_u, a_v, g_uv = hu, hv, huv
    return a_u, a_v, g_uv


def _surface_unit_normals(work, layout, params, collapsed):
    us, vs = params
    a_u, a_v, g_uv = _surface_normal_parts(work, layout, params)
    normal = np.cross(a_u, a_v)
    (ulo, uhi), (vlo, vhi) = work.domain
    # limits on collapsed edges: S_v ≈ (u - u0) S_uv, S_u ≈ (v - v0) S_uv
    if collapsed[(0, 0)]:
        sel = us == ulo
        normal[sel] = np.cross(a_u[sel], g_uv[sel])
    if collapsed[(0, 1)]:
        sel = us == uhi
        normal[sel] = -np.cross(a_u[sel], g_uv[sel])
    if collapsed[(1, 0)]:
        sel = vs == vlo
        normal[:, sel] = np.cross(g_uv[:, sel], a_v[:, sel])
    if collapsed[(1, 1)]:
        sel = vs == vhi
        normal[:, sel] = -np.cross(g_uv[:, sel], a_v[:, sel])
    length = np.linalg.norm(normal, axis=-1)
    scale = float(length.max()) + 1e-300
    bad = length <= 1e-12 * scale
    if np.any(bad):
        i, j = np.unravel_index(np.argmax(bad), bad.shape)
        raise ValueError(f"surface normal S_u x S_v vanishes at (u, v)=({us[i]:.9g}, "
                         f"{vs[j]:.9g})")
    return normal / length[..., None]


def _surface_normal_pieces(s, collapsed):
    """Bézier patches of the normal numerator M ∝ S_u × S_v, with the factor (u − u0)
    or (v − v0) divided out on patches along collapsed edges: list of 3 (P, k, l)."""
    flat, breaks, box, span = _pieces(s)
    lu = box[:, 0, 1] - box[:, 0, 0]
    lv = box[:, 1, 1] - box[:, 1, 0]
    dim = 3
    p = [flat[..., c] for c in range(dim)]
    pu = [_derivative_pieces(f, 0, lu) for f in p]
    pv = [_derivative_pieces(f, 1, lv) for f in p]

    def cross(a, b):
        return [_sub(_mul(a[1], b[2]), _mul(a[2], b[1])),
                _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
                _sub(_mul(a[0], b[1]), _mul(a[1], b[0]))]

    m = cross(pu, pv)
    if s.rational:
        w = flat[..., dim]
        wu = _derivative_pieces(w, 0, lu)
        wv = _derivative_pieces(w, 1, lv)
        # M = w P_u×P_v + w_v P×P_u + w_u P_v×P  (∝ S_u × S_v, w > 0)
        t1 = [_mul(w, c) for c in m]
        t2 = [_mul(wv, c) for c in cross(p, pu)]
        t3 = [_mul(wu, c) for c in cross(pv, p)]
        m = [_add(_add(a, b), c) for a, b, c in zip(t1, t2, t3)]
    nu, nv = len(breaks[0]) - 1, len(breaks[1]) - 1
    for (axis, end), flag in collapsed.items():
        if not flag:
            continue
        target = 0 if end == 0 else (nu, nv)[axis] - 1
        sel = span[:, axis] == target
        m = [_divide_edge(c, sel, axis, end) for c in m]
    return m, box, (nu, nv)


def _add(a, b):
    a, b = _common(a, b)
    return a + b


def _sub(a, b):
    a, b = _common(a, b)
    return a - b


def _divide_edge(f, sel, axis, end):
    """Divide the patches ``sel`` of f by s (end 0) or 1 − s (end 1) along ``axis``
    (their coefficient row on that edge is zero), then raise back to f's degree."""
    if not np.any(sel):
        return f
    k = f.shape[axis + 1]
    q = k - 1
    g = np.moveaxis(f[sel], axis + 1, -1)
    j = np.arange(q)
    if end == 0:
        g = g[..., 1:] * (q / (j + 1.0))
    else:
        g = g[..., :-1] * (q / (q - j + 0.0))
    g = np.moveaxis(g @ _elevation_matrix(q, k), -1, axis + 1)
    out = f.copy()
    out[sel] = g
    return out


def _check_surface_normals(s, collapsed):
    """Bad input: S_u × S_v = 0 somewhere (bounded below on its Bézier patches, the
    collapsed edges' factor divided out), or a crease (the normal jumps across a knot
    line, where the patches join only C0)."""
    m, box, counts = _surface_normal_pieces(s, collapsed)
    norm2 = _mul(m[0], m[0]) + _mul(m[1], m[1]) + _mul(m[2], m[2])
    where = _vanishing(norm2, box, depth=8)
    if where is not None:
        raise ValueError(f"surface normal S_u x S_v vanishes at (u, v)=({where[0]:.9g}, "
                         f"{where[1]:.9g}): the offset direction is undefined there")
    grid = np.stack(m, axis=-1).reshape(tuple(counts) + m[0].shape[1:] + (3,))
    for axis in range(2):
        if counts[axis] < 2:
            continue
        # the patches' edge rows on both sides of every interior knot line of ``axis``
        left = np.take(np.take(grid, np.arange(counts[axis] - 1), axis=axis), -1,
                       axis=axis + 2)
        right = np.take(np.take(grid, np.arange(1, counts[axis]), axis=axis), 0,
                        axis=axis + 2)
        k = left.shape[2]
        bern = _bernstein(k, np.linspace(0.0, 1.0, 2 * k + 1))     # (m, k) along the line
        a = np.einsum("mk,ijkc->ijmc", bern, left)
        b = np.einsum("mk,ijkc->ijmc", bern, right)
        a /= np.linalg.norm(a, axis=-1, keepdims=True)
        b /= np.linalg.norm(b, axis=-1, keepdims=True)
        sin = np.linalg.norm(np.cross(a, b), axis=-1)
        bad = (sin > 1e-7) | (np.sum(a * b, axis=-1) < 0)
        if np.any(bad):
            i, j, q = np.unravel_index(np.argmax(bad), bad.shape)
            idx = (i, j)
            line = box.reshape(tuple(counts) + (2, 2))[idx][axis, 1]
            lo, hi = box.reshape(tuple(counts) + (2, 2))[idx][1 - axis]
            other = lo + (hi - lo) * q / (2 * k)
            uv = (line, other) if axis == 0 else (other, line)
            name = "uv"[axis]
            angle = np.degrees(np.arcsin(min(1.0, sin[i, j, q])))
            raise ValueError(
                f"surface has a crease along {name}={line:.9g} (the normal turns by "
                f"{angle:.3g} degrees at (u, v)=({uv[0]:.9g}, {uv[1]:.9g})): the offset "
                f"would break there; split the surface along it and offset the parts")


# ======================================================================= algorithm
def _node_deltas(layout, work, disp):
    """δ(t_i) at the nodes: (n_0[, n_1], dim)."""
    if work.rational:
        w = work.weights
        val = layout.at_nodes(np.concatenate([disp * w[..., None], w[..., None]], axis=-1))
        return val[..., :-1] / val[..., -1:]
    return layout.at_nodes(disp)


def _refine_spans(work, layout, err, bound, tol, geom_normals_fn, rate, max_split=6,
                  both=False):
    """Knot values to insert per axis in the spans whose bound exceeds ``tol``.

    A span (patch) with bound b is cut into m = ceil((b / tol) ** (1 / rate)) equal parts
    (2 <= m <= ``max_split``): the offset error falls as h ** rate under refinement
    (rate 2 for the node-normal offset, Schoenberg's variation diminishing operator, more
    after perturbation), so one refinement step usually suffices per region.

    For surfaces only the direction(s) that need it are refined: per bad patch, the
    normal turns across it along u and along v are compared (the offset error of a span
    grows as d times the square of the turn), and a direction is refined where its
    squared turn is at least a third of the larger one (``both``: every direction, the
    fallback when the last refinement did not lower the bound)."""
    bad = bound > tol
    spans = err.span[bad]
    parts = np.clip(np.ceil((bound[bad] / tol) ** (1.0 / rate)), 2, max_split).astype(int)
    breaks = err.breaks
    for axis in range(err.nvar):
        width = np.diff(breaks[axis])[spans[:, axis]]
        narrow = width <= 1e-9 * (breaks[axis][-1] - breaks[axis][0])
        if np.any(narrow):
            at = tuple(float(np.mean(err.box[bad][np.argmax(narrow), a]))
                       for a in range(err.nvar))
            raise OffsetError(
                f"the offset error does not fall with refinement near parameter {at} "
                f"(bound {bound[bad][np.argmax(narrow)]:.3g} > tol {tol:.3g} on a span of "
                f"width {width[np.argmax(narrow)]:.3g}): the geometry is singular there")
    if err.nvar == 1:
        return [_split_knots(breaks[0], spans[:, 0], parts)]
    turn_u, turn_v = _patch_turns(work, layout, breaks, spans, geom_normals_fn)
    need = np.maximum(turn_u, turn_v)
    ref_u = (turn_u >= need / 3.0) | both
    ref_v = (turn_v >= need / 3.0) | both
    neither = ~(ref_u | ref_v)
    ref_u |= neither
    ref_v |= neither
    return [_split_knots(breaks[0], spans[ref_u, 0], parts[ref_u]),
            _split_knots(breaks[1], spans[ref_v, 1], parts[ref_v])]


def _split_knots(brk, spans, parts):
    """Interior knots cutting span i of ``brk`` into parts[i] equal pieces (the most any
    piece asks for, per span)."""
    if spans.size == 0:
        return np.zeros(0)
    most = np.zeros(len(brk) - 1, int)
    np.maximum.at(most, spans, parts)
    idx = np.flatnonzero(most)
    extra = most[idx] - 1                       # knots per refined span
    span = np.repeat(idx, extra)
    start = np.repeat(np.cumsum(extra) - extra, extra)
    step = (np.arange(len(span)) - start + 1) / np.repeat(extra + 1, extra)
    return brk[span] + step * (brk[span + 1] - brk[span])


def _patch_turns(work, layout, breaks, pairs, normals_fn, samples=5):
    """Normal turns across patches (i, j) along u and along v: two (len(pairs),).

    The unit normal is sampled on a samples × samples grid of each patch; the turn along
    u is the largest, over the v samples, of the polygonal length Σ ‖n_{k+1} − n_k‖ of
    the normals along u (so an S-shaped section, whose end normals agree, still counts)."""
    frac = np.linspace(0.0, 1.0, samples)
    bu, bv = breaks
    us = np.unique(np.concatenate([bu[:-1, None] + frac * np.diff(bu)[:, None]]).ravel())
    vs = np.unique(np.concatenate([bv[:-1, None] + frac * np.diff(bv)[:, None]]).ravel())
    n = normals_fn(work, layout, (us, vs))  # grid (len(us), len(vs), 3)
    step = samples - 1
    rows = step * pairs[:, 0][:, None] + np.arange(samples)   # (m, samples) into us
    cols = step * pairs[:, 1][:, None] + np.arange(samples)   # (m, samples) into vs
    patch = n[rows[:, :, None], cols[:, None, :]]              # (m, su, sv, 3)
    turn_u = np.linalg.norm(np.diff(patch, axis=1), axis=-1).sum(axis=1).max(axis=1)
    turn_v = np.linalg.norm(np.diff(patch, axis=2), axis=-1).sum(axis=2).max(axis=1)
    return turn_u ** 2, turn_v ** 2


def _insert(work, disp, knots_per_axis, keep_disp):
    """Refine ``work`` (and the displacement's numerator w δ with it, when it is kept)
    at the given knots (banded knot insertion)."""
    coefs = work.coefs
    if keep_disp:
        w = work.weights[..., None]
        coefs = np.concatenate([coefs, disp * w, w], axis=-1)
    knots = list(work.knots)
    for axis, values in enumerate(knots_per_axis):
        if len(values):
            knots[axis], coefs = _insert_banded(knots[axis], work.orders[axis], coefs, axis,
                                                values)
    D = work.coefs.shape[-1]
    new = Spline(knots, coefs[..., :D], work.rational)
    if keep_disp:
        disp = coefs[..., D:-1] / coefs[..., -1:]
    return new, disp


def _log(history, **entry):
    if history is not None:
        history.append(entry)


def offset(spline, distance, tol, method="refine", *, binormal=None, history=None,
           max_points=200_000, max_perturb=60):
    """Offset of a planar curve or a surface with a guaranteed error bound (thesis, ch. 3).

    Parameters
    ----------
    spline : Spline
        A planar curve (2-D, or 3-D lying in a plane) or a 3-D surface; rational allowed
        (positive weights).
    distance : float or Spline
        Offset distance d, or a scalar spline d(t) / d(u, v) on the same domain (sec. 3.3).
        Curves move along the offset normal N_o = B_o × T (Definition 3.1): to the left
        of the direction of travel seen from B_o, which is +z for curves in the x-y
        plane (2-D curves), the plane's normal oriented to +z (else +y, else +x) for
        other planar 3-D curves, or ``binormal`` when given (a 3-vector; for 2-D curves a
        sign, -1 swapping sides). Surfaces move along S_u × S_v / ‖S_u × S_v‖.
    tol : float
        Tolerance on |‖O(t) − C(t)‖ − d(t)|, in distance units.
    method : 'refine' or 'perturb'
        'refine' is Alg. 3.1: control points moved along the normal at their node values,
        knots inserted in every span (patch) whose bound exceeds ``tol``, all at once,
        until none does (a span with bound b is cut into about (b / tol)^(1/2) equal
        parts, the error falling as h²); surfaces refine only the direction(s) that need
        it. 'perturb' is Alg. 3.2: the control points are moved by the error at their
        node while the bound improves (see :func:`_perturb`: the move is the error
        vector, whose normal part is the thesis's move), then the spans still above
        ``tol`` are refined, the perturbed offset with them, and perturbation resumes.
        'perturb' needs far fewer control points (34 against 88 on the bench cubic); an
        exact offset representable on the same knots and weights (circle, sphere of
        revolution, the arcs and lines of Fig. 3.5) is reached with no new control point.
    binormal : 3-vector or ±1, optional
        B_o for curves (see ``distance``).
    history : list, optional
        Appended with one dict per step: ``step``, ``stage`` ('offset', 'perturb',
        'refine'), ``bound`` (that step's per-piece bound, distance units; for 'refine'
        the bound that triggered the refinement) and ``points`` (control-point count),
        for progress reports.
    max_points, max_perturb : int
        Work limits: control points before :class:`OffsetError`, perturbation steps per
        refinement level.

    Returns
    -------
    (offset, bound)
        ``offset``: a Spline on the same parameter domain (same dimension, rational
        iff the input is), refined where needed. ``bound``: a guaranteed
        max over the domain of |‖O(t) − C(t)‖ − d(t)|, at most ``tol``.

    The bound is rigorous: ε = ‖δ‖² − d² (eq. 3.6/3.8) is built symbolically as E / D
    over Bézier pieces (D = w² > 0), so on each piece ε lies between the extreme ratios
    of its coefficients; the exact monotone map of that interval (and of the range of
    |d| on the piece) to |‖δ‖ − d| is taken (:func:`_distance_bound`), which is never
    smaller than the true error, unlike |ε| / 2d (eq. 3.7, which drops ε²). Pieces are
    subdivided (de Casteljau) until the bound is within 10 % of the largest error found
    at the piece corners, so it is also tight. A rounding allowance of 64 ulp of the
    geometry's size is added.

    Raises ValueError on bad input, naming the parameter: a tolerance that is not
    positive, a curve off its plane, a vanishing tangent or a corner (curves), a
    vanishing S_u × S_v (collapsed boundary edges, poles, are allowed: their limit normal
    is used) or a crease (surfaces); OffsetError when the work limits are reached.
    """
    tol = _check_tol(tol)
    if method not in ("refine", "perturb"):
        raise ValueError(f"method must be 'refine' or 'perturb', got {method!r}")
    if not isinstance(spline, Spline):
        raise ValueError(f"offset needs a Spline, got {type(spline).__name__}")
    if spline.nvar == 1:
        geom = _CurveGeometry(spline, binormal)
    elif spline.nvar == 2:
        if binormal is not None:
            raise ValueError("binormal applies to planar curves only")
        geom = _SurfaceGeometry(spline)
    else:
        raise ValueError(f"offsets need a curve or a surface, got {spline.nvar} parameters")
    dist = _Distance(distance, spline)
    work = geom.work
    allowance = 64 * _EPS * (_scale(work) + dist.max_abs)
    perturb = method == "perturb"
    disp = None
    previous = None
    step = 0
    while True:
        layout = _Layout(work, dist)
        normals = geom.normals(work, layout, layout.nodes)
        d_nodes = dist.at_nodes(layout.nodes)
        if disp is None or not perturb:
            disp = d_nodes[..., None] * normals
        err = _error_model(layout, work, disp, dist)
        hull = err.classify(tol, depth=3) if perturb else err.bounds()
        step += 1
        _log(history, step=step, stage="offset", bound=float(hull.max()),
             points=int(np.prod(work.shape)))
        if perturb and hull.max() > tol:
            carried = step > 1
            disp, err, hull, step, moved = _perturb(layout, work, disp, err, hull, normals,
                                                    d_nodes, dist, tol, history, step,
                                                    max_perturb)
            if carried and not moved:
                # the perturbed offset carried from the coarser net is stuck (its
                # refinement is the same curve): restart from the node-normal offset
                fresh = d_nodes[..., None] * normals
                f_err = _error_model(layout, work, fresh, dist)
                f_hull = f_err.classify(tol, depth=3)
                f = _perturb(layout, work, fresh, f_err, f_hull, normals, d_nodes, dist, tol,
                             history, step, max_perturb)
                step = f[3]
                if f[2].max() < hull.max():
                    disp, err, hull = f[:3]
        bound = err.classify(tol)
        if bound.max() <= tol:
            break
        if np.prod(work.shape) > max_points:
            worst = int(np.argmax(bound))
            raise OffsetError(
                f"offset bound {bound.max():.3g} still above tol {tol:.3g} with "
                f"{int(np.prod(work.shape))} control points (worst near parameter "
                f"{tuple(np.round(err.box[worst].mean(axis=1), 9))}); increase tol or "
                f"max_points")
        stuck = previous is not None and bound.max() > 0.95 * previous
        previous = float(bound.max())
        knots = _refine_spans(work, layout, err, bound, tol, geom.normals,
                              rate=3.0 if perturb else 2.0, both=stuck)
        work, disp = _insert(work, disp, knots, keep_disp=perturb)
        _log(history, step=step, stage="refine", bound=float(bound.max()),
             points=int(np.prod(work.shape)))
    final = err.tight_bound(floor=allowance) + allowance
    return geom.lift(work, disp), final


def _perturb(layout, work, disp, err, hull, normals, d_nodes, dist, tol, history, step,
             max_perturb, stall=0.03):
    """Alg. 3.2: perturb the control points by the error at their nodes while the maximum
    error bound improves (by more than ``stall``, relative: the iteration converges
    linearly, and its tail gains less than a refinement would); returns the best state.
    The bound compared is the one tightened against ``tol`` (``_Error.classify``): a loose
    hull elsewhere must not veto a step that lowers the error where it matters.

    The error at node t_i is the vector δ(t_i) − d(t_i) N(t_i), and control point i moves
    by minus it. Its component along N(t_i) is the thesis's move "in the normal direction
    by the error amount" (to first order ‖δ(t_i)‖ − d); its tangential component removes
    the drift of δ(t) away from the normal that ‖δ‖ cannot see: moving along the normal
    only, the 10×10 wavy sample surface offset by 0.3 to 4e-3 meets a bound of 0.0024
    with points 0.073 from their exact offset points (δ tilted by 14 degrees) and 0.008
    from the exact offset surface (OpenCASCADE); with the vector move, bound 0.0032,
    0.0049 and 0.0030. On the circle and the arcs of Fig. 3.3 and 3.5 the error at the
    nodes is normal, and the two moves coincide."""
    best = (disp, err, hull)
    last = float(hull.max())
    moved = False
    for _ in range(max_perturb):
        disp = disp - (_node_deltas(layout, work, disp) - d_nodes[..., None] * normals)
        err = _error_model(layout, work, disp, dist)
        hull = err.classify(tol, depth=3)
        current = float(hull.max())
        step += 1
        _log(history, step=step, stage="perturb", bound=current,
             points=int(np.prod(work.shape)))
        if not current < last:
            break
        best = (disp, err, hull)
        moved = True
        improved = current < (1.0 - stall) * last
        last = current
        if current <= tol or not improved:
            break
    return best + (step, moved)


from .offset_trim import (OffsetSelfIntersection, offset_self_intersection,  # noqa: E402
                          trimmed_offset)
