"""Paper craft (thesis 5.3): a surface as piecewise ruled strips within a proven
tolerance, unrolled flat, tabbed, packed onto pages and written as SVG or PDF.

One module per concept: ``ruled`` (Alg. 5.2, eq. 5.5, 5.7), ``twist`` (Lemma 5.1),
``shapes`` (the sphere of Fig. 5.11).
"""
from .ruled import RuledStrip, c1_breaks, fit_strip, ruled_approximation
from .shapes import sphere
from .twist import ruled_twist

__all__ = ["RuledStrip", "c1_breaks", "fit_strip", "ruled_approximation", "sphere",
           "ruled_twist"]
