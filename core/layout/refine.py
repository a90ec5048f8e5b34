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


def _checked_rails(rails, chord_tol):
    """The rails' homogeneous Bézier pieces, their common breaks and highest order."""
    if not (np.isfinite(chord_tol) and chord_tol > 0):
        raise ValueError(f"chord_tol must be a positive length, got {chord_tol!r}")
    data = [_homogeneous_pieces(rail) for rail in rails]
    breaks = data[0][1]
    if any(len(b) != len(breaks) or not np.allclose(b, breaks) for _, b in data):
        raise ValueError("rails: the curves must share their knots (isocurves of one surface)")
    order = max(p.shape[-2] for p, _ in data)
    return data, breaks, order


def refine_rails(rails, chord_tol, pairs=None):
    """Common parameters for ``rails`` (curves over one domain with the same knots) so
    that every strip ``(r, r + 1)`` in ``pairs`` (default: consecutive rails) is within
    ``chord_tol`` of its triangulation. Returns ``(params (m + 1,), points (R, m + 1, 3),
    bound (m,))``: the parameters, the exact rail points there, and the proven bound per
    interval (the worst over the strips)."""
    data, breaks, order = _checked_rails(rails, chord_tol)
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


def _compose(maps, k, values, inverse):
    """Parameters on rail 0 (``inverse``) of ``values`` on rail k, or on rail k of
    ``values`` on rail 0: through the strips' monotone maps (None is the identity)."""
    order = range(k - 1, -1, -1) if inverse else range(k)
    for j in order:
        if maps[j] is not None:
            u, w = maps[j][:, 0], maps[j][:, 1]
            values = np.interp(values, w, u) if inverse else np.interp(values, u, w)
    return values


def _restricted(data, order, params, breaks):
    """Bezier pieces ``(m, k, 4)`` of one rail restricted to [params_j, params_j+1] (each
    interval inside one piece: the rails' breakpoints are among the parameters)."""
    pieces = bezier.elevate(data, 0, order - data.shape[-2])
    lo, hi = params[:-1], params[1:]
    index = np.clip(np.searchsorted(breaks, 0.5 * (lo + hi), side="right") - 1, 0,
                    len(breaks) - 2)
    a, b = breaks[index], breaks[index + 1]
    s0 = np.clip((lo - a) / (b - a), 0.0, 1.0)
    s1 = np.clip((hi - a) / (b - a), 0.0, 1.0)
    return np.einsum("nrj,njd->nrd", bezier.split_weights(s0, s1, order), pieces[index])


def refine_corresponded(rails, maps, chord_tol):
    """``refine_rails`` for strips whose rulings follow a correspondence: strip k joins
    rail k at u to rail k + 1 at maps[k](u), a strictly increasing piecewise-linear map
    given by its vertices (n, 2) from corner to corner (None: the identity,
    isoparametric rulings). Every parameter is carried to every rail through the maps, so
    the rails keep one vertex count, strip k pairs vertex j of rail k with vertex j of
    rail k + 1 (on its correspondence), and neighbouring strips share their seam vertices.
    The breakpoints of the rails and the vertices of the maps are among the parameters, so
    between two consecutive pairs both rails run inside one Bezier piece each and the
    correspondence is linear: the strip there is (1 - s) C1(u_j + λ Δu) + s C2(w_j + λ Δw),
    and the bound of ``refine_rails`` (chord deviation of each restricted rail at the same
    λ, plus ‖d‖ / 4) holds unchanged. Intervals are halved on rail 0 (the maps are
    strictly increasing, so every rail's interval shrinks) until the bound is <=
    ``chord_tol``. Returns ``(params (R, m + 1), points (R, m + 1, 3), bound (m,))``."""
    if len(maps) != len(rails) - 1:
        raise ValueError(f"maps: {len(maps)} for {len(rails)} rails (one per strip)")
    data, breaks, order = _checked_rails(rails, chord_tol)
    lo, hi = breaks[0], breaks[-1]
    seeds = [breaks]
    for k in range(len(rails)):
        seeds.append(_compose(maps, k, breaks, inverse=True))
        if k < len(maps) and maps[k] is not None:
            seeds.append(_compose(maps, k, maps[k][:, 0], inverse=True))
    master = np.unique(np.clip(np.concatenate(seeds), lo, hi))
    master = master[np.concatenate([[True], np.diff(master) > 1e-13 * (hi - lo)])]
    master[-1] = hi
    snap = 1e-12 * (hi - lo)
    for _ in range(MAX_LEVELS):
        params = np.stack([_compose(maps, k, master, inverse=False)
                           for k in range(len(rails))])
        # parameters within rounding of a breakpoint are the breakpoint (exact piece ends)
        near = np.abs(params[..., None] - breaks).argmin(axis=-1)
        close = np.abs(params - breaks[near]) <= snap
        params = np.where(close, breaks[near], params)
        dev, start, end = [], [], []
        for (pieces, _), p in zip(data, params):
            d, s, e = chord_deviation(_restricted(pieces, order, p, breaks))
            dev.append(d), start.append(s), end.append(e)
        dev, start, end = np.array(dev), np.array(start), np.array(end)
        d = start[:-1] - end[:-1] - start[1:] + end[1:]  # per strip and interval
        bound = (np.maximum(dev[:-1], dev[1:]) + 0.25 * np.linalg.norm(d, axis=-1)).max(axis=0)
        bad = bound > chord_tol
        if not bad.any():
            points = np.concatenate([start, end[:, -1:]], axis=1)
            return params, points, bound
        master = np.sort(np.concatenate([master, 0.5 * (master[:-1][bad] + master[1:][bad])]))
    raise ValueError(f"chord_tol {chord_tol:g} not reached after {MAX_LEVELS} halvings")
