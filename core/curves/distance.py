"""Proven maximum distance between cubic pieces and the curve they approximate (sec. 6.1,
the distance δ(t) of Alg. 6.1, computed as in ch. 3: symbolically, then bounded globally).

For a cubic B on the source interval [t0, t1] the parametric error δ(t) = C(t) − B(v(t)),
v = (t − t0) / (t1 − t0), bounds the distance both ways: every point of C has the point of
B at the same parameter within ‖δ‖ and vice versa, so max ‖δ‖ bounds the Hausdorff
distance. On each source Bézier piece the cubic's restriction is a cubic, and with
C = N / w (common denominator; w = 1 for a polynomial curve)

    ‖δ‖² = ‖N − w B‖² / w²   (eqs. 2.12-2.14 for the products, 2.9 for degree raising)

is a rational scalar Bézier function with positive denominator coefficients, so on every
(sub)piece it lies below its largest coefficient ratio (the convex hull of sec. 2.2).
``proven_max`` runs the branch-and-bound engine of ``core.solve`` over all pieces of
all cubics at once (one batch, halving by de Casteljau), until each cubic's bound is
within a factor of the largest value actually taken, or decides it against a tolerance.

Shapes: "pairs" are (cubic, source piece) overlaps, P rows: scalar Bézier batches
(P, K) for ‖N − w B‖² and w², ``owner`` (P,) the cubic each row belongs to, ``box``
(P, 2) its global parameter interval.
"""
import numpy as np

from ..solve import BoxBatch, branch_and_bound
from ..spline import bezier
from . import scaled

# Branch-and-bound limits: halvings per row, and rows alive at once.
_MAX_DEPTH = 40
_MAX_ROWS = 1 << 16


class Rows:
    """The (cubic, source piece) overlaps of G cubics on [t0, t1], in cubic order (P
    rows): ``owner`` (P,) the cubic, ``piece`` (P,) the source piece, ``lo``, ``hi``
    (P,) the global interval, the same interval local to the cubic (``v0``, ``v1``),
    ``first`` / ``last`` (G,) each cubic's first and last row, and ``hom`` (P, n, C)
    the source's Bézier coefficients restricted to each row (homogeneous when
    rational), as functions of the row's own parameter w in [0, 1]."""

    __slots__ = ("owner", "piece", "lo", "hi", "v0", "v1", "first", "last", "hom")

    def __init__(self, source, t0, t1):
        first = source.piece_of(t0, "right")
        last = np.maximum(source.piece_of(t1, "left"), first)
        counts = last - first + 1
        self.last = np.cumsum(counts) - 1
        self.first = self.last - counts + 1
        if len(counts) == counts.sum():     # each cubic inside one source piece
            owner = np.arange(len(t0))
            piece = first
        else:
            owner = np.repeat(np.arange(len(t0)), counts)
            piece = first[owner] + np.arange(owner.size) - self.first[owner]
        brk = source.breaks
        b0, b1 = brk[piece], brk[piece + 1]
        lo = np.maximum(t0[owner], b0)
        hi = np.minimum(t1[owner], b1)
        span = b1 - b0
        u0 = np.minimum(np.maximum((lo - b0) / span, 0.0), 1.0)
        u1 = np.minimum(np.maximum((hi - b0) / span, 0.0), 1.0)
        start = t0[owner]
        h = t1[owner] - start
        self.v0 = np.minimum(np.maximum((lo - start) / h, 0.0), 1.0)
        self.v1 = np.minimum(np.maximum((hi - start) / h, 0.0), 1.0)
        self.owner, self.piece, self.lo, self.hi = owner, piece, lo, hi
        self.hom = _restricted(source.pieces[piece], u0, u1)

    def __len__(self):
        return len(self.owner)

    @property
    def single(self):
        """Each cubic lies inside one source piece (one row per cubic)."""
        return len(self.owner) == len(self.first)


def error_model(source, rows, approximant, per_row=True):
    """Scalar Bézier batches (F, W, owner, box) with F / W = ‖δ‖² on each row of
    ``rows`` (``Rows``); ``approximant`` (P, k, dim) the approximant of each row as a
    function of the row's own parameter (``hermite.fit``'s cubics composed with the
    row's reparametrisation), or without ``per_row`` the cubics (G, k, dim) as
    functions of v, restricted here to each row.

    F: (P, K) coefficients of ‖N − w B‖²; W: (P, K) those of w² (None when the curve
    is polynomial: W = 1)."""
    hom = rows.hom                                                    # (P, n, C)
    cub = approximant if per_row else _restricted(approximant[rows.owner], rows.v0, rows.v1)
    k_app = cub.shape[1]
    if source.rational:   # N − w B, w B by eq. 2.13 as a scaled convolution
        w = hom[:, :, -1]
        num = _raised(hom[:, :, :-1], hom.shape[1] + k_app - 1)
        err = scaled.scale(num) - scaled.convolve(scaled.scale(w)[..., None],
                                                  scaled.scale(cub))
        w_hat = scaled.scale(w)
        W = scaled.unscale(scaled.convolve(w_hat, w_hat))
    else:
        k = max(hom.shape[1], k_app)
        err = scaled.scale(_raised(hom, k) - _raised(cub, k))
        W = None
    sq = scaled.unscale(scaled.squared_norm(err))                      # (P, K)
    if W is not None:
        W = bezier.elevate_to(W, (sq.shape[1],))
    return sq, W, rows.owner, np.stack([rows.lo, rows.hi], axis=1)


def _raised(pieces, order):
    """Vector Bézier pieces (P, k, dim) raised to ``order`` (eq. 2.9)."""
    if pieces.shape[1] == order:
        return pieces
    p, k, dim = pieces.shape
    rows = bezier.elevate_to(np.moveaxis(pieces, 2, 1).reshape(p * dim, k), (order,))
    return np.moveaxis(rows.reshape(p, dim, order), 1, 2)


def _restricted(pieces, lo, hi):
    """Bézier pieces (P, k, C) restricted to their local [lo, hi] (``bezier.split_weights``),
    rows spanning the whole piece taken as they are (the common case: a cubic per source
    piece; ``pieces`` itself when no row needs a restriction)."""
    part = (lo > 0.0) | (hi < 1.0)
    if not np.any(part):
        return pieces
    out = pieces.copy()
    mats = bezier.split_weights(lo[part], hi[part], pieces.shape[1])
    out[part] = mats @ pieces[part]
    return out


def _group_max(values, owner, count):
    out = np.full(count, -np.inf)
    np.maximum.at(out, owner, values)
    return out


def _argmax_per_group(values, owner, count):
    """Row index of the largest value per group (-1 for empty groups)."""
    order = np.lexsort((values, owner))
    grouped = owner[order]
    last = np.flatnonzero(np.r_[grouped[1:] != grouped[:-1], True])
    out = np.full(count, -1)
    out[grouped[last]] = order[last]
    return out


def proven_max(F, W, owner, box, count, limit, rtol=0.1, floor=0.0):
    """Branch and bound for max F / W per cubic (squared distances), on the engine of
    ``core.solve`` (``branch_and_bound`` over a ``BoxBatch`` of the pairs' rows).

    Returns (upper, best, at), each (count,): ``upper`` a guaranteed bound of the
    maximum, ``best`` a value taken (at global parameter ``at``). A cubic is finished
    when ``best > limit`` (it fails the tolerance ``limit``; refinement stops there) or
    when ``upper <= max(floor, min((1 + rtol) best, limit))``: tight to ``rtol`` or just
    proven below ``limit``. Rows whose hull lies below that threshold are retired, the
    others halved (de Casteljau at 1/2)."""
    best = np.full(count, -np.inf)
    at = np.full(count, np.nan)
    retired = np.full(count, -np.inf)  # largest hull among rows dropped so far

    def assess(batch, _fresh, depth):
        F, W = batch.arrays
        (owner,) = batch.carried
        lo, hi = batch.box[:, 0, 0], batch.box[:, 0, 1]
        ratio = F if W is None else F / W
        k = ratio.shape[1]
        hull = ratio.max(axis=1)
        # values taken: both ends, and the point under the largest coefficient
        node = np.argmax(ratio, axis=1) / (k - 1)
        basis = bezier.bernstein(k, node)        # one product, not k de Casteljau levels
        value = (basis[:, None] @ F[..., None])[:, 0, 0]
        if W is not None:
            value = value / (basis[:, None] @ W[..., None])[:, 0, 0]
        cand = np.stack([ratio[:, 0], ratio[:, -1], value], axis=1)
        which = np.argmax(cand, axis=1)
        taken = cand[np.arange(len(cand)), which]
        where = lo + np.array([0.0, 1.0, 0.0])[which] * (hi - lo)
        where = np.where(which == 2, lo + node * (hi - lo), where)
        row = _argmax_per_group(taken, owner, count)
        has = row >= 0
        better = has & (taken[np.maximum(row, 0)] > best)
        best[better] = taken[row[better]]
        at[better] = where[row[better]]
        threshold = np.maximum(floor, np.minimum((1.0 + rtol) * best, limit))
        failed = best > limit
        alive = ~failed[owner] & (hull > threshold[owner])
        done_rows = ~alive
        if np.any(done_rows):
            retired[:] = np.maximum(retired, _group_max(hull[done_rows], owner[done_rows],
                                                        count))
        if not np.any(alive):
            return None
        if depth == _MAX_DEPTH or 2 * int(alive.sum()) > _MAX_ROWS:
            retired[:] = np.maximum(retired, _group_max(hull[alive], owner[alive], count))
            return None
        return alive, None

    branch_and_bound(BoxBatch([F, W], box[:, None, :], [owner]), assess)
    return np.maximum(retired, best), best, at
