"""The demo end to end: samples written to Blender, read back, rendered and saved."""
import json

import bpy
import numpy as np
import pytest


def _png_pixels(path):
    image = bpy.data.images.load(str(path))
    try:
        width, height = image.size
        pixels = np.empty(width * height * image.channels, dtype=np.float32)
        image.pixels.foreach_get(pixels)
        return pixels.reshape(height, width, image.channels)
    finally:
        bpy.data.images.remove(image)


@pytest.fixture(scope="module")
def demo_output(tmp_path_factory, freeform_package):
    """One demo run for the module (it renders, which takes a few seconds)."""
    out = tmp_path_factory.mktemp("demo")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    freeform_package.register()
    try:
        code = freeform_package.operators.cli.main(["demo", "--out", str(out)])
    finally:
        freeform_package.unregister()
    assert code == 0
    return out


def test_demo_writes_blend_and_renders(demo_output):
    blend = demo_output / "freeform_demo.blend"
    assert blend.is_file() and blend.stat().st_size > 50_000
    pngs = sorted(demo_output.glob("*.png"))
    names = {p.name for p in pngs}
    assert {"teapot.png", "wavy_surface.png", "teapot_offset.png", "curve_offset_raw.png",
            "curve_offset_trimmed.png", "wavy_surface_toolpath.png", "wavy_surface_stock.png",
            "teapot_toolpath.png", "parabolic_lines_bezier.png"} <= names
    for model in ("sphere", "teapot"):  # paper craft: strips, sheets, a readable detail
        assert {f"{model}_strips.png", f"{model}_sheets.png",
                f"{model}_sheet_detail.png"} <= names
        assert (demo_output / f"{model}_layout.pdf").is_file()
        assert list(demo_output.glob(f"{model}_layout_page*.svg"))


def test_demo_writes_toolpath_programs(demo_output):
    from tests.helpers.gcode_reader import read_gcode

    summary = json.loads((demo_output / "freeform_demo.json").read_text())
    for key, stem in (("wavy_toolpath", "wavy_surface"), ("teapot_toolpath", "teapot")):
        info = summary[key]
        assert info["gcode"] == f"{stem}.ngc"
        _, moves = read_gcode((demo_output / info["gcode"]).read_text())
        assert len(moves) > info["freeform_passes"]
    wavy = summary["wavy_toolpath"]
    assert wavy["sim_max_scallop"] <= 0.01 + 1e-3 + 0.02 ** 2 / 0.4  # h + chord + grid
    assert wavy["sim_gouge_share"] == 0.0


@pytest.mark.parametrize("name", ["teapot.png", "wavy_surface.png"])
def test_renders_are_not_blank(demo_output, name):
    rgb = _png_pixels(demo_output / name)[..., :3]
    assert rgb.shape[:2] == (720, 960)
    assert rgb.std(axis=(0, 1)).max() > 0.05, "more than a flat background"
    background = rgb[0, 0]
    covered = np.abs(rgb - background).max(axis=-1) > 0.02
    assert 0.15 < covered.mean() < 0.9, "the subject fills a good part of the frame"
    # coloured by attribute: many distinct hues, not one grey material
    assert len(np.unique((rgb[covered] * 8).astype(int), axis=0)) > 20


def _share_near(rgb, srgb, tol=0.12):
    """Share of pixels within ``tol`` of the sRGB colour (render PNGs are sRGB)."""
    return float((np.abs(rgb - np.asarray(srgb)).max(axis=-1) < tol).mean())


@pytest.mark.parametrize("name, result", [("curve_offset_raw.png", "LOOPS_SRGB"),
                                          ("curve_offset_trimmed.png", "TRIMMED_SRGB")])
def test_offset_renders_tell_source_and_result_apart(demo_output, freeform_package, name, result):
    """Source and result in distinct colours (lit, so matched loosely), with the key
    composited bottom left naming them."""
    style = freeform_package.operators.offset
    rgb = _png_pixels(demo_output / name)[::-1, :, :3]  # Blender images load bottom-up
    hue = lambda c: np.argmax(c)  # noqa: E731  dominant channel of the result colour
    result_srgb = np.asarray(getattr(style, result))
    dominant = np.argmax(rgb, axis=-1) == hue(result_srgb)
    strong = rgb.max(axis=-1) - rgb.min(axis=-1) > 0.3
    assert (dominant & strong).mean() > 0.005, "the result is drawn in its saturated colour"
    light = (rgb.min(axis=-1) > 0.6) & (rgb.max(axis=-1) - rgb.min(axis=-1) < 0.1)
    assert light.mean() > 0.002, "the source is drawn light"
    # the key: its swatches in the exact colours, bottom left
    corner = rgb[-120:, :400]
    assert _share_near(corner, result_srgb, 0.02) > 0.001
    assert _share_near(corner, style.SOURCE_SRGB, 0.02) > 0.001


def test_teapot_offset_render_shows_source_inside_its_offset(demo_output, freeform_package):
    style = freeform_package.operators.offset
    rgb = _png_pixels(demo_output / "teapot_offset.png")[::-1, :, :3]
    offset_only = rgb[..., 2] > rgb[..., 0] + 0.1  # the blue shell beyond the source
    # the orange source through the translucent blue offset: red above green, about blue
    source_seen = (rgb[..., 0] > rgb[..., 1] + 0.03) & (rgb[..., 0] >= rgb[..., 2] - 0.02)
    assert offset_only.mean() > 0.02 and source_seen[:560].mean() > 0.05
    assert _share_near(rgb[-120:, :500], style.OFFSET_SRGB, 0.02) > 0.001


def test_saved_blend_holds_sources_and_results(demo_output, empty_blender):
    bpy.ops.wm.open_mainfile(filepath=str(demo_output / "freeform_demo.blend"))
    samples = bpy.data.collections["Samples"]
    sources = {obj.name: obj for obj in samples.objects}
    assert {"Teapot", "Wavy Surface", "Wave Curve"} <= set(sources)
    assert sources["Teapot"].type == sources["Wavy Surface"].type == 'SURFACE'
    assert len(sources["Teapot"].data.splines) == 32
    results = bpy.data.collections["Freeform"].objects
    teapot_meshes = [obj for obj in results if obj.get("freeform_source") == "Teapot"
                     and obj.get("freeform_kind", "").startswith("demo mesh")]
    assert len(teapot_meshes) == 32
    (offset,) = [obj for obj in results if obj.get("freeform_source") == "Teapot"
                 and obj.get("freeform_kind") == "offset"]
    assert offset.type == 'SURFACE' and offset["freeform_bound"] <= 1e-3
    wavy = [obj for obj in results if obj.get("freeform_source") == "Wavy Surface"
            and obj.get("freeform_kind") == "demo mesh"]
    assert len(wavy) == 1 and wavy[0].type == 'MESH'
    assert wavy[0].data.color_attributes.active_color.name == "Color"


def test_summary_reports_exact_roundtrip(demo_output):
    summary = json.loads((demo_output / "freeform_demo.json").read_text())
    deviations = summary["roundtrip_max_deviation"]
    assert set(deviations) == {"Teapot", "Wavy Surface"}
    assert max(deviations.values()) < 1e-5  # float32 storage in Blender, shape exact
    assert summary["teapot_offset"]["bound"] <= summary["teapot_offset"]["tolerance"]
    trimmed = summary["trimmed_curve_offset"]
    assert trimmed["pieces"] >= 2 and trimmed["bound"] <= trimmed["tolerance"]
    bezier = summary["parabolic_lines_bezier"]   # to_bezier's step: fewer cubics than points
    assert 0 < bezier["bound"] <= bezier["tolerance"]
    assert bezier["polylines"] <= bezier["cubics"] < bezier["polyline_points"]


def test_demo_rerun_replaces_previous_objects(freeform, tmp_path):
    for _ in range(2):
        assert freeform.operators.cli.main(["demo", "--out", str(tmp_path), "--no-render"]) == 0
    names = [o.name for o in bpy.data.collections["Samples"].objects]
    assert len(names) == len(set(names)) and {"Teapot", "Wavy Surface", "Wave Curve"} <= set(names)
    results = bpy.data.collections["Freeform"].objects
    keys = [(o.get("freeform_source"), o.get("freeform_kind")) for o in results]
    assert len(keys) == len(set(keys)), "one result per (source, kind) after a rerun"
    assert ("Teapot", "offset") in keys and ("Wave Curve", "offset") in keys


def test_demo_operator_builds_the_scene(freeform):
    assert bpy.ops.freeform.demo() == {'FINISHED'}
    assert {"Teapot", "Wavy Surface"} <= {o.name for o in bpy.data.collections["Samples"].objects}
