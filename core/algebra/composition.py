"""Exact composition f(g(t)) of a spline with a curve (thesis 6.2).

Composition (6.2, ``compose``) splits the inner curve where it crosses the outer spline's
knot lines (one batched Bernstein root isolation over all (curve piece, knot line) pairs
of both directions, ``bezier.roots_split``) and composes the Bernstein bases of each
patch with each curve piece (``bezier.composed_bases``: one matrix product per degree),
contracted with the patches in two batched matrix products (``bezier.composed_patch``),
all sub-pieces at once, and reduced to the minimal knot vector by one gather and one
small product (copies and the few blended dual functionals); the knot-dependent parts
(levels, extraction blocks, reduction rows) are cached plans (``composition_plans``).
Cubic uv-curve on the bicubic 8x8 (bench_algebra; interleaved medians on a busy
machine, numpy 1.26): 0.29 ms warm (0.38 before issue 15's pass; 0.8-1.1 ms with
per-step Bernstein products and ``bezier.roots``), order 19, exact to 6e-16; 0.53 ms
for a new curve each call (its reduction plan built; 0.92 before); cold 1.19 ms (1.92
before), every plan and degree table built again. Of the cold figure 0.7-0.75 ms (numpy
1.26; numpy 2: ~0.38 of ~0.76) is the warm path itself on cold CPU caches
(bench_algebra's "caches churned" line: plans cached, 2000 small arrays allocated and
freed before each call), so the plans' own cost is ~0.3-0.4 ms; cold < 0.5 ms needs far fewer numpy calls on the warm path (each
1-10 us warm, more on cold caches), not only cheaper plans.

Shapes follow ``core.spline`` (coefficients ``(n_0[, n_1], D)``, homogeneous with the
weight last when rational) and ``core.spline.bezier`` (piece batches ``(N, k_0[, k_1], C)``).
``compose`` is re-exported by ``core.algebra`` and ``core``.
"""
import numpy as np

from ..spline import bezier as _bez
from .checks import _check_weights, _make, _require_spline
from .composition_plans import (_compose_inner, _compose_outer, _compose_reduction,
                                _half_basis)
from .plans import _kb
from .products import _pieces_of


# ------------------------------------------------------------- composition
def compose(f, g, minimal=True):
    """Exact composition f(g(t)) (6.2).

    ``f``: a spline of k parameters (a surface, k = 2, or a curve, k = 1); ``g``: a curve
    (polynomial or rational) of dimension k whose values lie in f's domain. The result is
    a curve over g's domain, of degree d * (m_0 + ... ) for g of degree d and f of degrees
    m_a (Table 6.1), rational when f or g is.

    g is split where it crosses f's knot lines (the roots of g_a(t) - knot w(t) for all
    pieces and knot lines of every axis in one batch, ``bezier.roots_split``: sub-interval
    isolation and Newton, full Bernstein subdivision ``bezier.roots`` for tangencies and
    multiple roots); on each piece the Bernstein basis of f's patch is composed with the
    piece through the recursion B^r_i(c) = (w - c) B^{r-1}_i + c B^{r-1}_{i-1} (eq.
    6.2/6.3 in homogeneous form, ``bezier.composed_bases``, batched over all pieces and
    axes), then contracted with the patch's coefficients (``bezier.composed_patch``).
    ``minimal`` reduces the knot vector to the continuity guaranteed by f and g at each
    break (min of both); otherwise the result is in C0 Bezier form.
    A curve that leaves f's domain raises ValueError (with the parameter where it does)."""
    _require_spline(f, "compose")
    _require_spline(g, "compose")
    if g.nvar != 1:
        raise ValueError(f"compose: the inner spline must be a curve, got {g.nvar} parameters")
    if g.dim != f.nvar:
        raise ValueError(f"compose: the inner curve is {g.dim}-D but the outer spline has "
                         f"{f.nvar} parameter(s)")
    if f.nvar > 2:
        raise ValueError(f"compose: the outer spline must be a curve or a surface, got "
                         f"{f.nvar} parameters")
    _check_weights(f, "compose")
    _check_weights(g, "compose")
    k = f.nvar
    go = g.orders[0]
    d = go - 1
    gbreaks, ext, c_g, tol_t = _compose_inner(_kb(g.knots[0]), go)
    ghi = gbreaks[-1]
    outer = _compose_outer(tuple(_kb(x) for x in f.knots), f.orders)
    levels, lev, lev_cont, lev_axis, offs, dlo, dhi, fpl, blocks = outer[:9]
    lev_atol, lo_limit, hi_limit, last_span = outer[9:]
    G = ext.apply(g.coefs).reshape(-1, go, g.coefs.shape[-1])  # (S, go, Dg)
    S = G.shape[0]
    # --- crossings of g_a(t) with the knot lines (and domain ends) of f, all axes and
    # pieces at once: batch (piece, level) of the coefficients of g_a - level * w
    ga = G[:, :, lev_axis]  # (S, go, L)
    if g.rational:
        W = G[..., -1]
        batch = ga - lev * W[:, :, None]
        atol = lev_atol * np.max(np.abs(W))  # (L,)
    else:
        batch = ga - lev
        atol = lev_atol
    touch = (np.minimum.reduce(batch, axis=1) <= atol) & (
        np.maximum.reduce(batch, axis=1) >= -atol)
    pi, li = touch.nonzero()
    owner, r = _bez.roots_split(batch[pi, :, li], atol[li], unique=False)
    # --- breaks: g's own breaks with its continuity, plus the crossings
    piece = pi[owner]
    t_r = gbreaks[piece] + r * (gbreaks[piece + 1] - gbreaks[piece])
    c_r = lev_cont[li[owner]]
    t_all = np.concatenate([gbreaks, t_r])
    c_all = np.concatenate([c_g, c_r])
    # stable sort by t: g's own breaks first among equal values
    order_idx = np.argsort(t_all, kind="stable")
    t_all, c_all = t_all[order_idx], c_all[order_idx]
    new_group = np.empty(len(t_all), dtype=bool)
    new_group[0] = True
    np.greater(t_all[1:] - t_all[:-1], tol_t, out=new_group[1:])
    breaks = t_all[new_group]  # first of each group: g's own break when there is one
    if len(breaks) == len(t_all):
        cont = c_all
    else:
        cont = np.minimum.reduceat(c_all, np.flatnonzero(new_group))
    breaks[-1] = ghi  # the domain end stays exact
    # --- g's pieces on the new breaks: blossoms of the original pieces (exact splits)
    M = len(breaks) - 1
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    src_piece = np.minimum(np.maximum(gbreaks.searchsorted(mids, side="right") - 1, 0),
                           S - 1)
    a0, a1 = gbreaks[src_piece], gbreaks[src_piece + 1]
    s0 = (breaks[:-1] - a0) / (a1 - a0)
    s1 = (breaks[1:] - a0) / (a1 - a0)
    if d > 0:
        # coefficient r of a sub-piece: the blossom at d - r arguments s0 and r at s1
        Gs = np.matmul(_bez.split_weights(s0, s1, go), G[src_piece])
    else:
        Gs = G[src_piece]
    # --- patch of f under every sub-piece (from its midpoint)
    mid = _half_basis(go) @ Gs  # (M, Dg)
    if g.rational:
        Ws = Gs[..., -1]
        mid = mid[:, :k] / mid[:, -1:]
    bad = (mid < lo_limit) | (mid > hi_limit)
    if np.logical_or.reduce(bad, axis=None):
        a = int(np.argmax(bad.any(axis=0)))
        i = int(np.argmax(bad[:, a]))
        raise ValueError(
            f"compose: the curve leaves the outer spline's domain on axis {a}: "
            f"g({mids[i]:.6g}) = {mid[i, a]:.6g} outside [{dlo[a]}, {dhi[a]}]")
    spans = np.empty((k, M), dtype=int)
    for a in range(k):
        np.subtract(levels[a].searchsorted(mid[:, a], side="right"), 1, out=spans[a])
    np.maximum(spans, 0, out=spans)
    np.minimum(spans, last_span, out=spans)
    if blocks is not None:
        # only the patches under the sub-pieces: E_u[span_u] C E_v[span_v]^T
        Df = f.coefs.shape[-1]
        X = np.matmul(blocks[0][spans[0]], f.coefs.reshape(f.coefs.shape[0], -1))
        if k == 2:
            X = X.reshape(M, f.orders[0], f.coefs.shape[1], Df)
            P = np.matmul(blocks[1][spans[1]][:, None], X)  # (M, k_0, k_1, Df)
        else:
            P = X
    else:
        F = _pieces_of(f.coefs, fpl, f.orders)  # (prod S_a, k.., Df)
        flat = spans[0]
        if k == 2:
            flat = flat * (len(levels[1]) - 1) + spans[1]
        P = F[flat]  # (M, k_0[, k_1], Df)
    out_rational = f.rational or g.rational
    if g.rational and not f.rational:
        P = np.concatenate([P, np.ones(P.shape[:-1] + (1,))], axis=-1)
    # --- composed Bernstein bases per axis, U_a (M, m_a d + 1, m_a + 1), by the recursion
    # B^r_i = (w - c) B^{r-1}_i + c B^{r-1}_{i-1} (c = g_a mapped to [0, 1] of the patch,
    # homogeneous); axes of equal order share the batch
    idx = offs[:k, None] + spans
    lo, hi = lev[idx].T, lev[idx + 1].T  # (M, k)
    XY = np.empty((k, M, go, 2))  # (w - c, c) per axis and sub-piece
    if g.rational:
        Wk = Ws[:, :, None]
        cbar = (Gs[:, :, :k] - lo[:, None, :] * Wk) / (hi - lo)[:, None, :]  # (M, go, k)
        XY[..., 1] = cbar.transpose(2, 0, 1)
        np.subtract(Ws[None], XY[..., 1], out=XY[..., 0])
    else:
        cbar = (Gs[:, :, :k] - lo[:, None, :]) / (hi - lo)[:, None, :]
        XY[..., 1] = cbar.transpose(2, 0, 1)
        np.subtract(1.0, XY[..., 1], out=XY[..., 0])
    if k == 1 or f.orders[0] == f.orders[1]:
        B = _bez.composed_bases(XY.reshape(k * M, go, 2), f.orders[0])
        bases = [B[a * M:(a + 1) * M] for a in range(k)]
    else:
        bases = [_bez.composed_bases(XY[a], f.orders[a]) for a in range(k)]
    # --- contract with the patch coefficients: sum_ij P_ij U_i(t) V_j(t)
    if k == 2:
        R = _bez.composed_patch(bases[0], bases[1], P)  # (M, T, Df)
    else:
        R = np.matmul(bases[0], P)
    order = R.shape[1]
    D = order - 1
    mults = np.minimum(np.maximum(D - cont[1:-1], 1), D + 1)
    if not minimal:
        mults = np.maximum(mults, max(D, 1))
    knots, index, blend, blend_cols, blend_w = _compose_reduction(
        breaks.tobytes(), order, mults.astype(int).tobytes())
    Rf = R.reshape(M * order, -1)
    coefs = Rf[index]  # the copy rows (every row, the blends overwritten below)
    if blend.size:
        coefs[blend] = np.matmul(blend_w[:, None, :], Rf[blend_cols])[:, 0]
    knots = knots.copy()
    return _make([knots], coefs, out_rational)
