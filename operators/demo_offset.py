"""Demo steps for offsets (thesis ch. 3): the teapot offset for ball-end milling and a
trimmed curve offset, each with its guaranteed bound recorded in the demo summary."""
import numpy as np

import bpy
from mathutils import Vector

from .. import core
from . import convert
from .offset import offset_objects

TEAPOT_DISTANCE = 0.15  # outwards: core.samples.teapot() has S_u x S_v pointing out
TEAPOT_TOLERANCE = 1e-3
CURVE_DISTANCE = 2.2  # well above the smallest radius of curvature (~1.0): a 0.9 x 0.36 loop
CURVE_TOLERANCE = 1e-4


def wave_curve():
    """A planar cubic with tight bends (smallest radius ~1.0): its offset at
    CURVE_DISTANCE forms loops on the inner side of the bends (local loops, Fig. 3.10)
    that trimming cuts away."""
    t = np.linspace(0.0, 1.0, 10)
    ctrl = np.stack([8.0 * t, 0.9 * np.sin(9.0 * t), np.zeros_like(t)], axis=-1)
    knots = core.basis.uniform_knots(0.0, 1.0, 4, len(t))
    return core.Spline([knots], ctrl)


# sRGB colours of the offset renders: the source light, results saturated and distinct
SOURCE_SRGB = (0.92, 0.92, 0.95)
OFFSET_SRGB = (0.20, 0.55, 1.00)
LOOPS_SRGB = (1.00, 0.35, 0.20)
TRIMMED_SRGB = (0.25, 0.85, 0.35)


def _thicken(obj, depth=0.05):
    obj.data.bevel_depth = depth  # curves render only with a bevel


def teapot_offset(run):
    """Offset the teapot outwards (every patch, S_u x S_v) and render it over the source."""
    source = run.sources["Teapot"][0]
    summaries, warnings = offset_objects(run.context, [source], TEAPOT_DISTANCE,
                                         TEAPOT_TOLERANCE)
    summary = summaries[0]
    run.summary["teapot_offset"] = {k: summary[k] for k in ("bound", "control_points")}
    run.summary["teapot_offset"].update(distance=TEAPOT_DISTANCE, tolerance=TEAPOT_TOLERANCE,
                                        warnings=warnings)
    result = bpy.data.objects[summary["result"]]
    run.add_view("teapot_offset", [source, result], xray=0.45,
                 colors={source.name: (1.0, 0.62, 0.25), result.name: OFFSET_SRGB},
                 title=f"offset d = {TEAPOT_DISTANCE:g}, bound {summary['bound']:.2e}",
                 key=[("source (teapot)", (1.0, 0.62, 0.25)),
                      (f"offset, error below {TEAPOT_TOLERANCE:g}",
                       OFFSET_SRGB)])


def trimmed_curve_offset(run):
    """A wavy planar curve with its raw offset (loops) and, beside it, its trimmed offset."""
    collection = bpy.data.collections["Samples"]
    curve = convert.curve_object_from_splines("Wave Curve", [wave_curve()], collection=collection)
    curve.location = (0.0, -9.0, 0.0)
    run.context.view_layer.update()  # matrix_world follows the location only after this
    _thicken(curve)
    raw, _ = offset_objects(run.context, [curve], CURVE_DISTANCE, CURVE_TOLERANCE, trim=False,
                            kind="raw_offset")
    raw_obj = bpy.data.objects[raw[0]["result"]]
    trimmed, _ = offset_objects(run.context, [curve], CURVE_DISTANCE, CURVE_TOLERANCE, trim=True)
    trimmed_obj = bpy.data.objects[trimmed[0]["result"]]
    for obj in (raw_obj, trimmed_obj):  # already in world space, like every offset result
        _thicken(obj)
    run.summary["trimmed_curve_offset"] = {
        "bound": trimmed[0]["bound"], "pieces": trimmed[0]["pieces"],
        "control_points": trimmed[0]["control_points"], "distance": CURVE_DISTANCE,
        "tolerance": CURVE_TOLERANCE}
    top = Vector((0.0, -0.25, 1.0)).normalized()
    title = f"curve offset d = {CURVE_DISTANCE:g}"
    run.add_view("curve_offset_raw", [curve, raw_obj], direction=top, title=title,
                 colors={curve.name: SOURCE_SRGB, raw_obj.name: LOOPS_SRGB},
                 key=[("source curve", SOURCE_SRGB), ("raw offset, with loops", LOOPS_SRGB)])
    run.add_view("curve_offset_trimmed", [curve, trimmed_obj], direction=top, title=title,
                 colors={curve.name: SOURCE_SRGB, trimmed_obj.name: TRIMMED_SRGB},
                 key=[("source curve", SOURCE_SRGB),
                      (f"trimmed offset, {trimmed[0]['pieces']} pieces", TRIMMED_SRGB)])


DEMO_STEPS = [teapot_offset, trimmed_curve_offset]
