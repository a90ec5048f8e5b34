"""Fundamental forms of a NURBS surface as exact polynomial splines (thesis 4.1, 5.7, 6.5).

A rational surface F = P / w (P the homogeneous numerator, 3 components; w the weight
spline, both polynomial) is never differentiated by the quotient rule here. Every
quantity is written as a *polynomial* spline over a known power of w, which keeps the
degrees far below what naive rational algebra produces (n̂ would carry w⁴ instead of w³,
K w¹⁶ instead of none) and lets a rational property surface keep its numerator and
denominator separately:

    F_u  = A_u / w²              A_u = w P_u - w_u P                       (first partials)
    n̂   = F_u × F_v = N / w³    N   = w P_u×P_v + w_v P×P_u - w_u P×P_v  (eq. 4.1)
    ‖n̂‖² = nn / w⁶              nn  = N·N   (= |G|, Lagrange's identity)
    g_ij = gij / w⁴              g11 = A_u·A_u, g12 = A_u·A_v, g22 = A_v·A_v  (eq. 4.3)
    l̂_ij = ⟨n̂, F_ij⟩ = D_ij / w⁴ D_ij = N·P_ij - w_ij T,  T = P·(P_u×P_v)   (eq. 4.5)
    F_uv = C / w³                C   = w² P_uv - w w_uv P - w_u A_v - w_v A_u  (eq. 6.12)

(the tangent terms of F_ij drop out of ⟨n̂, F_ij⟩, and N·P = w T). For a polynomial
surface w ≡ 1 and every formula reduces to the thesis' own: N = n̂, D_ij = l̂_ij, C = S_uv.

From these (all polynomial, w > 0 required):

    |L̂|-numerator  Lh = D11 D22 - D12²          |L| = Lh / (w² nn)          (eq. 4.10)
    K  = Kn / nn²,        Kn = w⁴ Lh                                          (eq. 4.8)
    H  = a / (2 nn^(3/2)), a = w B, B = g11 D22 + g22 D11 - 2 g12 D12        (eq. 4.9)
    ψ  = (2H)²            = a² / nn³                                          (eq. 4.11)
    φ  = (κ1 - κ2)²       = (a² - 4 nn Kn) / nn³                              (eq. 4.12)
    ξ  = κ1² + κ2²        = (a² - 2 nn Kn) / nn³                              (eq. 4.14)

Signs: κ_n = II/I with the unit normal n̂/‖n̂‖, n̂ = S_u × S_v, so a surface bending
towards n̂ has positive curvature (a sphere with outward n̂ has K = 1/r², H = -1/r).

Every spline is built lazily on first use and cached, so a property only pays for the
pieces it needs and all properties of one surface share them. Shapes follow
``core.spline``: scalar splines have coefs (n_u, n_v, 1), vector ones (n_u, n_v, 3).
"""
from functools import cached_property

import numpy as np

from ..spline import Spline


class SurfaceForms:
    """The polynomial building blocks above for one surface (a 2-variate, 3-D Spline,
    polynomial or rational with positive weights)."""

    def __init__(self, surface):
        if not isinstance(surface, Spline):
            raise TypeError(f"expected a core.Spline surface, got {type(surface).__name__}")
        if surface.nvar != 2 or surface.dim != 3:
            raise ValueError(f"property surfaces need a 2-parameter surface in 3-D, got "
                             f"nvar={surface.nvar} dim={surface.dim}")
        if surface.rational and not np.all(surface.weights > 0):
            raise ValueError("rational surface with non-positive weights: the property "
                             "surfaces assume w > 0 (the weight sign enters the normal)")
        self.surface = surface
        self.rational = surface.rational
        self.P = surface.numerator()  # polynomial, 3 components
        self.w = surface.denominator() if surface.rational else None

    # --------------------------------------------------------------- derivatives
    @cached_property
    def P_u(self):
        return self.P.derivative(0)

    @cached_property
    def P_v(self):
        return self.P.derivative(1)

    @cached_property
    def P_uu(self):
        return self.P_u.derivative(0)

    @cached_property
    def P_uv(self):
        return self.P_u.derivative(1)

    @cached_property
    def P_vv(self):
        return self.P_v.derivative(1)

    @cached_property
    def w_u(self):
        return self.w.derivative(0)

    @cached_property
    def w_v(self):
        return self.w.derivative(1)

    @cached_property
    def w_uu(self):
        return self.w_u.derivative(0)

    @cached_property
    def w_uv(self):
        return self.w_u.derivative(1)

    @cached_property
    def w_vv(self):
        return self.w_v.derivative(1)

    def w_power(self, k):
        """w**k as a polynomial spline (None for a polynomial surface or k = 0)."""
        if self.w is None or k == 0:
            return None
        cache = self.__dict__.setdefault("_w_powers", {1: self.w})
        if k not in cache:
            half = self.w_power(k // 2)
            out = half * half
            if k % 2:
                out = out * self.w
            cache[k] = out
        return cache[k]

    def times_w(self, spline, k):
        """spline · w**k (the spline itself when polynomial)."""
        wk = self.w_power(k)
        return spline if wk is None else wk * spline

    # --------------------------------------------------------------- first order
    @cached_property
    def PuxPv(self):
        return self.P_u.cross(self.P_v)

    @cached_property
    def N(self):
        """Numerator of the unnormalised normal: n̂ = S_u × S_v = N / w³ (eq. 4.1)."""
        if not self.rational:
            return self.PuxPv
        P = self.P
        return self.w * self.PuxPv + self.w_v * P.cross(self.P_u) - self.w_u * P.cross(self.P_v)

    @cached_property
    def nn(self):
        """‖N‖² = w⁶ ‖n̂‖² = w⁶ |G|."""
        return self.N.dot(self.N)

    @cached_property
    def A_u(self):
        """w² S_u."""
        if not self.rational:
            return self.P_u
        return self.w * self.P_u - self.w_u * self.P

    @cached_property
    def A_v(self):
        """w² S_v."""
        if not self.rational:
            return self.P_v
        return self.w * self.P_v - self.w_v * self.P

    @cached_property
    def g11(self):
        """w⁴ g11 = ‖A_u‖² (eq. 4.3)."""
        return self.A_u.dot(self.A_u)

    @cached_property
    def g12(self):
        return self.A_u.dot(self.A_v)

    @cached_property
    def g22(self):
        return self.A_v.dot(self.A_v)

    # --------------------------------------------------------------- second order
    @cached_property
    def T(self):
        """P · (P_u × P_v) (rational surfaces only)."""
        return self.P.dot(self.PuxPv)

    def _D(self, P_ij, w_ij):
        if not self.rational:
            return self.N.dot(P_ij)
        return self.N.dot(P_ij) - w_ij * self.T

    @cached_property
    def D11(self):
        """w⁴ l̂11, l̂11 = ⟨n̂, S_uu⟩ (eq. 4.5 with the unnormalised normal)."""
        return self._D(self.P_uu, self.w_uu if self.rational else None)

    @cached_property
    def D12(self):
        """w⁴ l̂12."""
        return self._D(self.P_uv, self.w_uv if self.rational else None)

    @cached_property
    def D22(self):
        """w⁴ l̂22."""
        return self._D(self.P_vv, self.w_vv if self.rational else None)

    @cached_property
    def Lh(self):
        """w⁸ (l̂11 l̂22 - l̂12²): the numerator of |L| (eq. 4.10), sign of the trichotomy."""
        return self.D11 * self.D22 - self.D12 * self.D12

    @cached_property
    def Kn(self):
        """Numerator of K = Kn / nn² (eq. 4.8)."""
        return self.times_w(self.Lh, 4)

    @cached_property
    def B(self):
        """w⁸ (g11 l̂22 + g22 l̂11 - 2 g12 l̂12) = g11 D22 + g22 D11 - 2 g12 D12 (eq. 4.9)."""
        return self.g11 * self.D22 + self.g22 * self.D11 - 2.0 * (self.g12 * self.D12)

    @cached_property
    def a(self):
        """Numerator of H = a / (2 nn^(3/2)) (eq. 4.9): a = w B."""
        return self.times_w(self.B, 1)

    @cached_property
    def C(self):
        """w³ S_uv (eq. 6.12)."""
        if not self.rational:
            return self.P_uv
        w = self.w
        return (self.w_power(2) * self.P_uv - (w * self.w_uv) * self.P
                - self.w_u * self.A_v - self.w_v * self.A_u)

    # --------------------------------------------------------------- scales
    @cached_property
    def size(self):
        """Diagonal of the control points' bounding box (the model's length scale)."""
        pts = self.surface.cartesian_coefs().reshape(-1, 3)
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))

    @cached_property
    def normsq_reference(self):
        """Largest ‖n̂‖² on a 33×33 grid of the domain (the reference of the undefined
        test: ‖n̂‖² below ``eps`` times this is undefined)."""
        (u0, u1), (v0, v1) = self.surface.domain
        us, vs = np.linspace(u0, u1, 33), np.linspace(v0, v1, 33)
        nn = self.nn.grid(us, vs)[..., 0]
        if self.rational:
            nn = nn / self.w.grid(us, vs)[..., 0] ** 6
        return float(nn.max())

    @cached_property
    def degenerate(self):
        """Why the normal n̂ = S_u × S_v vanishes identically, or None (eq. 4.1): on the
        33×33 grid of ``normsq_reference``, max ‖n̂‖² is at most DEGENERATE_SIN2 times
        max ‖S_u‖² · max ‖S_v‖² (the normal's direction is rounding noise: all control
        points equal, a collinear net, duplicated rows), or a scale under- or overflows.
        Every property built on the normal is then undefined on the whole surface."""
        if self.size == 0.0:
            return "all control points coincide"
        (u0, u1), (v0, v1) = self.surface.domain
        us, vs = np.linspace(u0, u1, 33), np.linspace(v0, v1, 33)
        with np.errstate(all="ignore"):
            su = np.einsum("...k,...k->...", *(2 * [self.A_u.grid(us, vs)]))
            sv = np.einsum("...k,...k->...", *(2 * [self.A_v.grid(us, vs)]))
            if self.rational:
                w4 = self.w.grid(us, vs)[..., 0] ** 4
                su, sv = su / w4, sv / w4
            tangents = float(su.max()) * float(sv.max())
            normal = self.normsq_reference
        if not (np.isfinite(tangents) and np.isfinite(normal)):
            return "its coordinates overflow in the fundamental forms (scale it down)"
        if not normal > DEGENERATE_SIN2 * tangents:
            if tangents == 0.0 and min(float(su.max()), float(sv.max())) > 0.0:
                return "its scale underflows in the fundamental forms (scale it up)"
            return ("the surface normal S_u x S_v vanishes identically (a collinear net "
                    "or duplicated rows of control points)")
        return None


# the normal's direction is noise when sin² of the angle between S_u and S_v stays below
# this everywhere (float32 control points round at ~1e-7, sin² ~1e-14)
DEGENERATE_SIN2 = 1e-12


def fundamental_forms(surface):
    """The :class:`SurfaceForms` of a surface (passes a SurfaceForms through)."""
    if isinstance(surface, SurfaceForms):
        return surface
    return SurfaceForms(surface)
