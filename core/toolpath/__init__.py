"""Milling toolpaths from exact surfaces (thesis 5.2): adaptive isocurves with a proven
spacing (Alg. 5.1), scallop-height spacing, ball-end finishing on the offset, links,
roughing, G-code and a height-map simulation. One module per concept."""
from .isocurves import AdaptiveIsocurves, SubIsocurve, adaptive_isocurves, uniform_isocurves

__all__ = ["AdaptiveIsocurves", "SubIsocurve", "adaptive_isocurves", "uniform_isocurves"]
