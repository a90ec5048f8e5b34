"""Contours lifted onto the surface (polyline curve results) and region meshes cut
along them (triangulated in (u, v) on the sample grid and the knot lines, lifted, their
surface area integrated); shared by analyze, tool_regions and silhouette.

Region meshes carry the ``freeform_uv``, ``freeform_spline`` and ``freeform_color`` POINT
attributes of the analysis meshes (see ``analysis_write``) and ``freeform_area`` on the
object. The polygon booleans go through ``core.planar`` (manifold3d, a bundled wheel, in
whichever major version is loaded), imported where they are used, not at import time.
"""
import numpy as np

import bpy

from ..core import budget
from ..core.spline import basis as _basis
from . import convert, results
from .analysis_write import (COLOR_ATTR, SPLINE_ATTR, UV_ATTR, analysis_material, new_mesh,
                             set_attribute, write_colors)
from ..core.analysis.zero_sets import model_size


# ------------------------------------------------------------------ lifted contours
def lift(spline, uv):
    """Points (k, 3) of a surface at (k, 2) parameters."""
    uv = np.asarray(uv, dtype=float)
    return np.asarray(spline(uv[:, 0], uv[:, 1]), dtype=float).reshape(-1, 3)


LIFT_TOL = 2e-4  # chord deviation of lifted polylines, relative to the model size


def _densify(spline, uv, tol3, max_passes=16):
    """Insert (u, v) midpoints until every 3-D chord is within ``tol3`` of the lifted
    midpoint (a straight (u, v) segment is a curve on the surface)."""
    xyz = lift(spline, uv)
    per_point = 8.0 * 4 * int(np.prod(spline.orders)) * spline.coefs.shape[-1]
    for _ in range(max_passes):
        if len(uv) < 2:
            break
        # each pass may double the points (16 passes: x65536 near a cusp or a pole)
        budget.tick("lifting contours onto the surface")
        budget.check(per_point * len(uv), f"lifting a contour of {len(uv):,} points",
                     "raise the contour tolerance or the work budget")
        mid = 0.5 * (uv[1:] + uv[:-1])
        pm = lift(spline, mid)
        dev = np.linalg.norm(pm - 0.5 * (xyz[1:] + xyz[:-1]), axis=1)
        split = dev > tol3
        if not split.any():
            break
        n = len(uv)
        order = np.concatenate([np.arange(n) * 2, np.flatnonzero(split) * 2 + 1])
        uv = np.concatenate([uv, mid[split]])[np.argsort(order, kind="stable")]
        xyz = np.concatenate([xyz, pm[split]])[np.argsort(order, kind="stable")]
    return uv, xyz


def lifted_polylines(spline, contours_, rel_tol=LIFT_TOL, extra=()):
    """3-D polylines and closed flags of a Contours object (plus ``extra`` open (u, v)
    polylines), densified so that the 3-D chords stay within ``rel_tol`` x model size of
    the surface curve (closed loops lose their repeated end point: cyclic POLY splines
    close themselves)."""
    lines, closed = [], []
    tol3 = rel_tol * model_size(spline)
    polys = list(contours_.polylines) + list(extra)
    flags = list(contours_.closed) + [False] * len(extra)
    for poly, is_closed in zip(polys, flags):
        poly = np.asarray(poly, dtype=float)
        if len(poly) < 2:
            continue
        _, xyz = _densify(spline, poly, tol3)
        if is_closed and len(xyz) > 2 and np.array_equal(poly[0], poly[-1]):
            xyz = xyz[:-1]
        lines.append(xyz)
        closed.append(bool(is_closed))
    return lines, closed


def curve_result(scene, name, lines, closed, source_name, kind):
    """Polyline curve object of lifted contours, replacing the previous result of
    ``kind``; none (and the old one removed) when there are no lines."""
    results.remove_results(scene, source_name, kind)
    if not lines:
        return None
    return convert.polyline_curve_object(name, lines, closed, source=source_name, kind=kind)


# ------------------------------------------------------------------ region meshes
def _cross_section(outer, holes):
    from ..core import planar

    # the region polygons repeat their first point at the end
    return planar.even_odd([np.asarray(loop, dtype=float)[:-1] for loop in [outer, *holes]])


def region_cross_section(regions):
    """Union (manifold3d CrossSection) of ``core.solve.Region`` polygons in (u, v)."""
    from ..core import planar

    return planar.union(_cross_section(r.outer, r.holes) for r in regions)


def triangulate(section, us, vs):
    """Triangles of a (u, v) CrossSection that follow its boundary exactly and the sample
    grid ``us × vs`` inside: grid cells fully inside stay quads (two triangles), cells the
    boundary crosses are clipped against the region (quadtree of manifold3d
    intersections) and their pieces triangulated. Returns (uv (P, 2), triangles (T, 3)),
    counter-clockwise in (u, v)."""
    from ..core import planar

    us, vs = np.asarray(us, dtype=float), np.asarray(vs, dtype=float)
    nu, nv = len(us), len(vs)
    full_cells = []
    pieces = []
    if section.is_empty() or nu < 2 or nv < 2:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)

    def block(i0, i1, j0, j1):
        return planar.rectangle(us[i0], vs[j0], us[i1], vs[j1])

    stack = [(section, 0, nu - 1, 0, nv - 1)]
    while stack:
        parent, i0, i1, j0, j1 = stack.pop()
        piece = parent ^ block(i0, i1, j0, j1)
        if piece.is_empty():
            continue
        cell_area = (us[i1] - us[i0]) * (vs[j1] - vs[j0])
        area = piece.area()
        if area <= 1e-14 * cell_area:
            continue
        if abs(area - cell_area) <= 1e-10 * cell_area and piece.num_vert() == 4:
            full_cells.append((i0, i1, j0, j1))
            continue
        if i1 - i0 == 1 and j1 - j0 == 1:
            pieces.append(piece)
            continue
        im = (i0 + i1) // 2 if i1 - i0 > 1 else None
        jm = (j0 + j1) // 2 if j1 - j0 > 1 else None
        for a, b in ((i0, im), (im, i1)) if im is not None else ((i0, i1),):
            for c, d in ((j0, jm), (jm, j1)) if jm is not None else ((j0, j1),):
                stack.append((piece, a, b, c, d))
    pts, tris = [], []
    count = 0
    # interior cells: quads on the grid nodes
    for i0, i1, j0, j1 in full_cells:
        I, J = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        I, J = I.ravel(), J.ravel()
        corners = np.stack([np.stack([us[I], vs[J]], -1), np.stack([us[I + 1], vs[J]], -1),
                            np.stack([us[I + 1], vs[J + 1]], -1), np.stack([us[I], vs[J + 1]], -1)],
                           axis=1)  # (n, 4, 2) counter-clockwise
        n = len(I)
        pts.append(corners.reshape(-1, 2))
        base = count + 4 * np.arange(n)[:, None]
        tris.append(np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]))
        count += 4 * n
    # boundary cells: clipped pieces
    for piece in pieces:
        polys = [p for p in planar.polygons(piece) if len(p) >= 3]
        if not polys:
            continue
        t = planar.triangulate(polys)
        flat = np.concatenate(polys)
        pts.append(flat)
        tris.append(t + count)
        count += len(flat)
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    uv = np.concatenate(pts)
    tri = np.concatenate(tris)
    # manifold3d rounds boolean results to 1e-8 (absolute): put points that belong on a
    # grid line back on it exactly, then merge coincident vertices (cells share corners
    # and boundary crossings)
    span = max(us[-1] - us[0], vs[-1] - vs[0])
    for axis, grid in ((0, us), (1, vs)):
        x = uv[:, axis]
        k = np.clip(np.searchsorted(grid, x), 1, len(grid) - 1)
        nearest = np.where(np.abs(grid[k] - x) < np.abs(grid[k - 1] - x), grid[k], grid[k - 1])
        snap = np.abs(nearest - x) <= 1e-7 * max(span, 1.0)
        uv[snap, axis] = nearest[snap]
    key = np.round((uv - [us[0], vs[0]]) / (span * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    uv = uv[first]
    tri = inverse.ravel()[tri]
    good = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
    return uv, tri[good]


def triangle_mesh_object(name, vertices, triangles, attributes, source_name, kind,
                         scene=None):
    """A triangle mesh result with POINT attributes ((V,) float/int/bool, (V, 2) FLOAT2,
    (V, 4) FLOAT_COLOR), replacing the previous result of ``kind``."""
    scene = scene or bpy.context.scene
    # (u, v) counter-clockwise triangles -> Blender's surface winding (normals along
    # dS/dv x dS/du, as its own tessellation and convert.grid_faces)
    me = new_mesh(name, vertices, np.asarray(triangles, dtype=np.int64)[:, ::-1])
    for key, values in attributes.items():
        values = np.asarray(values)
        if values.ndim == 2 and values.shape[1] == 4:
            write_colors(me, values)
        elif values.ndim == 2 and values.shape[1] == 2:
            set_attribute(me, key, 'FLOAT2', values.astype(np.float32), "vector")
        elif values.dtype.kind == "b":
            set_attribute(me, key, 'BOOLEAN', values, "value")
        elif values.dtype.kind in "iu":
            set_attribute(me, key, 'INT', values.astype(np.int32), "value")
        else:
            set_attribute(me, key, 'FLOAT', values.astype(np.float32), "value")
    me.materials.append(analysis_material())
    ob = bpy.data.objects.new(name, me)
    results.result_collection(scene).objects.link(ob)
    results.replace_result(scene, source_name, kind, ob)
    return ob


AREA_ORDER = 8  # Gauss points per direction of the collapsed-square triangle rule


def _triangle_rule(order=AREA_ORDER):
    """Points (n, 2) and weights (n,) on the triangle (0,0), (1,0), (0,1) (Duffy: the
    square's Gauss-Legendre product rule collapsed; exact for polynomials of degree
    2 order - 2)."""
    x, w = np.polynomial.legendre.leggauss(order)
    x, w = 0.5 * (x + 1.0), 0.5 * w
    X, Y = np.meshgrid(x, x, indexing="ij")
    W = np.outer(w, w) * (1.0 - X)
    return np.stack([X.ravel(), (Y * (1.0 - X)).ravel()], axis=-1), W.ravel()


def surface_area(forms, uv, triangles, order=AREA_ORDER):
    """Integral of the area element ‖S_u × S_v‖ = sqrt(nn) / w³ (core.analysis.forms) over (u, v)
    triangles, by the collapsed Gauss rule on every triangle; triangles inside one Bezier
    piece (``triangulate`` on a grid holding the breakpoints) see a smooth integrand, so
    the error is that of the polygon (the contour chord tolerance), not of the rule."""
    if len(triangles) == 0:
        return 0.0
    pts, wts = _triangle_rule(order)
    budget.check(8.0 * 8 * len(triangles) * len(wts),
                 f"an area quadrature over {len(triangles):,} triangles",
                 "fewer samples or the work budget")
    a, b, c = uv[triangles[:, 0]], uv[triangles[:, 1]], uv[triangles[:, 2]]
    jac = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    q = a[:, None, :] + pts[None, :, 0, None] * (b - a)[:, None, :] + pts[None, :, 1, None] * (c - a)[:, None, :]
    u, v = q[..., 0].ravel(), q[..., 1].ravel()
    nn = np.ravel(forms.nn(u, v))
    dens = np.sqrt(np.maximum(nn, 0.0))
    if forms.rational:
        dens = dens / np.ravel(forms.w(u, v)) ** 3
    return float(np.einsum("tn,n,t->", dens.reshape(len(triangles), -1), wts, jac))


def _with_breaks(t, spline, axis):
    return np.union1d(t, _basis.breakpoints(spline.knots[axis], spline.orders[axis]))


def region_mesh_data(parts):
    """The mesh of several splines' regions, computed, nothing written: ``parts`` is a
    list of (spline index, spline, forms, CrossSection, us, vs); every region is
    triangulated along its boundary (on the sample grid plus the knot lines), lifted onto
    its spline, and its surface area integrated. Returns (verts, tris, uvs, index, area)
    with one array per non-empty part."""
    verts, tris, uvs, index = [], [], [], []
    count = 0
    area = 0.0
    for i, spline, forms, section, us, vs in parts:
        budget.tick("triangulating the region meshes")
        uv, tri = triangulate(section, _with_breaks(us, spline, 0), _with_breaks(vs, spline, 1))
        if len(tri) == 0:
            continue
        area += surface_area(forms, uv, tri)
        verts.append(lift(spline, uv))
        tris.append(tri + count)
        uvs.append(uv)
        index.append(np.full(len(uv), i, dtype=np.int32))
        count += len(uv)
    return verts, tris, uvs, index, area


def region_mesh(scene, name, parts, rgba, source_name, kind, data=None):
    """One mesh of several splines' regions (``region_mesh_data``, or its ``data``
    computed beforehand). Returns (object or None when empty (the old result removed),
    area)."""
    verts, tris, uvs, index, area = data if data is not None else region_mesh_data(parts)
    results.remove_results(scene, source_name, kind)
    if not tris:
        return None, 0.0
    uv = np.concatenate(uvs)
    colour = np.broadcast_to(np.asarray(rgba, dtype=np.float32), (len(uv), 4))
    ob = triangle_mesh_object(name, np.concatenate(verts), np.concatenate(tris),
                              {UV_ATTR: uv, SPLINE_ATTR: np.concatenate(index),
                               COLOR_ATTR: colour}, source_name, kind, scene)
    ob["freeform_area"] = area
    return ob, area
