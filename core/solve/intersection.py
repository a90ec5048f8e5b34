"""Intersections of planar curves, and self-intersections (section 3.4).

Pairs of Bezier sub-pieces (one of each curve) are processed in batches:

1. Separation: a pair is dropped when the control points of one piece lie strictly on
   one side of a line that has the other piece's control points on the other: the axis
   lines (bounding boxes) and each piece's *fat line* (its chord direction, with the
   spread of its control points about the chord: width O(h^2) as the piece shrinks, so
   near a tangency only O(1) pairs survive per level instead of O(1/h)).
2. Uniqueness: when the two pieces' tangent cones (hodograph directions, both pointed)
   share no line, the pair holds at most one intersection (two would give parallel
   chords); once both pieces are flat it is solved by Newton on A(s) - B(t) = 0 from the
   chords' crossing, kept only if it converges inside the pair.
3. Everything else is halved in both parameters until the pieces are shorter than
   1e-7 of the curves' size (there rounding, not geometry, decides overlaps); the
   survivors are tangency candidates, solved by Newton on the regular system
   [A'(s) x B'(t) = 0, (A(s) - B(t)) . A'(s) = 0] and accepted when |A(s) - B(t)| <= tol.
   Curves that overlap along an arc exhaust the pair budget: the result is then flagged
   ``depth_limited`` (and holds only the isolated intersections found before).

Self-intersections (3.4): the curve is cut into monotone pieces (pointed tangent cone, so
no piece meets itself), every pair of pieces is intersected as above, and the trivial
meeting of neighbours at their shared parameter (and of the ends of a closed curve) is
excluded: a neighbour pair whose union is still monotone is dropped, and solutions with
s = t are discarded.

Shapes: pieces are homogeneous ``(N, k, D)`` (D = 2, or 3 with the weight last).
"""
import numpy as np

from .. import budget
from ..spline.bezier import bernstein, split_half
from .enclosure import EPS
from .sequence import SequenceResult
from ..spline import Spline

MAX_DEPTH = 48
MAX_PAIRS = 1 << 16


class Intersections(SequenceResult):
    """Parameter pairs where two planar curves meet: ``params`` (m, 2) of (s, t) with
    A(s) = B(t) (for self-intersections s < t), sorted by s; ``points`` (m, 2);
    ``tangential`` (bool per pair: the curves touch there, tangents parallel);
    ``depth_limited`` (True when the pair budget or depth bound was hit, e.g. curves that
    overlap along an arc: the result may then be incomplete)."""

    def __init__(self, params, points, tangential, depth_limited):
        self.params = params
        self.points = points
        self.tangential = tangential
        self.depth_limited = depth_limited

    def _sequence(self):
        return self.params

    def __repr__(self):
        return f"Intersections({np.array2string(self.params, precision=10)})"


def _check_planar(curve, what):
    if not isinstance(curve, Spline):
        raise TypeError(f"{what} must be a core.Spline, got {type(curve).__name__}")
    if curve.nvar != 1 or curve.dim != 2:
        raise ValueError(f"{what} must be a planar curve (nvar 1, dim 2), got nvar "
                         f"{curve.nvar}, dim {curve.dim}")
    if not np.all(np.isfinite(curve.coefs)):
        raise ValueError(f"{what} has non-finite coefficients")
    if curve.rational and np.any(curve.coefs[..., -1] <= 0):
        raise ValueError(f"{what}: weights must be positive")


class _Curve:
    """Bezier pieces of a planar curve, homogeneous (N, k, 3) (weight 1 if polynomial),
    with their parameter breaks and evaluation of points and derivatives."""

    def __init__(self, curve):
        pieces, breaks = curve.bezier_pieces()
        if not curve.rational:
            pieces = np.concatenate([pieces, np.ones(pieces.shape[:-1] + (1,))], axis=-1)
        self.pieces = pieces
        self.brk = np.asarray(breaks[0], dtype=float)
        self.k = pieces.shape[1]
        self.rational = curve.rational
        self.scale = float(np.abs(curve.cartesian_coefs()).max()) + 1e-300
        first, last = _cart(pieces[0, 0]), _cart(pieces[-1, -1])
        self.closed = bool(np.hypot(*(first - last)) <= 1e-12 * self.scale)

    def local(self, piece, t):
        a, b = self.brk[piece], self.brk[piece + 1]
        return (t - a) / (b - a)

    def param(self, piece, s):
        return self.brk[piece] * (1.0 - s) + self.brk[piece + 1] * s

    def derivs(self, piece, s, order=2):
        """Cartesian point and derivatives w.r.t. the curve parameter at local s, each
        (n, 2): [X, X', X''] up to ``order``."""
        c = self.pieces[piece]  # (n, k, 3)
        k = self.k
        width = (self.brk[piece + 1] - self.brk[piece])[:, None]
        out = [np.einsum("nkd,nk->nd", c, bernstein(k, s))]
        d = c
        for r in range(1, order + 1):
            if d.shape[1] > 1:
                d = (d.shape[1] - 1) * np.diff(d, axis=1)
                out.append(np.einsum("nkd,nk->nd", d, bernstein(d.shape[1], s))
                           / width ** r)
            else:
                out.append(np.zeros_like(out[0]))
        h = out  # homogeneous value and derivatives
        w = h[0][:, 2:]
        X = h[0][:, :2] / w
        res = [X]
        if order >= 1:
            X1 = (h[1][:, :2] - X * h[1][:, 2:]) / w
            res.append(X1)
        if order >= 2:
            X2 = (h[2][:, :2] - 2 * X1 * h[1][:, 2:] - X * h[2][:, 2:]) / w
            res.append(X2)
        return res


def _cart(hom):
    return hom[..., :2] / hom[..., 2:]


def _hodograph(pts, rational):
    """Direction vectors whose cone contains every tangent of the piece: consecutive
    differences (polynomial) or all differences P_j - P_i, i < j (rational)."""
    if not rational:
        return np.diff(pts, axis=1)
    k = pts.shape[1]
    i, j = np.triu_indices(k, 1)
    return pts[:, j] - pts[:, i]


def _cone(h):
    """Pointed cone of direction vectors h (n, m, 2): (pointed, axis angle, lo, hi)
    with angles measured from the axis; not pointed when some h is not strictly within
    90 degrees of the mean direction."""
    norm = np.hypot(h[..., 0], h[..., 1])
    unit = h / np.where(norm > 0, norm, 1.0)[..., None]
    axis = unit.sum(axis=1)
    alen = np.hypot(axis[:, 0], axis[:, 1])
    axis = axis / np.where(alen > 0, alen, 1.0)[:, None]
    dot = np.einsum("nmd,nd->nm", unit, axis)
    cross = axis[:, None, 0] * unit[..., 1] - axis[:, None, 1] * unit[..., 0]
    ang = np.arctan2(cross, dot)
    ang = np.where(norm > 0, ang, 0.0)
    pointed = (alen > 0) & np.all((dot > 1e-12) | (norm == 0), axis=1) & np.any(norm > 0, axis=1)
    base = np.arctan2(axis[:, 1], axis[:, 0])
    return pointed, base, ang.min(axis=1), ang.max(axis=1)


def _cones_disjoint(ca, cb):
    """True where two pointed cones share no line direction (angles modulo pi): compare
    their angular intervals after bringing the middles within pi/2 of each other."""
    pa, base_a, lo_a, hi_a = ca
    pb, base_b, lo_b, hi_b = cb
    a0, a1 = base_a + lo_a, base_a + hi_a
    b0, b1 = base_b + lo_b, base_b + hi_b
    shift = np.round(0.5 * ((a0 + a1) - (b0 + b1)) / np.pi) * np.pi
    b0, b1 = b0 + shift, b1 + shift
    margin = 1e-9
    narrow = (a1 - a0) + (b1 - b0) < np.pi - 2 * margin
    return pa & pb & narrow & ((b0 > a1 + margin) | (a0 > b1 + margin))


def _separated(pa, pb):
    """Pairs of Cartesian control polygons (n, k, 2) with a separating line among: the
    axes, and the fat line of either piece."""
    slack = 4 * EPS * (np.abs(pa).max(axis=(1, 2)) + np.abs(pb).max(axis=(1, 2)))
    sep = np.any((pa.min(axis=1) > pb.max(axis=1) + slack[:, None]) |
                 (pb.min(axis=1) > pa.max(axis=1) + slack[:, None]), axis=1)
    for p, q in ((pa, pb), (pb, pa)):
        chord = p[:, -1] - p[:, 0]
        length = np.hypot(chord[:, 0], chord[:, 1])
        unit = np.where(length > 0, length, 1.0)[:, None]
        n = np.stack([-chord[:, 1], chord[:, 0]], axis=1) / unit
        dp = np.einsum("nkd,nd->nk", p - p[:, :1], n)
        dq = np.einsum("nkd,nd->nk", q - p[:, :1], n)
        ok = length > 0
        sep |= ok & ((dq.min(axis=1) > dp.max(axis=1) + slack) |
                     (dq.max(axis=1) < dp.min(axis=1) - slack))
    return sep


PAIRS_PER_STEP = 1 << 15  # pairs per vectorised step between budget ticks


def _in_steps(fn, *arrays):
    """``fn(*arrays)`` on slices of PAIRS_PER_STEP rows with a budget tick before each
    (every test here is row by row, so the result is the same), concatenated; ``fn``
    returns an array or a tuple of arrays."""
    n = len(arrays[0])
    if n <= PAIRS_PER_STEP:
        return fn(*arrays)
    parts = []
    for first in range(0, n, PAIRS_PER_STEP):
        budget.tick("the curve intersection subdivision")
        parts.append(fn(*(a[first:first + PAIRS_PER_STEP] for a in arrays)))
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate(x) for x in zip(*parts))
    return np.concatenate(parts)


def _chord(p):
    d = p[:, -1] - p[:, 0]
    return np.hypot(d[:, 0], d[:, 1])


def _flat(p, rel=1e-3):
    """Control polygon within rel * chord of its chord."""
    chord = p[:, -1] - p[:, 0]
    length = np.hypot(chord[:, 0], chord[:, 1])
    n = np.stack([-chord[:, 1], chord[:, 0]], axis=1) / np.where(length > 0, length, 1.0)[:, None]
    d = np.abs(np.einsum("nkd,nd->nk", p - p[:, :1], n)).max(axis=1)
    return (length > 0) & (d <= rel * length)


def _newton_update(s, t, ds, dt):
    """One damped Newton step on local parameters (singular rows stay put, steps are kept
    near the piece); ``done`` when every step is below rounding."""
    ds = np.where(np.isfinite(ds), ds, 0.0)
    dt = np.where(np.isfinite(dt), dt, 0.0)
    s = np.clip(s + ds, -0.5, 1.5)
    t = np.clip(t + dt, -0.5, 1.5)
    return s, t, bool(np.all((np.abs(ds) < 1e-15) & (np.abs(dt) < 1e-15)))


def _residual(A, B, ia, ib, s, t):
    """Distance between A(s) and B(t) per pair."""
    pa = A.derivs(ia, s, 0)[0]
    pb = B.derivs(ib, t, 0)[0]
    return np.hypot(*(pa - pb).T)


def _newton_cross(A, B, ia, ib, s, t, iters=30):
    """Newton on A(s) - B(t) = 0 (local piece parameters); returns s, t, residual."""
    for _ in range(iters):
        pa, da = A.derivs(ia, s, 1)
        pb, db = B.derivs(ib, t, 1)
        wa = A.brk[ia + 1] - A.brk[ia]
        wb = B.brk[ib + 1] - B.brk[ib]
        ja, jb = da * wa[:, None], -db * wb[:, None]  # d/ds local
        F = pa - pb
        det = ja[:, 0] * jb[:, 1] - ja[:, 1] * jb[:, 0]
        with np.errstate(all="ignore"):
            ds = -(F[:, 0] * jb[:, 1] - F[:, 1] * jb[:, 0]) / det
            dt = -(ja[:, 0] * F[:, 1] - ja[:, 1] * F[:, 0]) / det
        s, t, done = _newton_update(s, t, ds, dt)
        if done:
            break
    return s, t, _residual(A, B, ia, ib, s, t)


def _newton_tangent(A, B, ia, ib, s, t, iters=40):
    """Newton on [A' x B' = 0, (A - B) . A' = 0]: the touching point of two curves."""
    for _ in range(iters):
        pa, da, dda = A.derivs(ia, s, 2)
        pb, db, ddb = B.derivs(ib, t, 2)
        wa = (A.brk[ia + 1] - A.brk[ia])[:, None]
        wb = (B.brk[ib + 1] - B.brk[ib])[:, None]
        da, dda = da * wa, dda * wa * wa
        db, ddb = db * wb, ddb * wb * wb
        D = pa - pb
        g1 = da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0]
        g2 = np.einsum("nd,nd->n", D, da)
        j11 = dda[:, 0] * db[:, 1] - dda[:, 1] * db[:, 0]
        j12 = da[:, 0] * ddb[:, 1] - da[:, 1] * ddb[:, 0]
        j21 = np.einsum("nd,nd->n", da, da) + np.einsum("nd,nd->n", D, dda)
        j22 = -np.einsum("nd,nd->n", db, da)
        det = j11 * j22 - j12 * j21
        with np.errstate(all="ignore"):
            ds = -(g1 * j22 - g2 * j12) / det
            dt = -(j11 * g2 - j21 * g1) / det
        s, t, done = _newton_update(s, t, ds, dt)
        if done:
            break
    return s, t, _residual(A, B, ia, ib, s, t)


def _chord_start(pa, pb):
    """Local parameters (alpha, beta) in [0, 1] of the crossing of the two chords."""
    p0, p1 = pa[:, 0], pa[:, -1]
    q0, q1 = pb[:, 0], pb[:, -1]
    d1, d2, r = p1 - p0, q1 - q0, q0 - p0
    det = d1[:, 0] * (-d2[:, 1]) - d1[:, 1] * (-d2[:, 0])
    with np.errstate(all="ignore"):
        al = (r[:, 0] * (-d2[:, 1]) - r[:, 1] * (-d2[:, 0])) / det
        be = (d1[:, 0] * r[:, 1] - d1[:, 1] * r[:, 0]) / det
    al = np.where(np.isfinite(al), np.clip(al, 0, 1), 0.5)
    be = np.where(np.isfinite(be), np.clip(be, 0, 1), 0.5)
    return al, be


def _solve_pairs(A, B, ca, cb, ia, ib, sa, ta, sb, tb, tol, max_depth, touching=None):
    """Batched subdivision of piece pairs; see the module docstring.

    ca, cb: (n, k, 3) homogeneous sub-pieces; ia, ib: their original piece; [sa, ta],
    [sb, tb]: their local parameter ranges within that piece. ``touching``: bool per
    pair, True when the two pieces are neighbours of one curve sharing an end (A's end
    ``ta == 1`` with B's start ``sb == 0``, in curve order): such a pair is dropped once
    the union of both is monotone. Returns (piece_a, s, piece_b, t, tangential, limited)
    with local parameters."""
    found = []
    limited = False
    rational = A.rational or B.rational
    scale = max(A.scale, B.scale)
    small_len = 1e-7 * scale
    unique = np.zeros(len(ca), bool)
    if touching is None:
        touching = np.zeros(len(ca), bool)
    for depth in range(max_depth + 1):
        budget.tick("the curve intersection subdivision")
        if len(ca) == 0:
            break
        pa, pb = _in_steps(lambda a, b: (_cart(a), _cart(b)), ca, cb)
        keep = ~_in_steps(_separated, pa, pb)
        if touching.any():
            # neighbours meeting only at their shared end: union monotone, nothing else
            h = np.concatenate([_hodograph(pa, rational), _hodograph(pb, rational)], axis=1)
            both = _cone(h)[0]
            keep &= ~(touching & both)
        sel = np.flatnonzero(keep)
        ca, cb, ia, ib, sa, ta, sb, tb = (x[sel] for x in (ca, cb, ia, ib, sa, ta, sb, tb))
        unique, touching, pa, pb = unique[sel], touching[sel], pa[sel], pb[sel]
        if len(ca) == 0:
            break
        cone_a = _in_steps(lambda p: _cone(_hodograph(p, rational)), pa)
        cone_b = _in_steps(lambda p: _cone(_hodograph(p, rational)), pb)
        unique |= _cones_disjoint(cone_a, cone_b) & ~touching
        flat = _flat(pa) & _flat(pb)
        tiny = depth >= max_depth - 1
        go = unique & (flat | tiny)
        if go.any():
            g = np.flatnonzero(go)
            al, be = _chord_start(pa[g], pb[g])
            s0 = sa[g] + (ta[g] - sa[g]) * al
            t0 = sb[g] + (tb[g] - sb[g]) * be
            s, t, res = _newton_cross(A, B, ia[g], ib[g], s0, t0)
            slack_a = 1e-12 + 1e-9 * (ta[g] - sa[g])
            slack_b = 1e-12 + 1e-9 * (tb[g] - sb[g])
            inside = ((s >= sa[g] - slack_a) & (s <= ta[g] + slack_a) &
                      (t >= sb[g] - slack_b) & (t <= tb[g] + slack_b))
            ok = inside & (res <= max(tol, 64 * EPS * scale))
            found.append((ia[g][ok], s[ok], ib[g][ok], t[ok], np.zeros(int(ok.sum()), bool)))
        # pieces too short to be told apart from rounding: touching-point candidates
        small = ~go & ~unique & (_chord(pa) <= small_len) & (_chord(pb) <= small_len)
        over = 4 * int((~go & ~small).sum()) > MAX_PAIRS
        last = depth == max_depth or over
        if last:
            limited = limited or bool(np.any(~go & ~small))
            # out of budget (curves overlapping along an arc): stop, flagged; at the
            # depth bound the survivors are tangency candidates
            small = small if over else ~go
        if small.any():
            g = np.flatnonzero(small)
            s, t, res = _newton_tangent(A, B, ia[g], ib[g], 0.5 * (sa[g] + ta[g]),
                                        0.5 * (sb[g] + tb[g]))
            w_a, w_b = ta[g] - sa[g], tb[g] - sb[g]
            inside = ((s >= sa[g] - 2 * w_a) & (s <= ta[g] + 2 * w_a) &
                      (t >= sb[g] - 2 * w_b) & (t <= tb[g] + 2 * w_b) &
                      (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))
            ok = inside & (res <= tol)
            found.append((ia[g][ok], s[ok], ib[g][ok], t[ok], np.ones(int(ok.sum()), bool)))
        if last:
            break
        go |= small
        sp = np.flatnonzero(~go)
        ca, cb, ia, ib = ca[sp], cb[sp], ia[sp], ib[sp]
        sa, ta, sb, tb, unique, touching = (x[sp] for x in (sa, ta, sb, tb, unique, touching))
        la, ra = split_half(ca, 0)
        lb, rb = split_half(cb, 0)
        ma, mb = 0.5 * (sa + ta), 0.5 * (sb + tb)
        ca = np.concatenate([la, la, ra, ra])
        cb = np.concatenate([lb, rb, lb, rb])
        ia, ib = np.tile(ia, 4), np.tile(ib, 4)
        sa, ta = np.concatenate([sa, sa, ma, ma]), np.concatenate([ma, ma, ta, ta])
        sb, tb = np.concatenate([sb, mb, sb, mb]), np.concatenate([mb, tb, mb, tb])
        unique = np.tile(unique, 4)
        # only the child pair (right part of A, left part of B) still shares the end
        n = len(sp)
        touching = np.concatenate([np.zeros(2 * n, bool), touching, np.zeros(n, bool)])
    if not found:
        z = np.zeros(0)
        return z.astype(int), z, z.astype(int), z, np.zeros(0, bool), limited
    out = [np.concatenate(x) for x in zip(*found)]
    return out[0], out[1], out[2], out[3], out[4], limited


def _result(A, B, pa, s, pb, t, tang, limited, self_pairs=False):
    """Solutions (piece, local parameter) of both curves as an ``Intersections``, in curve
    parameters, sorted, duplicates merged."""
    u = A.param(pa, np.clip(s, 0, 1))
    v = B.param(pb, np.clip(t, 0, 1))
    # on a closed curve both ends are one point: report it at the start
    for C, x in ((A, u), (B, v)):
        if C.closed and not self_pairs:
            span = C.brk[-1] - C.brk[0]
            x[x >= C.brk[-1] - 1e-9 * span] = C.brk[0]
    if self_pairs:
        u, v = np.minimum(u, v), np.maximum(u, v)
    params = np.stack([u, v], axis=1).reshape(-1, 2)
    order = np.lexsort((params[:, 1], params[:, 0]))
    params, tang = params[order], tang[order]
    # one intersection may be found by neighbouring pairs, or twice (transversal and
    # tangential): merge those closer than a tolerance in both parameters (sorted by s,
    # a duplicate is within `merge` of a kept solution among the few just before it)
    span = max(A.brk[-1] - A.brk[0], B.brk[-1] - B.brk[0])
    merge = 1e-9 * span
    flags = tang.astype(bool).copy()
    keep = np.ones(len(params), bool)
    for lag in range(1, 4):
        if len(params) <= lag:
            break
        same = np.all(np.abs(params[lag:] - params[:-lag]) <= merge, axis=1)
        same &= keep[:-lag]
        flags[:-lag] |= same & flags[lag:]
        keep[lag:] &= ~same
    params, flags = params[keep], flags[keep]
    # a touching point is blurred by rounding over ~sqrt(eps) of the parameters: a
    # transversal solution found that close to it is the same point
    blur = 1e-7 * span
    near = np.zeros(len(params), bool)
    for i in np.flatnonzero(flags)[:1000]:
        near |= ~flags & np.all(np.abs(params - params[i]) <= blur, axis=1)
    params, flags = params[~near], flags[~near]
    points = _points(A, params[:, 0]) if len(params) else np.zeros((0, 2))
    return Intersections(params, points, flags, limited)


def _points(C, t):
    piece = np.clip(np.searchsorted(C.brk, t, side="right") - 1, 0, len(C.brk) - 2)
    return C.derivs(piece, C.local(piece, t), 0)[0]


def _check_pairs(pairs, pieces, what):
    """Refuse an all-pairs start too large for the work budget: each pair holds both
    pieces' coefficients (order x dim) and about 16 numbers of bookkeeping."""
    per_pair = 8.0 * (2 * int(np.prod(pieces.shape[1:])) + 16)
    budget.check(per_pair * pairs, f"{what} of {pairs:,} piece pairs",
                 "raise the tolerance (fewer pieces) or the work budget")


def intersect(curve_a, curve_b, tol=1e-9, max_depth=MAX_DEPTH):
    """All parameter pairs (s, t) with curve_a(s) = curve_b(t), for planar curves
    (rational allowed, positive weights); see the module docstring and
    ``Intersections``. Transversal intersections are solved to machine precision;
    tangential ones (touching curves) are accepted when the curves come within ``tol``
    (absolute, in the curves' units) of each other at the touching point."""
    _check_planar(curve_a, "curve_a")
    _check_planar(curve_b, "curve_b")
    A, B = _Curve(curve_a), _Curve(curve_b)
    na, nb = len(A.pieces), len(B.pieces)
    _check_pairs(na * nb, A.pieces, "an intersection test")
    i, j = np.meshgrid(np.arange(na), np.arange(nb), indexing="ij")
    i, j = i.ravel(), j.ravel()
    zeros, ones = np.zeros(i.size), np.ones(i.size)
    out = _solve_pairs(A, B, A.pieces[i], B.pieces[j], i, j, zeros, ones, zeros.copy(),
                       ones.copy(), float(tol), max_depth)
    return _result(A, B, *out)


def _monotone_pieces(C, max_depth=30):
    """Cut each Bezier piece until its tangent cone is pointed (the piece is monotone in
    some direction, so it cannot meet itself). Returns (coefs, piece, s0, s1) in curve
    order."""
    c = C.pieces
    piece = np.arange(len(c))
    s0, s1 = np.zeros(len(c)), np.ones(len(c))
    done = []
    for depth in range(max_depth + 1):
        budget.tick("cutting a curve into monotone pieces")
        ok = _cone(_hodograph(_cart(c), C.rational))[0] | (depth == max_depth)
        done.append((c[ok], piece[ok], s0[ok], s1[ok]))
        if ok.all():
            break
        sel = ~ok
        left, right = split_half(c[sel], 0)
        m = 0.5 * (s0[sel] + s1[sel])
        c = np.concatenate([left, right])
        piece = np.tile(piece[sel], 2)
        s0, s1 = np.concatenate([s0[sel], m]), np.concatenate([m, s1[sel]])
    c, piece, s0, s1 = (np.concatenate(x) for x in zip(*done))
    order = np.lexsort((s0, piece))
    return c[order], piece[order], s0[order], s1[order]


def self_intersections(curve, tol=1e-9, max_depth=MAX_DEPTH):
    """All parameter pairs t1 < t2 with curve(t1) = curve(t2) for a planar curve (3.4);
    the trivial meeting of a piece with its neighbours at shared parameters, and of the
    two ends of a closed curve, is excluded. Returns ``Intersections``."""
    _check_planar(curve, "curve")
    C = _Curve(curve)
    c, piece, s0, s1 = _monotone_pieces(C)
    n = len(c)
    _check_pairs(n * (n - 1) // 2, c, "a self-intersection test")
    i, j = np.triu_indices(n, 1)
    # neighbours along the curve share an end; so do the ends of a closed curve
    (lo, hi), = curve.domain
    closed = C.closed
    touching = j == i + 1
    wrap = closed & (i == 0) & (j == n - 1)
    # a wrap pair touches with B's end (t = 1) at A's start: swap roles for the test
    ii = np.where(wrap, j, i)
    jj = np.where(wrap, i, j)
    touching = touching | wrap
    pa, s_a, pb, s_b, tang, limited = _solve_pairs(
        C, C, c[ii], c[jj], piece[ii], piece[jj], s0[ii], s1[ii], s0[jj], s1[jj],
        float(tol), max_depth, touching)
    u = C.param(pa, np.clip(s_a, 0, 1))
    v = C.param(pb, np.clip(s_b, 0, 1))
    span = C.brk[-1] - C.brk[0]
    trivial = np.abs(u - v) <= 1e-9 * span
    if closed:
        trivial |= (np.minimum(u, v) <= lo + 1e-9 * span) & (np.maximum(u, v) >= hi - 1e-9 * span)
    keep = ~trivial
    return _result(C, C, pa[keep], s_a[keep], pb[keep], s_b[keep], tang[keep], limited,
                   self_pairs=True)
