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

from core.layout import paper_layout, pdf_bytes, sphere, svg_text, write_pdf, write_svg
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


def _marked(page, tag):
    """Paths (lists of points in PDF points, the page's own coordinates) inside
    ``/tag BMC ... EMC`` of a page, through the full ``cm`` matrix in force."""
    ops = ContentStream(page.get_contents(), page.pdf).operations
    ctm, saved, inside, paths, current = np.eye(3), [], False, [], []

    def to_page(x, y):
        return tuple((np.array([float(x), float(y), 1.0]) @ ctm)[:2])

    for operands, op in ops:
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
        elif inside and op == b"m":
            current = [to_page(*operands)]
        elif inside and op == b"l":
            current.append(to_page(*operands))
        elif inside and op in (b"S", b"f"):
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
    assert {"piece", "tab", "cut", "valley", "label", "legend", "calibration", "scale"} <= groups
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
