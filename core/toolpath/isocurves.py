"""Adaptive isocurves with a guaranteed iso-distance (thesis 5.2.1, Alg. 5.1, Def. 5.3/5.4).

``adaptive_isocurves(S, delta)`` starts from the two boundary isocurves of the running
direction and, for every adjacent pair (Def. 5.3), forms the squared iso-distance Δ² of
eq. 5.1 exactly (``core.toolpath.spacing``). Where Δ² ≤ δ² is proven (the coefficient
hull, halved until it proves it) the pair is done; where Δ > δ everywhere a middle
sub-isocurve is inserted over the pair's common span and both new pairs recurse; elsewhere
the pair is split at the zeros of Δ² − δ² (``core.solve.row_zeros``: all pairs of a
level in one batched subdivision and Newton loop, the engine of Alg. 2.2) and each part
is one or the other. All pairs of one recursion level are processed in one numpy pass;
``adaptive_isocurves_batch(surfaces, delta)`` does the same for many surfaces at once
(their running nets stacked, ``spacing.StackedNets``: every level's pairs of all of them
in one pass and one ``row_zeros`` call), each result equal to its lone call bit for bit:
every kernel on a pair's rows (Cox-de Boor, blossoms, the Bernstein products of Δ² as
einsum, de Casteljau, the Gauss lengths) computes a row independently of the batch, and
each surface's items keep their lone order through every filter and join.

Each isocurve's whole-piece Bézier rows are computed once, when the curve is created
(``_Engine.H``); a pair refers to the rows of its two curves and restricts them to its
span (blossoms).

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
from .spacing import (RunningNet, StackedNets, evaluate_rows, hull, hull_rows, lengths,
                      lengths_rows, restrict_rows, squared_spacing, squared_spacing_rows)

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
    coincided (the seam is reported once). ``total_length``: sum of the lengths.
    ``fixed``, ``t0``, ``t1``, ``lengths``: the sub-isocurves as arrays (the
    :class:`SubIsocurve` objects are built from them on first use)."""

    def __init__(self, surface, fixed, t0, t1, lengths, delta, direction, max_spacing,
                 pairs, closed, levels):
        self.surface = surface
        self.fixed, self.t0, self.t1, self.lengths = fixed, t0, t1, lengths
        self._curves = None
        self.delta = float(delta)
        self.direction = direction
        self.max_spacing = float(max_spacing)
        self.pairs = pairs
        self.closed = closed
        self.levels = levels

    @property
    def curves(self):
        """The :class:`SubIsocurve` list (built once)."""
        if self._curves is None:
            self._curves = [SubIsocurve(self.surface, self.direction, f, (a, b), L)
                            for f, a, b, L in zip(self.fixed.tolist(), self.t0.tolist(),
                                                  self.t1.tolist(), self.lengths.tolist())]
        return self._curves

    def __len__(self):
        return len(self.fixed)

    def __getitem__(self, i):
        return self.curves[i]

    def __iter__(self):
        return iter(self.curves)

    @property
    def total_length(self):
        return float(sum(self.lengths.tolist()))  # in order, as a sum over the curves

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


# An item is an isocurve pair over a sub-interval [a, b] (local) of one running piece, a
# row of one float array (N, 8) so that the bookkeeping of a level (take, join, cut) is
# one array operation: the fixed values s1 < s2, a, b, the rows of the two isocurves'
# Bézier coefficients (``_Engine.H``), the global piece and the surface (ints, exact).
S1, S2, A, B, C1, C2, PIECE, SURF = range(8)


def _sub_intervals(items, owner, roots):
    """Cut each item at its roots (local parameters of the item): new items and, for
    each, the local midpoint in the parent's parameter and the parent's index."""
    n = len(items)
    inner = np.clip(roots, 0.0, 1.0)
    starts = np.concatenate([np.zeros(n), inner])
    ends_owner = np.concatenate([np.arange(n), owner])
    order = np.lexsort((starts, ends_owner))
    lo_t = starts[order]
    own = ends_owner[order]
    hi_t = np.empty_like(lo_t)
    hi_t[:-1] = lo_t[1:]
    hi_t[np.r_[own[1:] != own[:-1], True]] = 1.0
    keep = hi_t > lo_t
    lo_t, hi_t, own = lo_t[keep], hi_t[keep], own[keep]
    sub = items[own]
    a, b = sub[:, A].copy(), sub[:, B].copy()
    width = b - a
    sub[:, A] = a + width * lo_t
    sub[:, B] = np.where(hi_t == 1.0, b, a + width * hi_t)
    return sub, own, 0.5 * (lo_t + hi_t)


def _halves(items, column_lo, column_hi, mid):
    """Each item twice: with ``column_hi`` set to ``mid``, then ``column_lo`` (one join)."""
    lower, upper = items.copy(), items.copy()
    lower[:, column_hi] = mid
    upper[:, column_lo] = mid
    return np.concatenate([lower, upper])


class _Engine:
    """Alg. 5.1 over the stacked nets of many surfaces: every level's pairs of all of
    them in one set of array operations. ``H`` holds the whole-piece Bézier rows of every
    isocurve met (each computed once, when its curve is created)."""

    def __init__(self, stack, delta):
        self.stack = stack
        self.d2 = delta * delta
        self.H = np.zeros((0,) + stack.pieces.shape[1:2] + stack.pieces.shape[3:])

    def add_rows(self, surface, fixed, piece):
        """Isocurve rows of (surface, fixed, piece); returns their indices in ``H``."""
        first = len(self.H)
        self.H = np.concatenate([self.H, self.stack.isocurve_rows(surface, fixed, piece)])
        return np.arange(first, len(self.H))

    def spacing(self, items):
        """Δ² (numerator, denominator or None) of the items (``squared_spacing``)."""
        n = len(items)
        rows = np.concatenate([items[:, C1], items[:, C2]]).astype(int)
        a, b = items[:, A], items[:, B]
        R = restrict_rows(self.H[rows], np.concatenate([a, a]), np.concatenate([b, b]))
        return squared_spacing_rows(R[:n], R[n:], self.stack.rational)

    def certify(self, items):
        """Branch and bound on the hull of Δ² for items known to lie below δ_s² (between
        zeros): halve until the hull proves Δ² ≤ δ². Returns (proved items, their
        bounds, items the hull could not settle)."""
        done, bounds = [], []
        for _ in range(_MAX_CERTIFY):
            if not len(items):
                break
            budget.tick("certifying the pass spacing")  # the items can double every round
            _, hi = hull_rows(*self.spacing(items))
            ok = hi <= self.d2
            done.append(items[ok])
            bounds.append(hi[ok])
            items = items[~ok]
            items = _halves(items, A, B, 0.5 * (items[:, A] + items[:, B]))
        return (np.concatenate(done) if done else items[:0],
                np.concatenate(bounds) if bounds else np.zeros(0), items)


def adaptive_isocurves(surface, delta, direction="u", tol=None):
    """Alg. 5.1: sub-isocurves of ``surface`` along ``direction`` ('u': curves S(u, v_k)
    running along u, each fixing v) such that adjacent ones (Def. 5.3) are never farther
    apart than ``delta`` (iso-distance, Def. 5.4), proven from the symbolic Δ².

    ``tol`` is the smallest fixed-parameter gap the recursion may create (default 1e-9 of
    the fixed domain); reaching it raises ValueError (a surface that cannot be covered,
    which a continuous spline never is). Returns :class:`AdaptiveIsocurves`."""
    delta = _check(surface, delta, direction)
    net = RunningNet(surface, 0 if direction == "u" else 1)
    return _recursion([net], delta, direction, tol, "")[0]


def adaptive_isocurves_batch(surfaces, delta, direction="u", tol=None):
    """``adaptive_isocurves`` of each of ``surfaces`` (each its own isocurve set, one
    result per surface, equal to its lone call bit for bit), computed together: the
    surfaces of one kind (orders, rational or not) run one recursion whose every level
    handles the pairs of all of them in one set of array operations and one
    ``row_zeros`` call (issue 15's batches; the 12 teapot patches become one recursion)."""
    surfaces = list(surfaces)
    delta = _check(surfaces, delta, direction)
    nets = []
    for i, s in enumerate(surfaces):
        try:
            nets.append(RunningNet(s, 0 if direction == "u" else 1))
        except ValueError as error:
            raise ValueError(f"surfaces[{i}]: {error}") from None
    groups = {}
    for i, net in enumerate(nets):
        groups.setdefault((net.order, net.fixed_order, net.rational), []).append(i)
    out = [None] * len(nets)
    for index in groups.values():
        names = [f"surfaces[{i}]: " for i in index]
        for i, r in zip(index, _recursion([nets[i] for i in index], delta, direction, tol,
                                          names)):
            out[i] = r
    return out


def _recursion(nets, delta, direction, tol, names):
    """Alg. 5.1 over the nets (one kind): the results, one per net, in order."""
    stack = StackedNets(nets)
    engine = _Engine(stack, delta)
    count = len(nets)
    s_lo, s_hi = stack.fixed_lo, stack.fixed_hi
    min_gap = (s_hi - s_lo) * (1e-9 if tol is None else float(tol))
    d2 = delta * delta
    ds2 = d2 * _SPLIT_MARGIN ** 2
    surf = stack.piece_surface
    P = len(surf)
    pieces = np.arange(P)
    mid = 0.5 * (s_lo + s_hi)
    # the boundary rows and the middle ones of a closed surface in one call (the middle
    # rows of an open surface are never read)
    rows = engine.add_rows(np.tile(surf, 3), np.concatenate([s_lo[surf], s_hi[surf], mid[surf]]),
                           np.tile(pieces, 3))
    lo_rows, hi_rows, mid_rows = rows[:P], rows[P:2 * P], rows[2 * P:]
    zeros, ones = np.zeros(P), np.ones(P)
    whole = np.stack([s_lo[surf], s_hi[surf], zeros, ones, lo_rows, hi_rows, pieces, surf], 1)
    _, hi = hull_rows(*engine.spacing(whole))
    size = np.array([max(n.size, 1e-300) for n in nets])
    closed = np.maximum.reduceat(hi, stack.first_piece) <= (1e-12 * size) ** 2
    # closed surfaces start one level down: (s0, s_mid), (s_mid, s1), the seam once
    shut = np.flatnonzero(closed[surf])
    second = whole.copy()  # the second curve: s1, or s_mid on a closed surface
    second[shut, S2] = mid[surf[shut]]
    second[shut, C2] = mid_rows[shut]
    records = [whole[:, [SURF, S1, PIECE, A, B, C1]], second[:, [SURF, S2, PIECE, A, B, C2]]]
    top = second[shut]
    top[:, S1], top[:, C1] = top[:, S2], top[:, C2]
    top[:, S2], top[:, C2] = s_hi[surf[shut]], hi_rows[shut]
    pending = np.concatenate([second, top])

    leaves, leaf_bounds = [], []
    levels = np.zeros(count, int)
    level = 0
    while len(pending):
        budget.tick("adaptive isocurves")
        level += 1
        owner = pending[:, SURF].astype(int)
        levels[owner] = level
        narrow = pending[:, S2] - pending[:, S1] < min_gap[owner]
        if level > _MAX_LEVELS or narrow.any():
            i = owner[np.argmax(narrow)]
            raise ValueError(f"{names[i] if names else ''}delta {delta:g} cannot be reached "
                             f"above the parameter gap {min_gap[i]:g} (tol)")
        num, den = engine.spacing(pending)
        lo, hi = hull_rows(num, den)
        ok = hi <= d2
        above = (lo > ds2) & ~ok
        mixed = ~(ok | above)
        leaves.append(pending[ok])
        leaf_bounds.append(hi[ok])
        split = [pending[above]]
        if mixed.any():
            m = pending[mixed]
            g = num[mixed] - ds2 * (1.0 if den is None else den[mixed])  # Δ² - δ_s²
            # every row its own problem on [0, 1]; tol 0: a touch counts only within the
            # rounding noise (a cut there is harmless: both sides are classified below)
            z = row_zeros(g, tol=0.0)
            sub, parent, mid_t = _sub_intervals(m, z.owner, z.roots)
            over = evaluate_rows(g[parent], mid_t) > 0
            split.append(sub[over])
            proved, bounds, left = engine.certify(sub[~over])
            leaves.append(proved)
            leaf_bounds.append(bounds)
            split.append(left)  # not provable below δ: cover it with a middle curve
        split = np.concatenate(split)
        mids = 0.5 * (split[:, S1] + split[:, S2])
        new = engine.add_rows(split[:, SURF].astype(int), mids, split[:, PIECE].astype(int))
        records.append(np.stack([split[:, SURF], mids, split[:, PIECE], split[:, A],
                                 split[:, B], new], 1))
        upper = split.copy()
        split[:, S2], split[:, C2] = mids, new
        upper[:, S1], upper[:, C1] = mids, new
        pending = np.concatenate([split, upper])
    return _results(nets, engine, np.concatenate(leaves), np.concatenate(leaf_bounds),
                    np.concatenate(records), delta, direction, closed, levels)


def _results(nets, engine, leaves, bounds, records, delta, direction, closed, levels):
    """Per surface: the sub-isocurves (records joined where they continue one another at
    the same fixed value, across knots or at a tangential zero) and the final pairs."""
    stack = engine.stack
    count = len(nets)
    piece = leaves[:, PIECE].astype(int)
    pairs = np.stack([leaves[:, S1], leaves[:, S2], stack.global_t(piece, leaves[:, A]),
                      stack.global_t(piece, leaves[:, B]), bounds], axis=1)
    owner = leaves[:, SURF].astype(int)
    by_owner = np.argsort(owner, kind="stable")
    pair_sets = np.split(pairs[by_owner], np.cumsum(np.bincount(owner, minlength=count))[:-1])

    surf, fixed, a, b = records[:, 0].astype(int), records[:, 1], records[:, 3], records[:, 4]
    piece = records[:, 2].astype(int)
    length = lengths_rows(engine.H[records[:, 5].astype(int)], a, b, stack.rational)
    t0, t1 = stack.global_t(piece, a), stack.global_t(piece, b)
    order = np.lexsort((t0, fixed, surf))
    surf, fixed, t0, t1, length = surf[order], fixed[order], t0[order], t1[order], length[order]
    piece, a, b = piece[order], a[order], b[order]
    same = (fixed[1:] == fixed[:-1]) & (surf[1:] == surf[:-1])
    touches = ((piece[1:] == piece[:-1]) & (a[1:] == b[:-1])) | \
              ((piece[1:] == piece[:-1] + 1) & (b[:-1] == 1.0) & (a[1:] == 0.0))
    start = np.flatnonzero(np.r_[True, ~(same & touches)])
    end = np.r_[start[1:], len(fixed)] - 1
    total = np.add.reduceat(length, start)
    cut = np.cumsum(np.bincount(surf[start], minlength=count))[:-1]
    out = []
    for i, (net, F, T0, T1, L, pr) in enumerate(zip(
            nets, np.split(fixed[start], cut), np.split(t0[start], cut),
            np.split(t1[end], cut), np.split(total, cut), pair_sets)):
        spacing = float(np.sqrt(pr[:, 4].max())) if len(pr) else 0.0
        out.append(AdaptiveIsocurves(net.surface, F, T0, T1, L, delta, direction, spacing,
                                     pr, bool(closed[i]), int(levels[i])))
    return out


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
