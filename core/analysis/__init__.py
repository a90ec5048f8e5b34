"""Surface analysis (thesis ch. 4, 5.3.2, 6.3-6.5): fundamental forms, the property
registry and property surfaces with guaranteed ranges, the curvature classes
(trichotomy regions), zero-set functions and the sampling of an analysis.

Public face: the names below, and the modules ``sampling`` (analysis options, parameter
grids, sampled values) and ``zero_sets`` (zero-set functions, their contours and
regions). Modules: ``forms`` (fundamental forms over powers of w), ``properties``
(builders and the ``PROPERTIES`` registry), ``surface`` (``PropertySurface``), ``ranges``
(guaranteed range engine), ``curvature_classes`` (trichotomy regions). Depends on
``core.spline``, ``core.algebra`` and ``core.solve``.
"""
from . import sampling, zero_sets
from .forms import SurfaceForms, fundamental_forms
from .curvature_classes import region_class
from .properties import (DEFAULT_FLAT_TOL, PROPERTIES, TRICHOTOMY_CLASSES, Developability,
                         PropertySpec, PropertySurface, TrichotomyRegion, TrueRange, build,
                         build_property, curvature_bound, developability, developable,
                         gaussian_curvature, max_curvature, mean_curvature, min_radius,
                         normal_curvature_u, normal_curvature_v, phi, psi, speed, steepness,
                         trichotomy, trichotomy_regions, twist, twist_normal, twist_tangent)
from .ranges import part_bounds
from .surface import DEFAULT_EPS

__all__ = [
    "PROPERTIES", "PropertySpec", "PropertySurface", "TrueRange", "Developability",
    "SurfaceForms", "fundamental_forms", "build", "build_property", "developability",
    "developable", "trichotomy", "trichotomy_regions", "TrichotomyRegion",
    "gaussian_curvature", "mean_curvature", "max_curvature", "min_radius",
    "curvature_bound", "psi", "phi", "normal_curvature_u", "normal_curvature_v",
    "steepness", "speed", "twist", "twist_normal", "twist_tangent", "TRICHOTOMY_CLASSES",
    "DEFAULT_FLAT_TOL", "DEFAULT_EPS", "region_class", "part_bounds", "sampling", "zero_sets",
]
