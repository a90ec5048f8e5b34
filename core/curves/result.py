"""The result of a cubic approximation: ordered cubic Bézier pieces and their proven bound.

Shapes: ``pieces`` (n, 4, dim), in order along the curve, piece i starting where piece
i - 1 ends; ``breaks`` (n + 1,) the source parameters of the piece ends; ``knots``
(n + 1,) parameters under which the pieces join C¹ wherever ``corners`` is False (the
G¹ pieces, with their own tangent speeds, made C¹ by the lengths of their parameter
intervals); ``speeds`` (n, 2) the end tangent speeds relative to the source's.
"""
import numpy as np

from ..spline import Spline


class CubicApproximation:
    """Sequence of cubic Bézier pieces, each (4, dim); ``np.asarray`` gives (n, 4, dim).

    ``bound``: proven maximum distance between the pieces and the source, both ways
    (the maximum parametric distance, plus the rounding allowance), ≤ ``tolerance``."""

    def __init__(self, pieces, breaks, knots, corners, speeds, bound, tolerance):
        self.pieces = np.asarray(pieces, dtype=float)
        self.breaks = np.asarray(breaks, dtype=float)
        self.knots = np.asarray(knots, dtype=float)
        self.corners = np.asarray(corners, dtype=bool)
        self.speeds = np.asarray(speeds, dtype=float)
        self.bound = float(bound)
        self.tolerance = float(tolerance)

    def __len__(self):
        return len(self.pieces)

    def __getitem__(self, index):
        return self.pieces[index]

    def __iter__(self):
        return iter(self.pieces)

    def __array__(self, dtype=None, copy=None):
        return self.pieces if dtype is None else self.pieces.astype(dtype)

    @property
    def dim(self):
        return self.pieces.shape[2]

    def spline(self):
        """The pieces as one cubic ``core.Spline`` on ``knots`` (breaks of multiplicity 3,
        the control points shared at the joins)."""
        return Spline.from_bezier_pieces(self.pieces, [self.knots])

    def __repr__(self):
        return (f"<CubicApproximation {len(self)} cubics dim={self.dim} "
                f"bound={self.bound:.3g} <= tol={self.tolerance:.3g}>")


def c1_knots(pieces, breaks, corners):
    """Parameter values (n + 1,) under which G¹ joins become C¹: at a smooth join the
    interval lengths h_i, h_i+1 satisfy |B_i'(1)| / h_i = |B_i+1'(0)| / h_i+1; each run
    between corners is scaled to span its source parameters. Vanishing end tangents count
    as corners (no speed to match)."""
    n = len(pieces)
    src_len = np.diff(breaks)
    if n == 1:
        return breaks.copy()
    out_speed = np.linalg.norm(pieces[:-1, 3] - pieces[:-1, 2], axis=1)
    in_speed = np.linalg.norm(pieces[1:, 1] - pieces[1:, 0], axis=1)
    smooth = ~corners & (out_speed > 0) & (in_speed > 0)
    log_ratio = np.zeros(n)
    log_ratio[1:] = np.where(smooth, np.log(np.where(smooth, in_speed, 1.0))
                             - np.log(np.where(smooth, out_speed, 1.0)), 0.0)
    run = np.concatenate([[0], np.cumsum(~smooth)])          # run index of each piece
    csum = np.cumsum(log_ratio)
    first = np.flatnonzero(np.r_[True, run[1:] != run[:-1]])
    rel = np.exp(csum - csum[first][run])                    # h_i / h_first in its run
    runs = run[-1] + 1
    want = np.bincount(run, weights=src_len, minlength=runs)
    have = np.bincount(run, weights=rel, minlength=runs)
    h = rel * (want / have)[run]
    return np.concatenate([[breaks[0]], breaks[0] + np.cumsum(h)])
