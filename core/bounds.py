"""Convex-hull enclosures of scalar splines, and the Bernstein kernels the solvers share.

Every solver in section 2.2 rests on one fact: on a Bezier piece the function lies in the
convex hull of its coefficients (for a rational piece with positive weights: between the
extreme Cartesian values x_i / w_i), and the hull shrinks onto the function under
subdivision. This module holds that machinery, batched over pieces:

- ``bernstein(p, t)``: basis values, shape ``t.shape + (p + 1,)``;
- ``subdivide(coefs, axis)``: de Casteljau at t = 1/2 of a whole array of pieces at once,
  the two halves sharing their middle coefficient bit for bit;
- ``scalar_pieces(spline, level)``: the Bezier pieces of the numerator of ``spline - level``
  (eqs. 2.15, 2.16), the form every zero-set solver works on;
- ``bounds`` and ``extrema``: branch and bound on the coefficient hull.

Shape convention: an array of Bezier pieces is ``(N, k_0[, k_1], D)`` or, for scalar
pieces, ``(N, k_0[, k_1])``: N pieces, k_a = order along parameter a. Parameters are local
to a piece, in [0, 1], unless a name says otherwise.
"""
import functools
import math

import numpy as np

from .spline import Spline

EPS = np.finfo(float).eps

# Branch and bound stops subdividing when the active pieces would exceed this many.
_MAX_ACTIVE = 1 << 17


# ---------------------------------------------------------------- Bernstein kernels
@functools.lru_cache(maxsize=None)
def _binomials(p):
    return np.array([math.comb(p, i) for i in range(p + 1)], dtype=float)


def bernstein(p, t):
    """Bernstein basis of degree p at t: array ``t.shape + (p + 1,)``, computed as
    C(p, i) t^i (1-t)^(p-i) (all terms positive: relative error O(p eps) per value, as
    for de Casteljau)."""
    t = np.asarray(t, dtype=float)[..., None]
    powers = np.arange(p + 1)
    return _binomials(p) * np.power(t, powers) * np.power(1.0 - t, powers[::-1])


def evaluate(coefs, t):
    """Value of scalar Bernstein rows ``coefs`` (N, k) at local parameters t (N,)."""
    return np.einsum("nk,nk->n", coefs, bernstein(coefs.shape[-1] - 1, t))


@functools.lru_cache(maxsize=None)
def _half_split(k):
    """Stacked de Casteljau matrices at t = 1/2, shape (2k, k): rows 0..k-1 give the left
    half's coefficients, rows k..2k-1 the right half's. Entries C(j, i) / 2^j are exact."""
    p = k - 1
    mat = np.zeros((2 * k, k))
    for j in range(k):
        for i in range(j + 1):
            mat[j, i] = math.comb(j, i) / 2.0 ** j  # left: B_i^j(1/2)
        for i in range(j, k):
            mat[k + j, i] = math.comb(p - j, i - j) / 2.0 ** (p - j)  # right: B_{i-j}^{p-j}
    mat.setflags(write=False)
    return mat


def subdivide(coefs, axis):
    """Split every piece of ``coefs`` in half along ``axis`` (de Casteljau at 1/2).

    Returns ``(left, right)`` of the same shape; ``right``'s first coefficient along
    ``axis`` is a copy of ``left``'s last, so the two halves agree exactly at the cut."""
    k = coefs.shape[axis]
    if k == 1:
        return coefs.copy(), coefs.copy()
    last = axis in (-1, coefs.ndim - 1)
    moved = coefs if last else np.moveaxis(coefs, axis, -1)
    both = moved @ _half_split(k).T
    left, right = both[..., :k], both[..., k:]
    right[..., 0] = left[..., -1]
    if last:
        return left, right
    return np.moveaxis(left, -1, axis), np.moveaxis(right, -1, axis)


@functools.lru_cache(maxsize=None)
def _uniform_split(k, m):
    """Stacked matrices (m k, k) giving the coefficients of a degree k-1 Bernstein row on
    each of the m equal sub-intervals [j/m, (j+1)/m]: block j = de Casteljau's left part
    at (j+1)/m followed by the right part at j/(j+1) (convex weights throughout)."""
    p = k - 1
    blocks = []
    for j in range(m):
        a, b = j / m, (j + 1) / m
        left = np.zeros((k, k))  # coefficients on [0, b]
        for r in range(k):
            left[r, :r + 1] = bernstein(r, b)
        t = a / b
        right = np.zeros((k, k))  # right part at t of a row on [0, 1]
        for r in range(k):
            right[r, r:] = bernstein(p - r, t)
        blocks.append(right @ left)
    mat = np.concatenate(blocks)
    mat.setflags(write=False)
    return mat


def subdivide_uniform(rows, m):
    """Cut every row (N, k) of scalar Bernstein coefficients into m equal parts: returns
    (N, m, k); neighbouring parts share their end coefficient exactly."""
    n, k = rows.shape
    out = (rows @ _uniform_split(k, m).T).reshape(n, m, k)
    out[:, :-1, -1] = out[:, 1:, 0]
    out[:, 0, 0] = rows[:, 0]
    out[:, -1, -1] = rows[:, -1]
    return out


def sign_changes(values, axis=-1):
    """Strict sign changes along ``axis``, zeros ignored (Descartes' count for Bernstein
    coefficients: an upper bound on the roots in the open interval, of equal parity)."""
    s = np.sign(np.moveaxis(values, axis, -1))
    n = s.shape[-1]
    idx = np.where(s != 0, np.arange(n), -1)
    last = np.maximum.accumulate(idx, axis=-1)
    filled = np.where(last >= 0, np.take_along_axis(s, np.maximum(last, 0), axis=-1), 0.0)
    return np.count_nonzero(filled[..., 1:] * filled[..., :-1] < 0, axis=-1)


# ------------------------------------------------------------------ input checking
def check_scalar(spline, nvar=None, what="spline"):
    if not isinstance(spline, Spline):
        raise TypeError(f"{what} must be a core.Spline, got {type(spline).__name__}")
    if nvar is not None and spline.nvar != nvar:
        kind = {1: "a curve", 2: "a surface"}.get(nvar, f"{nvar} parameters")
        raise ValueError(f"{what} must be {kind}, got {spline.nvar} parameter(s)")
    if spline.dim != 1:
        raise ValueError(f"{what} must be scalar (dim 1), got dim {spline.dim}; take a "
                         "component or a dot product first")
    if not np.all(np.isfinite(spline.coefs)):
        raise ValueError(f"{what} has non-finite coefficients")
    if spline.rational and np.any(spline.coefs[..., -1] <= 0):
        raise ValueError(f"{what}: weights must be positive")


def scalar_pieces(spline, level=0.0, nvar=None, what="spline"):
    """Bezier pieces of the numerator of ``spline - level`` (eqs. 2.15, 2.16).

    For a rational scalar x / w this is x - level * w: the same zero set as the spline
    minus the level wherever w > 0. Returns ``(coefs, breaks)`` with coefs of shape
    ``(S_0[, S_1], k_0[, k_1])`` and ``breaks`` as in ``Spline.bezier_pieces``."""
    check_scalar(spline, nvar, what)
    level = float(level)
    if not np.isfinite(level):
        raise ValueError(f"level must be finite, got {level}")
    pieces, breaks = spline.bezier_pieces()
    if spline.rational:
        coefs = pieces[..., 0] - level * pieces[..., 1]
    else:
        coefs = pieces[..., 0] - level
    return coefs, breaks


# ------------------------------------------------------------------ bounds/extrema
class Extrema:
    """Global minimum and maximum of a scalar spline, with guaranteed enclosures.

    ``min_value`` is a value the spline takes (at parameters ``min_at``); the true minimum
    lies in ``[lo, min_value]``. Likewise the true maximum lies in ``[max_value, hi]``.
    ``converged`` is False when the subdivision budget ran out before both gaps reached
    ``tol`` (the enclosure is still guaranteed, only looser)."""

    def __init__(self, lo, min_value, min_at, hi, max_value, max_at, tol, converged):
        self.lo, self.min_value, self.min_at = lo, min_value, min_at
        self.hi, self.max_value, self.max_at = hi, max_value, max_at
        self.tol, self.converged = tol, converged

    @property
    def min_gap(self):
        return self.min_value - self.lo

    @property
    def max_gap(self):
        return self.hi - self.max_value

    def __repr__(self):
        return (f"Extrema(min={self.min_value:.6g} at {tuple(self.min_at)} [>= {self.lo:.6g}],"
                f" max={self.max_value:.6g} at {tuple(self.max_at)} [<= {self.hi:.6g}])")


def _cartesian(hom, rational):
    return hom[..., 0] / hom[..., 1] if rational else hom[..., 0]


def _corner_values(vals, nvar):
    """Function values at the 2^nvar corners of each piece: (N, 2^nvar)."""
    take = vals
    for axis in range(nvar):
        take = np.take(take, [0, -1], axis=1 + axis)
    return take.reshape(take.shape[0], -1)


def _minimise(hom, lows, highs, rational, tol, max_depth, owner=None, count=1):
    """Branch and bound for the minimum of Cartesian values over pieces, per owner.

    hom: (N, k_0, ..., D) homogeneous coefficients; lows/highs (N, nvar) parameter boxes;
    ``owner`` (N,) the problem of each piece (default: one problem), ``tol`` one per
    problem. Returns per problem (count,) arrays: lower bound, best value, best
    parameters (count, nvar), converged. Each problem's answer does not depend on the
    others: its pieces keep their relative order, ties go to the first piece as in a
    lone run, and the halving (``_halve_exact``) rounds each piece on its own."""
    nvar = lows.shape[1]
    orders = hom.shape[1:1 + nvar]
    owner = np.zeros(len(hom), int) if owner is None else np.asarray(owner)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (count,))
    best = np.full(count, np.inf)
    best_at = np.full((count, nvar), np.nan)
    lower = np.full(count, np.inf)
    converged = np.ones(count, bool)
    for depth in range(max_depth + 1):
        if len(hom) == 0:
            break
        vals = _cartesian(hom, rational)
        flat = vals.reshape(len(vals), -1)
        lb = flat.min(axis=1)
        # achieved values: corners, and the point under the smallest coefficient
        corner = _corner_values(vals, nvar)
        j = corner.argmin(axis=1)
        cmin = corner[np.arange(len(j)), j]
        i, better = _first_min(cmin, owner, best)
        if i.size:
            bits = (j[i][:, None] >> (nvar - 1 - np.arange(nvar))) & 1
            best[owner[i]] = cmin[i]
            best_at[owner[i]] = np.where(bits, highs[i], lows[i])
        node = np.unravel_index(flat.argmin(axis=1), orders)
        local = np.stack([n / max(o - 1, 1) for n, o in zip(node, orders)], axis=1)
        at = _evaluate_pieces(hom, local, rational)
        i, better = _first_min(at, owner, best)
        if i.size:
            best[owner[i]] = at[i]
            best_at[owner[i]] = lows[i] + local[i] * (highs[i] - lows[i])
        keep = lb < best[owner] - tol[owner]
        # pieces dropped now have lb >= best - tol: they bound the minimum from below
        np.minimum.at(lower, owner[~keep], lb[~keep])
        hom, lows, highs, owner, lb = hom[keep], lows[keep], highs[keep], owner[keep], lb[keep]
        if len(hom) == 0:
            break
        over = np.bincount(owner, minlength=count) * 2 ** nvar > _MAX_ACTIVE
        stop = np.ones(len(hom), bool) if depth == max_depth else over[owner]
        if np.any(stop):
            np.minimum.at(lower, owner[stop], lb[stop])
            converged[owner[stop]] = False
            go = ~stop
            hom, lows, highs, owner = hom[go], lows[go], highs[go], owner[go]
        for axis in range(nvar):
            left, right = _halve_exact(hom, 1 + axis)
            mid = 0.5 * (lows[:, axis] + highs[:, axis])
            hom = np.concatenate([left, right])
            lows, highs = np.concatenate([lows, lows]), np.concatenate([highs, highs])
            owner = np.concatenate([owner, owner])
            n = len(mid)
            highs[:n, axis] = mid
            lows[n:, axis] = mid
    return np.minimum(lower, best), best, best_at, converged


def _first_min(values, owner, best):
    """Per owner, the first piece holding its least value, where that value improves on
    ``best``: (piece indices, their owners' mask). The first of equal values wins, as
    ``np.argmin`` over a lone problem's pieces."""
    order = np.lexsort((values, owner))  # stable: equal values keep the piece order
    o = owner[order]
    head = order[np.r_[True, o[1:] != o[:-1]]]
    better = values[head] < best[owner[head]]
    return head[better], better


def _halve_exact(coefs, axis):
    """``subdivide`` (de Casteljau at 1/2) with the sum over the coefficients in a fixed
    order for every piece (einsum, no BLAS: a BLAS product rounds a piece differently
    with the batch's size and thread split)."""
    k = coefs.shape[axis]
    if k == 1:
        return coefs.copy(), coefs.copy()
    moved = np.moveaxis(coefs, axis, -1)
    both = np.einsum("...k,jk->...j", moved, _half_split(k))
    left, right = both[..., :k], both[..., k:]
    right[..., 0] = left[..., -1]
    return np.moveaxis(left, -1, axis), np.moveaxis(right, -1, axis)


def _evaluate_pieces(hom, local, rational):
    """Cartesian value of each piece (N, k_0, ..., D) at its own local point (N, nvar)."""
    out = hom
    for axis in range(local.shape[1]):
        basis = bernstein(out.shape[1] - 1, local[:, axis])  # (N, k)
        out = np.einsum("nk...,nk->n...", out, basis)
    return _cartesian(out, rational)


def _pieces_with_boxes(spline):
    pieces, breaks = spline.bezier_pieces()
    nvar = spline.nvar
    counts = pieces.shape[:nvar]
    hom = pieces.reshape((-1,) + pieces.shape[nvar:])
    grids = np.meshgrid(*[np.arange(c) for c in counts], indexing="ij")
    lows = np.stack([np.asarray(b)[g.ravel()] for b, g in zip(breaks, grids)], axis=1)
    highs = np.stack([np.asarray(b)[g.ravel() + 1] for b, g in zip(breaks, grids)], axis=1)
    return hom, lows, highs


def extrema(scalar, tol=None, max_depth=48):
    """Global minimum and maximum of a scalar spline (curve, surface, any nvar), with the
    parameters where they are taken; see ``Extrema``. Used for the offset error bound of
    Alg. 3.1 (the extrema of eq. 3.6).

    Branch and bound on the coefficient hull: the lower bound is the least coefficient
    over the active pieces, the achieved value the least corner or sampled value; pieces
    whose least coefficient is within ``tol`` of the achieved value are dropped, the rest
    are halved along every parameter, until none is left. ``tol`` (absolute, in the units
    of the function) defaults to 1e-9 times the spread of the coefficients.

    ``scalar`` a list (or tuple) of scalar splines: one ``Extrema`` per spline, each equal
    bit for bit to the lone call's, from one branch and bound over all of them (splines
    of the same orders, number of parameters and kind share the loop); ``tol`` then a
    number or one per spline (None: each spline's default)."""
    if not isinstance(scalar, (list, tuple)):
        return _extrema_batch([scalar], [tol], max_depth)[0]
    tols = list(tol) if isinstance(tol, (list, tuple, np.ndarray)) else [tol] * len(scalar)
    if len(tols) != len(scalar):
        raise ValueError(f"tol must be one number or {len(scalar)} numbers, got {len(tols)}")
    return _extrema_batch(list(scalar), tols, max_depth)


def _extrema_batch(splines, tols, max_depth):
    """``extrema`` of every spline: those of one shape of Bezier piece go through one
    branch and bound for the minima and one for the maxima."""
    groups = {}
    prepared = []
    for i, (s, tol) in enumerate(zip(splines, tols)):
        check_scalar(s, None, "scalar")
        hom, lows, highs = _pieces_with_boxes(s)
        if not s.rational:
            hom = hom[..., :1]
        vals = _cartesian(hom, s.rational)
        spread = float(vals.max() - vals.min())
        if tol is None:
            tol = 1e-9 * max(spread, float(np.abs(vals).max()), 1e-300)
        tol = float(tol)
        if not tol > 0:
            raise ValueError(f"tol must be positive, got {tol}")
        prepared.append((hom, lows, highs, tol))
        groups.setdefault((hom.shape[1:], s.rational), []).append(i)
    out = [None] * len(splines)
    for (_, rational), idx in groups.items():
        hom = np.concatenate([prepared[i][0] for i in idx])
        lows = np.concatenate([prepared[i][1] for i in idx])
        highs = np.concatenate([prepared[i][2] for i in idx])
        owner = np.repeat(np.arange(len(idx)), [len(prepared[i][0]) for i in idx])
        tol = np.array([prepared[i][3] for i in idx])
        lo, vmin, at_min, ok_min = _minimise(hom, lows, highs, rational, tol, max_depth,
                                             owner, len(idx))
        neg = hom.copy()
        neg[..., 0] *= -1.0
        nhi, nvmax, at_max, ok_max = _minimise(neg, lows, highs, rational, tol, max_depth,
                                               owner, len(idx))
        for g, i in enumerate(idx):
            out[i] = Extrema(float(lo[g]), float(vmin[g]), at_min[g], float(-nhi[g]),
                             float(-nvmax[g]), at_max[g], float(tol[g]),
                             bool(ok_min[g] and ok_max[g]))
    return out


def bounds(scalar, tol=None):
    """Guaranteed enclosure ``(lo, hi)`` of the range of a scalar spline, each end within
    ``tol`` of the true extremum (see ``extrema`` for the method and the default ``tol``).
    For a rational spline the Cartesian coefficient values x_i / w_i bound the range when
    the weights are positive; negative weights raise ValueError."""
    ext = extrema(scalar, tol)
    return ext.lo, ext.hi
