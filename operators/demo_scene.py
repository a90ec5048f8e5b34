"""The demo's shared state and scene helpers, for the demo steps of every action module.

A demo run is a list of steps, functions ``step(run: DemoRun)``: the ``demo_steps`` of
each registered action module (``operators.ACTION_MODULES``), in registry order (see
``operators/demo.py``). A step may add objects, record numbers in ``run.summary`` and ask
for renders with ``run.add_view``.
"""
from dataclasses import dataclass, field
from pathlib import Path

import bpy
from mathutils import Vector

from .rendering import VIEW_DIRECTION

SAMPLES_COLLECTION = "Samples"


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
    coloured by their order materials); ``flat`` renders material colours under flat
    light (a drawing seen from above, such as paper sheets, keeps its colours and its
    text); ``frame`` (objects, default all shown) is what the camera fits, to show a
    detail of a larger scene."""
    name: str
    objects: list
    direction: Vector = VIEW_DIRECTION
    after: object = None
    colors: dict = None
    key: list = None
    title: str = ""
    xray: float = None
    color_type: str = None
    flat: bool = False
    frame: list = None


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
        """Ask for a render; ``style`` takes View's colors, key, title, xray, color_type,
        flat and frame."""
        self.views.append(View(name, list(objects), direction, after, **style))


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
