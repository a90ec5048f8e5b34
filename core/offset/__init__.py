"""Offsets with guaranteed error bounds (thesis ch. 3): Alg. 3.1 refinement and Alg. 3.2
perturbation (``offset``), trimmed curve offsets and surface offset self-intersections
(3.4), variable distances (3.3).

Public face: the names below. Modules: ``approximation`` (the algorithm), ``geometry``
(working coordinates, normals), ``pieces`` (one knot configuration in Bézier form),
``error`` (the bound of eq. 3.6-3.8), ``trim`` (3.4), ``distance`` (ramps). Depends on
``core.spline``, ``core.algebra`` and ``core.solve``.
"""
from .approximation import OffsetError, offset
from .distance import distance_function
from .trim import (OffsetSelfIntersection, offset_self_intersection, point_curve_distance,
                   trimmed_offset)

__all__ = ["offset", "OffsetError", "trimmed_offset", "offset_self_intersection",
           "OffsetSelfIntersection", "point_curve_distance", "distance_function"]
