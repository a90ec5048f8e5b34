"""Registration of the extension: both phases, the wheel fallback, the CLI, the manifest."""
import importlib.util
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import bpy

ROOT = Path(__file__).resolve().parents[2]


def _load_build_tool():
    spec = importlib.util.spec_from_file_location("freeform_build_tool", ROOT / "tools" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build_tool = _load_build_tool()


def test_register_and_unregister_twice(freeform_package, empty_blender):
    for _ in range(2):
        freeform_package.register()
        assert hasattr(bpy.types, "FREEFORM_PT_main")
        assert hasattr(bpy.types, "FREEFORM_MT_object")
        assert hasattr(bpy.types, "FREEFORM_OT_demo")
        assert freeform_package.cli_handle is not None
        freeform_package.unregister()
        assert not hasattr(bpy.types, "FREEFORM_PT_main")
        assert not hasattr(bpy.types, "FREEFORM_OT_demo")
        assert freeform_package.cli_handle is None


def test_panel_is_in_the_sidebar_tab(freeform):
    panel = bpy.types.FREEFORM_PT_main
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ('VIEW_3D', 'UI', "Freeform")


def test_panel_and_menu_list_the_registry(freeform):
    listed = freeform.operators.menu_operators()
    assert listed, "the registry lists at least the demo operator"
    assert all(cls.bl_idname.startswith("freeform.") for cls in listed)
    assert all(cls.__name__.startswith("FREEFORM_OT_") for cls in listed)
    draw_funcs = bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    assert freeform.ui.panel.draw_object_menu_entry in draw_funcs


def test_object_menu_entry_is_removed(freeform_package, empty_blender):
    freeform_package.register()
    freeform_package.unregister()
    draw_funcs = bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    assert freeform_package.ui.panel.draw_object_menu_entry not in draw_funcs


def test_preferences_use_the_package_name(freeform):
    prefs = freeform.ui.preferences.FREEFORM_preferences
    assert prefs.is_registered and prefs.bl_idname == freeform.__name__
    assert freeform.ui.preferences.get().samples_per_span == 12


def test_every_action_module_declares_classes(freeform):
    modules = freeform.operators.loaded_modules()
    assert [m.__name__.rpartition(".")[2] for m in modules] == freeform.operators.ACTION_MODULES
    for module in modules:
        assert isinstance(module.classes, (list, tuple)) and module.classes, module.__name__


def test_missing_wheel_keeps_the_base_ui(freeform_package, empty_blender, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "manifold3d", None)  # import manifold3d -> ImportError
    freeform_package.register()
    try:
        assert hasattr(bpy.types, "FREEFORM_PT_main")
        assert not hasattr(bpy.types, "FREEFORM_OT_demo")
        missing = freeform_package.operators.missing_wheels
        assert len(missing) == 1 and missing[0].startswith("manifold3d:")
        assert freeform_package.operators.menu_operators() == []
        # the CLI says what is missing, in one line, with its own exit code
        code = freeform_package.operators.cli.main(["demo", "--out", "unused"])
        assert code == freeform_package.operators.cli.EXIT_MISSING_WHEELS
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "manifold3d" in err[0]
    finally:
        freeform_package.unregister()
    assert freeform_package.operators.missing_wheels == []
    # with the wheel back, everything registers again
    monkeypatch.undo()
    freeform_package.register()
    try:
        assert hasattr(bpy.types, "FREEFORM_OT_demo")
    finally:
        freeform_package.unregister()


def test_cli_help_and_errors(freeform, capsys):
    cli = freeform.operators.cli
    assert cli.main(["--help"]) == cli.EXIT_OK
    assert "demo" in capsys.readouterr().out
    assert cli.main(["no-such-command"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freeform: error:")
    assert cli.main(["demo", "--bogus"]) == cli.EXIT_USAGE
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_failure_is_one_line_without_traceback(freeform, capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    code = freeform.operators.cli.main(["demo", "--out", str(blocker / "out"), "--no-render"])
    assert code == freeform.operators.cli.EXIT_FAILED
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freeform: error: demo:")
    assert "Traceback" not in err[0]


def _validate(path):
    return subprocess.run(
        [sys.executable, str(build_tool.extension_tool()), "validate", str(path),
         "--valid-tags", str(build_tool.valid_tags())],
        capture_output=True, text=True)


def test_manifest_validates():
    result = _validate(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_staged_package_validates(tmp_path):
    """The build's staging step: the add-on files plus a manifest listing wheels."""
    wheels = []
    for name in ("trimesh-4.0.0-py3-none-any.whl", "manifold3d-3.0.0-cp311-cp311-win_amd64.whl"):
        path = tmp_path / "wheels" / name
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(b"")
        wheels.append(path)
    stage = build_tool.stage_package(tmp_path / "stage", wheels)
    assert (stage / "__init__.py").is_file() and (stage / "core" / "spline" / "spline.py").is_file()
    assert not (stage / "tests").exists() and not (stage / "run").exists()
    manifest = (stage / "blender_manifest.toml").read_text()
    assert 'wheels = ["./wheels/trimesh-4.0.0-py3-none-any.whl", ' in manifest
    result = _validate(stage)
    assert result.returncode == 0, result.stdout + result.stderr


INSTALL_SCRIPT = """
import sys
import bpy
result = bpy.ops.extensions.package_install_files(
    filepath=sys.argv[1], repo="user_default", enable_on_install=True)
package = sys.modules["bl_ext.user_default.freeform"]
assert result == {'FINISHED'}, result
assert hasattr(bpy.types, "FREEFORM_PT_main") and hasattr(bpy.types, "FREEFORM_OT_demo")
assert package.ui.preferences.get().samples_per_span == 12  # enabled: real preferences
assert "bl_ext.user_default.freeform" in bpy.context.preferences.addons
print("installed-ok")
"""


def test_source_builds_into_an_installable_extension(tmp_path):
    """blender_ext.py build on the checkout (the manifest's [build] excludes) gives a zip
    that installs and enables as ``bl_ext.user_default.freeform`` (wheels come from the
    test environment here; ``./run build`` bundles them)."""
    archive = tmp_path / "freeform.zip"
    result = subprocess.run(
        [sys.executable, str(build_tool.extension_tool()), "build", "--source-dir", str(ROOT),
         "--output-filepath", str(archive), "--valid-tags", str(build_tool.valid_tags())],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    with zipfile.ZipFile(archive) as zf:
        top = {name.split("/")[0] for name in zf.namelist()}
    assert {"__init__.py", "blender_manifest.toml", "core", "operators", "ui", "samples"} <= top
    assert not top & {"tests", "bench", "tools", "run", "out", "dist", "wheels", ".venv", ".git"}
    home = tmp_path / "home"
    env = dict(os.environ, HOME=str(home), BLENDER_USER_RESOURCES=str(home / "blender"))
    installed = subprocess.run([sys.executable, "-c", INSTALL_SCRIPT, str(archive)],
                               capture_output=True, text=True, env=env, timeout=300)
    assert "installed-ok" in installed.stdout, installed.stdout + installed.stderr


WHEELS_SCRIPT = """
import sys, importlib.metadata
import bpy
result = bpy.ops.extensions.package_install_files(
    filepath=sys.argv[1], repo="user_default", enable_on_install=True)
assert result == {'FINISHED'}, result
assert "bl_ext.user_default.freeform" in bpy.context.preferences.addons
local = bpy.utils.user_resource('EXTENSIONS', path=".local")
found = sorted(p.name for p in __import__("pathlib").Path(local).rglob("*.dist-info"))
print("dist-info:", " ".join(found))
"""


def test_built_zip_bundles_exactly_the_pinned_wheels_and_installs(tmp_path):
    """``tools/build.py`` as ``./run build`` runs it (downloads from PyPI, into tmp): the
    manifest inside the zip names the pinned trimesh and manifold3d wheels, one manifold3d
    per platform, and Blender installs the zip and its wheels and enables it."""
    pins = build_tool.pins
    archive, names = build_tool.build(dist_dir=tmp_path / "dist", wheel_dir=tmp_path / "wheels")
    with zipfile.ZipFile(archive) as zf:
        manifest = build_tool.tomllib.loads(zf.read("blender_manifest.toml").decode())
        assert sorted(manifest["wheels"]) == sorted(f"./{n}" for n in names if n.endswith(".whl"))
    lock = pins.read_pins(ROOT / "requirements-dev.txt")
    listed = [build_tool.wheel_requirement(w) for w in manifest["wheels"]]
    assert listed.count(f"trimesh=={lock['trimesh']}") == 1
    assert listed.count(f"manifold3d=={lock['manifold3d']}") == len(build_tool.PLATFORMS)
    assert set(listed) == {f"trimesh=={lock['trimesh']}", f"manifold3d=={lock['manifold3d']}"}
    platforms = {w.split("-")[-1] for w in manifest["wheels"] if "manifold3d" in w}
    assert len(platforms) == len(build_tool.PLATFORMS)
    home = tmp_path / "home"
    env = dict(os.environ, HOME=str(home), BLENDER_USER_RESOURCES=str(home / "blender"))
    installed = subprocess.run([sys.executable, "-c", WHEELS_SCRIPT, str(archive)],
                               capture_output=True, text=True, env=env, timeout=300)
    assert "dist-info:" in installed.stdout, installed.stdout + installed.stderr
    line = next(l for l in installed.stdout.splitlines() if l.startswith("dist-info:"))
    assert f"manifold3d-{lock['manifold3d']}.dist-info" in line
    assert f"trimesh-{lock['trimesh']}.dist-info" in line


def test_progress_prints_lines_in_background(freeform, capsys):
    from freeform.operators.progress import Progress

    assert bpy.app.background
    with Progress("work", total=2) as progress:
        progress.step("first")
        progress.add_steps(1)
        progress.step("second")
        progress.step()
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[:4] == ["freeform: work: 2 step(s)", "freeform: work [1/2] first",
                         "freeform: work [2/3] second", "freeform: work [3/3]"]
    assert lines[4].startswith("freeform: work: done in ")
