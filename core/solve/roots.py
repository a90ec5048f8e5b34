"""Zero sets of scalar curves (Alg. 2.2, eq. 2.16), and the 1-D engine under every solver.

A scalar Bezier row (N, k) is cut by batched subdivision into *parts* on which it is either
of one sign or monotone (the derivative's coefficients have one sign), so each part holds at
most one crossing, found by bracketed Newton. Two shortcuts keep the depth small:

- a row whose derivative coefficients change sign once has exactly one interior extremum
  (Descartes' rule for Bernstein coefficients); it is cut there, into two monotone parts;
- a row whose coefficients are all below the rounding noise of the subdivision is a
  *noise* part: numerically identical to the level, it is not cut further.

Adjacent parts share their end values bit for bit, so "which parts change sign" is a
consistent reading of one function: the count of crossings always has the parity the end
values demand. ``crossings`` reads the partition with the sign rule of the contouring
code (values <= 0 count as below); ``zeros`` reads it as roots, adding tangential roots
at the extrema that touch the level.
"""
import numpy as np

from ..spline.bezier import bernstein, binomials, sign_changes, split_uniform
from .enclosure import EPS, scalar_pieces
from .sequence import SequenceResult

MAX_DEPTH = 60


# ---------------------------------------------------------------- bracketed Newton
def solve_bracketed(coefs, lo, hi, pos_lo, start=None, iters=100):
    """For each row of ``coefs`` (N, k), the point of [lo, hi] where ``f > 0`` switches
    from ``pos_lo`` to its negation (f is assumed to switch once in the bracket).

    Newton steps from ``start`` (default: the middle), replaced by bisection whenever a
    step leaves the current bracket; the bracket shrinks at every step, so the iteration
    always converges. f and f' come together from the last de Casteljau level: with b0,
    b1 the degree p-1 values of the first and last p coefficients, f = b0 + t (b1 - b0)
    and f' = p (b1 - b0)."""
    coefs = np.asarray(coefs, dtype=float)
    n, k = coefs.shape
    lo = np.array(lo, dtype=float, copy=True)
    hi = np.array(hi, dtype=float, copy=True)
    x = 0.5 * (lo + hi) if start is None else np.clip(np.asarray(start, dtype=float), lo, hi)
    if n == 0 or k == 1:
        return x
    p = k - 1
    pair = np.stack([coefs[:, :-1], coefs[:, 1:]], axis=1) * binomials(p - 1)  # (n, 2, p)
    powers = np.arange(p)
    rpowers = powers[::-1].copy()
    pos_lo = np.asarray(pos_lo, dtype=bool)
    frozen = np.zeros(n, bool)
    with np.errstate(all="ignore"):
        for _ in range(iters):
            xc = x[:, None]
            b = np.einsum("njk,nk->jn", pair, xc ** powers * (1.0 - xc) ** rpowers)
            slope = b[1] - b[0]
            f = b[0] + x * slope
            same = (f > 0) == pos_lo
            lo = np.where(same, x, lo)
            hi = np.where(same, hi, x)
            zero = f == 0
            xn = np.where(zero, x, x - f / (p * slope))
            # a Newton step is taken when it stays strictly inside the bracket (a step
            # out of it may head for a root beyond the bracket's end), or when it is
            # tiny and points towards the switch (from the low side up, from the high
            # side down); an exact zero is the switch itself (every caller's bracket
            # holds one simple switch)
            move = xn - x
            tiny = np.abs(move) <= 1e-11
            ok = ((xn > lo) & (xn < hi)) | zero | (tiny & (((move > 0) == same) | (move == 0)))
            xn = np.where(ok, xn, 0.5 * (lo + hi))
            done = (ok & tiny) | (hi - lo <= 4 * EPS)
            x = np.where(frozen, x, xn)
            frozen |= done
            if frozen.all():
                break
    return x


def polygon_start(coefs, pos_lo):
    """Where each row's control polygon first switches side (under the rule that values
    <= 0 are below): a starting point within O(h^2) of the root for a piece of width h."""
    n, k = coefs.shape
    if k == 1:
        return np.full(n, 0.5)
    other = (coefs > 0) != np.asarray(pos_lo, dtype=bool)[:, None]
    j = np.clip(np.argmax(other[:, 1:], axis=1), 0, k - 2)  # edge j .. j+1 switches
    c0 = np.take_along_axis(coefs, j[:, None], axis=1)[:, 0]
    c1 = np.take_along_axis(coefs, j[:, None] + 1, axis=1)[:, 0]
    with np.errstate(all="ignore"):
        frac = np.where(c0 != c1, c0 / (c0 - c1), 0.5)
    return np.clip((j + np.clip(frac, 0.0, 1.0)) / (k - 1), 0.0, 1.0)


# ------------------------------------------------------------------- the partition
class Partition:
    """Monotone partition of N scalar Bernstein rows on [0, 1] (see the module docstring).

    Items are the pieces the subdivision stopped at: ``coefs`` (M, k), ``row``, row-local
    span ``ia``..``ib``, ``kind`` (0: one sign or monotone, 1: noise, 2: one interior
    extremum, cut there into two parts).
    Parts (P of them, unsorted): ``item``, item-local interval ``sa``..``sb``, end values
    ``fa``, ``fb``, ``crit`` (index of the extremum bounding the part, or -1).
    Extrema: ``crit_t`` (row-local), ``crit_row``, ``crit_value``, ``crit_noise`` (bound of
    the rounding error of that value).
    ``depth_limited``: True when some row hit the depth bound (its items count as noise);
    ``limited_rows``: those rows."""

    def crossing_parts(self, strict):
        """Parts holding one crossing: f changes sign between the part ends (strictly, or
        by the contouring rule: > 0 versus <= 0)."""
        if strict:
            return np.flatnonzero(self.fa * self.fb < 0)
        return np.flatnonzero((self.fa > 0) != (self.fb > 0))

    def solve(self, parts):
        """Row-local crossing parameter in each part of ``parts``."""
        fa, fb = self.fa[parts], self.fb[parts]
        sa, sb = self.sa[parts], self.sb[parts]
        item = self.item[parts]
        c = self.coefs[item]
        whole = (sa == 0) & (sb == 1)
        with np.errstate(all="ignore"):
            start = sa + (sb - sa) * np.clip(fa / (fa - fb), 0.0, 1.0)  # secant
        start = np.where(whole, polygon_start(c, fa > 0), start)
        start = np.where(np.isfinite(start), start, 0.5 * (sa + sb))
        # a part with an exact zero at one end and the other end above switches exactly
        # there (it is monotone or half of a single-extremum piece: no flat stretch)
        at_a, at_b = fa == 0, fb == 0
        live = np.flatnonzero(~(at_a | at_b))
        s = np.where(at_a, sa, sb)
        s[live] = solve_bracketed(c[live], sa[live], sb[live], fa[live] > 0, start[live])
        return self.to_row(item, s)

    def to_row(self, item, s):
        return self.ia[item] * (1.0 - s) + self.ib[item] * s

    def part_ends(self):
        """Row-local ends (a, b) and row of every part."""
        item = self.item
        return self.to_row(item, self.sa), self.to_row(item, self.sb), self.row[item]


def partition(coefs, err, max_depth=MAX_DEPTH, ways=8, row_exact=False):
    """Partition scalar rows ``coefs`` (N, k), each on [0, 1], into parts of one sign,
    with one Descartes sign change (exactly one root, nonzero ends), or monotone;
    ``err`` (N,) bounds the absolute error of the coefficients. Unresolved items are cut
    into ``ways`` equal parts at once (one matrix product), so few levels are needed; the
    first cut of a high degree is finer (``first_cut``: about p parts for degree p,
    which may have p roots), so that a curve with many roots is isolated in one level
    instead of two levels and an extremum solve.

    ``row_exact``: every row's result is independent, bit for bit, of the other rows in
    the batch (the cut is an einsum with a fixed summation order; a BLAS product rounds
    a row differently with the batch's size and thread split), so a batch of problems
    gives each the answer of its lone call."""
    c = np.asarray(coefs, dtype=float)
    n, k = c.shape
    rows = np.arange(n)
    ia, ib = np.zeros(n), np.ones(n)
    e = np.broadcast_to(np.asarray(err, dtype=float), (n,)).copy()
    blocks = []
    depth_limited = False
    limited_rows = np.zeros(0, int)
    depth = 0.0
    parts = first_cut(k, ways)
    while True:
        step = np.log2(parts)
        frac = np.arange(parts + 1) / parts
        last = depth + step > max_depth
        sg = np.sign(c)
        nonzero = sg.all(axis=1)
        if nonzero.all():
            changes = np.count_nonzero(sg[:, 1:] != sg[:, :-1], axis=1)
        else:
            changes = sign_changes(c)
        if k == 1:
            kind = np.zeros(len(c), int)
        else:
            d = c[:, 1:] - c[:, :-1]
            dchanges = _sign_change_count(d)
            one_root = (changes == 1) & (c[:, 0] != 0) & (c[:, -1] != 0)
            simple = ((changes == 0) & nonzero) | one_root | (dchanges == 0)
            kind = np.where(simple, 0, np.where(dchanges == 1, 2, 3))
        rest = np.flatnonzero(kind == 3)
        if rest.size:
            cr = c[rest]
            noise = np.maximum(-cr.min(axis=1), cr.max(axis=1)) <= 4 * e[rest]
            if last:
                depth_limited = bool(np.any(~noise))
                limited_rows = np.unique(rows[rest[~noise]])
                noise[:] = True
            kind[rest[noise]] = 1
        split = kind == 3
        if not split.any():
            blocks.append((c, rows, ia, ib, e, kind))
            break
        fin = ~split
        blocks.append((c[fin], rows[fin], ia[fin], ib[fin], e[fin], kind[fin]))
        cs = c[split]
        grow = e[split] + 4 * EPS * np.abs(cs).max(axis=1)
        c = split_uniform(cs, parts, row_exact).reshape(-1, k)
        lo, hi = ia[split], ib[split]
        cuts = lo[:, None] * (1.0 - frac) + hi[:, None] * frac
        ia = cuts[:, :-1].ravel()
        ib = cuts[:, 1:].ravel()
        rows = np.repeat(rows[split], parts)
        e = np.repeat(grow, parts)
        depth += step
        parts = ways

    part = Partition()
    part.depth_limited = depth_limited
    part.limited_rows = limited_rows
    if len(blocks) == 1:
        part.coefs, part.row, part.ia, part.ib, e, part.kind = blocks[0]
        part.err = e
    else:
        part.coefs, part.row, part.ia, part.ib, e, part.kind = (
            np.concatenate(x) for x in zip(*blocks))
    part.err = e
    coefs = part.coefs
    one = np.flatnonzero(part.kind != 2)
    uni = np.flatnonzero(part.kind == 2)
    if uni.size:
        cu = coefs[uni]
        d = cu[:, 1:] - cu[:, :-1]
        first = np.take_along_axis(d, np.argmax(d != 0, axis=1)[:, None], axis=1)[:, 0]
        start = polygon_start(d, first > 0)
        s = solve_bracketed(d, np.zeros(uni.size), np.ones(uni.size), first > 0, start)
        basis = bernstein(k, s)
        fs = np.einsum("nk,nk->n", cu, basis)
        part.crit_noise = e[uni] + 2 * k * EPS * np.einsum("nk,nk->n", np.abs(cu), basis)
        part.crit_value = fs
        part.crit_t = part.to_row(uni, s)
        part.crit_row = part.row[uni]
        nu = np.arange(uni.size)
        part.item = np.concatenate([one, uni, uni])
        part.sa = np.concatenate([np.zeros(one.size), np.zeros(uni.size), s])
        part.sb = np.concatenate([np.ones(one.size), s, np.ones(uni.size)])
        part.fa = np.concatenate([coefs[one, 0], cu[:, 0], fs])
        part.fb = np.concatenate([coefs[one, -1], fs, cu[:, -1]])
        part.crit = np.concatenate([np.full(one.size, -1), nu, nu])
    else:
        part.crit_t = part.crit_value = part.crit_noise = np.zeros(0)
        part.crit_row = np.zeros(0, int)
        part.item = one
        part.sa, part.sb = np.zeros(one.size), np.ones(one.size)
        part.fa, part.fb = coefs[:, 0], coefs[:, -1]
        part.crit = np.full(one.size, -1)
    return part


def first_cut(k, ways=8):
    """Parts of the first cut of rows of order ``k``: ``ways``, or for degree p = k - 1
    above 16 the power of two at or above p (a degree-p row may hold p roots: at about
    one per part the first level isolates most of them, where eighths leave clusters to
    a second level and to extremum solves; measured in bench/bench_solve.py)."""
    if k - 1 <= 16:
        return ways
    return max(ways, 1 << int(np.ceil(np.log2(k - 1))))


def _sign_change_count(d):
    """Strict sign changes per row of ``d`` (zeros ignored)."""
    s = np.sign(d)
    if s.all():
        return np.count_nonzero(s[:, 1:] != s[:, :-1], axis=1)
    return sign_changes(d)


def crossings(coefs, touch=None, max_depth=MAX_DEPTH):
    """Crossings of scalar rows ``coefs`` (N, k) on [0, 1] under the contouring rule (a
    value <= 0 counts as below): returns ``(rows, t)``. The count per row always has the
    parity of ``(c_0 > 0) != (c_last > 0)``. With ``touch`` (a threshold), also returns
    ``(rows, t)`` of the interior extrema and interior part ends with |value| <= touch
    (where a row may touch the level): ``(rows, t, touch_rows, touch_t)``."""
    coefs = np.asarray(coefs, dtype=float)
    if coefs.size == 0:
        z = (np.zeros(0, int), np.zeros(0))
        return z + z if touch is not None else z
    scale = np.abs(coefs).max(axis=1)
    part = partition(coefs, coefs.shape[1] * EPS * scale, max_depth)
    idx = part.crossing_parts(strict=False)
    found = (part.row[part.item[idx]], part.solve(idx))
    if touch is None:
        return found
    near = np.abs(part.crit_value) <= touch
    cut = np.flatnonzero((np.abs(part.fb) <= touch) & (part.to_row(part.item, part.sb) < 1))
    return found + (np.r_[part.crit_row[near], part.row[part.item[cut]]],
                    np.r_[part.crit_t[near], part.to_row(part.item[cut], part.sb[cut])])


# ------------------------------------------------------------------------ zeros
class Zeros(SequenceResult):
    """Zero set of a scalar curve: ``roots`` (sorted parameters, 1-D array), ``intervals``
    (list of (a, b) parameter intervals on which the curve equals the level identically),
    ``tangential`` (bool per root: the curve touches the level there without a reliable
    sign change: a double root, or an extremum within ``tol`` of the level) and
    ``depth_limited`` (True when the subdivision depth bound was hit somewhere: the roots
    reported there are the middles of pieces still unresolved at that depth)."""

    def __init__(self, roots, tangential, intervals, depth_limited):
        self.roots = roots
        self.tangential = tangential
        self.intervals = intervals
        self.depth_limited = depth_limited

    def _sequence(self):
        return self.roots

    def __repr__(self):
        extra = f", intervals={self.intervals}" if self.intervals else ""
        return f"Zeros(roots={np.array2string(self.roots, precision=12)}{extra})"


def zeros(curve, level=0.0, tol=1e-10, max_depth=MAX_DEPTH, owner=None):
    """All parameters where the scalar ``curve`` equals ``level`` (Alg. 2.2 with eq. 2.16).

    Rational curves are solved on the numerator x - level * w (eq. 2.15; the weights must
    be positive). Method: Bezier pieces, batched subdivision pruned by coefficient signs
    into monotone parts (see ``partition``), bracketed Newton in each part with a sign
    change, polished to machine precision in the parameter. At an interior extremum of a
    part the curve is reported as touching the level (a tangential root, flagged in
    ``Zeros.tangential``) when ``|f - level| <= tol`` there without crossing, or when the
    two crossings around it are closer to the level than the rounding error bound of the
    evaluation (a double root blurred by rounding). Pieces equal to the level identically
    (coefficients within rounding noise of it) come back as ``Zeros.intervals``.

    ``tol`` is absolute, in the units of the curve. Discontinuous curves (knots of full
    multiplicity) are solved piece by piece: a jump across the level is not a root.

    Batches (many small problems share one subdivision and one Newton loop, a few numpy
    calls per level instead of one solver run per curve); both return a list of
    ``Zeros``, each equal to the one-curve call on that problem:

    - ``curve`` a list (or tuple) of scalar curves: one ``Zeros`` per curve;
    - ``curve`` an array (M, k) of Bernstein rows with ``owner`` (M,) ints: problem o is
      the curve made of the rows with owner o, in their order, row j of it on the
      parameter interval [j, j + 1] (one row per problem: [0, 1]); one ``Zeros`` per
      owner 0 .. max(owner) (an owner without rows has no roots). Without ``owner`` a
      2-D array is one problem per row. ``row_zeros`` is the same solve with the answers
      as flat arrays (no Python object per problem)."""
    if isinstance(curve, (list, tuple)):
        return _zeros_batch([_curve_problem(c, level) for c in curve], tol, max_depth)
    if isinstance(curve, np.ndarray):
        return row_zeros(curve, owner, level, tol, max_depth).per_owner()
    if owner is not None:
        raise ValueError("owner applies to an array of Bernstein rows only")
    return _zeros_batch([_curve_problem(curve, level)], tol, max_depth)[0]


class RowZeros(SequenceResult):
    """``zeros`` of a batch of Bernstein-row problems as flat arrays: ``roots`` and
    ``tangential`` (as in ``Zeros``) with ``owner``, sorted by (owner, root);
    ``intervals`` (m, 3) rows (owner, a, b) of the identically-zero stretches;
    ``depth_limited`` (count,) bool per owner; ``count`` the number of owners."""

    def __init__(self, owner, roots, tangential, intervals, depth_limited, count):
        self.owner = owner
        self.roots = roots
        self.tangential = tangential
        self.intervals = intervals
        self.depth_limited = depth_limited
        self.count = count

    def _sequence(self):
        return self.roots

    def per_owner(self):
        """One ``Zeros`` per owner 0 .. count - 1."""
        cuts = np.searchsorted(self.owner, np.arange(self.count + 1))
        icuts = np.searchsorted(self.intervals[:, 0], np.arange(self.count + 1))
        return [Zeros(self.roots[a:b], self.tangential[a:b],
                      [(float(x), float(y)) for x, y in self.intervals[ia:ib, 1:]],
                      bool(self.depth_limited[c]))
                for c, (a, b, ia, ib) in enumerate(zip(cuts[:-1], cuts[1:], icuts[:-1],
                                                       icuts[1:]))]

    def __repr__(self):
        return f"RowZeros({self.roots.size} roots of {self.count} problems)"


def row_zeros(rows, owner=None, level=0.0, tol=1e-10, max_depth=MAX_DEPTH):
    """``zeros`` of Bernstein rows ``rows`` (M, k) grouped by ``owner`` (M,) ints (default:
    one problem per row), problem o the curve of its rows in order, row j on [j, j + 1];
    every answer equals its lone call's bit for bit. The engine of the batched callers
    (the adaptive isocurves of Alg. 5.1): one subdivision and one Newton loop, every
    per-problem threshold formed by array reductions, the answer as a :class:`RowZeros`."""
    rows = np.asarray(rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] < 1:
        raise ValueError(f"curve rows must be an array (M, k), got shape {rows.shape}")
    if not np.all(np.isfinite(rows)):
        raise ValueError("curve rows have non-finite coefficients")
    level = float(level)
    if not np.isfinite(level):
        raise ValueError(f"level must be finite, got {level}")
    m, k = rows.shape
    if owner is None:
        cid, c = np.arange(m), rows - level
        count = m
        pos = np.zeros(m)
        sizes = np.ones(m)
        peak = np.abs(c).max(axis=1)
    else:
        owner = np.asarray(owner)
        if owner.shape != (m,) or not np.issubdtype(owner.dtype, np.integer) or (
                m and owner.min() < 0):
            raise ValueError(f"owner must be {m} non-negative ints, one per row")
        count = int(owner.max()) + 1 if m else 0
        order = np.argsort(owner, kind="stable")
        cid = owner[order].astype(int)
        c = rows[order] - level
        sizes_all = np.bincount(cid, minlength=count)
        first = np.cumsum(sizes_all) - sizes_all
        pos = (np.arange(m) - first[cid]).astype(float)
        sizes = sizes_all.astype(float)
        peak = np.zeros(count)
        if m:
            np.maximum.at(peak, cid, np.abs(c).max(axis=1))
    # per-problem thresholds as in a lone call: coefficient noise k eps max|c|, and the
    # duplicate distance 4 eps max(|breaks|, span), breaks 0 .. S: 4 eps S
    err0 = k * EPS * peak
    dscale = 4 * EPS * sizes
    return _zeros_engine(c, cid, pos, pos + 1.0, count, err0, np.ones(count), dscale,
                         {}, float(tol), max_depth)


def _curve_problem(curve, level):
    """(coefs (S, k), breaks (S + 1,), curve) of one scalar curve (eq. 2.15, 2.16)."""
    coefs, breaks = scalar_pieces(curve, level, 1, "curve")
    return coefs, np.asarray(breaks[0], dtype=float), curve


def _zeros_batch(problems, tol, max_depth):
    """``zeros`` of every problem (coefs (S, k), breaks, curve): problems of the same
    order go through one partition and one Newton solve together."""
    out = [None] * len(problems)
    by_order = {}
    for i, (c, _, _) in enumerate(problems):
        by_order.setdefault(c.shape[-1], []).append(i)
    for idx in by_order.values():
        for i, z in zip(idx, _zeros_same_order([problems[i] for i in idx], tol, max_depth)):
            out[i] = z
    return out


def _zeros_same_order(problems, tol, max_depth):
    """The engine of ``zeros`` over curve problems of one order: every Bezier piece of
    every problem is a row of one batch; ``cid`` names each row's problem, ``A``, ``B``
    its parameter interval, and every threshold is the problem's own (as in a lone
    call)."""
    n = len(problems)
    counts = [len(c) for c, _, _ in problems]
    cid = np.repeat(np.arange(n), counts)
    coefs = np.concatenate([c for c, _, _ in problems])
    A = np.concatenate([b[:-1] for _, b, _ in problems])
    B = np.concatenate([b[1:] for _, b, _ in problems])
    k = coefs.shape[-1]
    err0 = np.array([k * EPS * float(np.abs(c).max()) if c.size else 0.0
                     for c, _, _ in problems])
    maxw = np.array([_max_weight(cv) for _, _, cv in problems])
    dscale = np.array([4 * EPS * max(float(np.abs(b).max()), b[-1] - b[0])
                       for _, b, _ in problems])
    rational = {c: cv for c, (_, _, cv) in enumerate(problems) if cv.rational}
    return _zeros_engine(coefs, cid, A, B, n, err0, maxw, dscale, rational, float(tol),
                         max_depth).per_owner()


def _zeros_engine(coefs, cid, A, B, n, err0, maxw, dscale, rational, tol, max_depth):
    """The one solve under ``zeros`` and ``row_zeros``: rows ``coefs`` (M, k) sorted by
    problem ``cid``, row i on [A_i, B_i] of its problem's parameter; per-problem
    coefficient noise ``err0``, largest weight ``maxw``, duplicate distance ``dscale``;
    ``rational`` maps a problem to its rational curve (weights at the extrema)."""
    flat = np.abs(coefs).max(axis=1) <= 4 * err0[cid]
    intervals = _flat_runs(flat, cid, A, B)
    live = np.flatnonzero(~flat)
    if live.size == 0:
        return RowZeros(np.zeros(0, int), np.zeros(0), np.zeros(0, bool), intervals,
                        np.zeros(n, bool), n)
    rcid, A, B = cid[live], A[live], B[live]  # per partition row
    part = partition(coefs[live], err0[rcid], max_depth, row_exact=True)

    roots, tang = [], []
    idx = part.crossing_parts(strict=True)
    keep = np.ones(idx.size, bool)
    if part.crit_t.size:
        # pairs of crossings around an extremum closer to the level than the rounding
        # error collapse onto it; extrema touching the level within tol are roots
        crit = part.crit[idx]
        hits = np.bincount(crit[crit >= 0], minlength=part.crit_t.size)
        near = np.abs(part.crit_value) <= part.crit_noise
        tol_w = tol * _weights_at(rational, part, rcid, A, B)
        blurred = (hits == 2) & near
        keep = ~((crit >= 0) & blurred[np.maximum(crit, 0)])
        touch = (hits == 0) & ((np.abs(part.crit_value) <= tol_w) | near)
        sel = (blurred | touch) & (part.crit_value != 0)  # exact zeros: picked up below
        roots.append((part.crit_row[sel], part.crit_t[sel]))
        tang.append(np.ones(int(sel.sum()), bool))
    roots.append((part.row[part.item[idx[keep]]], part.solve(idx[keep])))
    tang.append(np.zeros(int(keep.sum()), bool))
    za, zb = part.fa == 0, part.fb == 0
    thr = np.maximum(4 * part.err[part.item], tol * maxw[rcid[part.row[part.item]]])
    touchy = np.abs(part.fb) <= thr
    spans, blurs = None, []
    if za.any() or zb.any() or part.kind.max(initial=0) == 1 or touchy.any():
        more, spans, blurs = _exact_and_noise_roots(part, za, zb, tang, thr)
        roots += more
    # roots were carried as (row, row-local parameter): map to the curve's parameter
    row = np.concatenate([r for r, _ in roots]).astype(int)
    local = np.concatenate([t for _, t in roots])
    tg = np.concatenate(tang)
    r = A[row] * (1.0 - local) + B[row] * local
    rc = rcid[row]
    order = np.lexsort((r, rc))  # stable: ties keep their order, as in a lone call
    r, tg, rc = r[order], tg[order], rc[order]
    for brow, bt, bw in blurs:
        centre = A[brow] * (1.0 - bt) + B[brow] * bt
        half = bw * (B[brow] - A[brow])
        for cpos, hw, c in zip(centre, half, rcid[brow]):
            r_drop = (np.abs(r - cpos) <= hw) & ~tg & (rc == c)
            r, tg, rc = r[~r_drop], tg[~r_drop], rc[~r_drop]
    if r.size > 1:
        dup = (np.diff(r) <= dscale[rc[1:]]) & (rc[1:] == rc[:-1])
        if dup.any():
            first = np.flatnonzero(np.r_[True, ~dup])
            tg = np.logical_or.reduceat(tg, first)  # a duplicate keeps a tangential flag
            r, rc = r[first], rc[first]
    if spans is not None and spans[0].size:
        # a crossing just beside a noise run is the same (multiple) root: keep the run's
        sr, sa, sb = spans
        ga = A[sr] * (1.0 - sa) + B[sr] * sa
        gb = A[sr] * (1.0 - sb) + B[sr] * sb
        w = gb - ga
        mids = 0.5 * (ga + gb)
        drop = np.zeros(r.size, bool)
        for lo, hi, m, c in zip(ga - w, gb + w, mids, rcid[sr]):
            drop |= (r >= lo) & (r <= hi) & (r != m) & (rc == c)
        r, tg, rc = r[~drop], tg[~drop], rc[~drop]
    if intervals.size:
        inside = np.zeros(r.size, bool)
        for c, a, b in intervals:
            inside |= (r >= a) & (r <= b) & (rc == c)
        r, tg, rc = r[~inside], tg[~inside], rc[~inside]
    limited = np.zeros(n, bool)
    limited[rcid[part.limited_rows]] = True
    return RowZeros(rc, r, tg, intervals, limited, n)


def _flat_runs(flat, cid, A, B):
    """(m, 3) rows (problem, a, b) of the runs of adjacent identically-zero rows of one
    problem (rows sorted by problem, in parameter order)."""
    if not flat.any():
        return np.zeros((0, 3))
    new = np.r_[True, cid[1:] != cid[:-1], True]  # row i starts a problem: new[i]
    starts = np.flatnonzero(flat & (new[:-1] | np.r_[True, ~flat[:-1]]))
    stops = np.flatnonzero(flat & (new[1:] | np.r_[~flat[1:], True]))
    return np.stack([cid[starts].astype(float), A[starts], B[stops]], axis=1)


def _exact_and_noise_roots(part, za, zb, tang, thr):
    """Roots at part ends (the cuts of the subdivision), which the crossing solve does not
    see: exact zeros (tangential when the slope there is at rounding level), and cuts that
    are themselves critical points within ``thr`` of the level (a double root blurred by
    rounding, or a touch); and one root in the middle of each run of adjacent noise items.
    Returns a list of (rows, row-local parameters), their flags appended to ``tang``, the
    noise runs as (rows, a, b), and the blur around blurred double roots as
    [(rows, t, half-width)] (crossings inside it are the same root)."""
    a, b, row = part.part_ends()
    order = np.lexsort((a, row))
    a, b, row = a[order], b[order], row[order]
    fa, fb, thr = part.fa[order], part.fb[order], thr[order]
    za, zb = za[order], zb[order]
    item, sa, sb = part.item[order], part.sa[order], part.sb[order]
    # slope at exact zeros, from the item's coefficients: zero slope = multiple root
    roots = []
    for z, s in ((za, sa), (zb, sb)):
        idx = np.flatnonzero(z)
        if idx.size:
            c = part.coefs[item[idx]]
            k = c.shape[1]
            d = np.diff(c, axis=1) if k > 1 else np.zeros((idx.size, 1))
            slope = np.einsum("nk,nk->n", d, bernstein(max(k - 1, 1), s[idx]))
            roots.append((row[idx], np.where(z is za, a, b)[idx]))
            tang.append(np.abs(slope) <= thr[idx] + 4 * part.err[item[idx]])
    # a cut P of the subdivision that is itself a critical point (slope at rounding
    # level) near the level: a double root blurred by rounding (|f(P)| at rounding
    # level), or a touch within thr (|f| has a minimum there: sign(f) f'' > 0)
    nxt = np.r_[np.arange(1, a.size), a.size - 1]
    joined = (row[nxt] == row) & (a[nxt] == b) & (nxt != np.arange(a.size))
    joined &= ~((part.crit[order] >= 0) & (sb < 1))
    cand = np.flatnonzero(joined & (fb != 0) & (np.abs(fb) <= thr))
    drop = []
    k = part.coefs.shape[1]
    if cand.size and k > 2:
        c = part.coefs[item[cand]]
        d = (k - 1) * np.diff(c, axis=1)
        slope = np.einsum("nk,nk->n", d, bernstein(k - 1, sb[cand]))
        curv = (k - 2) * np.einsum("nk,nk->n", np.diff(d, axis=1), bernstein(k - 2, sb[cand]))
        v = fb[cand]
        noise = 4 * part.err[item[cand]]
        critical = np.abs(slope) <= 4 * k * noise
        # between two monotone parts going the same way P is no extremum (a root of odd
        # multiplicity flattens the slope too)
        cn = part.coefs[item[nxt[cand]]]
        mono_l = _monotone(c, 2 * part.err[item[cand]])
        mono_r = _monotone(cn, 2 * part.err[item[nxt[cand]]])
        rise_l = np.sign(fb[cand] - fa[cand])
        rise_r = np.sign(fb[nxt[cand]] - fb[cand])
        same_way = mono_l & mono_r & (rise_l == rise_r)
        critical &= ~same_way
        blurred = critical & (np.abs(v) <= noise)
        touch = blurred | (critical & (np.sign(v) * curv > 0))
        cand, curv, noise, blurred = cand[touch], curv[touch], noise[touch], blurred[touch]
        # crossings closer than the rounding blur of the double root belong to it
        width = (part.ib - part.ia)[item[cand]]
        blur = 2 * np.sqrt(2 * noise / np.maximum(np.abs(curv), 1e-300)) * width
        drop = [(row[cand][blurred], b[cand][blurred], blur[blurred])]
    elif cand.size:
        cand = cand[:0]
    roots.append((row[cand], b[cand]))
    tang.append(np.ones(cand.size, bool))
    noise = part.kind[item] == 1
    spans = (np.zeros(0, int), np.zeros(0), np.zeros(0))
    if noise.any():
        nz = np.flatnonzero(noise)
        start = np.r_[True, (row[nz[1:]] != row[nz[:-1]]) | (a[nz[1:]] != b[nz[:-1]])]
        first = nz[start]
        last = nz[np.r_[np.flatnonzero(start)[1:] - 1, nz.size - 1]]
        roots.append((row[first], 0.5 * (a[first] + b[last])))
        tang.append(np.ones(first.size, bool))
        spans = (row[first], a[first], b[last])
    return roots, spans, drop


def _monotone(c, slack):
    """Rows whose coefficients are monotone up to ``slack`` (rounding)."""
    d = np.diff(c, axis=1)
    return np.all(d >= -slack[:, None], axis=1) | np.all(d <= slack[:, None], axis=1)


def _max_weight(curve):
    """Largest weight (1 for polynomial curves): |x/w - level| <= tol holds where
    |numerator| <= tol * w, so tol * max(w) is the loosest numerator threshold."""
    return float(curve.coefs[..., -1].max()) if curve.rational else 1.0


def _weights_at(rational, part, rcid, A, B):
    """Weight at each extremum (1 for polynomial curves): converts the value tolerance
    of x / w into one on the numerator (``rational``: problem -> rational curve)."""
    w = np.ones(part.crit_t.size)
    if not rational or part.crit_t.size == 0:
        return w
    row = part.crit_row
    t = A[row] * (1.0 - part.crit_t) + B[row] * part.crit_t
    for c, curve in rational.items():
        sel = np.flatnonzero(rcid[row] == c)
        if sel.size:
            w[sel] = curve.evaluate_homogeneous(t[sel])[:, -1]
    return w
