"""``freeform.to_bezier``: selected curves as Blender Bézier curves within a proven
tolerance (sec. 6.1, Alg. 6.1 through ``core.curves.cubic_approximation``).

Reads every spline of the selected curve objects (NURBS of any order, rational or not,
and curve results such as offsets) in world space, approximates each by C¹ piecewise
cubics whose distance to it, both ways, is proven ≤ the tolerance, and writes
"<source> bezier" into the "Freeform" collection: one Bézier spline per source spline,
handles ALIGNED where the source is tangent-continuous, FREE at its corners (POLY
splines, e.g. contour results, are fitted as polylines). The info line reports the bound
and the piece count. The source objects are never modified. The conversion itself is
``operators.bezier_output``, shared with the "As Bézier" option of the curve results.
Demo step: the teapot's parabolic lines (the analysis step's contours) as Bézier curves.
"""
from pathlib import Path

import bpy

from . import analysis_mesh as am
from . import cli, convert, limits, results
from .bezier_output import KIND, BezierFailure, approximate_spline, bezier_curve_object
from .progress import Progress
from .stepped import Plan, SteppedOperator, drain


def read_curves(objects):
    """``(found, warnings)``: the curve objects' world-space splines, and what was skipped."""
    curves = [o for o in objects if o.type == 'CURVE']
    warnings = [f"{o.name}: not a curve object, skipped" for o in objects if o.type != 'CURVE']
    found, more = convert.collect_splines(curves, world=True)
    return found, warnings + more


def approximation_steps(found, tolerance, progress):
    """A generator yielding after each spline's approximation; returns per object
    ``(obj, [CubicApproximation, ...])``. Raises ``BezierFailure`` when a spline cannot
    be approximated (before anything is written)."""
    planned = []
    for obj, splines in found:
        fits = []
        for index, spline in enumerate(splines):
            label = f"{obj.name}, spline {index}"
            fits.append(approximate_spline(spline, tolerance, label))
            progress.step(label)
            yield label
        planned.append((obj, fits))
    return planned


def convert_objects(context, objects, tolerance):
    """Approximate and write every curve of ``objects``: (summaries, warnings)."""
    found, warnings = read_curves(objects)
    with Progress("to bezier", sum(len(s) for _, s in found), context=context) as progress:
        planned = drain(approximation_steps(found, tolerance, progress))
    return write_planned(planned, tolerance), warnings


def write_planned(planned, tolerance):
    """Write the approximated curves into "Freeform"; returns one summary per object."""
    summaries = []
    for obj, fits in planned:  # only now write: a failure above leaves the scene as it was
        result = bezier_curve_object(f"{obj.name} bezier", fits, source=obj, kind=KIND)
        bound = max(f.bound for f in fits)
        pieces = sum(len(f) for f in fits)
        result["freeform_bound"] = float(bound)
        result["freeform_tolerance"] = float(tolerance)
        result["freeform_pieces"] = int(pieces)
        summaries.append({"source": obj.name, "result": result.name, "bound": float(bound),
                          "pieces": int(pieces)})
    return summaries


class FREEFORM_OT_to_bezier(SteppedOperator, bpy.types.Operator):
    """Convert the selected curves into Bézier curves within a proven tolerance (Alg. 6.1)"""
    bl_idname = "freeform.to_bezier"
    bl_label = "To Bézier"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'CURVE_BEZCURVE'

    tolerance: bpy.props.FloatProperty(
        name="Tolerance", default=1e-3, min=1e-9, soft_min=1e-6, precision=6,
        subtype='DISTANCE', unit='LENGTH',
        description="Proven bound on the distance between the Bézier curve and the "
                    "source, both ways, in scene units")

    @classmethod
    def poll(cls, context):
        if any(o.type == 'CURVE' for o in context.selected_objects):
            return True
        cls.poll_message_set("Select a curve to convert to Bézier")
        return False

    def plan(self, context):
        """One step per spline (Esc cancels between them in the UI, ``operators.stepped``)."""
        found, warnings = read_curves(list(context.selected_objects))
        tolerance = self.tolerance

        def work(progress):
            planned = yield from approximation_steps(found, tolerance, progress)
            return lambda context: self._finish(write_planned(planned, tolerance), warnings)
        return Plan("to bezier", sum(len(s) for _, s in found), work)

    refusals = (BezierFailure,)
    budget_label = "to Bézier"

    def _finish(self, summaries, warnings):
        for text in warnings:
            self.report({'WARNING'}, text)
        if not summaries:
            self.report({'ERROR'}, "no curve could be converted")
            return {'CANCELLED'}
        for s in summaries:
            self.report({'INFO'}, f"{s['result']}: {s['pieces']} cubics, bound "
                                  f"{s['bound']:.3g} ≤ tolerance {self.tolerance:.3g}")
        return {'FINISHED'}


# ------------------------------------------------------------------------ CLI
def _arguments(parser):
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="proven distance bound to meet (default 1e-3)")
    parser.add_argument("--objects", nargs="+", metavar="NAME", default=None,
                        help="curve objects (default: every curve outside Freeform)")
    parser.add_argument("--files", nargs="+", metavar="PATH", default=None,
                        help=".blend files or folders of them, converted one after another")
    parser.add_argument("--out", default=None,
                        help="save the result .blend here (with --files: a folder, one "
                             "<name>.blend per input; default 'out')")


def _objects(names, where):
    scene = bpy.context.scene
    if names:
        return cli.named_objects(names, where)
    freeform = results.result_collection(scene)
    return [o for o in scene.objects if o.type == 'CURVE' and o.name not in freeform.objects]


def _run_scene(args, where):
    try:
        summaries, warnings = convert_objects(bpy.context, _objects(args.objects, where),
                                              args.tolerance)
    except BezierFailure as error:
        raise cli.CommandError(str(error)) from None
    for text in warnings:
        print(f"freeform: warning: {text}")
    for s in summaries:
        print(f"freeform: {s['result']}: {s['pieces']} cubics, bound {s['bound']:.3g}")
    return summaries


def _save(path):
    try:
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
    except RuntimeError as error:
        raise cli.CommandError(f"cannot write {str(path)!r}: {error}") from None
    print(f"freeform: wrote {path}")


def _command(args):
    if not args.tolerance > 0:
        raise cli.CommandError(f"--tolerance must be positive, got {args.tolerance}")
    if not args.files:
        summaries = _run_scene(args, "scene")
        if args.out:
            _save(Path(args.out))
        return cli.EXIT_OK if summaries else cli.EXIT_FAILED
    out = Path(args.out or "out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise cli.CommandError(f"cannot write to {str(out)!r}: {error.strerror or error}") from None
    converted = 0
    for path in cli.blend_files(args.files):
        try:
            bpy.ops.wm.open_mainfile(filepath=str(path))
        except RuntimeError as error:
            raise cli.CommandError(f"cannot open {str(path)!r}: {error}") from None
        converted += len(_run_scene(args, str(path)))
        _save(out / f"{path.stem}.blend")
    return cli.EXIT_OK if converted else cli.EXIT_FAILED


classes = (FREEFORM_OT_to_bezier,)
cli_commands = (
    cli.Command("to-bezier", "convert curves into Bézier curves within a proven tolerance",
                _arguments, _command),
)


# ------------------------------------------------------------------ demo
# The teapot's parabolic lines from the analysis demo step (contour polylines of K = 0)
# fitted by C¹ cubics within DEMO_TOLERANCE (about 0.05 % of the teapot's size: much
# below the polylines' own chord error the cubics are spent on their kinks).
DEMO_SOURCE = ("Teapot Trichotomy", "parabolic")   # (source, result kind) of analyze's step
DEMO_TOLERANCE = 3e-3
SURFACE_SRGB = (0.80, 0.80, 0.84)
BEZIER_SRGB = (0.90, 0.20, 0.75)


def parabolic_lines_as_bezier(run):
    """The teapot's parabolic lines as a Bézier curve within ``DEMO_TOLERANCE`` (Alg. 6.1
    through ``core.fit_cubics``), rendered on the analysed teapot; records the cubics,
    the proven bound and the polylines' size in the demo summary."""
    found = results.find_results(run.scene, *DEMO_SOURCE)
    surface = results.find_results(run.scene, DEMO_SOURCE[0], am.KIND)
    if not found or not surface:
        raise cli.CommandError(f"to-bezier demo: no {DEMO_SOURCE[1]!r} result of "
                               f"{DEMO_SOURCE[0]!r} (the analysis demo step makes it)")
    lines = found[0]
    try:
        summaries, _ = convert_objects(run.context, [lines], DEMO_TOLERANCE)
    except BezierFailure as error:
        raise cli.CommandError(f"to-bezier demo: {error}") from None
    summary = summaries[0]
    bezier = bpy.data.objects[summary["result"]]
    bezier.data.bevel_depth = 0.015              # as the analysis demo's curves
    points = sum(len(sp.points) for sp in lines.data.splines)
    run.summary["parabolic_lines_bezier"] = {
        "cubics": summary["pieces"], "bound": summary["bound"], "tolerance": DEMO_TOLERANCE,
        "polylines": len(lines.data.splines), "polyline_points": int(points)}
    # the key's font is ASCII: "Bezier"
    run.add_view("parabolic_lines_bezier", [surface[0], bezier],
                 title=f"parabolic lines as Bezier, bound {summary['bound']:.2e}",
                 colors={surface[0].name: SURFACE_SRGB, bezier.name: BEZIER_SRGB},
                 key=[(f"{summary['pieces']} cubics (from {points} polyline points)",
                       BEZIER_SRGB), ("teapot", SURFACE_SRGB)])


demo_steps = (parabolic_lines_as_bezier,)
