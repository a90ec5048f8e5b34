"""Analyze: a property of the selected NURBS surfaces as coloured analysis meshes
(thesis ch. 4, 6.3-6.5), ``freeform.analyze`` and the CLI subcommand ``analyze``.

One result mesh per source, "<source> analysis" (see ``analysis_mesh`` for its
attributes and custom properties). Extras per property:

- TRICHOTOMY: the parabolic lines, the exact zero set of the |L̂| numerator (eq. 4.10)
  contoured in (u, v) and lifted onto the surface ("<source> parabolic", a curve
  object), and the convex, concave, saddle (and flat) pieces as separate meshes cut along
  that zero set ("<source> convex", ...), with their surface areas;
- STEEPNESS with slope angles: the contours S = angle, i.e. n_z² = cos²(angle)
  ("<source> slope bands");
- DEVELOPABILITY: the verdict of 4.2.1 ("developable within tolerance").

The scene settings ``scene.freeform_analysis`` (``settings.py``) hold the panel's choices
(also used by Live and the legend); ``invoke`` copies them into the operator's unset
properties. Extras are written by ``analysis_extras``, renders by ``rendering``.
"""
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..core import colormap
from ..core.analysis import PROPERTIES
from ..ui import legend
from . import analysis_mesh as am
from . import cli, convert, limits, live, selection
from .analysis_extras import extras_data, set_extras_properties, write_extras
from . import bezier_output
from .bezier_output import BezierOutput, write_results_as_bezier
from .demo_scene import fresh_collection, hide_in_viewport
from .progress import Progress
from .stepped import Plan, SteppedOperator, drain
from .rendering import legend_after, render_png
from .selection import parse_numbers, read_surfaces, selected_or_active
from .settings import (AXIS_ITEMS, PROPERTY_ITEMS, RANGE_ITEMS, RESOLUTION_ITEMS,
                       FreeformAnalysisSettings, defaults_from_settings, scene_settings)

# ------------------------------------------------------------------ the run
@dataclass
class SourceResult:
    source: str
    analysis: object
    object: object
    extras: dict = field(default_factory=dict)
    made: list = field(default_factory=list)

    def summary(self):
        a = self.analysis
        lo, hi = self.object.get("freeform_range", (np.nan, np.nan))
        e_lo, e_hi = a.true_range
        finite = lambda x: float(x) if np.isfinite(x) else None  # JSON has no inf
        out = {
            "result": self.object.name,
            "splines": len(a.samples),
            "vertices": a.n_vertices,
            "range": [finite(lo), finite(hi)],
            "enclosure": [finite(e_lo), finite(e_hi)],
            "range_bounded": bool(a.bounded),
            "range_tight": bool(a.tight),
            "range_excludes_poles": bool(a.excluded),
            "sampled_range": list(a.sampled_range()),
            "color_range": list(self.object["freeform_color_range"]),
            "undefined": int(self.object["freeform_undefined"]),
        }
        if a.developable() is not None:
            out["developable"] = bool(a.developable())
            out["developability_residual"] = float(max(v.residual for v in a.verdicts))
        out.update(self.extras)
        return out


@dataclass
class AnalyzeRun:
    options: object
    results: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    seconds: float = 0.0

    def message(self):
        spec = PROPERTIES[self.options.property]
        unit = colormap.unit_label(spec.unit)
        parts = []
        for r in self.results:
            s_lo, s_hi = r.analysis.sampled_range()
            if "freeform_range" in r.object:
                lo, hi = r.object["freeform_range"]
                text = (f"{r.source}: exact [{colormap.format_value(lo)}, "
                        f"{colormap.format_value(hi)}]{unit}, sampled "
                        f"[{colormap.format_value(s_lo)}, {colormap.format_value(s_hi)}]")
            else:
                text = f"{r.source}: range undefined"
            if r.analysis.degenerate:
                text += (" (degenerate spline " + ", ".join(map(str, r.analysis.degenerate))
                         + ": normal vanishes identically)")
            undefined = int(r.object["freeform_undefined"])
            if undefined:
                text += f", {undefined} undefined"
            verdict = r.analysis.developable()
            if verdict is not None:
                text += (", developable within tolerance" if verdict
                         else ", not developable")
            if "regions" in r.extras:
                shares = [f"{name} {100 * v['share']:.1f}%"
                          for name, v in r.extras["regions"].items() if v["share"] > 0]
                text += " (" + ", ".join(shares) + ")" if shares else ""
            parts.append(text)
        return f"{spec.label}: " + "; ".join(parts)


def plan_analysis(context, objects, options):
    """``(steps, work)``: the number of progress steps and ``work(progress)``, a generator
    analysing one source per step (``stepped``) that returns ``write()`` -> AnalyzeRun.
    Raises ``AnalysisError`` when nothing can be analysed or the samples exceed the
    memory bound."""
    started = time.perf_counter()
    options.check()
    pairs, warnings = read_surfaces(objects)
    run = AnalyzeRun(options, warnings=warnings)
    if not pairs:
        names = ", ".join(repr(o.name) for o in objects if o is not None) or "nothing"
        raise am.AnalysisError(f"no NURBS surface to analyse (selected: {names})"
                               + (f"; {warnings[0]}" if warnings else ""))
    am.check_budget([s for _, splines in pairs for s in splines], options.resolution_mode,
                    options.resolution)
    steps = sum(len(s) for _, s in pairs) + len(pairs)

    def work(progress):
        # every analysis first, then the writing: a refusal, Esc or Ctrl-C while
        # computing leaves the scene as it was
        analyses = []
        for obj, splines in pairs:
            analysis = am.analyze_splines(obj.name, splines, options, progress)
            # the extras (region meshes, parabolic lines, slope bands) computed here too
            analyses.append((obj, analysis, extras_data(analysis)))
            yield

        def write():
            scene = context.scene
            for obj, analysis, data in analyses:
                ob = am.create_result(context, analysis)
                run.warnings += analysis.warnings
                extras, made = write_extras(scene, obj.name, analysis, data)
                set_extras_properties(ob, extras)
                live.remember(obj, analysis)
                run.results.append(SourceResult(obj.name, analysis, ob, extras, made))
                progress.step(f"{obj.name} written")
            run.seconds = time.perf_counter() - started
            return run
        return write

    return steps, work


def run_analysis(context, objects, options, progress=None):
    """Analyse ``objects`` (non-surfaces skipped with a warning) at once; returns an
    AnalyzeRun (``plan_analysis``)."""
    steps, work = plan_analysis(context, objects, options)
    own = progress is None
    progress = progress or Progress(f"analyze {options.property}", steps, context)
    if own:
        progress.__enter__()
    try:
        return drain(work(progress))()
    finally:
        if own:
            progress.__exit__(None, None, None)


# ------------------------------------------------------------------ operator
def _options_from(props):
    return am.Options(property=props.property, resolution_mode=props.resolution_mode,
                      resolution=props.resolution, range_mode=props.range_mode,
                      range_min=props.range_min, range_max=props.range_max,
                      up_axis=props.up_axis,
                      slope_angles=parse_numbers(props.slope_angles, "slope bands"),
                      regions=props.regions)


_SHARED = ("property", "resolution_mode", "resolution", "range_mode", "range_min",
           "range_max", "up_axis", "slope_angles", "regions")


class FREEFORM_OT_analyze(SteppedOperator, BezierOutput, bpy.types.Operator):
    """Colour the selected NURBS surfaces by an exact surface property (curvature,
    steepness, speed, twist, developability) on analysis meshes"""
    bl_idname = "freeform.analyze"
    bl_label = "Analyze Surface"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_SMOOTH'

    property: bpy.props.EnumProperty(name="Property", items=PROPERTY_ITEMS, default='GAUSSIAN')
    resolution_mode: bpy.props.EnumProperty(name="Resolution", items=RESOLUTION_ITEMS,
                                            default='SPAN')
    resolution: bpy.props.IntProperty(name="Samples", default=12, soft_min=1, soft_max=128)
    range_mode: bpy.props.EnumProperty(name="Range", items=RANGE_ITEMS, default='AUTO')
    range_min: bpy.props.FloatProperty(name="Min", default=-1.0)
    range_max: bpy.props.FloatProperty(name="Max", default=1.0)
    up_axis: bpy.props.EnumProperty(name="Up", items=AXIS_ITEMS, default='Z')
    slope_angles: bpy.props.StringProperty(name="Slope Bands", default="")
    regions: bpy.props.BoolProperty(name="Regions", default=True)

    @classmethod
    def poll(cls, context):
        return selection.poll_surfaces(cls, context, "analyse")

    def defaults(self, context):
        settings = scene_settings(context)
        if settings is not None:
            defaults_from_settings(self, settings, _SHARED)

    def plan(self, context):
        options = _options_from(self)
        steps, work = plan_analysis(context, selected_or_active(context), options)

        def steps_then_report(progress):
            write = yield from work(progress)
            return lambda context: self._finish(context, write())
        return Plan(f"analyze {options.property}", steps, steps_then_report)

    refusals = (am.AnalysisError, convert.ConversionError)
    budget_label = "analysis"

    def _finish(self, context, run):
        for warning in run.warnings:
            self.report({'WARNING'}, warning)
        if context.screen is not None:
            am.show_attribute_colors([w.screen for w in context.window_manager.windows])
        self.report({'INFO'}, run.message())
        # parabolic lines and slope bands (the curve results among what was made); the
        # analysis result keeps the option for the Live refresh of those curves
        for r in run.results:
            bezier_output.remember(r.object, self.bezier_tolerance if self.as_bezier else None)
        bezier = write_results_as_bezier(
            self, [ob for r in run.results for ob in r.made if ob.type == 'CURVE'])
        if bezier:
            self.report({'INFO'}, bezier)
        return {'FINISHED'}


# ------------------------------------------------------------------ batch output
def write_outputs(context, run, base, render=True, blend=True):
    """``base``.blend / .png (legend composited) / _legend.png / .json for one run."""
    base = Path(base)
    written = []
    am.show_attribute_colors(bpy.data.screens)
    if blend:
        path = base.with_suffix(".blend")
        bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
        written.append(path)
    if render and run.results:
        shown = [r.object for r in run.results]
        for r in run.results:
            shown += [ob for ob in r.made if ob.type == 'CURVE']
        png = render_png(context, shown, base.with_suffix(".png"))
        spec = legend.legend_spec(run.results[0].object)
        raster = legend.legend_raster(spec)
        legend_path = base.with_name(base.name + "_legend.png")
        colormap.write_png(legend_path, raster)
        legend.composite_png(png, raster)
        written += [png, legend_path]
    summary = {
        "file": bpy.data.filepath or None,
        "property": run.options.property,
        "label": PROPERTIES[run.options.property].label,
        "unit": PROPERTIES[run.options.property].unit,
        "options": json.loads(run.options.to_json()),
        "objects": {r.source: r.summary() for r in run.results},
        "warnings": list(run.warnings),
        "seconds": round(run.seconds, 3),
        "outputs": [p.name for p in written],
    }
    path = base.with_suffix(".json")
    path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    written.append(path)
    return written


def _analyze_arguments(parser):
    parser.add_argument("--property", default="GAUSSIAN", type=str.upper,
                        choices=list(PROPERTIES), metavar="PROPERTY",
                        help="one of " + ", ".join(PROPERTIES) + " (default GAUSSIAN)")
    parser.add_argument("--objects", nargs="+", metavar="NAME",
                        help="surface objects to analyse (default: every NURBS surface)")
    parser.add_argument("--files", nargs="+", metavar="PATH",
                        help=".blend files or folders of them, analysed one after another "
                             "(default: the file Blender opened)")
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--resolution", type=int, default=12,
                        help="samples per knot span (default 12)")
    parser.add_argument("--per-spline", action="store_true",
                        help="--resolution counts samples along each whole spline")
    parser.add_argument("--range", dest="range_mode", default="AUTO", type=str.upper,
                        choices=am.RANGE_MODES, help="colour range: AUTO, USER or TRUE")
    parser.add_argument("--min", type=float, default=None, help="USER range minimum")
    parser.add_argument("--max", type=float, default=None, help="USER range maximum")
    parser.add_argument("--up", default="Z", type=str.upper, choices=tuple(am.UP_AXES),
                        help="steepness up axis (default Z)")
    parser.add_argument("--slopes", nargs="+", type=float, default=[], metavar="DEG",
                        help="steepness: slope angles to contour")
    parser.add_argument("--no-regions", action="store_true",
                        help="trichotomy: skip the parabolic lines and region meshes")
    parser.add_argument("--no-render", action="store_true", help="skip the PNG render")
    parser.add_argument("--no-blend", action="store_true", help="skip saving the .blend")
    bezier_output.add_arguments(parser)   # parabolic lines and slope bands as Bézier


def _analyze_command(args):
    bezier_tolerance = bezier_output.tolerance_from(args)
    if args.range_mode == "USER" and (args.min is None or args.max is None):
        raise cli.CommandError("--range USER needs --min and --max")
    options = am.Options(property=args.property,
                         resolution_mode="SPLINE" if args.per_spline else "SPAN",
                         resolution=args.resolution, range_mode=args.range_mode,
                         range_min=args.min if args.min is not None else 0.0,
                         range_max=args.max if args.max is not None else 1.0,
                         up_axis=args.up, slope_angles=list(args.slopes),
                         regions=not args.no_regions)
    try:
        options.check()
    except am.AnalysisError as error:
        raise cli.CommandError(str(error)) from None
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise cli.CommandError(f"cannot write to {args.out!r}: {error.strerror or error}") from None
    files = cli.blend_files(args.files) if args.files else [None]
    stems = {}
    written = []
    for path in files:
        if path is not None:
            try:
                bpy.ops.wm.open_mainfile(filepath=str(path))
            except RuntimeError as error:
                raise cli.CommandError(f"cannot open {str(path)!r}: {error}") from None
        context = bpy.context
        scene = context.scene
        if args.objects:
            objects = cli.named_objects(args.objects, path or 'scene')
        else:
            objects = [ob for ob in scene.objects if ob.type == 'SURFACE']
        stem = (Path(path).stem if path is not None
                else (Path(bpy.data.filepath).stem if bpy.data.filepath else "scene"))
        stems[stem] = stems.get(stem, 0) + 1
        if stems[stem] > 1:
            stem = f"{stem}_{stems[stem]}"
        try:
            with limits.run_budget(context):
                run = run_analysis(context, objects, options)
        except (am.AnalysisError, convert.ConversionError) as error:
            raise cli.CommandError(f"{path or 'scene'}: {error}") from None
        except limits.WorkBudgetExceeded as error:
            raise cli.CommandError(limits.refusal(error, str(path or 'scene'))) from None
        for warning in run.warnings:
            print(f"freeform: warning: {warning}", flush=True)
        print(f"freeform: {run.message()}", flush=True)
        for r in run.results:
            bezier_output.remember(r.object, bezier_tolerance)
        bezier_output.write_cli_results(
            bezier_tolerance, [ob for r in run.results for ob in r.made if ob.type == 'CURVE'])
        try:
            written += write_outputs(context, run, out / f"{stem}_{options.property.lower()}",
                                     render=not args.no_render, blend=not args.no_blend)
        except OSError as error:
            raise cli.CommandError(f"cannot write to {str(out)!r}: {error.strerror or error}") from None
    for item in written:
        print(f"freeform: wrote {item}")
    return cli.EXIT_OK


# ------------------------------------------------------------------ demo
DEMO_COLLECTION = "Analysis Samples"
DEMO_ANALYSES = (  # (property, view name, copy name, extra options)
    ("TRICHOTOMY", "teapot_trichotomy", "Teapot Trichotomy", {}),
    # ξ is heavy-tailed on the teapot (~1e5 at the rims): a user range shows the body
    ("CURVATURE_BOUND", "teapot_curvature_bound", "Teapot Curvature Bound",
     {"range_mode": "USER", "range_min": 0.0, "range_max": 10.0}),
    ("STEEPNESS", "teapot_steepness", "Teapot Steepness", {"slope_angles": [30.0, 60.0]}),
)


def demo_teapot_analyses(run):
    """The teapot's trichotomy (with its parabolic lines), curvature bound ξ (exact range)
    and steepness (with slope bands at 30° and 60°): three linked copies of the sample
    teapot side by side in "Analysis Samples", one render with its legend each."""
    teapot = run.sources["Teapot"][0]
    collection = fresh_collection(run.scene, DEMO_COLLECTION)
    summary = run.summary.setdefault("analysis", {})
    for k, (prop, view, name, extra) in enumerate(DEMO_ANALYSES):
        copy = teapot.copy()  # shares the curve data: the sample itself is not touched
        copy.name = name
        copy.location = (teapot.location.x - 8.0 + 8.0 * k, teapot.location.y - 7.0,
                         teapot.location.z)
        collection.objects.link(copy)
        run.context.view_layer.update()
        options = am.Options(property=prop, resolution=run.samples_per_span, **extra)
        result = run_analysis(run.context, [copy], options)
        source = result.results[0]
        shown = [source.object]
        for ob in source.made:
            if ob.type == 'CURVE':
                ob.data.bevel_depth = 0.015  # visible in the render
                shown.append(ob)
        run.add_view(view, shown, after=legend_after(source.object.name))
        summary[view] = source.summary()
    hide_in_viewport(run.context, collection)


demo_steps = (demo_teapot_analyses,)

classes = (FreeformAnalysisSettings, FREEFORM_OT_analyze)
cli_commands = (
    cli.Command("analyze", "colour NURBS surfaces by an exact property; writes .blend, PNG "
                "(with legend) and JSON of the ranges and region areas",
                _analyze_arguments, _analyze_command),
)
