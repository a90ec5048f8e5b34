"""B-spline basis functions, knot vectors and knot refinement.

Conventions (kept everywhere in ``core``):
- ``knots``: 1-D float array of length ``n + order``; ``n`` coefficients.
- ``degree = order - 1``; the domain is ``[knots[degree], knots[n]]``.
- Parameters are evaluated by the Cox-de Boor triangle, vectorised over samples (a loop
  over the degree only), which is stable at any degree (no power basis).
"""
import numpy as np

from .. import budget


def as_knots(knots):
    knots = np.asarray(knots, dtype=float).ravel()
    if knots.size and np.any(np.diff(knots) < 0):
        raise ValueError("knot vector must be non-decreasing")
    if not np.all(np.isfinite(knots)):
        raise ValueError("knot vector has non-finite values")
    return knots


def find_spans(knots, order, t):
    """Span index ``mu`` per parameter with ``knots[mu] <= t < knots[mu+1]``,
    restricted to ``degree <= mu <= n-1`` so the domain end maps into the last span."""
    n = len(knots) - order
    mu = np.searchsorted(knots, t, side="right") - 1
    return np.minimum(np.maximum(mu, order - 1), n - 1)  # np.clip, less call overhead


def local_basis(knots, order, t, spans=None):
    """Non-zero basis values at ``t`` (shape (N,)): array (N, order), column ``i`` is
    ``B_{mu-degree+i}``; returns ``(spans, values)``."""
    t = np.asarray(t, dtype=float).ravel()
    if spans is None:
        spans = find_spans(knots, order, t)
    values = np.ones((t.size, 1))
    for r in range(1, order):
        # knots left/right of the span, one row per sample
        left = t[:, None] - knots[spans[:, None] + 1 - np.arange(r, 0, -1)]
        right = knots[spans[:, None] + np.arange(1, r + 1)] - t[:, None]
        denom = left + right
        with np.errstate(divide="ignore", invalid="ignore"):
            term = np.where(denom != 0, values / np.where(denom != 0, denom, 1.0), 0.0)
        new = np.zeros((t.size, r + 1))
        new[:, :r] += right * term
        new[:, 1:] += left * term
        values = new
    return spans, values


def basis_matrix(knots, order, t):
    """Dense basis matrix (N, n) with ``B_j(t_i)`` at row i."""
    n = len(knots) - order
    budget.check(8.0 * np.size(t) * n, f"a basis matrix of {np.size(t):,} x {n:,}",
                 "fewer samples or control points")
    spans, values = local_basis(knots, order, t)
    mat = np.zeros((values.shape[0], n))
    cols = spans[:, None] - (order - 1) + np.arange(order)
    np.put_along_axis(mat, cols, values, axis=1)
    return mat


def multiplicity(knots, value, tol=0.0):
    return int(np.count_nonzero(np.abs(knots - value) <= tol))


def distinct_interior(knots, order):
    """Distinct knot values strictly inside the domain and their multiplicities."""
    n = len(knots) - order
    lo, hi = knots[order - 1], knots[n]
    values, counts = np.unique(knots, return_counts=True)
    inside = (values > lo) & (values < hi)
    return values[inside], counts[inside]


def breakpoints(knots, order):
    """Distinct knot values in the closed domain (piece boundaries)."""
    n = len(knots) - order
    lo, hi = knots[order - 1], knots[n]
    values = np.unique(knots)
    return values[(values >= lo) & (values <= hi)]


def is_clamped(knots, order):
    n = len(knots) - order
    return bool(np.all(knots[:order] == knots[order - 1]) and np.all(knots[n:] == knots[n]))


def refinement_band(old_knots, order, new_knots):
    """Oslo algorithm, banded: ``(start, alpha)`` with new coefficient j equal to
    ``sum_l alpha[j, l] * old[start[j] + l]`` (alpha (n_new, order), start (n_new,))
    when ``new_knots`` refines ``old_knots`` (every old knot kept with at least its
    multiplicity). Row j is the discrete B-spline alpha_j = R_1(t_{j+1}) ... R_p(t_{j+p})
    (Lyche-Moerken): at most ``order`` non-zeros, in the columns ``mu_j - p .. mu_j`` of
    the span mu_j of t_j, so memory is linear in the new coefficients. Vectorised over
    the new coefficients; loops over the degree only."""
    tau, t = old_knots, new_knots
    n_new = len(t) - order
    p = order - 1
    budget.tick("a knot refinement")  # loops that refine again and again stop in time
    budget.check(8.0 * 3 * n_new * order,
                 f"a knot refinement of {n_new:,} coefficients (order {order})",
                 "raise the tolerance or the work budget")
    mu = find_spans(tau, order, t[:n_new])
    # t_j == tau_mu with the right end: mu chosen in [p, n_old-1] already
    alpha = np.ones((n_new, 1))
    if p == 0:
        return mu, alpha
    if n_new * p * (p + 1) // 2 <= ALL_LEVELS_AT_ONCE:
        return mu - p, _oslo_all_levels(tau, t, mu, n_new, p, alpha)
    j = np.arange(n_new)
    for r in range(1, p + 1):
        # a round costs n_new * r: at a high degree (a squared twist of order 133, 25,345
        # coefficients: 12 s) one call outlasts the time limit by far, so tick per round
        if r > 1:
            budget.tick("a knot refinement")
        x = t[j + r][:, None]
        i = np.arange(1, r + 1)[None, :]
        hi = tau[mu[:, None] + i]
        lo = tau[mu[:, None] + i - r]
        d = hi - lo
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(d > 0, (x - lo) / np.where(d > 0, d, 1.0), 0.0)
        new = np.zeros((n_new, r + 1))
        new[:, :r] += alpha * (1.0 - w)
        new[:, 1:] += alpha * w
        alpha = new
    return mu - p, alpha


ALL_LEVELS_AT_ONCE = 1 << 18  # weights (n_new × p(p+1)/2) small enough to build at once


def _oslo_all_levels(tau, t, mu, n_new, p, alpha):
    """:func:`refinement_band`'s rows for a low degree: the weights of every level at once
    (level r, column i = 1..r blends with w = (t_{j+r} - tau_{mu+i-r}) / (tau_{mu+i} -
    tau_{mu+i-r}), from the knots near mu gathered once, tau[mu + q], q = 1 - p .. p); the
    levels then only combine. The same numbers as the level-by-level loop, bit for bit."""
    level, hi_col, lo_col, start = _oslo_pairs(p)
    near = tau[mu[:, None] + np.arange(1 - p, p + 1)[None, :]]
    x = t[np.arange(n_new)[:, None] + level[None, :]]
    hi = near[:, hi_col]
    lo = near[:, lo_col]
    d = hi - lo
    positive = d > 0  # zero-length knot spans weigh nothing (no division by 0)
    w_all = np.where(positive, (x - lo) / np.where(positive, d, 1.0), 0.0)
    keep_all = 1.0 - w_all
    for r in range(1, p + 1):
        w = w_all[:, start[r - 1]:start[r]]
        new = np.empty((n_new, r + 1))
        new[:, :r] = alpha * keep_all[:, start[r - 1]:start[r]]
        new[:, r] = 0.0
        new[:, 1:] += alpha * w
        alpha = new
    return alpha


def _oslo_pairs(p):
    """Index tables of ``refinement_band``'s weights for degree p: per (level r, column
    i <= r) pair, r, the columns of tau[mu + i] and tau[mu + i - r] among the gathered
    knots tau[mu + 1 - p .. mu + p], and where each level's pairs start."""
    level = np.repeat(np.arange(1, p + 1), np.arange(1, p + 1))
    start = np.concatenate([[0], np.cumsum(np.arange(1, p + 1))])
    i = np.arange(len(level)) - start[level - 1] + 1
    return level, i + p - 1, i - level + p - 1, start


def apply_band(start, alpha, coefs, axis=0):
    """``coefs`` refined along ``axis`` by a band from :func:`refinement_band`: the
    sum over the band (``order`` terms, in column order) of gathered coefficient rows;
    no dense matrix."""
    moved = np.moveaxis(np.asarray(coefs, dtype=float), axis, 0)
    k = alpha.shape[1]
    budget.check(8.0 * 2 * len(start) * (moved[0].size if moved.ndim > 1 else 1),
                 f"a refined coefficient array of {len(start):,} rows",
                 "raise the tolerance or the work budget")
    weights = alpha.reshape(alpha.shape + (1,) * (moved.ndim - 1))
    out = weights[:, 0] * moved[start]
    for l in range(1, k):
        budget.tick("a knot refinement")  # order terms of len(start) rows each
        out += weights[:, l] * moved[start + l]
    return np.moveaxis(out, 0, axis)


def refinement_matrix(old_knots, order, new_knots):
    """Oslo algorithm: the dense matrix A (n_new, n_old) with new_coefs = A @ old_coefs
    (:func:`refinement_band` scattered into it; prefer the band, whose size does not
    grow with n_old)."""
    n_old = len(old_knots) - order
    n_new = len(new_knots) - order
    budget.check(8.0 * n_new * n_old, f"a knot refinement matrix of {n_new:,} x {n_old:,}",
                 "raise the tolerance or the work budget")
    start, alpha = refinement_band(old_knots, order, new_knots)
    mat = np.zeros((n_new, n_old))
    cols = start[:, None] + np.arange(order)
    np.put_along_axis(mat, cols, alpha, axis=1)
    return mat


def merge_knots(knots, values):
    """Knot vector with ``values`` inserted (sorted)."""
    return np.sort(np.concatenate([knots, np.asarray(values, dtype=float).ravel()]))


def greville(knots, order):
    """Node values (Greville abscissae), the parameter each coefficient 'belongs' to."""
    n = len(knots) - order
    p = order - 1
    if p == 0:
        return 0.5 * (knots[:n] + knots[1:n + 1])
    idx = np.arange(n)[:, None] + np.arange(1, p + 1)[None, :]
    return knots[idx].mean(axis=1)


def clamped_knots(lo, hi, order, interior=()):
    """Clamped knot vector on [lo, hi] with the given interior knots."""
    interior = np.asarray(interior, dtype=float).ravel()
    return np.concatenate([np.full(order, lo), np.sort(interior), np.full(order, hi)])


def uniform_knots(lo, hi, order, n):
    """Clamped knot vector with uniformly spaced simple interior knots for n coefs."""
    count = n - order
    if count < 0:
        raise ValueError(f"{n} coefficients cannot carry order {order}")
    interior = np.linspace(lo, hi, count + 2)[1:-1]
    return clamped_knots(lo, hi, order, interior)
