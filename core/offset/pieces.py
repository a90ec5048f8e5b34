"""One knot configuration of the spline being offset, in Bézier form (thesis 2.1, 3.1).

The offset iterations (Alg. 3.1, 3.2) evaluate the working spline at its node values,
rebuild its Bézier pieces after every perturbation step and insert knots where the
error bound is too large. Everything that depends on the knots alone is computed once
per configuration in :class:`_KnotConfiguration`; the operators are banded (local extraction,
Oslo knot insertion), so memory stays linear in the number of coefficients.

Shapes: a coefficient array is ``(n_0[, n_1], D)``; per axis a local extraction
operator is ``loc`` (S, k, k) with ``first`` (S,), the first coefficient under each of
the S pieces; flattened Bézier pieces are ``(P, k_0[, k_1], D)``, one row per piece
(patch), P = S_0 [* S_1], with ``box`` (P, nvar, 2) their parameter boxes and ``span``
(P, nvar) their indices into the per-axis ``breaks``.
"""
from functools import lru_cache

import numpy as np

from .. import budget
from ..spline import basis as _basis
from ..spline import bezier as _bez


def _span_blossoms(knots, mu, args):
    """Blossoms on knot spans: weights (m, J, p + 1) with which the polynomial on span
    ``mu[i]`` of a degree-p spline evaluates its blossom at ``args[i, j]`` (p values) as
    weights @ coefs[mu[i] - p : mu[i] + 1].

    The row vector R_1(x_1) ... R_p(x_p) of the B-spline matrix form (the Oslo
    recursion of ``basis.refinement_matrix``), vectorised over spans and argument sets;
    loops over the degree only. Knot intervals of zero length get weight 0 (they only
    occur for parameters outside the span)."""
    m, J, p = args.shape
    if p == 0:
        return np.ones((m, J, 1))
    # the knots around each span, once: K[:, p - 1 + i] = knots[mu + i], i = 1 - p .. p
    K = knots[mu[:, None] + np.arange(1 - p, p + 1)][:, None, :]          # (m, 1, 2p)
    alpha = None
    for r in range(1, p + 1):
        lo, hi = K[..., p - r:p], K[..., p:p + r]                        # (m, 1, r)
        width = hi - lo
        w = args[:, :, r - 1:r] - lo                                    # (m, J, r)
        # w / width, 0 where the width is 0 (only for parameters outside the span)
        w = np.divide(w, width, out=np.zeros_like(w), where=width > 0)
        if alpha is None:           # r = 1: alpha = 1
            new = np.empty((m, J, 2))
            new[..., :1] = 1.0 - w
            new[..., 1:] = w
        else:
            new = np.empty((m, J, r + 1))
            new[..., :r] = alpha * (1.0 - w)
            new[..., r] = 0.0
            new[..., 1:] += alpha * w
        alpha = new
    return alpha


def _local_extraction(knots, order, breaks):
    """Local Bézier extraction of one knot vector onto ``breaks`` (its breakpoints, or a
    refinement of them): ``(loc (S, k, k), first (S,))`` with piece e's Bernstein
    coefficients loc[e] @ coefs[first[e] : first[e] + k].

    Coefficient j of the piece on [a, b] is the blossom f(a^(k-1-j), b^j) of the
    polynomial on the knot span holding [a, b] (``_span_blossoms``)."""
    p = order - 1
    a, b = breaks[:-1], breaks[1:]
    mu = _basis.find_spans(knots, order, a)
    j = np.arange(order)[:, None]
    r = np.arange(1, p + 1)[None, :]
    args = np.where(r <= p - j, a[:, None, None], b[:, None, None])     # (S, k, p)
    return _span_blossoms(knots, mu, args), mu - p


def _gather(coefs, first, k, axis):
    """coefs[first[e] : first[e] + k] along ``axis`` for every e: axis -> (S, k)."""
    index = first[:, None] + np.arange(k)
    return np.take(coefs, index, axis=axis)


def _insert_banded(knots, order, coefs, axis, values):
    """Knot insertion (Oslo algorithm, the banded form of ``basis.refinement_matrix``):
    ``(new_knots, new_coefs)``; new coefficient j is the blossom at t_{j+1} ... t_{j+p}
    of the new knots t (``_span_blossoms``); memory linear in the number of
    coefficients."""
    t, mu, alpha = _insertion_plan(np.asarray(knots, float).tobytes(), order,
                                   np.asarray(values, float).ravel().tobytes())
    p = order - 1
    moved = np.moveaxis(coefs, axis, 0)
    local = _gather(moved, mu - p, order, 0)            # (n_new, k, ...)
    out = np.einsum("jl,jl...->j...", alpha, local)
    return t.copy(), np.moveaxis(out, 0, axis)   # the plan's knots stay read-only


def _frozen(*arrays):
    for a in arrays:
        a.setflags(write=False)
    return arrays


# Knot plans: what depends on the knots alone, cached by the knot vectors (as the
# algebra caches its plans): repeated offsets of one geometry (other distances or
# tolerances, a live preview) and the tangent check of the first knot configuration
# reuse them. Entries are read-only arrays.
@lru_cache(maxsize=128)
def _insertion_plan(knots_b, order, values_b):
    """``_insert_banded``'s knot-only part: (new knots t, span mu, blossom weights
    alpha (n_new, k)) of inserting ``values`` into ``knots``."""
    knots, values = np.frombuffer(knots_b), np.frombuffer(values_b)
    t = _basis.merge_knots(knots, values)
    n_new = len(t) - order
    p = order - 1
    j = np.arange(n_new)
    mu = _basis.find_spans(knots, order, t[j])
    args = t[j[:, None] + np.arange(1, p + 1)][:, None, :]                # (n_new, 1, p)
    alpha = _span_blossoms(knots, mu, args)[:, 0]
    return _frozen(t, mu, alpha)


@lru_cache(maxsize=128)
def _extraction_plan(knots_b, order, breaks_b):
    """``_local_extraction`` cached by the knot vector and the breaks."""
    return _frozen(*_local_extraction(np.frombuffer(knots_b), order,
                                      np.frombuffer(breaks_b)))


EXTRACT_CHUNK = 1 << 20  # gathered coefficients per chunk of the second extraction pass


def _extract(coefs, locs, firsts):
    """Flattened Bézier pieces (P, k..., D) of a coefficient array (n_0[, n_1], D) from
    per-axis local extraction operators."""
    if len(locs) == 1:
        local = _gather(coefs, firsts[0], locs[0].shape[2], 0)      # (S, k_local, D)
        return np.einsum("sjl,sld->sjd", locs[0], local)
    (lu, lv), (fu, fv) = locs, firsts
    local = _gather(coefs, fu, lu.shape[2], 0)                      # (Su, k, nv, D)
    out = np.einsum("sjl,slnd->sjnd", lu, local)                    # (Su, ku, nv, D)
    budget.tick("the offset's Bezier pieces")  # each pass is over every piece
    local = _gather(out, fv, lv.shape[2], 2)                        # (Su, ku, Sv, k, D)
    # (Su, Sv, ku, kv, D) in chunks of u-spans, the time limit looked at between them: on
    # a fine grid this one einsum took over a second (a fuzz offset 1.5 s past its limit);
    # einsum sums each output coefficient alone, so the chunks give the same values
    rows = max(1, EXTRACT_CHUNK // max(1, local[0].size))
    parts = []
    for start in range(0, len(local), rows):
        if start:
            budget.tick("the offset's Bezier pieces")
        parts.append(np.einsum("tjl,sktld->stkjd", lv, local[start:start + rows]))
    out = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return out.reshape((-1,) + out.shape[2:])


def _piece_boxes(breaks):
    """Boxes (P, nvar, 2) and span indices (P, nvar) of the tensor grid of pieces over
    per-axis ``breaks``, u-major (the order of ``_extract``)."""
    nvar = len(breaks)
    if nvar == 1:   # curves: no grid to build
        brk = breaks[0]
        return np.stack([brk[:-1], brk[1:]], axis=-1)[:, None, :], \
            np.arange(len(brk) - 1)[:, None]
    counts = [len(b) - 1 for b in breaks]
    idx = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"),
                   axis=-1).reshape(-1, nvar)
    box = np.stack([np.stack([breaks[a][idx[:, a]], breaks[a][idx[:, a] + 1]], axis=-1)
                    for a in range(nvar)], axis=1)
    return box, idx


def _pieces(spline):
    """Flattened Bézier pieces of ``spline``: ``(pieces (P, k..., D), breaks, box, span)``
    (local extraction, memory linear in the number of coefficients)."""
    breaks = [_basis.breakpoints(k, o) for k, o in zip(spline.knots, spline.orders)]
    locs, firsts = zip(*[_extraction_plan(k.tobytes(), o, b.tobytes())
                         for k, o, b in zip(spline.knots, spline.orders, breaks)])
    box, span = _piece_boxes(breaks)
    return _extract(spline.coefs, locs, firsts), breaks, box, span


def _knot_difference(refined, knots):
    """The knot values (with multiplicity) that ``refined`` has beyond ``knots``."""
    values, counts = np.unique(refined, return_counts=True)
    # knot vectors are sorted: the multiplicities are differences of insertion points
    have = np.searchsorted(knots, values, side="right") - np.searchsorted(knots, values)
    return np.repeat(values, counts - have)


class _KnotConfiguration:
    """Everything about one knot configuration of ``work`` that the iterations reuse:
    the local Bézier extraction operators per axis (``loc`` (S_a, k_a, k_a), ``first``
    (S_a,)), the pieces' boxes and spans, the node values, the local basis weights at the
    nodes, and the distance's pieces on the same breaks."""

    def __init__(self, work, dist):
        if dist.spline is None:
            # everything but the distance depends on the knots alone: a cached plan
            plan = _configuration_plan(tuple(k.tobytes() for k in work.knots),
                                       tuple(work.orders))
            self.__dict__.update(plan.__dict__)
            one = np.ones((self.count,) + (1,) * self.nvar)
            self.dn, self.dw = one * dist.value, one
            return
        self._setup(work.knots, work.orders, dist)

    def _setup(self, knots, orders, dist):
        """The configuration of the knot vectors ``knots`` (per axis) of the given
        ``orders``, and of the distance ``dist`` (None: constant, not set)."""
        self.nvar = len(knots)
        self.loc, self.first, self.orders, self.breaks = [], [], [], []
        self.dloc, self.dfirst = [], []
        for axis in range(self.nvar):
            k, o = knots[axis], orders[axis]
            brk = _basis.breakpoints(k, o)
            if dist is not None:
                dk, do = dist.spline.knots[axis], dist.spline.orders[axis]
                brk = np.union1d(brk, _basis.breakpoints(dk, do))
                loc, first = _local_extraction(dk, do, brk)
                self.dloc.append(loc)
                self.dfirst.append(first)
            loc, first = _extraction_plan(k.tobytes(), o, brk.tobytes())
            self.loc.append(loc)
            self.first.append(first)
            self.orders.append(o)
            self.breaks.append(brk)
        self.counts = [len(b) - 1 for b in self.breaks]
        self.box, self.span = _piece_boxes(self.breaks)
        self.nodes = tuple(_basis.greville(k, o) for k, o in zip(knots, orders))
        self.node_basis = [self.basis(a, t) for a, t in enumerate(self.nodes)]
        self.node_slopes = [self.basis(a, t, 1) for a, t in enumerate(self.nodes)]
        self.count = int(np.prod(self.counts))
        if dist is not None:
            flat = _extract(dist.spline.coefs, self.dloc, self.dfirst)
            self.dn = flat[..., 0]
            self.dw = flat[..., 1] if dist.spline.rational else np.ones_like(flat[..., 0])

    def basis(self, axis, t, deriv=0):
        """Local B-spline basis weights (or their first derivatives) of ``axis`` at
        parameters ``t``: ``(weights (m, k), first (m,))``, through the Bernstein bases
        of the pieces holding the parameters (derivatives by eq. 2.1)."""
        t = np.asarray(t, float)
        brk = self.breaks[axis]
        k = self.orders[axis]
        piece = np.clip(np.searchsorted(brk, t, side="right") - 1, 0, len(brk) - 2)
        a, b = brk[piece], brk[piece + 1]
        s = (t - a) / (b - a)
        if deriv == 0:
            bern = _bez.bernstein(k, s)
        else:
            low = _bez.bernstein(k - 1, s) if k > 1 else np.zeros((len(t), 0))
            bern = np.zeros((len(t), k))
            bern[:, 1:] += low
            bern[:, :-1] -= low
            bern *= ((k - 1) / (b - a))[:, None]
        return np.einsum("mj,mjl->ml", bern, self.loc[axis][piece]), self.first[axis][piece]

    def _at(self, axis, t, der):
        """``basis(axis, t, der)``, taken from the node bases when t are the nodes."""
        if t is self.nodes[axis]:
            return (self.node_basis if der == 0 else self.node_slopes)[axis]
        return self.basis(axis, t, der)

    def grid(self, coefs, params, derivs=None):
        """Tensor-grid values of a coefficient array (n_0[, n_1], D) at per-axis
        parameters, with optional per-axis derivative orders (0 or 1)."""
        derivs = derivs or (0,) * self.nvar
        val = coefs
        if self.nvar == 1:
            t, der = params[0], derivs[0]
            weights, first = self._at(0, t, der)
            local = _gather(val, first, self.orders[0], 0)               # (m, k, D)
            return np.einsum("mk,mkd->md", weights, local)
        for axis, (t, der) in enumerate(zip(params, derivs)):
            weights, first = self._at(axis, t, der)
            local = _gather(val, first, self.orders[axis], axis)   # axis -> (m, k)
            local = np.moveaxis(local, (axis, axis + 1), (0, 1))
            val = np.moveaxis(np.einsum("mk,mk...->m...", weights, local), 0, axis)
        return val

    def pieces(self, coefs):
        """Flattened Bézier pieces of a coefficient array (n_0[, n_1], D): (P, k..., D)."""
        return _extract(coefs, self.loc, self.first)

    def at_nodes(self, coefs):
        """Values of a coefficient array (n_0[, n_1], ...) at the node grid."""
        return self.grid(coefs, self.nodes)



@lru_cache(maxsize=64)
def _configuration_plan(knots_b, orders):
    """The knot-only part of a :class:`_KnotConfiguration` (constant distance: no
    distance pieces), cached by the knot vectors; its arrays are read-only."""
    plan = _KnotConfiguration.__new__(_KnotConfiguration)
    plan._setup([np.frombuffer(kb) for kb in knots_b], list(orders), None)
    _frozen(plan.box, plan.span, *plan.nodes, *plan.breaks,
            *[a for pair in plan.node_basis + plan.node_slopes for a in pair])
    return plan
