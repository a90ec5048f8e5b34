"""Build the installable extension zip (``./run build``).

1. Download the bundled wheels, ``--only-binary=:all: --no-deps`` for CPython 3.11, into
   ``wheels/`` (gitignored): trimesh (pure Python, one wheel) and manifold3d (one wheel
   per platform), in exactly the versions ``requirements-dev.txt`` pins (the lock the
   tests ran against; ``./run upgrade`` moves it).
2. Stage the add-on into a temporary folder: root ``__init__.py``, ``core/``,
   ``operators/``, ``ui/``, ``samples/``, the wheels, and a copy of
   ``blender_manifest.toml`` with ``wheels = [...]`` written into it. The committed
   manifest lists no wheels because a fresh clone has none.
3. ``blender_ext.py build`` (the extension tool shipped in the bpy module) into ``dist/``,
   then ``blender_ext.py validate`` on the zip.
"""
import argparse
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

import pins  # tools/pins.py (this folder is on sys.path when run as a script)

ROOT = Path(__file__).resolve().parents[1]
WHEEL_DIR = ROOT / "wheels"
DIST_DIR = ROOT / "dist"

PACKAGE_FILES = ["__init__.py"]
PACKAGE_DIRS = ["core", "operators", "ui", "samples"]
PYTHON_VERSION = "3.11"

# Blender platform -> pip --platform tags it accepts (pip takes the best match).
PLATFORMS = {
    "linux-x64": ["manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_11_0_arm64"],
    "macos-x64": ["macosx_11_0_x86_64", "macosx_10_14_x86_64"],
}
PURE_WHEELS = ["trimesh"]            # py3-none-any: one wheel for every platform
PLATFORM_WHEELS = ["manifold3d"]     # native: one wheel per platform


class BuildError(Exception):
    pass


def bpy_scripts_dir():
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("the bpy module is not installed in this Python (run ./run build)")
    found = sorted(Path(spec.submodule_search_locations[0]).glob("*/scripts"))
    if not found:
        raise BuildError("bpy module without scripts/ folder")
    return found[-1]


def extension_tool():
    return bpy_scripts_dir() / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"


def valid_tags():
    return bpy_scripts_dir() / "modules" / "_bpy_internal" / "extensions" / "tags.py"


def pinned(name):
    """``name==version`` as the dev lock pins it: the zip bundles what the tests ran with."""
    try:
        return pins.pinned(name, pins.DEV_LOCK)
    except pins.PinError as error:
        raise BuildError(str(error)) from None


def bundled_wheels():
    """The wheels the zip must hold: (requirement, Blender platform or None, pip tags)."""
    any_platform = next(iter(PLATFORMS.values()))
    wanted = [(pinned(name), None, any_platform) for name in PURE_WHEELS]
    wanted += [(pinned(name), platform, tags) for name in PLATFORM_WHEELS
               for platform, tags in PLATFORMS.items()]
    return wanted


def download_wheel(requirement, platform_tags, wheel_dir=WHEEL_DIR):
    """``pip download`` one wheel for the given platform tags into ``wheel_dir``."""
    wheel_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                   "--only-binary=:all:", "--python-version", PYTHON_VERSION,
                   "--implementation", "cp", "--dest", tmp, requirement]
        for tag in platform_tags:
            command += ["--platform", tag]
        result = subprocess.run(command, capture_output=True, text=True)
        found = sorted(Path(tmp).glob("*.whl"))
        if result.returncode != 0 or len(found) != 1:
            detail = (result.stderr or result.stdout).strip().splitlines()
            raise BuildError(f"pip download {requirement} for {platform_tags[0]} failed: "
                             + (detail[-1] if detail else f"{len(found)} wheels"))
        target = wheel_dir / found[0].name
        shutil.move(found[0], target)
        return target


def download_wheels(wheel_dir=WHEEL_DIR):
    """Every bundled wheel, for every platform in ``PLATFORMS``; returns their paths."""
    wheels = []
    for requirement, platform, tags in bundled_wheels():
        path = download_wheel(requirement, tags, wheel_dir)
        print(f"build: {platform or 'any platform'}: {path.name}")
        wheels.append(path)
    return wheels


def wheel_requirement(filename):
    """``name==version`` of a wheel file name (``manifold3d-4.0.0-cp311-...whl``)."""
    name, version = Path(filename).name.split("-")[:2]
    return f"{pins.normalise(name)}=={version}"


def pinned_requirements():
    """The normalised ``name==version`` set the zip must bundle."""
    found = set()
    for requirement, _, _ in bundled_wheels():
        name, version = requirement.split("==")
        found.add(f"{pins.normalise(name)}=={version}")
    return found


def check_wheels(wheels):
    """The wheels are exactly the pinned versions, one per platform wheel."""
    want = sorted(pinned_requirements())
    have = sorted({wheel_requirement(w) for w in wheels})
    if have != want:
        raise BuildError(f"wheels {have} are not the pinned {want} (./run build downloads them)")
    if len(wheels) != len(bundled_wheels()):
        raise BuildError(f"{len(wheels)} wheels, expected {len(bundled_wheels())} (one per platform)")


def manifest_with_wheels(text, wheel_names):
    """The manifest text with a ``wheels = [...]`` key before its first table."""
    entry = "wheels = [" + ", ".join(f'"./wheels/{name}"' for name in wheel_names) + "]\n"
    lines = text.splitlines(keepends=True)
    first_table = next((i for i, line in enumerate(lines) if line.lstrip().startswith("[")
                        and not line.lstrip().startswith("[\"")), len(lines))
    return "".join(lines[:first_table]) + entry + "\n" + "".join(lines[first_table:])


def stage_package(stage, wheels, source=ROOT):
    """Copy the add-on files and ``wheels`` into ``stage`` with a manifest listing them."""
    stage = Path(stage)
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")
    for name in PACKAGE_FILES:
        shutil.copy2(source / name, stage / name)
    for name in PACKAGE_DIRS:
        shutil.copytree(source / name, stage / name, ignore=ignore)
    (stage / "wheels").mkdir()
    for wheel in wheels:
        shutil.copy2(wheel, stage / "wheels" / Path(wheel).name)
    manifest = (source / "blender_manifest.toml").read_text()
    staged = manifest_with_wheels(manifest, [Path(w).name for w in wheels])
    tomllib.loads(staged)  # still valid TOML
    (stage / "blender_manifest.toml").write_text(staged)
    return stage


def run_tool(*args):
    result = subprocess.run([sys.executable, str(extension_tool()), *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"blender_ext.py {args[0]} failed:\n{result.stdout}{result.stderr}")
    return result.stdout


def build(offline=False, dist_dir=DIST_DIR, wheel_dir=WHEEL_DIR):
    if offline:
        wheels = sorted(wheel_dir.glob("*.whl"))
        if not wheels:
            raise BuildError("--offline: no wheels in wheels/ yet")
        wanted = pinned_requirements()
        wheels = [w for w in wheels if wheel_requirement(w) in wanted]  # stale versions stay out
    else:
        wheels = download_wheels(wheel_dir)
    check_wheels(wheels)
    dist_dir.mkdir(parents=True, exist_ok=True)
    version = tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]
    archive = dist_dir / f"freeform-{version}.zip"
    with tempfile.TemporaryDirectory() as tmp:
        stage = stage_package(Path(tmp) / "freeform", wheels)
        run_tool("validate", str(stage), "--valid-tags", str(valid_tags()))
        run_tool("build", "--source-dir", str(stage), "--output-filepath", str(archive),
                 "--valid-tags", str(valid_tags()))
    run_tool("validate", str(archive), "--valid-tags", str(valid_tags()))
    with zipfile.ZipFile(archive) as zf:
        names = zf.namelist()
    unwanted = [n for n in names if n.split("/")[0] in {"tests", "bench", "tools", ".venv", "out", "dist"}]
    if unwanted:
        raise BuildError(f"zip contains development files: {unwanted[:5]}")
    return archive, names


def main(argv=None):
    parser = argparse.ArgumentParser(prog="./run build", description=__doc__.splitlines()[0])
    parser.add_argument("--offline", action="store_true", help="use the wheels already in wheels/")
    parser.add_argument("--dist", type=Path, default=DIST_DIR, help="output folder (dist/)")
    parser.add_argument("--wheels", type=Path, default=WHEEL_DIR, help="wheel folder (wheels/)")
    args = parser.parse_args(argv)
    try:
        archive, names = build(offline=args.offline, dist_dir=args.dist.resolve(),
                               wheel_dir=args.wheels.resolve())
    except BuildError as error:
        print(f"build: error: {error}", file=sys.stderr)
        return 1
    wheels = [n for n in names if n.endswith(".whl")]
    print(f"build: {archive}: {archive.stat().st_size / 1e6:.1f} MB, "
          f"{len(names)} files, {len(wheels)} wheels; validated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
