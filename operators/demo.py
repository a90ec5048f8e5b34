"""Demo scene: the bundled samples as editable NURBS surfaces, read back exactly, shown
as coloured analysis meshes, rendered with Workbench and saved.

A run is a list of steps, ``DEMO_STEPS``: functions ``step(run: DemoRun)`` executed in
order. Each may add objects, record numbers in ``run.summary`` and ask for renders with
``run.add_view``. Later capabilities append their own steps (e.g. curvature on the wavy
surface). After the steps, ``run_demo`` renders every view (unless told not to) and
saves ``freeform_demo.blend`` plus ``freeform_demo.json`` (the summary) in its folder.

Sources go into the "Samples" collection, results into the "Freeform" collection
(``operators/results.py``); rerunning the demo replaces both.
"""
import colorsys
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

from ..core import basis, colormap, samples
from ..core.colormap import srgb_to_linear
from ..ui import legend, preferences
from . import analyze, cli, convert, demo_offset, demo_toolpath
from .progress import Progress

SAMPLES_COLLECTION = "Samples"
CAMERA_NAME = "Freeform Demo Camera"
WORLD_NAME = "Freeform Demo World"
BLEND_NAME = "freeform_demo.blend"
SUMMARY_NAME = "freeform_demo.json"
RENDER_SIZE = (960, 720)
VIEW_DIRECTION = Vector((1.0, -1.35, 0.95)).normalized()  # from the target towards the camera
HIGH_VIEW_DIRECTION = Vector((0.8, -1.0, 1.6)).normalized()  # for flat-ish surfaces


@dataclass
class View:
    """One render: the objects it shows, written to ``<name>.png``; ``after(path)``, when
    given, runs once the PNG is written (e.g. to composite a legend) and may return more
    paths it wrote.

    ``colors`` (object name -> sRGB (3,)) renders those objects in flat object colours
    instead of their colour attributes (curves and NURBS results have none); ``key``
    ((label, sRGB) pairs) is composited into the corner so the render says what is what;
    ``xray`` (alpha in (0, 1)) shows what lies inside (a source within its offset);
    ``color_type`` overrides Workbench's colour source (e.g. 'MATERIAL': toolpath passes
    coloured by their order materials)."""
    name: str
    objects: list
    direction: Vector = VIEW_DIRECTION
    after: object = None
    colors: dict = None
    key: list = None
    title: str = ""
    xray: float = None
    color_type: str = None


@dataclass
class DemoRun:
    """State shared by the demo steps."""
    context: object
    samples_per_span: int
    sources: dict = field(default_factory=dict)    # name -> (source object, list[Spline] written)
    views: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    out_dir: Path = None  # where steps may write files (G-code); None from the operator

    @property
    def scene(self):
        return self.context.scene

    def add_view(self, name, objects, direction=VIEW_DIRECTION, after=None, **style):
        """Ask for a render; ``style`` takes View's colors, key, title, xray and
        color_type."""
        self.views.append(View(name, list(objects), direction, after, **style))


# ------------------------------------------------------------------- helpers
def fresh_collection(scene, name):
    """The collection ``name`` linked to the scene, emptied of a previous run's objects
    (and their data)."""
    collection = bpy.data.collections.get(name)
    if collection is None:
        collection = bpy.data.collections.new(name)
    if collection.name not in scene.collection.children:
        scene.collection.children.link(collection)
    for obj in list(collection.objects):
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if isinstance(data, bpy.types.Curve) and data.users == 0:
            bpy.data.curves.remove(data)
    return collection


def hide_in_viewport(context, collection):
    """Hide a collection in the view layer (the eye icon), e.g. sources under their
    analysis meshes; the objects themselves are left as they are."""
    for layer_collection in context.view_layer.layer_collection.children:
        if layer_collection.collection == collection:
            layer_collection.hide_viewport = True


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


DEMO_STEPS = [
    add_sample_surfaces,
    add_converted_meshes,
    *demo_offset.DEMO_STEPS,
    *analyze.DEMO_STEPS,
    *demo_toolpath.DEMO_STEPS,
]


# ------------------------------------------------------------------- rendering
def setup_workbench(scene):
    """Workbench, studio light, objects coloured by their colour attribute."""
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.render.resolution_x, scene.render.resolution_y = RENDER_SIZE
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    scene.render.image_settings.color_mode = 'RGB'
    scene.view_settings.view_transform = 'Standard'  # attribute colours as they are
    shading = scene.display.shading
    shading.light = 'STUDIO'
    shading.color_type = 'VERTEX'  # "Attribute" in the UI
    shading.show_cavity = False
    world = bpy.data.worlds.get(WORLD_NAME) or bpy.data.worlds.new(WORLD_NAME)
    world.color = (0.18, 0.19, 0.21)
    scene.world = world


def demo_camera(scene):
    camera = bpy.data.objects.get(CAMERA_NAME)
    if camera is None:
        camera = bpy.data.objects.new(CAMERA_NAME, bpy.data.cameras.new(CAMERA_NAME))
    if camera.name not in scene.collection.objects:
        scene.collection.objects.link(camera)
    camera.data.type = 'ORTHO'
    scene.camera = camera
    return camera


def world_corners(objects):
    corners = [obj.matrix_world @ Vector(corner) for obj in objects for corner in obj.bound_box]
    return np.array([tuple(c) for c in corners])


def frame_camera(camera, objects, direction, aspect):
    """Point the orthographic camera along -direction at the objects and fit them."""
    corners = world_corners(objects)
    centre = Vector(corners.mean(axis=0))
    radius = float(np.linalg.norm(corners - np.array(centre), axis=1).max())
    camera.rotation_mode = 'QUATERNION'
    camera.rotation_quaternion = (-direction).to_track_quat('-Z', 'Y')
    camera.location = centre + direction * (3.0 * radius + 1.0)
    bpy.context.view_layer.update()
    to_camera = np.array(camera.matrix_world.inverted())
    local = (to_camera[:3, :3] @ corners.T).T + to_camera[:3, 3]
    lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
    mid = (lo + hi) / 2
    camera.location = camera.matrix_world @ Vector((mid[0], mid[1], 0.0))
    width, height = hi - lo
    camera.data.ortho_scale = 1.08 * max(width, height * aspect)
    camera.data.clip_end = 8.0 * radius + 10.0


def _style_view(scene, view):
    """Workbench colour source and X-ray for one view (see ``View``)."""
    shading = scene.display.shading
    shading.color_type = view.color_type or ('OBJECT' if view.colors else 'VERTEX')
    for obj in view.objects:
        if view.colors and obj.name in view.colors:
            obj.color = (*srgb_to_linear(view.colors[obj.name]), 1.0)
    shading.show_xray = view.xray is not None
    if view.xray is not None:
        shading.xray_alpha = view.xray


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
            _style_view(scene, view)
            frame_camera(camera, view.objects, view.direction, aspect)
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
    """Run ``DEMO_STEPS`` in the context's scene; returns the :class:`DemoRun`."""
    run = DemoRun(context=context, samples_per_span=preferences.get(context).samples_per_span,
                  out_dir=None if out_dir is None else Path(out_dir))
    for step in DEMO_STEPS:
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
    with Progress("demo", total=len(DEMO_STEPS) + 1, context=context) as progress:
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
