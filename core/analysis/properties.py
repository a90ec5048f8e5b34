"""Property surfaces: exact curvature, steepness, speed and twist of NURBS surfaces
(thesis chapter 4, 5.3.2 eq. 5.7, 6.3-6.5): the property builders and the
:data:`PROPERTIES` registry.

Every property is built once, symbolically, from the polynomial pieces of
:mod:`core.analysis.forms` (F = P / w, n̂ = S_u × S_v = N / w³, ...) into a
:class:`PropertySurface` (:mod:`core.analysis.surface`: ``exact`` spline or its square,
``sign``, the ``components`` a live update evaluates, ``evaluate_grid``) whose
``true_range`` is a guaranteed enclosure (:mod:`core.analysis.ranges`); the trichotomy's
trimmed regions are in :mod:`core.analysis.curvature_classes`. Each builder's
docstring gives its formula, the thesis equation, what ``exact`` holds and what a live
update computes pointwise.

Shapes: parameter samples ``us`` (n_u,), ``vs`` (n_v,); values and masks (n_u, n_v).

Undefined points: where ‖n̂‖² is below ``eps`` (default 1e-8) times its largest value on the
surface (:attr:`SurfaceForms.normsq_reference`), the normal and everything built on it is
undefined: poles and collapsed edges. Near such points numerator and denominator vanish
together and the rounding of their coefficients dominates: the relative error of K, H,
κ_n grows like 1e-16 / (‖n̂‖² / max ‖n̂‖²) (measured at a sphere's poles), so the default
keeps every defined value to ~1e-8.

Conventions: κ_n = II / I with n = n̂ / ‖n̂‖ (positive when bending towards n̂), H = (κ1 +
κ2) / 2, trichotomy classes 1 convex (K > 0, l̂11 < 0: both principal curvatures
negative, the thesis' convention), 2 concave (K > 0, l̂11 > 0), 3 saddle (K < 0), 0 flat
(|K| · size² ≤ ``flat_tol``, size = diagonal of the control net's bounding box).
"""
from dataclasses import dataclass

import numpy as np

from ..spline import Spline
from .forms import SurfaceForms, fundamental_forms  # noqa: F401 (SurfaceForms in __all__)
from .ranges import (TrueRange, _abs_iv, _identity, _maxk_bounds, _maxk_point, _nonneg,
                     part_bounds,
                     _Range, _signed_sqrt_range, _sqrt_iv)
from .surface import (DEFAULT_EPS, PropertySpec, PropertySurface, _cache_exact, _over_w,
                      _quotient, _w_or_one)
from .curvature_classes import TRICHOTOMY_CLASSES, TrichotomyRegion, trichotomy_regions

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


# ====================================================================== builders


def _make(pid, forms, components, combine, exact, exact_is, rng, **kw):
    return PropertySurface(PROPERTIES[pid], forms, components, combine, exact, exact_is,
                           rng, **kw)


# ---------------------------------------------------------------- second order (ch. 4)


def _K_exact(f):
    """K = Kn / nn² (eq. 4.8 with 4.10), exact rational."""
    return _quotient(f.Kn, f.nn * f.nn)


def _psi_exact(f):
    """ψ = a² / nn³ (eq. 4.11), exact rational."""
    return _quotient(f.a * f.a, f.nn * f.nn * f.nn)


def _phi_exact(f):
    """φ = (a² - 4 nn Kn) / nn³ (eq. 4.12), exact rational."""
    return _quotient(f.a * f.a - 4.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


def _xi_exact(f):
    """ξ = (a² - 2 nn Kn) / nn³ (eq. 4.14), exact rational."""
    return _quotient(f.a * f.a - 2.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


def _maxk_group(f):
    """Numerators of ψ and φ over their shared denominator nn³ (eqs. 4.11, 4.12)."""
    return (f.a * f.a, f.a * f.a - 4.0 * (f.nn * f.Kn), f.nn * f.nn * f.nn)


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
    thresh = flat_tol / max(f.size, 1e-100) ** 2  # 1e-300 ** 2 underflows to 0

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


def _register(pid, label, unit, kind, equation, builder, **extra):
    PROPERTIES[pid] = PropertySpec(pid, label, unit, kind, equation, builder,
                                   (builder.__doc__ or "").strip(), **extra)


_register("TRICHOTOMY", "Trichotomy", "", "categorical", "4.10, 4.2.1", trichotomy,
          outputs=("trichotomy_regions",), range_label="|L| exact")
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
_register("STEEPNESS", "Steepness", "degrees", "sequential", "6.5", steepness,
          options=("up",), outputs=("slope_bands",))
_register("SPEED", "Speed bound", "m", "sequential", "6.11", speed)
_register("TWIST", "Twist ‖S_uv‖", "m", "sequential", "6.12", twist)
_register("TWIST_NORMAL", "Normal twist l12", "m", "diverging", "6.13", twist_normal)
_register("TWIST_TANGENT", "Tangent twist", "m", "sequential", "6.12-6.13", twist_tangent)
_register("DEVELOPABILITY", "Developability |K|", "1/m²", "sequential", "4.2.1, 4.8",
          developability, outputs=("developability_verdict",))


def build(prop_id, surface, **options):
    """Build property ``prop_id`` (a key of :data:`PROPERTIES`) of ``surface`` (a Spline,
    or a SurfaceForms to share the symbolic work between properties of one surface)."""
    try:
        spec = PROPERTIES[prop_id]
    except KeyError:
        raise KeyError(f"unknown property {prop_id!r}; known: {', '.join(PROPERTIES)}") from None
    return spec.build(surface, **options)


build_property = build  # the name core re-exports
