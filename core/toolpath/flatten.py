"""Curves to polylines within a chord tolerance, proven by the convex hull: a Bézier piece
whose control points all lie within ``tol`` of the chord between its ends lies within
``tol`` of that chord (rational pieces with positive weights too: the curve stays in the
hull of its Cartesian control points). Pieces are halved (de Casteljau, batched) until
every piece is that flat; the polyline's vertices are points of the curve (the flat
pieces' first control points: a Bézier piece interpolates its ends, and the last end).

``flatten_isocurves`` does this for all the passes of one surface in one batch, straight
from the surface's running Bézier net (no Spline per pass: the passes of a model number in
the thousands, and per-curve knot insertion cost more than the halving)."""
import numpy as np

from ..spline import bezier
from .spacing import RunningNet

_MAX_DEPTH = 40


def _chord_distance(points):
    """Largest distance of each piece's control points (M, k, 3) to its end chord."""
    a, b = points[:, :1], points[:, -1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(-1), 1e-300)
    t = np.clip(((points - a) * ab).sum(-1) / L2, 0.0, 1.0)
    return np.linalg.norm(points - a - t[..., None] * ab, axis=-1).max(axis=1)


def _polylines(pieces, lo, hi, owner, count, rational, tol):
    """Halve the homogeneous Bézier pieces (M, k, D) on [lo, hi] of curves ``owner``
    (pieces of a curve consecutive and in order) until each is within ``tol`` of its
    chord: per curve (0 .. count-1) its polyline and parameters."""
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"chord tolerance must be positive, got {tol}")
    last = np.r_[np.flatnonzero(np.diff(owner)), len(owner) - 1]
    ends, end_t = pieces[last, -1], hi[last]
    done_owner, done_lo, done_first = [], [], []
    for _ in range(_MAX_DEPTH):
        cart = pieces[..., :-1] / pieces[..., -1:] if rational else pieces
        flat = _chord_distance(cart) <= tol
        done_owner.append(owner[flat])
        done_lo.append(lo[flat])
        done_first.append(pieces[flat, 0])
        if flat.all():
            break
        pieces, lo, hi, owner = pieces[~flat], lo[~flat], hi[~flat], owner[~flat]
        M, k, D = pieces.shape
        left, right = bezier.subdivide(pieces.transpose(0, 2, 1).reshape(M * D, k), 0.5)
        left = left.reshape(M, D, k).transpose(0, 2, 1)
        right = right.reshape(M, D, k).transpose(0, 2, 1)
        mid = 0.5 * (lo + hi)
        pieces = np.concatenate([left, right])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        owner = np.concatenate([owner, owner])
    else:
        raise ValueError(f"chord tolerance {tol:g} not reached in {_MAX_DEPTH} halvings")
    owner, starts = np.concatenate(done_owner), np.concatenate(done_lo)
    points = np.concatenate(done_first)
    order = np.lexsort((starts, owner))
    owner, starts, points = owner[order], starts[order], points[order]
    if rational:
        points, ends = points[:, :-1] / points[:, -1:], ends[:, :-1] / ends[:, -1:]
    bounds = np.searchsorted(owner, np.arange(count + 1))
    return [(np.concatenate([points[s:e], ends[i:i + 1]]), np.r_[starts[s:e], end_t[i]])
            for i, (s, e) in enumerate(zip(bounds[:-1], bounds[1:]))]


def flatten(curve, tol):
    """Polyline (n, dim) of a curve Spline within ``tol`` (chord error), and its
    parameters (n,)."""
    pieces, (breaks,) = curve.bezier_pieces()
    breaks = breaks.astype(float)
    return _polylines(pieces, breaks[:-1], breaks[1:], np.zeros(len(pieces), int), 1,
                      curve.rational, tol)[0]


def flatten_isocurves(net, fixed, t0, t1, tol):
    """``flatten`` of many sub-isocurves of one surface at once, from its running Bézier
    net (``spacing.RunningNet``): curve i is S(·, fixed[i]) on [t0[i], t1[i]] of the
    running parameter (t0 < t1). Each running piece a span meets is restricted to it
    exactly (blossoms, ``spacing.restrict``) and all pieces are halved in one batch.
    Returns a list of (polyline, parameters), one per curve."""
    fixed, t0, t1 = (np.asarray(x, float).ravel() for x in (fixed, t0, t1))
    if not len(fixed):
        return []
    breaks = net.breaks
    P = len(breaks) - 1
    first = np.clip(np.searchsorted(breaks, t0, side="right") - 1, 0, P - 1)
    last = np.maximum(np.clip(np.searchsorted(breaks, t1, side="left") - 1, 0, P - 1), first)
    count = last - first + 1
    owner = np.repeat(np.arange(len(fixed)), count)
    piece = first[owner] + np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
    left, right = breaks[piece], breaks[piece + 1]
    lo, hi = np.maximum(left, t0[owner]), np.minimum(right, t1[owner])
    # local ends of the restriction; exactly 0 and 1 where the span covers the piece
    a = np.where(lo > left, (lo - left) / (right - left), 0.0)
    b = np.where(hi < right, (hi - left) / (right - left), 1.0)
    pieces = net.isocurve_pieces(fixed[owner], piece, a, b)
    return _polylines(pieces, lo, hi, owner, len(fixed), net.rational, tol)


def flatten_passes(surface, isocurves, tol):
    """``flatten_isocurves`` of every sub-isocurve of ``isocurves`` (an
    ``AdaptiveIsocurves`` of the source) on ``surface`` (the offset the tool centre rides,
    in the source's parameters), from one running net: a list of (polyline, parameters),
    one per sub-isocurve, in their order."""
    net = RunningNet(surface, 0 if isocurves.direction == "u" else 1, fixed_bezier=False)
    return flatten_isocurves(net, isocurves.fixed, isocurves.t0, isocurves.t1, tol)
