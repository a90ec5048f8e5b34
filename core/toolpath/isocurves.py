"""Adaptive isocurves with a guaranteed iso-distance (thesis 5.2.1, Alg. 5.1, Def. 5.3/5.4).

``adaptive_isocurves(S, delta)`` starts from the two boundary isocurves of the running
direction and, for every adjacent pair (Def. 5.3), forms the squared iso-distance Δ² of
eq. 5.1 exactly (``core.toolpath.spacing``). Where Δ² ≤ δ² is proven (the coefficient
hull, halved until it proves it) the pair is done; where Δ > δ everywhere a middle
sub-isocurve is inserted over the pair's common span and both new pairs recurse; elsewhere
the pair is split at the zeros of Δ² − δ² (``core.solve.row_zeros``: all pairs of a
level in one batched subdivision and Newton loop, the engine of Alg. 2.2) and each part is one or the other. All pairs of one recursion level
are processed in one numpy pass.

The certificate: every final pair's Δ² is bounded from its Bernstein coefficients, so
``max_spacing`` (the largest such bound, square-rooted) is a proof, not a sample, that
adjacent passes are never farther apart than it, and it is ≤ δ. Splits use
δ_s = δ (1 − 1e-7) so that the parts between the zeros sit strictly below δ.

Closed surfaces (both boundary isocurves the same curve, e.g. a body of revolution
seamed along the running direction) start one level down, from the pairs (s0, s_mid) and
(s_mid, s1), and report the seam once. Degenerate boundaries (poles) and C⁰ knots need no
special case: a pole is an isocurve of zero length, and the running pieces end at every
knot, so Δ² is only ever formed on polynomial pieces.
"""
from collections.abc import Sequence

import numpy as np

from .. import budget
from ..solve import row_zeros
from .spacing import RunningNet, evaluate_rows, hull, lengths, squared_spacing

_SPLIT_MARGIN = 1.0 - 1e-7
_MAX_LEVELS = 60
_MAX_CERTIFY = 40


class SubIsocurve:
    """One sub-isocurve S(t, fixed), t in ``span`` (running parameter, the surface's own
    parameter values). ``direction`` 'u' means the curve runs along u (fixed is a v)."""

    def __init__(self, surface, direction, fixed, span, length):
        self.surface = surface
        self.direction = direction
        self.fixed = float(fixed)
        self.span = (float(span[0]), float(span[1]))
        self.length = float(length)
        self._curve = None

    @property
    def curve(self):
        """The exact sub-isocurve as a Spline on exactly ``span`` (built on first use)."""
        if self._curve is None:
            fixed_axis = 1 if self.direction == "u" else 0
            c = self.surface.isocurve(fixed_axis, self.fixed)
            lo, hi = c.domain[0]
            t0, t1 = self.span
            if t0 > lo or t1 < hi:
                c = c.subdomain(0, max(t0, lo), min(t1, hi))
            self._curve = c
        return self._curve

    def __repr__(self):
        return (f"SubIsocurve({self.direction}: fixed={self.fixed:.6g}, "
                f"span=({self.span[0]:.6g}, {self.span[1]:.6g}), length={self.length:.4g})")


class AdaptiveIsocurves(Sequence):
    """The sub-isocurves of Alg. 5.1 (sorted by fixed value, then span) and their proof.

    ``max_spacing``: proven upper bound on the iso-distance between adjacent
    sub-isocurves anywhere (≤ ``delta``). ``pairs``: the final adjacent pairs as an array
    (M, 5) of (s_lo, s_hi, t0, t1, bound of Δ²), covering the whole domain: every
    (t, s) lies in some pair's [t0, t1] x [s_lo, s_hi]. ``closed``: the boundaries
    coincided (the seam is reported once). ``total_length``: sum of the lengths."""

    def __init__(self, curves, delta, direction, max_spacing, pairs, closed, levels):
        self._curves = curves
        self.delta = float(delta)
        self.direction = direction
        self.max_spacing = float(max_spacing)
        self.pairs = pairs
        self.closed = closed
        self.levels = levels

    def __len__(self):
        return len(self._curves)

    def __getitem__(self, i):
        return self._curves[i]

    @property
    def total_length(self):
        return float(sum(c.length for c in self._curves))

    def __repr__(self):
        return (f"AdaptiveIsocurves({len(self)} along {self.direction}, length "
                f"{self.total_length:.4g}, max spacing {self.max_spacing:.4g} <= "
                f"{self.delta:.4g})")


def _check(surface, delta, direction):
    if direction not in ("u", "v"):
        raise ValueError(f"direction must be 'u' or 'v', got {direction!r}")
    delta = float(delta)
    if not np.isfinite(delta) or delta <= 0:
        raise ValueError(f"delta must be a positive distance, got {delta}")
    return delta


class _Items:
    """Isocurve pairs over piece sub-intervals, as parallel arrays."""

    def __init__(self, s1, s2, piece, a, b):
        self.s1, self.s2 = np.asarray(s1, float), np.asarray(s2, float)
        self.piece = np.asarray(piece, int)
        self.a, self.b = np.asarray(a, float), np.asarray(b, float)

    def __len__(self):
        return len(self.s1)

    def take(self, mask):
        return _Items(self.s1[mask], self.s2[mask], self.piece[mask], self.a[mask],
                      self.b[mask])

    @staticmethod
    def join(parts):
        parts = [p for p in parts if len(p)]
        if not parts:
            return _Items([], [], [], [], [])
        return _Items(*(np.concatenate([getattr(p, n) for p in parts])
                        for n in ("s1", "s2", "piece", "a", "b")))


def _sub_intervals(items, owner, roots):
    """Cut each item at its roots (local parameters of the item): new items and, for
    each, the local midpoint in the parent's parameter and the parent's index."""
    n = len(items)
    counts = np.bincount(owner, minlength=n)
    # cut points per item: 0, roots..., 1 (ordered by owner, then t)
    inner = np.clip(roots, 0.0, 1.0)
    starts = np.concatenate([np.zeros(n), inner])
    ends_owner = np.concatenate([np.arange(n), owner])
    order = np.lexsort((starts, ends_owner))
    lo_t = starts[order]
    own = ends_owner[order]
    hi_t = np.empty_like(lo_t)
    hi_t[:-1] = lo_t[1:]
    last = np.r_[own[1:] != own[:-1], True]
    hi_t[last] = 1.0
    keep = hi_t > lo_t
    lo_t, hi_t, own = lo_t[keep], hi_t[keep], own[keep]
    width = items.b[own] - items.a[own]
    a = items.a[own] + width * lo_t
    b = np.where(hi_t == 1.0, items.b[own], items.a[own] + width * hi_t)
    sub = _Items(items.s1[own], items.s2[own], items.piece[own], a, b)
    del counts
    return sub, own, 0.5 * (lo_t + hi_t)


def _certify(net, items, d2):
    """Branch and bound on the hull of Δ² for items known to lie below δ_s² (between
    zeros): halve until the hull proves Δ² ≤ δ². Returns (proved items with bounds,
    items the hull could not settle)."""
    done, bounds = [], []
    for _ in range(_MAX_CERTIFY):
        if not len(items):
            break
        budget.tick("certifying the pass spacing")  # the items can double every round
        num, den = squared_spacing(net, items.s1, items.s2, items.piece, items.a, items.b)
        _, hi = hull(num, den)
        ok = hi <= d2
        done.append(items.take(ok))
        bounds.append(hi[ok])
        items = items.take(~ok)
        mid = 0.5 * (items.a + items.b)
        items = _Items.join([_Items(items.s1, items.s2, items.piece, items.a, mid),
                             _Items(items.s1, items.s2, items.piece, mid, items.b)])
    return _Items.join(done), (np.concatenate(bounds) if bounds else np.zeros(0)), items


def adaptive_isocurves(surface, delta, direction="u", tol=None):
    """Alg. 5.1: sub-isocurves of ``surface`` along ``direction`` ('u': curves S(u, v_k)
    running along u, each fixing v) such that adjacent ones (Def. 5.3) are never farther
    apart than ``delta`` (iso-distance, Def. 5.4), proven from the symbolic Δ².

    ``tol`` is the smallest fixed-parameter gap the recursion may create (default 1e-9 of
    the fixed domain); reaching it raises ValueError (a surface that cannot be covered,
    which a continuous spline never is). Returns :class:`AdaptiveIsocurves`."""
    delta = _check(surface, delta, direction)
    net = RunningNet(surface, 0 if direction == "u" else 1)
    s_lo, s_hi = net.fixed_domain
    min_gap = (s_hi - s_lo) * (1e-9 if tol is None else float(tol))
    d2 = delta * delta
    ds2 = d2 * _SPLIT_MARGIN ** 2
    P = len(net.breaks) - 1
    all_pieces = np.arange(P)
    zeros, ones = np.zeros(P), np.ones(P)

    curves = [(np.full(P, s_lo), all_pieces, zeros, ones)]
    num, den = squared_spacing(net, np.full(P, s_lo), np.full(P, s_hi), all_pieces, zeros, ones)
    closed = bool(hull(num, den)[1].max() <= (1e-12 * max(net.size, 1e-300)) ** 2)
    if closed:
        mid = np.full(P, 0.5 * (s_lo + s_hi))
        curves.append((mid, all_pieces, zeros, ones))
        pending = _Items(np.r_[np.full(P, s_lo), mid], np.r_[mid, np.full(P, s_hi)],
                         np.r_[all_pieces, all_pieces], np.r_[zeros, zeros], np.r_[ones, ones])
    else:
        curves.append((np.full(P, s_hi), all_pieces, zeros, ones))
        pending = _Items(np.full(P, s_lo), np.full(P, s_hi), all_pieces, zeros, ones)

    leaves, leaf_bounds = [], []
    levels = 0
    while len(pending):
        budget.tick("adaptive isocurves")
        levels += 1
        if levels > _MAX_LEVELS or np.any(pending.s2 - pending.s1 < min_gap):
            raise ValueError(f"delta {delta:g} cannot be reached above the parameter gap "
                             f"{min_gap:g} (tol)")
        num, den = squared_spacing(net, pending.s1, pending.s2, pending.piece,
                                   pending.a, pending.b)
        lo, hi = hull(num, den)
        ok = hi <= d2
        above = (lo > ds2) & ~ok
        mixed = ~(ok | above)
        leaves.append(pending.take(ok))
        leaf_bounds.append(hi[ok])
        split = [pending.take(above)]
        if mixed.any():
            m = pending.take(mixed)
            g = num[mixed] - ds2 * den[mixed]  # sign of Δ² - δ_s²
            # every row its own problem on [0, 1]; tol 0: a touch counts only within the
            # rounding noise (a cut there is harmless: both sides are classified below)
            z = row_zeros(g, tol=0.0)
            sub, parent, mid_t = _sub_intervals(m, z.owner, z.roots)
            over = evaluate_rows(g[parent], mid_t) > 0
            split.append(sub.take(over))
            proved, bounds, left = _certify(net, sub.take(~over), d2)
            leaves.append(proved)
            leaf_bounds.append(bounds)
            split.append(left)  # not provable below δ: cover it with a middle curve
        split = _Items.join(split)
        mids = 0.5 * (split.s1 + split.s2)
        curves.append((mids, split.piece, split.a, split.b))
        pending = _Items.join([_Items(split.s1, mids, split.piece, split.a, split.b),
                               _Items(mids, split.s2, split.piece, split.a, split.b)])

    leaves = _Items.join(leaves)
    bounds = np.concatenate(leaf_bounds)
    pairs = np.stack([leaves.s1, leaves.s2, net.global_t(leaves.piece, leaves.a),
                      net.global_t(leaves.piece, leaves.b), bounds], axis=1)
    result = _merge(net, direction, curves)
    max_spacing = float(np.sqrt(bounds.max())) if bounds.size else 0.0
    return AdaptiveIsocurves(result, delta, direction, max_spacing, pairs, closed, levels)


def _merge(net, direction, records):
    """Sub-isocurve records (fixed, piece, a, b) joined where they continue one another
    at the same fixed value (across knots, or at a tangential zero)."""
    fixed = np.concatenate([r[0] for r in records])
    piece = np.concatenate([r[1] for r in records]).astype(int)
    a = np.concatenate([r[2] for r in records])
    b = np.concatenate([r[3] for r in records])
    length = lengths(net, fixed, piece, a, b)
    t0, t1 = net.global_t(piece, a), net.global_t(piece, b)
    order = np.lexsort((t0, fixed))
    fixed, t0, t1, length = fixed[order], t0[order], t1[order], length[order]
    piece, a, b = piece[order], a[order], b[order]
    same = fixed[1:] == fixed[:-1]
    touches = ((piece[1:] == piece[:-1]) & (a[1:] == b[:-1])) | \
              ((piece[1:] == piece[:-1] + 1) & (b[:-1] == 1.0) & (a[1:] == 0.0))
    start = np.flatnonzero(np.r_[True, ~(same & touches)])
    end = np.r_[start[1:], len(fixed)] - 1
    total = np.add.reduceat(length, start)
    return [SubIsocurve(net.surface, direction, fixed[i], (t0[i], t1[j]), L)
            for i, j, L in zip(start, end, total)]


def uniform_isocurves(surface, delta, direction="u"):
    """The comparison of Fig. 5.1/5.2: the fewest equally spaced complete isocurves whose
    adjacent pairs are proven within ``delta`` (same hull test as Alg. 5.1). Returns
    (count, total length, fixed values). Doubling, then bisection on the count (the
    smallest count found whose proof holds)."""
    delta = _check(surface, delta, direction)
    net = RunningNet(surface, 0 if direction == "u" else 1)
    s_lo, s_hi = net.fixed_domain
    d2 = delta * delta
    P = len(net.breaks) - 1

    def proven(n):
        s = np.linspace(s_lo, s_hi, n + 1)
        pieces = np.tile(np.arange(P), n)
        items = _Items(np.repeat(s[:-1], P), np.repeat(s[1:], P), pieces,
                       np.zeros(n * P), np.ones(n * P))
        for _ in range(_MAX_CERTIFY):
            num, den = squared_spacing(net, items.s1, items.s2, items.piece, items.a, items.b)
            lo, hi = hull(num, den)
            ends = np.maximum(num[:, 0] / den[:, 0], num[:, -1] / den[:, -1])
            if np.any(ends > d2):
                return False
            open_ = hi > d2
            if not open_.any():
                return True
            items = items.take(open_)
            mid = 0.5 * (items.a + items.b)
            items = _Items.join([_Items(items.s1, items.s2, items.piece, items.a, mid),
                                 _Items(items.s1, items.s2, items.piece, mid, items.b)])
        return False

    n = 1
    while not proven(n):
        n *= 2
        if n > 1 << 20:
            raise ValueError(f"delta {delta:g} needs more than 2^20 uniform isocurves")
    lo, hi = n // 2, n
    while hi - lo > 1:
        m = (lo + hi) // 2
        if proven(m):
            hi = m
        else:
            lo = m
    s = np.linspace(s_lo, s_hi, hi + 1)
    num, den = squared_spacing(net, np.full(P, s_lo), np.full(P, s_hi), np.arange(P),
                               np.zeros(P), np.ones(P))
    closed = bool(hull(num, den)[1].max() <= (1e-12 * max(net.size, 1e-300)) ** 2)
    if closed:
        s = s[:-1]
    k = len(s)
    total = lengths(net, np.repeat(s, P), np.tile(np.arange(P), k), np.zeros(k * P),
                    np.ones(k * P)).sum()
    return len(s), float(total), s
