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


def pairs(source, t0, t1):
    """The (cubic, source piece) overlaps of the cubics on [t0, t1]: ``owner`` (P,) the
    cubic, ``piece`` (P,) the source piece, ``lo``, ``hi`` (P,) the global interval, and
    the same interval local to the source piece (``u0``, ``u1``) and to the cubic
    (``v0``, ``v1``)."""
    first = source.piece_of(t0, "right")
    last = np.maximum(source.piece_of(t1, "left"), first)
    counts = last - first + 1
    owner = np.repeat(np.arange(len(t0)), counts)
    offsets = np.cumsum(counts) - counts
    piece = first[owner] + np.arange(owner.size) - offsets[owner]
    lo = np.maximum(t0[owner], source.breaks[piece])
    hi = np.minimum(t1[owner], source.breaks[piece + 1])
    span = source.breaks[piece + 1] - source.breaks[piece]
    u0 = np.clip((lo - source.breaks[piece]) / span, 0.0, 1.0)
    u1 = np.clip((hi - source.breaks[piece]) / span, 0.0, 1.0)
    h = (t1 - t0)[owner]
    v0 = np.clip((lo - t0[owner]) / h, 0.0, 1.0)
    v1 = np.clip((hi - t0[owner]) / h, 0.0, 1.0)
    return owner, piece, lo, hi, u0, u1, v0, v1


def error_model(source, t0, t1, cubics, per_pair=False):
    """Scalar Bézier batches (F, W, owner, box) with F / W = ‖δ‖² on each pair;
    ``cubics`` (G, k, dim) are the approximants as functions of v (any order k: the
    cubics composed with a reparametrisation, ``hermite.composed``), or with
    ``per_pair`` (P, k, dim) the approximant of each pair of ``pairs`` as a function of
    the pair's own local parameter (``hermite.pair_approximants``).

    F: (P, K) coefficients of ‖N − w B‖²; W: (P, K) those of w² (None when the curve
    is polynomial: W = 1)."""
    owner, piece, lo, hi, u0, u1, v0, v1 = pairs(source, t0, t1)
    hom = _restricted(source.pieces[piece], u0, u1)                  # (P, n, C)
    cub = cubics if per_pair else _restricted(cubics[owner], v0, v1)  # (P, k_app, dim)
    k_app = cubics.shape[1]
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
    return sq, W, owner, np.stack([lo, hi], axis=1)


def _raised(pieces, order):
    """Vector Bézier pieces (P, k, dim) raised to ``order`` (eq. 2.9)."""
    if pieces.shape[1] == order:
        return pieces
    p, k, dim = pieces.shape
    rows = bezier.elevate_to(np.moveaxis(pieces, 2, 1).reshape(p * dim, k), (order,))
    return np.moveaxis(rows.reshape(p, dim, order), 1, 2)


def _restricted(pieces, lo, hi):
    """Bézier pieces (P, k, C) restricted to their local [lo, hi] (``bezier.split_weights``),
    rows spanning the whole piece copied as they are (the common case: a cubic per
    source piece)."""
    out = pieces.copy()
    part = (lo > 0.0) | (hi < 1.0)
    if np.any(part):
        mats = bezier.split_weights(lo[part], hi[part], pieces.shape[1])
        out[part] = np.einsum("prj,pjc->prc", mats, pieces[part])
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
        value = np.einsum("pk,pk->p", basis, F)
        if W is not None:
            value = value / np.einsum("pk,pk->p", basis, W)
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
