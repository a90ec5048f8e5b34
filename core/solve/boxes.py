"""Bézier boxes and the branch-and-bound engine (thesis 2.2: subdivision pruned by the
convex hull, Alg. 2.1 / 2.2) that ``bounds`` / ``extrema``, the property ranges
(``core.analysis``) and the offset error bound (``core.offset``) share.

A :class:`BoxBatch` holds rows of Bézier coefficient arrays that share their first axis
(one row per box: scalar ``(N, k_0[, k_1])`` or with components ``(N, k_0[, k_1], C)``),
each row's parameter box ``box`` ``(N, nvar, 2)`` ([lo, hi] per parameter) and arrays
carried along unchanged by halving (e.g. a knot-span index). On a box, a function lies in
the hull of its coefficients (of the coefficient ratios when rational): each client maps
that hull to its own per-box bound, takes attained values at the box corners
(``corners``: exact values of the function there), prunes boxes its bound settles and
halves the rest (``halve``: de Casteljau at the middle, ``core.spline.bezier.split_half``,
along every parameter or along one chosen per box).

:func:`branch_and_bound` is the loop: each round a client's ``assess(batch, fresh, r)``
returns the rows to halve and along which axis, or None when its stop rule is met.
Corner order (``corners``, ``corner_params``): corner index c has bit (nvar - 1 - a) set
where parameter a is at its upper end ((u0, v0), (u0, v1), (u1, v0), (u1, v1) for
surfaces), the order of ``core.spline.bezier.corners``.
"""
import numpy as np

from .. import budget
from ..spline.bezier import split_half


class BoxBatch:
    """Rows of Bézier coefficient arrays over parameter boxes (see the module docstring).

    ``arrays``: list of arrays with N rows (an entry may be None: carried as None);
    ``box``: (N, nvar, 2); ``carried``: list of (N, ...) arrays kept with their rows (e.g.
    an owner index when the rows belong to many problems solved at once);
    ``row_exact``: halving rounds every row on its own, independently of the other rows
    (``split_half(row_exact=True)``), so each problem of a batch gets the answer, bit for
    bit, of its lone run."""

    __slots__ = ("arrays", "box", "carried", "row_exact")

    def __init__(self, arrays, box, carried=(), row_exact=False):
        self.arrays = list(arrays)
        self.box = box
        self.carried = list(carried)
        self.row_exact = row_exact

    def __len__(self):
        return self.box.shape[0]

    @property
    def nvar(self):
        return self.box.shape[1]

    def take(self, rows):
        """The sub-batch of ``rows`` (boolean mask or indices)."""
        return BoxBatch([None if a is None else a[rows] for a in self.arrays],
                        self.box[rows], [c[rows] for c in self.carried], self.row_exact)

    @staticmethod
    def concatenate(batches):
        """One batch of the rows of ``batches``, in order."""
        first = batches[0]
        arrays = [None if first.arrays[i] is None
                  else np.concatenate([b.arrays[i] for b in batches])
                  for i in range(len(first.arrays))]
        carried = [np.concatenate([b.carried[i] for b in batches])
                   for i in range(len(first.carried))]
        return BoxBatch(arrays, np.concatenate([b.box for b in batches]), carried,
                        first.row_exact)

    def _halves(self, axis):
        """The rows halved along parameter ``axis``: the left halves, then the right, as
        lists of parts (arrays, boxes, carried) to concatenate."""
        halves = [(None, None) if a is None else split_half(a, axis, self.row_exact)
                  for a in self.arrays]
        mid = 0.5 * (self.box[:, axis, 0] + self.box[:, axis, 1])
        left_box, right_box = self.box.copy(), self.box.copy()
        left_box[:, axis, 1] = mid
        right_box[:, axis, 0] = mid
        return ([list(h) for h in halves], [left_box, right_box],
                [[c, c] for c in self.carried])

    @staticmethod
    def _joined(parts, row_exact):
        """One batch from a list of ``_halves`` results (one concatenation per array)."""
        arrays = [None if parts[0][0][i][0] is None
                  else np.concatenate([a for p in parts for a in p[0][i]])
                  for i in range(len(parts[0][0]))]
        box = np.concatenate([b for p in parts for b in p[1]])
        carried = [np.concatenate([c for p in parts for c in p[2][i]])
                   for i in range(len(parts[0][2]))]
        return BoxBatch(arrays, box, carried, row_exact)

    def halve(self, axes=None, rows=None):
        """The children of every row (of ``rows`` when given, a mask: the same as
        ``take(rows).halve(axes)``): halved along every parameter in turn (``axes`` None:
        2^nvar children per row, grouped by the halving of the last axis) or along
        ``axes[i]`` for row i (children grouped by axis, then left before right)."""
        if rows is not None and axes is not None:
            return self.take(rows).halve(axes)
        if axes is None:   # the hot path of the solvers: no intermediate batches
            arrays, box, carried = self.arrays, self.box, self.carried
            if rows is not None:
                arrays = [None if a is None else a[rows] for a in arrays]
                box = box[rows]
                carried = [c[rows] for c in carried]
            for axis in range(self.nvar):
                arrays = [None if a is None
                          else np.concatenate(split_half(a, axis, self.row_exact))
                          for a in arrays]
                n = len(box)
                mid = 0.5 * (box[:, axis, 0] + box[:, axis, 1])
                box = np.concatenate([box, box])
                box[:n, axis, 1] = mid
                box[n:, axis, 0] = mid
                carried = [np.concatenate([c, c]) for c in carried]
            return BoxBatch(arrays, box, carried, self.row_exact)
        return BoxBatch._joined([self.take(axes == axis)._halves(axis)
                                 for axis in range(self.nvar) if np.any(axes == axis)],
                                self.row_exact)

    def corners(self, i, rows=slice(None)):
        """Coefficients of ``arrays[i]`` at the box corners, i.e. the function's exact
        values there: (N, 2^nvar[, C])."""
        return corner_coefficients(self.arrays[i][rows], self.box.shape[1])

    def corner_params(self, row, corner):
        """Parameters (tuple of nvar floats) of corner ``corner`` of box ``row``."""
        bits = [(int(corner) >> (self.nvar - 1 - a)) & 1 for a in range(self.nvar)]
        return tuple(float(self.box[int(row), a, b]) for a, b in enumerate(bits))

    def sides(self):
        """Box side lengths (N, nvar)."""
        return self.box[:, :, 1] - self.box[:, :, 0]


def corner_coefficients(a, nvar):
    """Coefficients of a batch ``a`` (N, k_0, ..., k_{nvar-1}[, C]) of Bézier rows (or of
    any array computed coefficient-wise from one) at the box corners: (N, 2^nvar[, C])."""
    if nvar == 1:
        return a[:, [0, -1]]
    if nvar == 2:
        return a[:, [0, 0, -1, -1], [0, -1, 0, -1]]
    for axis in range(nvar):
        a = np.take(a, [0, -1], axis=1 + axis)
    return a.reshape((a.shape[0], 2 ** nvar) + a.shape[1 + nvar:])


def branch_and_bound(batch, assess, keep_settled=False):
    """Run the branch and bound on ``batch``; returns the final batch.

    Round r = 0, 1, ... calls ``assess(batch, fresh, r)``: ``fresh`` is the index of the
    first row not assessed before (0 unless ``keep_settled``). It returns None to stop
    (its stop rule: nothing left to decide, a depth or work budget spent: every client
    stops by a round limit), or ``(split, axes)``: the rows to halve (boolean mask) and
    their halving axes (None: every parameter; else an array with one axis per selected
    row). Without ``keep_settled`` the rows not split leave the batch (the client has
    recorded what they settle); with it they stay, first, and the children follow."""
    fresh, round_ = 0, 0
    while True:
        budget.tick("a branch and bound search")
        decision = assess(batch, fresh, round_)
        if decision is None:
            return batch
        split, axes = decision
        children = batch.halve(axes, rows=split)
        if keep_settled:
            kept = batch.take(~split)
            fresh = len(kept)
            batch = BoxBatch.concatenate([kept, children])
        else:
            batch = children
        round_ += 1
