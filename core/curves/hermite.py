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

from .. import bezier as _bez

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


def optimal_speeds(source, t0, t1, p0, tan0, p3, tan1):
    """Speeds (G, 2) minimising the sampled max of ‖C − B‖ (Lawson's algorithm).

    With beta the cubic Bernstein basis at the samples v_k, the error is
    r_k = R_k − a U_k − b V_k, R = C − P0 (beta0 + beta1) − P3 (beta2 + beta3),
    U = beta1 T0 / 3, V = −beta2 T1 / 3. Each step solves the weighted normal equations
    and re-weights by the residual norms, which drives the least-squares fit towards
    the minimax one. A tiny ridge towards a = b = 1 keeps pieces with a vanishing tangent
    (a cusp at an end) well posed."""
    g = len(t0)
    v = _SAMPLES
    beta = _bez.bernstein(4, v)                                    # (K, 4)
    t = (t0[:, None] + v[None, :] * (t1 - t0)[:, None]).ravel()
    c = source.evaluate(t).reshape(g, len(v), -1)                  # (G, K, dim)
    R = c - p0[:, None] * (beta[:, 0] + beta[:, 1])[None, :, None] \
          - p3[:, None] * (beta[:, 2] + beta[:, 3])[None, :, None]
    U = tan0[:, None] * (beta[:, 1] / 3.0)[None, :, None]
    V = -tan1[:, None] * (beta[:, 2] / 3.0)[None, :, None]
    uu = np.einsum("gkd,gkd->gk", U, U)
    uv = np.einsum("gkd,gkd->gk", U, V)
    vv = np.einsum("gkd,gkd->gk", V, V)
    ur = np.einsum("gkd,gkd->gk", U, R)
    vr = np.einsum("gkd,gkd->gk", V, R)
    weights = np.full((g, len(v)), 1.0 / len(v))
    speeds = np.ones((g, 2))
    for _ in range(_LAWSON_STEPS):
        A11, A12, A22 = (weights * uu).sum(1), (weights * uv).sum(1), (weights * vv).sum(1)
        r1, r2 = (weights * ur).sum(1), (weights * vr).sum(1)
        ridge = 1e-12 * (A11 + A22) + 1e-300
        A11, A22 = A11 + ridge, A22 + ridge
        r1, r2 = r1 + ridge, r2 + ridge
        det = A11 * A22 - A12 * A12
        ok = det > 1e-14 * A11 * A22
        a = np.where(ok, (A22 * r1 - A12 * r2) / np.where(ok, det, 1.0), 1.0)
        b = np.where(ok, (A11 * r2 - A12 * r1) / np.where(ok, det, 1.0), 1.0)
        speeds = np.clip(np.stack([a, b], axis=1), *SPEED_RANGE)
        res = R - speeds[:, None, :1] * U - speeds[:, None, 1:] * V
        norm = np.linalg.norm(res, axis=2)
        top = norm.max(axis=1, keepdims=True)
        if not np.any(top > 0):
            break
        weights = weights * norm / np.where(top > 0, top, 1.0) + 1e-12
        weights /= weights.sum(axis=1, keepdims=True)
    return speeds
