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


def _minimise(batch, rational, tol, max_depth):
    """Branch and bound for the minimum of Cartesian values over a :class:`BoxBatch` of
    homogeneous pieces (N, k_0, ..., D). Bound mapping: the least Cartesian coefficient
    of a box; attained values: its corners and the point under its least coefficient;
    pruning: boxes whose bound is within ``tol`` of the best attained value; halving
    along every parameter. Stop rule: nothing left, ``max_depth`` or ``_MAX_ACTIVE``.
    Returns (lower bound, best value, best parameters, converged)."""
    nvar = batch.nvar
    state = {"best": np.inf, "at": None, "lower": np.inf, "converged": True}

    def assess(batch, fresh, depth):
        hom, box = batch.arrays[0], batch.box
        orders = hom.shape[1:1 + nvar]
        vals = _cartesian(hom, rational)
        flat = vals.reshape(len(hom), -1)
        lb = flat.min(axis=1)
        # achieved values: corners, and the point under the smallest coefficient
        corner = corner_coefficients(vals, nvar)
        j = corner.argmin(axis=1)
        i = int(np.argmin(corner[np.arange(len(j)), j]))
        if corner[i, j[i]] < state["best"]:
            state["best"] = float(corner[i, j[i]])
            bits = [(j[i] >> (nvar - 1 - a)) & 1 for a in range(nvar)]
            state["at"] = np.where(bits, box[i, :, 1], box[i, :, 0])
        node = np.unravel_index(flat.argmin(axis=1), orders)
        local = np.stack([n / max(o - 1, 1) for n, o in zip(node, orders)], axis=1)
        at = _evaluate_pieces(hom, local, rational)
        i = int(np.argmin(at))
        if at[i] < state["best"]:
            state["best"] = float(at[i])
            state["at"] = box[i, :, 0] + local[i] * (box[i, :, 1] - box[i, :, 0])
        keep = lb < state["best"] - tol
        if not np.any(keep):
            state["lower"] = min(state["lower"], float(lb.min()))
            return None
        # pieces dropped now have lb >= best - tol: they bound the minimum from below
        if np.any(~keep):
            state["lower"] = min(state["lower"], float(lb[~keep].min()))
        if depth == max_depth or np.count_nonzero(keep) * 2 ** nvar > _MAX_ACTIVE:
            state["lower"] = min(state["lower"], float(lb[keep].min()))
            state["converged"] = False
            return None
        return keep, None

    branch_and_bound(batch, assess)
    return (min(state["lower"], state["best"]), state["best"], state["at"],
            state["converged"])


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
    of the function) defaults to 1e-9 times the spread of the coefficients."""
    check_scalar(scalar, None, "scalar")
    hom, box = _pieces_with_boxes(scalar)
    rational = scalar.rational
    if not rational:
        hom = hom[..., :1]
    vals = _cartesian(hom, rational)
    spread = float(vals.max() - vals.min())
    if tol is None:
        tol = 1e-9 * max(spread, float(np.abs(vals).max()), 1e-300)
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    lo, vmin, at_min, ok_min = _minimise(BoxBatch([hom], box), rational, tol, max_depth)
    neg = hom.copy()
    neg[..., 0] *= -1.0
    nhi, nvmax, at_max, ok_max = _minimise(BoxBatch([neg], box), rational, tol, max_depth)
    return Extrema(lo, vmin, at_min, -nhi, -nvmax, at_max, tol, ok_min and ok_max)


def bounds(scalar, tol=None):
    """Guaranteed enclosure ``(lo, hi)`` of the range of a scalar spline, each end within
    ``tol`` of the true extremum (see ``extrema`` for the method and the default ``tol``).
    For a rational spline the Cartesian coefficient values x_i / w_i bound the range when
    the weights are positive; negative weights raise ValueError."""
    ext = extrema(scalar, tol)
    return ext.lo, ext.hi
