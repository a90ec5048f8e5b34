"""Cubic Hermite pieces and the choice of their two tangent speeds (sec. 6.1, line (1) of
Alg. 6.1).

A cubic piece on the source interval [t0, t1] (local parameter v) interpolates the end
points and the end tangent directions; of its twelve degrees of freedom two are left, the
speeds a, b of the end tangents (sec. 6.1):

    B = [P0, P0 + a T0 / 3, P3 - b T1 / 3, P3],   T0 = C'(t0) (t1 - t0),  T1 = C'(t1) (t1 - t0)

a = b = 1 is the source's own speed (the thesis' choice). The thesis names optimising the
speeds as open; here they minimise the largest distance from samples of the source to
the cubic by Lawson's iteratively re-weighted least squares with tangent-distance steps
(``fit``), and a reparametrisation phi of the cubic follows the foot points, so that the
parametric proof of ``distance`` measures nearly the distance itself. The samples only
*choose* the speeds and phi; the error is then proven by ``distance``. Everything runs
on the rows of ``distance.Rows`` (a cubic's overlaps with the source pieces), batched
over all rows of all cubics.

Shapes: G pieces, P rows, K + 2 nodes per row; ends (G, dim); cubics (G, 4, dim);
speeds (G, 2); phi (P, 8).
"""
from functools import lru_cache

import numpy as np

from ..spline import bezier
from . import scaled

# Speeds are relative to the source's. Beyond this range the cubic's parametrisation
# strays so far from the source's (s(v) ~ 1 - sqrt(1 - v) near a slow end) that no
# polynomial phi follows it and the parametric proof turns loose; on the random test
# curves the range also gives fewer pieces than (0.05, 20).
SPEED_RANGE = (0.2, 5.0)
_SAMPLES = np.sin(0.5 * np.pi * np.linspace(-1.0, 1.0, 26)[1:-1]) * 0.5 + 0.5  # Chebyshev-like
_NODES = np.concatenate([[0.0], _SAMPLES, [1.0]])   # a row's samples and its ends
_LAWSON_STEPS = 4   # tangent-distance steps converge fast; more do not lower the counts
_FOOT_STEPS = 3     # Newton steps for the foot points when the speeds are fixed


def cubics(p0, tan0, p3, tan1, speeds):
    """Control points (G, 4, dim) of the Hermite cubics with the given speeds (G, 2)."""
    a, b = speeds[:, :1], speeds[:, 1:]
    return np.stack([p0, p0 + a * tan0 / 3.0, p3 - b * tan1 / 3.0, p3], axis=1)


def _power_form(ctrl):
    """Power-basis coefficients (4, G, 1, dim) of cubics ctrl (G, 4, dim): B(s) =
    c0 + c1 s + c2 s² + c3 s³ (cheap to evaluate with two derivatives by Horner)."""
    p0, p1, p2, p3 = (ctrl[:, i, None, :] for i in range(4))
    return (p0, 3.0 * (p1 - p0), 3.0 * (p2 - 2.0 * p1 + p0),
            p3 - 3.0 * p2 + 3.0 * p1 - p0)


def _reparametrisation_rows(order):
    """The least-squares rows (order − 2, K) mapping s − s_0 B_0(v) − s_1 B_last(v) at
    the samples v to the inner Bernstein coefficients of phi = [s_0, m_1, ...,
    m_(order−2), s_1] (the normal equations of the Bernstein basis at the fixed samples,
    solved once), with the end basis columns B_0, B_last (K,)."""
    basis = bezier.bernstein(order, _SAMPLES)
    inner = basis[:, 1:-1]                                    # (K, order − 2)
    return np.linalg.solve(inner.T @ inner, inner.T), basis[:, 0], basis[:, -1]


# phi of order 8 follows the foot points closely enough that the parametric bound is
# within a few per cent of the distance (``_reparametrisation``).
_PHI_ORDER = 8
_PHI_ROWS, _PHI_FIRST, _PHI_LAST = _reparametrisation_rows(_PHI_ORDER)
_PHI_CUBIC_ROWS, _PHI_CUBIC_FIRST, _PHI_CUBIC_LAST = _reparametrisation_rows(4)
_PHI_BASIS = bezier.bernstein(_PHI_ORDER, _SAMPLES)                   # (K, order)
_PHI_RAISE = bezier.elevation_matrix(4, _PHI_ORDER - 4).T             # (4, order), eq. 2.9


@lru_cache(maxsize=32)
def _node_bases(order):
    """Bernstein bases (K + 2, order) and (K + 2, order − 1) at the row nodes: values
    and first derivatives of a row from its coefficients in one product each."""
    return (bezier.bernstein(order, _NODES), bezier.bernstein(max(order - 1, 1), _NODES))


def dot(a, b):
    """Component sums Σ_d a_d b_d over the last axis (a few ufuncs: a reduction over a
    short axis costs more than the arithmetic)."""
    out = a[..., 0] * b[..., 0]
    for d in range(1, a.shape[-1]):
        out = out + a[..., d] * b[..., d]
    return out


def _source_nodes(source, rows):
    """Source points and d/dv (P, K + 2, dim) at the nodes of each row, from the row's
    restricted coefficients (quotient rule when rational)."""
    hom = rows.hom
    n = hom.shape[1]
    values, slopes = _node_bases(n)
    val = values @ hom
    der = slopes @ ((n - 1) * np.diff(hom, axis=1)) if n > 1 else np.zeros_like(val)
    if source.rational:
        w = val[..., -1:]
        c = val[..., :-1] / w
        dc = (der[..., :-1] - c * der[..., -1:]) / w
    else:
        c, dc = val, der
    return c, dc / (rows.v1 - rows.v0)[:, None, None]


def _per_cubic(values, rows, ufunc=np.add):
    """Row values (P, ...) combined per cubic (G, ...) by ``ufunc`` (rows are grouped
    by cubic)."""
    return values if rows.single else ufunc.reduceat(values, rows.first, axis=0)


def fit(source, rows, optimise=True, reparametrize=True):
    """The Hermite cubics (G, 4, dim) of the pieces of ``rows`` (``distance.Rows``),
    their speeds (G, 2), and the approximant of each row (P, 3 m − 2, dim): the cubic
    composed with the row's reparametrisation phi (``reparametrize``), or else the
    cubics themselves (G, 4, dim), compared at phi(v) = v.

    Everything runs on the rows' nodes (K + 2 per row, its ends included), batched over
    all rows; sums over a cubic's samples gather its rows (``_per_cubic``).

    Speeds, with ``optimise``: Lawson's iteratively re-weighted least squares towards the
    minimax error over the samples C_k of the source. The cubic is affine in (a, b),
    B(s) = B_0(s) + a U(s) + b V(s) with U = beta1 T0 / 3, V = −beta2 T1 / 3 (beta the
    cubic Bernstein basis), so each step is a 2 x 2 solve per cubic, batched; the weights
    are then scaled by the residual norms. Which error is fitted follows the proof:
    - with ``reparametrize`` (the distance is proven against B(phi(v))), the geometric
      distance: the residual at the foot points s_k of the C_k on the cubic, projected
      normal to the cubic there (the tangent-distance step; fitting the tangential part
      as well only drags the foot points along and converges at a crawl), then one
      Newton step moves the s_k to the foot points of the new cubic;
    - without it (the plain parametric proof), the parametric error C_k − B(v_k).
    A tiny ridge towards a = b = 1 keeps a piece with a vanishing end tangent (a cusp)
    well posed. Without ``optimise``: a = b = 1, the source's speed (the thesis' choice).

    Reparametrisation phi_j of row j (``_reparametrisation``), fitted to the foot points
    on that row alone: where a cubic spans several source pieces, the source's
    parametrisation has a kink in its higher derivatives at each knot between them, and
    so has the foot-point map s(v); one polynomial phi cannot follow it (a 72° arc of
    the circle across its double knot: 4.8e-4 against a distance of 6.6e-5), piecewise
    ones can. Each phi_j stays in [0, 1] (its Bernstein coefficients clipped, the
    convex hull), the rows' phi_j join continuously (the same foot point at a break on
    both sides) and run from 0 at the cubic's start to 1 at its end: together they map
    [0, 1] onto [0, 1], B(phi(v)) runs over the whole cubic piece, and the proof of
    ``distance`` bounds the distance both ways."""
    owner, first, last = rows.owner, rows.first, rows.last
    c, dc = _source_nodes(source, rows)                           # (P, K + 2, dim)
    p0, p3 = c[first, 0], c[last, -1]
    tan0, tan1 = dc[first, 0], dc[last, -1]                       # d/dv: C'(t) (t1 − t0)
    g = len(first)
    s = rows.v0[:, None] + _NODES * (rows.v1 - rows.v0)[:, None]   # (P, K + 2)
    speeds = np.ones((g, 2))
    if optimise:
        steps = _LAWSON_STEPS
    else:
        steps = _FOOT_STEPS if reparametrize else 0
    chord = p3 - p0
    columns = np.stack([tan0, -tan1], axis=1) / 3.0                # (G, 2, dim)
    c0 = c - p0[owner][:, None]
    col_rows = columns[owner]                                      # (P, 2, dim)
    if optimise:
        weights = np.ones(s.shape)
        if reparametrize:  # unit tangents at the foot points: the source's to begin with
            tau = dc / np.maximum(np.sqrt(dot(dc, dc)), 1e-300)[..., None]
        else:              # no projection: the whole parametric error
            tau = np.zeros_like(c)
        dots = columns @ np.swapaxes(columns, 1, 2)                # (G, 2, 2)
        e_c = c0 @ np.swapaxes(col_rows, 1, 2)                     # E (C − P0) (P, K + 2, 2)
        e_chord = (col_rows @ chord[owner][..., None])[:, None, :, 0]  # E (P3 − P0)
        chord_rows = chord[owner][:, None]
    for step in range(steps):
        basis = _hermite_basis(s)                                  # (P, K + 2, 3, 3)
        if optimise:
            speeds = _weighted_speeds(basis[:, :, 0], weights, tau, c0, chord_rows,
                                      (e_c, e_chord), col_rows, dots, rows)
        # B − P0, B', B'' at s: one product with (P3 − P0, a T0 / 3, −b T1 / 3)
        q = np.concatenate([chord[:, None], speeds[..., None] * columns], axis=1)
        x = (basis.reshape(len(s), -1, 3) @ q[owner]).reshape(basis.shape[:3] + (-1,))
        diff = x[:, :, 0] - c0
        if reparametrize:  # one Newton step towards the foot points
            d1, d2 = x[:, :, 1], x[:, :, 2]
            grad = dot(diff, d1)
            hess = dot(d1, d1) + dot(diff, d2)
            move = np.where(hess > 0, grad / np.where(hess > 0, hess, 1.0), 0.0)
            s = np.minimum(np.maximum(s - move, 0.0), 1.0)
        if optimise and step < steps - 1:
            if reparametrize:  # residual and tangent at the moved foot points, to first order
                off = diff - move[..., None] * d1
                tangent = d1 - move[..., None] * d2
                length = np.sqrt(dot(tangent, tangent))[..., None]
                tau = np.where(length > 0, tangent / np.where(length > 0, length, 1.0), tau)
            else:
                off = diff
            norm = np.sqrt(dot(off, off))
            top = _per_cubic(norm.max(axis=1), rows, np.maximum)[owner][:, None]
            weights = weights * norm / np.where(top > 0, top, 1.0) + 1e-12
    ctrl = cubics(p0, tan0, p3, tan1, speeds)
    if not reparametrize:
        return ctrl, speeds, ctrl
    ends = np.stack([s[:, 0], s[:, -1]], axis=1)
    ends[first, 0], ends[last, 1] = 0.0, 1.0
    if not rows.single:   # a break's foot point, one value for the rows on both sides
        inner = np.ones(len(owner), dtype=bool)
        inner[first] = False
        ends[inner, 0] = ends[np.flatnonzero(inner) - 1, 1]
    phis = _reparametrisation(s[:, 1:-1], c[:, 1:-1], ctrl[owner], ends[:, 0], ends[:, 1])
    return ctrl, speeds, composed(ctrl[owner], phis)


def _reparametrisation(s, c, ctrl, s0=None, s1=None):
    """phi (G, _PHI_ORDER) per piece: the least-squares fits of order 8 and of order 4
    (raised) to the foot-point parameters s (G, K) at the samples, with the end values
    s0, s1 (G,) (default 0 and 1), coefficients clipped to [0, 1]; of the two, the one
    with the smaller sampled parametric error max_k ‖C_k − B(phi(v_k))‖ (the order-8
    fit can wiggle where the foot points jump, near a cusp of the cubic)."""
    g = len(s)
    s0 = np.zeros(g) if s0 is None else s0
    s1 = np.ones(g) if s1 is None else s1
    high = np.empty((g, _PHI_ORDER, 1))
    high[:, 1:-1, 0] = (s - s0[:, None] * _PHI_FIRST - s1[:, None] * _PHI_LAST) @ _PHI_ROWS.T
    low = np.empty((g, 4, 1))
    low[:, 1:3, 0] = (s - s0[:, None] * _PHI_CUBIC_FIRST
                      - s1[:, None] * _PHI_CUBIC_LAST) @ _PHI_CUBIC_ROWS.T
    for fit in (high, low):
        fit[:, 0, 0], fit[:, -1, 0] = s0, s1
    both = np.concatenate([high[..., 0], low[..., 0] @ _PHI_RAISE])
    both = np.minimum(np.maximum(both, 0.0), 1.0)                     # (2G, order)
    at = both @ _PHI_BASIS.T                                          # (2G, K)
    power = _power_form(np.concatenate([ctrl, ctrl]))
    x = at[..., None]
    val = ((power[3] * x + power[2]) * x + power[1]) * x + power[0] - np.concatenate([c, c])
    err = dot(val, val).max(axis=1)
    use_low = err[g:] < err[:g]
    return np.where(use_low[:, None], both[g:], both[:g])


def _weighted_speeds(hb, weights, tau, c0, chord, fixed, columns, dots, rows):
    """Weighted least-squares speeds (G, 2) for the residual P (R − a U − b V) at the
    samples, R = C − P0 − (P3 − P0) h, U = beta1 T0 / 3, V = −beta2 T1 / 3, P = I − tau
    tauᵀ (tau (P, K, dim) unit tangents of the cubic, or zero for no projection).
    ``hb`` (P, K, 3): h = beta2 + beta3, beta1, beta2 at the foot parameters; ``columns``
    (P, 2, dim): E = (T0 / 3, −T1 / 3) of each row's cubic; ``dots`` (G, 2, 2) their
    Gram matrix; ``fixed``: E (C − P0) (P, K, 2) and E (P3 − P0) (P, 1, 2). Normal
    equations, summed over the samples of all rows of a cubic:
    A = Σ w b bᵀ ∘ (E Eᵀ − (E tau)(E tau)ᵀ), r = Σ w b ∘ (E R − (E tau)(tau·R)),
    b = (beta1, beta2)."""
    h = hb[:, :, :1]
    basis = hb[:, :, 1:]                                             # beta1, beta2
    R = c0 - chord * h
    e_tau = tau @ np.swapaxes(columns, 1, 2)                         # (P, K, 2)
    e_r = fixed[0] - fixed[1] * h
    r_tau = dot(tau, R)[..., None]
    wb = weights[..., None] * basis
    wbt = np.swapaxes(wb * e_tau, 1, 2)
    whole = dots * _per_cubic(np.swapaxes(wb, 1, 2) @ basis, rows)  # unprojected
    A = whole - _per_cubic(wbt @ (basis * e_tau), rows)             # (G, 2, 2)
    r = _per_cubic(_ONES @ (wb * (e_r - e_tau * r_tau)), rows)       # (G, 2)
    # the ridge scales with the unprojected system: on a straight piece the normal
    # residual vanishes for every speed, the projected system is rounding noise, and
    # the source's speeds (the ridge's target) are the choice that leaves phi least to do
    ridge = 1e-10 * (whole[:, 0, 0] + whole[:, 1, 1]) + 1e-300
    return solve_speeds(A[:, 0, 0], A[:, 0, 1], A[:, 1, 1], r[:, 0], r[:, 1], ridge)


# B − P0 = (P3 − P0) h + a (T0 / 3) beta1 + b (−T1 / 3) beta2 and its first two
# derivatives in the power basis 1, s, s², s³: rows (value, d/ds, d²/ds²) x (h, beta1,
# beta2), flattened to (4, 9) for one product per step.
_HERMITE_POWERS = np.array([
    [[0, 0, 3, -2], [0, 3, -6, 3], [0, 0, 3, -3]],
    [[0, 6, -6, 0], [3, -12, 9, 0], [0, 6, -9, 0]],
    [[6, -12, 0, 0], [-12, 18, 0, 0], [6, -18, 0, 0]]], dtype=float).reshape(9, 4).T
_ONES = np.ones(len(_NODES))   # sums over a row's nodes as one product


def _hermite_basis(s):
    """h, beta1, beta2 and their first two derivatives at s (P, K): (P, K, 3, 3), axis 2
    the derivative order."""
    powers = np.empty(s.shape + (4,))
    powers[..., 0] = 1.0
    powers[..., 1] = s
    powers[..., 2] = s * s
    powers[..., 3] = powers[..., 2] * s
    return (powers @ _HERMITE_POWERS).reshape(s.shape + (3, 3))


def solve_speeds(A11, A12, A22, r1, r2, ridge):
    """The 2 x 2 weighted least-squares speeds, with a tiny ridge towards a = b = 1,
    clipped to ``SPEED_RANGE``."""
    A11, A22 = A11 + ridge, A22 + ridge
    r1, r2 = r1 + ridge, r2 + ridge
    det = A11 * A22 - A12 * A12
    ok = det > 1e-14 * A11 * A22
    det = np.where(ok, det, 1.0)
    speeds = np.empty((len(A11), 2))
    speeds[:, 0] = np.where(ok, (A22 * r1 - A12 * r2) / det, 1.0)
    speeds[:, 1] = np.where(ok, (A11 * r2 - A12 * r1) / det, 1.0)
    return np.minimum(np.maximum(speeds, SPEED_RANGE[0]), SPEED_RANGE[1])


def composed(ctrl, phi):
    """Bézier coefficients (G, 3 m − 2, dim) of B(phi(v)), the cubics ctrl (G, 4, dim)
    composed with the reparametrisations phi (G, m) of order m: sum_i b_i C(3, i) phi^i
    (1 − phi)^(3 − i), products by eq. 2.13 as convolutions of scaled coefficients
    (``scaled``: six products, then one unscaling)."""
    conv = scaled.convolve
    p = scaled.scale(phi)
    q = scaled.scale(1.0 - phi)
    p2, q2 = conv(p, p), conv(q, q)
    terms = [conv(q2, q), 3.0 * conv(p, q2), 3.0 * conv(p2, q), conv(p2, p)]
    return scaled.unscale(np.stack(terms, axis=2) @ ctrl)
