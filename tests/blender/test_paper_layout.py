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


def _trough_spec(sign):
    """The parabolic cylinder z = sign (x - 1/2)², y in [0, 1]: bent one way only, a
    trough (sign +1) or a ridge (sign -1), beside the unit sphere."""
    ctrl = np.zeros((3, 2, 4))
    ctrl[..., 0] = np.array([0.0, 0.5, 1.0])[:, None] + 3.0
    ctrl[..., 1] = np.array([0.0, 1.0])[None]
    ctrl[..., 2] = sign * np.array([0.25, -0.25, 0.25])[:, None]
    ctrl[..., 3] = 1.0
    return {"ctrl": ctrl, "order": (3, 2), "endpoint": (True, True), "bezier": (False, False),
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


def _edge_attribute(me, name):
    values = np.zeros(len(me.edges), dtype=np.int64 if name == "fold" else bool)
    me.attributes[name].data.foreach_get("value", values)
    return values


def test_sheets_show_mountain_and_valley_folds(freeform):
    """The sheets carry the fold lines the SVG draws: every crease segment of a page is an
    edge of its sheet mesh with ``fold`` +1 (mountain) or -1 (valley) and a Freestyle
    mark, the only inner edges of the pieces are folds (the triangles between folds are
    merged into flat facets), tab hinges are seams, and the page's fold-line object has
    one ribbon per crease segment in the mountain or valley material."""
    from freeform.core.layout.folds import MOUNTAIN, VALLEY
    from freeform.operators import paper_layout as module

    sources = [surface_object("Ball", [_sphere_spec()]),
               surface_object("Trough", [_trough_spec(1.0)]),
               surface_object("Ridge", [_trough_spec(-1.0)])]
    options = module.LayoutOptions(0.02, size=100.0, fold_angle=5.0)
    layout, pages, _ = module.run_layout(bpy.context, sources, options)
    unit = 1.0 / layout.scale
    styles_seen = set()
    for page, ob in zip(layout.pages, pages):
        me = ob.data
        co = np.zeros(3 * len(me.vertices))
        me.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        edges = np.zeros(2 * len(me.edges), dtype=np.int64)
        me.edges.foreach_get("vertices", edges)
        edges = edges.reshape(-1, 2)
        fold = _edge_attribute(me, "fold")
        mark = _edge_attribute(me, "freestyle_edge")
        assert np.array_equal(mark, fold != 0)
        origin = np.array([co[:, 0].min(), co[:, 1].min()])  # the sheet's lower left corner
        on_page = (co[:, :2] - origin) / unit  # page mm
        for style, code in ((MOUNTAIN, 1), (VALLEY, -1)):
            # the zero-length edges where rails meet at a pole are no edge of the mesh
            drawn = [seg for line, s in page.creases if s == style
                     for seg in np.stack([line[:-1], line[1:]], axis=1)
                     if np.linalg.norm(seg[1] - seg[0]) > 0]
            marked = on_page[edges[fold == code]]
            assert len(marked) == len(drawn)
            if drawn:
                styles_seen.add(style)
                # Blender keeps positions in float32: ~2e-5 mm at 250 mm on the page
                assert _segments_match(marked, drawn, 1e-4)
        # inner edges of the pieces (two piece faces) are folds and nothing else
        faces_per_edge = np.zeros(len(me.edges), dtype=np.int64)
        piece_face = np.array([p.material_index == 0 for p in me.polygons])
        for poly, is_piece in zip(me.polygons, piece_face):
            if is_piece:
                faces_per_edge[[me.loops[i].edge_index for i in poly.loop_indices]] += 1
        assert np.all(fold[faces_per_edge == 2] != 0)
        seam = np.zeros(len(me.edges), dtype=bool)
        me.edges.foreach_get("use_seam", seam)
        hinge_segments = sum(len(f) - 1 for f in page.folds)
        assert int(seam.sum()) == hinge_segments and np.all(fold[seam] == 1)
        # the fold-line object: one ribbon per crease segment, by style
        lines = bpy.data.objects[f"{ob.name} folds"]
        assert lines["freeform_kind"] == f"paper_folds_{page.number}"
        mats = np.zeros(len(lines.data.polygons), dtype=np.int64)
        lines.data.polygons.foreach_get("material_index", mats)
        assert [m.name for m in lines.data.materials] == ["Freeform Paper Mountain Fold",
                                                          "Freeform Paper Valley Fold"]
        for style, index in ((MOUNTAIN, 0), (VALLEY, 1)):
            count = sum(int(np.count_nonzero(np.linalg.norm(np.diff(line, axis=0), axis=1)))
                        for line, s in page.creases if s == style)
            assert int(np.count_nonzero(mats == index)) == count
    assert styles_seen == {MOUNTAIN, VALLEY}  # the trough and the ridge bend both ways
    # the pole caps' cuts have no room for a tab on either side: the info line says so
    assert layout.untabbed
    assert "no room for a tab on either side of seam(s) " + ", ".join(
        f"S{seam}" for seam in layout.untabbed) in module.summary_line(layout, 0.02)
    # a rerun replaces the fold lines too
    count = len(bpy.data.objects)
    module.run_layout(bpy.context, sources, options)
    assert len(bpy.data.objects) == count


def _segments_match(a, b, tol):
    """Every segment of ``a`` (k, 2, 2) has one of ``b`` within ``tol`` at both ends
    (either direction), and conversely."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    same = np.abs(a[:, None] - b[None]).max(axis=(2, 3))
    swapped = np.abs(a[:, None] - b[None, :, ::-1]).max(axis=(2, 3))
    near = np.minimum(same, swapped) <= tol
    return bool(near.any(axis=1).all() and near.any(axis=0).all())
