"""Cubic Hermite pieces and the choice of their two tangent speeds (sec. 6.1, line (1) of
Alg. 6.1).

A cubic piece on the source interval [t0, t1] (local parameter v) interpolates the end
points and the end tangent directions; of its twelve degrees of freedom two are left, the
speeds a, b of the end tangents (sec. 6.1):

    B = [P0, P0 + a T0 / 3, P3 - b T1 / 3, P3],   T0 = C'(t0) (t1 - t0),  T1 = C'(t1) (t1 - t0)

a = b = 1 is the source's own speed (the thesis' choice). The thesis names optimising the
speeds as open; here they minimise the largest parametric error ‖C(t) − B(v)‖ over a
sample of the piece by Lawson's iteratively re-weighted least squares (the error is
affine in (a, b), so each step is a 2 x 2 solve per piece, batched). The samples only
*choose* the speeds; the error of the chosen cubic is then proven by ``distance``.

Shapes: G pieces; ends (G, dim); cubics (G, 4, dim); speeds (G, 2).
"""
import numpy as np

from ..spline import bezier

# Speeds are relative to the source's; outside this range the cubic would fold back on
# its control polygon, and never approximates better there.
SPEED_RANGE = (0.05, 20.0)
_SAMPLES = np.sin(0.5 * np.pi * np.linspace(-1.0, 1.0, 26)[1:-1]) * 0.5 + 0.5  # Chebyshev-like
_LAWSON_STEPS = 8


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


def _cubic_at(ctrl, s):
    """Values, first and second derivatives (G, K, dim) of cubics ctrl (G, 4, dim) at
    local parameters s (G, K) (Bernstein form, eq. 2.2 for the derivatives)."""
    g, k = s.shape
    flat = s.ravel()
    b3 = bezier.bernstein(4, flat).reshape(g, k, 4)
    b2 = bezier.bernstein(3, flat).reshape(g, k, 3)
    b1 = bezier.bernstein(2, flat).reshape(g, k, 2)
    d1 = 3.0 * np.diff(ctrl, axis=1)
    d2 = 2.0 * np.diff(d1, axis=1)
    return (np.einsum("gki,gid->gkd", b3, ctrl), np.einsum("gki,gid->gkd", b2, d1),
            np.einsum("gki,gid->gkd", b1, d2))


def _foot_points(ctrl, points, s, steps=3):
    """Parameters (G, K) of the points of the cubics closest to ``points`` (G, K, dim),
    by Newton on (B(s) − p)·B'(s) = 0 from ``s``, kept in [0, 1]."""
    for _ in range(steps):
        val, d1, d2 = _cubic_at(ctrl, s)
        diff = val - points
        g = np.einsum("gkd,gkd->gk", diff, d1)
        dg = np.einsum("gkd,gkd->gk", d1, d1) + np.einsum("gkd,gkd->gk", diff, d2)
        step = np.where(dg > 0, g / np.where(dg > 0, dg, 1.0), 0.0)
        s = np.clip(s - step, 0.0, 1.0)
    return s


def fit_pieces(source, t0, t1, p0, tan0, p3, tan1, optimise=True, reparametrize=True):
    """Speeds (G, 2) and reparametrisations (G, 4) for the pieces [t0, t1].

    Speeds: with ``optimise``, those minimising the sampled max of the distance from
    the source to the cubic, by Lawson's iteratively re-weighted least squares with
    parameter correction: at the foot points s_k of the samples C(t_k) on the cubic the
    error r_k = R_k − a U_k − b V_k is affine in (a, b), R = C − P0 (beta0 + beta1) −
    P3 (beta2 + beta3), U = beta1 T0 / 3, V = −beta2 T1 / 3 (beta the cubic Bernstein
    basis at s_k), so each step is a 2 x 2 solve per piece; the weights are then scaled
    by the residual norms, which drives the fit towards the minimax one. A tiny ridge
    towards a = b = 1 keeps a piece with a vanishing end tangent (a cusp) well posed.
    Without ``optimise``: a = b = 1, the source's speed (the thesis' choice).

    Reparametrisation phi (cubic Bernstein coefficients [0, m1, m2, 1]): the least-squares
    fit of the foot-point parameters s_k over the v_k, so that C(t) is compared with
    B(phi(v)) rather than B(v) (the proof in ``distance`` holds for any phi with
    phi(0) = 0, phi(1) = 1: it is onto [0, 1]). Without ``reparametrize``: phi(v) = v."""
    g = len(t0)
    v = np.broadcast_to(_SAMPLES, (g, len(_SAMPLES)))
    t = (t0[:, None] + v * (t1 - t0)[:, None]).ravel()
    c = source.evaluate(t).reshape(g, v.shape[1], -1)              # (G, K, dim)
    speeds = np.ones((g, 2))
    s = v.copy()
    steps = _LAWSON_STEPS if optimise else 1
    weights = np.full(v.shape, 1.0 / v.shape[1])
    for step in range(steps):
        if optimise:
            speeds = _weighted_speeds(c, s, p0, tan0, p3, tan1, weights)
        ctrl = cubics(p0, tan0, p3, tan1, speeds)
        if reparametrize or optimise:
            s = _foot_points(ctrl, c, s)
        if optimise and step < steps - 1:
            norm = np.linalg.norm(_cubic_at(ctrl, s)[0] - c, axis=2)
            top = norm.max(axis=1, keepdims=True)
            weights = weights * norm / np.where(top > 0, top, 1.0) + 1e-12
            weights /= weights.sum(axis=1, keepdims=True)
    phi = np.tile([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0], (g, 1))
    if reparametrize:
        beta = bezier.bernstein(4, v.ravel()).reshape(g, v.shape[1], 4)
        target = s - beta[..., 3]
        A11 = np.einsum("gk,gk->g", beta[..., 1], beta[..., 1])
        A12 = np.einsum("gk,gk->g", beta[..., 1], beta[..., 2])
        A22 = np.einsum("gk,gk->g", beta[..., 2], beta[..., 2])
        r1 = np.einsum("gk,gk->g", beta[..., 1], target)
        r2 = np.einsum("gk,gk->g", beta[..., 2], target)
        det = A11 * A22 - A12 * A12
        m1 = (A22 * r1 - A12 * r2) / det
        m2 = (A11 * r2 - A12 * r1) / det
        phi[:, 1] = np.clip(m1, -0.5, 1.5)
        phi[:, 2] = np.clip(m2, -0.5, 1.5)
    return speeds, phi


def _weighted_speeds(c, s, p0, tan0, p3, tan1, weights):
    g, k = s.shape
    beta = bezier.bernstein(4, s.ravel()).reshape(g, k, 4)
    R = c - p0[:, None] * (beta[..., 0] + beta[..., 1])[..., None] \
          - p3[:, None] * (beta[..., 2] + beta[..., 3])[..., None]
    U = tan0[:, None] * (beta[..., 1] / 3.0)[..., None]
    V = -tan1[:, None] * (beta[..., 2] / 3.0)[..., None]
    A11 = np.einsum("gk,gkd,gkd->g", weights, U, U)
    A12 = np.einsum("gk,gkd,gkd->g", weights, U, V)
    A22 = np.einsum("gk,gkd,gkd->g", weights, V, V)
    r1 = np.einsum("gk,gkd,gkd->g", weights, U, R)
    r2 = np.einsum("gk,gkd,gkd->g", weights, V, R)
    ridge = 1e-12 * (A11 + A22) + 1e-300
    A11, A22, r1, r2 = A11 + ridge, A22 + ridge, r1 + ridge, r2 + ridge
    det = A11 * A22 - A12 * A12
    ok = det > 1e-14 * A11 * A22
    a = np.where(ok, (A22 * r1 - A12 * r2) / np.where(ok, det, 1.0), 1.0)
    b = np.where(ok, (A11 * r2 - A12 * r1) / np.where(ok, det, 1.0), 1.0)
    return np.clip(np.stack([a, b], axis=1), *SPEED_RANGE)


def composed(ctrl, phi):
    """Bézier coefficients (G, 10, dim) of B(phi(v)), the cubics ctrl (G, 4, dim)
    composed with the cubic reparametrisations phi (G, 4): sum_i b_i C(3, i) phi^i
    (1 − phi)^(3 − i), products by eq. 2.13 (``core.bezier.multiply``)."""
    one = 1.0 - phi
    mul = bezier.multiply
    terms = [mul(mul(one, one), one), 3.0 * mul(mul(phi, one), one),
             3.0 * mul(mul(phi, phi), one), mul(mul(phi, phi), phi)]
    return np.einsum("igk,gid->gkd", np.stack(terms), ctrl)
