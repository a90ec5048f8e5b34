"""Scene settings of the analysis panel (``scene.freeform_analysis``) and the enum items
the analysis operators share; how an operator takes the panel's values as its defaults.

The settings hold the panel's choices (also read by Live and the legend); an operator's
``invoke`` copies them into its unset properties (``defaults_from_settings``).
"""
import bpy

from ..core.analysis import PROPERTIES
from ..core.analysis.sampling import MAX_PER_AXIS
from . import live

# ------------------------------------------------------------------ enum items
PROPERTY_ITEMS = [(pid, spec.label, f"{spec.label} ({spec.unit or 'no unit'}; thesis eq. "
                   f"{spec.equation})") for pid, spec in PROPERTIES.items()]
RESOLUTION_ITEMS = [
    ('SPAN', "Per Span", "Resolution counts sample intervals in every knot span"),
    ('SPLINE', "Per Spline", "Resolution counts samples along each whole spline direction"),
]
RANGE_ITEMS = [
    ('AUTO', "Auto", "Robust range of the samples (2nd to 98th percentile; symmetric for "
                     "signed properties)"),
    ('USER', "User", "Your minimum and maximum; values beyond are clamped to the end colours"),
    ('TRUE', "True", "The guaranteed range over the whole surface, from the exact property "
                     "spline"),
]
AXIS_ITEMS = [('X', "X", "World X axis"), ('Y', "Y", "World Y axis"), ('Z', "Z", "World Z axis")]


def _update_live(self, context):
    if self.live:
        live.prime(context.scene)


class FreeformAnalysisSettings(bpy.types.PropertyGroup):
    """Scene settings of the analysis panel (``scene.freeform_analysis``)."""
    property: bpy.props.EnumProperty(name="Property", items=PROPERTY_ITEMS, default='GAUSSIAN')
    resolution_mode: bpy.props.EnumProperty(name="Resolution", items=RESOLUTION_ITEMS,
                                            default='SPAN')
    resolution: bpy.props.IntProperty(name="Samples", default=12, min=1, soft_max=128,
                                      max=MAX_PER_AXIS,
                                      description="Samples per knot span or per spline")
    range_mode: bpy.props.EnumProperty(name="Range", items=RANGE_ITEMS, default='AUTO')
    range_min: bpy.props.FloatProperty(name="Min", default=-1.0)
    range_max: bpy.props.FloatProperty(name="Max", default=1.0)
    up_axis: bpy.props.EnumProperty(name="Up", items=AXIS_ITEMS, default='Z',
                                    description="Up direction of the steepness")
    slope_angles: bpy.props.StringProperty(
        name="Slope Bands", default="",
        description="Steepness: slope angles in degrees to contour, e.g. '30 45 60'")
    regions: bpy.props.BoolProperty(
        name="Regions", default=True,
        description="Trichotomy: parabolic lines and convex/concave/saddle meshes")
    live: bpy.props.BoolProperty(
        name="Live", default=False, update=_update_live,
        description="Re-analyse a source when its control points or transform change")
    show_legend: bpy.props.BoolProperty(name="Legend", default=True,
                                        description="Draw the colour legend in the viewport")
    tool_radii: bpy.props.StringProperty(
        name="Tool Radii", default="",
        description="Ball-end radii in scene units, e.g. '2 1 0.5'")
    silhouette_axis: bpy.props.EnumProperty(
        name="View", default='VIEW',
        items=[('VIEW', "View", "The active 3D view's direction (Z in background)")] + AXIS_ITEMS)

    @classmethod
    def register(cls):
        bpy.types.Scene.freeform_analysis = bpy.props.PointerProperty(type=cls)
        live.register_handler()
        from ..ui import legend
        legend.add_draw_handler()

    @classmethod
    def unregister(cls):
        from ..ui import legend
        legend.remove_draw_handler()
        live.unregister_handler()
        del bpy.types.Scene.freeform_analysis


def scene_settings(context):
    return getattr(context.scene, "freeform_analysis", None)


def defaults_from_settings(operator, settings, keys):
    """Copy each of ``keys`` from the scene settings into ``operator`` unless the caller
    set it (operator invoke: the panel's values are the defaults)."""
    for key in keys:
        if not operator.properties.is_property_set(key):
            setattr(operator, key, getattr(settings, key))
