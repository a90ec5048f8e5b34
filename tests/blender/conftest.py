"""Blender test set-up: the whole extension imported as package ``freeform``.

The repository root is the extension package, whatever the clone's folder is called, so
it is loaded from ``ROOT/__init__.py`` under the name ``freeform`` (inside Blender it
would be ``bl_ext.<repo>.freeform``; relative imports make both work).
"""
import sys
from pathlib import Path

import bpy
import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT / "tools") not in sys.path:
    sys.path.append(str(ROOT / "tools"))  # appended: tools/build.py shadows nothing
from headless import load_extension  # noqa: E402 (tools/headless.py, ./run demo's loader)


@pytest.fixture(scope="session")
def freeform_package():
    """The extension package ``freeform`` (imported once per session, not registered)."""
    return load_extension()


@pytest.fixture
def empty_blender():
    """Blender reset to empty factory settings."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy


@pytest.fixture
def freeform(freeform_package, empty_blender):
    """Empty factory Blender with the add-on registered; unregistered afterwards."""
    freeform_package.register()
    try:
        yield freeform_package
    finally:
        freeform_package.unregister()
