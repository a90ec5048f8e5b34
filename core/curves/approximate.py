"""C¹ piecewise-cubic approximation within a proven tolerance (Alg. 6.1), for curves of
any order, rational or not (``cubic_approximation``), and for polylines (``fit_cubics``).

Alg. 6.1, batched over every open piece at once:
(1) a Hermite cubic per piece (end points and tangent directions of the source; the
    speeds chosen by ``hermite.fit``, or the source's speed),
(2) the distance δ between cubic and source, raised to the source's order symbolically
    and bounded globally (``distance``); the cubic is compared at a reparametrised
    parameter phi(v), one polynomial per source piece it overlaps, fitted to its foot
    points on that piece (``hermite.fit``, on the rows of ``distance.Rows``), which leaves the bound valid both ways (phi
    maps [0, 1] onto [0, 1]) and brings it within a few per cent of the true distance
    instead of adding the tangential drift of the two parametrisations,
(3) pieces whose proven bound exceeds the tolerance are subdivided at the parameter of
    their largest error (kept 2 % of the piece away from its ends), where the new ends
    interpolate the source, so the error there is zero;
then (beyond the thesis) each chain is re-covered with fewer cubics where that is
proven too (``_fewer_pieces``: rebalanced breaks and neighbour merges, batched), since
halving alone cannot land on, say, 5 pieces.
Pieces never cross a corner of the source (a knot where the tangent direction jumps):
corners stay corners, and everywhere else neighbouring cubics share the source's tangent
direction (G¹, C¹ under ``result.knots``).
"""
import numpy as np

from ..spline import bezier
from . import distance, hermite, spans
from .result import CubicApproximation, c1_knots
from .source import check_tolerance, from_polyline, from_spline

EPS = np.finfo(float).eps
SPEEDS = ("optimal", "source")
METHODS = ("fewest", "fast")
# Work limits: Alg. 6.1 rounds, and cubics in the answer.
_MAX_ROUNDS = 200
_MAX_PIECES = 200_000
# batched attempts at fewer pieces after the subdivision (a second one lowers the random
# test curves' total by a few per cent, within the counts' noise, for +20 % time)
_REDUCE_PASSES = 1
_TIGHTNESS = 0.1    # proven bound² within (1 + this) of the largest error² found


def cubic_approximation(curve, tol, speeds="optimal", start="spans", reparametrize=True,
                        fewer_pieces=True, method="fewest"):
    """C¹ piecewise cubic Bézier approximation of ``curve`` (a one-parameter
    ``core.Spline``, any order, rational or not, any dimension, any knots) within the
    distance ``tol`` (Alg. 6.1): a ``CubicApproximation`` whose ``bound`` ≤ tol is the
    proven maximum distance both ways. A polynomial curve of order ≤ 4 comes back exact
    (its own Bézier pieces, degree-raised). ``speeds``: "optimal" (default) or "source"
    (the thesis' choice, a = b = 1). ``start``: "spans" starts from the source's Bézier
    pieces, "chains" from whole runs between corners. ``reparametrize=False`` proves the
    bound on the plain parametric distance ‖C(t) − B(v)‖ (the thesis' δ).
    ``fewer_pieces=False`` stops after the subdivision (about 2.5x faster, up to twice
    the cubics: the unit circle at 1e-4 takes 8 instead of 5).

    ``method``: "fewest" (default) is the above; "fast", for polynomial curves, goes
    span by span, halving at the middle, with the speeds in closed form and the plain
    parametric distance proven on the error's Bézier coefficients (``spans``: about
    five times faster, 1.7 times the cubics on the random test curves; ``start``,
    ``reparametrize`` and ``fewer_pieces`` do not apply); rational curves take the
    default route under either method."""
    if fewer_pieces not in (True, False):
        raise ValueError(f"fewer_pieces must be True or False, got {fewer_pieces!r}")
    tol = check_tolerance(tol)
    if speeds not in SPEEDS:
        raise ValueError(f"speeds must be one of {SPEEDS}, got {speeds!r}")
    if start not in ("spans", "chains"):
        raise ValueError(f"start must be 'spans' or 'chains', got {start!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    source = from_spline(curve)
    if not source.rational and source.order <= 4:
        return _exact(source, tol)
    if method == "fast" and not source.rational:
        allowance = _checked_allowance(source, tol)
        t0, t1, cub, sp, bound = spans.approximate(source, tol - allowance,
                                                   optimise=speeds == "optimal",
                                                   max_pieces=_MAX_PIECES, tol=tol)
        return _assemble(source, [t0, t1, cub, sp, bound ** 2, None], allowance, tol)
    return _approximate(source, tol, speeds, start, reparametrize, fewer_pieces)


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


def _checked_allowance(source, tol):
    allowance = _allowance(source)
    if tol <= 4.0 * allowance:
        raise ValueError(f"tol {tol:.3g} is below what double precision can prove for a "
                         f"curve of this size (about {4.0 * allowance:.3g})")
    return allowance


def _approximate(source, tol, speeds, start, reparametrize=True, fewer_pieces=True):
    allowance = _checked_allowance(source, tol)
    limit = (tol - allowance) ** 2
    floor = (1e-3 * tol) ** 2

    def attempt(t0, t1):
        """Lines (1)-(2) of Alg. 6.1 for the pieces [t0, t1], batched: the cubics, their
        speeds, the proven squared distance bound and where the largest error was."""
        rows = distance.Rows(source, t0, t1)
        cub, sp, approximant = hermite.fit(source, rows, optimise=speeds == "optimal",
                                           reparametrize=reparametrize)
        F, W, owner, box = distance.error_model(source, rows, approximant,
                                                per_row=reparametrize)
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
    if fewer_pieces and not source.soft_breaks and len(fit[0]) > 1:
        for _ in range(_REDUCE_PASSES):
            before = len(fit[0])
            fit = _fewer_pieces(source, fit, attempt, limit)
            if len(fit[0]) == before:
                break
    return _assemble(source, fit, allowance, tol)


def _chain_of(source, t0):
    chains = source.chains
    return np.clip(np.searchsorted(chains[:, 0], t0, side="right") - 1, 0, len(chains) - 1)


def _rebalanced(chain, count, share, edges, chains_tried):
    """Breaks of each tried chain at equal shares of its error budget: (t0, t1, owner)."""
    cum = np.concatenate([[0.0], np.cumsum(share)])
    first = np.searchsorted(chain, np.arange(len(count)))
    starts, ends, owner = [], [], []
    for c, pieces in chains_tried:  # one entry per chain tried (few): breaks vectorised
        lo, hi = first[c], first[c] + count[c]
        levels = np.linspace(cum[lo], cum[hi], pieces + 1)
        cuts = np.interp(levels, cum[lo:hi + 1], edges[lo:hi + 1])
        cuts[0], cuts[-1] = edges[lo], edges[hi]
        starts.append(cuts[:-1])
        ends.append(cuts[1:])
        owner.append(np.full(pieces, c))
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(owner)


def _fewer_pieces(source, fit, attempt, limit):
    """Each chain (a run between corners) re-covered with fewer cubics where that is
    proven within tol, all candidates in one batched attempt:
    - rebalanced breaks: Alg. 6.1 only halves, so a chain that needs 2.3 spans' worth
      of pieces ends up with 4 (the unit circle: 8 arcs of 45° where 5 fit). The error
      of a cubic with optimal speeds shrinks like h^6 with its length h (sixth-order
      contact), so e_i^(1/6) per piece (e_i the largest error found) is an additive
      measure of the chain's "error budget"; m cubics breaking the chain at equal shares
      are each predicted near (sum e_i^(1/6) / m)^6. The smallest m predicted below
      0.8 tol and m + 1 are tried;
    - neighbour merges: every pair of neighbouring cubics in a chain as one (where very
      unequal errors fool the model: a short span with a tiny error next to one near
      tol); of the pairs proven, the most that do not overlap (every other one of each
      run of consecutive pairs).
    Per chain the candidate with the fewest cubics wins; the old pieces stay otherwise."""
    t0, t1, best = fit[0], fit[1], fit[5]   # best: the largest error found (upper may stop at tol)
    n_chains = len(source.chains)
    chain = _chain_of(source, t0)
    count = np.bincount(chain, minlength=n_chains)
    share = np.maximum(np.sqrt(np.maximum(best, 0.0)), 1e-300) ** (1.0 / 6.0)
    total = np.bincount(chain, weights=share, minlength=n_chains)
    m = np.maximum(1, np.ceil(total / (0.8 * np.sqrt(limit)) ** (1.0 / 6.0))).astype(int)
    tried = [(c, k) for c in np.flatnonzero(m < count) for k in (m[c], m[c] + 1)
             if k < count[c]]
    edges = np.concatenate([t0, t1[-1:]])
    left = np.flatnonzero(chain[:-1] == chain[1:])         # pairs (i, i + 1) in a chain
    if not tried and left.size == 0:
        return fit
    if tried:
        r0, r1, r_owner = _rebalanced(chain, count, share, edges, tried)
        r_size = np.concatenate([np.full(k, k) for _, k in tried])
    else:
        r0 = r1 = r_owner = r_size = np.zeros(0, dtype=int)
    new, _ = attempt(np.concatenate([r0, t0[left]]).astype(float),
                     np.concatenate([r1, t1[left + 1]]).astype(float))
    ok = new[4] <= limit
    nr = len(r0)
    # rebalancing: per (chain, size) candidate, all its pieces proven
    best_size = count.astype(float)
    choice = np.full(n_chains, -1)                         # -1 old, 0 merges, k rebalanced
    if nr:
        key = r_owner * (count.max() + 2) + r_size
        keys, inverse = np.unique(key, return_inverse=True)
        good = np.bincount(inverse, weights=~ok[:nr], minlength=len(keys)) == 0
        for k_id in np.flatnonzero(good):   # few candidates
            c, size = divmod(int(keys[k_id]), int(count.max() + 2))
            if size < best_size[c]:
                best_size[c], choice[c] = size, size
    # merges: runs of consecutive proven pairs, every other pair of each run
    merged = ok[nr:]
    take = np.zeros(len(left), dtype=bool)
    if left.size:
        pos = np.flatnonzero(merged)
        if pos.size:
            run_start = np.r_[True, (left[pos][1:] != left[pos][:-1] + 1)
                              | (chain[left[pos]][1:] != chain[left[pos]][:-1])]
            run_id = np.cumsum(run_start) - 1
            first_in_run = np.flatnonzero(run_start)
            take[pos[(np.arange(pos.size) - first_in_run[run_id]) % 2 == 0]] = True
    saved = np.bincount(chain[left[take]], minlength=n_chains)
    merge_better = (count - saved < best_size) & (saved > 0)
    choice[merge_better] = 0
    if np.all(choice == -1):
        return fit
    # merged chains: the untouched pieces plus the merged pairs
    merged_pairs = take & (choice[chain[left]] == 0)
    gone = np.zeros(len(t0), dtype=bool)
    gone[left[merged_pairs]] = gone[left[merged_pairs] + 1] = True
    keep_old = (choice[chain] == -1) | ((choice[chain] == 0) & ~gone)
    rebal = np.zeros(nr, dtype=bool)
    if nr:
        rebal = (choice[r_owner] > 0) & (r_size == choice[r_owner])
    add = np.concatenate([rebal, merged_pairs])
    fit = [np.concatenate([old[keep_old], part[add]]) for old, part in zip(fit, new)]
    order = np.argsort(fit[0], kind="stable")
    return [part[order] for part in fit]
def _assemble(source, fit, allowance, tol):
    t0, t1, pieces, speeds, upper, _ = fit
    breaks = np.concatenate([t0, t1[-1:]])
    # neighbours share the end point exactly (the same source evaluation at the cut)
    pieces = pieces.copy()
    pieces[1:, 0] = pieces[:-1, 3]
    corners = np.isin(t0[1:], source.chains[1:, 0]) if len(source.chains) > 1 \
        else np.zeros(len(t0) - 1, dtype=bool)
    bound = float(np.sqrt(max(float(upper.max()), 0.0))) + allowance
    return CubicApproximation(pieces, breaks, c1_knots(pieces, breaks, corners), corners,
                              speeds, bound, tol)
