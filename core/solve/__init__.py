"""Numeric solvers on exact spline representations (thesis section 2.2): one entry point.

Everything here works on Bezier coefficients by subdivision pruned with the convex-hull
property (Algorithms 2.1, 2.2), then polishes by Newton inside isolating pieces:

- ``zeros`` (``roots``): roots of scalar curves, tangential roots, flat intervals;
  ``row_zeros``: the same for a batch of Bernstein rows with an owner index, as flat
  arrays (``RowZeros``);
- ``contours``, ``plane_contours`` (``contour``, with ``contour_cells``,
  ``contour_trace``, ``contour_strips``, ``contour_critical``): level sets of scalar surfaces with
  the right topology at saddles, small loops, flat regions; plane sections (eq. 2.15);
- ``sign_regions`` (``regions``): the domain split into regions above and below a
  level, with areas in (u, v) and on a surface;
- ``bounds``, ``extrema`` (``enclosure``): guaranteed range enclosures and the global
  extrema of scalar splines (Alg. 3.1's error bound);
- ``BoxBatch``, ``branch_and_bound`` (``boxes``): the branch-and-bound engine over Bézier
  boxes that ``bounds``, the property ranges and the offset error bound share;
- ``intersect``, ``self_intersections`` (``intersection``): planar curve intersections,
  tangential ones included, and self-intersections (3.4).

Public face: the functions and result types below. Depends on ``core.spline`` only (the
Bernstein kernels are ``core.spline.bezier``'s).
"""
from .boxes import BoxBatch, branch_and_bound
from .sequence import SequenceResult
from .enclosure import Extrema, bounds, extrema
from .contour import Contours, contours, plane_contours
from .intersection import Intersections, intersect, self_intersections
from .regions import Region, Regions, sign_regions
from .roots import RowZeros, Zeros, row_zeros, zeros

__all__ = ["BoxBatch", "branch_and_bound", "SequenceResult", "Extrema", "bounds", "extrema", "Contours", "contours", "plane_contours",
           "Intersections", "intersect", "self_intersections", "Region", "Regions",
           "sign_regions", "RowZeros", "Zeros", "row_zeros", "zeros"]
