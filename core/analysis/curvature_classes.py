"""The trichotomy as trimmed regions (thesis 4.2.1, eq. 4.10): the zero set of the |L|
numerator Lh cuts the parameter domain into regions of one class each (the per-point
classes are the TRICHOTOMY property of :mod:`core.analysis.properties`).

Classes: 1 convex (K > 0, l̂11 < 0: both principal curvatures negative, the thesis'
convention), 2 concave (K > 0, l̂11 > 0), 3 saddle (K < 0), 0 flat.
"""
from dataclasses import dataclass

import numpy as np

from ..solve import sign_regions
from .forms import fundamental_forms

TRICHOTOMY_CLASSES = {0: "flat", 1: "convex", 2: "concave", 3: "saddle"}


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
    f = fundamental_forms(surface)
    regs = sign_regions(f.Lh, 0.0, tol, geometry=f.surface if areas else None)
    return [TrichotomyRegion(cls, TRICHOTOMY_CLASSES[cls], r)
            for r, cls in zip(regs, (region_class(f, r.sign, r.point) for r in regs))]


def region_class(forms, sign, point):
    """Trichotomy class (0 flat, 1 convex, 2 concave, 3 saddle) of a sign region of the
    |L̂| numerator Lh with sign ``sign`` and interior (u, v) ``point`` (thesis 4.2.1):
    Lh < 0 saddle; Lh > 0 convex or concave by the sign of l̂11 at the point (l̂11 has one
    sign in the region, as l̂11 l̂22 > l̂12² >= 0); Lh ≡ 0 flat."""
    if sign == 0:
        return 0
    if sign < 0:
        return 3
    d11 = forms.D11(np.array([point[0]]), np.array([point[1]]))[0, 0]
    return 1 if d11 < 0 else 2
