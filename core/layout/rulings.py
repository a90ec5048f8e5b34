"""Developable rulings between two rails (beyond the thesis): the correspondence u -> w
along which the strip C1(u) -- C2(w) is developable.

A ruled surface through the segments C1(u) C2(w(u)) is developable when C1'(u), C2'(w)
and C2(w) - C1(u) are coplanar (the tangent plane is constant along each ruling; Lemma
5.1 with the reparametrised second rail), i.e. on the zero set of the exact bivariate
spline F(u, w) = det(C1'(u), C2'(w), C2(w) - C1(u)) (``core.algebra``), found by
``core.solve.contours``. When one branch runs monotonically across the whole domain from
(lo, lo) to (hi, hi) it is the ruling correspondence of a truly developable strip with
the same end rulings; F ≡ 0 (coplanar rails) makes every correspondence developable.
``ruled_approximation`` keeps the isoparametric rulings (w = u), whose distance to S is
proven (eq. 5.5); this module reports whether a developable correspondence exists.
"""
import numpy as np

from ..algebra import cross, derivative, dot, subtract
from ..solve import contours
from ..spline import Spline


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
