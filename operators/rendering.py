"""Workbench renders: the camera, light and world set-up, framing objects, one render of
chosen objects into a PNG, and the colour legend composited beside a render. Shared by
the demo and the ``analyze`` CLI."""
from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

from ..core import colormap
from ..ui import legend

CAMERA_NAME = "Freeform Demo Camera"
WORLD_NAME = "Freeform Demo World"
RENDER_SIZE = (960, 720)
VIEW_DIRECTION = Vector((1.0, -1.35, 0.95)).normalized()  # from the target towards the camera
HIGH_VIEW_DIRECTION = Vector((0.8, -1.0, 1.6)).normalized()  # for flat-ish surfaces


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


def style_view(scene, view):
    """Workbench colour source and X-ray for one view (see ``View``)."""
    shading = scene.display.shading
    shading.color_type = view.color_type or (
        'OBJECT' if view.colors else 'MATERIAL' if view.flat else 'VERTEX')
    shading.light = 'FLAT' if view.flat else 'STUDIO'
    for obj in view.objects:
        if view.colors and obj.name in view.colors:
            obj.color = (*colormap.srgb_to_linear(view.colors[obj.name]), 1.0)
    shading.show_xray = view.xray is not None
    if view.xray is not None:
        shading.xray_alpha = view.xray


def render_png(context, objects, path, direction=VIEW_DIRECTION):
    """Workbench render of ``objects`` (everything else hidden) into ``path``."""
    scene = context.scene
    setup_workbench(scene)
    camera = demo_camera(scene)
    aspect = RENDER_SIZE[0] / RENDER_SIZE[1]
    hidden = {ob.name: ob.hide_render for ob in scene.objects}
    shown = {ob.name for ob in objects}
    try:
        for ob in scene.objects:
            ob.hide_render = ob.name not in shown and ob != camera
        frame_camera(camera, objects, direction, aspect)
        scene.render.filepath = str(path)
        bpy.ops.render.render(write_still=True)
    finally:
        for ob in scene.objects:
            ob.hide_render = hidden.get(ob.name, False)
    return Path(path)


def legend_after(result_name):
    """A ``View.after`` callback: write the legend of the analysis result ``result_name``
    beside the render (``<render>_legend.png``) and composite it in."""
    def after(path):
        spec = legend.legend_spec(bpy.data.objects.get(result_name))
        if spec is None:
            return []
        raster = legend.legend_raster(spec)
        legend_path = path.with_name(path.stem + "_legend.png")
        colormap.write_png(legend_path, raster)
        legend.composite_png(path, raster)
        return [legend_path]

    return after
