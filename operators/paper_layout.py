"""Paper craft (thesis 5.3): ``freeform.paper_layout``, ``freeform.export_layout`` and the
CLI subcommand ``layout``.

Reads the selected NURBS surfaces in world space, approximates them by ruled strips within
the tolerance (Alg. 5.2, ``core.layout``), unrolls, tabs and packs them onto pages, and
writes into the "Freeform" collection: one flat mesh per page beside the model (pieces as
flat facets between their fold lines, the folds marked on the edges as mountain or valley,
the tab hinges marked as seams, tabs in their own material), beside it the page's fold
lines as a mesh coloured mountain / valley (the lines the SVG and PDF draw), labels as
text objects, and each strip in 3-D as its own mesh coloured by its twist |σ|
(Lemma 5.1), so the user sees where the paper will crease most. Lengths on paper are mm;
the sheets are drawn in the scene at the model's scale (mm / scale). The export operator
and ``layout --pdf/--svg`` write true-scale files. Sources are never modified.

Demo steps (thesis Fig. 5.11): the unit sphere and the teapot as ruled strips within a
proven tolerance, rendered in 3-D (coloured by twist) and as sheets, and written as
``sphere_layout.pdf`` / ``teapot_layout.pdf`` with one SVG per sheet beside the renders
(by the sheets view's ``after`` hook, so ``--no-render`` skips the files).
"""
from pathlib import Path

import numpy as np

import bmesh
import bpy

from mathutils import Matrix, Vector

from ..core import colormap
from ..core.layout import paper_layout_steps, sphere, write_pdf, write_svg
from ..core.layout.folds import MOUNTAIN, TAB_FOLD, VALLEY, interior_edges
from . import cli, convert, limits, results
from .demo_scene import SAMPLES_COLLECTION
from .progress import Progress
from .stepped import Plan, SteppedOperator, drain

KIND_PAGE = "paper_page"
KIND_STRIP = "paper_strip"
KIND_FOLDS = "paper_folds"
DIRECTIONS = (('V', "V", "Rulings along v: strips are v-intervals"),
              ('U', "U", "Rulings along u: strips are u-intervals"),
              ('AUTO', "Auto", "Per surface, the direction giving fewer strips"))
PAGES = (('A4', "A4", "210 x 297 mm"), ('LETTER', "Letter", "8.5 x 11 in"),
         ('A3', "A3", "297 x 420 mm"), ('CUSTOM', "Custom", "Page width and height below"))
SIZING = (('SIZE', "Fit Size", "The model's largest side becomes Size mm"),
          ('SCALE', "Scale", "Scale mm per scene unit"))
RULINGS = (('AUTO', "Developable",
            "Per strip, the developable rulings where they meet the tolerance (no creases)"),
           ('ISO', "Isoparametric", "The isoparametric rulings (Alg. 5.2 as in the thesis)"))
PAGE_GAP = 20.0  # mm between sheets laid out in the scene
# sRGB colours of the sheets: paper pieces, glue tabs, the page, the labels
PIECE_SRGB = (0.98, 0.84, 0.58)
TAB_SRGB = (0.55, 0.68, 0.94)
SHEET_SRGB = (1.0, 1.0, 1.0)
LABEL_SRGB = (0.08, 0.08, 0.10)
MOUNTAIN_SRGB = (0.80, 0.16, 0.12)  # fold lines on the sheets, told apart by colour (the
VALLEY_SRGB = (0.10, 0.34, 0.85)  # files tell them apart by dash pattern)
FOLD_LINE_MM = 0.2  # width of the fold ribbons on the sheets: the files' stroke width
FOLD_CODES = {MOUNTAIN: 1, VALLEY: -1}  # the sheets' ``fold`` edge attribute
SINGULAR_SRGB = (1.0, 0.25, 0.85)  # strips whose ruling normal vanishes: twist unbounded
# A twist below this fraction of the model's size is rounding: such strips show as
# developable (colour 0) instead of stretching the ramp over noise.
TWIST_FLOOR = 1e-6


class LayoutFailure(ValueError):
    """The layout could not be made; the message says why (one line)."""


class LayoutOptions:
    """Everything ``run_layout`` needs, independent of where it came from."""

    def __init__(self, tolerance, direction='V', sizing='SIZE', size=150.0, scale=10.0,
                 page='A4', page_width=210.0, page_height=297.0, margin=10.0, tabs=True,
                 tab_width=5.0, chord_tolerance=0.0, rulings='AUTO', marks=False,
                 fold_angle=3.0, drawing_tolerance=0.05):
        self.tolerance, self.direction = tolerance, direction
        self.sizing, self.size, self.scale = sizing, size, scale
        self.page, self.page_width, self.page_height = page, page_width, page_height
        self.margin, self.tabs, self.tab_width = margin, tabs, tab_width
        self.chord_tolerance = chord_tolerance
        self.rulings = rulings
        self.marks, self.fold_angle = marks, fold_angle
        self.drawing_tolerance = drawing_tolerance

    def core_arguments(self):
        page = (self.page_width, self.page_height) if self.page == 'CUSTOM' else self.page
        return dict(tol=self.tolerance, direction=self.direction.lower(),
                    scale=self.scale if self.sizing == 'SCALE' else None,
                    size=self.size if self.sizing == 'SIZE' else None, page=page,
                    margin=self.margin, tabs=self.tabs, tab_width=self.tab_width,
                    chord_tol=self.chord_tolerance if self.chord_tolerance > 0 else None,
                    rulings=self.rulings.lower(), marks=self.marks, fold_angle=self.fold_angle,
                    drawing_tol=self.drawing_tolerance)


def surfaces_of(objects):
    """``(surfaces, names, warnings)``: every NURBS surface spline in world space."""
    found, warnings = convert.collect_splines(objects, world=True)
    surfaces, names = [], []
    for obj in objects:
        if obj.type != 'SURFACE':
            warnings.append(f"{obj.name}: not a NURBS surface, skipped")
    for obj, splines in found:
        if obj.type != 'SURFACE':
            continue
        for spline in splines:
            if spline.nvar == 2:
                surfaces.append(spline)
                names.append(obj.name)
    return surfaces, names, warnings


def layout_input(objects, options):
    """``(surfaces, names, warnings)`` of ``objects``, checked (``LayoutFailure``)."""
    surfaces, names, warnings = surfaces_of(objects)
    if not surfaces:
        raise LayoutFailure("no NURBS surface to lay out" + (
            f" ({warnings[0]})" if warnings else ""))
    if not options.tolerance > 0:
        raise LayoutFailure(f"tolerance must be positive, got {options.tolerance}")
    return surfaces, names, warnings


def layout_step_count(surfaces):
    """The steps :func:`layout_steps` yields (``core.layout.paper_layout_steps``)."""
    return len(surfaces) + 4


def layout_steps(surfaces, options, progress=None):
    """The core layout step by step (a generator; returns the PaperLayout): strips, each
    surface's unrolling, page fitting, seams, packing. A ValueError is a LayoutFailure."""
    try:
        steps = paper_layout_steps(surfaces, **options.core_arguments())
        while True:
            try:
                what = next(steps)
            except StopIteration as stop:
                return stop.value
            if progress is not None:
                progress.step(what)
            yield what
    except ValueError as error:
        raise LayoutFailure(str(error)) from None


def compute_layout(objects, options, progress=None):
    surfaces, names, warnings = layout_input(objects, options)
    return drain(layout_steps(surfaces, options, progress)), names, warnings


def _material(name, srgb):
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = (*colormap.srgb_to_linear(srgb), 1.0)
    return mat


def _edge_keys(pairs, count):
    """One integer per undirected vertex pair (k, 2) of a mesh with ``count`` vertices."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs.min(axis=1) * count + pairs.max(axis=1)


def _point_colours(me, name, rgba):
    """A point colour attribute ``name`` of ``me`` from linear RGBA rows (one per vertex),
    made the active and the rendered colour."""
    attr = me.color_attributes.new(name, 'FLOAT_COLOR', 'POINT')
    attr.data.foreach_set("color", np.asarray(rgba, dtype=np.float32).ravel())
    me.color_attributes.active_color = attr
    me.color_attributes.render_color_index = me.color_attributes.find(name)


def _mesh_edge_keys(me):
    """``_edge_keys`` of every edge of ``me``, in its edge order."""
    edges = np.zeros(2 * len(me.edges), dtype=np.int64)
    me.edges.foreach_get("vertices", edges)
    return _edge_keys(edges, len(me.vertices))


def _chain_pairs(chain, start):
    chain = np.asarray(chain, dtype=np.int64) + start
    return np.column_stack([chain[:-1], chain[1:]])


def _merge_facets(me, dissolve):
    """Dissolve the edges ``dissolve`` ((k, 2) vertex pairs, inner edges of the pieces'
    triangulations): the triangles between two fold lines become one flat facet. The
    vertices stay (and keep their indices)."""
    if not len(dissolve):
        return
    wanted = _edge_keys(dissolve, len(me.vertices))
    chosen = np.flatnonzero(np.isin(_mesh_edge_keys(me), wanted))
    bm = bmesh.new()
    bm.from_mesh(me)
    bm.edges.ensure_lookup_table()
    bmesh.ops.dissolve_edges(bm, edges=[bm.edges[i] for i in chosen], use_verts=False)
    bm.to_mesh(me)
    bm.free()


def _page_mesh(name, page, unit, origin):
    """Flat mesh of one page in scene units: the pieces (material 0) as flat facets, their
    unrolled triangles (``Page.sheets``) merged between fold lines so that the inner
    edges of a piece are exactly its folds; tab faces (material 1); the sheet itself a
    little below them (material 2). The edges carry the fold lines the SVG draws
    (``Page.creases``): the edge attribute ``fold`` (+1 mountain, -1 valley, 0 none),
    Freestyle edge marks on every fold (a Freestyle render draws them), and the tab
    hinges (mountain folds) marked as seams."""
    verts, faces, mats, folds, codes, hinges, inner = [], [], [], [], [], [], []
    for points, triangles, bends, hinge_chains in page.sheets:
        start = len(verts)
        verts += [tuple(v) for v in points]
        faces += (np.asarray(triangles) + start).tolist()
        mats += [0] * len(triangles)
        inner.append(interior_edges(triangles)[0] + start)
        for pair, style in bends:
            folds.append(_chain_pairs(pair, start))
            codes.append([FOLD_CODES[style]])
        for chain in hinge_chains:
            pairs = _chain_pairs(chain, start)
            folds.append(pairs), hinges.append(pairs)
            codes.append([FOLD_CODES[TAB_FOLD]] * len(pairs))
    pieces_end = len(verts)
    for loop in page.tabs:
        start = len(verts)
        verts += [tuple(v) for v in loop]
        faces.append(list(range(start, start + len(loop))))
        mats.append(1)
    start = len(verts)
    verts += [(0, 0), (page.width, 0), (page.width, page.height), (0, page.height)]
    faces.append(list(range(start, start + 4)))
    mats.append(2)
    co = (np.array(verts, dtype=float) * unit + origin[None, :2])
    z = np.full(len(co), origin[2])
    z[start:] -= 1e-3 * page.height * unit  # the sheet under its pieces, no z-fighting
    co = np.column_stack([co, z])
    me = bpy.data.meshes.new(name)
    me.from_pydata(co.tolist(), [], faces)
    me.update(calc_edges=True)
    me.polygons.foreach_set("material_index", np.array(mats, dtype=np.int32))
    # the same colours as a point attribute, for vertex-colour views (pieces, tabs and
    # the sheet share no vertex)
    point_mat = np.zeros(len(verts), dtype=np.int64)
    point_mat[pieces_end:start], point_mat[start:] = 1, 2
    me.materials.append(_material("Freeform Paper", PIECE_SRGB))
    me.materials.append(_material("Freeform Paper Tab", TAB_SRGB))
    me.materials.append(_material("Freeform Paper Sheet", SHEET_SRGB))
    count = len(verts)
    folds = np.concatenate(folds) if folds else np.zeros((0, 2), dtype=np.int64)
    codes = np.concatenate(codes).astype(np.int8) if codes else np.zeros(0, dtype=np.int8)
    inner = np.concatenate(inner) if inner else np.zeros((0, 2), dtype=np.int64)
    _merge_facets(me, inner[~np.isin(_edge_keys(inner, count), _edge_keys(folds, count))])
    rgb = colormap.srgb_to_linear(np.array([PIECE_SRGB, TAB_SRGB, SHEET_SRGB]))
    rgba = np.column_stack([rgb, np.ones(3)])[point_mat]
    _point_colours(me, "paper", rgba)
    keys = _mesh_edge_keys(me)
    order = np.argsort(keys)
    # a fold is a triangle side inside a piece or on its outline, but for a zero-length
    # outline edge where the rails meet (a pole), which no triangle has
    wanted = _edge_keys(folds, count)
    at = np.minimum(np.searchsorted(keys[order], wanted), len(keys) - 1)
    found = keys[order][at] == wanted
    code = np.zeros(len(keys), dtype=np.int8)
    code[order[at[found]]] = codes[found]
    me.attributes.new("fold", 'INT8', 'EDGE').data.foreach_set("value", code)
    mark = me.attributes.get("freestyle_edge") or me.attributes.new("freestyle_edge",
                                                                   'BOOLEAN', 'EDGE')
    mark.data.foreach_set("value", code != 0)
    hinges = np.concatenate(hinges) if hinges else np.zeros((0, 2), dtype=np.int64)
    me.edges.foreach_set("use_seam", np.isin(keys, _edge_keys(hinges, count)))
    return me


def _fold_lines_mesh(name, page, unit, origin):
    """The page's fold lines (``Page.creases``, exactly the lines the SVG and PDF draw) as
    flat ribbons FOLD_LINE_MM wide just above the pieces, one per segment of positive
    length, so that they show in the viewport and in renders: material 0 (and colour)
    mountain, material 1 valley; None when the page has no fold line."""
    segments, styles = [], []
    for line, style in page.creases:
        line = np.asarray(line, dtype=float)
        segments.append(np.stack([line[:-1], line[1:]], axis=1))
        styles.append(np.full(len(line) - 1, FOLD_CODES[style] < 0, dtype=np.int32))
    if not segments:
        return None
    seg = np.concatenate(segments)  # (k, 2 ends, 2) page mm
    style = np.concatenate(styles)
    d = seg[:, 1] - seg[:, 0]
    drawn = np.linalg.norm(d, axis=1) > 0  # not the zero-length edges where rails meet
    if not drawn.any():
        return None
    seg, style, d = seg[drawn], style[drawn], d[drawn]
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(
        np.linalg.norm(d, axis=1, keepdims=True), 1e-300) * (0.5 * FOLD_LINE_MM)
    corners = np.stack([seg[:, 0] - normal, seg[:, 1] - normal, seg[:, 1] + normal,
                        seg[:, 0] + normal], axis=1).reshape(-1, 2)
    co = corners * unit + origin[None, :2]
    # above the pieces, below the labels (at 1e-4 of the page height)
    z = np.full(len(co), origin[2] + 5e-5 * page.height * unit)
    me = bpy.data.meshes.new(name)
    me.from_pydata(np.column_stack([co, z]).tolist(), [],
                   np.arange(len(co)).reshape(-1, 4).tolist())
    me.update(calc_edges=True)
    me.polygons.foreach_set("material_index", style)
    rgb = colormap.srgb_to_linear(np.array([MOUNTAIN_SRGB, VALLEY_SRGB]))
    rgba = np.column_stack([rgb, np.ones(2)])[np.repeat(style, 4)]
    _point_colours(me, "fold", rgba)
    me.materials.append(_material("Freeform Paper Mountain Fold", MOUNTAIN_SRGB))
    me.materials.append(_material("Freeform Paper Valley Fold", VALLEY_SRGB))
    return me


def _label_objects(name, page, unit, origin, collection):
    """Text objects of the page's labels, just above the sheet."""
    made = []
    ink = _material("Freeform Paper Label", LABEL_SRGB)
    for text, x, y, size, kind in page.labels:
        curve = bpy.data.curves.new(f"{name} {kind} {text}", 'FONT')
        curve.body = text
        curve.materials.append(ink)
        curve.size = size * unit
        curve.align_x, curve.align_y = 'CENTER', 'CENTER'
        ob = bpy.data.objects.new(curve.name, curve)
        ob.location = (origin[0] + x * unit, origin[1] + y * unit,
                       origin[2] + 1e-4 * page.height * unit)
        collection.objects.link(ob)
        made.append(ob)
    return made


def twist_scale(layout):
    """The twist at the top of the strips' colour ramp: the worst finite twist, at least
    TWIST_FLOOR times the model's size (below that it is rounding)."""
    points = np.concatenate([p.points3d for p in layout.pieces])
    floor = TWIST_FLOOR * float(np.linalg.norm(np.ptp(points, axis=0)))
    finite = [p.strip.twist for p in layout.pieces if np.isfinite(p.strip.twist)]
    return max(max(finite, default=0.0), floor, 1e-300)


def twist_srgb(twist, top):
    """sRGB of a strip's twist on the ramp 0 .. top; SINGULAR_SRGB when unbounded."""
    if not np.isfinite(twist):
        return np.asarray(SINGULAR_SRGB, dtype=float)
    return colormap.linear_to_srgb(colormap.ramp(np.array([twist / top]))[0])


def _strip_object(name, piece, twist, top):
    pts = piece.points3d
    me = bpy.data.meshes.new(name)
    me.from_pydata(pts.tolist(), [], piece.triangles.tolist())
    me.update(calc_edges=True)
    rgb = colormap.srgb_to_linear(twist_srgb(twist, top))
    _point_colours(me, "twist", np.tile([*rgb, 1.0], (len(pts), 1)))
    ob = bpy.data.objects.new(name, me)
    ob.color = (*rgb, 1.0)
    ob["freeform_twist"] = float(twist)
    return ob


def write_layout(context, layout, names, label):
    """Write the pages and strips into "Freeform" (replacing an earlier layout of
    ``label``); returns the page objects."""
    scene = context.scene
    collection = results.result_collection(scene)
    for kind in (KIND_PAGE, KIND_STRIP, KIND_FOLDS):
        results.remove_results(scene, label, kind)
    unit = 1.0 / layout.scale  # scene units per mm
    lo = np.min([p.points3d.min(axis=0) for p in layout.pieces], axis=0)
    hi = np.max([p.points3d.max(axis=0) for p in layout.pieces], axis=0)
    pages = []
    x = hi[0] + PAGE_GAP * unit
    for page in layout.pages:
        name = f"{label} page {page.number}"
        origin = np.array([x, lo[1], lo[2]])
        ob = bpy.data.objects.new(name, _page_mesh(name, page, unit, origin))
        collection.objects.link(ob)
        ob["freeform_source"], ob["freeform_kind"] = label, f"{KIND_PAGE}_{page.number}"
        ob["freeform_scale_mm_per_unit"] = float(layout.scale)
        folds = _fold_lines_mesh(f"{name} folds", page, unit, origin)
        if folds is not None:
            lines = bpy.data.objects.new(folds.name, folds)
            collection.objects.link(lines)
            lines["freeform_source"] = label
            lines["freeform_kind"] = f"{KIND_FOLDS}_{page.number}"
        for i, text in enumerate(_label_objects(name, page, unit, origin, collection)):
            # one result per (source, kind): each label its own kind
            text["freeform_source"] = label
            text["freeform_kind"] = f"{KIND_PAGE}_{page.number}_label_{i}"
        pages.append(ob)
        x += (page.width + PAGE_GAP) * unit
    top = twist_scale(layout)
    for number, piece in enumerate(layout.pieces, 1):
        strip = piece.strip
        ob = _strip_object(f"{label} strip {number}", piece, strip.twist, top)
        collection.objects.link(ob)
        ob["freeform_source"], ob["freeform_kind"] = label, f"{KIND_STRIP}_{number}"
        ob["freeform_bound"] = float(strip.bound)
        ob["freeform_surface"] = names[piece.surface_index]
    return pages


def summary_line(layout, tolerance):
    twists = np.array([p.strip.twist for p in layout.pieces])
    singular = int(np.count_nonzero(~np.isfinite(twists)))
    worst = float(twists[np.isfinite(twists)].max(initial=0.0))
    line = (f"{layout.strip_count} strips, {len(layout.pieces)} pieces on "
            f"{len(layout.pages)} page(s); bound {layout.bound:.3g} <= tolerance "
            f"{tolerance:.3g}, worst twist {worst:.3g}")
    if singular:
        line += f" ({singular} pieces where the ruling normal vanishes, e.g. at a pole)"
    line += f", scale {layout.scale:.4g} mm per unit"
    developable = sum(kind == "developable" for kind in layout.rulings)
    line += f"; {developable} of {len(layout.rulings)} strips laid out on developable rulings"
    if layout.moved_tabs:
        line += (f"; {len(layout.moved_tabs)} tab(s) moved to the other side of their seam "
                 "(blocked on the first)")
    if layout.untabbed:
        labels = ", ".join(f"S{seam}" for seam in layout.untabbed)
        line += f"; no room for a tab on either side of seam(s) {labels}"
    return line


def drawing_line(layout):
    """What the files hold beyond the sheets: the cubics' proven distance to the lines."""
    return (f"outlines and folds drawn as cubic Béziers within {layout.drawing_bound:.3g} mm "
            "of the laid-out lines")


def run_layout(context, objects, options, label="Paper Layout"):
    """Compute and write; returns ``(layout, page objects, warnings)``. Nothing is
    written when the layout fails (``LayoutFailure``)."""
    surfaces, names, warnings = layout_input(objects, options)
    with Progress("paper layout", layout_step_count(surfaces) + 1, context=context) as progress:
        layout = drain(layout_steps(surfaces, options, progress))
        pages = write_layout(context, layout, names, label)
        progress.step("sheets")
    return layout, pages, warnings


class _LayoutProperties:
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=0.01, min=1e-9, precision=5, subtype='DISTANCE',
        unit='LENGTH', description="Proven bound on the distance between the surface and "
                                   "its ruled strips, in scene units")
    direction: bpy.props.EnumProperty(name="Rulings", items=DIRECTIONS, default='V')
    sizing: bpy.props.EnumProperty(name="Sizing", items=SIZING, default='SIZE')
    size: bpy.props.FloatProperty(name="Size (mm)", default=150.0, min=1.0,
                                  description="The model's largest side on paper, mm")
    scale: bpy.props.FloatProperty(name="Scale (mm/unit)", default=10.0, min=1e-6,
                                   description="mm on paper per scene unit")
    page: bpy.props.EnumProperty(name="Page", items=PAGES, default='A4')
    page_width: bpy.props.FloatProperty(name="Page Width (mm)", default=210.0, min=20.0)
    page_height: bpy.props.FloatProperty(name="Page Height (mm)", default=297.0, min=20.0)
    margin: bpy.props.FloatProperty(name="Margin (mm)", default=10.0, min=0.0)
    tabs: bpy.props.BoolProperty(name="Tabs", default=True, description="Glue tabs on seams")
    tab_width: bpy.props.FloatProperty(name="Tab Width (mm)", default=5.0, min=0.0)
    chord_tolerance: bpy.props.FloatProperty(
        name="Chord Tolerance", default=0.0, min=0.0, precision=5, subtype='DISTANCE',
        unit='LENGTH', description="Triangulation bound in scene units (0: the tolerance)")
    rulings: bpy.props.EnumProperty(
        name="Developable Rulings", items=RULINGS, default='AUTO',
        description="Lay strips out along developable rulings where they meet the tolerance "
                    "(paper bends without creases), or keep the isoparametric rulings")
    marks: bpy.props.BoolProperty(
        name="Registration Marks", default=False,
        description="Crop marks at the corners of every page's printable area")
    fold_angle: bpy.props.FloatProperty(
        name="Fold Angle (deg)", default=3.0, min=0.01, max=180.0,
        description="Draw a mountain or valley fold where a piece bends at least this much")
    drawing_tolerance: bpy.props.FloatProperty(
        name="Drawing Tolerance (mm)", default=0.05, min=0.002, precision=3,
        description="Cubic Bézier outlines and folds in the files stay this close to the "
                    "laid-out lines")

    def layout_options(self):
        return LayoutOptions(self.tolerance, self.direction, self.sizing, self.size,
                             self.scale, self.page, self.page_width, self.page_height,
                             self.margin, self.tabs, self.tab_width, self.chord_tolerance,
                             self.rulings, self.marks, self.fold_angle,
                             self.drawing_tolerance)


def _surfaces_selected(context):
    return any(o.type == 'SURFACE' for o in context.selected_objects)


class FREEFORM_OT_paper_layout(_LayoutProperties, SteppedOperator, bpy.types.Operator):
    """Lay the selected NURBS surfaces out as paper strips within a proven tolerance"""
    bl_idname = "freeform.paper_layout"
    bl_label = "Paper Layout"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_UVPROJECT'

    @classmethod
    def poll(cls, context):
        if _surfaces_selected(context):
            return True
        cls.poll_message_set("Select a NURBS surface to lay out on paper")
        return False

    def plan(self, context):
        """Steps: the strips, each surface's unrolling, page fitting, seams, packing (Esc
        cancels between them in the UI, ``operators.stepped``), then the sheets."""
        options = self.layout_options()
        surfaces, names, warnings = layout_input(list(context.selected_objects), options)

        def work(progress):
            layout = yield from layout_steps(surfaces, options, progress)
            return lambda context: self._finish(context, layout, names, warnings)
        return Plan("paper layout", layout_step_count(surfaces), work)

    refusals = (LayoutFailure,)
    budget_label = "paper layout"

    def _finish(self, context, layout, names, warnings):
        write_layout(context, layout, names, "Paper Layout")
        for text in warnings:
            self.report({'WARNING'}, text)
        self.report({'INFO'}, summary_line(layout, self.tolerance))
        return {'FINISHED'}


class FREEFORM_OT_export_layout(_LayoutProperties, bpy.types.Operator):
    """Write the paper layout of the selected NURBS surfaces as PDF or SVG at true scale"""
    bl_idname = "freeform.export_layout"
    bl_label = "Export Paper Layout"
    bl_options = {'REGISTER'}
    freeform_icon = 'EXPORT'

    filepath: bpy.props.StringProperty(subtype='FILE_PATH', default="layout.pdf")
    file_format: bpy.props.EnumProperty(
        name="Format", default='PDF',
        items=(('PDF', "PDF", "One file, one page per sheet"),
               ('SVG', "SVG", "One file per sheet, beside the chosen path")))
    filter_glob: bpy.props.StringProperty(default="*.pdf;*.svg", options={'HIDDEN'})

    @classmethod
    def poll(cls, context):
        return _surfaces_selected(context)

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        try:
            layout, _, warnings = compute_layout(list(context.selected_objects),
                                                 self.layout_options())
            path = Path(bpy.path.abspath(self.filepath))
            if self.file_format == 'PDF':
                written = [write_pdf(layout.pages, path.with_suffix(".pdf"))]
            else:
                written = write_svg(layout.pages, path.parent, path.stem)
        except (LayoutFailure, ValueError, OSError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        for text in warnings:
            self.report({'WARNING'}, text)
        self.report({'INFO'}, f"wrote {', '.join(p.name for p in written)}: "
                              + summary_line(layout, self.tolerance) + "; "
                              + drawing_line(layout))
        return {'FINISHED'}


# ------------------------------------------------------------------------ CLI
def _arguments(parser):
    parser.add_argument("--tolerance", type=float, required=True,
                        help="proven strip tolerance, scene units")
    parser.add_argument("--direction", type=str.upper, choices=["U", "V", "AUTO"], default="V")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--scale", type=float, default=None, help="mm on paper per scene unit")
    group.add_argument("--size", type=float, default=None,
                       help="the model's largest side on paper, mm (default 150)")
    parser.add_argument("--page", default="A4",
                        help="A4, Letter, A3 or WIDTHxHEIGHT in mm (default A4)")
    parser.add_argument("--margin", type=float, default=10.0, help="page margin, mm")
    parser.add_argument("--tabs", dest="tabs", action="store_true", default=True)
    parser.add_argument("--no-tabs", dest="tabs", action="store_false")
    parser.add_argument("--tab-width", type=float, default=5.0, help="tab width, mm")
    parser.add_argument("--chord-tolerance", type=float, default=0.0,
                        help="triangulation bound, scene units (default: the tolerance)")
    parser.add_argument("--rulings", type=str.upper, choices=["AUTO", "ISO"], default="AUTO",
                        help="auto: strips on developable rulings where they meet the "
                             "tolerance (default); iso: the isoparametric rulings")
    parser.add_argument("--marks", action="store_true",
                        help="registration (crop) marks at the corners of every page")
    parser.add_argument("--fold-angle", type=float, default=3.0,
                        help="draw folds where a piece bends at least this much, degrees")
    parser.add_argument("--drawing-tolerance", type=float, default=0.05,
                        help="cubic Béziers in the files within this of the lines, mm")
    parser.add_argument("--objects", nargs="+", metavar="NAME",
                        help="surface objects (default: every NURBS surface)")
    parser.add_argument("--files", nargs="+", metavar="PATH",
                        help=".blend files or folders of them, laid out one after another")
    parser.add_argument("--pdf", default=None, metavar="FILE", help="write the sheets here")
    parser.add_argument("--svg", default=None, metavar="DIR", help="one SVG per sheet here")
    parser.add_argument("--out", default=None, help="save the result .blend here")


def _page_option(text):
    key = text.upper()
    if key in ("A4", "LETTER", "A3"):
        return key, 210.0, 297.0
    try:
        width, height = (float(x) for x in key.split("X"))
    except ValueError:
        raise cli.CommandError(f"--page must be A4, Letter, A3 or WIDTHxHEIGHT, got {text!r}")
    return 'CUSTOM', width, height


def _command(args):
    page, width, height = _page_option(args.page)
    options = LayoutOptions(args.tolerance, args.direction,
                            'SCALE' if args.scale is not None else 'SIZE',
                            args.size if args.size is not None else 150.0,
                            args.scale if args.scale is not None else 1.0, page, width, height,
                            args.margin, args.tabs, args.tab_width, args.chord_tolerance,
                            args.rulings, args.marks, args.fold_angle, args.drawing_tolerance)
    for folder, option in ((Path(args.pdf).parent if args.pdf else None, "--pdf"),
                           (Path(args.svg) if args.svg else None, "--svg")):
        if folder is not None and not folder.is_dir():  # check before writing anything
            raise cli.CommandError(f"{option}: no folder {str(folder)!r}")
    files = cli.blend_files(args.files) if args.files else [None]
    for path in files:
        if path is not None:
            try:
                bpy.ops.wm.open_mainfile(filepath=str(path))
            except RuntimeError as error:
                raise cli.CommandError(f"cannot open {str(path)!r}: {error}") from None
        scene = bpy.context.scene
        if args.objects:
            objects = cli.named_objects(args.objects)
        else:
            freeform = results.result_collection(scene)
            objects = [o for o in scene.objects if o.type == 'SURFACE'
                       and o.name not in freeform.objects]
        stem = Path(path).stem if path is not None else "layout"
        try:
            layout, _, warnings = run_layout(bpy.context, objects, options)
        except LayoutFailure as error:
            raise cli.CommandError(f"{path or 'scene'}: {error}") from None
        for text in warnings:
            print(f"freeform: warning: {text}")
        print(f"freeform: {summary_line(layout, options.tolerance)}", flush=True)
        try:
            if args.pdf:
                pdf = Path(args.pdf)
                if len(files) > 1:
                    pdf = pdf.with_name(f"{pdf.stem}_{stem}{pdf.suffix or '.pdf'}")
                print(f"freeform: wrote {write_pdf(layout.pages, pdf)}")
            if args.svg:
                for item in write_svg(layout.pages, Path(args.svg), stem):
                    print(f"freeform: wrote {item}")
            if args.pdf or args.svg:
                print(f"freeform: {drawing_line(layout)}")
        except (ValueError, OSError) as error:
            raise cli.CommandError(str(error)) from None
    if args.out:
        bpy.ops.wm.save_as_mainfile(filepath=args.out)
        print(f"freeform: wrote {args.out}")
    return cli.EXIT_OK


classes = (FREEFORM_OT_paper_layout, FREEFORM_OT_export_layout)
cli_commands = (
    cli.Command("layout", "paper craft: ruled strips within a proven tolerance, unrolled, "
                "tabbed and packed; writes PDF / SVG at true scale", _arguments, _command),
)


# ----------------------------------------------------------------------- demo
SPHERE_TOLERANCE = 0.01  # Fig. 5.11 and the peer's figure: 1 % of the radius
TEAPOT_TOLERANCE_OF_DIAGONAL = 0.01
TOP = Vector((0.0, -0.08, 1.0)).normalized()
DETAIL_MM = 40.0  # half the width of the sheet detail render, mm on paper


class FrameBox:
    """A box for the camera to fit (what ``rendering.frame_camera`` reads of an object:
    ``matrix_world`` and the eight ``bound_box`` corners), centred at ``centre``."""

    def __init__(self, centre, half):
        self.matrix_world = Matrix.Translation(Vector(centre))
        self.bound_box = [(sx * half[0], sy * half[1], sz * half[2])
                          for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]


def _layout_step(run, name, objects, options, label):
    layout, names, warnings = compute_layout(objects, options)
    pages = write_layout(run.context, layout, names, label)
    strips = [ob for ob in bpy.data.objects if ob.get("freeform_source") == label
              and str(ob.get("freeform_kind", "")).startswith("paper_strip")]
    run.summary[f"{name}_layout"] = {
        "strips": layout.strip_count, "pieces": len(layout.pieces), "pages": len(layout.pages),
        "bound": layout.bound, "tolerance": options.tolerance, "twist": layout.twist,
        "chord_bound": layout.chord_bound, "edge_error": layout.edge_error,
        "scale_mm_per_unit": layout.scale, "warnings": warnings}

    def write_files(path):
        pdf = write_pdf(layout.pages, path.with_name(f"{name}_layout.pdf"))
        return [pdf, *write_svg(layout.pages, path.parent, f"{name}_layout")]

    top = twist_scale(layout)
    key = [("twist 0: developable", twist_srgb(0.0, top)),
           (f"twist {top:.2g}", twist_srgb(top, top))]
    if not np.isfinite(layout.twist):
        key.append(("ruling normal vanishes (pole)", SINGULAR_SRGB))
    title = f"{layout.strip_count} strips, bound {layout.bound:.3g}, tolerance {options.tolerance:.3g}"
    run.add_view(f"{name}_strips", strips, title=title, key=key)
    labels = [ob for ob in bpy.data.objects if ob.get("freeform_source") == label
              and "_label_" in str(ob.get("freeform_kind", ""))]
    fold_lines = [ob for ob in bpy.data.objects if ob.get("freeform_source") == label
                  and str(ob.get("freeform_kind", "")).startswith(KIND_FOLDS)]
    sheet_key = [("piece", PIECE_SRGB), ("glue tab", TAB_SRGB),
                 ("mountain fold", MOUNTAIN_SRGB), ("valley fold", VALLEY_SRGB),
                 ("piece number, seam label", LABEL_SRGB)]
    run.add_view(f"{name}_sheets", pages + fold_lines + labels, direction=TOP,
                 after=write_files, flat=True,
                 title=f"{len(layout.pages)} {options.page} sheet(s), "
                       f"{layout.scale:.3g} mm per unit", key=sheet_key)
    # a detail of sheet 1 around a piece number, where the 3 mm labels read
    first = [ob for ob in labels if ob.name.startswith(f"{label} page 1 piece")]
    if first:
        half = DETAIL_MM / layout.scale  # scene units
        window = FrameBox(first[0].location, (half, 0.75 * half, 0.0))
        run.add_view(f"{name}_sheet_detail", [pages[0]] + fold_lines + labels,
                     direction=TOP, flat=True, frame=[window], key=sheet_key,
                     title=f"sheet 1, {2 * DETAIL_MM:g} mm wide detail at piece "
                           f"{first[0].data.body}")


def sphere_layout(run):
    """The unit sphere (9×5 rational quadratic) at 1 % of its radius, bands along v."""
    collection = bpy.data.collections[SAMPLES_COLLECTION]
    obj = convert.surface_object_from_spline("Sphere", [sphere()], collection=collection)
    obj.location = (-7.0, 6.0, 1.0)
    run.context.view_layer.update()
    options = LayoutOptions(SPHERE_TOLERANCE, direction='V', size=100.0)
    _layout_step(run, "sphere", [obj], options, "Sphere Layout")


def teapot_layout(run):
    """The teapot at 1 % of its bounding-box diagonal, the ruling direction per patch."""
    teapot, splines = run.sources["Teapot"]
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in splines])
    tolerance = TEAPOT_TOLERANCE_OF_DIAGONAL * float(np.linalg.norm(np.ptp(pts, axis=0)))
    options = LayoutOptions(tolerance, direction='AUTO', size=150.0)
    _layout_step(run, "teapot", [teapot], options, "Teapot Layout")


demo_steps = (sphere_layout, teapot_layout)
