"""Toolpath results in the "Freeform" collection (``freeform.toolpath``):

- "<source> toolpath": the cutting passes, one spline per pass, either the exact tool-tip
  curves (NURBS: the offset's isocurve moved down by r, ``core.toolpath.tip_curve``) or
  their flattenings within the chord tolerance (POLY). Spline ``material_index`` k of
  ``ORDER_BUCKETS`` says when the pass is cut (first passes dark, last bright: the
  "Freeform Toolpath Order k" materials), so Solid shading with the Material colour
  shows the order. The run's numbers are its custom properties (see ``properties``).
- "<source> toolpath links": every non-cutting move (surface links, retract, rapid,
  plunge) as one POLY curve.
- "<source> toolpath tool": the ball-end tool (ball and shaft) at the start of the first
  pass;
- "<source> toolpath stock" (when simulated): the milled height field as a mesh coloured
  by the material left along the normal (``scallop`` attribute; 0 to the scallop height,
  or to the largest simulated scallop in spacing mode), outside the milled area grey,
  gouges below the range; with the legend properties of ``ui.legend``;
- "<source> toolpath roughing" (with roughing): the flat end mill's layer loops as one
  POLY curve (tool tips), its numbers as custom properties.
"""
import json

import numpy as np

import bpy

from ..core import colormap
from ..core.spline import basis
from ..core.toolpath import tip_curve
from . import convert, results

ORDER_BUCKETS = 8
ORDER_MATERIAL = "Freeform Toolpath Order {}"
PASS_SAMPLES = 48  # display samples per pass at least (Blender's resolution_u per span)
KINDS = ("toolpath", "toolpath links", "toolpath tool", "toolpath stock",
         "toolpath roughing")


def order_materials():
    """The materials of the order buckets (created once; viewport colours from the
    sequential ramp, linear RGB)."""
    made = []
    colours = colormap.ramp(np.linspace(0.0, 1.0, ORDER_BUCKETS))
    for k, rgb in enumerate(colours):
        name = ORDER_MATERIAL.format(k)
        mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
        mat.diffuse_color = (*rgb, 1.0)
        made.append(mat)
    return made


def ordered_cuts(toolpath):
    """The cut moves in cutting order (``move.cut`` is the Pass it came from)."""
    return [m for m in toolpath.moves if m.kind == "cut"]


def _pass_splines(plan):
    """The exact tool-tip curve of every pass, in cutting order."""
    return [tip_curve(m.cut, plan.info) for m in ordered_cuts(plan.toolpath)]


def display_resolution(splines, samples=PASS_SAMPLES, most=12):
    """Blender ``resolution_u`` (samples per knot span) per curve: about ``samples`` per
    curve, at least 2 per span. The exact offsets' isocurves have many short spans, and a
    fixed 12 per span (Blender's default) made millions of vertices once bevelled."""
    spans = np.array([len(basis.breakpoints(s.knots[0], s.orders[0])) - 1 for s in splines])
    return np.clip(-(-samples // np.maximum(spans, 1)), 2, most)


def properties(plan):
    """The custom properties of the passes object: counts, lengths (scene units), time
    (seconds at the feeds), the guaranteed spacing and the offset bound."""
    tp, info = plan.toolpath, plan.info
    props = {
        "freeform_passes": len(ordered_cuts(tp)),
        "freeform_retracts": tp.retracts,
        "freeform_cutting_length": tp.length("cut"),
        "freeform_link_length": tp.length("link"),
        "freeform_air_length": tp.air_length,
        "freeform_time_s": tp.time,
        "freeform_delta": info["delta"],
        "freeform_max_spacing": info["max_spacing"],
        "freeform_offset_bound": info["offset_bound"],
        "freeform_chord_tolerance": info["chord_tol"],
        "freeform_tool_radius": info["radius"],
        "freeform_safe_height": tp.safe_height,
        "freeform_directions": "".join(info["directions"]),
        "freeform_sources": [o.name for o in plan.objects],
        "freeform_toolpath_options": json.dumps(plan.options.to_dict()),
    }
    if "unreachable_share" in info:  # the manufacturing offset Ô (core.toolpath.clearance)
        props.update(freeform_clearance_bound=info["clearance_bound"],
                     freeform_unreachable_share=info["unreachable_share"],
                     freeform_unreachable_shares=list(info["unreachable_shares"]),
                     freeform_removed_length=info["removed_length"],
                     freeform_extended_length=float(sum(info["extension_lengths"].values())))
    if "scallop" in info:
        props["freeform_scallop"] = info["scallop"]
        props["freeform_curvature_bound"] = info["curvature_bound"]
    sim = plan.simulation
    if sim is not None:
        props.update(freeform_sim_max_scallop=sim.max_scallop,
                     freeform_sim_max_gouge=sim.max_gouge,
                     freeform_sim_gouge_share=sim.gouge_share, freeform_sim_cell=sim.cell,
                     freeform_sim_grid_tolerance=sim.grid_tolerance)
    return props


def write_stock(plan, source):
    """The simulated stock mesh (see the module docstring), or None."""
    sim = plan.simulation
    if sim is None:
        return None
    top = plan.info.get("scallop", sim.max_scallop) or 1.0
    values = np.nan_to_num(sim.remaining, nan=0.0).T  # (nx, ny) like the points
    colours = colormap.map_values(values, undefined=~sim.milled.T, value_range=(0.0, top))
    stock = convert.mesh_object_from_grid(
        f"{source.name} toolpath stock", sim.points(),
        {"freeform_color": colours.rgba.astype(float), "scallop": values},
        source=source, kind="toolpath stock")
    for key, value in {
        "freeform_legend": True, "freeform_color_range": [0.0, float(top)],
        "freeform_range": [float(np.nanmin(sim.remaining)), sim.max_scallop],
        "freeform_value_kind": "sequential", "freeform_unit": "",
        "freeform_label": "Remaining scallop (scene units)", "freeform_range_mode": "USER",
        "freeform_max_scallop": sim.max_scallop, "freeform_max_gouge": sim.max_gouge,
        "freeform_gouge_share": sim.gouge_share, "freeform_cell": sim.cell,
        "freeform_grid_tolerance": sim.grid_tolerance}.items():
        stock[key] = value
    return stock


def tool_grid(radius, start, shaft=4.0, segments=24):
    """(n, segments, 3) points of a ball-end tool with its tip at ``start``: a
    hemisphere of ``radius`` and a shaft of ``shaft`` radii, revolved about z."""
    polar = np.linspace(0.0, 0.5 * np.pi, 9)
    profile_r = np.r_[radius * np.sin(polar), radius]
    profile_z = np.r_[radius * (1.0 - np.cos(polar)), radius * (1.0 + shaft)]
    angle = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    x = profile_r[:, None] * np.cos(angle)[None]
    y = profile_r[:, None] * np.sin(angle)[None]
    z = np.broadcast_to(profile_z[:, None], x.shape)
    return np.stack([x, y, z], -1) + np.asarray(start, float)


def write_toolpath(plan, curves='NURBS'):
    """Write the passes, links, tool and simulated stock of a plan (see the module
    docstring); returns them (the stock None when not simulated). Called only after the
    whole plan was computed."""
    source = plan.objects[0]
    name = f"{source.name} toolpath"
    if curves == 'NURBS':
        splines = _pass_splines(plan)
        passes = convert.curve_object_from_splines(name, splines, source=source,
                                                   kind="toolpath",
                                                   resolution=display_resolution(splines))
    else:
        passes = convert.polyline_curve_object(name, [m.points for m in ordered_cuts(
            plan.toolpath)], source=source, kind="toolpath")
    materials = passes.data.materials
    materials.clear()
    for mat in order_materials():
        materials.append(mat)
    count = len(passes.data.splines)
    bucket = (np.arange(count) * ORDER_BUCKETS) // max(count, 1)
    for sp, k in zip(passes.data.splines, bucket):
        sp.material_index = int(k)
    for key, value in properties(plan).items():
        passes[key] = value
    air = [m.points for m in plan.toolpath.moves if m.kind != "cut" and len(m.points) > 1]
    links = convert.polyline_curve_object(f"{name} links", air, source=source,
                                          kind="toolpath links")
    first = ordered_cuts(plan.toolpath)[0].points[0]
    tool = convert.mesh_object_from_grid(f"{name} tool", tool_grid(plan.info["radius"], first),
                                         cyclic=(False, True), source=source,
                                         kind="toolpath tool")
    stock = write_stock(plan, source)
    if stock is None:
        results.remove_results(bpy.context.scene, source.name, "toolpath stock")
    if plan.roughing is not None:
        rough = convert.polyline_curve_object(
            f"{name} roughing", [m.points for m in plan.roughing.moves if m.kind == "cut"],
            source=source, kind="toolpath roughing")
        for key, value in {"freeform_rough_layers": len(plan.roughing.layers),
                           "freeform_rough_cutting_length": plan.roughing.length("cut"),
                           "freeform_rough_air_length": plan.roughing.air_length,
                           "freeform_rough_allowance": plan.roughing.allowance,
                           "freeform_rough_model_bound": plan.roughing.tessellation_bound,
                           "freeform_rough_links": json.dumps(plan.roughing.links),
                           }.items():
            rough[key] = value
    else:
        results.remove_results(bpy.context.scene, source.name, "toolpath roughing")
    return passes, links, tool, stock
