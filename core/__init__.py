"""Freeform's spline core: pure numpy, never imports bpy.

Subpackages, one concept each, in dependency order (a package imports only packages
above it; see core/README.md):

    spline    basis, Bernstein kernels (bezier), the Spline type
    algebra   exact symbolic operators (derivative, products, composition, normals)
    solve     subdivision solvers: enclosures, zeros, contours, sign regions, intersections
    analysis  fundamental forms, property registry and surfaces, ranges, zero sets, sampling
    offset    offsets with guaranteed error bounds, trimming, distances

Single-module concepts: ``planar`` (manifold3d's 2-D API), ``colormap`` (colour ramps,
legends), ``samples`` (bundled test geometry).

Convenience names are re-exported here. No name re-exported here is also a submodule's
name (``core.offset`` is the package; the function is ``core.offset.offset``).
"""
from .spline import Spline, basis, bezier
from .algebra import compose, normal, rational
from .solve import (Contours, Extrema, Intersections, Region, Regions, Zeros, bounds,
                    contours, extrema, intersect, plane_contours, self_intersections,
                    sign_regions, zeros)
from .analysis import PROPERTIES, PropertySurface, TrueRange, build_property, developable
from .offset import OffsetError, offset_self_intersection, trimmed_offset
