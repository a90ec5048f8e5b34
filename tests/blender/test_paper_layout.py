"""``freeform.paper_layout``, ``freeform.export_layout`` and ``layout`` on real Blender
objects: sheets and twist-coloured strips in "Freeform", true-scale PDF/SVG read back with
pypdf, the source untouched, bad input refused with one line."""
import numpy as np
import pypdf
import pytest

import bpy

from nurbs_factory import surface_object
from tests.helpers.blender_scene import control_points, select_only


def _sphere_spec(radius=1.0):
    from freeform.core.layout import sphere

    s = sphere(radius)
    ctrl = np.concatenate([s.cartesian_coefs(), s.weights[..., None]], axis=-1)
    return {"ctrl": ctrl, "order": (3, 3), "endpoint": (True, True), "bezier": (True, True),
            "cyclic": (False, False), "resolution": (4, 4)}


def _kind(prefix):
    return [ob for ob in bpy.data.objects if str(ob.get("freeform_kind", "")).startswith(prefix)]


def test_paper_layout_writes_sheets_and_strips(freeform):
    src = surface_object("Ball", [_sphere_spec()])
    before = control_points(src).copy()
    select_only(src)
    assert bpy.ops.freeform.paper_layout(tolerance=0.02, size=100.0) == {'FINISHED'}
    pages = [ob for ob in _kind("paper_page_") if ob.type == 'MESH']
    labels = [ob for ob in _kind("paper_page_") if ob.type == 'FONT']
    strips = _kind("paper_strip")
    assert pages and strips
    assert all(ob.users_collection[0].name == "Freeform" for ob in pages + strips)
    # the strips are the exact ruled approximation: every vertex on the unit sphere's chords
    for ob in strips:
        co = np.zeros(len(ob.data.vertices) * 3, dtype=np.float32)
        ob.data.vertices.foreach_get("co", co)
        r = np.linalg.norm(co.reshape(-1, 3), axis=1)
        assert r.max() <= 1 + 1e-5 and r.min() >= 1 - 0.02 - 1e-5
        assert "twist" in ob.data.color_attributes and ob["freeform_bound"] <= 0.02
    page = pages[0]
    assert len(page.data.polygons) > 0 and any(e.use_seam for e in page.data.edges)
    assert {m.name for m in page.data.materials} == {"Freeform Paper", "Freeform Paper Tab",
                                                     "Freeform Paper Sheet"}
    assert labels and len({ob["freeform_kind"] for ob in labels}) == len(labels)
    assert np.array_equal(control_points(src), before)  # the source is never changed
    # a rerun replaces the earlier layout
    count = len(bpy.data.objects)
    assert bpy.ops.freeform.paper_layout(tolerance=0.02, size=100.0) == {'FINISHED'}
    assert len(bpy.data.objects) == count


def test_export_layout_pdf_and_svg(freeform, tmp_path):
    src = surface_object("Ball", [_sphere_spec()])
    select_only(src)
    path = tmp_path / "ball.pdf"
    assert bpy.ops.freeform.export_layout(filepath=str(path), file_format='PDF',
                                          tolerance=0.05, page='LETTER') == {'FINISHED'}
    reader = pypdf.PdfReader(path)
    assert float(reader.pages[0].mediabox.width) == pytest.approx(215.9 * 72 / 25.4, abs=1e-3)
    assert "100 mm" in reader.pages[0].extract_text()
    assert bpy.ops.freeform.export_layout(filepath=str(tmp_path / "ball.svg"),
                                          file_format='SVG', tolerance=0.05, marks=True,
                                          fold_angle=5.0) == {'FINISHED'}
    svgs = sorted(tmp_path.glob("ball_page*.svg"))
    assert svgs and all('<g id="marks"' in p.read_text() for p in svgs)
    assert all(" C " in p.read_text() for p in svgs)  # cubic Bézier outlines


def test_layout_cli(freeform, tmp_path, capsys):
    surface_object("Ball", [_sphere_spec(2.0)])
    cli = freeform.operators.cli
    pdf, svg = tmp_path / "out.pdf", tmp_path / "svg"
    svg.mkdir()
    code = cli.main(["layout", "--tolerance", "0.05", "--scale", "20", "--page", "300x400",
                     "--no-tabs", "--rulings", "auto", "--marks", "--pdf", str(pdf),
                     "--svg", str(svg)])
    out = capsys.readouterr().out
    assert code == cli.EXIT_OK and "strips" in out and "worst twist" in out
    assert "cubic Béziers within" in out
    assert b"/Marks BMC" in pdf.read_bytes()
    assert "strips laid out on developable rulings" in out
    reader = pypdf.PdfReader(pdf)
    assert float(reader.pages[0].mediabox.height) == pytest.approx(400 * 72 / 25.4, abs=1e-3)
    assert "scale 20 mm per unit" in reader.pages[0].extract_text()
    assert len(list(svg.glob("*.svg"))) == len(reader.pages)


def test_layout_cli_bad_input(freeform, tmp_path, capsys):
    bpy.ops.mesh.primitive_cube_add()
    cli = freeform.operators.cli
    assert cli.main(["layout", "--tolerance", "0.05", "--objects", "Cube"]) == cli.EXIT_FAILED
    assert "no NURBS surface" in capsys.readouterr().err
    surface_object("Ball", [_sphere_spec()])
    assert cli.main(["layout", "--tolerance", "-1"]) == cli.EXIT_FAILED
    assert cli.main(["layout", "--tolerance", "0.05", "--page", "B5"]) == cli.EXIT_FAILED
    assert cli.main(["layout", "--tolerance", "0.05", "--page", "15x15", "--margin", "10",
                     "--pdf", str(tmp_path / "b.pdf")]) == cli.EXIT_FAILED
    code = cli.main(["layout", "--tolerance", "0.05", "--pdf", str(tmp_path / "a.pdf"),
                     "--svg", str(tmp_path / "missing")])
    assert code == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert "tolerance" in err and "--page" in err and "margin" in err and "--svg" in err
    assert not list(tmp_path.iterdir())  # nothing written, not even the PDF
