"""Paper craft (thesis 5.3): a surface as piecewise ruled strips within a proven
tolerance, unrolled flat, tabbed, packed onto pages and written as SVG or PDF.

One module per concept: ``ruled`` (Alg. 5.2, eq. 5.5, 5.7), ``twist`` (Lemma 5.1),
``rulings`` (developable ruling correspondences, the zero set of det(C1', C2', C2 - C1)),
``pole`` (a pole strip's twist as its limit), ``refine`` (identical rail refinement
within a chord bound), ``unrolling`` (Fig. 5.12), ``seams`` (matched in 3-D, across
patches) and ``tabs`` (Fig. 5.14), ``folds`` (mountain and valley fold lines), ``pack``
(pages, shapes not boxes), ``paper`` (the pipeline), ``drawing`` / ``svg`` / ``pdf``
(true-scale writers, cubic Bézier paths), ``shapes`` (the sphere of Fig. 5.11).
"""
from .paper import Page, PaperLayout, paper_layout, paper_layout_steps
from .pdf import pdf_bytes, write_pdf
from .ruled import (RuledStrip, c1_breaks, fit_strip, ruled_approximation,
                    ruled_approximations)
from .rulings import Rulings, developable_rulings
from .shapes import sphere
from .svg import svg_text, write_svg
from .twist import ruled_twist
from .unrolling import FlatPiece, unroll

__all__ = ["Page", "PaperLayout", "paper_layout", "paper_layout_steps", "pdf_bytes", "write_pdf", "RuledStrip",
           "c1_breaks", "fit_strip", "ruled_approximation", "ruled_approximations", "sphere",
           "svg_text", "write_svg", "ruled_twist", "FlatPiece", "unroll", "Rulings",
           "developable_rulings"]
