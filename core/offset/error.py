"""The offset's error function and its rigorous, tightened bound (thesis 3.1, 3.3).

The offset approximation O = C + δ is measured against the offset distance d through
the symbolic error ε = ‖δ‖² − d² (eq. 3.6, or eq. 3.8 for a variable distance d(t)),
built exactly as a rational function E / D over the Bézier pieces of the working
spline (:func:`_error_model`). On each piece ε lies between the extreme ratios of the
coefficients of E and D (D = w² [d_w²] > 0), and that interval is mapped exactly, with
the range of |d| on the piece, to a bound of |‖δ‖ − d| in distance units
(:func:`_distance_bound`; eq. 3.7 without dropping the ε² term). :class:`_Error`
subdivides pieces (``core.solve.branch_and_bound``) to decide them against a tolerance or
to tighten the global bound against the actual errors at the piece corners.

Shapes: scalar Bézier batches ``(P, k_0[, k_1])`` (``core.spline.bezier``'s scalar batches),
one row per piece (patch), with ``box`` (P, nvar, 2) its parameter box and ``span``
(P, nvar) its knot-span index along each axis (into ``breaks``).
"""
import numpy as np

from .. import budget
from ..solve import BoxBatch, branch_and_bound
from ..spline import bezier as _bez

# Subdivision stops once a batch holds more pieces than this (a work limit).
_MAX_PIECES = 200_000


class _Error:
    """ε = E / D over flattened pieces, with the distance d = dn / dw on the same pieces:
    a :class:`core.solve.BoxBatch` of the scalar batches (E, D, dn, dw) with P rows,
    ``box`` (P, nvar, 2) and, carried along, ``span`` (P, nvar)."""

    def __init__(self, E, D, dn, dw, box, span, breaks):
        self.batch = BoxBatch([E, D, dn, dw], box, [span])
        self.breaks = breaks
        self._known = None  # (bounds, corner errors) of every row of batch, once known

    E = property(lambda self: self.batch.arrays[0])
    D = property(lambda self: self.batch.arrays[1])
    dn = property(lambda self: self.batch.arrays[2])
    dw = property(lambda self: self.batch.arrays[3])
    box = property(lambda self: self.batch.box)
    span = property(lambda self: self.batch.carried[0])

    @property
    def nvar(self):
        return self.box.shape[1]

    def _axes(self, f):
        return tuple(range(1, f.ndim))

    def bounds(self, start=0):
        """Per-piece guaranteed bound of |‖δ‖ − d| (distance units): (P - start,).

        ε lies between the extreme coefficient ratios of E / D on each piece (convex
        hull, D > 0), |d| between those of dn / dw; ``_distance_bound`` maps both
        ranges (eq. 3.7 kept exact, sec. 3.3 for a variable d)."""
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
        rows = slice(start, None)
        eps = self.batch.corners(0, rows) / self.batch.corners(1, rows)
        dist = np.abs(self.batch.corners(2, rows) / self.batch.corners(3, rows))
        return np.abs(np.sqrt(np.maximum(0.0, dist * dist + eps)) - dist)

    def _refine(self, select, depth):
        """The engine's loop for both uses below. Bound mapping: ``bounds``; attained
        values: ``corner_errors``; each round those of the new pieces are appended to
        those of the pieces kept (settled pieces stay, their children follow);
        ``select(bound, corner)`` picks the pieces to halve along every axis. Stop rule:
        nothing selected, ``depth`` rounds or ``_MAX_PIECES`` pieces. The pieces stay
        subdivided afterwards. Returns (bounds, corner errors) per piece; they are kept
        for the next run, whose round 0 is then the same per-row values (row by row
        computations, bit for bit the ones it would recompute)."""
        st = {}

        def assess(batch, fresh, round_):
            self.batch = batch
            if round_ == 0 and self._known is not None:
                bound, corner = self._known
            else:
                bound, corner = self.bounds(fresh), self.corner_errors(fresh)
            if round_:
                keep = ~st["split"]
                bound = np.concatenate([st["bound"][keep], bound])
                corner = np.concatenate([st["corner"][keep], corner])
            st["bound"], st["corner"] = bound, corner
            if round_ == depth:
                return None
            split = select(bound, corner)
            if not np.any(split) or len(batch) > _MAX_PIECES:
                return None
            st["split"] = split
            return split, None

        branch_and_bound(self.batch, assess, keep_settled=True)
        self._known = (st["bound"], st["corner"])
        return st["bound"], st["corner"]

    def classify(self, tol, depth=4):
        """Per-piece bounds after subdividing the pieces undecided against ``tol``
        (bound above it, actual corner errors below it), at most ``depth`` times."""
        bound, _ = self._refine(lambda b, c: (b > tol) & (c.max(axis=1) <= tol), depth)
        return bound

    def tight_bound(self, rtol=0.1, depth=12, floor=0.0):
        """Global bound, subdividing until it is within (1 + rtol) of the largest actual
        error found (so within that factor of the true maximum) or ``depth`` runs out;
        pieces bounded by ``floor`` (the rounding allowance) are not subdivided."""
        def loose(bound, corner):
            return bound > max((1.0 + rtol) * float(corner.max()), floor)
        bound, _ = self._refine(loose, depth)
        return float(bound.max())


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


def _error_model(layout, work, disp, dist):
    """Symbolic ε = ‖δ‖² − d² (eq. 3.5, 3.6, 3.8) over the Bézier pieces of ``work``:
    ψ = Σ_c Δ_c² / w² with Δ = w δ the numerator of δ (shared denominator w); products
    by eq. 2.13 / 2.14, sums after degree raising (eq. 2.6 / 2.7, 2.9)."""
    mul, common = _bez.multiply, _bez.elevate_common
    nvar, dim = work.nvar, work.dim
    if work.rational:
        w = work.weights
        flat = layout.pieces(np.concatenate([disp * w[..., None], w[..., None]], axis=-1))
    else:
        flat = layout.pieces(disp)
    count = flat.shape[0]
    # each product is one batch over every piece (up to the work budget's bytes: seconds
    # on a fine configuration), so the time limit is looked at between them
    psi = mul(flat[..., 0], flat[..., 0])
    for c in range(1, dim):
        budget.tick("the offset error model")
        psi = psi + mul(flat[..., c], flat[..., c])
    budget.tick("the offset error model")
    if work.rational:
        ww = mul(flat[..., dim], flat[..., dim])
    else:
        ww = np.ones((count,) + (1,) * nvar)
    dn, dw = layout.dn, layout.dw
    if dist.spline is None and not work.rational:
        # w = 1: E = ψ − d², D = 1 (the same values as the general line below)
        E, D = psi - dist.value ** 2, np.ones(psi.shape)
    elif dist.spline is None:
        E, D = common(psi - dist.value ** 2 * _bez.elevate_to(ww, psi.shape[1:]), ww)
    else:
        dw2 = mul(dw, dw)
        left = mul(psi, dw2)
        budget.tick("the offset error model")
        left, right = common(left, mul(mul(dn, dn), ww))
        budget.tick("the offset error model")
        E, D = common(left - right, mul(ww, dw2))
    return _Error(E, D, dn, dw, layout.box, layout.span, layout.breaks)
