"""Level sets of scalar surfaces (Alg. 2.1, section 2.2.1) and plane sections (eq. 2.15).

The level set is the boundary of the open set {f > level}, computed on the numerator of
f - level (positive weights). Values at the level count as below it: that reading is the
level set of f - level - epsilon for an infinitesimal epsilon, which is generic, so the
topology is always well defined (a contour through a grid vertex or tangent to a cell edge
needs no special case). Coefficients within the rounding noise of the level (a few ulps
of max |f|) are set to it first, so "at the level up to rounding" reads the same
everywhere.

1. Subdivision (batched over all active patches): a patch is dropped when its coefficients
   are all > 0 or all <= 0; it is a *graph cell* when the coefficients of f_u (or f_v) are
   all >= 0 (or all <= 0) and not all zero: the Bernstein basis is positive inside the
   cell, so f is strictly monotone along every v- (u-) isoline there, each isoline meets
   the level once at most and the contour in the cell is a set of arcs u = g(v)
   (v = g(u)). A patch whose coefficients are all at the level is a *singular cell* (it
   sits at a critical point on the level: saddle, cusp, isolated point), as is one left
   when the depth or cell budget runs out (``Contours.depth_limited``). Pieces identically
   at the level (Fig. 4.3) are flat regions and take no part in the rest.
2. Crossings on cell edges: every edge between two cells is cut into *segments*, each the
   whole edge of the smaller cell (dyadic nesting), and each solved once, from that cell's
   coefficients, with the segment's end values taken from one evaluation per vertex. So the
   crossings that two neighbours see on their common boundary are the same points, and the
   count around every cell is even.
3. Pairing inside each cell: in a graph cell the crossings sorted along the graph's
   parameter pair up consecutively; in other cells they are joined through the cell's
   critical point, opposite ones paired. Arcs in graph cells are traced by solving along
   isolines and refined until the chord deviation is below ``tol``.
4. Across knot lines (Bezier piece boundaries) the function may jump (a biquadratic
   surface's |L| is discontinuous there): each knot line is treated as a thin strip where
   the two sides' values are blended, whose contour runs along the line wherever the two
   sides disagree; where they agree the strip only joins the crossings of both sides.
5. Chaining: crossings are nodes, the connections found in cells, strips and strip ends
   are edges; walking them gives closed loops and open polylines ending on the domain
   boundary.
6. Critical points on the level (Fig. 4.5, 4.7): rounding decides on which side of a
   saddle the contours pass (they miss it by the blur sqrt(noise / |f''|) ~ 1e-7). The
   patches that stayed unresolved down to the noise floor mark them; Newton on the
   gradient of the original piece finds each, and every contour passing within the blur
   is routed through it, so a figure-eight stays one connected set. A critical point that
   no contour reaches is an isolated point of the level set (``Contours.points``).

Shape conventions: patch coefficients ``(N, k0, k1)``, index 0 along u, 1 along v. Cells
carry integer boxes on a 2^depth grid per Bezier piece, so neighbour relations are exact.

This module holds the driver, ``Contours``, flat regions and plane sections; the steps
live in ``contour_cells`` (1, 2), ``contour_trace`` (3, 5), ``contour_strips`` (4) and
``contour_critical`` (6).
"""
import numpy as np

from .enclosure import EPS, scalar_pieces
from .sequence import SequenceResult
from .contour_cells import _Geometry, _crossings, _segments, _subdivide_cells
from .contour_critical import _critical_on_level, _merge_points, _route_through
from .contour_strips import _strips
from .contour_trace import _Graph, _pair_cells
from ..spline import Spline

MAX_DEPTH = 40                 # integer boxes need depth <= 40 (int64 keys)
MAX_CELLS = 1 << 17            # cells kept (leaves + dropped) before the budget is hit
ACTIVE_FLOATS = 1 << 21        # coefficients of the patches subdivided at once (memory cap)
ZERO_ULPS = 16                 # values within ZERO_ULPS (k0 + k1) eps max|f| are the level


class Contours(SequenceResult):
    """Level set of a scalar surface in its (u, v) domain.

    ``polylines``: list of (k, 2) arrays of (u, v) vertices, every vertex on the level set
    to rounding (solved along an isoline of a cell), chords within ``tol`` of the curve;
    closed loops repeat their first vertex. ``closed``: bool per polyline. Open polylines
    end on the domain boundary (or, in degenerate input, at a singular point).
    ``flat_regions``: list of (k, 2) closed polygons (counter-clockwise; holes clockwise)
    of the parts of the domain where the surface equals the level identically.
    ``singular_points``: (m, 2) critical points on the level through which contours pass
    (saddles: several polylines meet there). ``points``: (p, 2) isolated points of the
    level set (an extremum exactly at the level). ``depth_limited``: True when the
    subdivision depth or cell budget was hit (the cells concerned are treated as singular).
    ``cells``: number of cells of the subdivision (leaves and dropped), for diagnostics.
    ``xyz``: for plane sections, the polylines mapped onto the surface (else None)."""

    def __init__(self, polylines, closed, flat_regions, singular_points, points,
                 depth_limited, level, tol, cells):
        self.polylines = polylines
        self.closed = np.asarray(closed, dtype=bool)
        self.flat_regions = flat_regions
        self.singular_points = singular_points
        self.points = points
        self.depth_limited = depth_limited
        self.level = level
        self.tol = tol
        self.cells = cells
        self.xyz = None

    _ragged = True

    def _sequence(self):
        return self.polylines

    def __repr__(self):
        return (f"Contours({len(self.polylines)} polylines ({int(self.closed.sum())} closed), "
                f"{len(self.flat_regions)} flat regions, {len(self.singular_points)} singular"
                f" points{', depth limited' if self.depth_limited else ''})")



# --------------------------------------------------------------------- the driver
def contours(surface, level=0.0, tol=1e-5, max_depth=MAX_DEPTH, max_cells=MAX_CELLS):
    """Level set ``surface(u, v) == level`` of a scalar surface; see ``Contours``.

    ``tol`` is the chord tolerance, absolute in (u, v) units: curved pieces are refined
    until the middle of each chord's arc is within ``tol`` of the chord (every vertex is
    on the level set to rounding whatever ``tol``). Rational surfaces are contoured on the
    numerator (eq. 2.15), weights must be positive. Vector-valued input, NaNs and
    non-positive weights raise ValueError; a level outside the range returns no contours
    after one pass over the coefficients. ``max_depth`` (<= 40) and ``max_cells`` bound
    the subdivision: when either is hit ``Contours.depth_limited`` is set (degenerate
    input, e.g. a surface touching the level along a whole curve)."""
    coefs, (bu, bv) = scalar_pieces(surface, level, 2, "surface")
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    max_depth = int(min(max_depth, MAX_DEPTH))
    S0, S1, k0, k1 = coefs.shape
    pieces = coefs.reshape(S0 * S1, k0, k1).copy()
    # rounding noise of the coefficients and their subdivisions: values this close to
    # the level are the level
    zero = ZERO_ULPS * (k0 + k1) * EPS * float(np.abs(pieces).max())
    pieces[np.abs(pieces) <= zero] = 0.0
    flat = ~pieces.reshape(S0 * S1, -1).any(axis=1)
    geo = _Geometry(bu, bv, S1, max_depth)
    flat_regions = _flat_polygons(flat.reshape(S0, S1), bu, bv)
    empty = np.zeros((0, 2))
    if pieces.max() <= 0 or pieces.min() > 0:
        return Contours([], [], flat_regions, empty, empty, False, float(level), tol, S0 * S1)

    max_active = max(64, ACTIVE_FLOATS // (k0 * k1))
    cells = _subdivide_cells(pieces, flat, zero, max_depth, max_cells, max_active)
    seg = _segments(cells, max_depth)
    nodes = _crossings(cells, seg, pieces, geo, zero)
    graph = _Graph(nodes.uv)
    _pair_cells(cells, seg, nodes, graph, geo, tol)
    _strips(seg, nodes, graph, geo, S0, S1)
    polylines, closed = graph.chain()
    # critical points on the level (saddle, extremum, cusp): rounding decides on which
    # side of them the contours pass, so route the contours that pass close through them
    crit, radius = _critical_on_level(cells, pieces, geo, zero, nodes.touch)
    sing, srad = _merge_points(graph.singular, graph.singular_size, geo)
    crit = np.concatenate([sing.reshape(-1, 2), crit])
    radius = np.concatenate([srad, radius])
    polylines = _route_through(polylines, crit, radius)
    # a loop that collapsed onto a critical point is an isolated point of the level set
    lone = [len(p) < 3 and np.all(p == p[0]) for p in polylines]
    keep = [i for i, x in enumerate(lone) if not x]
    reached = np.zeros(len(crit), bool)
    for p in (polylines[i] for i in keep):
        for k, q in enumerate(crit):
            reached[k] |= bool(np.any(np.all(p == q, axis=1)))
    polylines = [polylines[i] for i in keep]
    closed = closed[keep] if len(closed) else closed
    sing, points = crit[reached], crit[~reached]
    return Contours(polylines, closed, flat_regions, sing, points, cells.limited,
                    float(level), tol, len(cells.pid))


# ---------------------------------------------------------------------- flat parts
def _flat_polygons(mask, bu, bv):
    """Boundary loops of the union of flat pieces (grid cells of the piece grid), as
    closed (u, v) polygons: outer loops counter-clockwise, holes clockwise."""
    if not mask.any():
        return []
    edges = {}
    S0, S1 = mask.shape
    for i, j in zip(*np.nonzero(mask)):
        # counter-clockwise directed edges of cell (i, j) on the vertex grid
        for a, b in (((i, j), (i + 1, j)), ((i + 1, j), (i + 1, j + 1)),
                     ((i + 1, j + 1), (i, j + 1)), ((i, j + 1), (i, j))):
            if (b, a) in edges:
                del edges[(b, a)]
            else:
                edges[(a, b)] = True
    nxt = {}
    for a, b in edges:
        nxt.setdefault(a, []).append(b)
    loops = []
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        cur = start
        while True:
            outs = nxt[cur]
            b = outs.pop()
            if not outs:
                del nxt[cur]
            cur = b
            if cur == start:
                break
            loop.append(cur)
        pts = np.array([(bu[i], bv[j]) for i, j in loop + [start]], dtype=float)
        # drop collinear vertices
        d1 = pts[1:-1] - pts[:-2]
        d2 = pts[2:] - pts[1:-1]
        straight = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) == 0
        keep = np.r_[True, ~straight, True]
        loops.append(pts[keep])
    return loops



# -------------------------------------------------------------------- plane sections
def plane_contours(surface, plane, tol=1e-5, **kwargs):
    """Intersection of a surface (dim 3, rational allowed) with the plane
    A x + B y + C z + D = 0, ``plane = (A, B, C, D)``, via eq. 2.15: the scalar
    A X + B Y + C Z + D W is linear in the homogeneous coefficients (W = weight, 1 when
    polynomial), so it is built directly on the surface's knots and contoured at 0.
    Returns ``Contours`` with ``xyz``: the polylines mapped onto the surface."""
    if not isinstance(surface, Spline):
        raise TypeError(f"surface must be a core.Spline, got {type(surface).__name__}")
    if surface.nvar != 2 or surface.dim != 3:
        raise ValueError(f"plane_contours needs a surface in 3-D (nvar 2, dim 3), got "
                         f"nvar {surface.nvar}, dim {surface.dim}")
    plane = np.asarray(plane, dtype=float).ravel()
    if plane.size != 4 or not np.all(np.isfinite(plane)):
        raise ValueError(f"plane must be four finite numbers (A, B, C, D), got {plane}")
    if not np.any(plane[:3]):
        raise ValueError("plane normal (A, B, C) is zero")
    hom = surface.coefs
    if surface.rational:
        if np.any(hom[..., -1] <= 0):
            raise ValueError("surface: weights must be positive")
        scalar = hom[..., :3] @ plane[:3] + plane[3] * hom[..., 3]
    else:
        scalar = hom @ plane[:3] + plane[3]
    result = contours(Spline(surface.knots, scalar[..., None]), 0.0, tol, **kwargs)
    result.xyz = [surface(p[:, 0], p[:, 1]) for p in result.polylines]
    return result
