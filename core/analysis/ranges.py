"""Guaranteed ranges of property surfaces (thesis 2.2 bounds, applied to the property
splines of chapter 4 and 6.3-6.5: K eq. 4.8, |L| eq. 4.10, ψ, φ, ξ eqs. 4.11-4.14, the
slope eq. 6.5, speed eq. 6.11, twist eqs. 6.12-6.13).

``guaranteed_range`` encloses a property over the whole domain, ends within ``tol``
(relative) of values attained at reported parameters; :class:`TrueRange` is its result. A
property that is one exact signed spline (K, |L|, |K|) with no undefined point goes to
``core.solve.extrema`` (branch and bound on the coefficient hull). Everything else goes through
this module's subdivision (``enclose``): the exact splines (squares with their sign
spline, ψ and φ over their shared denominator for max |κ|) are cut into Bézier boxes, each
box enclosed from the hull of its coefficients (of numerator/denominator ratios when
rational, ``part_bounds``) and mapped through the monotone final transform (sqrt, atan2,
1/x; a tangent/secant linearisation keeps the correlation of ψ and φ, ``_maxk_bounds``),
boxes halved along the axis where they vary most and pruned against corner values.
Squares are clamped at 0, which is why they do not go through ``core.solve.extrema``: their
double zeros make a plain hull search crawl. Boxes around undefined points (‖n̂‖² <
eps · max ‖n̂‖²) are excluded once small (``exclude_size``), and the result says where; a
denominator that vanishes where the normal does not makes the range unbounded, reported
as ±inf with ``bounded=False``, never as a finite guess. A search that runs out of budget
still returns an enclosure, with ``tight=False`` (e.g. max |κ| of a torus: constant 1/r,
while ψ and φ vary, so no box is ever exact).

Shapes: Bézier pieces (N, k_u, k_v, C) per part, boxes (N, 4) = (u0, u1, v0, v1), per-box
bounds (N,) (a group: (N, k)), corner values (N, 4).
"""
from dataclasses import dataclass

import numpy as np

from ..spline import basis as _basis
from ..spline import bezier as _bezier
from ..solve import BoxBatch, SequenceResult, branch_and_bound, extrema


# ====================================================================== result


@dataclass
class TrueRange(SequenceResult):
    """Guaranteed range of a property over the surface.

    lo, hi: the enclosure (lo <= every value <= hi over the domain, excluded boxes
    aside); ±inf when unbounded. attained_lo, attained_hi: property values attained at
    parameter points found by the search (so hi - attained_hi bounds the overestimate),
    at (u, v) = attained_lo_at, attained_hi_at.
    tight: the enclosure is within ``tol`` of attained values (False when the search hit
    its limits; the enclosure is still guaranteed). bounded: False when a denominator
    vanishes away from undefined points (lo/hi are then ±inf). excluded: parameter boxes
    of at most ``exclude_size`` around undefined points (‖n̂‖² < eps · max) were left
    out; excluded_fraction is their share of the parameter domain, excluded_boxes (M, 4)
    their (u0, u1, v0, v1). method: 'core.bounds' (one exact spline, no undefined point)
    or 'subdivision' (this module's branch and bound)."""
    lo: float
    hi: float
    attained_lo: float
    attained_hi: float
    attained_lo_at: tuple
    attained_hi_at: tuple
    tight: bool
    bounded: bool
    excluded: bool
    excluded_fraction: float
    excluded_boxes: np.ndarray
    method: str

    def _sequence(self):  # lo, hi = prop.true_range()
        return (self.lo, self.hi)


# ====================================================================== the engine
# A range *part* is a scalar Spline (polynomial or rational) or a tuple of polynomial
# scalar splines (num_1, ..., num_k, den): k rationals sharing one denominator, kept
# together so that a bound may combine them coefficient by coefficient. On the boxes of
# the search every part is an array of Bézier pieces (N, k_u, k_v, C): C = 1 polynomial,
# 2 rational (num, den), k + 1 for a group.


def _part_splines(part):
    return list(part) if isinstance(part, tuple) else [part]


def common_pieces(parts):
    """Bézier pieces of all parts on the union of their breakpoints: (list of (N, k_u,
    k_v, C) arrays, boxes (N, 4) = (u0, u1, v0, v1), kinds)."""
    flat = [s for part in parts for s in _part_splines(part)]
    brk = [np.unique(np.concatenate([_basis.breakpoints(s.knots[a], s.orders[a])
                                     for s in flat])) for a in range(2)]
    pieces = []
    for s in flat:
        for axis in range(2):
            missing = np.setdiff1d(brk[axis], _basis.breakpoints(s.knots[axis], s.orders[axis]))
            if missing.size:
                s = s.insert_knots(axis, missing)
        arr, _ = s.bezier_pieces()
        pieces.append(arr.reshape((-1,) + arr.shape[2:]))
    out, kinds, i = [], [], 0
    for part in parts:
        if isinstance(part, tuple):
            group = pieces[i:i + len(part)]
            i += len(part)
            ku = max(g.shape[1] for g in group)
            kv = max(g.shape[2] for g in group)
            group = [_bezier.elevate(_bezier.elevate(g, 0, ku - g.shape[1]), 1, kv - g.shape[2])
                     for g in group]
            out.append(np.concatenate(group, axis=-1))
            kinds.append("group")
        else:
            out.append(pieces[i])
            i += 1
            kinds.append("rational" if part.rational else "poly")
    U0, V0 = np.meshgrid(brk[0][:-1], brk[1][:-1], indexing="ij")
    U1, V1 = np.meshgrid(brk[0][1:], brk[1][1:], indexing="ij")
    boxes = np.stack([U0.ravel(), U1.ravel(), V0.ravel(), V1.ravel()], axis=-1)
    return out, boxes, kinds


def part_bounds(pieces, kind):
    """Per-box enclosure (lo, hi) of a scalar part from its Bézier coefficients (convex
    hull; of the ratios when rational, valid where every denominator coefficient is > 0,
    else (-inf, inf)). For a group: arrays (N, k)."""
    if kind == "poly":
        c = pieces[..., 0]
        return c.min(axis=(1, 2)), c.max(axis=(1, 2))
    num, den = pieces[..., :-1], pieces[..., -1:]
    ok = den.min(axis=(1, 2, 3)) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / np.where(den > 0, den, 1.0)
    lo = np.where(ok[:, None], r.min(axis=(1, 2)), -np.inf)
    hi = np.where(ok[:, None], r.max(axis=(1, 2)), np.inf)
    if kind == "rational":
        return lo[:, 0], hi[:, 0]
    return lo, hi


def _corner_values(corners, kind):
    """Exact part values from the coefficients at the box corners (``BoxBatch.corners``,
    (N, 4, C)): (N, 4) (group: (N, 4, k))."""
    if kind == "poly":
        return corners[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = corners[..., :-1] / corners[..., -1:]
    return r[..., 0] if kind == "rational" else r


def _variation(pieces, axis):
    """Largest coefficient step along ``axis`` relative to the coefficients' size (on
    every few rows of the other axis, first and last column: a cheap guide)."""
    k = pieces.shape[1 + axis]
    if k == 1:
        return np.zeros(pieces.shape[0])
    other = 2 - axis
    step = max(1, pieces.shape[other] // 6)
    cols = [0, pieces.shape[-1] - 1] if pieces.shape[-1] > 1 else [0]
    sub = pieces[:, ::step, :][..., cols] if other == 1 else pieces[:, :, ::step][..., cols]
    d = np.abs(np.diff(sub, axis=1 + axis)).max(axis=(1, 2))
    size = np.abs(sub).max(axis=(1, 2)) + 1e-300
    return (d / size).max(axis=-1)


def enclose(parts, kinds, boxes, interval, point, normsq, eps_normsq, tol, floor,
            exclude_size, max_steps=80, max_boxes=1 << 13, budget=2e9):
    """Branch and bound over Bézier boxes for the range of a property (the engine of
    ``core.solve.boxes``; ``boxes`` (N, 4) = (u0, u1, v0, v1)).

    Bound mapping: ``interval(pieces list)`` -> (lo, hi) per box, an enclosure of the
    property on the box; attained values: ``point(corner values list)`` -> (N, 4) property
    values at the box corners. ``normsq`` = [nn pieces, w pieces or None] or None: boxes
    whose ‖n̂‖² lower bound is <= eps_normsq are *near undefined*; once their shorter side
    is below ``exclude_size`` of the domain's and they still matter, they are excluded.
    Pruning: boxes whose enclosure is within ``tol`` of the attained values settle.
    Halving: along the axis where the parts vary most. Stop rule: nothing left to
    decide, or (the enclosure still guaranteed, ``tight`` False) ``max_steps`` halvings,
    more than ``max_boxes`` live boxes, or about ``budget`` flops spent on the boxes."""
    arrays = list(parts)
    n_parts = len(arrays)
    if normsq is not None:
        arrays += list(normsq)
    dom = np.array([boxes[:, 1].max() - boxes[:, 0].min(),
                    boxes[:, 3].max() - boxes[:, 2].min()])
    total_area = float(np.prod(dom))
    st = dict(best_lo=np.inf, best_hi=-np.inf, at_lo=(np.nan, np.nan), at_hi=(np.nan, np.nan),
              settled_lo=np.inf, settled_hi=-np.inf, tight=True, bounded=True, spent=0.0)
    excluded = []

    def assess(batch, fresh, step):
        arrays, boxes = batch.arrays, batch.box.reshape(-1, 4)
        st["spent"] += sum(a.size * max(a.shape[1:3]) for a in arrays if a is not None)
        pieces = arrays[:n_parts]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            lo, hi = interval(pieces)
            vals = point([_corner_values(batch.corners(i), k) for i, k in enumerate(kinds)])
        if normsq is not None:
            nn_p, w_p = arrays[n_parts], arrays[n_parts + 1]
            nn_lo = nn_p[..., 0].min(axis=(1, 2))
            nn_c = batch.corners(n_parts)[..., 0]
            if w_p is not None:
                nn_lo = nn_lo / w_p[..., 0].max(axis=(1, 2)) ** 6
                nn_c = nn_c / batch.corners(n_parts + 1)[..., 0] ** 6
            near = nn_lo <= eps_normsq
            vals = np.where(nn_c > eps_normsq, vals, np.nan)
        else:
            near = np.zeros(len(lo), dtype=bool)
        # attained values: NaN only where undefined (1/0 = inf is attained, e.g. the radius
        # of a flat point)
        if np.any(~np.isnan(vals)):
            i_lo = np.nanargmin(vals)
            i_hi = np.nanargmax(vals)
            if vals.flat[i_lo] < st["best_lo"] or np.isnan(st["at_lo"][0]):
                st["best_lo"] = float(vals.flat[i_lo])
                st["at_lo"] = batch.corner_params(*divmod(int(i_lo), 4))
            if vals.flat[i_hi] > st["best_hi"] or np.isnan(st["at_hi"][0]):
                st["best_hi"] = float(vals.flat[i_hi])
                st["at_hi"] = batch.corner_params(*divmod(int(i_hi), 4))
        best_lo, best_hi = st["best_lo"], st["best_hi"]
        mag = max(abs(best_lo) if np.isfinite(best_lo) else 0.0,
                  abs(best_hi) if np.isfinite(best_hi) else 0.0)
        tol_abs = tol * mag + floor
        work = (((hi > best_hi + tol_abs) & (hi > best_hi))
                | ((lo < best_lo - tol_abs) & (lo < best_lo)) | np.isnan(lo) | np.isnan(hi))
        settle = ~work
        if np.any(settle):
            st["settled_lo"] = min(st["settled_lo"], float(lo[settle].min()))
            st["settled_hi"] = max(st["settled_hi"], float(hi[settle].max()))
        small = (batch.sides() / dom).min(axis=1) <= exclude_size
        drop = work & near & small
        if np.any(drop):
            excluded.append(boxes[drop])
        work &= ~drop
        if not np.any(work):
            return None
        if step == max_steps or 2 * int(work.sum()) > max_boxes or st["spent"] > budget:
            st["tight"] = False
            if np.any(work & ~(np.isfinite(lo) & np.isfinite(hi))):
                st["bounded"] = False
            st["settled_lo"] = min(st["settled_lo"], float(np.nanmin(np.where(work, lo, np.inf))))
            st["settled_hi"] = max(st["settled_hi"],
                                   float(np.nanmax(np.where(work, hi, -np.inf))))
            return None
        guide = [arrays[0]] + ([arrays[n_parts]] if normsq is not None else [])
        var_u = sum(_variation(a[work], 0) for a in guide)
        var_v = sum(_variation(a[work], 1) for a in guide)
        return work, np.where(var_v > var_u, 1, 0)

    branch_and_bound(BoxBatch(arrays, boxes.reshape(-1, 2, 2)), assess)
    lo_out = min(st["settled_lo"], st["best_lo"])
    hi_out = max(st["settled_hi"], st["best_hi"])
    bounded = st["bounded"]
    if not (np.isfinite(lo_out) and np.isfinite(hi_out)):
        bounded = False
    ex = np.concatenate(excluded) if excluded else np.zeros((0, 4))
    ex_area = float(np.sum((ex[:, 1] - ex[:, 0]) * (ex[:, 3] - ex[:, 2])))
    return dict(lo=lo_out, hi=hi_out, attained_lo=st["best_lo"], attained_hi=st["best_hi"],
                attained_lo_at=st["at_lo"], attained_hi_at=st["at_hi"], tight=st["tight"],
                bounded=bounded, excluded=len(ex) > 0, excluded_boxes=ex,
                excluded_fraction=ex_area / total_area if total_area > 0 else 0.0)


# ---------------------------------------------------------------- range specifications


def _sqrt_iv(lo, hi):
    return np.sqrt(np.maximum(lo, 0.0)), np.sqrt(np.maximum(hi, 0.0))


def _signed_sqrt_iv(sign_b, sq_b):
    """Bounds of sign(s) · sqrt(q) from bounds of s and q (q >= 0)."""
    (slo, shi), (qlo, qhi) = sign_b, sq_b
    rlo, rhi = _sqrt_iv(qlo, qhi)
    lo = np.where(slo >= 0, rlo, -rhi)
    hi = np.where(shi <= 0, -rlo, rhi)
    return lo, hi


def _abs_iv(lo, hi):
    alo = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    return alo, np.maximum(np.abs(lo), np.abs(hi))


class _Range:
    """How a property's range is found: ``parts()`` (the exact splines, see the engine),
    ``interval(pieces, kinds)`` and ``point(corner values)`` for the subdivision, and for
    a single monotone part ``transform(lo, hi)`` (an interval map), which also allows the
    direct ``core.solve.extrema`` route."""

    def __init__(self, parts, interval=None, point=None, transform=None):
        self.parts = parts
        self.transform = transform
        if transform is not None:
            interval = interval or (lambda p, k: transform(*part_bounds(p[0], k[0])))
            point = point or (lambda c: transform(c[0], c[0])[0])
        self.interval = interval
        self.point = point


def _identity(lo, hi):
    return lo, hi


def _nonneg(lo, hi):
    return np.maximum(lo, 0.0), np.maximum(hi, 0.0)


def _signed_sqrt_range(parts):
    """Range of sign(parts[0]) · sqrt(parts[1])."""
    def interval(p, k):
        return _signed_sqrt_iv(part_bounds(p[0], k[0]), part_bounds(p[1], k[1]))

    def point(c):
        return np.sign(c[0]) * np.sqrt(np.maximum(c[1], 0.0))

    return _Range(parts, interval, point)


def _maxk_bounds(p, k):
    """Enclosure of max |κ| = (sqrt(ψ) + sqrt(φ)) / 2 (eqs. 4.11, 4.12) on each box from the group (Nψ, Nφ, D): the
    plain interval bound, tightened by the tangent line of the concave sqrt at the corner
    means (above) and its secant over the hull (below), both linear in ψ and φ, so that
    their common-denominator combination is bounded coefficient by coefficient (this keeps
    the correlation between ψ and φ that interval arithmetic loses, e.g. on a torus whose
    max |κ| is constant while H and φ vary)."""
    G = p[0]
    num, den = G[..., :2], G[..., 2]
    ok = den.min(axis=(1, 2)) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / np.where(den > 0, den, 1.0)[..., None]  # (N, ku, kv, 2)
    qlo = np.where(ok[:, None], r.min(axis=(1, 2)), 0.0)
    qhi = np.where(ok[:, None], r.max(axis=(1, 2)), np.inf)
    slo, shi = _sqrt_iv(qlo, qhi)
    lo = 0.5 * slo.sum(axis=1)
    hi = 0.5 * shi.sum(axis=1)
    # tangent lines at q0 (corner means): sqrt(q) <= sqrt(q0)/2 + q / (2 sqrt(q0))
    q0 = np.maximum(r[:, [0, 0, -1, -1], [0, -1, 0, -1]].mean(axis=1), 0.0)  # (N, 2)
    pos = q0 > 0
    alpha = np.where(pos, 0.5 / np.sqrt(np.where(pos, q0, 1.0)), 0.0)
    lin = np.einsum("nijc,nc->nij", r, alpha)
    const = np.where(pos, 0.5 * np.sqrt(q0), shi)  # a zero q0 keeps the interval term
    hi2 = 0.5 * (const.sum(axis=1) + lin.max(axis=(1, 2)))
    # secants over [qlo+, qhi]: sqrt(q) >= sqrt(a) + s (q - a)
    a = np.maximum(qlo, 0.0)
    width = qhi - a
    s = np.where(width > 0, (np.sqrt(np.maximum(qhi, 0.0)) - np.sqrt(a))
                 / np.where(width > 0, width, 1.0), 0.0)
    lin_lo = np.einsum("nijc,nc->nij", r, s)
    lo2 = 0.5 * ((np.sqrt(a) - s * a).sum(axis=1) + lin_lo.min(axis=(1, 2)))
    lo = np.where(ok & np.isfinite(lo2), np.maximum(lo, lo2), lo)
    hi = np.where(ok & np.isfinite(hi2), np.minimum(hi, hi2), np.where(ok, hi, np.inf))
    return lo, hi


def _maxk_point(c):
    """(sqrt(ψ) + sqrt(φ)) / 2 at the box corners (eqs. 4.11, 4.12)."""
    q = np.maximum(c[0], 0.0)  # (N, 4, 2)
    return 0.5 * np.sqrt(q).sum(axis=-1)


# ====================================================================== the range of a property


def undefined_range(domain):
    """The range of a property undefined everywhere (a degenerate surface): NaN ends,
    unbounded, the whole domain excluded, ``method == "undefined"``."""
    (u0, u1), (v0, v1) = domain
    nan = float("nan")
    return TrueRange(lo=nan, hi=nan, attained_lo=nan, attained_hi=nan,
                     attained_lo_at=(nan, nan), attained_hi_at=(nan, nan), tight=False,
                     bounded=False, excluded=True, excluded_fraction=1.0,
                     excluded_boxes=np.array([[u0, u1, v0, v1]], dtype=float),
                     method="undefined")


def _natural_scale(unit, size):
    size = max(size, 1e-100)  # 1e-300 ** 2 underflows to 0 (ZeroDivisionError)
    return {"1/m": 1.0 / size, "1/m²": 1.0 / size ** 2, "m": size, "degrees": 90.0}.get(unit, 1.0)


def guaranteed_range(rng, forms, needs_normal, eps, unit, tol, exclude_size, budget):
    """Guaranteed [min, max] over the domain of the property whose range is specified by
    ``rng`` (a :class:`_Range`) on the surface of ``forms``: a :class:`TrueRange`, see
    ``PropertySurface.true_range`` for the arguments. ``core.solve.extrema`` when the property is
    one exact spline mapped by the identity or |x| and nothing is near undefined, else the
    subdivision of ``enclose``."""
    parts = rng.parts()
    normsq = None
    if needs_normal:
        normsq = [forms.nn] + ([forms.w] if forms.rational else [])
    pieces, boxes, kinds = common_pieces(list(parts) + (normsq or []))
    n = len(parts)
    nparts = None
    if normsq is not None:
        nparts = pieces[n:n + 2] + ([] if forms.rational else [None])
    eps_normsq = eps * forms.normsq_reference
    floor = 1e-12 * _natural_scale(unit, forms.size)
    out = None
    if rng.transform in (_identity, _abs_iv) and kinds[0] != "group":
        out = _range_by_bounds(parts[0], rng.transform, nparts, eps_normsq, tol, floor)
    if out is None:
        res = enclose(pieces[:n], kinds[:n], boxes, lambda p: rng.interval(p, kinds[:n]),
                       rng.point, nparts, eps_normsq, tol, floor, exclude_size,
                       budget=budget)
        out = TrueRange(method="subdivision", **res)
    return out


def _range_by_bounds(part, transform, nparts, eps_normsq, tol, floor):
    """``core.solve.extrema`` on the single exact spline, mapped by the monotone transform;
    only when no point is near undefined and every denominator coefficient is > 0."""
    if nparts is not None:
        nn_lo = nparts[0][..., 0].min(axis=(1, 2))
        if nparts[1] is not None:
            nn_lo = nn_lo / nparts[1][..., 0].max(axis=(1, 2)) ** 6
        if np.any(nn_lo <= eps_normsq):
            return None
    if part.rational and np.any(part.coefs[..., -1] <= 0):
        return None
    vals = part.coefs[..., 0] / part.coefs[..., -1] if part.rational else part.coefs[..., 0]
    mag = float(np.max(np.abs(vals))) if vals.size else 0.0
    try:
        ext = extrema(part, tol=max(0.25 * tol * mag, floor, 1e-300))
    except ValueError:
        return None
    lo, hi = transform(np.array([ext.lo]), np.array([ext.hi]))
    ends = np.array([ext.min_value, ext.max_value])
    image = transform(ends, ends)[0]  # the transform of each attained value
    at = [tuple(map(float, ext.min_at)), tuple(map(float, ext.max_at))]
    alo, ahi = float(image.min()), float(image.max())
    at_lo, at_hi = at[int(image.argmin())], at[int(image.argmax())]
    if transform is _abs_iv and ext.min_value <= 0 <= ext.max_value:
        alo, at_lo = 0.0, (np.nan, np.nan)  # continuous, takes both signs: takes 0
    return TrueRange(lo=float(lo[0]), hi=float(hi[0]), attained_lo=alo, attained_hi=ahi,
                     attained_lo_at=at_lo, attained_hi_at=at_hi,
                     tight=bool(ext.converged), bounded=True, excluded=False,
                     excluded_fraction=0.0, excluded_boxes=np.zeros((0, 4)),
                     method="core.bounds")

