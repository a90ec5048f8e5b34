"""Freeform's spline core: pure numpy, never imports bpy.

Public names are re-exported here; see each module for the thesis section it implements.
"""
from .spline import Spline
from . import basis
from .properties import PROPERTIES, PropertySurface, TrueRange, build_property, developable
from .algebra import compose, normal, rational
from .offset import OffsetError, offset, offset_self_intersection, trimmed_offset
from .solve import (Contours, Extrema, Intersections, Region, Regions, Zeros, bounds,  # last:
                    contours, extrema, intersect, plane_contours,  # these names shadow
                    self_intersections, sign_regions, zeros)  # their submodules
