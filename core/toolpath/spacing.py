"""The squared iso-distance Δ²(t) between two isocurves of a surface (Def. 5.4, eq. 5.1),
as exact Bernstein coefficients, batched over many isocurve pairs (the kernel of Alg. 5.1).

The surface is held as a *running net*: its coefficients in Bézier form along the running
parameter t (the one an isocurve varies), one block per knot span, and B-spline form
along the fixed parameter s. An *item* is an isocurve pair (s1, s2) over a sub-interval
[a, b] (local, in [0, 1]) of one running piece. For each item, C1(t) = S(t, s1) and
C2(t) = S(t, s2) restricted to [a, b] are Bézier curves (blossoms of the piece), and

- polynomial S: Δ² = ‖C1 − C2‖², the Bernstein product of the difference with itself
  (eq. 2.12-2.13), degree 2p;
- rational S (C_i = X_i / w_i): Δ² = ‖X1 w2 − X2 w1‖² / (w1 w2)², numerator N and
  denominator W both of degree 4p with W's coefficients positive, so
  min N_j / W_j ≤ Δ² ≤ max N_j / W_j (the rational hull property) and Δ² − δ² has the
  sign of N − δ² W.

This is the same symbolic object ``dot(subtract(C1, C2), subtract(C1, C2))`` of
``core.algebra`` builds (tests/core/test_toolpath_isocurves.py checks it pointwise); here
it is formed for hundreds of pairs in one numpy pass, which Alg. 5.1's recursion needs.
Shapes: items are arrays of length N; coefficient rows are (N, K).
"""
import numpy as np

from .. import budget
from ..spline import Spline, basis, bezier


class RunningNet:
    """A surface seen along one running direction: Bézier pieces in the running
    parameter (``pieces`` (P, k, n_f, D)), B-spline in the fixed one. With
    ``fixed_bezier`` (Alg. 5.1's nets) the fixed parameter is in Bézier form too; without
    it (the offsets the passes are flattened on, with many knots) only the running
    parameter is refined, which is cheaper and keeps n_f small (the same surface)."""

    def __init__(self, surface, running_axis, fixed_bezier=True):
        if not isinstance(surface, Spline) or surface.nvar != 2 or surface.dim != 3:
            raise ValueError("surface must be a 3-D Spline surface (two parameters)")
        if surface.rational and not np.all(surface.weights > 0):
            raise ValueError("surface has non-positive weights")
        s = surface if running_axis == 0 else Spline.trusted(
            surface.knots[::-1], np.swapaxes(surface.coefs, 0, 1), surface.rational)
        if fixed_bezier:
            bez = s.to_bezier()
        else:
            bez = s.clamped()
            k, o = bez.knots[0], bez.orders[0]
            values, counts = basis.distinct_interior(k, o)
            extra = np.repeat(values, np.maximum(0, max(o - 1, 1) - counts))
            if extra.size:
                bez = bez.refine(0, basis.merge_knots(k, extra))
        k0, order = bez.knots[0], bez.orders[0]
        self.breaks = basis.breakpoints(k0, order)
        mu = np.searchsorted(k0, self.breaks[:-1], side="right") - 1
        index = (mu - (order - 1))[:, None] + np.arange(order)[None, :]
        self.pieces = bez.coefs[index]  # (P, k, n_f, D)
        self.fixed_knots, self.fixed_order = bez.knots[1], bez.orders[1]
        self.fixed_domain = bez.domain[1]
        self.running_domain = bez.domain[0]
        self.rational = surface.rational
        self.order = order
        self.surface = surface
        self.running_axis = running_axis
        lo, hi = surface.coef_bounds()
        self.size = float(np.linalg.norm(hi - lo))
        self._known = [np.zeros(0), np.zeros(0, int), np.zeros((0, self.fixed_order))]

    def _fixed_basis(self, values):
        """``basis.local_basis`` of the fixed parameter at sorted distinct ``values``,
        remembered across calls: Alg. 5.1's levels meet the same isocurves again and
        again (each pair's ends are earlier curves), and the basis is per value."""
        known = self._known
        at = np.searchsorted(known[0], values)
        found = at < len(known[0])
        found[found] = known[0][at[found]] == values[found]
        if not found.all():
            new = values[~found]
            spans, B = basis.local_basis(self.fixed_knots, self.fixed_order, new)
            merged = [np.concatenate([old, add]) for old, add in zip(known, (new, spans, B))]
            order = np.argsort(merged[0], kind="stable")
            known = self._known = [m[order] for m in merged]
            at = np.searchsorted(known[0], values)
        return known[1][at], known[2][at]

    def global_t(self, piece, local):
        b = self.breaks
        return b[piece] + (b[piece + 1] - b[piece]) * local

    def isocurve_pieces(self, fixed, piece, a, b):
        """Homogeneous Bézier coefficients (N, k, D) of S(·, fixed) on [a, b] of ``piece``.
        The fixed-parameter basis is evaluated once per distinct value (items share
        their isocurves)."""
        fixed = np.clip(np.asarray(fixed, dtype=float), *self.fixed_domain)
        values, inverse = np.unique(fixed, return_inverse=True)
        # only the order fixed-parameter functions that are non-zero (local support)
        spans, B = self._fixed_basis(values)  # (m,), (m, o)
        cols = (spans - (self.fixed_order - 1))[inverse, None] + np.arange(self.fixed_order)
        rows = self.pieces[np.asarray(piece)[:, None], :, cols]  # (N, o, k, D)
        full = np.einsum("nf,nfkd->nkd", B[inverse], rows)
        return restrict(full, a, b)


def restrict(coefs, a, b):
    """Bézier rows (N, k, D) on [0, 1] restricted to local [a, b] (exact: blossoms
    B(a^(p-j), b^j) give the j-th new coefficient)."""
    N, k, _ = coefs.shape
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if k == 1 or (np.all(a == 0.0) and np.all(b == 1.0)):
        return coefs
    p = k - 1
    j = np.arange(k)
    args = np.where(np.arange(p)[None, None, :] < (p - j)[None, :, None],
                    a[:, None, None], b[:, None, None])  # (N, k, p)
    zeros = np.zeros(N * k)
    w = bezier.blossom_weights(zeros, zeros + 1.0, args.reshape(N * k, p))
    return np.einsum("njk,nkd->njd", w.reshape(N, k, k), coefs)


def restrict_rows(coefs, a, b):
    """``restrict`` of only the rows whose [a, b] is not the whole [0, 1] (the others are
    kept as they are, which restricting them would give: their blossom weights are 0 and
    1), in a new array."""
    part = np.flatnonzero((a != 0.0) | (b != 1.0))
    if part.size == len(coefs):
        return restrict(coefs, a, b)
    out = coefs.copy()
    if part.size:
        out[part] = restrict(coefs[part], a[part], b[part])
    return out


_FORMS = {}


def _forms():
    if not _FORMS:
        dot3 = np.zeros((3, 3, 1))
        dot3[np.arange(3), np.arange(3), 0] = 1.0
        cross_w = np.zeros((4, 4, 3))  # X1 w2 - X2 w1 from homogeneous (X1, w1), (X2, w2)
        for e in range(3):
            cross_w[e, 3, e] = 1.0
            cross_w[3, e, e] = -1.0
        ww = np.zeros((4, 4, 1))
        ww[3, 3, 0] = 1.0
        _FORMS.update(dot3=dot3, cross_w=cross_w, ww=ww)
    return _FORMS


def squared_spacing(net, s1, s2, piece, a, b):
    """Δ² of the items as (N, W): numerator and positive denominator coefficient rows
    (N, K); W is all ones for a polynomial surface (Def. 5.4, eq. 5.1)."""
    n = len(np.atleast_1d(s1))
    both = np.concatenate
    H = net.isocurve_pieces(both([s1, s2]), both([piece, piece]), both([a, a]), both([b, b]))
    H1, H2 = H[:n], H[n:]
    budget.tick("certifying the pass spacing")  # isocurves, then products, of every item
    f = _forms()
    if not net.rational:
        D = H1 - H2
        num = bezier.product(D, D, f["dot3"])[..., 0]
        return num, np.ones_like(num)
    X = bezier.product(H1, H2, f["cross_w"])
    w = bezier.product(H1, H2, f["ww"])
    return bezier.product(X, X, f["dot3"])[..., 0], bezier.product(w, w)[..., 0]


def hull(num, den):
    """Rational hull enclosure (lo, hi) of each row of N / W."""
    ratio = num / den
    return ratio.min(axis=1), ratio.max(axis=1)


def evaluate_rows(rows, t):
    """Values of Bernstein rows (N, K) at local t (N,)."""
    return bezier.evaluate(rows, t)


_GAUSS = np.polynomial.legendre.leggauss(16)


def lengths(net, fixed, piece, a, b):
    """Arc lengths of the isocurve pieces (16-point Gauss-Legendre on each item; the
    integrand is the speed of a polynomial or rational Bézier piece)."""
    H = net.isocurve_pieces(fixed, piece, a, b)
    if H.shape[0] == 0:
        return np.zeros(0)
    x, wq = _GAUSS
    t = 0.5 * (x + 1.0)
    k = H.shape[1]
    B = bezier.bernstein(k, t)  # (q, k)
    dB = (k - 1) * (np.pad(bezier.bernstein(k - 1, t), ((0, 0), (1, 0)))
                    - np.pad(bezier.bernstein(k - 1, t), ((0, 0), (0, 1)))) if k > 1 else 0 * B
    val = np.einsum("qk,nkd->nqd", B, H)
    der = np.einsum("qk,nkd->nqd", dB, H)
    if net.rational:
        w, dw = val[..., 3:], der[..., 3:]
        der = (der[..., :3] * w - val[..., :3] * dw) / w ** 2
    speed = np.linalg.norm(der[..., :3], axis=-1)  # d/d(local)
    return 0.5 * (speed @ wq)  # d/ds of the restricted piece already holds its width


class StackedNets:
    """The running nets of many surfaces of one kind (same running and fixed orders, all
    rational or none) as one array, so that Alg. 5.1 handles the isocurve pairs of all of
    them in one pass per recursion level (issue 15's batches of problems).

    ``pieces`` (ΣP, k, n_f, D): every net's running pieces, global piece index (nets with
    fewer fixed coefficients are padded with zeros, never read); ``piece_surface`` and
    ``first_piece`` map between global pieces and surfaces; ``breaks_lo``/``breaks_hi``
    the running interval of each global piece; the fixed knot vectors as rows of one
    array padded with +inf (the span search counts knots <= s, which padding does not
    change). Every row computed here equals the lone net's bit for bit."""

    def __init__(self, nets):
        first = nets[0]
        self.nets = nets
        self.order, self.fixed_order, self.rational = first.order, first.fixed_order, \
            first.rational
        counts = np.array([len(n.breaks) - 1 for n in nets])
        self.first_piece = np.r_[0, np.cumsum(counts)[:-1]]
        self.piece_surface = np.repeat(np.arange(len(nets)), counts)
        n_f = max(n.pieces.shape[2] for n in nets)
        shape = first.pieces.shape
        self.pieces = np.zeros((counts.sum(), shape[1], n_f, shape[3]))
        width = max(len(n.fixed_knots) for n in nets)
        self.knots = np.full((len(nets), width), np.inf)
        for i, n in enumerate(nets):
            lo = self.first_piece[i]
            self.pieces[lo:lo + counts[i], :, :n.pieces.shape[2]] = n.pieces
            self.knots[i, :len(n.fixed_knots)] = n.fixed_knots
        self.n_fixed = np.array([len(n.fixed_knots) - self.fixed_order for n in nets])
        self.fixed_lo = np.array([n.fixed_domain[0] for n in nets])
        self.fixed_hi = np.array([n.fixed_domain[1] for n in nets])
        self.breaks_lo = np.concatenate([n.breaks[:-1] for n in nets])
        self.breaks_hi = np.concatenate([n.breaks[1:] for n in nets])

    def global_t(self, piece, local):
        """``RunningNet.global_t`` of global pieces (the same arithmetic)."""
        lo = self.breaks_lo[piece]
        return lo + (self.breaks_hi[piece] - lo) * local

    def isocurve_rows(self, surface, fixed, piece):
        """Homogeneous Bézier coefficients (N, k, D) of S_surface(·, fixed) on the whole
        global ``piece``: the fixed-parameter B-spline basis (Cox-de Boor,
        ``basis.local_basis`` on the surface's own knot row) contracted with the net."""
        fixed = np.minimum(np.maximum(fixed, self.fixed_lo[surface]), self.fixed_hi[surface])
        o = self.fixed_order
        row = self.knots[surface]
        # find_spans: searchsorted(knots, s, 'right') - 1 is the count of knots <= s, less 1
        spans = np.count_nonzero(row <= fixed[:, None], axis=1) - 1
        spans = np.minimum(np.maximum(spans, o - 1), self.n_fixed[surface] - 1)
        B = _span_basis(row, o, fixed, spans)
        cols = (spans - (o - 1))[:, None] + np.arange(o)
        return np.einsum("nf,nfkd->nkd", B, self.pieces[piece[:, None], :, cols])


def _span_basis(knots, order, t, spans):
    """``basis.local_basis`` (Cox-de Boor, the same operations in the same order, so the
    same values bit for bit) with one knot row per parameter, ``knots`` (N, L). On a
    non-empty span every denominator covers the span and is positive, so the guards
    against 0/0 (an error state switched per degree, the larger cost at small N) are not
    needed; they are checked instead."""
    rows = np.arange(len(t))[:, None]
    values = np.ones((t.size, 1))
    for r in range(1, order):
        left = t[:, None] - knots[rows, spans[:, None] + 1 - np.arange(r, 0, -1)]
        right = knots[rows, spans[:, None] + np.arange(1, r + 1)] - t[:, None]
        denom = left + right
        if not np.all(denom > 0):
            raise ValueError("fixed knot vector has an empty span under a parameter")
        term = values / denom
        new = np.zeros((t.size, r + 1))
        new[:, :r] += right * term
        new[:, 1:] += left * term
        values = new
    return values


def squared_spacing_rows(H1, H2, rational):
    """Δ² (eq. 5.1) of isocurve pairs given as Bézier rows H1, H2 (N, k, D) on the same
    intervals: (numerator, denominator) coefficient rows, the denominator None for a
    polynomial surface (it is 1). The Bernstein products (eq. 2.12) run as einsum with a
    fixed summation order, so each row's coefficients are the same bit for bit whatever
    else is in the batch (a BLAS product rounds a row differently with the batch's size)."""
    N, k, _ = H1.shape
    A = bezier.product_weights(k, k)  # (k*k, 2k - 1)
    if not rational:
        D = H1 - H2
        G = np.einsum("nid,njd->nij", D, D).reshape(N, k * k)
        return np.einsum("nm,mK->nK", G, A), None
    X = (H1[:, :, None, :3] * H2[:, None, :, 3:]
         - H2[:, :, None, :3] * H1[:, None, :, 3:])  # X1 w2 - X2 w1, (N, k, k, 3)
    X = np.einsum("nme,mK->nKe", X.reshape(N, k * k, 3), A)
    w = np.einsum("nm,mK->nK", (H1[:, :, None, 3] * H2[:, None, :, 3]).reshape(N, k * k), A)
    K = 2 * k - 1
    A2 = bezier.product_weights(K, K)
    num = np.einsum("nm,mL->nL", np.einsum("nie,nje->nij", X, X).reshape(N, K * K), A2)
    den = np.einsum("nm,mL->nL", (w[:, :, None] * w[:, None, :]).reshape(N, K * K), A2)
    return num, den


def hull_rows(num, den):
    """``hull`` with den None meaning 1."""
    ratio = num if den is None else num / den
    return ratio.min(axis=1), ratio.max(axis=1)


def lengths_rows(H, a, b, rational):
    """``lengths`` of whole-piece isocurve rows H (N, k, D) restricted to [a, b], with
    row-exact kernels (einsum): each length is the same bit for bit in any batch."""
    H = restrict_rows(H, a, b)
    if H.shape[0] == 0:
        return np.zeros(0)
    wq = _GAUSS[1]
    B, dB = _gauss_bases(H.shape[1])
    val = np.einsum("qk,nkd->nqd", B, H)
    der = np.einsum("qk,nkd->nqd", dB, H)
    if rational:
        w, dw = val[..., 3:], der[..., 3:]
        der = (der[..., :3] * w - val[..., :3] * dw) / w ** 2
    speed = np.linalg.norm(der[..., :3], axis=-1)
    return 0.5 * np.einsum("nq,q->n", speed, wq)


_GAUSS_BASES = {}


def _gauss_bases(k):
    """Bernstein values and derivatives of order k at the 16 Gauss points on [0, 1]."""
    if k not in _GAUSS_BASES:
        t = 0.5 * (_GAUSS[0] + 1.0)
        B = bezier.bernstein(k, t)
        dB = (k - 1) * (np.pad(bezier.bernstein(k - 1, t), ((0, 0), (1, 0)))
                        - np.pad(bezier.bernstein(k - 1, t), ((0, 0), (0, 1)))) if k > 1 \
            else 0 * B
        _GAUSS_BASES[k] = (B, dB)
    return _GAUSS_BASES[k]
