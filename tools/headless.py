"""Run a Freeform CLI subcommand with the pip ``bpy`` module (no Blender executable).

    python tools/headless.py demo --out out

is what ``blender -b --factory-startup --command freeform demo --out out`` does: start from
an empty factory scene, register the add-on from this checkout (as package ``freeform``,
whatever the clone's folder is called) and call the same CLI handler Blender would.
"""
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_extension(name="freeform"):
    """Import the repository root as the package ``name`` (once: later calls return the
    module already in ``sys.modules``). Also used by ``tests/blender/conftest.py``."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, ROOT / "__init__.py", submodule_search_locations=[str(ROOT)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]  # a failed import leaves no half-initialised package
        raise
    return module


def main(argv):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    freeform = load_extension()
    freeform.register()
    try:
        return freeform.operators.cli.main(argv)
    finally:
        freeform.unregister()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
