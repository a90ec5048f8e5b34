"""Demo scene: the bundled samples as editable NURBS surfaces, read back exactly, shown
as coloured analysis meshes, rendered with Workbench and saved.

A run is a list of steps, functions ``step(run: DemoRun)`` executed in order: the
``demo_steps`` of every action module in ``ACTION_MODULES`` order (this module's own two
first: the samples and their read-back meshes; ``demo_scene`` holds what steps share).
Each may add objects, record numbers in ``run.summary`` and ask for renders with
``run.add_view``; a new action adds its steps by exposing ``demo_steps``. After the
steps, ``run_demo`` renders every view (unless told not to) and saves
``freeform_demo.blend`` plus ``freeform_demo.json`` (the summary) in its folder.

Sources go into the "Samples" collection, results into the "Freeform" collection
(``operators/results.py``); rerunning the demo replaces both.
"""
import colorsys
import importlib
import json
import time
from pathlib import Path

import bpy
import numpy as np

from ..core import colormap, samples
from ..core.colormap import srgb_to_linear
from ..core.spline import basis
from ..ui import legend, preferences
from . import cli, convert
from .demo_scene import SAMPLES_COLLECTION, DemoRun, fresh_collection, hide_in_viewport
from .progress import Progress
from . import ACTION_MODULES
from .rendering import (HIGH_VIEW_DIRECTION, RENDER_SIZE, VIEW_DIRECTION, demo_camera,
                        frame_camera, setup_workbench, style_view)

BLEND_NAME = "freeform_demo.blend"
SUMMARY_NAME = "freeform_demo.json"


# ------------------------------------------------------------------- helpers
def span_samples(knots, order, per_span):
    """Parameters with ``per_span`` intervals in every non-empty knot span, ends included."""
    breaks = basis.breakpoints(knots, order)
    steps = np.linspace(0.0, 1.0, per_span + 1)[:-1]
    inner = (breaks[:-1, None] + np.diff(breaks)[:, None] * steps).ravel()
    return np.append(inner, breaks[-1])


def sample_grid(spline, per_span):
    """Points (nu, nv, 3) of a surface spline on ``span_samples`` in both parameters."""
    us, vs = (span_samples(k, o, per_span) for k, o in zip(spline.knots, spline.orders))
    return spline.grid(us, vs)


def to_breakpoint_parameters(t, breaks):
    """Map Blender's unit-spaced parameters back to the original breakpoints: parameter j
    is breakpoint j, linearly in between (how ``convert`` writes non-Blender knots)."""
    return np.interp(t, np.arange(len(breaks), dtype=float), breaks)


def roundtrip_deviation(original, read_back, count=25):
    """Largest distance between a written spline and what was read back, on a
    ``count``² grid in matching parameters."""
    grids = []
    for axis in range(2):
        lo, hi = read_back.domain[axis]
        grids.append(np.linspace(lo, hi, count))
    ours = [to_breakpoint_parameters(g, basis.breakpoints(k, o))
            for g, k, o in zip(grids, original.knots, original.orders)]
    return float(np.max(np.linalg.norm(original.grid(*ours) - read_back.grid(*grids), axis=-1)))


HEIGHT_STOPS = np.array([  # sRGB: blue, cyan, green, yellow, red
    [0.05, 0.15, 0.85], [0.0, 0.75, 0.9], [0.1, 0.8, 0.25], [0.95, 0.85, 0.1], [0.9, 0.15, 0.1],
])


def height_colours(values):
    """Linear RGBA (..., 4) for scalar values, blue (lowest) to red (highest)."""
    values = np.asarray(values, dtype=float)
    span = np.ptp(values)
    t = (values - values.min()) / span if span > 0 else np.zeros_like(values)
    stops = np.linspace(0.0, 1.0, len(HEIGHT_STOPS))
    rgb = srgb_to_linear(np.stack([np.interp(t, stops, HEIGHT_STOPS[:, c]) for c in range(3)], axis=-1))
    return np.concatenate([rgb, np.ones(values.shape + (1,))], axis=-1)


def patch_colour(index):
    """A distinct linear RGBA colour per patch (golden-ratio hue steps)."""
    hue = (index * 0.618034) % 1.0
    return np.array([*srgb_to_linear(colorsys.hsv_to_rgb(hue, 0.55, 0.95)), 1.0])


# ------------------------------------------------------------------- steps
def add_sample_surfaces(run):
    """The teapot (32 Bézier patches, one object) and the wavy B-spline surface as
    editable NURBS surface objects in the "Samples" collection, side by side."""
    collection = fresh_collection(run.scene, SAMPLES_COLLECTION)
    wanted = {"Teapot": samples.teapot(), "Wavy Surface": [samples.wavy_surface()]}
    for name, splines in wanted.items():
        obj = convert.surface_object_from_spline(name, splines, collection=collection)
        run.sources[name] = (obj, splines)
    run.sources["Wavy Surface"][0].location.x = 7.0


def add_converted_meshes(run):
    """Read every sample back from Blender (``convert.splines_from_object``) and show each
    spline as an analysis mesh over its source: teapot patches coloured by patch, the
    wavy surface by height. Records each source's round-trip deviation; hides the
    sources under their meshes (the eye icon of "Samples")."""
    deviations = {}
    for name, (obj, written) in run.sources.items():
        read_back = convert.splines_from_object(obj)
        if len(read_back) != len(written):
            raise cli.CommandError(f"{name}: wrote {len(written)} splines, read {len(read_back)}")
        deviations[name] = max(roundtrip_deviation(a, b) for a, b in zip(written, read_back))
        several = len(read_back) > 1
        meshes = []
        for index, spline in enumerate(read_back):
            points = sample_grid(spline, run.samples_per_span)
            if several:
                colour = np.broadcast_to(patch_colour(index), points.shape[:2] + (4,))
            else:
                colour = height_colours(points[..., 2])
            # one result per (source, kind): a kind per patch keeps all 32 teapot meshes
            mesh = convert.mesh_object_from_grid(
                f"{name} {index:02d}" if several else f"{name} Mesh", points, {"Color": colour},
                source=obj, kind=f"demo mesh {index:02d}" if several else "demo mesh")
            mesh.matrix_world = obj.matrix_world
            meshes.append(mesh)
        direction = VIEW_DIRECTION if several else HIGH_VIEW_DIRECTION
        run.add_view(name.lower().replace(" ", "_"), meshes, direction)
    run.summary["roundtrip_max_deviation"] = deviations
    hide_in_viewport(run.context, bpy.data.collections[SAMPLES_COLLECTION])


demo_steps = (add_sample_surfaces, add_converted_meshes)


def demo_steps_of_actions():
    """Every demo step, in order: the ``demo_steps`` of each registered action module in
    ``ACTION_MODULES`` order (this module's first). Imports the action modules by name,
    as the registry does, so no action module imports another."""
    package = __name__.rpartition(".")[0]
    modules = [importlib.import_module(f"{package}.{name}") for name in ACTION_MODULES]
    return [step for module in modules for step in getattr(module, "demo_steps", ())]


def render_views(run, out_dir, progress):
    """One PNG per view; everything else in the scene is hidden while it renders."""
    scene = run.scene
    setup_workbench(scene)
    camera = demo_camera(scene)
    aspect = RENDER_SIZE[0] / RENDER_SIZE[1]
    hidden_before = {obj.name: obj.hide_render for obj in scene.objects}
    written = []
    try:
        for view in run.views:
            shown = {obj.name for obj in view.objects}
            for obj in scene.objects:
                obj.hide_render = obj.name not in shown and obj != camera
            style_view(scene, view)
            frame_camera(camera, view.frame or view.objects, view.direction, aspect)
            path = out_dir / f"{view.name}.png"
            scene.render.filepath = str(path)
            bpy.ops.render.render(write_still=True)
            written.append(path)
            if view.key:
                legend.composite_png(path, colormap.key_raster(view.key, view.title))
            if view.after is not None:
                written += list(view.after(path) or ())
            progress.step(f"rendered {path.name}")
    finally:
        for obj in scene.objects:
            obj.hide_render = hidden_before.get(obj.name, False)
        setup_workbench(scene)
        scene.display.shading.show_xray = False
    return written


# ------------------------------------------------------------------- entry points
def build_demo(context, progress=None, out_dir=None):
    """Run every action's demo steps in the context's scene; returns the :class:`DemoRun`.
    ``out_dir`` is where steps may write files (G-code); None from the operator."""
    run = DemoRun(context=context, samples_per_span=preferences.get(context).samples_per_span,
                  out_dir=None if out_dir is None else Path(out_dir))
    for step in demo_steps_of_actions():
        started = time.perf_counter()
        step(run)
        run.summary.setdefault("step_seconds", {})[step.__name__] = round(time.perf_counter() - started, 3)
        if progress is not None:
            progress.step(step.__name__)
    return run


def run_demo(out_dir, context=None, render=True):
    """Build the demo, render its views into ``out_dir`` and save the .blend there.
    Returns the written paths."""
    context = context or bpy.context
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    # steps, then one render per view (known only after the steps), then the save
    with Progress("demo", total=len(demo_steps_of_actions()) + 1, context=context) as progress:
        run = build_demo(context, progress, out_dir)
        progress.add_steps(len(run.views) if render else 0)
        written = render_views(run, out_dir, progress) if render else []
        blend = out_dir / BLEND_NAME
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
        written.append(blend)
        progress.step(f"saved {blend.name}")
    run.summary["seconds"] = round(time.perf_counter() - started, 3)
    run.summary["outputs"] = [path.name for path in written]
    summary = out_dir / SUMMARY_NAME
    summary.write_text(json.dumps(run.summary, indent=2) + "\n")
    written.append(summary)
    return written


class FREEFORM_OT_demo(bpy.types.Operator):
    """Build the demo scene: sample NURBS surfaces and their analysis meshes"""
    bl_idname = "freeform.demo"
    bl_label = "Build Demo Scene"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'SURFACE_NSURFACE'

    def execute(self, context):
        try:
            run = build_demo(context)
        except (convert.ConversionError, cli.CommandError) as error:
            self.report({'ERROR'}, str(error))
            return {'CANCELLED'}
        self.report({'INFO'}, f"Freeform demo: {len(run.sources)} samples, {len(run.views)} views")
        return {'FINISHED'}


# ------------------------------------------------------------------- CLI
def _demo_arguments(parser):
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--no-render", action="store_true", help="skip the PNG renders")


def _demo_command(args):
    try:
        written = run_demo(args.out, render=not args.no_render)
    except OSError as error:
        raise cli.CommandError(f"cannot write to {args.out!r}: {error.strerror or error}") from None
    for path in written:
        print(f"freeform: wrote {path}")
    return cli.EXIT_OK


classes = (FREEFORM_OT_demo,)
cli_commands = (
    cli.Command("demo", "build the demo scene from the bundled samples, render it and save it",
                _demo_arguments, _demo_command),
)
