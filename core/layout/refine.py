"""Rails refined identically within a chord tolerance (thesis 5.3.1: "an identical
refinement should be computed and applied to both curves").

All the rails of one surface's strips (C1 of the first strip, then each strip's C2, which
is the next strip's C1) are cut at one common set of parameters u_0 < ... < u_m, so
neighbouring strips share their seam vertices exactly. On [u_k, u_k+1] a rail C = N / w
(a Bezier piece; w = 1 when polynomial) is compared with its chord at the same parameter,
L(u) = C(u_k) + (u - u_k) / (u_k+1 - u_k) (C(u_k+1) - C(u_k)): C - L = (N - w L) / w, whose
numerator and denominator are raised to one Bernstein degree p + 1 (N elevated, w L the
Bernstein product, eq. 2.12), so ‖C - L‖ <= max_j ‖(N - w L)_j‖ / w_j (the hull bound of
eq. 5.5 with positive weights). The triangulated strip between two rails is the bilinear
quad (1 - s) L1 + s L2 split along a diagonal, which is within ‖d‖ / 4 of the bilinear
(d = A_k - A_k+1 - B_k + B_k+1, its twist vector). So the distance between the smooth
strip R(u, s) = (1 - s) C1 + s C2 and the triangles, both ways, is at most

    max(e1, e2) + ‖d‖ / 4,

and intervals are halved (de Casteljau, exact) until that is <= the chord tolerance.
Everything is vectorised over rails and intervals.
"""
import numpy as np

from ..spline import bezier

MAX_LEVELS = 40


def _homogeneous_pieces(rail):
    pieces, breaks = rail.bezier_pieces()
    if not rail.rational:
        pieces = np.concatenate([pieces, np.ones(pieces.shape[:-1] + (1,))], axis=-1)
    return pieces, np.asarray(breaks[0], dtype=float)


def chord_deviation(pieces):
    """Parametric distance bound between rational Bezier pieces ``(..., k, 4)`` and their
    chords: ``(bound (...), start (..., 3), end (..., 3))``."""
    k = pieces.shape[-2]
    weights = pieces[..., -1]
    start = pieces[..., 0, :3] / pieces[..., 0, 3:]
    end = pieces[..., -1, :3] / pieces[..., -1, 3:]
    elevated = np.einsum("mk,...kc->...mc", bezier.elevation_matrix(k, 1), pieces)
    chord = np.stack([start, end], axis=-2)  # (..., 2, 3), the line in Bernstein form
    outer = weights[..., :, None, None] * chord[..., None, :, :]  # (..., k, 2, 3)
    w_times_l = np.einsum("...ac,am->...mc", outer.reshape(outer.shape[:-3] + (2 * k, 3)),
                          bezier.product_weights(k, 2))
    gap = np.linalg.norm(elevated[..., :3] - w_times_l, axis=-1) / elevated[..., 3]
    return gap.max(axis=-1), start, end


def refine_rails(rails, chord_tol, pairs=None):
    """Common parameters for ``rails`` (curves over one domain with the same knots) so
    that every strip ``(r, r + 1)`` in ``pairs`` (default: consecutive rails) is within
    ``chord_tol`` of its triangulation. Returns ``(params (m + 1,), points (R, m + 1, 3),
    bound (m,))``: the parameters, the exact rail points there, and the proven bound per
    interval (the worst over the strips)."""
    if not (np.isfinite(chord_tol) and chord_tol > 0):
        raise ValueError(f"chord_tol must be a positive length, got {chord_tol!r}")
    data = [_homogeneous_pieces(rail) for rail in rails]
    breaks = data[0][1]
    if any(len(b) != len(breaks) or not np.allclose(b, breaks) for _, b in data):
        raise ValueError("rails: the curves must share their knots (isocurves of one surface)")
    order = max(p.shape[-2] for p, _ in data)
    pieces = np.stack([bezier.elevate(p, 0, order - p.shape[-2]) for p, _ in data])  # (R, I, k, 4)
    if pairs is None:
        pairs = [(r, r + 1) for r in range(len(rails) - 1)]
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    lo, hi = breaks[:-1].copy(), breaks[1:].copy()
    done_lo, done_hi, done_bound, done_pieces = [], [], [], []
    for _ in range(MAX_LEVELS):
        dev, start, end = chord_deviation(pieces)  # (R, I)
        if len(pairs):
            d = start[pairs[:, 0]] - end[pairs[:, 0]] - start[pairs[:, 1]] + end[pairs[:, 1]]
            bound = (np.maximum(dev[pairs[:, 0]], dev[pairs[:, 1]])
                     + 0.25 * np.linalg.norm(d, axis=-1)).max(axis=0)
        else:
            bound = dev.max(axis=0)
        ok = bound <= chord_tol
        done_lo.append(lo[ok]), done_hi.append(hi[ok]), done_bound.append(bound[ok])
        done_pieces.append(pieces[:, ok])
        if ok.all():
            break
        bad = ~ok
        mid = 0.5 * (lo[bad] + hi[bad])
        shape = pieces[:, bad].shape
        left, right = bezier.halve(pieces[:, bad].reshape((-1,) + shape[2:]), 0)
        pieces = np.concatenate([left.reshape(shape), right.reshape(shape)], axis=1)
        lo = np.concatenate([lo[bad], mid])
        hi = np.concatenate([mid, hi[bad]])
    else:
        raise ValueError(f"chord_tol {chord_tol:g} not reached after {MAX_LEVELS} halvings")
    lo, hi = np.concatenate(done_lo), np.concatenate(done_hi)
    bound = np.concatenate(done_bound)
    pieces = np.concatenate(done_pieces, axis=1)
    order_idx = np.argsort(lo, kind="stable")
    lo, hi, bound, pieces = lo[order_idx], hi[order_idx], bound[order_idx], pieces[:, order_idx]
    params = np.concatenate([lo, hi[-1:]])
    first = pieces[:, :, 0, :3] / pieces[:, :, 0, 3:]
    last = pieces[:, -1:, -1, :3] / pieces[:, -1:, -1, 3:]
    return params, np.concatenate([first, last], axis=1), bound
