"""The curve being approximated, as ordered Bézier pieces (the preprocessing of sec. 6.1:
"NURBs curves will be preprocessed and converted to an ordered set of rational Bézier
curves of the same order").

Shapes: ``pieces`` (S, n, C): S Bézier pieces of order n, C = dim + 1 homogeneous
columns when rational (weight last, premultiplied), C = dim otherwise; ``breaks`` (S + 1,)
the global parameters of the piece ends. Parameters named ``t`` are global, ``u`` local
to a source piece, ``v`` local to a cubic piece.
"""
from functools import lru_cache

import numpy as np

from ..spline import bezier
from ..spline import Spline


class Source:
    """Bézier pieces of a curve with their global breaks and C¹ chains.

    ``chains`` (G, 2): global parameter intervals the cubics may not cross (between
    corners). ``soft_breaks``: when True (polylines) splits are kept off the interior
    breaks, where the tangent jumps."""

    def __init__(self, pieces, breaks, rational, chains, soft_breaks=False):
        self.pieces = pieces
        self.breaks = np.asarray(breaks, dtype=float)
        self.rational = bool(rational)
        self.chains = np.asarray(chains, dtype=float).reshape(-1, 2)
        self.soft_breaks = soft_breaks

    @property
    def order(self):
        return self.pieces.shape[1]

    @property
    def dim(self):
        return self.pieces.shape[2] - (1 if self.rational else 0)

    def piece_of(self, t, side):
        """Index of the piece holding each t (``side`` "right": [s_i, s_i+1), the piece
        after a break; "left": (s_i, s_i+1], the piece before it)."""
        idx = np.searchsorted(self.breaks, t, side=side) - 1
        return np.clip(idx, 0, len(self.pieces) - 1)

    def local(self, t, idx):
        lo, hi = self.breaks[idx], self.breaks[idx + 1]
        return np.clip((t - lo) / (hi - lo), 0.0, 1.0), hi - lo

    def evaluate(self, t, side="right", derivative=False):
        """Cartesian points (M, dim) at global parameters t (M,), with the derivative
        d/dt (M, dim) from ``side`` when asked (quotient rule on the homogeneous form)."""
        t = np.asarray(t, dtype=float)
        idx = self.piece_of(t, side)
        u, length = self.local(t, idx)
        rows = self.pieces[idx]                            # (M, n, C)
        n = rows.shape[1]
        # the Bernstein basis at u (positive terms, O(n eps) relative error per value as
        # for de Casteljau) in one product, not n - 1 de Casteljau levels
        val = np.einsum("mn,mnc->mc", bezier.bernstein(n, u), rows)
        if derivative:
            if n == 1:
                der = np.zeros_like(val)
            else:
                der = np.einsum("mn,mnc->mc", bezier.bernstein(n - 1, u),
                                np.diff(rows, axis=1)) * ((n - 1) / length[:, None])
        if not self.rational:
            return (val, der) if derivative else val
        w = val[:, -1:]
        point = val[:, :-1] / w
        if not derivative:
            return point
        return point, (der[:, :-1] - point * der[:, -1:]) / w


def check_tolerance(tol):
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tol must be a positive number, got {tol!r}") from None
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be positive and finite, got {tol}")
    return tol


def _directions_differ(left, right, angle=1e-7):
    """Joins whose one-sided tangents (M, dim) differ in direction, or vanish."""
    nl = np.linalg.norm(left, axis=1)
    nr = np.linalg.norm(right, axis=1)
    scale = np.maximum(nl, nr)
    zero = (nl <= 1e-12 * scale) | (nr <= 1e-12 * scale) | (scale == 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("md,md->m", left, right) / (nl * nr)
    return zero | ~(cos >= np.cos(angle))


def from_spline(curve):
    """The ``Source`` of a curve Spline (one parameter, any order, knots, weights); its
    chains end at the knots where the tangent direction jumps (C⁰ knots stay corners).
    Raises ValueError for anything that is not a regular, finite curve."""
    if not isinstance(curve, Spline):
        raise ValueError(f"curve must be a core.Spline, got {type(curve).__name__}")
    if curve.nvar != 1:
        raise ValueError(f"curve must have one parameter, got {curve.nvar}")
    if not np.all(np.isfinite(curve.coefs)):
        raise ValueError("curve has non-finite (NaN or infinite) coefficients")
    if curve.rational and np.any(curve.coefs[:, -1] <= 0):
        raise ValueError("curve: weights must be positive")
    if curve.orders[0] < 2:
        raise ValueError("curve must have order >= 2 (an order-1 curve is a point)")
    points = curve.cartesian_coefs()
    if not np.any(np.ptp(points, axis=0) > 0):
        raise ValueError("curve is degenerate: all its control points coincide")
    if not curve.rational and curve.orders[0] <= 4:   # the exact route returns these
        pieces, (breaks,) = curve.bezier_pieces()
    else:
        pieces, breaks = bezier_pieces(curve.knots[0], curve.coefs, curve.orders[0])
    src = Source(pieces, breaks, curve.rational, [breaks[[0, -1]]])
    inner = np.asarray(breaks[1:-1])
    if inner.size:
        left, right = _end_directions(pieces, breaks, curve.rational)
        cuts = inner[_directions_differ(left, right)]
        edges = np.concatenate([[breaks[0]], cuts, [breaks[-1]]])
        src.chains = np.stack([edges[:-1], edges[1:]], axis=1)
    return src


def bezier_pieces(knots, coefs, order):
    """Bézier pieces (S, order, C) and breaks (S + 1,) of a curve on ``knots``: the
    coefficient r of the span [a, b] is the blossom at (a^(order − 1 − r), b^r), by de
    Boor's algorithm (convex combinations for arguments in the span), vectorised over
    every span and every r at once: what ``Spline.bezier_pieces`` gives by knot insertion
    (to a few units of rounding), in a fraction of the time."""
    p = order - 1
    n = len(knots) - order
    values = np.unique(knots)
    breaks = values[(values >= knots[p]) & (values <= knots[n])]
    mu = np.searchsorted(knots, breaks[:-1], side="right") - 1          # (S,) span index
    d = coefs[mu[:, None] - p + np.arange(order)][:, None]               # (S, 1, order, C)
    if p == 0:
        return d[:, :, 0], breaks
    level, j, first_arg = _de_boor_table(order)
    lo = knots[mu[:, None] - p + j]                                      # (S, T)
    hi = knots[mu[:, None] + 1 + j - level]
    x = np.where(first_arg, breaks[:-1, None, None], breaks[1:, None, None])  # (S, order, T)
    alpha = ((x - lo[:, None]) / (hi - lo)[:, None])[..., None]
    start = 0
    for m in range(p, 0, -1):   # level p + 1 − m: m new values from m + 1 old ones
        w = alpha[:, :, start:start + m]
        d = d[:, :, :-1] + w * (d[:, :, 1:] - d[:, :, :-1])
        start += m
    return d[:, :, 0], breaks


@lru_cache(maxsize=32)
def _de_boor_table(order):
    """Level l and index j (T,) of every de Boor step, levels in turn (j = l .. p), and
    whether (order, T) Bézier coefficient r takes the span's start a as its argument at
    that level (its first p − r arguments are a, the rest b)."""
    p = order - 1
    level = np.concatenate([np.full(p - l + 1, l) for l in range(1, p + 1)])
    j = np.concatenate([np.arange(l, p + 1) for l in range(1, p + 1)])
    first_arg = level[None, :] <= p - np.arange(order)[:, None]
    return level, j, first_arg


def _end_directions(pieces, breaks, rational):
    """One-sided derivatives d/dt (S − 1, dim) at each interior break, from the pieces'
    end coefficients: (order − 1) times the difference of the two end coefficients over
    the span length; for N / w, (N' − C w') / w."""
    h = np.diff(breaks)[:, None]
    scale = pieces.shape[1] - 1
    left = (pieces[:-1, -1] - pieces[:-1, -2]) * (scale / h[:-1])
    right = (pieces[1:, 1] - pieces[1:, 0]) * (scale / h[1:])
    if not rational:
        return left, right
    at_left, at_right = pieces[:-1, -1], pieces[1:, 0]
    point_left = at_left[:, :-1] / at_left[:, -1:]
    point_right = at_right[:, :-1] / at_right[:, -1:]
    return ((left[:, :-1] - point_left * left[:, -1:]) / at_left[:, -1:],
            (right[:, :-1] - point_right * right[:, -1:]) / at_right[:, -1:])


def from_polyline(points):
    """The ``Source`` of a polyline (m, dim), chord-length parametrised (order 2); one
    chain, soft breaks at the vertices. Repeated consecutive points are dropped."""
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("points must be an (m, dim) array of numbers") from None
    if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] < 1:
        raise ValueError(f"points must have shape (m >= 2, dim), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points have non-finite (NaN or infinite) values")
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], step > 0])
    pts = pts[keep]
    if len(pts) < 2:
        raise ValueError("points are degenerate: all of them coincide")
    breaks = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    pieces = np.stack([pts[:-1], pts[1:]], axis=1)
    return Source(pieces, breaks, False, [breaks[[0, -1]]], soft_breaks=True)
