"""Freeform: exact analysis of NURBS surfaces in Blender. Registration only.

Two phases, so that the base UI always loads:

1. preferences, the sidebar panel, the Object menu entry and the ``freeform`` CLI
   command (none of them imports the bundled wheels);
2. the bundled wheels (trimesh, manifold3d) and the action modules with their operators
   (``operators.load()``). If a wheel fails to import, phase 2 is skipped and the panel,
   the preferences and the CLI say what is missing.

Imports are relative: installed, the package is ``bl_ext.<repo>.freeform``.
"""
import bpy

from . import operators
from .operators import cli
from .ui import panel, preferences

CLI_COMMAND = "freeform"

_registered_classes = []
cli_handle = None


def _register_classes(classes):
    for cls in classes:
        bpy.utils.register_class(cls)
        _registered_classes.append(cls)


def register():
    try:
        _register_phases()
    except Exception:
        unregister()  # leave nothing half-registered behind
        raise


def _register_phases():
    global cli_handle
    # phase 1: always loads
    _register_classes(preferences.classes + panel.classes)
    panel.register_menus()
    cli_handle = bpy.utils.register_cli_command(CLI_COMMAND, cli.main)
    # phase 2: needs the bundled wheels
    if operators.load():
        _register_classes(operators.classes())
    else:
        print("Freeform: bundled packages missing, operators not loaded: "
              + "; ".join(operators.missing_wheels))


def unregister():
    global cli_handle
    if cli_handle is not None:
        bpy.utils.unregister_cli_command(cli_handle)
        cli_handle = None
    panel.unregister_menus()
    for cls in reversed(_registered_classes):
        bpy.utils.unregister_class(cls)
    _registered_classes.clear()
    operators.unload()
