"""C¹ piecewise-cubic approximation within a proven tolerance (Alg. 6.1), for curves of
any order, rational or not (``cubic_approximation``), and for polylines (``fit_cubics``).

Alg. 6.1, batched over every open piece at once:
(1) a Hermite cubic per piece (end points and tangent directions of the source; the
    speeds chosen by ``hermite.fit_pieces``, or the source's speed),
(2) the distance δ between cubic and source, raised to the source's order symbolically
    and bounded globally (``distance``); the cubic is compared at a reparametrised
    parameter phi(v) fitted to its foot points, which leaves the bound valid both ways
    (phi is onto [0, 1]) and brings it within a few per cent of the true distance
    instead of adding the tangential drift of the two parametrisations,
(3) pieces whose proven bound exceeds the tolerance are subdivided at the parameter of
    their largest error (kept 2 % of the piece away from its ends), where the new ends
    interpolate the source, so the error there is zero.
Pieces never cross a corner of the source (a knot where the tangent direction jumps):
corners stay corners, and everywhere else neighbouring cubics share the source's tangent
direction (G¹, C¹ under ``result.knots``).
"""
import numpy as np

from ..spline import bezier
from . import distance, hermite
from .result import CubicApproximation, c1_knots
from .source import check_tolerance, from_polyline, from_spline

EPS = np.finfo(float).eps
SPEEDS = ("optimal", "source")
# Work limits: Alg. 6.1 rounds, and cubics in the answer.
_MAX_ROUNDS = 200
_MAX_PIECES = 200_000
_TIGHTNESS = 0.1    # proven bound² within (1 + this) of the largest error² found


def cubic_approximation(curve, tol, speeds="optimal", start="spans", reparametrize=True):
    """C¹ piecewise cubic Bézier approximation of ``curve`` (a one-parameter
    ``core.Spline``, any order, rational or not, any dimension, any knots) within the
    distance ``tol`` (Alg. 6.1): a ``CubicApproximation`` whose ``bound`` ≤ tol is the
    proven maximum distance both ways. A polynomial curve of order ≤ 4 comes back exact
    (its own Bézier pieces, degree-raised). ``speeds``: "optimal" (default) or "source"
    (the thesis' choice, a = b = 1). ``start``: "spans" starts from the source's Bézier
    pieces, "chains" from whole runs between corners. ``reparametrize=False`` proves the
    bound on the plain parametric distance ‖C(t) − B(v)‖ (the thesis' δ)."""
    tol = check_tolerance(tol)
    if speeds not in SPEEDS:
        raise ValueError(f"speeds must be one of {SPEEDS}, got {speeds!r}")
    if start not in ("spans", "chains"):
        raise ValueError(f"start must be 'spans' or 'chains', got {start!r}")
    source = from_spline(curve)
    if not source.rational and source.order <= 4:
        return _exact(source, tol)
    return _approximate(source, tol, speeds, start, reparametrize)


def fit_cubics(points, tol, speeds="optimal"):
    """C¹ piecewise cubics within ``tol`` of a polyline ``points`` (m, dim) (e.g. a
    contour of ``core.contours``), with the bound semantics of ``cubic_approximation``
    against the chord-length parametrised polyline. Splits are kept off the vertices, so
    that neighbouring cubics share a tangent (that of the polyline edge they cut)."""
    tol = check_tolerance(tol)
    if speeds not in SPEEDS:
        raise ValueError(f"speeds must be one of {SPEEDS}, got {speeds!r}")
    source = from_polyline(points)
    if len(source.pieces) == 1:
        return _exact(source, tol)
    return _approximate(source, tol, speeds, "chains")


def _scale(source):
    pts = source.pieces[..., :-1] / source.pieces[..., -1:] if source.rational \
        else source.pieces
    return float(np.abs(pts).max())


def _allowance(source):
    """Rounding allowance added to the proven bound: the coefficients of N − w B carry
    relative errors of a few eps per product and per de Casteljau level."""
    return 64.0 * (source.order + 4) * EPS * max(_scale(source), 1e-300)


def _exact(source, tol):
    """Polynomial pieces of order ≤ 4 raised to cubics (eq. 2.9): the curve itself."""
    pieces = bezier.elevate(source.pieces, 0, 4 - source.order)
    breaks = source.breaks
    cuts = source.chains[1:, 0]
    corners = np.isin(breaks[1:-1], cuts)
    bound = 0.0 if source.order == 4 else 4.0 * EPS * _scale(source)
    return CubicApproximation(pieces, breaks, c1_knots(pieces, breaks, corners), corners,
                              np.ones((len(pieces), 2)), bound, tol)


def _initial(source, start):
    chains = source.chains
    if start == "chains" or source.soft_breaks:
        return chains[:, 0].copy(), chains[:, 1].copy()
    brk = source.breaks
    cuts = np.unique(np.concatenate([brk, chains.ravel()]))
    return cuts[:-1], cuts[1:]


def _split_points(source, t0, t1, at):
    """Where each failing piece is cut: at its largest error (Alg. 6.1 line (3)), kept
    2 % of the piece from its ends, and for polylines off the vertices (a cut there
    would leave the two cubics different tangents)."""
    h = t1 - t0
    at = np.where(np.isfinite(at), at, 0.5 * (t0 + t1))
    at = np.clip(at, t0 + 0.02 * h, t1 - 0.02 * h)
    if source.soft_breaks:
        brk = source.breaks
        i = np.clip(np.searchsorted(brk, at), 1, len(brk) - 2)
        near = np.where(np.abs(brk[i - 1] - at) < np.abs(brk[i] - at), i - 1, i)
        near = np.clip(near, 1, len(brk) - 2)
        left = brk[near] - brk[near - 1]
        right = brk[near + 1] - brk[near]
        close = np.abs(at - brk[near]) < 0.1 * np.minimum(left, right)
        moved = np.where(right >= left, brk[near] + 0.25 * right, brk[near] - 0.25 * left)
        at = np.where(close, np.clip(moved, t0 + 0.02 * h, t1 - 0.02 * h), at)
    return at


def _approximate(source, tol, speeds, start, reparametrize=True):
    allowance = _allowance(source)
    if tol <= 4.0 * allowance:
        raise ValueError(f"tol {tol:.3g} is below what double precision can prove for a "
                         f"curve of this size (about {4.0 * allowance:.3g})")
    limit = (tol - allowance) ** 2
    floor = (1e-3 * tol) ** 2

    def attempt(t0, t1):
        """Lines (1)-(2) of Alg. 6.1 for the pieces [t0, t1], batched: the cubics, their
        speeds, the proven squared distance bound and where the largest error was."""
        p0, tan0, p3, tan1 = hermite.ends(source, t0, t1)
        sp, phi = hermite.fit_pieces(source, t0, t1, p0, tan0, p3, tan1,
                                     optimise=speeds == "optimal", reparametrize=reparametrize)
        cub = hermite.cubics(p0, tan0, p3, tan1, sp)
        if reparametrize:
            approximant = hermite.pair_approximants(source, t0, t1, cub, phi)
        else:
            approximant = cub
        F, W, owner, box = distance.error_model(source, t0, t1, approximant,
                                                per_pair=reparametrize)
        upper, best, at = distance.proven_max(F, W, owner, box, len(t0), limit,
                                              rtol=_TIGHTNESS, floor=floor)
        return [t0, t1, cub, sp, upper, best], at

    t0, t1 = _initial(source, start)
    done = []
    total = 0
    for _ in range(_MAX_ROUNDS):
        fit, at = attempt(t0, t1)
        ok = fit[4] <= limit
        done.append([part[ok] for part in fit])
        total += int(ok.sum())
        if np.all(ok):
            break
        bad = ~ok
        if total + 2 * int(bad.sum()) > _MAX_PIECES:
            raise ValueError(f"tol {tol:.3g} needs more than {_MAX_PIECES} cubics")
        cut = _split_points(source, t0[bad], t1[bad], at[bad])
        t0, t1 = np.concatenate([t0[bad], cut]), np.concatenate([cut, t1[bad]])
    else:
        raise ValueError(f"tol {tol:.3g} not reached after {_MAX_ROUNDS} subdivision rounds")
    order = np.argsort(np.concatenate([d[0] for d in done]), kind="stable")
    fit = [np.concatenate([d[i] for d in done])[order] for i in range(6)]
    if not source.soft_breaks:
        fit = _fewer_pieces(source, fit, attempt, limit)
        fit = _merge_neighbours(source, fit, attempt, limit)
    return _assemble(source, fit, allowance, tol)


def _chain_of(source, t0):
    chains = source.chains
    return np.clip(np.searchsorted(chains[:, 0], t0, side="right") - 1, 0, len(chains) - 1)


def _merge_neighbours(source, fit, attempt, limit):
    """Neighbouring cubics of a chain replaced by one where that one is proven within
    tol: the pairs (0, 1), (2, 3), ... of the ordered pieces in one batch, then the
    pairs (1, 2), (3, 4), ... among what is left (where very unequal errors make the
    rebalancing of ``_fewer_pieces`` miss: a short span with a tiny error next to one
    near tol)."""
    for parity in (0, 1):
        t0, t1 = fit[0], fit[1]
        if len(t0) < 2:
            break
        chain = _chain_of(source, t0)
        left = np.arange(parity, len(t0) - 1, 2)
        left = left[chain[left] == chain[left + 1]]
        if left.size == 0:
            continue
        new, _ = attempt(t0[left], t1[left + 1])
        ok = new[4] <= limit
        if not np.any(ok):
            continue
        gone = np.zeros(len(t0), dtype=bool)
        gone[left[ok]] = gone[left[ok] + 1] = True
        fit = [np.concatenate([old[~gone], part[ok]]) for old, part in zip(fit, new)]
        order = np.argsort(fit[0], kind="stable")
        fit = [part[order] for part in fit]
    return fit


def _fewer_pieces(source, fit, attempt, limit):
    """Re-cover each chain (a run between corners) with fewer cubics where the errors of
    Alg. 6.1's pieces say it can be done: the subdivision only halves, so a chain that
    needs 2.3 spans' worth of pieces ends up with 4 (the unit circle: 8 quarter-of-a-
    quadrant arcs where 5 fit). The error of a cubic with optimal speeds shrinks like
    h^6 with its length h (sixth-order contact), so e_i^(1/6) per piece is an additive
    measure of how much "error budget" a chain uses; m cubics breaking the chain at
    equal shares of it are each predicted near (sum e_i^(1/6) / m)^6. The smallest m
    predicted below 0.8 tol is tried (batched over the chains), one more where that
    fails; a chain keeps its old pieces unless all new ones are proven within tol."""
    t0, t1, _, _, _, best = fit    # the largest error found (upper may stop at tol)
    chains = source.chains
    chain = np.clip(np.searchsorted(chains[:, 0], t0, side="right") - 1, 0, len(chains) - 1)
    count = np.bincount(chain, minlength=len(chains))
    share = np.maximum(np.sqrt(np.maximum(best, 0.0)), 1e-300) ** (1.0 / 6.0)
    total = np.bincount(chain, weights=share, minlength=len(chains))
    m = np.maximum(1, np.ceil(total / (0.8 * np.sqrt(limit)) ** (1.0 / 6.0))).astype(int)
    # the cumulative share at the piece ends, per chain (piecewise linear in t)
    cum = np.concatenate([[0.0], np.cumsum(share)])
    edges = np.concatenate([t0, t1[-1:]])
    first = np.searchsorted(chain, np.arange(len(chains)))
    for _ in range(2):
        trying = np.flatnonzero(m < count)
        if trying.size == 0:
            break
        starts, ends, owner = [], [], []
        for c in trying:  # one entry per chain (few), the breaks themselves vectorised
            lo, hi = first[c], first[c] + count[c]
            levels = np.linspace(cum[lo], cum[hi], m[c] + 1)
            cuts = np.interp(levels, cum[lo:hi + 1], edges[lo:hi + 1])
            cuts[0], cuts[-1] = edges[lo], edges[hi]
            starts.append(cuts[:-1])
            ends.append(cuts[1:])
            owner.append(np.full(m[c], c))
        new, _ = attempt(np.concatenate(starts), np.concatenate(ends))
        owner = np.concatenate(owner)
        failed = np.zeros(len(chains), dtype=bool)
        failed[owner[new[4] > limit]] = True
        take = ~failed[owner]
        if np.any(take):
            keep = ~np.isin(chain, owner[take])
            fit = [np.concatenate([old[keep], part[take]]) for old, part in zip(fit, new)]
            order = np.argsort(fit[0], kind="stable")
            fit = [part[order] for part in fit]
            chain = np.concatenate([chain[keep], owner[take]])[order]
            count[owner[take]] = m[owner[take]]
            # the accepted chains are done; shares and first indices for the rest
            share = np.concatenate([share[keep], np.zeros(int(take.sum()))])[order]
            cum = np.concatenate([[0.0], np.cumsum(share)])
            edges = np.concatenate([fit[0], fit[1][-1:]])
            first = np.searchsorted(chain, np.arange(len(chains)))
        done = np.zeros(len(chains), dtype=bool)
        done[owner[take]] = True
        m = np.where(done, count, m + failed)
    return fit


def _assemble(source, fit, allowance, tol):
    t0, t1, pieces, speeds, upper, _ = fit
    breaks = np.concatenate([t0, t1[-1:]])
    # neighbours share the end point exactly (the same source evaluation at the cut)
    pieces = pieces.copy()
    pieces[1:, 0] = pieces[:-1, 3]
    corners = np.isin(t0[1:], source.chains[1:, 0])
    bound = float(np.sqrt(max(float(upper.max()), 0.0))) + allowance
    return CubicApproximation(pieces, breaks, c1_knots(pieces, breaks, corners), corners,
                              speeds, bound, tol)
