"""The Freeform sidebar tab (View3D > Sidebar > Freeform) and the Object > Freeform menu.

Both list the operators of the action registry (``operators.menu_operators()``), so a new
operator appears in them once its module is registered; action modules add their own
sub-panels with ``bl_parent_id = "FREEFORM_PT_main"``. When phase 2 of the registration
failed, both say which bundled package is missing instead.
"""
import bpy

from .. import operators
from .preferences import draw_missing_wheels


def draw_operators(layout):
    for cls in operators.menu_operators():
        layout.operator(cls.bl_idname, icon=getattr(cls, "freeform_icon", 'NONE'))


class FREEFORM_PT_main(bpy.types.Panel):
    bl_idname = "FREEFORM_PT_main"
    bl_label = "Freeform"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Freeform"

    def draw(self, context):
        layout = self.layout
        if operators.missing_wheels:
            draw_missing_wheels(layout)
            return
        draw_operators(layout.column(align=True))


class FREEFORM_MT_object(bpy.types.Menu):
    bl_idname = "FREEFORM_MT_object"
    bl_label = "Freeform"

    def draw(self, context):
        layout = self.layout
        if operators.missing_wheels:
            layout.label(text="Freeform: bundled packages missing (see Preferences)", icon='ERROR')
            return
        draw_operators(layout)


def _analysis_result(context):
    """The analysis mesh of the active object (itself, or the result of its source)."""
    ob = context.active_object
    if ob is None:
        return None
    if ob.get("freeform_kind") == "analysis":
        return ob
    for other in context.scene.objects:
        if other.get("freeform_kind") == "analysis" and other.get("freeform_source") == ob.name:
            return other
    return None


def _fmt(value):
    from ..core.colormap import format_value
    return format_value(value)


class FREEFORM_PT_analysis(bpy.types.Panel):
    """Analysis settings (scene.freeform_analysis, registered with the operators) and the
    ranges of the active analysis."""
    bl_idname = "FREEFORM_PT_analysis"
    bl_label = "Surface Analysis"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Freeform"
    bl_parent_id = "FREEFORM_PT_main"

    @classmethod
    def poll(cls, context):
        return (not operators.missing_wheels and context.scene is not None
                and hasattr(context.scene, "freeform_analysis"))

    def draw(self, context):
        layout = self.layout
        settings = context.scene.freeform_analysis
        col = layout.column(align=True)
        col.prop(settings, "property", text="")
        row = col.row(align=True)
        row.prop(settings, "resolution_mode", text="")
        row.prop(settings, "resolution", text="")
        col.prop(settings, "range_mode", text="Range")
        if settings.range_mode == 'USER':
            row = col.row(align=True)
            row.prop(settings, "range_min")
            row.prop(settings, "range_max")
        from ..core.analysis import PROPERTIES
        spec = PROPERTIES.get(settings.property)
        if spec is not None and "up" in spec.options:
            col.prop(settings, "up_axis", expand=True)
        if spec is not None and "slope_bands" in spec.outputs:
            col.prop(settings, "slope_angles")
        if spec is not None and "trichotomy_regions" in spec.outputs:
            col.prop(settings, "regions")
        layout.operator("freeform.analyze", icon='MOD_SMOOTH')
        row = layout.row(align=True)
        row.prop(settings, "live", toggle=True, icon='REC')
        row.prop(settings, "show_legend", toggle=True, icon='COLOR')
        box = layout.column(align=True)
        box.prop(settings, "tool_radii")
        box.operator("freeform.tool_regions", icon='MOD_SCREW')
        row = layout.row(align=True)
        row.prop(settings, "silhouette_axis", text="")
        row.operator("freeform.silhouette", icon='MOD_OUTLINE')
        result = _analysis_result(context)
        if result is None or not ("freeform_range" in result
                                  or result.get("freeform_range_undefined")):
            return
        info = layout.box().column(align=True)
        unit = result.get("freeform_unit", "")
        info.label(text=f"{result.get('freeform_label', '')} of {result.get('freeform_source', '')}")
        lo, hi = result.get("freeform_range", (float("nan"), float("nan")))
        stale = " (updating)" if result.get("freeform_range_stale") else ""
        spec = PROPERTIES.get(result.get("freeform_property"))
        what = spec.range_label if spec is not None else "Exact"
        if result.get("freeform_range_undefined"):
            info.label(text=f"{what}: undefined (degenerate surface)", icon='ERROR')
        else:
            info.label(text=f"{what}: [{_fmt(lo)}, {_fmt(hi)}] {unit}{stale}")
        s_lo, s_hi = result.get("freeform_sampled_range", (0.0, 0.0))
        info.label(text=f"Sampled: [{_fmt(s_lo)}, {_fmt(s_hi)}] {unit}")
        undefined = int(result.get("freeform_undefined", 0))
        info.label(text=f"Undefined points: {undefined}", icon='ERROR' if undefined else 'NONE')
        if "freeform_developable" in result:
            info.label(text="Developable within tolerance" if result["freeform_developable"]
                       else "Not developable")
        areas = result.get("freeform_region_areas")
        if areas:
            total = sum(areas.values()) or 1.0
            for name, area in areas.items():
                if area > 0:
                    info.label(text=f"{name}: {100 * area / total:.1f}% ({_fmt(area)})")


def draw_object_menu_entry(self, context):
    self.layout.separator()
    self.layout.menu(FREEFORM_MT_object.bl_idname)


def register_menus():
    bpy.types.VIEW3D_MT_object.append(draw_object_menu_entry)


def unregister_menus():
    bpy.types.VIEW3D_MT_object.remove(draw_object_menu_entry)


classes = (FREEFORM_PT_main, FREEFORM_MT_object, FREEFORM_PT_analysis)
