"""Seams, tabs and packing (thesis 5.3.2, Fig. 5.14): shapely (test-only) checks that no
piece or tab overlaps another on its page and that everything is inside the margins."""
import itertools

import numpy as np
import pytest
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from core.layout import c1_breaks, sphere
from core.layout.pack import Packer, page_size, scanline_fill
from core.layout.paper import FOOTER, paper_layout
from core.layout.unrolling import triangle_areas
from core.samples import teapot
from core import planar


def _check_pages(layout):
    for page in layout.pages:
        shapes = [Polygon(p) for p in page.pieces] + [Polygon(t) for t in page.tabs]
        for shape in shapes:
            assert shape.is_valid
        for a, b in itertools.combinations(shapes, 2):
            assert a.intersection(b).area <= 1e-6
        inner = box(page.margin, page.margin + FOOTER, page.width - page.margin,
                    page.height - page.margin).buffer(1e-6)
        assert unary_union(shapes).within(inner)
        # every piece has its number, every seam side its label
        assert sum(1 for label in page.labels if label[4] == "piece") == len(page.pieces)


def test_sphere_on_a3():
    layout = paper_layout([sphere()], 0.01, size=100.0, page="A3", margin=10.0)
    _check_pages(layout)
    assert layout.strip_count == 16 and layout.bound <= 0.01 and layout.twist == 0.0
    assert sum(len(p.pieces) for p in layout.pages) == len(layout.pieces) == 16
    # the flat area is the unit sphere's within the tolerances, at scale² (mm²)
    flat = sum(Polygon(p).area for page in layout.pages for p in page.pieces)
    assert 4 * np.pi * (1 - 0.02) ** 2 * layout.scale ** 2 <= flat <= 4 * np.pi * layout.scale ** 2
    # seams: bands meet bands (15) and each band closes on itself (16)
    labels = {}
    for side in layout.seams:
        labels.setdefault(side.seam, []).append(side)
    assert all(len(group) == 2 and sum(s.tab for s in group) == 1 for group in labels.values())
    assert len(labels) == 15 + 16
    # both sides of every seam have the same length on paper (they share 3-D vertices)
    for group in labels.values():
        lengths = [np.linalg.norm(np.diff(layout.pieces[s.piece].points2d[s.vertices], axis=0),
                                  axis=1).sum() for s in group]
        assert lengths[0] == pytest.approx(lengths[1], rel=1e-9)


def test_rulings_are_reported_per_strip():
    layout = paper_layout([sphere()], 0.05, size=80.0, rulings="auto")
    # bands are cone frustums, developable along their meridians (the isoparametric
    # rulings); the pole caps are fans from a point (σ's numerator vanishes too)
    assert set(layout.rulings) == {"developable"}
    assert all(s.correspondence is None for st in layout.strips for s in st)
    assert layout.twist == 0.0
    iso = paper_layout([sphere()], 0.05, size=80.0, rulings="iso")
    assert set(iso.rulings) == {"isoparametric"}


def test_teapot_on_letter_without_tabs():
    layout = paper_layout(teapot()[:6], 0.05, direction="auto", size=120.0, page="Letter",
                          tabs=False)
    _check_pages(layout)
    assert all(not page.tabs for page in layout.pages)


def test_whole_teapot_with_tabs_as_in_the_demo():
    """The demo's teapot (1 % of the bounding-box diagonal, A4, tabs): no piece or tab
    overlaps another (shapely), the flat area is the 3-D triangulated area at scale²."""
    pot = teapot()
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in pot])
    tol = 0.01 * float(np.linalg.norm(np.ptp(pts, axis=0)))
    layout = paper_layout(pot, tol, direction="auto", size=150.0)
    _check_pages(layout)
    assert layout.bound <= tol and sum(len(page.tabs) for page in layout.pages) > 0
    flat = sum(Polygon(p).area for page in layout.pages for p in page.pieces)
    area3d = sum(triangle_areas(p.points3d, p.triangles).sum() for p in layout.pieces)
    assert flat == pytest.approx(area3d * layout.scale ** 2, rel=1e-9)


def test_tolerance_larger_than_the_model():
    """The obvious result: one strip per C¹ piece (the sphere has a C⁰ knot at v = 0.5),
    each within the tolerance, laid out on one page."""
    layout = paper_layout([sphere()], 10.0, direction="v", size=100.0)
    assert layout.strip_count == len(c1_breaks(sphere(), 1)) + 1 == 2
    assert layout.bound <= 10.0 and len(layout.pages) == 1
    _check_pages(layout)


def test_large_piece_is_split_along_a_ruling():
    small = paper_layout([sphere()], 0.05, size=60.0, page=(120.0, 100.0), margin=5.0)
    large = paper_layout([sphere()], 0.05, size=200.0, page=(120.0, 100.0), margin=5.0)
    _check_pages(large)
    assert len(large.pieces) > len(small.pieces)


def test_piece_that_cannot_fit_reports_the_scale():
    with pytest.raises(ValueError, match="largest scale that fits"):
        paper_layout([sphere()], 0.5, size=3000.0, page=(60.0, 60.0), margin=5.0)


def test_packing_uses_shapes_not_boxes():
    """Two 80 x 50 L shapes (arms 20 wide): their bounding boxes cannot share a 110 x 70
    page in any orientation, the shapes nest (one turned half round)."""
    ell = planar.non_zero([np.array([[0, 0], [80, 0], [80, 20], [20, 20], [20, 50], [0, 50]],
                                    float)])
    packer = Packer(110.0, 70.0, gap=1.0, cell=1.0)
    first = packer.place(ell)
    second = packer.place(ell)
    assert first[0] == 0 and second[0] == 0


def test_scanline_fill_matches_shapely():
    loop = np.array([[0, 0], [10, 0], [10, 10], [5, 4], [0, 10]], float)
    xs, ys = np.arange(-1, 11, 0.25) + 0.125, np.arange(-1, 11, 0.25) + 0.125
    mask = scanline_fill([loop], xs, ys)
    poly = Polygon(loop)
    expected = np.array([[poly.contains(Point(x, y)) for x in xs] for y in ys])
    assert np.array_equal(mask, expected)


@pytest.mark.parametrize("kwargs, match", [
    (dict(page="B5"), "page"), (dict(page=(100, 100), margin=60), "margin"),
    (dict(margin=-1), "margin"), (dict(scale=1.0, size=10.0), "not both"),
    (dict(scale=-2.0), "scale"), (dict(direction="w"), "direction"),
    (dict(tab_width=float("nan")), "tab_width")])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        paper_layout([sphere()], 0.05, **kwargs)


def test_page_sizes():
    assert page_size("a4") == (210.0, 297.0) and page_size((100, 50)) == (100.0, 50.0)
