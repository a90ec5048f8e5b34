"""``freeform.offset``: offset surfaces and planar curves with a guaranteed error (ch. 3).

Reads the selected NURBS surfaces and curves in world space (the distance is in scene
units, so the object's scale must be applied first), offsets every spline with
``core.offset`` (Alg. 3.1 refinement or Alg. 3.2 perturbation; a linear distance ramp
along u or v is the variable distance of sec. 3.3, Fig. 3.9), and writes
"<source> offset" into the "Freeform" collection as a NURBS object exact in shape. Surface
offsets are checked for self-intersection (eq. 3.9): the fold boundaries go into
"<source> offset folds" and the user is warned. Curve offsets can be trimmed of their
loops (sec. 3.4). The source objects are never modified.
"""
import bpy
import numpy as np
from mathutils import Vector

from ..core.spline import Spline, basis
from ..core.offset import OffsetError, distance_function, offset_self_intersection, trimmed_offset
from ..core.offset import offset as core_offset
from . import cli, convert, limits, results, selection
from .demo_scene import SAMPLES_COLLECTION
from . import bezier_output
from .bezier_output import BezierOutput, write_results_as_bezier
from .progress import Progress
from .stepped import Plan, SteppedOperator, drain

RAMPS = (
    ('NONE', "Constant", "The same distance everywhere"),
    ('U', "Ramp along U", "Distance changes linearly from Distance to Distance End along u"),
    ('V', "Ramp along V", "Distance changes linearly from Distance to Distance End along v"),
)
METHODS = (
    ('REFINE', "Refine", "Alg. 3.1: insert knots where the error bound exceeds the tolerance"),
    ('PERTURB', "Perturb", "Alg. 3.2: move control points by their node error first, then refine"),
)


class OffsetFailure(ValueError):
    """One spline could not be offset; the message names the object and spline."""


def offset_spline(spline, label, distance, tolerance, method='REFINE', trim=False):
    """``(pieces, bound, folds)`` for one spline: the offset (several pieces when a curve is
    trimmed), its guaranteed bound, and the self-intersection report for surfaces."""
    how = method.lower()
    try:
        if spline.nvar == 1 and trim:
            pieces, bound = trimmed_offset(spline, distance, tolerance, method=how)
            return pieces, bound, None
        off, bound = core_offset(spline, distance, tolerance, method=how)
    except (ValueError, OffsetError) as error:
        raise OffsetFailure(f"{label}: {error}") from None
    except limits.WorkBudgetExceeded as error:
        raise OffsetFailure(limits.refusal(
            error, f"{label}: offset at tolerance {tolerance:g}",
            _coarser(spline, tolerance, error.needed,
                     pairs="piece pairs" in str(error)))) from None
    try:
        folds = offset_self_intersection(spline, off) if spline.nvar == 2 else None
    except limits.WorkBudgetExceeded as error:
        raise OffsetFailure(limits.refusal(error, f"{label}: self-intersection test")) from None
    return [off], bound, folds


def _coarser(spline, tolerance, needed, pairs=False):
    """What a coarser tolerance would need: the offset error falls as h² (Alg. 3.1), so
    the pieces per direction scale as tol^(-1/2) and a step's size as tol^(-nvar/2);
    the trimming's all-pairs start (``pairs``) grows with the square of the pieces."""
    if not needed:
        return "; raise the tolerance"
    factor = 100.0
    smaller = needed / factor ** (spline.nvar / 2.0 * (2 if pairs else 1))
    return (f"; a tolerance of {tolerance * factor:g} needs about "
            f"{limits.budget.format_bytes(smaller)}")


FLT_MAX = float(np.finfo(np.float32).max)  # what a float property turns inf into


def _finite(value):
    return bool(np.isfinite(value)) and abs(value) < FLT_MAX


def check_numbers(distance, tolerance, distance_end=None):
    """Refuse NaN, inf (or the FLT_MAX a float property stores for it) and a tolerance
    that is not positive: never clamped."""
    for name, value in (("distance", distance), ("distance end", distance_end)):
        if value is not None and not _finite(value):
            raise OffsetFailure(f"{name} must be a finite number, got {value}")
    if not (_finite(tolerance) and tolerance > 0):
        raise OffsetFailure(f"tolerance must be a positive finite number, got {tolerance}")


def _polylines(contours):
    """uv polylines of a ``core.solve.contours`` result (or of a plain list)."""
    if contours is None:
        return []
    lines = getattr(contours, "polylines", contours)
    return [np.asarray(p, dtype=float) for p in lines if len(p) >= 2]


def write_offset(source, kind, pieces, resolution):
    name = f"{source.name} {kind.replace('_', ' ')}"
    if pieces[0].nvar == 2:
        return convert.surface_object_from_spline(name, pieces, source=source, kind=kind,
                                                  resolution=resolution)
    return convert.curve_object_from_splines(name, pieces, source=source, kind=kind)


def write_folds(source, surfaces_and_folds):
    """Fold boundaries lifted onto the offset surfaces, or remove an old fold result."""
    lines, closed = [], []
    for off, folds in surfaces_and_folds:
        if folds is None or not folds.self_intersects:
            continue
        for uv in _polylines(folds.contours):
            lines.append(off(uv[:, 0], uv[:, 1]))
            closed.append(bool(np.allclose(uv[0], uv[-1])))
    scene = bpy.context.scene
    if not lines:
        results.remove_results(scene, source.name, "offset_folds")
        return None
    return convert.polyline_curve_object(f"{source.name} offset folds", lines, closed,
                                         source=source, kind="offset_folds")


def plan_offsets(context, objects, distance, tolerance, method='REFINE', distance_end=None,
                 ramp='NONE', trim=False, kind="offset"):
    """``(steps, warnings, work)``: ``work(progress)`` is a generator offsetting one
    spline per step (``stepped``) that returns ``write()`` -> summaries. Raises
    ``OffsetFailure`` (before touching the scene) when a spline cannot be offset."""
    check_numbers(distance, tolerance, distance_end if ramp != 'NONE' else None)
    found, warnings = convert.collect_splines(objects, world=True)
    for obj in objects:
        if obj.type not in {'SURFACE', 'CURVE'}:
            warnings.append(f"{obj.name}: not a NURBS surface or curve, skipped")
    kept = []
    for obj, splines in found:
        if obj.type == 'SURFACE':  # a POLY or single-row spline in a surface object
            flat = [i for i, s in enumerate(splines) if s.nvar != 2]
            if flat:
                warnings.append(f"{obj.name}: {len(flat)} spline(s) with one row "
                                f"(spline {', '.join(map(str, flat))}) skipped: a surface "
                                "offset needs two directions")
            splines = [s for s in splines if s.nvar == 2]
        splines = selection.skip_degenerate(obj.name, splines, warnings, "offset direction")
        if splines:
            kept.append((obj, splines))
    found = kept
    total = sum(len(splines) for _, splines in found)

    def work(progress):
        planned = []
        for obj, splines in found:
            outputs = []
            for index, spline in enumerate(splines):
                label = f"{obj.name}, spline {index}"
                try:
                    dist = distance_function(spline, distance, distance_end, ramp)
                except ValueError as error:
                    raise OffsetFailure(str(error)) from None
                pieces, bound, folds = offset_spline(spline, label, dist, tolerance, method,
                                                     trim)
                if not pieces:
                    raise OffsetFailure(f"{label}: the trimmed offset is empty (all loops)")
                outputs.append((pieces, bound, folds))
                progress.step(label)
                yield
            planned.append((obj, outputs))
        return lambda: _write_offsets(planned, kind, tolerance, warnings)

    return total, warnings, work


def _write_offsets(planned, kind, tolerance, warnings):
    """Write every computed offset (only once all are computed: a failure or Esc before
    leaves the scene as it was); returns the summaries."""
    summaries = []
    for obj, outputs in planned:
        pieces = [p for out in outputs for p in out[0]]
        bound = max(out[1] for out in outputs)
        res = getattr(obj.data.splines[0], "resolution_u", 4) if obj.data.splines else 4
        result = write_offset(obj, kind, pieces, resolution=(res, res))
        result["freeform_bound"] = float(bound)
        result["freeform_tolerance"] = float(tolerance)
        count = int(sum(np.prod(p.shape) for p in pieces))
        result["freeform_control_points"] = count
        folds = write_folds(obj, [(out[0][0], out[2]) for out in outputs if out[2] is not None])
        flagged = [(i, out[2]) for i, out in enumerate(outputs)
                   if out[2] is not None and out[2].self_intersects]
        if flagged:
            index, worst = min(flagged, key=lambda item: item[1].min_value)
            warnings.append(f"{obj.name}: the offset self-intersects on {len(flagged)} of "
                            f"{len(outputs)} spline(s); worst: spline {index}, {worst.warning}")
        summaries.append({"source": obj.name, "result": result.name, "bound": float(bound),
                          "control_points": count, "pieces": len(pieces),
                          "self_intersects": bool(flagged),
                          "folds": folds.name if folds else None})
    return summaries


def offset_objects(context, objects, distance, tolerance, method='REFINE', distance_end=None,
                   ramp='NONE', trim=False, kind="offset"):
    """Offset every spline of ``objects`` at once; returns (summaries, warnings). Raises
    ``OffsetFailure`` before touching the scene when a spline cannot be offset. The
    results are "<source> <kind>", one per (source, kind)."""
    total, warnings, work = plan_offsets(context, objects, distance, tolerance, method,
                                         distance_end, ramp, trim, kind)
    with Progress("offset", total, context=context) as progress:
        write = drain(work(progress))
    return write(), warnings


class FREEFORM_OT_offset(SteppedOperator, BezierOutput, bpy.types.Operator):
    """Offset the selected NURBS surfaces and planar curves with a guaranteed error bound"""
    bl_idname = "freeform.offset"
    bl_label = "Offset"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_SOLIDIFY'

    distance: bpy.props.FloatProperty(
        name="Distance", default=0.1, subtype='DISTANCE', unit='LENGTH',
        description="Offset distance along the surface normal (S_u x S_v) or the curve's "
                    "left normal, in scene units")
    distance_end: bpy.props.FloatProperty(
        name="Distance End", default=0.1, subtype='DISTANCE', unit='LENGTH',
        description="Distance at the far end of the ramp (variable-distance offset)")
    ramp: bpy.props.EnumProperty(name="Variable Distance", items=RAMPS, default='NONE')
    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=1e-3, soft_min=1e-6, precision=6,
        subtype='DISTANCE', unit='LENGTH',
        description="Guaranteed bound on | |O - C| - d | everywhere, in scene units")
    method: bpy.props.EnumProperty(name="Method", items=METHODS, default='REFINE')
    trim: bpy.props.BoolProperty(
        name="Trim Loops", default=True,
        description="Cut the self-intersection loops out of curve offsets (sec. 3.4)")

    @classmethod
    def poll(cls, context):
        if any(o.type in {'SURFACE', 'CURVE'} for o in context.selected_objects):
            return True
        cls.poll_message_set("Select a NURBS surface or a curve to offset")
        return False

    def plan(self, context):
        total, warnings, work = plan_offsets(
            context, list(context.selected_objects), self.distance, self.tolerance,
            self.method, self.distance_end, self.ramp, self.trim)

        def steps_then_report(progress):
            write = yield from work(progress)
            return lambda context: self._finish(write(), warnings)
        return Plan("offset", total, steps_then_report)

    refusals = (OffsetFailure,)
    budget_label = "offset"

    def _finish(self, summaries, warnings):
        for text in warnings:
            self.report({'WARNING'}, text)
        if not summaries:
            self.report({'ERROR'}, "no NURBS surface or curve could be offset"
                        + (f"; {warnings[-1]}" if warnings else ""))
            return {'CANCELLED'}
        for s in summaries:
            self.report({'INFO'}, f"{s['result']}: bound {s['bound']:.3g} ≤ tolerance "
                                  f"{self.tolerance:.3g}, {s['control_points']} control points")
        curves = [bpy.data.objects.get(name) for s in summaries
                  for name in (s["result"], s["folds"]) if name]
        bezier = write_results_as_bezier(self, curves)  # curve offsets and folds only
        if bezier:
            self.report({'INFO'}, bezier)
        return {'FINISHED'}


# ------------------------------------------------------------------------ CLI
def _arguments(parser):
    parser.add_argument("--distance", type=float, required=True, help="offset distance")
    parser.add_argument("--distance-end", type=float, default=None,
                        help="distance at the end of a linear ramp (with --ramp)")
    parser.add_argument("--ramp", choices=["U", "V"], default=None, help="ramp axis")
    parser.add_argument("--tolerance", type=float, default=1e-3, help="error bound to meet")
    parser.add_argument("--method", choices=["refine", "perturb"], default="refine")
    parser.add_argument("--no-trim", action="store_true", help="keep curve offset loops")
    parser.add_argument("--objects", nargs="*", default=None,
                        help="object names (default: every NURBS surface and curve)")
    parser.add_argument("--out", default=None, help="save the result .blend here")
    bezier_output.add_arguments(parser)   # curve offsets and folds as Bézier curves


def _command(args):
    if not (np.isfinite(args.tolerance) and args.tolerance > 0):
        raise cli.CommandError(f"--tolerance must be a positive finite number, got "
                               f"{args.tolerance}")
    bezier_tolerance = bezier_output.tolerance_from(args)
    scene = bpy.context.scene
    if args.objects:
        objects = cli.named_objects(args.objects)
    else:
        freeform = results.result_collection(scene)
        objects = [o for o in scene.objects if o.type in {'SURFACE', 'CURVE'}
                   and o.name not in freeform.objects]
    if not objects:
        raise cli.CommandError("no NURBS surface or curve to offset (the scene has none"
                               + (")" if not args.objects else "; see --objects)"))
    try:
        with limits.run_budget(bpy.context):
            summaries, warnings = offset_objects(
                bpy.context, objects, args.distance, args.tolerance, args.method.upper(),
                args.distance_end, args.ramp or 'NONE', not args.no_trim)
    except OffsetFailure as error:
        raise cli.CommandError(str(error)) from None
    for text in warnings:
        print(f"freeform: warning: {text}")
    for s in summaries:
        print(f"freeform: {s['result']}: bound {s['bound']:.3g}, "
              f"{s['control_points']} control points")
    bezier_output.write_cli_results(
        bezier_tolerance, [bpy.data.objects.get(name) for s in summaries
                           for name in (s["result"], s["folds"]) if name])
    if args.out:
        bpy.ops.wm.save_as_mainfile(filepath=args.out)
        print(f"freeform: wrote {args.out}")
    if not summaries:
        raise cli.CommandError("no NURBS surface or curve could be offset"
                               + (f"; {warnings[-1]}" if warnings else ""))
    return cli.EXIT_OK


classes = (FREEFORM_OT_offset,)
cli_commands = (
    cli.Command("offset", "offset NURBS surfaces and planar curves with a guaranteed error",
                _arguments, _command),
)


# ------------------------------------------------------------------ demo
# Demo steps for offsets (thesis ch. 3): the teapot offset for ball-end milling and a
# trimmed curve offset, each with its guaranteed bound recorded in the demo summary.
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
    knots = basis.uniform_knots(0.0, 1.0, 4, len(t))
    return Spline([knots], ctrl)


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
    collection = bpy.data.collections[SAMPLES_COLLECTION]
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


demo_steps = (teapot_offset, trimmed_curve_offset)
