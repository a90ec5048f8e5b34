"""Writing analysis meshes: colours, POINT attributes, the result object's custom
properties and the shared material; part of the analysis meshes, see ``analysis_mesh``.

Mesh layout (per spline, then concatenated): grid vertex ``iu * n_v + iv`` (v fastest, as
``convert.grid_faces``), quads between neighbours; cyclic directions keep their seam
vertices twice (each copy has its own parameter). The mesh holds world coordinates with an
identity transform (it does not follow the source; Live re-analyses on a move). POINT
attributes:

- ``<property id lower>``: FLOAT, the raw value in scene units (INT class for TRICHOTOMY:
  0 flat, 1 convex, 2 concave, 3 saddle, -1 undefined); 0 at undefined points, ±FLT_MAX
  where the value is infinite (e.g. MIN_RADIUS on a plane); never NaN or inf;
- ``freeform_uv``: FLOAT2 (u, v) in Blender's own parameters of the spline;
- ``freeform_color``: FLOAT_COLOR (linear), active and render colour;
- ``freeform_undefined``: BOOLEAN, True where ‖n̂‖ = 0 (poles, collapsed edges);
- ``freeform_spline``: INT, index of the source spline.

Result object custom properties: ``freeform_source``, ``freeform_kind`` ("analysis"),
``freeform_property``, ``freeform_unit``, ``freeform_range`` ([lo, hi] of the exact
bounds over the whole surface, ±inf when unbounded; joined with the samples, see
``stored_range``), ``freeform_enclosure`` (the bare enclosure), ``freeform_range_bounded``,
``freeform_range_tight``, ``freeform_sampled_range`` (defined samples), ``freeform_color_range``
(what the colours span), ``freeform_range_mode``, ``freeform_undefined`` (count),
``freeform_options`` (JSON, for Live), and for DEVELOPABILITY ``freeform_developable``,
``freeform_developability_residual``. For TRICHOTOMY ``freeform_range`` is the range of
|L| (eq. 4.10), whose sign defines the classes.
"""
import numpy as np

import bpy

from ..core import colormap
from ..core.analysis import PROPERTIES
from . import convert, results

KIND = "analysis"
COLOR_ATTR = "freeform_color"
UV_ATTR = "freeform_uv"
UNDEFINED_ATTR = "freeform_undefined"
SPLINE_ATTR = "freeform_spline"
MATERIAL_NAME = "Freeform Analysis"
FLT_MAX = float(np.finfo(np.float32).max)


def attribute_name(prop_id):
    return prop_id.lower()


# ------------------------------------------------------------------ colours
def color_range(analysis):
    """(lo, hi) of the colour map, or None for Auto (robust percentiles)."""
    mode = analysis.options.range_mode
    if analysis.spec.kind == "categorical" or mode == "AUTO":
        return None
    if mode == "USER":
        return (float(analysis.options.range_min), float(analysis.options.range_max))
    lo, hi = analysis.true_range
    if np.isnan(lo) or np.isnan(hi):  # every spline degenerate (warned per spline)
        return analysis.sampled_range()
    if not (np.isfinite(lo) and np.isfinite(hi)):
        analysis.warnings.append(
            f"{analysis.source}: the exact range [{lo:g}, {hi:g}] is unbounded; colours "
            "use the sampled range")
        return analysis.sampled_range()
    return (lo, hi)


def colors(analysis):
    """``colormap.ColorResult`` for the analysis in mesh vertex order."""
    vals, undef = analysis.values()
    return colormap.map_values(vals, undef, analysis.spec.kind, color_range(analysis))


def attribute_values(analysis):
    """The property attribute: int32 classes or float32 values; 0 (-1 for classes) where
    undefined, ±FLT_MAX where infinite; never NaN or inf."""
    vals, undef = analysis.values()
    if analysis.spec.kind == "categorical":
        return np.where(undef, -1, vals).astype(np.int32)
    out = np.where(undef, 0.0, vals.astype(float))
    out = np.nan_to_num(out, nan=0.0, posinf=FLT_MAX, neginf=-FLT_MAX)
    return np.clip(out, -FLT_MAX, FLT_MAX).astype(np.float32)


def mesh_arrays(analysis):
    """Vertices (V, 3), quads (F, 4) and per-vertex attributes of the joined grids."""
    points, faces, uvs, index = [], [], [], []
    offset = 0
    for i, sample in enumerate(analysis.samples):
        nu, nv = sample.shape
        points.append(sample.points.reshape(-1, 3))
        if nu > 1 and nv > 1:
            faces.append(convert.grid_faces(nu, nv) + offset)
        U, V = np.meshgrid(sample.us, sample.vs, indexing="ij")
        uvs.append(np.stack([U.ravel(), V.ravel()], axis=-1))
        index.append(np.full(nu * nv, i, dtype=np.int32))
        offset += nu * nv
    faces = np.concatenate(faces) if faces else np.zeros((0, 4), dtype=np.int64)
    return np.concatenate(points), faces, np.concatenate(uvs), np.concatenate(index)


# ------------------------------------------------------------------ Blender mesh
def write_positions(me, vertices):
    """Vertex positions through the ``position`` attribute (a contiguous copy; about 100x
    faster than ``vertices.foreach_set("co")``)."""
    flat = np.ascontiguousarray(vertices, dtype=np.float32).ravel()
    position = me.attributes.get("position")
    if position is not None:
        position.data.foreach_set("vector", flat)
    else:  # pragma: no cover - Blender < 3.5
        me.vertices.foreach_set("co", flat)


def new_mesh(name, vertices, faces):
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(vertices))
    write_positions(me, vertices)
    if len(faces):
        corners = faces.shape[1]
        me.loops.add(faces.size)
        me.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
        me.polygons.add(len(faces))
        me.polygons.foreach_set("loop_start", np.arange(0, faces.size, corners, dtype=np.int32))
    me.update(calc_edges=True)
    return me


def set_attribute(me, name, data_type, values, field_name):
    attr = me.attributes.get(name)
    if attr is None or attr.data_type != data_type or attr.domain != 'POINT':
        if attr is not None:
            me.attributes.remove(attr)
        attr = me.attributes.new(name=name, type=data_type, domain='POINT')
    attr.data.foreach_set(field_name, values.ravel())
    return attr


def write_colors(me, rgba):
    """The ``freeform_color`` attribute, made the active and render colour."""
    rgba = np.ascontiguousarray(rgba, dtype=np.float32).reshape(-1, 4)
    attr = me.color_attributes.get(COLOR_ATTR)
    if attr is None:
        attr = me.color_attributes.new(name=COLOR_ATTR, type='FLOAT_COLOR', domain='POINT')
    attr.data.foreach_set("color", rgba.ravel())
    colors_ = me.color_attributes
    if colors_.active_color_name != COLOR_ATTR:
        colors_.active_color = attr
    index = colors_.find(COLOR_ATTR)
    if colors_.render_color_index != index:
        colors_.render_color_index = index
    return attr


def write_attributes(me, analysis, coloured, positions=None):
    """Every analysis attribute of ``me`` (same vertex count); ``positions`` (V, 3) are
    written too when given. ``foreach_set`` only."""
    if positions is not None:
        write_positions(me, positions)
    name = attribute_name(analysis.prop_id)
    values = attribute_values(analysis)
    data_type = 'INT' if values.dtype.kind == "i" else 'FLOAT'
    # a previous analysis of another property: drop its value attribute
    for other in list(PROPERTIES):
        other_name = attribute_name(other)
        if other_name != name and me.attributes.get(other_name) is not None:
            me.attributes.remove(me.attributes[other_name])
    set_attribute(me, name, data_type, values, "value")
    _, undef = analysis.values()
    set_attribute(me, UNDEFINED_ATTR, 'BOOLEAN', undef.astype(bool), "value")
    write_colors(me, coloured.rgba)
    if positions is not None:
        me.update()


def stored_range(analysis):
    """``freeform_range``: the exact enclosure (``true_range``) joined with the sampled
    values. The enclosure and the pointwise evaluation round differently (a few ulps; up
    to ~1e-8 relative next to poles, see core.analysis.properties), so a sample may land an ulp
    outside; the join keeps the promise that the range holds every written value."""
    lo, hi = analysis.true_range
    if analysis.spec.kind == "categorical":
        return float(lo), float(hi)
    s_lo, s_hi = analysis.sampled_range()
    vals, undef = analysis.values()
    if np.any(~undef):
        lo, hi = min(lo, s_lo), max(hi, s_hi)
    return float(lo), float(hi)


def _set_range_properties(ob, analysis, coloured):
    lo, hi = stored_range(analysis)
    # undefined (every spline degenerate): no range is stored, never NaN
    undefined = bool(np.isnan(lo) or np.isnan(hi))
    ob["freeform_range_undefined"] = undefined
    for key in ("freeform_enclosure", "freeform_range"):
        if undefined and key in ob:
            del ob[key]
    if not undefined:
        ob["freeform_enclosure"] = [float(x) for x in analysis.true_range]
        ob["freeform_range"] = [float(lo), float(hi)]
    ob["freeform_property"] = analysis.prop_id
    ob["freeform_label"] = analysis.spec.label
    ob["freeform_unit"] = analysis.spec.unit
    ob["freeform_value_kind"] = analysis.spec.kind
    ob["freeform_range_bounded"] = bool(analysis.bounded)
    ob["freeform_range_tight"] = bool(analysis.tight)
    ob["freeform_range_excludes_poles"] = bool(analysis.excluded)
    ob["freeform_range_stale"] = False
    ob["freeform_sampled_range"] = list(analysis.sampled_range())
    ob["freeform_color_range"] = [float(coloured.lo), float(coloured.hi)]
    ob["freeform_range_mode"] = analysis.options.range_mode
    ob["freeform_undefined"] = int(coloured.n_undefined)
    ob["freeform_options"] = analysis.options.to_json()
    verdict = analysis.developable()
    if verdict is not None:
        ob["freeform_developable"] = bool(verdict)
        ob["freeform_developability_residual"] = float(max(v.residual for v in analysis.verdicts))
    else:
        for key in ("freeform_developable", "freeform_developability_residual"):
            if key in ob:
                del ob[key]


def result_name(source_name):
    return f"{source_name} analysis"


def create_result(context, analysis):
    """A new analysis mesh object replacing the source's previous one (see
    ``results.replace_result``): attributes, colours, material and custom properties."""
    vertices, faces, uvs, index = mesh_arrays(analysis)
    coloured = colors(analysis)
    name = result_name(analysis.source)
    me = new_mesh(name, vertices, faces)
    set_attribute(me, UV_ATTR, 'FLOAT2', uvs.astype(np.float32), "vector")
    set_attribute(me, SPLINE_ATTR, 'INT', index, "value")
    write_attributes(me, analysis, coloured)
    me.materials.append(analysis_material())
    ob = bpy.data.objects.new(name, me)
    results.result_collection(context.scene).objects.link(ob)
    results.replace_result(context.scene, analysis.source, KIND, ob)
    _set_range_properties(ob, analysis, coloured)
    return ob


def update_result(ob, analysis, positions=True):
    """Rewrite an existing analysis object in place (Live): attributes through
    ``foreach_set`` when the vertex count is unchanged, else a new mesh datablock."""
    coloured = colors(analysis)
    me = ob.data
    if len(me.vertices) != analysis.n_vertices:
        vertices, faces, uvs, index = mesh_arrays(analysis)
        new = new_mesh(me.name, vertices, faces)
        set_attribute(new, UV_ATTR, 'FLOAT2', uvs.astype(np.float32), "vector")
        set_attribute(new, SPLINE_ATTR, 'INT', index, "value")
        write_attributes(new, analysis, coloured)
        new.materials.append(analysis_material())
        ob.data = new
        if me.users == 0:
            bpy.data.meshes.remove(me)
    else:
        pts = np.concatenate([s.points.reshape(-1, 3) for s in analysis.samples]) if positions else None
        write_attributes(me, analysis, coloured, pts)
    _set_range_properties(ob, analysis, coloured)
    return coloured


# ------------------------------------------------------------------ display
def analysis_material():
    """The shared material that renders ``freeform_color`` (ShaderNodeVertexColor ->
    Principled Base Color), for Cycles/EEVEE renders; Workbench uses the attribute
    directly (colour type Attribute)."""
    mat = bpy.data.materials.get(MATERIAL_NAME)
    if mat is not None and mat.get("freeform_material"):
        return mat
    mat = bpy.data.materials.new(MATERIAL_NAME)
    mat["freeform_material"] = True
    if mat.node_tree is None:  # Blender < 5.0 creates the tree on demand
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
    if bsdf is None:
        bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
        out = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"), None)
        if out is None:
            out = tree.nodes.new("ShaderNodeOutputMaterial")
        tree.links.new(bsdf.outputs[0], out.inputs["Surface"])
    attr = tree.nodes.new("ShaderNodeVertexColor")
    attr.layer_name = COLOR_ATTR
    attr.location = (bsdf.location.x - 260, bsdf.location.y)
    tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    if "Roughness" in bsdf.inputs:
        bsdf.inputs["Roughness"].default_value = 0.6
    mat.diffuse_color = (0.8, 0.8, 0.8, 1.0)
    return mat


def show_attribute_colors(screens):
    """Solid shading colour type Attribute in every 3D viewport of ``screens``."""
    for screen in screens:
        for area in screen.areas:
            if area.type != 'VIEW_3D':
                continue
            for space in area.spaces:
                if space.type == 'VIEW_3D':
                    space.shading.color_type = 'VERTEX'

