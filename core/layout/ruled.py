"""Piecewise ruled approximation of a surface within a proven tolerance (thesis 5.3.1,
Alg. 5.2, with the extensions of 5.3.2).

For the ruled direction v (``direction='v'``) a strip over the span [v0, v1] is the ruled
surface R between the boundary isocurves C1(u) = S(u, v0) and C2(u) = S(u, v1), written
in S's own basis as R̂ (5.3.1): its control points Q_ik = P_i0 + t_k (P_in - P_i0) keep
S's knots and weights, so S - R̂ is one spline whose control mesh is P - Q, and by
eq. 5.5 (non-negative basis summing to one; for a rational S the rational basis with S's
positive weights) ‖S(u, v) - R̂(u, v)‖ <= max ‖P_ik - Q_ik‖. The spacing t_k is the speed
emulation of Fig. 5.9 (project the columns of S's mesh onto the rulings P_i0 P_in); here
each t_k is chosen to minimise max_i ‖P_ik - Q_ik‖, which contains the thesis' one-column
projection as a candidate, so it is never worse. Refining S - R̂ (knot insertion, exact)
tightens the same hull bound towards the true distance; it is used when the first bound
misses the tolerance by a small factor.

R̂(u, v) = (1 - τ(v)) C1(u) + τ(v) C2(u) with τ = Σ t_k B_k (Σ w_k t_k B_k / Σ w_k B_k for
rational S with tensor-product weights w_ik = a_i b_k), so R̂ is the ruled strip itself,
reparametrised along its rulings; with every t_k in [0, 1], τ maps [v0, v1] onto [0, 1],
and the bound holds both ways (S to the strip and the strip to S). A rational S whose
weights do not factor is brought to the common denominator the text prescribes:
R̂ = ((1 - τ) N1 w2 + τ N2 w1) / (w1 w2) (C_i = N_i / w_i), and S - R̂ is bounded by its
Cartesian control mesh over the product denominator.

Splitting (Alg. 5.2 halves the span): S is first cut at its C¹ discontinuities along v
(interior knots of multiplicity >= degree), then a span that misses the tolerance is split
where κ_n^v (eq. 5.7) peaks inside it (5.3.2; the global maximum of the exact κ_n^v², with
the middle when the peak is on the span's border or κ_n^v is constant there), at the middle
(``split='middle'``, Alg. 5.2 itself), or greedily (``split='greedy'``: the longest span
from the lower end that meets the tolerance, found by bisection; fewest strips). The κ_n^v²
maxima of all spans of a level go through one batched ``extrema`` call.

Rulings (``rulings='auto'``, beyond the thesis): a strip whose isoparametric rulings are
developable already (σ's numerator vanishes: cones, cylinders, surfaces of revolution cut
along their meridians) keeps them; otherwise the monotone branch of
det(C1'(u), C2'(w), C2(w) - C1(u)) = 0 (``core.layout.rulings``) is used when the proven
bound of the strip along it, the eq. 5.5 bound plus the correspondence's deviation
(``rulings.correspondence_bound``, the triangle inequality), still meets ``tol``; else the
isoparametric strip stays. ``RuledStrip.ruling`` says which.
"""
import functools
import math

import numpy as np

from .. import budget
from ..spline import basis, bezier
from ..algebra import add, multiply, rational, subtract
from ..analysis import fundamental_forms
from ..solve import extrema
from ..spline import Spline
from .rulings import (correspondence_bound, developable_rulings, developable_twist,
                      monotone_correspondence, rail_screens)
from .twist import ruled_twist

SPLITS = ("curvature", "middle", "greedy")
# Refine S - R̂ to tighten its hull bound when the bound is within this factor of tol.
REFINE_WITHIN = 4.0
REFINE_LEVELS = 3
# κ_n^v²'s maximum is located to this fraction of its spread on the span (a split point,
# not a bound: any point inside keeps every bound proven).
PEAK_RTOL = 1e-2
# A κ_n^v peak closer than this fraction of the span to its ends is "on the boundary".
PEAK_MARGIN = 0.1
# Spans narrower than this fraction of the C¹ piece cannot be split further.
MIN_SPAN = 1e-9
# Midpoint refinements tried to make κ_n^v²'s denominator coefficients positive.
KAPPA_REFINE_LEVELS = 4
# speed emulation: grid nodes per pass and passes (resolution ~ (2 / 16)^3 / 2 of [0, 1])
GRID_NODES = 17
GRID_PASSES = 3


RULINGS = ("auto", "iso")
# The contour of F is skipped when the first-order estimate of the correspondence's
# deviation exceeds this many times the room left under tol (a gate on a cost, not a
# bound: a strip it turns away keeps its proven isoparametric rulings).
HOPELESS = 2.0
# Chord tolerance of the ruling correspondence (the zero set of F), relative to the rail
# domain: its vertices are on F = 0 to rounding, the chords within this of the branch.
# Every vertex becomes a rail vertex of the unrolled strip, and 1e-3 keeps ~10 of them
# per teapot strip with the correspondence bound within 10 % of the one at 1e-4. The
# residual twist of the developable strip scales with it (the chords' midpoints are off
# F = 0): on the teapot along u, 2-27 % of the isoparametric twist at 1e-3 (1708
# triangles), 0.3-9 % at 1e-4 (4216 triangles; 704 with the isoparametric rulings).
CONTOUR_RTOL = 1e-3


class RuledStrip:
    """One ruled strip of :func:`ruled_approximation`.

    surface: R̂, exact ``Spline`` in S's parametrisation over ``span`` along the split
      parameter (the full domain along the other one), the isoparametric strip;
    span: (v0, v1) (a u-interval when ``direction == 'u'``);
    ruling: 'isoparametric' (the rulings join C1(u) and C2(u)) or 'developable' (σ ≡ 0:
      the isoparametric rulings when they already are developable, ``correspondence``
      None, or the developable correspondence of ``core.layout.rulings``);
    correspondence: None or (k, 2) vertices (u, w) of the monotone branch of F = 0: the
      strip laid out joins C1(u) to C2(w) (``points``);
    bound: proven max distance between S over the span and the strip laid out, both ways
      (for a developable correspondence, ``iso_bound`` + the correspondence's deviation,
      ``core.layout.rulings.correspondence_bound``);
    iso_bound: the eq. 5.5 bound of the isoparametric strip R̂;
    rails: (C1, C2), the boundary isocurves S(·, v0), S(·, v1) as exact curves;
    twist: max |σ| (Lemma 5.1) of the strip laid out, a proven upper bound (the hull
      maximum of the exact σ², ``twist.ruled_twist``): 0 for a developable isoparametric
      strip; for a developable correspondence σ of the strip on its exact rails in t
      (``rulings.developable_twist``), small (the contour's chord tolerance), not zero;
      computed on first use;
    developable_rulings(): the ruling correspondence search of ``core.layout.rulings``;
    index: the position of the strip in its surface's sequence."""

    def __init__(self, surface, span, bound, rails, direction, index=0,
                 ruling="isoparametric", correspondence=None, iso_bound=None):
        self.surface = surface
        self.span = (float(span[0]), float(span[1]))
        self.bound = float(bound)
        self.iso_bound = float(bound if iso_bound is None else iso_bound)
        self.rails = rails
        self.direction = direction
        self.index = index
        self.ruling = ruling
        self.correspondence = correspondence
        self._twist = None

    @property
    def twist(self):
        if self._twist is None:
            if self.correspondence is None:
                self._twist = ruled_twist(*self.rails)
            else:
                self._twist = developable_twist(*self.rails, self.correspondence)
        return self._twist

    def rail_parameters(self, t):
        """(a(t), b(t)): where the ruling at ``t`` meets C1 and C2 (t itself for the
        isoparametric rulings; the piecewise-linear correspondence parametrised by
        t = (u + w) / 2 otherwise, see ``core.layout.rulings``)."""
        t = np.asarray(t, dtype=float)
        if self.correspondence is None:
            return t, t
        uw = self.correspondence
        nodes = 0.5 * (uw[:, 0] + uw[:, 1])
        return np.interp(t, nodes, uw[:, 0]), np.interp(t, nodes, uw[:, 1])

    def points(self, t, s):
        """The strip laid out, (1 - s) C1(a(t)) + s C2(b(t)), at parameters t in the rail
        domain and s in [0, 1] (broadcast)."""
        t, s = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(s, dtype=float))
        a, b = self.rail_parameters(t)
        return (1.0 - s)[..., None] * self.rails[0](a) + s[..., None] * self.rails[1](b)

    def developable_rulings(self):
        """The developable ruling correspondence between the rails if one runs across
        (``core.layout.rulings``)."""
        if getattr(self, "_rulings", None) is None:
            self._rulings = developable_rulings(*self.rails)
        return self._rulings

    def __repr__(self):
        return (f"<RuledStrip {self.direction} span=({self.span[0]:.6g}, {self.span[1]:.6g})"
                f" {self.ruling} bound={self.bound:.3g}>")


def choose_ruling(rails, bound, tol, screen=None):
    """``(ruling, correspondence, bound)`` for a strip between ``rails`` whose
    isoparametric strip is within ``bound`` <= ``tol``: the isoparametric rulings when they
    are developable already (σ's numerator vanishes), else the developable correspondence
    (``core.layout.rulings``) when its branch runs monotonically corner to corner and
    ``bound`` + its proven deviation still meets ``tol``, else the isoparametric rulings.
    ``screen``: ``rulings.rail_screens`` of these rails, when computed in a batch."""
    developable, estimate = rail_screens([rails]) if screen is None else screen
    if developable:
        return "developable", None, bound
    if bound >= tol or estimate > HOPELESS * (tol - bound):
        return "isoparametric", None, bound
    found = developable_rulings(*rails, tol=CONTOUR_RTOL)
    if found.kind == "flat":
        return "developable", None, bound
    if found.kind == "developable":
        uw = monotone_correspondence(found.uw, rails[0].domain[0])
        if uw is not None:
            total = bound + correspondence_bound(*rails, uw)
            if total <= tol:
                return "developable", uw, total
    return "isoparametric", None, bound


# ------------------------------------------------------------------ orientation
def _transpose(surface):
    """The surface with its two parameters swapped (exact)."""
    return Spline.trusted(surface.knots[::-1], np.swapaxes(surface.coefs, 0, 1),
                          surface.rational)


def _check(surface, tol, direction, split, rulings="iso"):
    if not isinstance(surface, Spline) or surface.nvar != 2 or surface.dim != 3:
        raise ValueError("surface must be a 3-D tensor-product Spline surface "
                         f"(got {surface!r})")
    if not (isinstance(tol, (int, float, np.floating)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive finite length, got {tol!r}")
    if direction not in ("u", "v"):
        raise ValueError(f"direction must be 'u' or 'v', got {direction!r}")
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if rulings not in RULINGS:
        raise ValueError(f"rulings must be one of {RULINGS}, got {rulings!r}")
    if surface.rational and not np.all(surface.weights > 0):
        raise ValueError("surface: rational weights must be positive")


def c1_breaks(surface, axis=1):
    """Interior parameters along ``axis`` where S may not be C¹: knots of multiplicity
    >= degree (5.3.2: cut there before looking for κ_n^v peaks)."""
    knots, order = surface.knots[axis], surface.orders[axis]
    values, counts = basis.distinct_interior(knots, order)
    return values[counts >= max(order - 1, 1)]


# ------------------------------------------------------------------ eq. 5.5
def speed_emulation(points):
    """Spacing t_k of R̂'s interior columns (Fig. 5.9): per column k the t in [0, 1]
    minimising max_i ‖P_ik - P_i0 - t (P_in - P_i0)‖ (a convex function of t, so a grid
    search narrowed around its best node converges to the minimum; vectorised over the
    columns and any leading batch axes). ``points`` (..., n_u, n_v, 3) Cartesian; returns
    (..., n_v)."""
    start, end = points[..., :1, :], points[..., -1:, :]
    rel, ruling = points - start, end - start  # (..., n_u, n_v, 3), (..., n_u, 1, 3)
    # ‖rel - t ruling‖² = rr - 2 t rd + t² dd: three arrays, then arithmetic per t
    rr = np.einsum("...c,...c->...", rel, rel)[..., None]  # (..., n_u, n_v, 1)
    rd = np.einsum("...c,...c->...", rel, ruling)[..., None]
    dd = np.einsum("...c,...c->...", ruling, ruling)[..., None]
    batch = points.shape[:-3]
    n_v = points.shape[-2]
    lo, width = np.zeros(batch + (n_v, 1)), 1.0
    steps = np.linspace(0.0, 1.0, GRID_NODES)
    for _ in range(GRID_PASSES):
        t = lo + width * steps  # (..., n_v, G)
        cost = np.max(rr - 2.0 * t[..., None, :, :] * rd + t[..., None, :, :] ** 2 * dd,
                      axis=-3)  # (..., n_v, G)
        best = np.take_along_axis(t, np.argmin(cost, axis=-1)[..., None], axis=-1)
        width *= 2.0 / (GRID_NODES - 1)
        lo = np.clip(best - 0.5 * width, 0.0, 1.0 - width)
    best = best[..., 0]
    best[..., 0], best[..., -1] = 0.0, 1.0
    return best


def _midpoint_knots(knots, order):
    """``knots`` with the midpoint of every non-empty interior span inserted."""
    brk = basis.breakpoints(knots, order)
    return basis.merge_knots(knots, 0.5 * (brk[:-1] + brk[1:]))


@functools.lru_cache(maxsize=512)
def _unit_refinement(knots_bytes, new_bytes, order):
    return basis.refinement_matrix(np.frombuffer(knots_bytes), order, np.frombuffer(new_bytes))


def _refine_axis(coefs, knots, order, new_knots, axis):
    """Knot insertion along ``axis``; the matrix depends on the knots only up to an affine
    map, so it is cached on the knots mapped to [0, 1] (strips repeat the same pattern)."""
    lo, width = knots[0], knots[-1] - knots[0]
    unit = np.round((knots - lo) / width, 14)
    unit_new = np.round((new_knots - lo) / width, 14)
    matrix = _unit_refinement(unit.tobytes(), unit_new.tobytes(), order)
    return np.moveaxis(np.tensordot(matrix, coefs, axes=([1], [axis])), 0, axis)


def restrict(surface, lo, hi, axis=1):
    """``surface`` (clamped along ``axis``) restricted to [lo, hi], clamped: one knot
    insertion (both ends to full multiplicity) and a slice, exact."""
    knots, order = surface.knots[axis], surface.orders[axis]
    extra = [np.full(max(0, order - int(np.count_nonzero(knots == x))), x) for x in (lo, hi)]
    new_knots = basis.merge_knots(knots, np.concatenate(extra))
    first = int(np.searchsorted(new_knots, lo, side="left"))
    last = int(np.searchsorted(new_knots, hi, side="left"))
    coefs = _refine_axis(surface.coefs, knots, order, new_knots, axis)
    take = [slice(None)] * coefs.ndim
    take[axis] = slice(first, last)
    out_knots = list(surface.knots)
    out_knots[axis] = new_knots[first:last + order]
    return Spline.trusted(out_knots, coefs[tuple(take)], surface.rational)


def _cartesian(coefs, rational):
    return coefs[..., :-1] / coefs[..., -1:] if rational else coefs


def hull_bound(difference, tol=None):
    """max ‖Cartesian control point‖ of a 3-D spline (eq. 5.5: a bound on its values,
    the weights being positive), tightened by midpoint refinement (up to
    ``REFINE_LEVELS`` times) while it exceeds ``tol`` by less than ``REFINE_WITHIN``."""
    coefs, knots, orders, rat = (difference.coefs, list(difference.knots), difference.orders,
                                 difference.rational)
    if rat and not np.all(coefs[..., -1] > 0):
        raise ValueError("difference: weights must be positive for a hull bound")
    bound = float(np.sqrt(np.max(np.sum(_cartesian(coefs, rat) ** 2, axis=-1))))
    level = 0
    while tol is not None and tol < bound <= REFINE_WITHIN * tol and level < REFINE_LEVELS:
        for axis in range(len(knots)):
            new_knots = _midpoint_knots(knots[axis], orders[axis])
            coefs = _refine_axis(coefs, knots[axis], orders[axis], new_knots, axis)
            knots[axis] = new_knots
        bound = min(bound, float(np.sqrt(np.max(np.sum(_cartesian(coefs, rat) ** 2,
                                                       axis=-1)))))
        level += 1
    return bound


def _separable(weights):
    """True when the weights factor as w_ik = a_i b_k (tensor-product rational)."""
    outer = np.outer(weights[:, 0], weights[0, :]) / weights[0, 0]
    return bool(np.allclose(outer, weights, rtol=1e-12, atol=0.0))


def _fit_in_basis(sub, tol):
    """R̂ with S's knots and weights (polynomial or tensor-product weights) and its
    eq. 5.5 bound."""
    points = _cartesian(sub.coefs, sub.rational)
    t = speed_emulation(points)
    start, end = points[:, :1], points[:, -1:]
    ruled = start + t[None, :, None] * (end - start)
    if sub.rational:
        w = sub.weights[..., None]
        strip = Spline.trusted(sub.knots, np.concatenate([ruled * w, w], -1), True)
        diff = Spline.trusted(sub.knots, np.concatenate([(points - ruled) * w, w], -1), True)
    else:
        strip = Spline.trusted(sub.knots, ruled)
        diff = Spline.trusted(sub.knots, points - ruled)
    return strip, hull_bound(diff, tol)


def _fit_common_denominator(sub, tol):
    """R̂ = ((1 - τ) N1 w2 + τ N2 w1) / (w1 w2) for a rational S whose weights do not
    factor, and the hull bound of S - R̂ over the common denominator (5.3.1)."""
    (u_lo, u_hi), (v_lo, v_hi) = sub.domain
    v_const = np.array([v_lo, v_hi])

    def lifted(curve):
        return Spline.trusted([curve.knots[0], v_const], curve.coefs[:, None, :])

    rail1, rail2 = sub.isocurve(1, v_lo), sub.isocurve(1, v_hi)
    n1, w1 = lifted(rail1.numerator()), lifted(rail1.denominator())
    n2, w2 = lifted(rail2.numerator()), lifted(rail2.denominator())
    t = speed_emulation(sub.cartesian_coefs())
    tau = Spline.trusted([np.array([u_lo, u_hi]), sub.knots[1]], t[None, :, None])
    a = multiply(n1, w2)
    numerator = add(a, multiply(tau, subtract(multiply(n2, w1), a)))
    strip = rational(numerator, multiply(w1, w2))
    return strip, hull_bound(subtract(sub, strip), tol)


def fit_strip(sub, tol=None):
    """The ruled strip between the v-boundaries of ``sub`` (clamped along v) and its
    proven distance bound: ``(R̂, bound)``."""
    if sub.rational and not _separable(sub.weights):
        return _fit_common_denominator(sub, tol)
    return _fit_in_basis(sub, tol)


def _bezier_fits(pieces, spans, tol):
    """``fit_strip`` for many spans ``(piece index, v0, v1)`` of pieces that are one
    Bezier span along v each, with one shape and one u knot vector (and polynomial or
    with tensor-product weights), vectorised: ``(strip coefs (N, n_u, k, D), bounds
    (N,))``. Restriction by the blossom (``bezier.split_weights``), the hull bound of
    eq. 5.5 tightened as ``hull_bound`` does, by midpoint knots along u and a halving
    along v, for the spans within ``REFINE_WITHIN`` of ``tol``."""
    surface = pieces[0].surface
    which = np.array([s[0] for s in spans], dtype=int)
    spans = np.array([s[1:] for s in spans], dtype=float)
    domains = np.array([p.surface.domain[1] for p in pieces])[which]
    width = domains[:, 1] - domains[:, 0]
    s0, s1 = (spans[:, 0] - domains[:, 0]) / width, (spans[:, 1] - domains[:, 0]) / width
    k = surface.orders[1]
    nets = np.stack([p.surface.coefs for p in pieces])[which]  # (N, n_u, k, D)
    sub = np.einsum("nrj,nujd->nurd", bezier.split_weights(s0, s1, k), nets)
    points = _cartesian(sub, surface.rational)
    t = speed_emulation(points)  # (N, k)
    ruled = points[:, :, :1] + t[:, None, :, None] * (points[:, :, -1:] - points[:, :, :1])
    diff = points - ruled
    if surface.rational:
        w = sub[..., -1:]
        strips = np.concatenate([ruled * w, w], -1)
        diff = np.concatenate([diff * w, w], -1)
    else:
        strips = ruled
    rational = surface.rational
    bounds = np.sqrt(np.max(np.sum(_cartesian(diff, rational) ** 2, -1), axis=(1, 2)))
    idx = np.nonzero((bounds > tol) & (bounds <= REFINE_WITHIN * tol))[0]
    nets = diff[idx][:, :, None]  # (n, n_u, pieces along v, k, D)
    u_knots, u_order = surface.knots[0], surface.orders[0]
    for _ in range(REFINE_LEVELS):
        if not len(idx):
            break
        new_u = _midpoint_knots(u_knots, u_order)
        nets = _refine_axis(nets, u_knots, u_order, new_u, 1)
        u_knots = new_u
        shape = nets.shape
        left, right = bezier.halve(nets.reshape((-1,) + shape[3:]), 0)
        nets = np.stack([left.reshape(shape), right.reshape(shape)], axis=3)
        nets = nets.reshape(shape[:2] + (2 * shape[2],) + shape[3:])
        refined = np.sqrt(np.max(np.sum(_cartesian(nets, rational) ** 2, -1),
                                 axis=(1, 2, 3)))
        bounds[idx] = np.minimum(bounds[idx], refined)
        keep = bounds[idx] > tol
        idx, nets = idx[keep], nets[keep]
    return strips, bounds


# ------------------------------------------------------------------ splitting
class _Piece:
    """A C¹ piece of S along v, with κ_n^v² built on first use (None where the normal
    vanishes somewhere, e.g. at a pole, so κ_n^v is undefined there)."""

    def __init__(self, surface):
        self.surface = surface
        self._kappa2 = False

    def kappa2(self):
        if self._kappa2 is False:
            if _has_collapsed_edge(self.surface):  # a pole: κ_n^v is undefined there
                self._kappa2 = None
                return None
            try:
                with np.errstate(divide="raise", invalid="raise"):
                    kappa2 = _positive_weights(kappa_v_squared(self.surface))
            except (ValueError, FloatingPointError):
                kappa2 = None
            self._kappa2 = kappa2
        return self._kappa2


def kappa_v_squared(surface):
    """κ_n^v² = (w³ D22)² / (‖N‖² (w⁴ g22)²) (eq. 5.7 along δ = (0, 1), the thesis'
    forms over powers of w, ``core.analysis.fundamental_forms``) as one exact rational
    scalar spline: ``normal_curvature_v(surface).exact`` without the property wrapper's
    grid check for a vanishing normal (the caller has ruled out collapsed edges, and a
    normal that vanishes leaves a non-positive denominator, see ``_positive_weights``)."""
    forms = fundamental_forms(surface)
    sign = forms.times_w(forms.D22, 3)
    return rational(sign * sign, forms.nn * (forms.g22 * forms.g22))


def _has_collapsed_edge(surface):
    """True when a boundary row or column of the control net is a single point."""
    pts = _cartesian(surface.coefs, surface.rational)
    size = max(float(np.ptp(pts.reshape(-1, 3), axis=0).max()), 1e-300)
    edges = (pts[0], pts[-1], pts[:, 0], pts[:, -1])
    return any(float(np.ptp(edge, axis=0).max()) <= 1e-12 * size for edge in edges)


def _positive_weights(scalar, levels=KAPPA_REFINE_LEVELS):
    """``scalar`` refined at span midpoints until its weight coefficients are positive
    (the denominator ‖n̂‖² g22² is positive on a regular surface, its first Bernstein
    coefficients need not be), as ``extrema`` requires; None if that does not happen in
    ``levels`` steps (a zero normal: a pole or a collapsed edge)."""
    coefs, knots = scalar.coefs, list(scalar.knots)
    for _ in range(levels):
        if np.all(coefs[..., -1] > 0):
            return Spline.trusted(knots, coefs, True)
        for axis in range(2):
            new_knots = _midpoint_knots(knots[axis], scalar.orders[axis])
            coefs = _refine_axis(coefs, knots[axis], scalar.orders[axis], new_knots, axis)
            knots[axis] = new_knots
    return Spline.trusted(knots, coefs, True) if np.all(coefs[..., -1] > 0) else None


def _curvature_splits(spans):
    """Where κ_n^v² peaks inside each span ``(piece, lo, hi)`` (5.3.2), or the middle when
    the peak is on the border, κ_n^v is constant, or it is undefined (a pole: a zero
    normal). The maxima of all spans go through one batched ``extrema`` call (one branch
    and bound for the whole level, issue 15)."""
    out = [0.5 * (lo + hi) for _, lo, hi in spans]
    parts, tols, where = [], [], []
    for n, (piece, lo, hi) in enumerate(spans):
        kappa2 = piece.kappa2()
        if kappa2 is None:
            continue
        part = restrict(kappa2, lo, hi)
        coefs = _cartesian(part.coefs, part.rational)[..., 0]
        spread = float(coefs.max() - coefs.min())
        if spread <= 1e-9 * max(float(np.abs(coefs).max()), 1e-300):
            continue
        parts.append(part), tols.append(PEAK_RTOL * spread), where.append(n)
    if not parts:
        return out
    for n, peak in zip(where, extrema(parts, tol=tols)):
        _, lo, hi = spans[n]
        v = float(peak.max_at[1])
        margin = PEAK_MARGIN * (hi - lo)
        if (lo + margin <= v <= hi - margin
                and peak.max_value - peak.min_value > 1e-6 * peak.max_value):
            out[n] = v
    return out


def _curvature_split(piece, lo, hi):
    """:func:`_curvature_splits` of one span."""
    return _curvature_splits([(piece, lo, hi)])[0]


def _batchable(surface):
    """One Bezier span along v, polynomial or with tensor-product weights."""
    single = len(basis.breakpoints(surface.knots[1], surface.orders[1])) == 2
    return single and (not surface.rational or _separable(surface.weights))


def _strip_spline(piece, coefs, span):
    k = piece.surface.orders[1]
    knots = [piece.surface.knots[0], np.r_[np.full(k, span[0]), np.full(k, span[1])]]
    return Spline.trusted(knots, coefs, piece.surface.rational)


def _level_order(pieces, tol, split):
    """Alg. 5.2 level by level for batchable pieces of one shape: every span of a level,
    of every piece, is fitted in one vectorised call (``_bezier_fits``), the failing
    ones split for the next level. Returns one list of (R̂, span, bound) per piece."""
    out = [[] for _ in pieces]
    level = [(i, *p.surface.domain[1]) for i, p in enumerate(pieces)]
    while level:
        budget.tick("ruled strips")  # the time limit holds between split levels
        coefs, bounds = _bezier_fits(pieces, level, tol)
        failing = []
        for (i, a, b), net, bound in zip(level, coefs, bounds):
            piece = pieces[i]
            if bound <= tol:
                out[i].append((_strip_spline(piece, net, (a, b)), (a, b), float(bound)))
                continue
            lo, hi = piece.surface.domain[1]
            if b - a < 2 * MIN_SPAN * (hi - lo):
                raise ValueError(f"tol {tol:g} cannot be met: the span [{a:.12g}, {b:.12g}] "
                                 f"is still {bound:.3g} away after splitting to the limit")
            failing.append((i, a, b))
        if split == "curvature":
            cuts = _curvature_splits([(pieces[i], a, b) for i, a, b in failing])
        else:
            cuts = [0.5 * (a + b) for _, a, b in failing]
        level = [half for (i, a, b), c in zip(failing, cuts) for half in ((i, a, c), (i, c, b))]
    for strips in out:
        strips.sort(key=lambda item: item[1][0])
    return out


def _strips_of_piece(piece, tol, split):
    """Alg. 5.2 on one C¹ piece: list of (R̂, (v0, v1), bound), in v order."""
    surface = piece.surface
    if split != "greedy" and _batchable(surface):
        return _level_order([piece], tol, split)[0]
    lo, hi = surface.domain[1]
    min_width = MIN_SPAN * (hi - lo)

    def fit(a, b):
        return fit_strip(restrict(surface, a, b), tol)

    out = []
    stack = [(lo, hi)]
    while stack:
        budget.tick("ruled strips")
        a, b = stack.pop()
        strip, bound = fit(a, b)
        if bound <= tol:
            out.append((strip, (a, b), bound))
            continue
        if b - a < 2 * min_width:
            raise ValueError(f"tol {tol:g} cannot be met: the span [{a:.12g}, {b:.12g}] is "
                             f"still {bound:.3g} away after splitting to the limit")
        if split == "greedy":
            good, bad = a, b  # the longest [a, c] that fits, by bisection
            best = None
            while bad - good > max(1e-3 * (b - a), min_width):
                c = 0.5 * (good + bad)
                s_c, b_c = fit(a, c)
                if b_c <= tol:
                    good, best = c, (s_c, (a, c), b_c)
                else:
                    bad = c
            if best is None:
                c = 0.5 * (a + bad)
                stack += [(c, b), (a, c)]
            else:
                out.append(best)
                stack.append((good, b))
            continue
        c = _curvature_split(piece, a, b) if split == "curvature" else 0.5 * (a + b)
        stack += [(c, b), (a, c)]  # (a, c) on top: strips come out in v order
    return out


def ruled_approximation(surface, tol, direction="v", split="curvature", rulings="iso"):
    """Alg. 5.2: the strips of ruled surfaces approximating ``surface`` within ``tol``.

    ``direction`` is the ruled direction: for 'v' the rulings run along v between
    C1(u) = S(u, v0) and C2(u) = S(u, v1) and the strips' spans are v-intervals; 'u' swaps
    the roles. ``split`` is 'curvature' (5.3.2: at κ_n^v peaks), 'middle' (Alg. 5.2) or
    'greedy' (fewest strips). ``rulings`` 'iso' keeps the isoparametric rulings; 'auto'
    takes, per strip, the developable ruling correspondence where one runs across and its
    proven bound still meets ``tol`` (:func:`choose_ruling`). Returns a list of
    :class:`RuledStrip` in span order, each with its proven ``bound`` <= ``tol``."""
    return ruled_approximations([surface], tol, direction, split, rulings)[0]


def ruled_approximations(surfaces, tol, direction="v", split="curvature", rulings="iso"):
    """:func:`ruled_approximation` of several surfaces (a list of strip lists): the C¹
    pieces of all of them that share a shape (e.g. the 32 bicubic patches of the teapot)
    are split level by level together, one vectorised fit per level. ``direction`` is
    one value or one per surface."""
    directions = [direction] * len(surfaces) if isinstance(direction, str) else list(direction)
    if len(directions) != len(surfaces):
        raise ValueError(f"direction: {len(directions)} values for {len(surfaces)} surfaces")
    pieces, owners = [], []  # owners: (surface index, work surface, direction)
    for index, (surface, d) in enumerate(zip(surfaces, directions)):
        _check(surface, tol, d, split, rulings)
        work = (_transpose(surface) if d == "u" else surface).clamped()
        lo, hi = work.domain[1]
        cuts = [lo, *c1_breaks(work).tolist(), hi]
        for a, b in zip(cuts[:-1], cuts[1:]):
            pieces.append(_Piece(restrict(work, a, b)))
            owners.append((index, d))
    found = [None] * len(pieces)
    groups = {}
    for i, piece in enumerate(pieces):
        s = piece.surface
        if split != "greedy" and _batchable(s):
            key = (s.coefs.shape, s.rational, s.knots[0].tobytes())
            groups.setdefault(key, []).append(i)
        else:
            found[i] = _strips_of_piece(piece, float(tol), split)
    for members in groups.values():
        for i, strips in zip(members, _level_order([pieces[i] for i in members], float(tol),
                                                   split)):
            found[i] = strips
    out = [[] for _ in surfaces]
    for (index, d), strips in zip(owners, found):
        for strip, span, bound in strips:
            # the rails are R̂'s first and last columns (clamped along v): S(·, v0), S(·, v1)
            rails = (Spline.trusted(strip.knots[:1], strip.coefs[:, 0], strip.rational),
                     Spline.trusted(strip.knots[:1], strip.coefs[:, -1], strip.rational))
            if d == "u":
                strip = _transpose(strip)
            out[index].append(RuledStrip(strip, span, bound, rails, d, len(out[index])))
    if rulings == "auto":
        use_developable_rulings(out, float(tol))
    return out


def use_developable_rulings(strips, tol):
    """Lay every strip (lists of :class:`RuledStrip` per surface, changed in place and
    returned) out along its developable rulings where :func:`choose_ruling` finds them
    within ``tol``."""
    flat = [s for surface in strips for s in surface]
    developable, estimate = rail_screens([strip.rails for strip in flat])
    for strip, screen in zip(flat, zip(developable, estimate)):
        strip.ruling, strip.correspondence, strip.bound = choose_ruling(
            strip.rails, strip.iso_bound, tol, screen)
        strip._twist = None
    return strips
