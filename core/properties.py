"""Property surfaces: exact curvature, steepness, speed and twist of NURBS surfaces
(thesis chapter 4, 5.3.2 eq. 5.7, 6.3-6.5).

Every property is built once, symbolically, from the polynomial pieces of
:mod:`core.forms` (F = P / w, n̂ = S_u × S_v = N / w³, ...). A :class:`PropertySurface`
holds

- ``exact``: the exact property spline, a scalar :class:`core.Spline`, rational where the
  formula is a quotient (``exact.numerator()`` / ``exact.denominator()`` read separately).
  For the square-root properties (H, κ_n, speed, twist, ...) it is the exact *square*
  (``exact_is == "square"``; H², κ_u², Ŝ, ‖S_uv‖², ...) and ``sign`` is the polynomial
  spline whose sign the property has. Built on first use (elevation to a common basis
  is the expensive step of a build).
- ``components``: the few polynomial splines a live update evaluates (the factors of the
  exact numerator and denominator, at their own low degree: Lh rather than Kn = w⁴ Lh),
  one ``grid`` call each through cached basis matrices, combined pointwise. What is
  pointwise is stated per property: products of the evaluated factors (and of w), then a
  final division, square root, absolute value or arctangent; never a derivative.

Shapes: parameter samples ``us`` (n_u,), ``vs`` (n_v,); values and masks (n_u, n_v).

Undefined points: where ‖n̂‖² is below ``eps`` (default 1e-8) times its largest value on the
surface (:attr:`SurfaceForms.normsq_reference`), the normal and everything built on it is
undefined: poles and collapsed edges. Near such points numerator and denominator vanish
together and the rounding of their coefficients dominates: the relative error of K, H,
κ_n grows like 1e-16 / (‖n̂‖² / max ‖n̂‖²) (measured at a sphere's poles), so the default
keeps every defined value to ~1e-8. ``evaluate_grid`` returns that mask (values there
are NaN, class -1 for the trichotomy); properties that do not use the normal (speed, total
twist) are defined everywhere.

Ranges: ``true_range(tol)`` encloses the property over the whole domain, ends within
``tol`` (relative) of values attained at reported parameters. A property that is one
exact signed spline (K, |L|, |K|) with no undefined point goes to ``core.bounds`` (branch
and bound on the coefficient hull). Everything else goes through this module's
subdivision: the exact splines (squares with their sign spline, ψ and φ over their shared
denominator for max |κ|) are cut into Bézier boxes, each box enclosed from the hull of its
coefficients (of numerator/denominator ratios when rational) and mapped through the
monotone final transform (sqrt, atan2, 1/x; a tangent/secant linearisation keeps the
correlation of ψ and φ), boxes halved along the axis where they vary most and pruned
against corner values. Squares are clamped at 0, which is why they do not go through
``core.bounds``: their double zeros make a plain hull search crawl. Boxes around
undefined points are excluded once small (``exclude_size``), and the result says where;
a denominator that vanishes where the normal does not makes the range unbounded, reported
as ±inf with ``bounded=False``, never as a finite guess. A search that runs out of budget
still returns an enclosure, with ``tight=False`` (e.g. max |κ| of a torus: constant 1/r,
while ψ and φ vary, so no box is ever exact).

Conventions: κ_n = II / I with n = n̂ / ‖n̂‖ (positive when bending towards n̂), H = (κ1 +
κ2) / 2, trichotomy classes 1 convex (K > 0, l̂11 < 0: both principal curvatures
negative, the thesis' convention), 2 concave (K > 0, l̂11 > 0), 3 saddle (K < 0), 0 flat
(|K| · size² ≤ ``flat_tol``, size = diagonal of the control net's bounding box).
"""
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import basis as _basis
from . import bezier as _bezier
from . import bounds as _bounds
from .forms import SurfaceForms, fundamental_forms  # noqa: F401 (SurfaceForms re-exported)
from .spline import Spline

DEFAULT_EPS = 1e-8      # undefined where ‖n̂‖² < DEFAULT_EPS · max ‖n̂‖²
DEFAULT_FLAT_TOL = 1e-6  # trichotomy: flat where |K| · size² <= DEFAULT_FLAT_TOL

__all__ = [
    "PROPERTIES", "PropertySpec", "PropertySurface", "TrueRange", "Developability",
    "SurfaceForms", "fundamental_forms",
    "build", "build_property", "developability", "developable", "trichotomy",
    "trichotomy_regions", "TrichotomyRegion", "gaussian_curvature",
    "mean_curvature", "max_curvature", "min_radius", "curvature_bound", "psi", "phi",
    "normal_curvature_u", "normal_curvature_v", "steepness", "speed", "twist",
    "twist_normal", "twist_tangent", "TRICHOTOMY_CLASSES",
]

TRICHOTOMY_CLASSES = {0: "flat", 1: "convex", 2: "concave", 3: "saddle"}


# ====================================================================== results


@dataclass
class TrueRange:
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

    def __iter__(self):  # lo, hi = prop.true_range()
        return iter((self.lo, self.hi))


@dataclass
class Developability:
    """Thesis 4.2.1: developable when every coefficient of the |L̂| numerator vanishes.

    residual: max |coefficient of Lh| / scale², scale = the largest possible |D_ij|
    coefficient (max |N| · max |P_ij| + max |w_ij| · max |T|): dimensionless, 0 for an
    exactly developable surface, O(1) for a doubly curved one (scale-free: the same for
    the surface scaled or reparametrised affinely). developable: residual <= tol. For a
    geometric reading, ``build('DEVELOPABILITY', s).true_range()`` bounds max |K|."""
    developable: bool
    residual: float
    tol: float


# ====================================================================== evaluation


class _BasisCache:
    """Basis matrices per (knot vector, order, samples), shared by all components."""

    def __init__(self, size=64):
        self.size = size
        self.store = {}

    def matrix(self, knots, order, t):
        key = (knots.tobytes(), order, t.tobytes())
        mat = self.store.get(key)
        if mat is None:
            if len(self.store) >= self.size:
                self.store.clear()
            mat = _basis.basis_matrix(knots, order, t)
            self.store[key] = mat
        return mat

    def grid(self, spline, us, vs):
        """Polynomial spline values on the tensor grid: (n_u, n_v, D)."""
        bu = self.matrix(spline.knots[0], spline.orders[0], us)
        bv = self.matrix(spline.knots[1], spline.orders[1], vs)
        c = spline.coefs  # (nu, nv, D)
        nu, nv, d = c.shape
        tmp = bu @ c.reshape(nu, nv * d)  # (n_u, nv*D)
        tmp = tmp.reshape(len(us), nv, d).transpose(0, 2, 1)  # (n_u, D, nv)
        out = tmp @ bv.T  # (n_u, D, n_v)
        return out.transpose(0, 2, 1)


# ====================================================================== the engine
# A range *part* is a scalar Spline (polynomial or rational) or a tuple of polynomial
# scalar splines (num_1, ..., num_k, den): k rationals sharing one denominator, kept
# together so that a bound may combine them coefficient by coefficient. On the boxes of
# the search every part is an array of Bézier pieces (N, k_u, k_v, C): C = 1 polynomial,
# 2 rational (num, den), k + 1 for a group.


def _part_splines(part):
    return list(part) if isinstance(part, tuple) else [part]


def _common_pieces(parts):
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


def _corners(pieces, kind):
    """Exact values at the 4 corners of each box: (N, 4) (group: (N, 4, k))."""
    c = pieces[:, [0, 0, -1, -1], [0, -1, 0, -1]]  # (N, 4, C)
    if kind == "poly":
        return c[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = c[..., :-1] / c[..., -1:]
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


def _halve(arrays, boxes, axis_of_box):
    """Split every box in two along its chosen axis: arrays and boxes for the children."""
    out = [[] for _ in arrays]
    new_boxes = []
    for axis in (0, 1):
        sel = axis_of_box == axis
        if not np.any(sel):
            continue
        for k, arr in enumerate(arrays):
            if arr is None:
                continue
            left, right = _bounds.subdivide(arr[sel], 1 + axis)
            out[k] += [left, right]
        b = boxes[sel]
        lo, hi = b[:, 2 * axis], b[:, 2 * axis + 1]
        mid = 0.5 * (lo + hi)
        left_b, right_b = b.copy(), b.copy()
        left_b[:, 2 * axis + 1] = mid
        right_b[:, 2 * axis] = mid
        new_boxes += [left_b, right_b]
    arrays = [None if arr is None else np.concatenate(o) for arr, o in zip(arrays, out)]
    return arrays, np.concatenate(new_boxes)


def _corner_param(boxes, flat_index):
    """(u, v) of corner ``flat_index`` of an (N, 4) corner array (corner order of
    ``_corners``: (u0, v0), (u0, v1), (u1, v0), (u1, v1))."""
    box, corner = divmod(int(flat_index), 4)
    u0, u1, v0, v1 = boxes[box]
    return (float(u1 if corner >= 2 else u0), float(v1 if corner % 2 else v0))


def _enclose(parts, kinds, boxes, interval, point, normsq, eps_normsq, tol, floor,
             exclude_size, max_steps=80, max_boxes=1 << 13, budget=2e9):
    """Branch and bound over Bézier boxes for the range of a property.

    ``interval(pieces list)`` -> (lo, hi) per box: an enclosure of the property on the box;
    ``point(corner values list)`` -> (N, 4) property values at the box corners (attained
    values). ``normsq`` = [nn pieces, w pieces or None] or None: boxes whose ‖n̂‖² lower
    bound is <= eps_normsq are *near undefined*; once their shorter side is below
    ``exclude_size`` of the domain's and they still matter, they are excluded.
    Boxes are halved along the axis where the parts vary most. The search stops (the
    enclosure still guaranteed, ``tight`` False) after ``max_steps`` halvings, with more
    than ``max_boxes`` live boxes, or once about ``budget`` flops went into the boxes."""
    arrays = list(parts)
    n_parts = len(arrays)
    if normsq is not None:
        arrays += list(normsq)
    dom = np.array([boxes[:, 1].max() - boxes[:, 0].min(),
                    boxes[:, 3].max() - boxes[:, 2].min()])
    total_area = float(np.prod(dom))
    best_lo, best_hi = np.inf, -np.inf
    at_lo = at_hi = (np.nan, np.nan)
    settled_lo, settled_hi = np.inf, -np.inf
    excluded = []
    tight, bounded = True, True
    spent = 0.0
    for step in range(max_steps + 1):
        spent += sum(a.size * max(a.shape[1:3]) for a in arrays if a is not None)
        pieces = arrays[:n_parts]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            lo, hi = interval(pieces)
            vals = point([_corners(p, k) for p, k in zip(pieces, kinds)])
        if normsq is not None:
            nn_p, w_p = arrays[n_parts], arrays[n_parts + 1]
            nn_lo = nn_p[..., 0].min(axis=(1, 2))
            nn_c = _corners(nn_p, "poly")
            if w_p is not None:
                nn_lo = nn_lo / w_p[..., 0].max(axis=(1, 2)) ** 6
                nn_c = nn_c / _corners(w_p, "poly") ** 6
            near = nn_lo <= eps_normsq
            vals = np.where(nn_c > eps_normsq, vals, np.nan)
        else:
            near = np.zeros(len(lo), dtype=bool)
        # attained values: NaN only where undefined (1/0 = inf is attained, e.g. the radius
        # of a flat point)
        if np.any(~np.isnan(vals)):
            i_lo = np.nanargmin(vals)
            i_hi = np.nanargmax(vals)
            if vals.flat[i_lo] < best_lo or np.isnan(at_lo[0]):
                best_lo, at_lo = float(vals.flat[i_lo]), _corner_param(boxes, i_lo)
            if vals.flat[i_hi] > best_hi or np.isnan(at_hi[0]):
                best_hi, at_hi = float(vals.flat[i_hi]), _corner_param(boxes, i_hi)
        mag = max(abs(best_lo) if np.isfinite(best_lo) else 0.0,
                  abs(best_hi) if np.isfinite(best_hi) else 0.0)
        tol_abs = tol * mag + floor
        work = (((hi > best_hi + tol_abs) & (hi > best_hi))
                | ((lo < best_lo - tol_abs) & (lo < best_lo)) | np.isnan(lo) | np.isnan(hi))
        settle = ~work
        if np.any(settle):
            settled_lo = min(settled_lo, float(lo[settle].min()))
            settled_hi = max(settled_hi, float(hi[settle].max()))
        rel_side = np.stack([boxes[:, 1] - boxes[:, 0], boxes[:, 3] - boxes[:, 2]], axis=-1)
        small = (rel_side / dom).min(axis=1) <= exclude_size
        drop = work & near & small
        if np.any(drop):
            excluded.append(boxes[drop])
        work &= ~drop
        if not np.any(work):
            break
        if step == max_steps or 2 * int(work.sum()) > max_boxes or spent > budget:
            tight = False
            if np.any(work & ~(np.isfinite(lo) & np.isfinite(hi))):
                bounded = False
            settled_lo = min(settled_lo, float(np.nanmin(np.where(work, lo, np.inf))))
            settled_hi = max(settled_hi, float(np.nanmax(np.where(work, hi, -np.inf))))
            break
        guide = [arrays[0]] + ([arrays[n_parts]] if normsq is not None else [])
        var_u = sum(_variation(a[work], 0) for a in guide)
        var_v = sum(_variation(a[work], 1) for a in guide)
        axis = np.where(var_v > var_u, 1, 0)
        arrays, boxes = _halve([None if a is None else a[work] for a in arrays],
                               boxes[work], axis)
    lo_out = min(settled_lo, best_lo)
    hi_out = max(settled_hi, best_hi)
    if not (np.isfinite(lo_out) and np.isfinite(hi_out)):
        bounded = False
    ex = np.concatenate(excluded) if excluded else np.zeros((0, 4))
    ex_area = float(np.sum((ex[:, 1] - ex[:, 0]) * (ex[:, 3] - ex[:, 2])))
    return dict(lo=lo_out, hi=hi_out, attained_lo=best_lo, attained_hi=best_hi,
                attained_lo_at=at_lo, attained_hi_at=at_hi, tight=tight, bounded=bounded,
                excluded=len(ex) > 0, excluded_boxes=ex,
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
    direct ``core.bounds`` route."""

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
    """Enclosure of (sqrt(ψ) + sqrt(φ)) / 2 on each box from the group (Nψ, Nφ, D): the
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
    q = np.maximum(c[0], 0.0)  # (N, 4, 2)
    return 0.5 * np.sqrt(q).sum(axis=-1)


def _maxk_group(f):
    return (f.a * f.a, f.a * f.a - 4.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


# ====================================================================== the property


class PropertySurface:
    """One property of one surface: symbolic splines, live grid evaluation, true range.

    Attributes: ``id``, ``label``, ``unit`` ('1/m', '1/m²', 'm', 'degrees' or '';
    lengths in scene units), ``kind`` ('diverging' for signed properties, 'sequential'
    for magnitudes, 'categorical' for the trichotomy), ``signed``, ``equation`` (thesis
    reference), ``components`` (dict name -> polynomial Spline evaluated live),
    ``needs_normal`` (has an undefined mask), ``pointwise`` (what a live update computes
    pointwise), ``exact_is`` (what ``exact`` holds: 'value', 'square', 'bound' for ξ of
    the max-curvature properties, 'nz2' for steepness, 'K' for |K|), ``forms``."""

    def __init__(self, spec, forms, components, combine, exact, exact_is, rng,
                 needs_normal=True, sign=None, pointwise="", options=None):
        self.spec = spec
        self.id = spec.id
        self.label = spec.label
        self.unit = spec.unit
        self.kind = spec.kind
        self.signed = spec.kind == "diverging"
        self.equation = spec.equation
        self.forms = forms
        self.components = components
        self._combine = combine
        self._exact = exact
        self.exact_is = exact_is
        self._range = rng
        self.needs_normal = needs_normal
        self._sign = sign
        self.pointwise = pointwise
        self.options = dict(options or {})
        self.eps = self.options.get("eps", DEFAULT_EPS)
        self._cache = _BasisCache()
        self._ranges = {}

    def __repr__(self):
        return f"<PropertySurface {self.id} ({self.unit or 'no unit'}, {self.kind})>"

    # ------------------------------------------------------------ symbolic
    @cached_property
    def exact(self):
        """The exact property spline (rational where a quotient), or its exact square /
        bound, see ``exact_is``; ``exact.numerator()``, ``exact.denominator()``."""
        return self._exact()

    @cached_property
    def sign(self):
        """Polynomial spline with the sign of the property (signed square-root
        properties), else None."""
        return self._sign() if self._sign is not None else None

    # ------------------------------------------------------------ evaluation
    def _finish(self, g, shape):
        g = {k: (v[..., 0] if v.shape[-1] == 1 else v) for k, v in g.items()}
        g["w"] = g.get("w") if self.forms.rational else None
        # the powers of w in Kn = w⁴ Lh and a = w B are applied to values: the factors
        # are evaluated at their own (lower) degree
        if "Lh" in g:
            g["Kn"] = g["Lh"] if g["w"] is None else g["Lh"] * g["w"] ** 4
        if "B" in g:
            g["a"] = g["B"] if g["w"] is None else g["B"] * g["w"]
        undefined = np.zeros(shape, dtype=bool)
        if self.needs_normal:
            nn = g["nn"] if "nn" in g else np.einsum("...k,...k->...", g["N"], g["N"])
            normsq = nn if g["w"] is None else nn / g["w"] ** 6
            undefined = ~(normsq >= self.eps * self.forms.normsq_reference)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            values = self._combine(g)
        if values.dtype.kind in "iu":
            values = np.where(undefined, -1, values).astype(np.int8)
        else:
            values = np.where(undefined, np.nan, values)
        return values, undefined

    def evaluate_grid(self, us, vs):
        """Values (n_u, n_v) on the tensor grid ``us × vs`` and the boolean ``undefined``
        mask (‖n̂‖² < eps · max ‖n̂‖²; values there are NaN, trichotomy class -1). One
        basis-matrix grid evaluation per component spline (matrices cached per sample
        vector), then the pointwise combination."""
        us = np.ascontiguousarray(us, dtype=float).ravel()
        vs = np.ascontiguousarray(vs, dtype=float).ravel()
        g = {name: self._cache.grid(s, us, vs) for name, s in self.components.items()}
        if self.forms.rational and "w" not in g:
            g["w"] = self._cache.grid(self.forms.w, us, vs)
        return self._finish(g, (len(us), len(vs)))

    def evaluate(self, u, v):
        """Values and undefined mask at scattered parameters (broadcast u, v)."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        shape = u.shape
        uf, vf = u.ravel(), v.ravel()
        g = {name: s(uf, vf) for name, s in self.components.items()}
        if self.forms.rational and "w" not in g:
            g["w"] = self.forms.w(uf, vf)
        values, undefined = self._finish(g, uf.shape)
        return values.reshape(shape), undefined.reshape(shape)

    # ------------------------------------------------------------ range
    def true_range(self, tol=1e-6, exclude_size=1.0 / 1024, budget=2e9):
        """Guaranteed [min, max] of the property over the domain: a :class:`TrueRange`
        (unpacks as ``lo, hi``). ``tol`` is relative to the largest attained magnitude.

        Undefined points (‖n̂‖² < eps · max): parameter boxes around them are excluded once
        their shorter side is below ``exclude_size`` of the domain and their enclosure is
        not yet within tol; ``excluded``/``excluded_boxes`` say where. Values attained in
        excluded boxes outside the undefined mask may lie outside [lo, hi]. A denominator
        that vanishes elsewhere gives ``bounded=False`` and ±inf. ``budget`` caps the
        search (about that many flops, ~1 s per 5e8 here); when it runs out the result is
        still an enclosure, with ``tight=False``."""
        key = (float(tol), float(exclude_size), float(budget))
        if key in self._ranges:
            return self._ranges[key]
        forms, rng = self.forms, self._range
        parts = rng.parts()
        normsq = None
        if self.needs_normal:
            normsq = [forms.nn] + ([forms.w] if forms.rational else [])
        pieces, boxes, kinds = _common_pieces(list(parts) + (normsq or []))
        n = len(parts)
        nparts = None
        if normsq is not None:
            nparts = pieces[n:n + 2] + ([] if forms.rational else [None])
        eps_normsq = self.eps * forms.normsq_reference
        floor = 1e-12 * _natural_scale(self.unit, forms.size)
        out = None
        if rng.transform in (_identity, _abs_iv) and kinds[0] != "group":
            out = self._range_by_bounds(parts[0], rng.transform, nparts, eps_normsq, tol,
                                        floor)
        if out is None:
            res = _enclose(pieces[:n], kinds[:n], boxes, lambda p: rng.interval(p, kinds[:n]),
                           rng.point, nparts, eps_normsq, tol, floor, exclude_size,
                           budget=budget)
            out = TrueRange(method="subdivision", **res)
        self._ranges[key] = out
        return out

    def _range_by_bounds(self, part, transform, nparts, eps_normsq, tol, floor):
        """``core.bounds`` on the single exact spline, mapped by the monotone transform;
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
            ext = _bounds.extrema(part, tol=max(0.25 * tol * mag, floor, 1e-300))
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


def _natural_scale(unit, size):
    size = max(size, 1e-300)
    return {"1/m": 1.0 / size, "1/m²": 1.0 / size ** 2, "m": size, "degrees": 90.0}.get(unit, 1.0)


# ====================================================================== symbolic helpers


def _quotient(num, den):
    """Exact rational scalar spline num / den of two polynomial scalar splines (common
    order and knots, ``core.algebra.rational``)."""
    from .algebra import rational
    return rational(num, den)


def _over_w(forms, spline, k):
    """spline / w**k as an exact spline (the spline itself when polynomial)."""
    if not forms.rational or k == 0:
        return spline
    return _quotient(spline, forms.w_power(k))


def _w_or_one(g):
    return 1.0 if g["w"] is None else g["w"]


def _cache_exact(f, name, make):
    store = f.__dict__.setdefault("_exact_cache", {})
    if name not in store:
        store[name] = make(f)
    return store[name]


# ====================================================================== registry


@dataclass(frozen=True)
class PropertySpec:
    """Registry entry: ``build(surface, **options) -> PropertySurface``; ``signed`` is
    True for diverging (signed) properties."""
    id: str
    label: str
    unit: str
    kind: str
    equation: str
    builder: object
    doc: str = ""

    @property
    def signed(self):
        return self.kind == "diverging"

    def build(self, surface, **options):
        return self.builder(surface, **options)


def _make(pid, forms, components, combine, exact, exact_is, rng, **kw):
    return PropertySurface(PROPERTIES[pid], forms, components, combine, exact, exact_is,
                           rng, **kw)


# ---------------------------------------------------------------- second order (ch. 4)


def _K_exact(f):
    return _quotient(f.Kn, f.nn * f.nn)


def _psi_exact(f):
    return _quotient(f.a * f.a, f.nn * f.nn * f.nn)


def _phi_exact(f):
    return _quotient(f.a * f.a - 4.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


def _xi_exact(f):
    return _quotient(f.a * f.a - 2.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


def trichotomy(surface, flat_tol=DEFAULT_FLAT_TOL, eps=DEFAULT_EPS):
    """Surface trichotomy (thesis 4.2.1): class per point from the sign of
    |L| = (l̂11 l̂22 - l̂12²) / ‖n̂‖² (eq. 4.10) and of l̂11: 1 convex (|L| > 0, l̂11 < 0),
    2 concave (|L| > 0, l̂11 > 0), 3 saddle (|L| < 0), 0 flat (|K| · size² <= flat_tol,
    size = the control net's bounding-box diagonal); -1 where undefined.

    exact: |L| = Lh / (w² nn) (eq. 4.10, rational; its numerator Lh = w⁸ (l̂11 l̂22 - l̂12²)
    is what ``core.sign_regions``/``contours`` take). Live: Lh, nn and D11 (= w⁴ l̂11)
    evaluated, compared pointwise. true_range: the range of |L| itself (lo < 0: saddle
    points exist; hi > 0: convex or concave ones)."""
    f = fundamental_forms(surface)
    thresh = flat_tol / max(f.size, 1e-300) ** 2

    def combine(g):
        K = g["Kn"] / g["nn"] ** 2
        cls = np.where(np.abs(K) <= thresh, 0,
                       np.where(K < 0, 3, np.where(g["D11"] < 0, 1, 2)))
        return cls.astype(np.int8)

    def exact():
        return _cache_exact(f, "L", lambda f: _quotient(f.Lh, f.times_w(f.nn, 2)))

    return _make("TRICHOTOMY", f, {"Lh": f.Lh, "nn": f.nn, "D11": f.D11}, combine, exact,
                 "value", _Range(lambda: [exact()], transform=_identity),
                 pointwise="signs of K and l̂11", options={"eps": eps, "flat_tol": flat_tol})


def gaussian_curvature(surface, eps=DEFAULT_EPS):
    """Gaussian curvature K = |L| / |G| = Kn / nn² (eq. 4.8 with 4.10; |G| = ‖n̂‖²), exact
    rational, 1/m². Live: Lh and nn evaluated (Kn = w⁴ Lh from the w values), one division."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "K", _K_exact)
    return _make("GAUSSIAN", f, {"Lh": f.Lh, "nn": f.nn}, lambda g: g["Kn"] / g["nn"] ** 2,
                 exact, "value", _Range(lambda: [exact()], transform=_identity),
                 pointwise="division", options={"eps": eps})


def mean_curvature(surface, eps=DEFAULT_EPS):
    """Mean curvature H = (g11 l22 + g22 l11 - 2 g12 l12) / (2 |G|) (eq. 4.9, sign w.r.t.
    n̂ = S_u × S_v) = a / (2 nn^(3/2)), 1/m. Not rational: ``exact`` is H² = a² / (4 nn³)
    (= ψ/4, eq. 4.11) and ``sign`` is a. Live: B and nn evaluated (a = w B); division and
    nn^(3/2)."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "H2", lambda f: _quotient(f.a * f.a,
                                                              4.0 * (f.nn * f.nn * f.nn)))
    return _make("MEAN", f, {"B": f.B, "nn": f.nn}, lambda g: g["a"] / (2.0 * g["nn"] ** 1.5),
                 exact, "square", _signed_sqrt_range(lambda: [f.a, exact()]),
                 sign=lambda: f.a, pointwise="division, nn^(3/2)", options={"eps": eps})


def _maxk_values(g):
    a, nn, Kn = g["a"], g["nn"], g["Kn"]
    disc = np.maximum(a * a - 4.0 * nn * Kn, 0.0)
    return (np.abs(a) + np.sqrt(disc)) / (2.0 * nn ** 1.5)


def max_curvature(surface, eps=DEFAULT_EPS):
    """Largest principal curvature magnitude max(|κ1|, |κ2|) = |H| + sqrt(H² - K) =
    (sqrt(ψ) + sqrt(φ)) / 2 (eqs. 4.11, 4.12), 1/m. Not rational; ``exact`` is ξ = κ1² + κ2²
    (eq. 4.14, ``exact_is == 'bound'``) with the exact square bound relation
    max|κ|² <= ξ <= 2 max|κ|², i.e. sqrt(ξ/2) <= max|κ| <= sqrt(ξ). Live: B, Lh, nn
    evaluated (a = w B, Kn = w⁴ Lh); pointwise (|a| + sqrt(a² - 4 nn Kn)) / (2 nn^(3/2)),
    the discriminant clamped at 0 (at umbilics the value carries ~sqrt(machine eps)
    relative error, as any principal-curvature computation does). true_range: subdivision on ψ and φ together
    (their shared denominator nn³), not on ξ."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "xi", _xi_exact)
    rng = _Range(lambda: [_maxk_group(f)], _maxk_bounds, _maxk_point)
    return _make("MAX_CURVATURE", f, {"B": f.B, "Lh": f.Lh, "nn": f.nn}, _maxk_values, exact,
                 "bound", rng, pointwise="sqrt(ψ), sqrt(φ) from their numerators, nn^(3/2)",
                 options={"eps": eps})


def min_radius(surface, eps=DEFAULT_EPS):
    """Smallest radius of curvature 1 / max(|κ1|, |κ2|) = 2 / (sqrt(ψ) + sqrt(φ)) (eqs.
    4.11, 4.12), m (+inf at flat points), from the splines of :func:`max_curvature`
    (``exact`` is ξ, eq. 4.14: 1/sqrt(ξ) <= radius <= sqrt(2/ξ))."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "xi", _xi_exact)

    def interval(p, k):
        lo, hi = _maxk_bounds(p, k)
        with np.errstate(divide="ignore"):
            return 1.0 / hi, np.where(lo > 0, 1.0 / np.where(lo > 0, lo, 1.0), np.inf)

    def point(c):
        with np.errstate(divide="ignore"):
            return 1.0 / _maxk_point(c)

    rng = _Range(lambda: [_maxk_group(f)], interval, point)
    return _make("MIN_RADIUS", f, {"B": f.B, "Lh": f.Lh, "nn": f.nn},
                 lambda g: 1.0 / _maxk_values(g), exact, "bound", rng,
                 pointwise="as MAX_CURVATURE, then 1/x", options={"eps": eps})


def curvature_bound(surface, eps=DEFAULT_EPS):
    """ξ = κ1² + κ2² = (a² - 2 nn Kn) / nn³ (eq. 4.14), exact rational, 1/m²; sqrt(ξ)
    exceeds max|κ| by at most a factor sqrt(2). Live: B, Lh, nn; pointwise division."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "xi", _xi_exact)
    return _make("CURVATURE_BOUND", f, {"B": f.B, "Lh": f.Lh, "nn": f.nn},
                 lambda g: (g["a"] ** 2 - 2.0 * g["nn"] * g["Kn"]) / g["nn"] ** 3, exact,
                 "value", _Range(lambda: [exact()], transform=_nonneg), pointwise="division",
                 options={"eps": eps})


def psi(surface, eps=DEFAULT_EPS):
    """ψ = (2H)² = (κ1 + κ2)² = a² / nn³ (eq. 4.11), exact rational, 1/m²."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "psi", _psi_exact)
    return _make("PSI", f, {"B": f.B, "nn": f.nn}, lambda g: g["a"] ** 2 / g["nn"] ** 3, exact,
                 "value", _Range(lambda: [exact()], transform=_nonneg), pointwise="division",
                 options={"eps": eps})


def phi(surface, eps=DEFAULT_EPS):
    """φ = (κ1 - κ2)² = (a² - 4 nn Kn) / nn³ (eq. 4.12), exact rational, 1/m². Live values
    are clamped at 0 (rounding at umbilics)."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "phi", _phi_exact)
    return _make("PHI", f, {"B": f.B, "Lh": f.Lh, "nn": f.nn},
                 lambda g: np.maximum(g["a"] ** 2 - 4.0 * g["nn"] * g["Kn"], 0.0) / g["nn"] ** 3,
                 exact, "value", _Range(lambda: [exact()], transform=_nonneg),
                 pointwise="division, clamp at 0", options={"eps": eps})


def _normal_curvature(pid, surface, eps, D_name, g_name):
    f = fundamental_forms(surface)
    D = getattr(f, D_name)
    gij = getattr(f, g_name)
    sign = f.times_w(D, 3)

    def exact():
        return _cache_exact(f, pid, lambda f: _quotient(sign * sign, f.nn * (gij * gij)))

    def combine(g):
        return _w_or_one(g) ** 3 * g["D"] / (np.sqrt(g["nn"]) * g["g"])

    return _make(pid, f, {"D": D, "nn": f.nn, "g": gij}, combine, exact, "square",
                 _signed_sqrt_range(lambda: [sign, exact()]), sign=lambda: sign,
                 pointwise="division, sqrt(nn)", options={"eps": eps})


def normal_curvature_u(surface, eps=DEFAULT_EPS):
    """Normal curvature along the u isoparametric direction, κ_u = l11 / g11 =
    l̂11 / (‖n̂‖ g11) (eq. 5.7 with δ = (1, 0)) = w³ D11 / (sqrt(nn) · w⁴g11), 1/m. Not
    rational (‖n̂‖): ``exact`` is κ_u² = w⁶ D11² / (nn (w⁴g11)²), ``sign`` is w³ D11. Live:
    D11, nn, w⁴g11 (and w) evaluated; pointwise sqrt(nn) and division."""
    return _normal_curvature("NORMAL_CURVATURE_U", surface, eps, "D11", "g11")


def normal_curvature_v(surface, eps=DEFAULT_EPS):
    """Normal curvature along the v isoparametric direction, κ_v = l̂22 / (‖n̂‖ g22)
    (eq. 5.7), as :func:`normal_curvature_u` with D22 and g22."""
    return _normal_curvature("NORMAL_CURVATURE_V", surface, eps, "D22", "g22")


@dataclass
class TrichotomyRegion:
    """One trimmed region of the trichotomy: ``cls`` (0 flat, 1 convex, 2 concave, 3
    saddle), ``label``, and the ``core.sign_regions`` Region it comes from (``outer``,
    ``holes`` as (u, v) polygons, ``point`` inside, ``area_uv``, ``area`` on the surface)."""
    cls: int
    label: str
    region: object

    @property
    def outer(self):
        return self.region.outer

    @property
    def holes(self):
        return self.region.holes

    @property
    def point(self):
        return self.region.point

    @property
    def area_uv(self):
        return self.region.area_uv

    @property
    def area(self):
        return self.region.area


def trichotomy_regions(surface, tol=1e-6, areas=False):
    """The trichotomy as trimmed regions (thesis 4.2.1): ``core.sign_regions`` on the
    numerator Lh of |L| (eq. 4.10; its zero set separates the regions, the positive
    denominator w² nn does not change a sign), each region classified from one interior
    point: Lh < 0 saddle, Lh > 0 convex or concave by the sign of l̂11 there, Lh ≡ 0 on a
    whole region flat. ``areas=True`` also integrates each region's area on the surface.
    Returns a list of :class:`TrichotomyRegion`."""
    from .regions import sign_regions
    f = fundamental_forms(surface)
    regs = sign_regions(f.Lh, 0.0, tol, geometry=f.surface if areas else None)
    out = []
    for r in regs:
        if r.sign == 0:
            cls = 0
        elif r.sign < 0:
            cls = 3
        else:
            d11 = f.D11(np.array([r.point[0]]), np.array([r.point[1]]))[0, 0]
            cls = 1 if d11 < 0 else 2
        out.append(TrichotomyRegion(cls, TRICHOTOMY_CLASSES[cls], r))
    return out


# ---------------------------------------------------------------- first order (ch. 6)


def _frame(up):
    up = np.asarray(up, dtype=float)
    norm = np.linalg.norm(up) if up.shape == (3,) else 0.0
    if not norm > 0:
        raise ValueError(f"up axis must be a non-zero 3-vector, got {up}")
    up = up / norm
    helper = np.eye(3)[np.argmin(np.abs(up))]
    e1 = np.cross(up, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    return up, e1, e2


def steepness(surface, up=(0.0, 0.0, 1.0), eps=DEFAULT_EPS):
    """Slope angle in degrees (0 horizontal, 90 vertical) between the tangent plane and
    the plane normal to ``up`` (thesis 6.3): tan S = sqrt(1 - n_z²) / n_z (eq. 6.5) with
    n_z = ⟨n̂, up⟩ / ‖n̂‖. ``exact`` is the rational n_z² = (N·up)² / nn (``exact_is ==
    'nz2'``); true_range also uses 1 - n_z² = ‖N × up‖² / nn (exact too) so that small and
    steep slopes keep full precision. Facing up or down gives the same slope (n_z² does not
    see the side). Live: N (one vector grid) evaluated; pointwise atan2(‖N × up‖, |N·up|)."""
    f = fundamental_forms(surface)
    up, e1, e2 = _frame(up)
    N = f.N
    up_const = Spline.constant(up, N.domain)

    def exact():
        m = N.dot(up_const)
        return _quotient(m * m, f.nn)

    def sin2():
        c = N.cross(up_const)
        return _quotient(c.dot(c), f.nn)

    def combine(g):
        n = g["N"]
        return np.degrees(np.arctan2(np.hypot(n @ e1, n @ e2), np.abs(n @ up)))

    def interval(p, k):
        clo, chi = _sqrt_iv(*part_bounds(p[0], k[0]))
        slo, shi = _sqrt_iv(*part_bounds(p[1], k[1]))
        return np.degrees(np.arctan2(slo, chi)), np.degrees(np.arctan2(shi, clo))

    def point(c):
        return np.degrees(np.arctan2(np.sqrt(np.maximum(c[1], 0.0)),
                                     np.sqrt(np.maximum(c[0], 0.0))))

    return _make("STEEPNESS", f, {"N": N}, combine, exact, "nz2",
                 _Range(lambda: [exact(), sin2()], interval, point),
                 pointwise="atan2 of the normal's components", options={"eps": eps, "up": up})


def speed(surface):
    """Speed bound sqrt(Ŝ), Ŝ = ‖S_u‖² + ‖S_v‖² (eq. 6.11; every unit parameter-space
    direction moves at most sqrt(Ŝ), eq. 6.8), scene units per unit parameter. ``exact`` is
    Ŝ = (w⁴g11 + w⁴g22) / w⁴. Live: that numerator (and w); pointwise sqrt. Defined
    everywhere (no normal)."""
    f = fundamental_forms(surface)
    S = f.g11 + f.g22
    exact = lambda: _cache_exact(f, "speed2", lambda f: _over_w(f, S, 4))
    return _make("SPEED", f, {"S": S},
                 lambda g: np.sqrt(np.maximum(g["S"], 0.0)) / _w_or_one(g) ** 2, exact,
                 "square", _Range(lambda: [exact()], transform=_sqrt_iv), needs_normal=False,
                 pointwise="sqrt")


def twist(surface):
    """Twist magnitude ‖S_uv‖ (eq. 6.12), scene units per unit parameter². ``exact`` is
    ‖S_uv‖² = ‖C‖² / w⁶. Live: C (one vector grid) and w; pointwise norm. Defined
    everywhere."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "twist2", lambda f: _over_w(f, f.C.dot(f.C), 6))
    return _make("TWIST", f, {"C": f.C},
                 lambda g: np.linalg.norm(g["C"], axis=-1) / _w_or_one(g) ** 3, exact, "square",
                 _Range(lambda: [exact()], transform=_sqrt_iv), needs_normal=False,
                 pointwise="vector norm")


def twist_normal(surface, eps=DEFAULT_EPS):
    """Normal twist l12 = ⟨n, S_uv⟩ (eq. 6.13) = D12 / (w sqrt(nn)), scene units per unit
    parameter², signed. ``exact`` is l12² = D12² / (w² nn), ``sign`` is D12. Live: D12,
    nn (and w); pointwise sqrt and division."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "l12sq", lambda f: _quotient(f.D12 * f.D12,
                                                                 f.times_w(f.nn, 2)))
    return _make("TWIST_NORMAL", f, {"D12": f.D12, "nn": f.nn},
                 lambda g: g["D12"] / (_w_or_one(g) * np.sqrt(g["nn"])), exact, "square",
                 _signed_sqrt_range(lambda: [f.D12, exact()]), sign=lambda: f.D12,
                 pointwise="division, sqrt(nn)", options={"eps": eps})


def twist_tangent(surface, eps=DEFAULT_EPS):
    """Tangent-plane twist ‖S_uv - l12 n‖ = ‖n̂ × S_uv‖ / ‖n̂‖ = ‖N × C‖ / (w³ ‖N‖) (the
    part of eq. 6.12 not in 6.13; sqrt(‖S_uv‖² - l12²) without its cancellation), scene
    units per unit parameter². ``exact`` is its square ‖N × C‖² / (w⁶ nn). Live: N and C
    (two vector grids) and w; pointwise cross product and norms."""
    f = fundamental_forms(surface)

    def make(f):
        NxC = f.N.cross(f.C)
        return _quotient(NxC.dot(NxC), f.times_w(f.nn, 6))

    exact = lambda: _cache_exact(f, "twist_t2", make)

    def combine(g):
        n, c = g["N"], g["C"]
        return (np.linalg.norm(np.cross(n, c), axis=-1)
                / (np.linalg.norm(n, axis=-1) * _w_or_one(g) ** 3))

    return _make("TWIST_TANGENT", f, {"N": f.N, "C": f.C}, combine, exact, "square",
                 _Range(lambda: [exact()], transform=_sqrt_iv),
                 pointwise="cross product and norms", options={"eps": eps})


# ---------------------------------------------------------------- developability


def developable(surface, tol=1e-9):
    """Thesis 4.2.1: a regular surface is developable iff K ≡ 0 iff every coefficient of
    the |L̂| numerator Lh vanishes. Returns a :class:`Developability` with the
    dimensionless residual max|coef Lh| / scale² (see there); developable when
    residual <= tol."""
    f = fundamental_forms(surface)

    def cmax(s):
        return float(np.max(np.abs(s.coefs)))

    def vmax(s):
        return float(np.max(np.linalg.norm(s.coefs, axis=-1)))

    nmax = vmax(f.N)
    scale = 0.0
    for P_ij, w_ij in ((f.P_uu, "w_uu"), (f.P_uv, "w_uv"), (f.P_vv, "w_vv")):
        term = nmax * vmax(P_ij)
        if f.rational:
            term += cmax(getattr(f, w_ij)) * cmax(f.T)
        scale = max(scale, term)
    residual = cmax(f.Lh) / scale ** 2 if scale > 0 else 0.0
    return Developability(bool(residual <= tol), float(residual), float(tol))


def developability(surface, tol=1e-9, eps=DEFAULT_EPS):
    """|K| (eq. 4.8) as a magnitude map, 1/m², with ``.verdict`` (a
    :class:`Developability`: developable within ``tol`` when every coefficient of |L̂|
    vanishes, 4.2.1). ``exact`` is K itself (``exact_is == 'K'``; |K| = |exact|)."""
    f = fundamental_forms(surface)
    exact = lambda: _cache_exact(f, "K", _K_exact)
    prop = _make("DEVELOPABILITY", f, {"Lh": f.Lh, "nn": f.nn},
                 lambda g: np.abs(g["Kn"]) / g["nn"] ** 2, exact, "K",
                 _Range(lambda: [exact()], transform=_abs_iv), pointwise="division, abs",
                 options={"eps": eps, "tol": tol})
    prop.verdict = developable(f, tol)
    return prop


# ---------------------------------------------------------------- registry

PROPERTIES = {}


def _register(pid, label, unit, kind, equation, builder):
    PROPERTIES[pid] = PropertySpec(pid, label, unit, kind, equation, builder,
                                   (builder.__doc__ or "").strip())


_register("TRICHOTOMY", "Trichotomy", "", "categorical", "4.10, 4.2.1", trichotomy)
_register("GAUSSIAN", "Gaussian curvature", "1/m²", "diverging", "4.8", gaussian_curvature)
_register("MEAN", "Mean curvature", "1/m", "diverging", "4.9", mean_curvature)
_register("MAX_CURVATURE", "Max curvature", "1/m", "sequential", "4.11, 4.12, 4.14",
          max_curvature)
_register("MIN_RADIUS", "Min radius", "m", "sequential", "4.11, 4.12", min_radius)
_register("CURVATURE_BOUND", "Curvature bound ξ", "1/m²", "sequential", "4.14",
          curvature_bound)
_register("PSI", "ψ = (2H)²", "1/m²", "sequential", "4.11", psi)
_register("PHI", "φ = (κ1 - κ2)²", "1/m²", "sequential", "4.12", phi)
_register("NORMAL_CURVATURE_U", "Normal curvature along u", "1/m", "diverging", "5.7",
          normal_curvature_u)
_register("NORMAL_CURVATURE_V", "Normal curvature along v", "1/m", "diverging", "5.7",
          normal_curvature_v)
_register("STEEPNESS", "Steepness", "degrees", "sequential", "6.5", steepness)
_register("SPEED", "Speed bound", "m", "sequential", "6.11", speed)
_register("TWIST", "Twist ‖S_uv‖", "m", "sequential", "6.12", twist)
_register("TWIST_NORMAL", "Normal twist l12", "m", "diverging", "6.13", twist_normal)
_register("TWIST_TANGENT", "Tangent twist", "m", "sequential", "6.12-6.13", twist_tangent)
_register("DEVELOPABILITY", "Developability |K|", "1/m²", "sequential", "4.2.1, 4.8",
          developability)


def build(prop_id, surface, **options):
    """Build property ``prop_id`` (a key of :data:`PROPERTIES`) of ``surface`` (a Spline,
    or a SurfaceForms to share the symbolic work between properties of one surface)."""
    try:
        spec = PROPERTIES[prop_id]
    except KeyError:
        raise KeyError(f"unknown property {prop_id!r}; known: {', '.join(PROPERTIES)}") from None
    return spec.build(surface, **options)


build_property = build  # the name core re-exports
