"""Convex-hull enclosures of scalar splines.

Every solver in section 2.2 rests on one fact: on a Bezier piece the function lies in the
convex hull of its coefficients (for a rational piece with positive weights: between the
extreme Cartesian values x_i / w_i), and the hull shrinks onto the function under
subdivision. This module holds that machinery, batched over pieces (the Bernstein kernels,
``bernstein`` and ``split_half``, live in ``core.spline.bezier``):

- ``scalar_pieces(spline, level)``: the Bezier pieces of the numerator of ``spline - level``
  (eqs. 2.15, 2.16), the form every zero-set solver works on;
- ``bounds`` and ``extrema``: branch and bound on the coefficient hull (the engine of
  ``boxes``).

Shape convention: an array of Bezier pieces is ``(N, k_0[, k_1], D)`` or, for scalar
pieces, ``(N, k_0[, k_1])``: N pieces, k_a = order along parameter a. Parameters are local
to a piece, in [0, 1], unless a name says otherwise.
"""
import numpy as np

from ..spline import Spline
from ..spline.bezier import bernstein
from .boxes import BoxBatch, branch_and_bound, corner_coefficients
from .sequence import SequenceResult

EPS = np.finfo(float).eps

# Branch and bound stops subdividing when the active pieces would exceed this many.
_MAX_ACTIVE = 1 << 17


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
class Extrema(SequenceResult):
    """Global minimum and maximum of a scalar spline, with guaranteed enclosures.

    ``min_value`` is a value the spline takes (at parameters ``min_at``); the true minimum
    lies in ``[lo, min_value]``. Likewise the true maximum lies in ``[max_value, hi]``.
    ``converged`` is False when the subdivision budget ran out before both gaps reached
    ``tol`` (the enclosure is still guaranteed, only looser). As a sequence it is the
    enclosure ``(lo, hi)``, like ``bounds`` and ``TrueRange``."""

    def __init__(self, lo, min_value, min_at, hi, max_value, max_at, tol, converged):
        self.lo, self.min_value, self.min_at = lo, min_value, min_at
        self.hi, self.max_value, self.max_at = hi, max_value, max_at
        self.tol, self.converged = tol, converged

    def _sequence(self):
        return (self.lo, self.hi)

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


def _minimise(batch, rational, tol, max_depth, count=1):
    """Branch and bound for the minimum of Cartesian values over a :class:`BoxBatch` of
    homogeneous pieces (N, k_0, ..., D), per problem: ``batch.carried[0]`` (N,) is the
    problem (owner) of each box, ``tol`` one number or one per problem. Bound mapping:
    the least Cartesian coefficient of a box; attained values: its corners and the point
    under its least coefficient; pruning: boxes whose bound is within ``tol`` of their
    problem's best attained value; halving along every parameter. Stop rule, per
    problem: nothing left, ``max_depth`` or ``_MAX_ACTIVE``.

    Returns per problem (count,) arrays: lower bound, best value, best parameters
    (count, nvar), converged. A problem's answer does not depend on the others in the
    batch: its boxes keep their relative order (halving concatenates all left halves,
    then all right ones), ties go to its first box as in a lone run, and the batch
    halves each box on its own (``BoxBatch(row_exact=True)``)."""
    nvar = batch.nvar
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (count,))
    best = np.full(count, np.inf)
    best_at = np.full((count, nvar), np.nan)
    lower = np.full(count, np.inf)
    converged = np.ones(count, bool)

    def assess(batch, fresh, depth):
        hom, box, owner = batch.arrays[0], batch.box, batch.carried[0]
        orders = hom.shape[1:1 + nvar]
        vals = _cartesian(hom, rational)
        flat = vals.reshape(len(hom), -1)
        lb = flat.min(axis=1)
        # achieved values: corners, and the point under the smallest coefficient
        corner = corner_coefficients(vals, nvar)
        j = corner.argmin(axis=1)
        cmin = corner[np.arange(len(j)), j]
        i = _first_improving_min(cmin, owner, best, count)
        if i.size:
            bits = (j[i][:, None] >> (nvar - 1 - np.arange(nvar))) & 1
            best[owner[i]] = cmin[i]
            best_at[owner[i]] = np.where(bits, box[i, :, 1], box[i, :, 0])
        node = np.unravel_index(flat.argmin(axis=1), orders)
        local = np.stack([n / max(o - 1, 1) for n, o in zip(node, orders)], axis=1)
        at = _evaluate_pieces(hom, local, rational)
        i = _first_improving_min(at, owner, best, count)
        if i.size:
            best[owner[i]] = at[i]
            best_at[owner[i]] = box[i, :, 0] + local[i] * (box[i, :, 1] - box[i, :, 0])
        keep = lb < best[owner] - tol[owner]
        # boxes dropped now have lb >= best - tol: they bound the minimum from below
        np.minimum.at(lower, owner[~keep], lb[~keep])
        if not np.any(keep):
            return None
        if depth == max_depth:
            stop = keep
        else:
            over = np.bincount(owner[keep], minlength=count) * 2 ** nvar > _MAX_ACTIVE
            stop = keep & over[owner]
        if np.any(stop):
            np.minimum.at(lower, owner[stop], lb[stop])
            converged[np.unique(owner[stop])] = False
            keep = keep & ~stop
            if not np.any(keep):
                return None
        return keep, None

    branch_and_bound(batch, assess)
    return np.minimum(lower, best), best, best_at, converged


def _first_improving_min(values, owner, best, count):
    """Per problem, the first box holding its least value, where that value improves on
    the problem's ``best``: indices of those boxes. The first of equal values wins, as
    ``np.argmin`` over a lone problem's boxes."""
    if count == 1:
        i = np.argmin(values)[None]
    else:
        order = np.lexsort((values, owner))  # stable: equal values keep the box order
        o = owner[order]
        i = order[np.r_[True, o[1:] != o[:-1]]]
    return i[values[i] < best[owner[i]]]


def _evaluate_pieces(hom, local, rational):
    """Cartesian value of each piece (N, k_0, ..., D) at its own local point (N, nvar)."""
    out = hom
    for axis in range(local.shape[1]):
        basis = bernstein(out.shape[1], local[:, axis])  # (N, k)
        out = np.einsum("nk...,nk->n...", out, basis)
    return _cartesian(out, rational)


def _pieces_with_boxes(spline):
    """Homogeneous Bezier pieces (N, k_0, ..., D) and their parameter boxes (N, nvar, 2)."""
    pieces, breaks = spline.bezier_pieces()
    nvar = spline.nvar
    counts = pieces.shape[:nvar]
    hom = pieces.reshape((-1,) + pieces.shape[nvar:])
    grids = np.meshgrid(*[np.arange(c) for c in counts], indexing="ij")
    lows = np.stack([np.asarray(b)[g.ravel()] for b, g in zip(breaks, grids)], axis=1)
    highs = np.stack([np.asarray(b)[g.ravel() + 1] for b, g in zip(breaks, grids)], axis=1)
    return hom, np.stack([lows, highs], axis=-1)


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
    with pieces of the same orders and kind share one :class:`BoxBatch`, an owner index
    per box); ``tol`` then a number or one per spline (None: each spline's default)."""
    if not isinstance(scalar, (list, tuple)):
        return _extrema_batch([scalar], [tol], max_depth)[0]
    tols = list(tol) if isinstance(tol, (list, tuple, np.ndarray)) else [tol] * len(scalar)
    if len(tols) != len(scalar):
        raise ValueError(f"tol must be one number or {len(scalar)} numbers, got {len(tols)}")
    return _extrema_batch(list(scalar), tols, max_depth)


def _extrema_batch(splines, tols, max_depth):
    """``extrema`` of every spline: those with Bezier pieces of one shape and kind go
    through one branch and bound for the minima and one for the maxima."""
    groups = {}
    prepared = []
    for i, (s, tol) in enumerate(zip(splines, tols)):
        check_scalar(s, None, "scalar")
        hom, box = _pieces_with_boxes(s)
        if not s.rational:
            hom = hom[..., :1]
        vals = _cartesian(hom, s.rational)
        spread = float(vals.max() - vals.min())
        if tol is None:
            tol = 1e-9 * max(spread, float(np.abs(vals).max()), 1e-300)
        tol = float(tol)
        if not tol > 0:
            raise ValueError(f"tol must be positive, got {tol}")
        prepared.append((hom, box, tol))
        groups.setdefault((hom.shape[1:], s.rational), []).append(i)
    out = [None] * len(splines)
    for (_, rational), idx in groups.items():
        hom = np.concatenate([prepared[i][0] for i in idx])
        box = np.concatenate([prepared[i][1] for i in idx])
        owner = np.repeat(np.arange(len(idx)), [len(prepared[i][0]) for i in idx])
        tol = np.array([prepared[i][2] for i in idx])
        lo, vmin, at_min, ok_min = _minimise(
            BoxBatch([hom], box, [owner], row_exact=True), rational, tol, max_depth,
            len(idx))
        neg = hom.copy()
        neg[..., 0] *= -1.0
        nhi, nvmax, at_max, ok_max = _minimise(
            BoxBatch([neg], box, [owner], row_exact=True), rational, tol, max_depth,
            len(idx))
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
