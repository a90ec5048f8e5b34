"""Milling toolpaths (thesis 5.2): ``freeform.toolpath``, ``freeform.export_gcode``, the
CLI subcommand ``toolpath`` and the demo steps (``demo_steps``).

The planning (reading the model, finishing passes, order, simulation) is in
``toolpath_plan``, the result objects in ``toolpath_write``. ``freeform.export_gcode``
recomputes the plan stored on a toolpath result (its options and sources) at the export's
chord tolerance.
"""
from pathlib import Path

import bpy
from bpy_extras.io_utils import ExportHelper

from ..core.toolpath import DIALECTS, ORIGINS, default_chord_tolerance, write_gcode
from . import cli, limits, results
from . import toolpath_write as tw
from .stepped import Plan as StepPlan, SteppedOperator
from .demo_toolpath import teapot_toolpath, wavy_toolpath
from .toolpath_plan import (Options, ToolpathError, export_gcode, plan_stock, plan_toolpath,
                            prepare_model, program_message, replan, rough_path, step_count,
                            toolpath_steps, unit_scale)

DIRECTIONS = (('AUTO', "Auto", "The direction with the shorter path"),
              ('U', "U", "Passes run along u (each at a fixed v)"),
              ('V', "V", "Passes run along v (each at a fixed u)"))
SIDES = (('UP', "Up", "The side of S_u x S_v that faces up on average (open surfaces)"),
         ('NORMAL', "Normal", "Along S_u x S_v (the outside of a closed model whose "
                              "surfaces point out)"))
CURVES = (('NURBS', "NURBS", "Exact tool-tip curves (the offset's isocurves)"),
          ('POLY', "Poly", "The polylines that the G-code cuts (within the chord tolerance)"))
DIALECT_ITEMS = tuple((d.upper(), d.capitalize() if d != "linuxcnc" else "LinuxCNC",
                       f"{d} dialect") for d in DIALECTS)
UNIT_ITEMS = (('MM', "mm", "Millimetres (G21)"), ('INCH', "inch", "Inches (G20)"))
ORIGIN_ITEMS = (('WORLD', "World Origin", "X Y Z map straight back onto the scene"),
                ('STOCK_CORNER', "Stock Top Corner", "Min x, min y, max z of the stock"),
                ('STOCK_CENTER', "Stock Top Centre", "The centre of the stock's top"))
assert [i[0].lower().replace("_", "-") for i in ORIGIN_ITEMS] == list(ORIGINS)


# ------------------------------------------------------------------ operators
def _selected_surfaces(context):
    """The selected objects that are not Freeform results (the active one first)."""
    objects = [o for o in context.selected_objects if o.get(results.SOURCE_KEY) is None]
    active = context.active_object
    if active in objects:
        objects.remove(active)
        objects.insert(0, active)
    return objects


def toolpath_result(context):
    """The toolpath result of the active or a selected object (a result or a source)."""
    candidates = [context.active_object] + list(context.selected_objects)
    for ob in candidates:
        if ob is None:
            continue
        if ob.get(results.KIND_KEY) == "toolpath":
            return ob
        source = ob.get(results.SOURCE_KEY, ob.name)
        for found in results.find_results(context.scene, source, "toolpath"):
            return found
    return None


class FREEFORM_OT_toolpath(SteppedOperator, bpy.types.Operator):
    """Ball-end finishing toolpath of the selected NURBS surfaces with a guaranteed pass
    spacing (adaptive isocurves, thesis 5.2)"""
    bl_idname = "freeform.toolpath"
    bl_label = "Milling Toolpath"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_SCREW'

    tool_radius: bpy.props.FloatProperty(
        name="Tool Radius", default=0.05, min=0.0, subtype='DISTANCE', unit='LENGTH',
        description="Ball-end radius")
    use_scallop: bpy.props.BoolProperty(
        name="From Scallop Height", default=False,
        description="Derive the spacing from a scallop height (curvature bound, 5.2.1)")
    spacing: bpy.props.FloatProperty(
        name="Spacing", default=0.05, min=0.0, subtype='DISTANCE', unit='LENGTH',
        description="Guaranteed largest 3-D distance between neighbouring passes (δ)")
    scallop: bpy.props.FloatProperty(
        name="Scallop Height", default=0.002, min=0.0, subtype='DISTANCE', unit='LENGTH',
        description="Largest scallop height left between passes")
    direction: bpy.props.EnumProperty(name="Direction", items=DIRECTIONS, default='AUTO')
    side: bpy.props.EnumProperty(name="Tool Side", items=SIDES, default='UP')
    flip: bpy.props.BoolProperty(name="Flip Side", default=False,
                                 description="Mill the other side")
    feed: bpy.props.FloatProperty(name="Feed", default=1.0, min=0.0,
                                  description="Cutting feed, scene units per minute")
    plunge_feed: bpy.props.FloatProperty(name="Plunge Feed", default=0.5, min=0.0,
                                         description="Plunge feed, scene units per minute")
    auto_safe_height: bpy.props.BoolProperty(
        name="Auto Safe Height", default=True,
        description="Rapids at the highest tool tip plus the tool radius")
    safe_height: bpy.props.FloatProperty(name="Safe Height", default=1.0, subtype='DISTANCE',
                                         unit='LENGTH', description="Tip height of rapids")
    chord_tolerance: bpy.props.FloatProperty(
        name="Chord Tolerance", default=1e-4, min=0.0, precision=6, subtype='DISTANCE',
        unit='LENGTH', description="Largest distance of the cut polylines from the curves")
    offset_tolerance: bpy.props.FloatProperty(
        name="Offset Tolerance", default=0.0, min=0.0, precision=6, subtype='DISTANCE',
        unit='LENGTH', description="Offset approximation tolerance (0: tool radius / 1000); "
                                   "its proven bound is reported")
    extend: bpy.props.BoolProperty(
        name="Extend Open Edges", default=True,
        description="Extend open surface edges near another surface along their "
                    "cross-boundary tangents, so the passes run on into the corner (5.2.2)")
    roughing: bpy.props.BoolProperty(
        name="Roughing", default=False,
        description="Also rough the stock in layers with a flat end mill (5.2.3)")
    stepdown: bpy.props.FloatProperty(name="Stepdown", default=0.05, min=0.0,
                                      subtype='DISTANCE', unit='LENGTH',
                                      description="Depth between roughing layers")
    allowance: bpy.props.FloatProperty(
        name="Allowance", default=0.005, min=0.0, subtype='DISTANCE', unit='LENGTH',
        description="Material the roughing leaves at least above the surface")
    rough_radius: bpy.props.FloatProperty(
        name="Flat Tool Radius", default=0.0, min=0.0, subtype='DISTANCE', unit='LENGTH',
        description="Radius of the roughing end mill (0: the ball's radius)")
    curves: bpy.props.EnumProperty(name="Passes As", items=CURVES, default='NURBS')
    simulate: bpy.props.BoolProperty(
        name="Simulate", default=True,
        description="Cut a height map of the stock: remaining scallop and gouges as a mesh")
    sim_cell: bpy.props.FloatProperty(
        name="Simulation Cell", default=0.0, min=0.0, precision=5, subtype='DISTANCE',
        unit='LENGTH', description="Height-map cell size (0: 256 cells across)")

    @classmethod
    def poll(cls, context):
        if any(o.type == 'SURFACE' for o in context.selected_objects):
            return True
        cls.poll_message_set("Select a NURBS surface to mill")
        return False

    def toolpath_options(self):
        return Options(radius=self.tool_radius,
                       spacing=None if self.use_scallop else self.spacing,
                       scallop=self.scallop if self.use_scallop else None,
                       direction=self.direction.lower(), side=self.side.lower(),
                       flip=self.flip, feed=self.feed, plunge_feed=self.plunge_feed,
                       safe_height=None if self.auto_safe_height else self.safe_height,
                       chord_tol=self.chord_tolerance,
                       offset_tol=self.offset_tolerance or None, extend=self.extend,
                       simulate=self.simulate,
                       sim_cell=self.sim_cell or None, roughing=self.roughing,
                       stepdown=self.stepdown, allowance=self.allowance,
                       rough_radius=self.rough_radius or None)

    def plan(self, context):
        """Steps: each surface, the stages of Ô, ordering, simulation, roughing (Esc
        cancels between them in the UI, ``operators.stepped``)."""
        model = prepare_model(context, _selected_surfaces(context))
        options = self.toolpath_options()

        def work(progress):
            plan = yield from toolpath_steps(model, options, progress)
            return lambda context: self._finish(plan)
        return StepPlan("toolpath", step_count(model, options), work)

    refusals = (ToolpathError,)
    budget_label = "toolpath"

    def _finish(self, plan):
        tw.write_toolpath(plan, self.curves)
        message = plan.message()
        if plan.roughing is not None:
            message += "; " + plan.rough_message()
        self.report({'INFO'}, message)
        return {'FINISHED'}


class FREEFORM_OT_export_gcode(bpy.types.Operator, ExportHelper):
    """Write the G-code of the selected toolpath (recomputed from its sources at this
    chord tolerance)"""
    bl_idname = "freeform.export_gcode"
    bl_label = "Export G-code"
    bl_options = {'REGISTER'}
    freeform_icon = 'EXPORT'

    filename_ext = ".ngc"
    filter_glob: bpy.props.StringProperty(default="*.ngc;*.nc;*.gcode;*.tap",
                                          options={'HIDDEN'})
    dialect: bpy.props.EnumProperty(name="Dialect", items=DIALECT_ITEMS, default='LINUXCNC')
    units: bpy.props.EnumProperty(name="Units", items=UNIT_ITEMS, default='MM')
    chord_tolerance: bpy.props.FloatProperty(
        name="Chord Tolerance", default=1e-4, min=0.0, precision=6, subtype='DISTANCE',
        unit='LENGTH', description="Largest distance of the cut lines from the curves")
    arcs: bpy.props.BoolProperty(
        name="Arcs (G2/G3)", default=False,
        description="Fit G2/G3 arcs (fewer blocks); lines and arcs together stay within "
                    "the chord tolerance of the exact curves")
    origin: bpy.props.EnumProperty(name="Work Origin", items=ORIGIN_ITEMS, default='WORLD')

    @classmethod
    def poll(cls, context):
        return toolpath_result(context) is not None

    def execute(self, context):
        result = toolpath_result(context)
        try:
            # lines and arcs share the chord tolerance: the polylines within half of it,
            # the arcs within half of the polylines (the program's default arc tolerance)
            plan = replan(context, result,
                          self.chord_tolerance / 2 if self.arcs else self.chord_tolerance)
            path, programs = export_gcode(self.filepath, plan, context.scene, self.dialect,
                                          self.units, arcs=self.arcs,
                                          origin=self.origin.lower().replace("_", "-"))
        except ToolpathError as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        self.report({'INFO'}, f"wrote {path}: {plan.message()}; {program_message(programs)}")
        return {'FINISHED'}


# ------------------------------------------------------------------ CLI
def _arguments(parser):
    parser.add_argument("--tool-radius", type=float, required=True, help="ball-end radius")
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--spacing", type=float, help="guaranteed pass spacing δ")
    how.add_argument("--scallop", type=float, help="scallop height h (curvature bound)")
    parser.add_argument("--direction", type=str.lower, choices=["u", "v", "auto"],
                        default="auto", help="pass direction (auto: the shorter path)")
    parser.add_argument("--side", type=str.lower, choices=["up", "normal"], default="up",
                        help="tool side: facing up on average, or along S_u x S_v")
    parser.add_argument("--flip", action="store_true", help="mill the other side")
    parser.add_argument("--feed", type=float, default=1.0,
                        help="cutting feed, scene units per minute (default 1)")
    parser.add_argument("--plunge-feed", type=float, default=None,
                        help="plunge feed (default: the feed)")
    parser.add_argument("--safe-height", type=float, default=None,
                        help="tip height of rapids (default: highest tip + radius)")
    parser.add_argument("--chord-tolerance", type=float, default=None,
                        help="chord tolerance of the cut lines (default radius / 1000)")
    parser.add_argument("--offset-tolerance", type=float, default=None,
                        help="offset approximation tolerance (default radius / 1000)")
    parser.add_argument("--no-extension", dest="extend", action="store_false",
                        help="do not extend open edges near another surface along their "
                             "cross-boundary tangents (on by default)")
    parser.add_argument("--dialect", type=str.lower, choices=list(DIALECTS),
                        default="linuxcnc")
    parser.add_argument("--units", type=str.lower, choices=["mm", "inch"], default="mm")
    parser.add_argument("--arcs", action="store_true",
                        help="fit G2/G3 arcs (fewer blocks); lines and arcs together stay "
                             "within the chord tolerance")
    parser.add_argument("--origin", type=str.lower, choices=list(ORIGINS), default="world",
                        help="work origin: the world origin, or the stock's top corner "
                             "(min x, min y, max z) or top centre")
    parser.add_argument("--objects", nargs="+", metavar="NAME",
                        help="surface objects (default: every NURBS surface not a result)")
    parser.add_argument("--files", nargs="+", metavar="PATH",
                        help=".blend files or folders of them, one program each")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="G-code file (a folder, or several --files: one <file>.ngc "
                             "each)")
    parser.add_argument("--simulate", action="store_true",
                        help="height-map simulation: print the remaining scallop and gouge")
    parser.add_argument("--sim-cell", type=float, default=None,
                        help="simulation cell size (default: 256 cells across)")
    parser.add_argument("--roughing", action="store_true",
                        help="also rough the stock in layers (flat end mill); its program "
                             "is written beside the finishing one as <name>_rough.ngc")
    parser.add_argument("--stepdown", type=float, default=None,
                        help="roughing layer depth (default: the tool radius)")
    parser.add_argument("--allowance", type=float, default=None,
                        help="material left above the surface by roughing "
                             "(default: tool radius / 10)")
    parser.add_argument("--rough-tool-radius", dest="rough_radius", type=float, default=None,
                        help="flat end mill radius (default: --tool-radius)")
    parser.add_argument("--blend", default=None, metavar="FILE",
                        help="save the scene with the toolpath objects here")


def _cli_objects(scene, names, where):
    if names:
        return cli.named_objects(names, where)
    return [ob for ob in scene.objects
            if ob.type == 'SURFACE' and ob.get(results.SOURCE_KEY) is None]


def _program_path(out, stem, several):
    path = Path(out)
    if path.is_dir() or str(out).endswith(("/", "\\")):
        return path / f"{stem}.ngc"
    if several:
        return path.with_name(f"{path.stem}_{stem}{path.suffix or '.ngc'}")
    return path


def _line_tolerance(args):
    """The polylines' chord tolerance: with ``--arcs`` half of it, so that lines and arcs
    (fitted within the other half) stay within the user's tolerance of the curves."""
    if not args.arcs or not args.tool_radius > 0:  # (a bad radius is reported by the plan)
        return args.chord_tolerance
    chord = args.chord_tolerance if args.chord_tolerance is not None else \
        default_chord_tolerance(args.tool_radius)
    return 0.5 * chord


def _command(args):
    options = Options(radius=args.tool_radius, spacing=args.spacing, scallop=args.scallop,
                      direction=args.direction, side=args.side, flip=args.flip,
                      feed=args.feed, plunge_feed=args.plunge_feed,
                      safe_height=args.safe_height, chord_tol=_line_tolerance(args),
                      offset_tol=args.offset_tolerance, extend=args.extend,
                      simulate=args.simulate, sim_cell=args.sim_cell,
                      roughing=args.roughing, stepdown=args.stepdown,
                      allowance=args.allowance, rough_radius=args.rough_radius)
    files = cli.blend_files(args.files) if args.files else [None]
    if args.blend and len(files) > 1:
        raise cli.CommandError("--blend saves one scene: give one .blend in --files")
    planned = []
    for path in files:  # every plan first: an error leaves no program behind
        if path is not None:
            try:
                bpy.ops.wm.open_mainfile(filepath=str(path))
            except RuntimeError as error:
                raise cli.CommandError(f"cannot open {str(path)!r}: {error}") from None
        where = str(path) if path is not None else "scene"
        scene = bpy.context.scene
        objects = _cli_objects(scene, args.objects, where)
        try:
            plan = plan_toolpath(bpy.context, objects, options)
        except ToolpathError as error:
            raise cli.CommandError(f"{where}: {error}") from None
        print(f"freeform: {plan.message()}", flush=True)
        if plan.roughing is not None:
            print(f"freeform: {plan.rough_message()}", flush=True)
        stem = Path(path).stem if path is not None else (
            Path(bpy.data.filepath).stem if bpy.data.filepath else "toolpath")
        stock = plan_stock(plan) if args.origin != "world" else None
        planned.append((stem, plan, unit_scale(scene), stock))
        if args.blend and len(files) == 1:
            tw.write_toolpath(plan)
            bpy.ops.wm.save_as_mainfile(filepath=args.blend)
            print(f"freeform: wrote {args.blend}")
    if args.out:
        targets = [_program_path(args.out, stem, len(files) > 1) for stem, *_ in planned]
        for target, (_, plan, scale, stock) in zip(targets, planned):
            programs = [(target, plan.toolpath)]
            if plan.roughing is not None:
                programs.append((rough_path(target), plan.roughing))
            for path, toolpath in programs:
                try:
                    write_gcode(str(path), toolpath, dialect=args.dialect,
                                units=args.units, unit_scale=scale, arcs=args.arcs,
                                origin=args.origin, stock=stock)
                except OSError as error:
                    raise cli.CommandError(f"cannot write {str(path)!r}: "
                                           f"{error.strerror or error}") from None
                print(f"freeform: wrote {path}")
    return cli.EXIT_OK


classes = (FREEFORM_OT_toolpath, FREEFORM_OT_export_gcode)
cli_commands = (
    cli.Command("toolpath", "ball-end finishing toolpath of NURBS surfaces with a "
                "guaranteed spacing; writes G-code", _arguments, _command),
)
demo_steps = (wavy_toolpath, teapot_toolpath)
