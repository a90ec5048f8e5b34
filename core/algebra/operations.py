"""Symbolic spline algebra: derivatives, sums, products, composition (thesis 2.1, 6.2).

Every operator returns an exact ``Spline`` (polynomial or rational) of the result, so the
operators compose freely (the closure of 2.1). Shape conventions are those of
``core.spline``: coefficients ``(n_0[, n_1], D)``, homogeneous with the weight last when
rational. Bezier piece batches follow ``core.spline.bezier``: ``(N, k_0[, k_1], C)``.

The modules of ``core.algebra``: ``checks`` (operand validation, results), ``plans`` (knot
structure, linear maps per axis, cached knot plans), ``products`` (Bernstein products and
the minimal knot vector, 2.1.3, with the measurements behind the choice of method),
``composition`` (composition, 6.2); this module holds the operators.

Rational results are kept in homogeneous form throughout: products multiply homogeneous
numerators and weights (one bilinear form over all columns, ``bezier.product``), sums use
the common denominator of eq. 2.11 (or add numerators when the weights are the same),
division and ``rational`` build quotients of polynomial splines, the derivative of a
rational spline is its quotient rule (X'w - Xw') / w^2.

Bad input raises ``ValueError`` saying what does not match: parameter counts, domains
(equal up to 1e-12 of their width; knot values that close are merged), dimensions,
zero weights of a rational operand, axes, orders (the constructor), curves leaving the
outer domain. Knot plans (maps per axis) are cached by knot vector, 256 of each kind.
"""
import numpy as np

from ..spline import Spline
from ..spline import bezier as _bez
from . import composition_plans as _compose_plans
from . import plans as _plans
from . import products as _products
from .checks import (_as_constant, _check_axis, _check_pair, _check_weights, _is_constant,
                     _make, _require_spline)
from .composition import compose
from .plans import _common_axis, _elevation_axis, _kb, _product_axis
from .products import _bilinear, _homogeneous, _product, _sum_form

__all__ = ["derivative", "elevate", "add", "subtract", "scale", "multiply", "dot",
           "cross", "component", "divide", "rational", "compose", "normal",
           "product_knots", "clear_caches"]


# ------------------------------------------------------------- derivative
def derivative(s, axis=0):
    """Partial derivative along ``axis`` as an exact spline.

    Polynomial: eq. 2.4/2.5, ``Q_i = p (P_{i+1} - P_i) / (t_{i+p+1} - t_{i+1})`` on the
    knot vector without its first and last knot (order p). Rational: the quotient rule
    (X'w - Xw') / w^2 as a rational spline (numerator raised one degree to the order of
    w^2), exact. Order-1 splines differentiate to zero (same knots)."""
    _require_spline(s, "derivative")
    _check_axis(s, axis, "derivative")
    _check_weights(s, "derivative")
    order = s.orders[axis]
    if order == 1:
        return _make(s.knots, np.zeros(s.shape + (s.dim,)))
    if s.rational:
        return _rational_derivative(s, axis)
    return _poly_derivative(s.knots, s.coefs, order, axis)


def _poly_derivative(knots, coefs, order, axis):
    k = knots[axis]
    n = coefs.shape[axis]
    P = np.moveaxis(coefs, axis, 0)
    denom = k[order:order + n - 1] - k[1:n]
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(denom > 0, (order - 1) / np.where(denom > 0, denom, 1.0), 0.0)
    Q = (P[1:] - P[:-1]) * factor.reshape((-1,) + (1,) * (P.ndim - 1))
    new_knots = list(knots)
    new_knots[axis] = k[1:-1]
    return _make(new_knots, np.moveaxis(Q, 0, axis))


def _rational_derivative(s, axis):
    d = s.dim
    H = s.coefs  # (X, w)
    Hd = _poly_derivative(s.knots, H, s.orders[axis], axis)  # (X', w')
    # numerator X'_e w - w' X_e : bilinear in (Hd, H)
    F = np.zeros((d + 1, d + 1, d))
    for e in range(d):
        F[e, d, e] = 1.0
        F[d, e, e] = -1.0
    num = _bilinear(Hd.coefs, Hd, H, s, F, False, True)
    w = _make(s.knots, H[..., -1:])
    den = _bilinear(w.coefs, w, w.coefs, w, None, False, True)
    return rational(num, den)


# ------------------------------------------------------------- elevation
def elevate(s, axis=0, times=1):
    """Degree elevation of a B-spline along ``axis`` by ``times`` (eq. 2.9 on every Bezier
    piece, back to B-spline form with every interior knot multiplicity + times, so the
    continuity is unchanged); the geometry is unchanged. Unclamped knot vectors come back
    clamped to the domain."""
    _require_spline(s, "elevate")
    _check_axis(s, axis, "elevate")
    if not isinstance(times, (int, np.integer)) or times < 0:
        raise ValueError(f"elevate: times must be a non-negative integer, got {times!r}")
    if times == 0:
        return s
    m, knots = _elevation_axis(_kb(s.knots[axis]), s.orders[axis], int(times))
    new_knots = list(s.knots)
    new_knots[axis] = knots
    return _make(new_knots, m.apply(s.coefs, axis), s.rational)


def _to_common(s, t):
    """Coefficient arrays of s and t on one order and knot vector per axis."""
    sc, tc = s.coefs, t.coefs
    knots = []
    for axis in range(s.nvar):
        ks, kt = s.knots[axis], t.knots[axis]
        if s.orders[axis] == t.orders[axis] and ks.shape == kt.shape and np.array_equal(ks, kt):
            knots.append(ks)
            continue
        k, ms, mt = _common_axis(_kb(ks), s.orders[axis], _kb(kt), t.orders[axis])
        sc, tc = ms.apply(sc, axis), mt.apply(tc, axis)
        knots.append(k)
    return knots, sc, tc


# ------------------------------------------------------------- sums
def add(s, t):
    """s + t for splines over the same domain (2.1.2: common order by elevation, common
    knots by refinement, then the coefficients add; rational: eq. 2.11 over a common
    denominator, or the numerators alone when the weights are the same), or s + constant
    (added to every coefficient, eq. 2.10; times the weights when rational)."""
    if isinstance(s, Spline) and _is_constant(t):
        return _add_constant(s, t)
    if isinstance(t, Spline) and _is_constant(s):
        return _add_constant(t, s)
    return _add(s, t, 1.0, "add")


def subtract(s, t):
    """s - t (see ``add``)."""
    if isinstance(s, Spline) and _is_constant(t):
        return _add_constant(s, -_as_constant(t, "subtract"))
    return _add(s, t, -1.0, "subtract")


def _add_constant(s, c):
    c = _as_constant(c, "add")
    _check_weights(s, "add")
    if c.ndim == 1 and c.shape[0] not in (1, s.dim):
        raise ValueError(f"add: a constant of {c.shape[0]} components does not fit a "
                         f"{s.dim}-D spline")
    if s.rational:
        coefs = s.coefs.copy()
        coefs[..., :-1] += c * s.coefs[..., -1:]
        return _make(s.knots, coefs, True)
    return _make(s.knots, s.coefs + c, False)


def _add(s, t, sign, what):
    _check_pair(s, t, what)
    if s.dim != t.dim:
        raise ValueError(f"{what}: dimensions do not match: {s.dim} vs {t.dim}")
    if s.rational or t.rational:
        if s.rational and t.rational and _same_weights(s, t):
            knots = s.knots
            coefs = s.coefs.copy()
            coefs[..., :-1] += sign * t.coefs[..., :-1]
            return _make(knots, coefs, True)
        return _bilinear(_homogeneous(s), s, _homogeneous(t), t, _sum_form(s.dim, sign),
                         True, True)
    knots, sc, tc = _to_common(s, t)
    return _make(knots, sc + sign * tc, False)


def _same_weights(s, t):
    if s.orders != t.orders:
        return False
    for ks, kt in zip(s.knots, t.knots):
        if ks.shape != kt.shape or not np.array_equal(ks, kt):
            return False
    return np.array_equal(s.coefs[..., -1], t.coefs[..., -1])


def scale(s, c):
    """c * s for a constant c: a scalar, a vector of s's dimension (componentwise), or a
    vector times a scalar spline (giving a vector spline)."""
    _require_spline(s, "scale")
    c = _as_constant(c, "scale")
    if c.ndim == 1 and c.shape[0] not in (1, s.dim) and s.dim != 1:
        raise ValueError(f"scale: a constant of {c.shape[0]} components does not fit a "
                         f"{s.dim}-D spline")
    if s.rational:
        num = s.coefs[..., :-1] * c
        return _make(s.knots, np.concatenate([num, s.coefs[..., -1:]], axis=-1), True)
    return _make(s.knots, s.coefs * c, False)


# ------------------------------------------------------------- products
def multiply(s, t, minimal=True):
    """s * t: scalar*scalar, scalar*vector, vector*scalar splines (exact B-spline product
    with the minimal knot vector of 2.1.3), or a spline times a constant. Rational
    factors multiply homogeneous numerators and weights. ``minimal=False`` returns the
    Bezier-form (C0) result instead of the minimal knot vector."""
    if _is_constant(t):
        return scale(s, t)
    if _is_constant(s):
        return scale(t, s)
    _require_spline(s, "multiply")
    _require_spline(t, "multiply")
    if s.dim != 1 and t.dim != 1:
        raise ValueError(f"multiply: a {s.dim}-D by a {t.dim}-D spline; one factor must "
                         "be scalar (use dot or cross for vectors)")
    return _product(s, t, "mul", minimal, "multiply")


def dot(s, t, minimal=True):
    """Inner product <s, t> as a scalar spline (exact, minimal knots)."""
    _require_spline(s, "dot")
    _require_spline(t, "dot")
    if s.dim != t.dim:
        raise ValueError(f"dot: dimensions do not match: {s.dim} vs {t.dim}")
    return _product(s, t, "dot", minimal, "dot")


def cross(s, t, minimal=True):
    """Cross product s x t of 3-D splines (a 3-D spline) or of 2-D splines (the scalar
    z component)."""
    _require_spline(s, "cross")
    _require_spline(t, "cross")
    if s.dim != t.dim or s.dim not in (2, 3):
        raise ValueError(f"cross: needs two 3-D (or two 2-D) splines, got {s.dim}-D and "
                         f"{t.dim}-D")
    return _product(s, t, "cross", minimal, "cross")


def component(s, key):
    """Components ``s[i]`` or ``s[i:j]`` (the weight is kept when rational)."""
    _require_spline(s, "component")
    idx = range(s.dim)
    try:
        chosen = [idx[key]] if isinstance(key, (int, np.integer)) else list(idx[key])
    except (IndexError, TypeError) as exc:
        raise ValueError(f"component: index {key!r} does not fit a {s.dim}-D spline") from exc
    if not chosen:
        raise ValueError(f"component: index {key!r} selects no component of a {s.dim}-D spline")
    if s.rational:
        chosen.append(s.dim)
    return _make(s.knots, s.coefs[..., chosen], s.rational)


def divide(s, t, minimal=True):
    """s / t: t a non-zero constant, or a scalar spline (polynomial or rational), giving
    a rational spline (x / y is the rational x over y, 2.1)."""
    _require_spline(s, "divide")
    if _is_constant(t):
        c = _as_constant(t, "divide")
        if np.any(c == 0):
            raise ValueError("divide: division by zero")
        return scale(s, 1.0 / c)
    _check_pair(s, t, "divide")
    if t.dim != 1:
        raise ValueError(f"divide: the divisor must be a scalar spline, got {t.dim}-D")
    if not np.any(t.coefs[..., 0] != 0):
        raise ValueError("divide: the divisor is identically zero")
    if not s.rational and not t.rational:
        return rational(s, t)
    # (X / w) / (y / v) = (X v) / (w y): one bilinear product over homogeneous columns
    d = s.dim
    F = np.zeros((d + 1, 2, d + 1))
    for e in range(d):
        F[e, 1, e] = 1.0
    F[d, 0, d] = 1.0
    return _bilinear(_homogeneous(s), s, _homogeneous(t), t, F, True, minimal)


def rational(numerator, denominator):
    """Rational spline numerator / denominator from two polynomial splines over the same
    domain (the denominator scalar); orders and knots are unified as for a sum."""
    what = "rational"
    _check_pair(numerator, denominator, what)
    if numerator.rational or denominator.rational:
        raise ValueError("rational: numerator and denominator must be polynomial splines "
                         "(use divide for rational operands)")
    if denominator.dim != 1:
        raise ValueError(f"rational: the denominator must be scalar, got {denominator.dim}-D")
    if not np.any(denominator.coefs != 0):
        raise ValueError("rational: the denominator is identically zero")
    knots, nc, dc = _to_common(numerator, denominator)
    return _make(knots, np.concatenate([nc, dc], axis=-1), True)


# ------------------------------------------------------------- helpers
def normal(s, minimal=True):
    """Normal surface n^ = S_u x S_v (eq. 4.1), exact. For a rational S = X / w it is
    (X_u x V - w_u X x X_v) / w^3 with V = w X_v - w_v X (the common factor w of the
    quotient-rule numerators cancels), three degrees below the plain cross product."""
    _require_spline(s, "normal")
    if s.nvar != 2 or s.dim != 3:
        raise ValueError(f"normal: needs a 3-D surface, got {s.nvar} parameter(s), "
                         f"{s.dim}-D")
    _check_weights(s, "normal")
    if not s.rational:
        return cross(derivative(s, 0), derivative(s, 1), minimal)
    X = s.numerator()
    w = s.denominator()
    Xu, Xv = derivative(X, 0), derivative(X, 1)
    wu, wv = derivative(w, 0), derivative(w, 1)
    V = subtract(multiply(w, Xv, minimal), multiply(wv, X, minimal))
    N = subtract(cross(Xu, V, minimal), multiply(wu, cross(X, Xv, minimal), minimal))
    w3 = multiply(multiply(w, w, minimal), w, minimal)
    return rational(N, w3)


def product_knots(knots_s, order_s, knots_t, order_t, minimal=True):
    """Knot vector of the product of two splines along one axis (2.1.3: the minimal knot
    vector, the continuity of the factors kept; ``minimal=False``: Bezier form)."""
    return _product_axis(_kb(knots_s), order_s, _kb(knots_t), order_t, minimal)[1]


def clear_caches():
    """Drop every cached knot plan and matrix (for cold-start timings and tests)."""
    for module in (vars(_plans), vars(_products), vars(_compose_plans), vars(_bez)):
        for obj in list(module.values()):
            if hasattr(obj, "cache_clear") and obj is not _bez.binomials:
                obj.cache_clear()
