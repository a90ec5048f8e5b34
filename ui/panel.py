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


def draw_object_menu_entry(self, context):
    self.layout.separator()
    self.layout.menu(FREEFORM_MT_object.bl_idname)


def register_menus():
    bpy.types.VIEW3D_MT_object.append(draw_object_menu_entry)


def unregister_menus():
    bpy.types.VIEW3D_MT_object.remove(draw_object_menu_entry)


classes = (FREEFORM_PT_main, FREEFORM_MT_object)
