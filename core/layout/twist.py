"""Twist of a ruled strip, Lemma 5.1: σ = ⟨n_r, R_uv⟩ over R(u, s) = (1 - s) C1(u) + s C2(u).

With D = C2 - C1, R_u = (1 - s) C1' + s C2', R_s = D and R_us = C2' - C1', the numerator
det(R_u, R_s, R_us) = det(C1', D, C2') does not depend on s (expand it: the s terms are
determinants with a repeated column), so

    σ(u, s) = det(C1'(u), D(u), C2'(u)) / ‖a(u) + s (b(u) - a(u))‖,  a = C1' × D, b = C2' × D.

σ ≡ 0 (the numerator spline vanishes) is exactly developability. The maximum of |σ| is
the square root of the global maximum of the rational scalar surface σ² in (u, s), found
by ``core.solve.extrema`` (subdivision on the convex hull: a guaranteed upper end).
"""
import math

import numpy as np

from ..algebra import add, cross, derivative, divide, dot, multiply, subtract
from ..solve import extrema
from ..spline import Spline, basis
from .pole import cancel_pole_factors

# A numerator whose coefficients are this small relative to |C1'| |D| |C2'| is zero:
# the strip is developable up to rounding.
DEVELOPABLE_RTOL = 1e-10
# max σ² is enclosed to this fraction of its largest coefficient (an upper bound).
TWIST_RTOL = 1e-4
# Halvings of every span tried before a ruling normal is taken to vanish (2^6 spans).
MAX_HALVINGS = 6


def _lift(curve, axis_knots):
    """A univariate spline in u as a bivariate one, constant (order 1) along s."""
    return Spline.trusted([curve.knots[0], axis_knots], curve.coefs[:, None, :], curve.rational)


def _scale(curve):
    """Largest Cartesian control point norm (a bound on the curve's values)."""
    coefs = curve.coefs
    if curve.rational:
        coefs = coefs[..., :-1] / coefs[..., -1:]
    return float(np.max(np.linalg.norm(coefs, axis=-1)))


def twist_numerator(rail1, rail2):
    """det(C1', C2 - C1, C2') as an exact scalar spline in u (Lemma 5.1's numerator)."""
    d1, d2 = derivative(rail1), derivative(rail2)
    gap = subtract(rail2, rail1)
    return d1, d2, gap, dot(cross(d1, gap), d2)


def _vanishes(d1, d2, gap, numerator):
    speed = max(_scale(d1), _scale(d2))
    return _scale(numerator) <= DEVELOPABLE_RTOL * speed * speed * _scale(gap)


def isoparametric_developable(rail1, rail2):
    """True when the ruled strip between the rails with the isoparametric rulings is
    developable: σ's numerator det(C1', C2 - C1, C2') vanishes to rounding (its
    coefficients, relative to |C1'| |D| |C2'|)."""
    return _vanishes(*twist_numerator(rail1, rail2))


def ruled_twist(rail1, rail2):
    """max |σ| over the ruled strip between the rails (3-D curves over one u domain):
    0.0 when the strip is developable (to rounding), ``inf`` where the ruling normal
    vanishes while σ's numerator does not (a singular strip)."""
    d1, d2, gap, numerator = twist_numerator(rail1, rail2)
    if _vanishes(d1, d2, gap, numerator):
        return 0.0
    u_lo, u_hi = rail1.domain[0]
    s_knots = np.array([0.0, 0.0, 1.0, 1.0])
    a, b = cross(d1, gap), cross(d2, gap)
    s = Spline.trusted([np.array([u_lo, u_hi]), s_knots], np.array([[[0.0], [1.0]]]))
    a2, b2 = _lift(a, np.array([0.0, 1.0])), _lift(b, np.array([0.0, 1.0]))
    ruling_normal = add(a2, multiply(s, subtract(b2, a2)))
    normsq = dot(ruling_normal, ruling_normal)
    num2 = _lift(numerator, np.array([0.0, 1.0]))
    # rails meeting at an end (a pole): σ's limit there, the common factor cancelled
    parts = cancel_pole_factors(divide(multiply(num2, num2), normsq))
    parts = None if parts is None else [_positive_denominator(p) for p in parts]
    if parts is None or any(p is None for p in parts):
        return math.inf  # the ruling normal vanishes somewhere: σ is unbounded there
    return max(_max_value(p) for p in parts)


def _max_value(sigma2):
    """sqrt of the guaranteed upper end of max σ², within TWIST_RTOL of the attained."""
    coefs = sigma2.coefs[..., 0] / sigma2.coefs[..., -1]
    tol = TWIST_RTOL * max(float(np.abs(coefs).max()), 1e-300)
    return math.sqrt(max(float(extrema(sigma2, tol=tol).hi), 0.0))


def _positive_denominator(quotient):
    """``quotient`` (a rational scalar spline whose denominator ‖n_r‖² is a sum of
    squares) refined by halving every span until all its weights are positive, or None.
    A positive function's Bernstein coefficients converge to its values under refinement
    (O(h²)), so a ruling normal that never vanishes passes after a few rounds; one that
    vanishes somewhere (a singular strip) never does."""
    for _ in range(MAX_HALVINGS + 1):
        weights = quotient.coefs[..., -1]
        if np.all(weights > 0):
            return quotient
        for axis in range(quotient.nvar):
            breaks = basis.breakpoints(quotient.knots[axis], quotient.orders[axis])
            quotient = quotient.insert_knots(axis, 0.5 * (breaks[:-1] + breaks[1:]))
    return None
