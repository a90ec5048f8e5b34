"""Cubic Hermite pieces and the choice of their two tangent speeds (sec. 6.1, line (1) of
Alg. 6.1).

A cubic piece on the source interval [t0, t1] (local parameter v) interpolates the end
points and the end tangent directions; of its twelve degrees of freedom two are left, the
speeds a, b of the end tangents (sec. 6.1):

    B = [P0, P0 + a T0 / 3, P3 - b T1 / 3, P3],   T0 = C'(t0) (t1 - t0),  T1 = C'(t1) (t1 - t0)

a = b = 1 is the source's own speed (the thesis' choice). The thesis names optimising the
speeds as open; here they minimise the largest distance from samples of the source to
the cubic by Lawson's iteratively re-weighted least squares with tangent-distance steps
(``fit_pieces``), and a reparametrisation phi of the cubic follows the foot points, so
that the parametric proof of ``distance`` measures nearly the distance itself. The
samples only *choose* the speeds and phi; the error is then proven by ``distance``.

Shapes: G pieces; ends (G, dim); cubics (G, 4, dim); speeds (G, 2); phi (G, 8).
"""
import numpy as np

from ..spline import bezier
from . import distance, scaled

# Speeds are relative to the source's. Beyond this range the cubic's parametrisation
# strays so far from the source's (s(v) ~ 1 - sqrt(1 - v) near a slow end) that no
# polynomial phi follows it and the parametric proof turns loose; on the random test
# curves the range also gives fewer pieces than (0.05, 20).
SPEED_RANGE = (0.2, 5.0)
_SAMPLES = np.sin(0.5 * np.pi * np.linspace(-1.0, 1.0, 26)[1:-1]) * 0.5 + 0.5  # Chebyshev-like
_LAWSON_STEPS = 4   # tangent-distance steps converge fast; more do not lower the counts
_FOOT_STEPS = 3     # Newton steps for the foot points when the speeds are fixed


def ends(source, t0, t1):
    """End points and scaled end tangents of the pieces [t0, t1]: (P0, T0, P3, T1), each
    (G, dim); tangents one-sided from inside the piece."""
    p0, d0 = source.evaluate(t0, "right", derivative=True)
    p3, d1 = source.evaluate(t1, "left", derivative=True)
    h = (t1 - t0)[:, None]
    return p0, d0 * h, p3, d1 * h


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


def fit_pieces(source, t0, t1, p0, tan0, p3, tan1, optimise=True, reparametrize=True):
    """Speeds (G, 2) and reparametrisations phi (G, _PHI_ORDER) for the pieces [t0, t1].

    Speeds, with ``optimise``: Lawson's iteratively re-weighted least squares towards the
    minimax error over the samples C_k = C(t_k). The cubic is affine in (a, b), B(s) =
    B_0(s) + a U(s) + b V(s) with U = beta1 T0 / 3, V = −beta2 T1 / 3 (beta the cubic
    Bernstein basis), so each step is a 2 x 2 solve per piece, batched; the weights are
    then scaled by the residual norms. Which error is fitted follows the proof:
    - with ``reparametrize`` (the distance is proven against B(phi(v))), the geometric
      distance: the residual at the foot points s_k of the C_k on the cubic, projected
      normal to the cubic there (the tangent-distance step; fitting the tangential part
      as well only drags the foot points along and converges at a crawl), then one
      Newton step moves the s_k to the foot points of the new cubic;
    - without it (the plain parametric proof), the parametric error C_k − B(v_k).
    A tiny ridge towards a = b = 1 keeps a piece with a vanishing end tangent (a cusp)
    well posed. Without ``optimise``: a = b = 1, the source's speed (the thesis' choice).

    Reparametrisation phi (``_reparametrisation``): a polynomial with phi(0) = 0,
    phi(1) = 1 and its Bernstein coefficients in [0, 1], so phi maps [0, 1] onto [0, 1]
    (convex hull) and B(phi(v)) runs over the cubic piece itself: the proof in
    ``distance`` then bounds the distance both ways. Without ``reparametrize``:
    phi(v) = v."""
    g = len(t0)
    k = len(_SAMPLES)
    t = (t0[:, None] + _SAMPLES * (t1 - t0)[:, None]).ravel()
    c, dc = source.evaluate(t, derivative=True)
    c = c.reshape(g, k, -1)                                          # (G, K, dim)
    speeds = np.ones((g, 2))
    s = np.broadcast_to(_SAMPLES, (g, k))
    if optimise:
        steps = _LAWSON_STEPS
    else:
        steps = _FOOT_STEPS if reparametrize else 0
    chord = p3 - p0
    columns = np.stack([tan0, -tan1], axis=1) / 3.0                    # (G, 2, dim)
    c0 = c - p0[:, None]
    if optimise:
        weights = np.full((g, k), 1.0 / k)
        if reparametrize:  # unit tangents at the foot points: the source's to begin with
            tau = dc.reshape(g, k, -1)
            tau = tau / np.maximum(np.linalg.norm(tau, axis=2, keepdims=True), 1e-300)
        else:              # no projection: the whole parametric error
            tau = np.zeros_like(c)
        dots = np.einsum("gid,gjd->gij", columns, columns)
        fixed = (np.einsum("gjd,gkd->gkj", columns, c0),               # E (C − P0)
                 np.einsum("gjd,gd->gj", columns, chord)[:, None])     # E (P3 − P0)
    for step in range(steps):
        basis = _hermite_basis(s)                                      # (G, K, 3, 3)
        if optimise:
            speeds = _weighted_speeds(basis[:, :, 0], weights, tau, c0, chord, fixed,
                                      columns, dots)
        # B − P0, B', B'' at s: one product with (P3 − P0, a T0 / 3, −b T1 / 3)
        q = np.concatenate([chord[:, None], speeds[..., None] * columns], axis=1)
        x = np.einsum("gkjm,gmd->gkjd", basis, q)
        diff = x[:, :, 0] - c0
        if reparametrize:  # one Newton step towards the foot points
            d1, d2 = x[:, :, 1], x[:, :, 2]
            grad = np.einsum("gkd,gkd->gk", diff, d1)
            hess = np.einsum("gkd,gkd->gk", d1, d1) + np.einsum("gkd,gkd->gk", diff, d2)
            move = np.where(hess > 0, grad / np.where(hess > 0, hess, 1.0), 0.0)
            s = np.clip(s - move, 0.0, 1.0)
        if optimise and step < steps - 1:
            if reparametrize:  # residual and tangent at the moved foot points, to first order
                norm = np.linalg.norm(diff - move[..., None] * d1, axis=2)
                tangent = d1 - move[..., None] * d2
                length = np.linalg.norm(tangent, axis=2, keepdims=True)
                tau = np.where(length > 0, tangent / np.where(length > 0, length, 1.0), tau)
            else:
                norm = np.linalg.norm(diff, axis=2)
            top = norm.max(axis=1, keepdims=True)
            weights = weights * norm / np.where(top > 0, top, 1.0) + 1e-12
            weights /= weights.sum(axis=1, keepdims=True)
    phi = np.tile(np.linspace(0.0, 1.0, _PHI_ORDER), (g, 1))
    if reparametrize:
        phi = _reparametrisation(s, c, cubics(p0, tan0, p3, tan1, speeds))
    return speeds, phi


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
    both = np.clip(np.concatenate([high, bezier.elevate(low, 0, _PHI_ORDER - 4)])[..., 0],
                   0.0, 1.0)                                          # (2G, order)
    at = both @ _PHI_BASIS.T                                          # (2G, K)
    power = _power_form(np.concatenate([ctrl, ctrl]))
    x = at[..., None]
    val = ((power[3] * x + power[2]) * x + power[1]) * x + power[0]
    err = np.linalg.norm(val - np.concatenate([c, c]), axis=2).max(axis=1)
    use_low = err[g:] < err[:g]
    return np.where(use_low[:, None], both[g:], both[:g])


def pair_approximants(source, t0, t1, ctrl, phi):
    """The approximant (P, 3 m − 2, dim) on each (cubic, source piece) pair of
    ``distance.pairs``, as a function of the pair's local parameter w: B(phi_j(w)) with
    phi_j fitted to the foot points on that pair alone. Where a cubic spans several
    source pieces, the source's parametrisation has a kink in its higher derivatives
    at each knot between them, and so has the foot-point map s(v); one polynomial phi
    cannot follow it (a 72° arc of the circle across its double knot: 4.8e-4 against a
    distance of 6.6e-5), piecewise ones can. The pieces join continuously (the same
    foot point of the knot's source point on both sides, s = 0 and 1 at the cubic's
    ends), and each stays in [0, 1]: together they map [0, 1] onto [0, 1], so the
    proof of ``distance`` holds both ways. ``phi`` (G, m): the whole cubic's fit, the
    Newton start."""
    owner, _, _, _, _, _, v0, v1 = distance.pairs(source, t0, t1)
    if len(owner) == len(t0):   # each cubic inside one source piece: phi as it is
        return composed(ctrl, phi)
    nodes = np.concatenate([[0.0], _SAMPLES, [1.0]])
    v = v0[:, None] + nodes * (v1 - v0)[:, None]                      # (P, K + 2)
    t = t0[owner][:, None] + v * (t1 - t0)[owner][:, None]
    p, k = v.shape
    c = source.evaluate(t.ravel()).reshape(p, k, -1)
    s = bezier.bernstein(phi.shape[1], v) @ phi[owner][..., None]
    s = s[..., 0]
    power = [part[owner] for part in _power_form(ctrl)]
    for _ in range(_FOOT_STEPS):   # Newton for the foot points, from the cubic's phi
        x = s[..., None]
        val = ((power[3] * x + power[2]) * x + power[1]) * x + power[0]
        d1 = (3.0 * power[3] * x + 2.0 * power[2]) * x + power[1]
        d2 = 6.0 * power[3] * x + 2.0 * power[2]
        diff = val - c
        grad = np.einsum("pkd,pkd->pk", diff, d1)
        hess = np.einsum("pkd,pkd->pk", d1, d1) + np.einsum("pkd,pkd->pk", diff, d2)
        s = np.clip(s - np.where(hess > 0, grad / np.where(hess > 0, hess, 1.0), 0.0),
                    0.0, 1.0)
    s0 = np.where(v0 == 0.0, 0.0, s[:, 0])
    s1 = np.where(v1 == 1.0, 1.0, s[:, -1])
    phis = _reparametrisation(s[:, 1:-1], c[:, 1:-1], ctrl[owner], s0, s1)
    return composed(ctrl[owner], phis)


def _weighted_speeds(hb, weights, tau, c0, chord, fixed, columns, dots):
    """Weighted least-squares speeds (G, 2) for the residual P (R − a U − b V) at the
    samples, R = C − P0 − (P3 − P0) h, U = beta1 T0 / 3, V = −beta2 T1 / 3, P = I − tau
    tauᵀ (tau (G, K, dim) unit tangents of the cubic, or zero for no projection).
    ``hb`` (G, K, 3): h = beta2 + beta3, beta1, beta2 at the foot parameters; ``columns``
    (G, 2, dim): E = (T0 / 3, −T1 / 3); ``dots`` (G, 2, 2) their Gram matrix; ``fixed``:
    E (C − P0) (G, K, 2) and E (P3 − P0) (G, 1, 2). Normal equations:
    A = Σ w b bᵀ ∘ (E Eᵀ − (E tau)(E tau)ᵀ), r = Σ w b ∘ (E R − (E tau)(tau·R)),
    b = (beta1, beta2)."""
    h = hb[:, :, :1]
    basis = hb[:, :, 1:]                                             # beta1, beta2
    R = c0 - chord[:, None] * h
    e_tau = np.einsum("gjd,gkd->gkj", columns, tau)
    e_r = fixed[0] - fixed[1] * h
    r_tau = np.einsum("gkd,gkd->gk", tau, R)[..., None]
    wb = weights[..., None] * basis
    A = dots * np.einsum("gki,gkj->gij", wb, basis) \
        - np.einsum("gki,gkj->gij", wb * e_tau, basis * e_tau)
    r = np.einsum("gki,gki->gi", wb, e_r - e_tau * r_tau)
    return _solve_speeds(A[:, 0, 0], A[:, 0, 1], A[:, 1, 1], r[:, 0], r[:, 1])


# B − P0 = (P3 − P0) h + a (T0 / 3) beta1 + b (−T1 / 3) beta2 and its first two
# derivatives in the power basis 1, s, s², s³: rows (value, d/ds, d²/ds²) x (h, beta1,
# beta2), flattened to (4, 9) for one product per step.
_HERMITE_POWERS = np.array([
    [[0, 0, 3, -2], [0, 3, -6, 3], [0, 0, 3, -3]],
    [[0, 6, -6, 0], [3, -12, 9, 0], [0, 6, -9, 0]],
    [[6, -12, 0, 0], [-12, 18, 0, 0], [6, -18, 0, 0]]], dtype=float).reshape(9, 4).T
_POWERS = np.arange(4)


def _hermite_basis(s):
    """h, beta1, beta2 and their first two derivatives at s (G, K): (G, K, 3, 3), axis 2
    the derivative order."""
    return (s[..., None] ** _POWERS @ _HERMITE_POWERS).reshape(s.shape + (3, 3))


def _solve_speeds(A11, A12, A22, r1, r2):
    """The 2 x 2 weighted least-squares speeds, with a tiny ridge towards a = b = 1."""
    ridge = 1e-12 * (A11 + A22) + 1e-300
    A11, A22, r1, r2 = A11 + ridge, A22 + ridge, r1 + ridge, r2 + ridge
    det = A11 * A22 - A12 * A12
    ok = det > 1e-14 * A11 * A22
    safe = np.where(ok, det, 1.0)
    a = np.where(ok, (A22 * r1 - A12 * r2) / safe, 1.0)
    b = np.where(ok, (A11 * r2 - A12 * r1) / safe, 1.0)
    return np.clip(np.stack([a, b], axis=1), *SPEED_RANGE)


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
    return scaled.unscale(np.einsum("igk,gid->gkd", np.stack(terms), ctrl))
