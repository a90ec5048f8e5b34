"""Blender operators: one module per user action, plus the helpers they share.

Registry
--------
Every action module named in ``ACTION_MODULES`` exposes

- ``classes``: the bpy classes it registers, in registration order (operators, their
  property groups, sub-panels with ``bl_parent_id = "FREEFORM_PT_main"``, ...);
- optionally ``cli_commands``: :class:`operators.cli.Command` entries, the subcommands of
  ``blender --command freeform``;
- optionally ``demo_steps``: functions ``step(run)`` the demo runs, in registry order
  (``demo.py``; ``demo_scene.DemoRun`` is what a step gets).

Action modules import helpers, never each other. The helpers, one role each:

- reading and choosing: ``convert`` (Blender data <-> core splines), ``selection``
  (selected objects as surfaces, number fields), ``settings`` (the panel's scene
  settings and shared enum items);
- result writing: ``results`` (the "Freeform" collection, results by source and kind),
  ``analysis_mesh`` (analysis meshes: sampling from ``core.analysis``, ``analysis_write``,
  ``region_meshes``), ``analysis_extras`` (trichotomy regions, slope bands), ``live``
  (the Live update handler), ``bezier_output`` (curves as Bézier curves within a proven
  tolerance: ``to_bezier`` and the "As Bézier" option of the curve results);
- rendering: ``rendering`` (Workbench set-up, camera, renders, legends), ``demo_scene``
  (the demo run's state and collections);
- running: ``cli`` (subcommands), ``progress`` (progress reports), ``stepped`` (long
  operators run in steps: modal with Esc to cancel in the UI, at once otherwise),
  ``limits`` (the preferences' work budget).

Operators among ``classes`` appear in the Freeform sidebar panel and in Object > Freeform,
in the order listed, unless ``'INTERNAL'`` is in their ``bl_options``; an optional class
attribute ``freeform_icon`` names the icon shown there. To add an action,
write ``operators/<action>.py`` with ``classes`` (and ``cli_commands``) and append its name
here.

Action modules may import the bundled wheels (``BUNDLED_WHEELS``). This package itself and
the shared helpers (``cli``, ``progress``, ``convert``) must not at import time: the root
``__init__`` imports them in phase 1, which has to load even when a wheel is broken.
"""
import importlib

# Action modules, in panel order. Append yours.
ACTION_MODULES = [
    "demo",
    "offset",
    "analyze",
    "tool_regions",
    "silhouette",
    "to_bezier",
    "paper_layout",
    "toolpath",
]

# Import names of the wheels bundled in the extension zip (see tools/build.py).
BUNDLED_WHEELS = ("trimesh", "manifold3d")

_loaded_modules = []
missing_wheels = []  # one line per wheel that failed to import, e.g. "manifold3d: No module ..."


def load():
    """Phase 2 of the registration: import the bundled wheels, then the action modules.

    Returns True when everything is loaded. When a wheel fails to import, nothing is
    loaded and ``missing_wheels`` says why; an error inside an action module itself is a
    bug and propagates.
    """
    unload()
    for name in BUNDLED_WHEELS:
        try:
            importlib.import_module(name)
        except Exception as error:  # ImportError, but also OSError from a native library
            missing_wheels.append(f"{name}: {type(error).__name__}: {error}".strip())
    if missing_wheels:
        return False
    _loaded_modules.extend(importlib.import_module(f".{name}", __name__) for name in ACTION_MODULES)
    return True


def unload():
    """Forget what ``load`` found (the modules stay imported; registration is undone by
    the root ``unregister``)."""
    _loaded_modules.clear()
    missing_wheels.clear()


def loaded_modules():
    """The action modules imported by the last successful ``load``."""
    return list(_loaded_modules)


def classes():
    """Every bpy class of the loaded action modules, in registration order."""
    return [cls for module in _loaded_modules for cls in module.classes]


def menu_operators():
    """Operator classes shown in the panel and the Object menu."""
    import bpy

    return [cls for cls in classes()
            if issubclass(cls, bpy.types.Operator)
            and 'INTERNAL' not in getattr(cls, "bl_options", set())]


def cli_commands():
    """The CLI subcommands of the loaded action modules."""
    return [command for module in _loaded_modules for command in getattr(module, "cli_commands", ())]
