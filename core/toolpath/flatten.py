"""Curves to polylines within a chord tolerance, proven by the convex hull: a Bézier piece
whose control points all lie within ``tol`` of the chord between its ends lies within
``tol`` of that chord (rational pieces with positive weights too: the curve stays in the
hull of its Cartesian control points). Pieces are halved (de Casteljau, batched) until
every piece is that flat; the polyline's vertices are points of the curve."""
import numpy as np

from ..spline import bezier

_MAX_DEPTH = 40


def _chord_distance(points):
    """Largest distance of each piece's control points (M, k, 3) to its end chord."""
    a, b = points[:, :1], points[:, -1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(-1), 1e-300)
    t = np.clip(((points - a) * ab).sum(-1) / L2, 0.0, 1.0)
    return np.linalg.norm(points - a - t[..., None] * ab, axis=-1).max(axis=1)


def flatten(curve, tol):
    """Polyline (n, dim) of a curve Spline within ``tol`` (chord error), and its
    parameters (n,)."""
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"chord tolerance must be positive, got {tol}")
    pieces, (breaks,) = curve.bezier_pieces()
    lo, hi = breaks[:-1].astype(float), breaks[1:].astype(float)
    rational = curve.rational
    done_lo, done_hi = [], []
    for _ in range(_MAX_DEPTH):
        cart = pieces[..., :-1] / pieces[..., -1:] if rational else pieces
        flat = _chord_distance(cart) <= tol
        done_lo.append(lo[flat])
        done_hi.append(hi[flat])
        if flat.all():
            break
        pieces, lo, hi = pieces[~flat], lo[~flat], hi[~flat]
        M, k, D = pieces.shape
        left, right = bezier.subdivide(pieces.transpose(0, 2, 1).reshape(M * D, k), 0.5)
        left = left.reshape(M, D, k).transpose(0, 2, 1)
        right = right.reshape(M, D, k).transpose(0, 2, 1)
        mid = 0.5 * (lo + hi)
        pieces = np.concatenate([left, right])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
    else:
        raise ValueError(f"chord tolerance {tol:g} not reached in {_MAX_DEPTH} halvings")
    starts = np.sort(np.concatenate(done_lo))
    t = np.r_[starts, breaks[-1]]
    return curve(t), t
