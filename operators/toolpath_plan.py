"""Planning a milling toolpath (thesis 5.2) from Blender objects, shared by
``freeform.toolpath``, ``freeform.export_gcode``, the CLI ``toolpath`` and its demo steps.

The selected NURBS surfaces are read in world space (lengths in scene units) and milled
together as one model by a ball-end tool: adaptive isocurves with a proven spacing
(Alg. 5.1; from the spacing δ or from a scallop height h with the curvature bound), the
tool centre on the offset by the radius (its guaranteed bound reported), passes in a
zig-zag joined on the surface or by retract / rapid / plunge (``core.toolpath``). The
whole plan is computed before anything is written, so a failure leaves the scene and
the disk as they were; the sources are only read.

G-code coordinates are the tool tip, turned from scene units into mm or inch through the
scene's unit scale (``unit_settings.scale_length``: 1 unit = 1 m by default), with the
world origin as work zero unless a stock preset is asked for (``plan_stock``).
"""
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import bpy
import numpy as np

from ..core.offset import OffsetError
from ..core.toolpath import (finishing_steps, gcode, order_passes, rough_passes,
                             save_program, simulate, smooth_pieces, stock_box)
from . import convert
from . import toolpath_write as tw
from .progress import Progress
from .stepped import drain


class ToolpathError(ValueError):
    """Bad input or a model that cannot be milled; one line naming the cause."""


@dataclass
class Options:
    """What a toolpath run needs (lengths in scene units, feeds in scene units/min)."""
    radius: float
    spacing: float = None
    scallop: float = None
    direction: str = "auto"
    side: str = "up"
    flip: bool = False
    feed: float = 1.0
    plunge_feed: float = None
    safe_height: float = None
    chord_tol: float = None
    offset_tol: float = None
    extend: bool = True         # open edges near another surface extended (5.2.2)
    simulate: bool = False
    sim_cell: float = None
    roughing: bool = False
    stepdown: float = None      # default: the tool radius
    allowance: float = None     # default: a tenth of the tool radius
    rough_radius: float = None  # flat end mill; default: the ball's radius

    def to_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        return cls(**{k: data[k] for k in cls.__dataclass_fields__ if k in data})


@dataclass
class Plan:
    """A computed toolpath: the source objects, the core ``Toolpath`` and its info."""
    objects: list
    options: Options
    toolpath: object
    info: dict
    simulation: object = None
    roughing: object = None  # a core.toolpath.Roughing when asked for

    def rough_message(self):
        rp = self.roughing
        return (f"roughing: {len(rp.layers)} layers, {sum(map(len, rp.loops))} loops, "
                f"cutting {rp.length('cut'):.4g}, air {rp.air_length:.4g}, "
                f"{rp.time / 60:.3g} min; links at depth {rp.links['depth']}, over the "
                f"layer above {rp.links['above']}, retracts {rp.links['retract']}; "
                f"allowance ≥ {rp.allowance:.3g} "
                f"(model bound {rp.tessellation_bound:.2g})")

    def message(self):
        tp, info = self.toolpath, self.info
        head = self.objects[0].name + (f" (+{len(self.objects) - 1})"
                                       if len(self.objects) > 1 else "")
        text = (f"{head} toolpath: {len(tw.ordered_cuts(tp))} passes, cutting "
                f"{tp.length('cut'):.4g} + links {tp.length('link'):.4g}, air "
                f"{tp.air_length:.4g} ({tp.retracts} retracts), {tp.time / 60:.3g} min; "
                f"spacing ≤ {info['max_spacing']:.4g} (δ {info['delta']:.4g}), "
                f"offset bound {info['offset_bound']:.2g}, chord {info['chord_tol']:.2g}")
        if "scallop" in info:
            text += f", scallop ≤ {info['scallop']:.4g}"
        if "unreachable_share" in info:
            text += (f"; Ô: clear of every surface to r − {info['clearance_bound']:.2g}, "
                     f"{100 * info['unreachable_share']:.3g}% of the area unreachable from "
                     f"above")
        sim = self.simulation
        if sim is not None:
            text += (f"; simulated: scallop {sim.max_scallop:.3g}, gouge {sim.max_gouge:.2g} "
                     f"({100 * sim.gouge_share:.2g}% of the milled area)")
        return text


def read_model(objects):
    """``[(obj, [world-space surface Spline])]``: every object must be a NURBS surface;
    anything else is a ``ToolpathError`` naming it."""
    model = []
    for obj in objects:
        if obj.type != 'SURFACE':
            raise ToolpathError(f"object {obj.name!r}: not a NURBS surface ({obj.type})")
        try:
            splines = convert.splines_from_object(obj, world=True)
        except convert.ConversionError as error:
            raise ToolpathError(str(error)) from None
        flat = [i for i, s in enumerate(splines) if s.nvar != 2]
        if flat:
            raise ToolpathError(f"object {obj.name!r}: spline {flat[0]} has a single row "
                                "(a surface needs two directions)")
        model.append((obj, splines))
    if not model:
        raise ToolpathError("no NURBS surface selected")
    return model


def plan_toolpath(context, objects, options, progress=None):
    """Compute the toolpath of ``objects`` (nothing is written). Raises ToolpathError."""
    model = prepare_model(context, objects)
    own = progress is None
    progress = progress or Progress("toolpath", step_count(model, options), context)
    if own:
        progress.__enter__()
    try:
        return drain(toolpath_steps(model, options, progress))
    finally:
        if own:
            progress.__exit__(None, None, None)


class Model:
    """The objects to mill, read: ``objects``, ``surfaces`` (world-space smooth pieces,
    the offset needs a continuous normal: Blender's float32 Bézier form) and their
    ``owners`` (object names)."""

    def __init__(self, model):
        self.objects = [obj for obj, _ in model]
        pieces = [(obj.name, p) for obj, splines in model for s in splines
                  for p in smooth_pieces(s)[0]]
        self.owners = [name for name, _ in pieces]
        self.surfaces = [p for _, p in pieces]


def prepare_model(context, objects):
    """``objects`` read into a :class:`Model` (a ToolpathError names a bad one)."""
    context.view_layer.update()  # world matrices of objects moved since the last update
    return Model(read_model(objects))


def step_count(model, options):
    """Progress steps of :func:`toolpath_steps`."""
    return len(model.surfaces) + 1 + bool(options.simulate) + bool(options.roughing)


def toolpath_steps(model, options, progress):
    """The toolpath plan computed step by step: a generator yielding after each surface,
    each stage of Ô, the ordering, the simulation and the roughing (so the modal operator
    can stop between them); returns the :class:`Plan`. Raises ToolpathError."""
    surfaces, owners = model.surfaces, model.owners
    try:
        passes, info = yield from finishing_steps(
            surfaces, options.radius, spacing=options.spacing, scallop=options.scallop,
            direction=options.direction, side=options.side, flip=options.flip,
            chord_tol=options.chord_tol, offset_tol=options.offset_tol,
            extend=options.extend,
            on_surface=lambda i: progress.step(f"surface {i + 1}/{len(surfaces)}"))
        if not passes:
            raise ToolpathError("no milling pass on the model")
        toolpath = order_passes(passes, info, safe_height=options.safe_height,
                                feed=options.feed, plunge_feed=options.plunge_feed)
        progress.step("ordered")
        yield "ordered", None
        simulation = None
        if options.simulate:
            simulation = simulate(toolpath, surfaces, options.sim_cell or auto_cell(toolpath))
            progress.step("simulated")
            yield "simulated", None
        roughing = None
        if options.roughing:
            flat = options.rough_radius or options.radius
            roughing = rough_passes(
                surfaces, flat, options.stepdown or options.radius,
                0.1 * options.radius if options.allowance is None else options.allowance,
                safe_height=options.safe_height,
                feed=options.feed, plunge_feed=options.plunge_feed)
            progress.step("roughed")
    except (ValueError, OffsetError) as error:
        if isinstance(error, ToolpathError):
            raise
        if "no milling-reachable area" in str(error):  # name the objects, not pieces
            names = ", ".join(repr(n) for n in dict.fromkeys(owners))
            raise ToolpathError(f"object {names}: no milling-reachable area from above "
                                f"(tool radius {options.radius:g})") from None
        raise ToolpathError(str(error)) from None
    return Plan(model.objects, options, toolpath, info, simulation, roughing)


def auto_cell(toolpath, cells=256):
    """A simulation cell giving about ``cells`` cells across the path's larger side."""
    tips = np.concatenate([m.points for m in toolpath.moves if m.kind == "cut"])
    extent = float(np.ptp(tips[:, :2], axis=0).max()) + 2.0 * toolpath.info["radius"]
    return extent / cells


def unit_scale(scene):
    """Metres per scene unit (Blender's unit scale)."""
    return float(scene.unit_settings.scale_length)


def rough_path(target):
    """The roughing program beside the finishing one: ``<stem>_rough<suffix>``."""
    target = Path(target)
    return target.with_name(f"{target.stem}_rough{target.suffix or '.ngc'}")


def plan_stock(plan):
    """The stock box (lo, hi) of a plan: the roughing's, else the model's bounding box
    grown by the tool radius (the work-origin presets of the G-code refer to it)."""
    if plan.roughing is not None:
        return plan.roughing.stock
    surfaces = [p for _, splines in read_model(plan.objects) for s in splines
                for p in smooth_pieces(s)[0]]
    return stock_box(surfaces, plan.info["radius"])


def export_gcode(path, plan, scene, dialect="linuxcnc", units="mm", arcs=False,
                 origin="world"):
    """Write the plan's program to ``path``, and its roughing (when planned) to
    ``rough_path(path)``, both with the same work ``origin`` (a preset of
    ``core.toolpath.ORIGINS``) and G2/G3 ``arcs`` on or off; atomic: no partial file on
    error. Returns (the paths as text, the programs)."""
    programs = [(path, plan.toolpath)]
    if plan.roughing is not None:
        programs.append((rough_path(path), plan.roughing))
    written, texts = [], []
    stock = plan_stock(plan) if origin != "world" else None
    for target, toolpath in programs:
        try:
            text = gcode(toolpath, dialect=dialect.lower(), units=units.lower(),
                         unit_scale=unit_scale(scene), arcs=arcs, origin=origin,
                         stock=stock)
            written.append(save_program(str(target), text))
            texts.append(text)
        except ValueError as error:
            raise ToolpathError(str(error)) from None
        except OSError as error:
            raise ToolpathError(f"cannot write {str(target)!r}: "
                                f"{error.strerror or error}") from None
    return (written[0] if len(written) == 1 else ", ".join(map(str, written))), texts


def program_message(texts):
    """Block counts of written programs for the info line."""
    return "; ".join(f"{t.blocks} blocks ({t.arcs} arcs, {t.lines} lines), origin "
                     f"{t.origin_name}" for t in texts)


def replan(context, result, chord_tol=None):
    """The plan of a toolpath result, recomputed from its stored options and sources."""
    if result is None:
        raise ToolpathError("no toolpath selected (run Milling Toolpath first)")
    options = Options.from_dict(json.loads(result["freeform_toolpath_options"]))
    if chord_tol is not None:
        options.chord_tol = chord_tol
    if options.safe_height is None:  # the program rapids where the result says it does
        options.safe_height = float(result["freeform_safe_height"])
    names = list(result["freeform_sources"])
    missing = [n for n in names if n not in bpy.data.objects]
    if missing:
        raise ToolpathError(f"{result.name}: source {missing[0]!r} is gone")
    return plan_toolpath(context, [bpy.data.objects[n] for n in names], options)
