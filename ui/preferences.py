"""Add-on preferences (Edit > Preferences > Add-ons > Freeform)."""
import bpy

from .. import operators

# The root package: "freeform" in tests, "bl_ext.<repo>.freeform" when installed.
ADDON_ID = __package__.rpartition(".")[0]


class FREEFORM_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    samples_per_span: bpy.props.IntProperty(
        name="Samples per Knot Span",
        description="Density of analysis meshes: samples along each parameter in every knot span",
        default=12, min=2, max=128,
    )
    work_budget_mib: bpy.props.IntProperty(
        name="Work Budget (MiB)",
        description="Largest allocation one step of an operator or CLI command may make; "
                    "a step that would need more refuses and says what it needed",
        default=1024, min=16, soft_max=16384,
    )
    time_limit: bpy.props.FloatProperty(
        name="Time Limit (s)",
        description="Wall time after which a refining run stops with a message "
                    "(0: no limit)",
        default=0.0, min=0.0, soft_max=3600.0,
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "samples_per_span")
        layout.prop(self, "work_budget_mib")
        layout.prop(self, "time_limit")
        if operators.missing_wheels:
            draw_missing_wheels(layout)


def draw_missing_wheels(layout):
    """Say which bundled packages failed to import, and what to do about it."""
    box = layout.box()
    box.label(text="Freeform could not load its bundled packages:", icon='ERROR')
    for line in operators.missing_wheels:
        box.label(text=line)
    box.label(text="Install the Freeform build for this platform and restart Blender.")


class _Defaults:
    """Preference values when the add-on was registered without Blender's add-on manager
    (tests, ``tools/headless.py``): the defaults declared above."""

    def __getattr__(self, name):
        prop = FREEFORM_preferences.__annotations__.get(name)
        if prop is None:
            raise AttributeError(name)
        return prop.keywords.get("default")


def get(context=None):
    """The Freeform preferences, or their defaults when not enabled as an add-on."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else _Defaults()


classes = (FREEFORM_preferences,)
