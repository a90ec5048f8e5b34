"""Self-intersections of offsets (thesis 3.4): trimming curve offset loops, detecting
surface offset self-intersections.

Curves (planar): the offset approximation O of C is cut at

- the zeros of τ(t) = ⟨C'(t), O'(t)⟩ (the sign of ⟨T, 𝒯⟩): where τ < 0 the offset runs
  backwards, between the two cusps of a *local loop* (κ > 1/d, Fig. 3.10, 3.12);
- every self-intersection O(t1) = O(t2) (``core.solve.self_intersections``): the
  crossings that close local loops and the *global loops* of Fig. 3.11.

Between consecutive cuts the offset is either valid (at distance d from C) or not, and
it is classified as in Fig. 3.13: leaving a crossing at t1 whose other branch is at t2,
σ = sign(d) ⟨O'(t1), N_o(t2)⟩ < 0 means the curve dives to the near side of the other
branch (closer to C than d): the arc after t1 is purged; an arc arriving at a crossing
with σ > 0 came from the near side and is purged too. Arcs with τ < 0 are purged. Where
the sign is not decisive (tangential crossings, arcs without a crossing at either end
next to a purged arc) the distance from the arc's middle to C decides. The clean arcs
are returned in parameter order.

Surfaces: ν(u, v) = ⟨N, 𝒩⟩ (eq. 3.9) of the surface normal N = S_u × S_v and the offset
normal 𝒩 = O_u × O_v; where ν < 0 the offset has flipped, so it self-intersects there.

Shapes: curves are handled in plane coordinates (dim 2) after the same frame as
``core.offset`` (origin, rows e1, e2); parameter pairs are arrays (m, 2) with t1 < t2.
"""
import numpy as np

from .. import algebra as _alg
from ..solve import extrema as _extrema
from ..solve import self_intersections as _self_intersections_of
from ..solve import sign_regions as _sign_regions
from ..solve import zeros as _zeros
from ..spline import Spline
from .approximation import _check_tol, offset
from .geometry import _CurveGeometry

__all__ = ["trimmed_offset", "offset_self_intersection", "OffsetSelfIntersection"]


# ====================================================================== curves
def trimmed_offset(curve, distance, tol, method="perturb", *, binormal=None):
    """Offset of a planar curve with its self-intersection loops cut away (sec. 3.4).

    Returns ``(pieces, bound)``: ``pieces`` a list of Splines, the clean arcs of the
    offset (each the exact restriction of the offset spline to a parameter interval of
    the curve's domain), in parameter order; ``bound`` the offset's guaranteed error
    bound (see ``core.offset``; arguments as there). An offset with no loop comes back
    as one piece on the whole domain. On a closed curve the last piece continues into
    the first across the seam.
    """
    tol = _check_tol(tol)
    if not isinstance(curve, Spline) or curve.nvar != 1:
        raise ValueError("trimmed_offset needs a planar curve (a Spline with one parameter)")
    off, bound = offset(curve, distance, tol, method=method, binormal=binormal)
    geom = _CurveGeometry(curve, binormal)
    plane_off = _to_plane(off, geom)
    plane_src = geom.work
    (lo, hi), = curve.domain
    span = hi - lo

    tau = _alg.dot(_alg.derivative(plane_src), _alg.derivative(plane_off))
    tau_scale = float(np.abs(tau.cartesian_coefs()).max()) + 1e-300
    roots = _zeros(tau, 0.0, tol=1e-12 * tau_scale).roots
    scale = float(np.abs(plane_off.cartesian_coefs()).max()) + 1e-300
    pairs = _self_intersections(plane_off, 1e-9 * scale)
    cuts = np.unique(np.concatenate([[lo, hi], roots, pairs.ravel()]))
    cuts = cuts[(cuts >= lo) & (cuts <= hi)]
    keep = np.r_[True, np.diff(cuts) > 1e-12 * span]
    cuts = cuts[keep]
    a, b = cuts[:-1], cuts[1:]
    mid = 0.5 * (a + b)
    valid = _classify(plane_src, plane_off, distance, tau, pairs, a, b, mid, tol)
    pieces = []
    start = None
    for i in range(len(a)):   # over the arcs (a handful), not over points
        if not valid[i]:
            continue
        if start is None:
            start = a[i]
        if not (i + 1 < len(a) and valid[i + 1] and _joined(b[i], pairs)):
            pieces.append(_restrict(off, start, b[i]))
            start = None
    return pieces, bound


def _joined(t, pairs):
    """Two clean arcs meeting at parameter t form one piece unless t is a crossing
    (a τ zero where the offset stays valid on both sides joins them)."""
    return not np.any(np.abs(pairs - t) <= 1e-12 * (1 + abs(t)))


def _restrict(off, a, b):
    (lo, hi), = off.domain
    if a <= lo and b >= hi:
        return off
    return off.subdomain(0, max(a, lo), min(b, hi))


def _to_plane(off, geom):
    """The offset in the plane coordinates of ``geom`` (dim 2)."""
    cart = off.cartesian_coefs()
    if off.dim == 3:
        cart = (cart - geom.origin) @ geom.frame.T
    else:
        cart = cart @ geom.frame.T
    if off.rational:
        w = off.weights[:, None]
        return Spline(off.knots, np.concatenate([cart * w, w], axis=1), True)
    return Spline(off.knots, cart)


def _classify(src, off, distance, tau, pairs, a, b, mid, tol):
    """Validity of the arcs [a_i, b_i] of the offset (see the module docstring)."""
    count = len(a)
    valid = np.ones(count, bool)
    decided = np.zeros(count, bool)
    backwards = tau(mid)[:, 0] < 0
    valid[backwards] = False
    decided[backwards] = True
    dist_sign = _distance_sign(distance)
    if len(pairs):
        d_off = _alg.derivative(off)
        d_src = _alg.derivative(src)
        ends = np.concatenate([pairs[:, 0], pairs[:, 1]])
        partners = np.concatenate([pairs[:, 1], pairs[:, 0]])
        tang = d_off(ends)
        tang /= np.linalg.norm(tang, axis=1, keepdims=True)
        t_src = d_src(partners)
        normal = np.stack([-t_src[:, 1], t_src[:, 0]], axis=1)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        sigma = np.sum(tang * normal, axis=1) * dist_sign(partners)
        firm = np.abs(sigma) > 1e-6
        for i in range(count):   # over arcs
            if decided[i]:
                continue
            votes = []
            at_start = np.flatnonzero(firm & (np.abs(ends - a[i]) <= 1e-12 * (1 + abs(a[i]))))
            at_end = np.flatnonzero(firm & (np.abs(ends - b[i]) <= 1e-12 * (1 + abs(b[i]))))
            votes += [bool(sigma[j] > 0) for j in at_start]
            votes += [bool(sigma[j] < 0) for j in at_end]
            if votes and (all(votes) or not any(votes)):
                valid[i] = votes[0]
                decided[i] = True
    # undecided next to a purged arc, or with crossings but no firm vote: distance test
    need = ~decided & _near_purged(valid, decided, a, b, pairs)
    if np.any(need):
        pts = off(mid[need])
        d = np.abs(distance(mid[need])[:, 0]) if isinstance(distance, Spline) \
            else np.full(int(need.sum()), abs(float(distance)))
        valid[need] = point_curve_distance(pts, src) >= d - tol
    return valid


def _near_purged(valid, decided, a, b, pairs):
    """Arcs that touch a crossing (their validity is not implied by continuity)."""
    out = np.zeros(len(a), bool)
    if len(pairs):
        flat = pairs.ravel()
        for i in range(len(a)):
            out[i] = np.any(np.isclose(flat, a[i], rtol=0, atol=1e-12 * (1 + abs(a[i])))) \
                or np.any(np.isclose(flat, b[i], rtol=0, atol=1e-12 * (1 + abs(b[i]))))
    out |= np.r_[False, decided[:-1] & ~valid[:-1]] | np.r_[decided[1:] & ~valid[1:], False]
    return out


def _distance_sign(distance):
    if isinstance(distance, Spline):
        return lambda t: np.where(distance(t)[:, 0] < 0, -1.0, 1.0)
    sign = -1.0 if float(distance) < 0 else 1.0
    return lambda t: np.full(np.shape(t), sign)


# ---------------------------------------------------------- self-intersections
def _self_intersections(curve, tol):
    """Parameter pairs (m, 2), t1 < t2, where the planar curve meets itself
    (``core.solve.self_intersections``: monotone pieces, pairwise subdivision)."""
    found = _self_intersections_of(curve, tol)
    return np.sort(np.asarray(found.params, float).reshape(-1, 2), axis=1)


def point_curve_distance(points, curve, per_piece=32, steps=8):
    """Distance from each point (m, dim) to a curve: dense samples per Bézier piece, the
    nearest refined by Newton on ⟨C(t) − p, C'(t)⟩ = 0 (clamped to the domain)."""
    points = np.atleast_2d(np.asarray(points, float))
    _, breaks = curve.bezier_pieces()
    brk = breaks[0]
    s = np.linspace(0.0, 1.0, per_piece, endpoint=False)
    t = np.concatenate([(brk[:-1, None] + s * np.diff(brk)[:, None]).ravel(), brk[-1:]])
    samples = curve(t)
    best = np.empty(len(points), int)
    chunk = max(1, (1 << 22) // len(t))
    for start in range(0, len(points), chunk):
        block = points[start:start + chunk]
        d2 = ((block[:, None, :] - samples[None, :, :]) ** 2).sum(-1)
        best[start:start + chunk] = np.argmin(d2, axis=1)
    tt = t[best]
    d1 = _alg.derivative(curve)
    d2c = _alg.derivative(d1)
    (lo, hi), = curve.domain
    for _ in range(steps):
        c, c1, c2 = curve(tt), d1(tt), d2c(tt)
        r = c - points
        f = np.sum(r * c1, axis=1)
        fp = np.sum(c1 * c1, axis=1) + np.sum(r * c2, axis=1)
        tt = np.clip(tt - np.where(fp > 0, f / np.where(fp > 0, fp, 1.0), 0.0), lo, hi)
    newton = np.linalg.norm(curve(tt) - points, axis=1)
    sampled = np.linalg.norm(samples[best] - points, axis=1)
    return np.minimum(newton, sampled)


# ==================================================================== surfaces
class OffsetSelfIntersection:
    """Result of :func:`offset_self_intersection`.

    ``nu``: the scalar property spline ν = ⟨S_u × S_v, O_u × O_v⟩ (eq. 3.9; rational when
    the surface is); ``self_intersects``: the warning flag, True when ν < 0 somewhere
    (then the offset has flipped there and must self-intersect); ``min_value``,
    ``min_at``: the least value of ν found and its (u, v); ``lower``: a guaranteed lower
    bound of ν; ``regions``: the regions where ν <= 0 (``core.solve.Region``: (u, v)
    polygons with holes and their (u, v) areas; ``core.solve.sign_regions(nu, 0,
    geometry=surface)`` adds their areas on the surface, at some cost) and ``contours``:
    their boundary contours ν = 0 (``core.solve.Contours``), both None when the
    offset does not self-intersect; ``warning``: a message for the user, or None."""

    def __init__(self, nu, self_intersects, min_value, min_at, lower, contours, regions):
        self.nu = nu
        self.regions = regions
        self.self_intersects = bool(self_intersects)
        self.min_value = float(min_value)
        self.min_at = tuple(float(x) for x in min_at)
        self.lower = float(lower)
        self.contours = contours
        self.warning = None
        if self.self_intersects:
            self.warning = (f"the offset self-intersects: its normal flips against the "
                            f"surface's (ν = {self.min_value:.3g} < 0 at (u, v) = "
                            f"({self.min_at[0]:.6g}, {self.min_at[1]:.6g}))")

    def __bool__(self):
        return self.self_intersects

    def __repr__(self):
        return (f"OffsetSelfIntersection(self_intersects={self.self_intersects}, "
                f"min_value={self.min_value:.6g}, min_at={self.min_at})")


def offset_self_intersection(surface, off):
    """Where the offset surface ``off`` of ``surface`` self-intersects (eq. 3.9).

    ν(u, v) = ⟨N, 𝒩⟩ with N = S_u × S_v and 𝒩 = O_u × O_v, exact (``core.normal``,
    ``dot``); ν < 0 means the offset's normal points against the surface's: there the
    offset distance has passed a principal radius of curvature and the offset surface
    folds over itself. The least value comes from ``core.extrema`` (branch and bound on
    the coefficients), so ``self_intersects`` is only raised on a real point with ν < 0.
    Returns an :class:`OffsetSelfIntersection`.

    As the thesis says, ν detects the regions where one principal radius is below the
    offset distance and the other above; where both are (an umbilic, a sphere offset
    inwards past its centre) both tangents flip and ν stays positive."""
    for s, what in ((surface, "surface"), (off, "offset")):
        if not isinstance(s, Spline) or s.nvar != 2 or s.dim != 3:
            raise ValueError(f"offset_self_intersection: the {what} must be a 3-D surface")
    nu = _alg.dot(_alg.normal(surface), _alg.normal(off))
    ext = _extrema(nu)
    regions = contours = None
    if ext.min_value < 0:
        found = _sign_regions(nu, 0.0)
        regions, contours = found.below, found.contours
    return OffsetSelfIntersection(nu, ext.min_value < 0, ext.min_value, ext.min_at, ext.lo,
                                  contours, regions)
