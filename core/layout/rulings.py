"""Developable rulings between two rails (beyond the thesis): the correspondence u -> w
along which the strip C1(u) -- C2(w) is developable.

A ruled surface through the segments C1(u) C2(w(u)) is developable when C1'(u), C2'(w)
and C2(w) - C1(u) are coplanar (the tangent plane is constant along each ruling; Lemma
5.1 with the reparametrised second rail), i.e. on the zero set of the exact bivariate
spline F(u, w) = det(C1'(u), C2'(w), C2(w) - C1(u)) (``core.algebra``), found by
``core.solve.contours``. When one branch runs monotonically across the whole domain from
(lo, lo) to (hi, hi) it is the ruling correspondence of a truly developable strip with
the same end rulings; F ≡ 0 (coplanar rails) makes every correspondence developable.

The developable strip and its distance to the isoparametric one (``correspondence_bound``).
Write the branch as vertices (u_k, w_k), both strictly increasing, and parametrise it by
t_k = (u_k + w_k) / 2 with a(t), b(t) the piecewise-linear interpolants of (t_k, u_k) and
(t_k, w_k). The developable strip is D(t, s) = (1 - s) C1(a(t)) + s C2(b(t)), the
isoparametric one R(t, s) = (1 - s) C1(t) + s C2(t) over the same (t, s) square, so

    ‖R(t, s) - D(t, s)‖ <= (1 - s) ‖C1(t) - C1(a(t))‖ + s ‖C2(t) - C2(b(t))‖
                        <= max_i max ‖C_i'‖ · |t - a(t)|          (|t - a| = |t - b|),

the speed taken over the parameters between t and a(t). On segment k, |t - a(t)| is
linear in t, so at most max(|u_k - w_k|, |u_k+1 - w_k+1|) / 2, and t, a(t), b(t) stay in
[min(u_k, w_k), max(u_k+1, w_k+1)], over which the speed is bounded by the hull of the
hodograph restricted there (eq. 5.5: the largest Cartesian control point norm). Since
the ruled approximation proves ‖S - R‖ <= b both ways (``core.layout.ruled``), the
triangle inequality gives the proven bound b + δ for S against D, both ways: every point
of D is D(t, s) with R(t, s) within δ, and R(t, s) is within b of S, and conversely.
"""
import numpy as np

from ..algebra import cross, derivative, dot, subtract
from ..solve import contours
from ..spline import Spline, basis, bezier
from .twist import DEVELOPABLE_RTOL, isoparametric_developable, ruled_twist

# Correspondence vertices closer than this fraction of the domain are merged.
MERGE_RTOL = 1e-9


class Rulings:
    """``kind``: 'developable' (a monotone branch from corner to corner: ``uw`` its
    (k, 2) vertices (u, w), every one on F = 0 to rounding), 'flat' (F ≡ 0: coplanar
    rails, or a rail collapsed to a point, a fan; every correspondence, w = u included, is
    developable) or 'none' (no such branch)."""

    def __init__(self, kind, uw=None):
        self.kind, self.uw = kind, uw

    def __repr__(self):
        return f"<Rulings {self.kind}{'' if self.uw is None else f' ({len(self.uw)} vertices)'}>"


def _lift(curve, other_domain, axis):
    """A curve in one parameter as a bivariate spline, constant (order 1) in the other;
    ``axis`` is the position of the curve's own parameter."""
    const = np.array(other_domain, dtype=float)
    if axis == 0:
        return Spline.trusted([curve.knots[0], const], curve.coefs[:, None, :], curve.rational)
    return Spline.trusted([const, curve.knots[0]], curve.coefs[None, :, :], curve.rational)


def ruling_function(rail1, rail2):
    """F(u, w) = det(C1'(u), C2'(w), C2(w) - C1(u)) as an exact scalar surface."""
    dom = rail1.domain[0]
    if not np.allclose(dom, rail2.domain[0]):
        raise ValueError(f"rails: domains differ ({dom} vs {rail2.domain[0]})")
    d1 = _lift(derivative(rail1), dom, 0)
    d2 = _lift(derivative(rail2), dom, 1)
    gap = subtract(_lift(rail2, dom, 1), _lift(rail1, dom, 0))
    return dot(cross(d1, d2), gap)


def developable_rulings(rail1, rail2, tol=None):
    """The developable correspondence between the rails, if one runs across: see
    :class:`Rulings`. ``tol`` is the contour chord tolerance in parameter units
    (default 1e-4 of the domain)."""
    lo, hi = rail1.domain[0]
    width = hi - lo
    F = ruling_function(rail1, rail2)
    coefs = F.coefs[..., 0] / F.coefs[..., -1] if F.rational else F.coefs[..., 0]
    scale = max(float(np.abs(coefs).max()), 1e-300)
    pts1 = rail1.cartesian_coefs()
    size = float(np.ptp(np.concatenate([pts1, rail2.cartesian_coefs()]), axis=0).max())
    # F has the units of length³ per parameter²; 1e-12 of that scale is zero
    if scale <= 1e-12 * max(size, 1e-300) ** 3 / width ** 2:
        return Rulings("flat")
    level = contours(F, 0.0, tol=(1e-4 if tol is None else tol) * width)
    corner = 1e-6 * width
    for line, closed in zip(level.polylines, level.closed):
        if closed or len(line) < 2:
            continue
        uw = line if line[0, 0] <= line[-1, 0] else line[::-1]
        starts = np.abs(uw[0] - lo).max() <= corner
        ends = np.abs(uw[-1] - hi).max() <= corner
        steps = np.diff(uw, axis=0)
        monotone = bool(np.all(steps >= -corner))
        if starts and ends and monotone:
            return Rulings("developable", uw)
    return Rulings("none")


def monotone_correspondence(uw, domain):
    """The branch ``uw`` (k, 2) with its ends snapped to the corners (lo, lo), (hi, hi)
    and vertices closer than ``MERGE_RTOL`` of the domain merged; None unless both
    coordinates then increase strictly (a ruling fan, where one rail stands still, is not
    a correspondence D can be written on)."""
    lo, hi = domain
    uw = np.clip(np.array(uw, dtype=float), lo, hi)
    uw[0], uw[-1] = lo, hi
    gap = MERGE_RTOL * (hi - lo)
    keep = np.ones(len(uw), dtype=bool)
    near_ends = (np.max(uw[1:-1] - lo, axis=1) <= gap) | (np.max(hi - uw[1:-1], axis=1) <= gap)
    repeated = np.max(np.abs(np.diff(uw[:-1], axis=0)), axis=1) <= gap  # vertex i vs i - 1
    keep[1:-1] = ~(near_ends | repeated)
    uw = uw[keep]
    steps = np.diff(uw, axis=0)
    if len(uw) < 2 or not np.all(steps > 0):
        return None
    return uw


def hodograph_speed(rail, lo, hi):
    """Upper bounds of ‖C'‖ over each parameter interval [lo_j, hi_j] (arrays): the
    hull of the hodograph's Bezier piece restricted to the interval when it lies in one
    piece (``bezier.split_weights``), else the largest control point norm of the pieces
    it meets (eq. 5.5; a rational hodograph has the positive weights w²)."""
    speed = derivative(rail)
    pieces, breaks = speed.bezier_pieces()  # (P, k, D)
    breaks = np.asarray(breaks[0], dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    count = len(breaks) - 1
    first = np.clip(np.searchsorted(breaks, lo, side="right") - 1, 0, count - 1)
    last = np.clip(np.searchsorted(breaks, hi, side="left") - 1, 0, count - 1)
    last = np.maximum(first, last)

    def norms(coefs):
        points = coefs[..., :-1] / coefs[..., -1:] if speed.rational else coefs
        return np.sqrt(np.max(np.sum(points ** 2, axis=-1), axis=-1))

    whole = norms(pieces)  # (P,)
    # pieces met by each interval: prefix maxima are not enough (a range, not a prefix);
    # P is the number of Bezier pieces of one rail, a handful
    covered = (np.arange(count)[None, :] >= first[:, None]) & (np.arange(count)[None, :]
                                                                <= last[:, None])
    out = np.max(np.where(covered, whole[None, :], 0.0), axis=1)
    one = first == last
    if one.any():
        a, b = breaks[first[one]], breaks[first[one] + 1]
        s0 = np.clip((lo[one] - a) / (b - a), 0.0, 1.0)
        s1 = np.clip((hi[one] - a) / (b - a), 0.0, 1.0)
        k = pieces.shape[-2]
        local = np.einsum("nrj,njd->nrd", bezier.split_weights(s0, s1, k), pieces[first[one]])
        out[one] = np.minimum(out[one], norms(local))
    return out


def correspondence_bound(rail1, rail2, uw):
    """δ: the proven max distance between the isoparametric strip and the developable
    strip D over the correspondence ``uw`` (see the module docstring)."""
    half = 0.5 * np.abs(uw[:, 0] - uw[:, 1])
    lo = np.minimum(uw[:-1, 0], uw[:-1, 1])
    hi = np.maximum(uw[1:, 0], uw[1:, 1])
    speed = np.maximum(hodograph_speed(rail1, lo, hi), hodograph_speed(rail2, lo, hi))
    return float(np.max(np.maximum(half[:-1], half[1:]) * speed))


def _along(rail, x, t):
    """``rail`` over [x_0, x_-1] as an exact curve in t, mapped affinely from [x_k,
    x_k+1] onto [t_k, t_k+1] (both increasing): its Bezier pieces cut at the x_k
    (``bezier.split_weights``, all at once) with the breaks mapped piecewise linearly."""
    pieces, (brk,) = rail.bezier_pieces()
    brk = np.asarray(brk, dtype=float)
    gap = MERGE_RTOL * (x[-1] - x[0])
    inner = brk[(brk > x[0] + gap) & (brk < x[-1] - gap)]
    inner = inner[np.min(np.abs(inner[:, None] - x[None, :]), axis=1) > gap]
    y = np.union1d(x, inner)
    lo, hi = y[:-1], y[1:]
    piece = np.clip(np.searchsorted(brk, 0.5 * (lo + hi), side="right") - 1, 0, len(brk) - 2)
    a, b = brk[piece], brk[piece + 1]
    local = np.einsum("nrj,njd->nrd",
                      bezier.split_weights((lo - a) / (b - a), (hi - a) / (b - a),
                                           pieces.shape[1]), pieces[piece])
    return Spline.from_bezier_pieces(local, [np.interp(y, x, t)], rail.rational)


def reparametrised_rails(rail1, rail2, uw):
    """The rails of the developable strip D over the correspondence ``uw`` as exact
    curves in its parameter t = (u + w) / 2: A(t) = C1(a(t)) and B(t) = C2(b(t)), with
    a, b linear on each segment [t_k, t_k+1] (module docstring), so piece by piece C1
    over [u_k, u_k+1] and C2 over [w_k, w_k+1] mapped affinely onto it (exact up to the
    rounding of the Bezier subdivision). D is then the ruled strip (1 - s) A(t) + s B(t)
    of Lemma 5.1 in the (t, s) parameters the layout uses."""
    t = 0.5 * (uw[:, 0] + uw[:, 1])
    return _along(rail1, uw[:, 0], t), _along(rail2, uw[:, 1], t)


def developable_twist(rail1, rail2, uw):
    """max |σ| over the developable strip D of the correspondence ``uw``: Lemma 5.1 on
    its exact rails in t (:func:`reparametrised_rails`) by ``twist.ruled_twist`` (the
    global maximum of the rational σ² by subdivision on the convex hull: a proven upper
    bound, within ``twist.TWIST_RTOL``). D is developable at the vertices of ``uw`` (on
    F = 0 to rounding) and off it between them by the contour's chord tolerance, so the
    bound is small, not zero."""
    return ruled_twist(*reparametrised_rails(rail1, rail2, uw))


def correspondence_estimate(rail1, rail2, count=17):
    """A first-order estimate (not a bound) of ``correspondence_bound`` before the contour
    is traced: at ``count`` parameters u on the diagonal, one Newton step along w towards
    F = 0, |F / F_w| with F_w = det(C1', C2'', C2 - C1) (the det(C1', C2', C2') term
    vanishes), half of it times the rails' speed there. Used to skip the contour where
    the developable strip cannot meet the tolerance anyway."""
    lo, hi = rail1.domain[0]
    u = np.linspace(lo, hi, count)
    d1, d2 = derivative(rail1), derivative(rail2)
    t1, t2, c2 = d1(u), d2(u), derivative(d2)(u)
    gap = rail2(u) - rail1(u)
    f = np.einsum("nc,nc->n", np.cross(t1, t2), gap)
    f_w = np.einsum("nc,nc->n", np.cross(t1, c2), gap)
    speed = np.maximum(np.linalg.norm(t1, axis=1), np.linalg.norm(t2, axis=1))
    step = np.abs(f) / np.where(f_w != 0, np.abs(f_w), np.inf)
    return float(np.max(0.5 * step * speed))


def _single_bezier(rail):
    return (not rail.rational and rail.nvar == 1
            and len(basis.breakpoints(rail.knots[0], rail.orders[0])) == 2)


def rail_screens(pairs, count=17):
    """For many rail pairs ``(C1, C2)`` at once: ``(developable, estimate)`` arrays,
    ``twist.isoparametric_developable`` and :func:`correspondence_estimate` of each.
    Pairs of polynomial single-Bezier rails of one order are done together on their
    control points: the hodographs by differences, σ's numerator det(C1', C2 - C1, C2')
    (a polynomial of order 3k - 4) by its values at 3k - 4 Chebyshev nodes turned back
    into its Bernstein coefficients (exact up to rounding), the estimate's values at the
    same ``count`` parameters; the other pairs one by one."""
    developable = np.zeros(len(pairs), dtype=bool)
    estimate = np.zeros(len(pairs))
    groups = {}
    for i, (c1, c2) in enumerate(pairs):
        if _single_bezier(c1) and _single_bezier(c2) and c1.orders == c2.orders \
                and c1.orders[0] >= 3 and np.array_equal(c1.knots[0], c2.knots[0]):
            groups.setdefault((c1.orders[0], c1.knots[0].tobytes()), []).append(i)
        else:
            developable[i] = isoparametric_developable(c1, c2)
            estimate[i] = correspondence_estimate(c1, c2, count)
    for (k, _), members in groups.items():
        lo, hi = pairs[members[0]][0].domain[0]
        width = hi - lo
        P = np.stack([pairs[i][0].coefs for i in members])  # (N, k, 3)
        Q = np.stack([pairs[i][1].coefs for i in members])
        dP, dQ = (k - 1) / width * np.diff(P, axis=1), (k - 1) / width * np.diff(Q, axis=1)
        ddQ = (k - 2) / width * np.diff(dQ, axis=1)

        def at(s, coefs):
            return np.einsum("mk,nkc->nmc", bezier.bernstein(coefs.shape[1], s), coefs)

        # σ's numerator: values at Chebyshev nodes -> Bernstein coefficients
        m = 3 * k - 4
        nodes = 0.5 - 0.5 * np.cos((2 * np.arange(m) + 1) * np.pi / (2 * m))
        num = np.einsum("nmc,nmc->nm", np.cross(at(nodes, dP), at(nodes, Q - P)), at(nodes, dQ))
        coefs = np.linalg.solve(bezier.bernstein(m, nodes), num.T).T  # (N, m)
        speed = np.maximum(np.linalg.norm(dP, axis=-1).max(-1), np.linalg.norm(dQ, axis=-1).max(-1))
        size = speed * speed * np.linalg.norm(Q - P, axis=-1).max(-1)
        developable[members] = np.abs(coefs).max(-1) <= DEVELOPABLE_RTOL * size
        # the estimate, as correspondence_estimate
        s = np.linspace(0.0, 1.0, count)
        t1, t2, c2 = at(s, dP), at(s, dQ), at(s, ddQ)
        gap = at(s, Q) - at(s, P)
        f = np.einsum("nmc,nmc->nm", np.cross(t1, t2), gap)
        f_w = np.einsum("nmc,nmc->nm", np.cross(t1, c2), gap)
        rate = np.maximum(np.linalg.norm(t1, axis=-1), np.linalg.norm(t2, axis=-1))
        step = np.abs(f) / np.where(f_w != 0, np.abs(f_w), np.inf)
        estimate[members] = np.max(0.5 * step * rate, axis=-1)
    return developable, estimate
