"""SVG and PDF writers: read back independently (pypdf, test-only; xml.etree) for page
size, text, path lengths and the calibration bar; golden files for two small layouts
(regenerate with FREEFORM_UPDATE_GOLDEN=1 and review the diff)."""
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pypdf
import pytest
from pypdf.generic import ContentStream
import shapely
from shapely.geometry import LineString

from core.layout import paper_layout, pdf_bytes, sphere, svg_text, write_pdf, write_svg
from core.layout.drawing import primitives
from core.spline import Spline

GOLDEN = Path(__file__).parent / "golden"
PT_PER_MM = 72 / 25.4
NUMBER = re.compile(r"-?\d+(?:\.\d+)?")


def tent():
    """Two flat panels meeting at a C0 ridge along v = 0.5: two strips, one seam."""
    ku, kv = np.array([0, 0, 1, 1.0]), np.array([0, 0, 0.5, 1, 1.0])
    ctrl = np.array([[[0, 0, 0], [0, 0.5, 0.4], [0, 1, 0]],
                     [[1, 0, 0], [1, 0.5, 0.4], [1, 1, 0]]], float)
    return Spline([ku, kv], ctrl)


def square():
    k = np.array([0, 0, 1, 1.0])
    return Spline([k, k], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0]]], float))


def _layouts():
    return {"tent": paper_layout([tent()], 0.01, scale=40.0, page=(150.0, 120.0), margin=5.0,
                                 tab_width=4.0),
            "square": paper_layout([square()], 0.01, scale=50.0, page=(130.0, 100.0),
                                   margin=8.0)}


def _same_up_to_rounding(text, golden, atol=2e-3):
    """Equal text with every number equal within ``atol`` (FFT rounding may differ by a
    last digit between numpy builds)."""
    a, b = NUMBER.split(text), NUMBER.split(golden)
    assert a == b
    x = np.array(NUMBER.findall(text), float)
    y = np.array(NUMBER.findall(golden), float)
    assert x.shape == y.shape and np.allclose(x, y, atol=atol, rtol=0)


@pytest.mark.parametrize("name", ["tent", "square"])
def test_golden_svg_and_pdf(name, tmp_path):
    layout = _layouts()[name]
    svg = svg_text(layout.pages[0], len(layout.pages))
    pdf = pdf_bytes(layout.pages).decode("latin-1")
    svg_golden, pdf_golden = GOLDEN / f"{name}_layout.svg", GOLDEN / f"{name}_layout.pdf"
    if os.environ.get("FREEFORM_UPDATE_GOLDEN"):  # regenerate on purpose, then review
        svg_golden.write_text(svg), pdf_golden.write_bytes(pdf.encode("latin-1"))
    assert svg_golden.exists() and pdf_golden.exists(), "golden files missing"
    _same_up_to_rounding(svg, svg_golden.read_text())
    # the PDF's xref offsets depend on number widths, so compare its content streams
    streams = re.findall(r"stream\n(.*?)\nendstream", pdf, re.S)
    golden = re.findall(r"stream\n(.*?)\nendstream", pdf_golden.read_bytes().decode("latin-1"),
                        re.S)
    assert len(streams) == len(golden)
    for s, g in zip(streams, golden):
        _same_up_to_rounding(s, g)


def _marked_operations(page, tag):
    """(op, points) for the path operators inside ``/tag BMC ... EMC`` of a page, their
    operands as (n, 2) points in PDF points through the full ``cm`` matrix in force."""
    ctm, saved, inside = np.eye(3), [], False
    for operands, op in ContentStream(page.get_contents(), page.pdf).operations:
        if op == b"q":
            saved.append(ctm)
        elif op == b"Q":
            ctm = saved.pop()
        elif op == b"cm":
            a, b, c, d, e, f = (float(x) for x in operands)
            ctm = np.array([[a, b, 0], [c, d, 0], [e, f, 1]]) @ ctm
        elif op == b"BMC":
            inside = operands[0] == "/" + tag
        elif op == b"EMC":
            inside = False
        elif inside and op in (b"m", b"l", b"c"):
            pts = np.array([float(v) for v in operands]).reshape(-1, 2)
            yield op, (np.column_stack([pts, np.ones(len(pts))]) @ ctm)[:, :2]
        elif inside and op in (b"h", b"S", b"f"):
            yield op, None


def _marked(page, tag):
    """Paths (lists of points in PDF points, the page's own coordinates) inside
    ``/tag BMC ... EMC`` of a page."""
    paths, current = [], []
    for op, points in _marked_operations(page, tag):
        if op == b"m":
            current = [tuple(points[0])]
        elif op == b"l":
            current.append(tuple(points[0]))
        elif op in (b"S", b"f"):
            paths.append(np.array(current))
    return paths


def test_pdf_reads_back(tmp_path):
    layout = paper_layout([sphere()], 0.02, size=90.0, page="A4")
    path = write_pdf(layout.pages, tmp_path / "sphere.pdf")
    reader = pypdf.PdfReader(path)
    assert len(reader.pages) == len(layout.pages)
    for number, page in enumerate(reader.pages, 1):
        assert float(page.mediabox.width) == pytest.approx(210 * PT_PER_MM, abs=1e-3)
        assert float(page.mediabox.height) == pytest.approx(297 * PT_PER_MM, abs=1e-3)
        text = page.extract_text()
        assert "100 mm" in text and f"page {number} of {len(layout.pages)}" in text
        assert f"scale {layout.scale:.6g} mm per unit" in text
        bar = _marked(page, "Calibration")[0]
        assert np.linalg.norm(bar[1] - bar[0]) == pytest.approx(100 * PT_PER_MM, abs=1e-3)
        # every piece outline is in the PDF with its length (mm on paper)
        drawn = sorted(np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1).sum()
                       / PT_PER_MM for p in _marked(page, "Piece"))
        sheet = layout.pages[number - 1]
        expected = sorted(np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1).sum()
                          for p in sheet.pieces)
        assert np.allclose(drawn, expected, atol=0.05)


def test_svg_true_scale_and_roles(tmp_path):
    layout = paper_layout([sphere()], 0.02, size=90.0, page="Letter")
    paths = write_svg(layout.pages, tmp_path, "sphere")
    assert len(paths) == len(layout.pages)
    ns = {"s": "http://www.w3.org/2000/svg"}
    root = ET.parse(paths[0]).getroot()
    assert root.get("width") == "215.9mm" and root.get("height") == "279.4mm"
    assert root.get("viewBox") == "0 0 215.9 279.4"
    groups = {g.get("id") for g in root.findall("s:g", ns)}
    assert {"piece", "tab", "cut", "mountain", "label", "legend", "calibration", "scale"} <= groups
    bar = root.find("s:g[@id='calibration']/s:path", ns).get("d")
    (x0, y0), (x1, y1) = np.array(NUMBER.findall(bar), float).reshape(-1, 2)[:2]
    assert abs(x1 - x0) == pytest.approx(100.0) and y0 == y1
    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    assert "100 mm" in texts and any("mm per unit" in t for t in texts)


def test_writers_refuse_missing_directories(tmp_path):
    layout = _layouts()["square"]
    with pytest.raises(ValueError, match="directory"):
        write_pdf(layout.pages, tmp_path / "nope" / "x.pdf")
    with pytest.raises(ValueError, match="directory"):
        write_svg(layout.pages, tmp_path / "nope")
    assert not list(tmp_path.iterdir())


# --- cubic Bézier paths read back ----------------------------------------------------

BEZIER_T = np.linspace(0.0, 1.0, 101)
BERNSTEIN = np.stack([(1 - BEZIER_T) ** 3, 3 * BEZIER_T * (1 - BEZIER_T) ** 2,
                      3 * BEZIER_T ** 2 * (1 - BEZIER_T), BEZIER_T ** 3], 1)


def _sample_cubics(pieces):
    """Dense points (k, 2) along cubic Béziers (n, 4, 2), in order."""
    return np.concatenate([BERNSTEIN @ piece for piece in pieces])


def _both_ways(pieces, polyline, closed):
    """``(cubics -> polyline, polyline -> cubics)`` distances (mm), shapely point-to-line
    distances: points sampled on the cubics against the polyline (exact distances of
    points on the curves), and the polyline's points (every 0.5 mm) against the cubics
    sampled as a polyline, minus that sampling's chord error (≤ h²/8 max‖B''‖ per piece
    for the parameter step h), so that neither side overstates the distance."""
    line = LineString(np.vstack([polyline, polyline[:1]]) if closed else polyline)
    drawn = _sample_cubics(pieces)
    to_line = shapely.distance(shapely.points(drawn), line).max()
    second = 6.0 * np.stack([pieces[:, 2] - 2 * pieces[:, 1] + pieces[:, 0],
                             pieces[:, 3] - 2 * pieces[:, 2] + pieces[:, 1]], 1)
    chord = (BEZIER_T[1] - BEZIER_T[0]) ** 2 / 8.0 * np.linalg.norm(second, axis=2).max()
    dense = shapely.get_coordinates(shapely.segmentize(line, 0.5))
    to_cubics = shapely.distance(shapely.points(dense), LineString(drawn)).max() - chord
    return max(to_line, to_cubics)


def _svg_cubics(d, height):
    """Cubic pieces (n, 4, 2) of an SVG path 'M x,y C x,y x,y x,y ... [Z]' in page mm
    (y up again)."""
    assert d.startswith("M ") and d.count("M") == 1
    xy = np.array(NUMBER.findall(d), float).reshape(-1, 2) * [1, -1] + [0, height]
    assert d.count("C") == (len(xy) - 1) // 3 and (len(xy) - 1) % 3 == 0
    return np.stack([xy[3 * i:3 * i + 4] for i in range((len(xy) - 1) // 3)])


@pytest.fixture(scope="module")
def fine_sphere():
    return paper_layout([sphere()], 0.01, size=90.0, page="A3", drawing_tol=0.05)


def test_svg_cubics_read_back_within_the_drawing_tolerance(fine_sphere):
    """Every cut outline and fold line of the SVG is cubic Béziers (C commands), and
    the parsed cubics lie within the drawing tolerance of the laid-out polylines, both
    ways; the reported bound is within the tolerance, and cubics are fewer than the
    polyline's vertices."""
    layout = fine_sphere
    assert layout.drawing_bound <= 0.05
    ns = {"s": "http://www.w3.org/2000/svg"}
    for page in layout.pages:
        root = ET.fromstring(svg_text(page, len(layout.pages)))
        cuts = [p.get("d") for p in root.findall("s:g[@id='cut']/s:path", ns)]
        assert len(cuts) == len(page.cuts)
        cubics, vertices = 0, 0
        for d, loop in zip(cuts, page.cuts):
            pieces = _svg_cubics(d, page.height)
            assert d.rstrip().endswith("Z") and np.allclose(pieces[0, 0], pieces[-1, 3])
            assert _both_ways(pieces, loop, True) <= 0.05 + 1e-9
            cubics, vertices = cubics + len(pieces), vertices + len(loop)
        assert cubics < vertices
        folds = [(p.get("class"), p.get("d")) for role in ("mountain", "valley")
                 for p in root.findall(f"s:g[@id='{role}']/s:path", ns)]
        assert len(folds) == len(page.creases)
        for (style, d), (line, crease_style) in zip(folds, sorted(
                page.creases, key=lambda c: ("mountain", "valley").index(c[1]))):
            assert style == crease_style
            assert _both_ways(_svg_cubics(d, page.height), line, False) <= 0.05 + 1e-9


def _marked_cubics(page, tag):
    """Paths inside ``/tag BMC ... EMC`` as cubic pieces (n, 4, 2) in page mm (lines as
    cubics), and whether each was closed (``h``)."""
    paths, current, closed = [], [], False
    for op, points in _marked_operations(page, tag):
        p = None if points is None else points / PT_PER_MM
        if op == b"m":
            current, closed, at = [], False, p[0]
        elif op == b"c":
            current.append(np.vstack([at, p]))
            at = p[-1]
        elif op == b"l":
            current.append(np.array([at, (2 * at + p[0]) / 3, (at + 2 * p[0]) / 3, p[0]]))
            at = p[0]
        elif op == b"h":
            closed = True
        elif op in (b"S", b"f"):
            paths.append((np.array(current), closed))
    return paths


def test_pdf_cubics_read_back_within_the_drawing_tolerance(fine_sphere, tmp_path):
    """pypdf reads the cut outlines and fold lines as ``c`` operators; the cubics lie
    within the drawing tolerance of the polylines, both ways."""
    layout = fine_sphere
    reader = pypdf.PdfReader(write_pdf(layout.pages, tmp_path / "fine.pdf"))
    for page, sheet in zip(reader.pages, layout.pages):
        ops = {op for _, op in ContentStream(page.get_contents(), page.pdf).operations}
        assert b"c" in ops
        cuts = _marked_cubics(page, "Cut")
        assert len(cuts) == len(sheet.cuts)
        for (pieces, closed), loop in zip(cuts, sheet.cuts):
            assert closed and _both_ways(pieces, loop, True) <= 0.05 + 1e-9
        folds = _marked_cubics(page, "Mountain") + _marked_cubics(page, "Valley")
        lines = [c for style in ("mountain", "valley") for c in sheet.creases
                 if c[1] == style]
        assert len(folds) == len(lines)
        for (pieces, closed), (line, _) in zip(folds, lines):
            assert not closed and _both_ways(pieces, line, False) <= 0.05 + 1e-9


def test_registration_marks(tmp_path):
    """``marks=True``: four L-shaped crop marks (eight strokes) per page, in the margins
    (outside the printable area, inside the page), in the SVG and the PDF; none by
    default; a margin too small for them is refused."""
    plain = paper_layout([square()], 0.01, scale=50.0, page=(130.0, 100.0), margin=8.0)
    assert not any(role == "marks" for role, _, _ in primitives(plain.pages[0], 1))
    layout = paper_layout([square()], 0.01, scale=50.0, page=(130.0, 100.0), margin=8.0,
                          marks=True)
    page = layout.pages[0]
    marks = [data for role, kind, data in primitives(page, 1) if role == "marks"]
    assert len(marks) == 8
    for line in marks:
        inside_page = np.all((line >= 0) & (line <= [page.width, page.height]))
        in_margin = np.all((line[:, 0] <= page.margin) | (line[:, 0] >= page.width - page.margin)
                           | (line[:, 1] <= page.margin)
                           | (line[:, 1] >= page.height - page.margin))
        assert inside_page and in_margin
    root = ET.fromstring(svg_text(page, 1))
    ns = {"s": "http://www.w3.org/2000/svg"}
    assert len(root.findall("s:g[@id='marks']/s:path", ns)) == 8
    reader = pypdf.PdfReader(write_pdf(layout.pages, tmp_path / "marks.pdf"))
    assert len(_marked_cubics(reader.pages[0], "Marks")) == 8
    with pytest.raises(ValueError, match="marks need a margin"):
        paper_layout([square()], 0.01, scale=50.0, page=(130.0, 100.0), margin=2.0, marks=True)


def test_legend_on_every_page(fine_sphere):
    for page in fine_sphere.pages:
        root = ET.fromstring(svg_text(page, len(fine_sphere.pages)))
        texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")
                 if t.get("class") == "legend"]
        assert texts == ["cut", "mountain fold", "valley fold"]
