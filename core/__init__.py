"""Freeform's spline core: pure numpy, never imports bpy.

Public names are re-exported here; see each module for the thesis section it implements.
"""
from .spline import Spline
from . import basis
