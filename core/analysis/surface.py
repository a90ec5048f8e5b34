"""The property surface: one property of one surface, its exact splines, its live grid
evaluation and its guaranteed range (thesis chapter 4, 5.3.2 eq. 5.7, 6.3-6.5; the
builders and the registry are in :mod:`core.analysis.properties`).

A :class:`PropertySurface` holds

- ``exact``: the exact property spline, a scalar :class:`core.Spline`, rational where the
  formula is a quotient (``exact.numerator()`` / ``exact.denominator()`` read separately).
  For the square-root properties (H, κ_n, speed, twist, ...) it is the exact *square*
  (``exact_is == "square"``; H², κ_u², Ŝ, ‖S_uv‖², ...) and ``sign`` is the polynomial
  spline whose sign the property has. Built on first use (elevation to a common basis
  is the expensive step of a build).
- ``components``: the few polynomial splines a live update evaluates (the factors of the
  exact numerator and denominator, at their own low degree: Lh rather than Kn = w⁴ Lh,
  eq. 4.10), one ``grid`` call each through cached basis matrices, combined pointwise.
  What is pointwise is stated per property: products of the evaluated factors (and of
  w), then a final division, square root, absolute value or arctangent; never a
  derivative.

Shapes: parameter samples ``us`` (n_u,), ``vs`` (n_v,); values and masks (n_u, n_v).

Undefined points: where ‖n̂‖² is below ``eps`` (default 1e-8) times its largest value on the
surface (:attr:`SurfaceForms.normsq_reference`), the normal and everything built on it is
undefined: poles and collapsed edges. ``evaluate_grid`` returns that mask (values there
are NaN, class -1 for the trichotomy); properties that do not use the normal (speed, total
twist) are defined everywhere. Ranges: :mod:`core.analysis.ranges`.

Degenerate surfaces (``SurfaceForms.degenerate``: the normal vanishes identically, e.g.
all control points equal or a collinear net): a property built on the normal has
``degenerate`` set to the reason; every point is undefined, ``true_range`` is undefined
(NaN, ``method == "undefined"``) and ``exact`` refuses with the reason.
"""
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..algebra import rational
from ..spline import basis as _basis
from .ranges import guaranteed_range, undefined_range

DEFAULT_EPS = 1e-8      # undefined where ‖n̂‖² < DEFAULT_EPS · max ‖n̂‖²


# ====================================================================== evaluation


class BasisCache:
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
        self.degenerate = forms.degenerate if needs_normal else None
        self._cache = BasisCache()
        self._ranges = {}

    def __repr__(self):
        return f"<PropertySurface {self.id} ({self.unit or 'no unit'}, {self.kind})>"

    # ------------------------------------------------------------ symbolic
    @cached_property
    def exact(self):
        """The exact property spline (rational where a quotient), or its exact square /
        bound, see ``exact_is``; ``exact.numerator()``, ``exact.denominator()``."""
        if self.degenerate:
            raise ValueError(f"{self.label}: undefined on a degenerate surface "
                             f"({self.degenerate})")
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
            if self.degenerate:
                undefined = np.ones(shape, dtype=bool)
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
        if self.degenerate:
            return undefined_range(self.forms.surface.domain)
        out = guaranteed_range(self._range, self.forms, self.needs_normal, self.eps,
                               self.unit, tol, exclude_size, budget)
        self._ranges[key] = out
        return out


# ====================================================================== symbolic helpers


def _quotient(num, den):
    """Exact rational scalar spline num / den of two polynomial scalar splines (common
    order and knots, ``core.algebra.rational``)."""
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
    """Registry entry of :data:`core.analysis.PROPERTIES`: everything a caller needs to
    show and write one property, so that no caller branches on a property's name.

    ``label``, ``unit`` ('1/m', '1/m²', 'm', 'degrees' or ''), ``equation`` (the thesis
    equations the builder implements); ``kind``, the colour map: 'diverging' (signed),
    'sequential' (magnitudes) or 'categorical' (classes); ``signed`` (kind ==
    'diverging'); ``range_label``, what the exact range encloses ('Exact', or '|L| exact'
    for the trichotomy, whose range is that of |L|); ``options``: the build options the
    property takes from an analysis (``"up"``: the steepness's up axis, so the property
    changes under a rotation); ``outputs``: its special outputs beside the coloured
    values: ``"trichotomy_regions"`` (parabolic lines and class regions, 4.2.1),
    ``"slope_bands"`` (contours at slope angles, eq. 6.5), ``"developability_verdict"``
    (4.2.1). ``build(surface, **options) -> PropertySurface``."""
    id: str
    label: str
    unit: str
    kind: str
    equation: str
    builder: object
    doc: str = ""
    options: tuple = ()
    outputs: tuple = ()
    range_label: str = "Exact"

    @property
    def signed(self):
        return self.kind == "diverging"

    @property
    def colormap(self):
        """The colour map kind (``core.colormap.KINDS``); the same as ``kind``."""
        return self.kind

    def build(self, surface, **options):
        return self.builder(surface, **options)

