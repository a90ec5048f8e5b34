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
from core.spline import Spline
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


@pytest.fixture(scope="module")
def demo_teapot():
    """The demo's teapot: 1 % of the bounding-box diagonal, A4, tabs."""
    pot = teapot()
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in pot])
    tol = 0.01 * float(np.linalg.norm(np.ptp(pts, axis=0)))
    return pot, tol, paper_layout(pot, tol, direction="auto", size=150.0)


def test_whole_teapot_with_tabs_as_in_the_demo(demo_teapot):
    """No piece or tab overlaps another (shapely), the flat area is the 3-D triangulated
    area at scale²."""
    pot, tol, layout = demo_teapot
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


def _bezier_rows(patch):
    """The four boundary control rows of a bicubic patch (skipping collapsed ones)."""
    c = patch.cartesian_coefs()
    return [row for row in (c[0], c[-1], c[:, 0], c[:, -1]) if np.ptp(row, axis=0).max() > 1e-9]


def _shared_boundaries(pot):
    """Pairs of teapot patches sharing a boundary curve (equal control rows, either
    direction) with the curve's control row: the interior patch boundaries."""
    out = []
    for i, j in itertools.combinations(range(len(pot)), 2):
        for a in _bezier_rows(pot[i]):
            for b in _bezier_rows(pot[j]):
                if np.allclose(a, b, atol=1e-9) or np.allclose(a, b[::-1], atol=1e-9):
                    out.append((i, j, a))
    return out


def _curve_length(row, count=2001):
    t = np.linspace(0, 1, count)[:, None]
    n = len(row) - 1
    from math import comb
    basis = np.hstack([comb(n, k) * t ** k * (1 - t) ** (n - k) for k in range(n + 1)])
    return np.linalg.norm(np.diff(basis @ row, axis=0), axis=1).sum()


def test_teapot_seams_across_patches(demo_teapot):
    """Every interior patch boundary of the teapot (52 curves shared by 48 pairs of
    patches) gets a
    seam: both sides carry the same label, exactly one has the tab; seams cover at least
    95 % of the shared boundary length (the rest: end edges only partly along it); no
    seam joins patches that do not touch; both sides of a seam have equal length within
    the matching tolerance at both ends."""
    pot, tol, layout = demo_teapot
    shared = _shared_boundaries(pot)
    assert len(shared) == 52 and len({(i, j) for i, j, _ in shared}) == 48
    groups = {}
    for side in layout.seams:
        groups.setdefault(side.seam, []).append(side)
    assert all(len(g) == 2 and sum(s.tab for s in g) == 1 for g in groups.values())
    patches = {seam: tuple(sorted(layout.pieces[s.piece].surface_index for s in g))
               for seam, g in groups.items()}
    touching = {(i, j) for i, j, _ in shared}
    across = {pair for pair in patches.values() if pair[0] != pair[1]}
    assert touching <= across and across <= touching
    covered = sum(np.mean([s.length(layout.pieces) for s in groups[seam]])
                  for seam, pair in patches.items() if pair in touching)
    length = sum(_curve_length(row) for _, _, row in shared)
    assert covered >= 0.95 * length
    reach = 2 * (layout.bound + layout.chord_bound)
    for g in groups.values():
        a, b = (s.length(layout.pieces) for s in g)
        assert abs(a - b) <= 2 * reach + 0.05 * max(a, b)
    # labels: every seam side of every page carries its seam's label
    texts = [label[0] for page in layout.pages for label in page.labels if label[4] == "seam"]
    assert sorted(texts) == sorted(f"S{s.seam}" for s in layout.seams)


def test_tabs_alternate_between_pieces(demo_teapot):
    """Tabs are balanced: of the pieces with two or more seams, at most 5 % get tabs on
    all of them or on none (1 of 64 here; the rule "tab on the later piece" gives 13)."""
    _, _, layout = demo_teapot
    sides = {}
    for side in layout.seams:
        sides.setdefault(side.piece, []).append(side.tab)
    several = [tabs for tabs in sides.values() if len(tabs) >= 2]
    lopsided = sum(all(t) or not any(t) for t in several)
    assert lopsided <= 0.05 * len(several)


def _trough(sign):
    """A parabolic cylinder z = sign (u - 1/2)², y = v (u, v in [0, 1]): a trough
    (sign +1, concave towards +z) or a ridge (sign -1), bent one way only."""
    k = np.array([0, 0, 0, 1, 1, 1.0])
    kv = np.array([0, 0, 1, 1.0])
    x = np.array([0.0, 0.5, 1.0])
    z = sign * np.array([0.25, -0.25, 0.25])  # Bézier of (u - 1/2)²
    ctrl = np.zeros((3, 2, 3))
    ctrl[:, :, 0] = x[:, None]
    ctrl[:, :, 1] = np.array([0.0, 1.0])[None]
    ctrl[:, :, 2] = z[:, None]
    return Spline([k, kv], ctrl)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_fold_styles_follow_the_dihedral_sign(sign):
    """A cylinder strip bent one way: every ruling is a fold of one style, decided by the
    printed side: seen from +z the trough (sign +1) is a valley, the ridge a mountain.
    The printed side is the side of a triangle whose 3-D normal, oriented by its winding
    on paper, points at the viewer; the layout prints the side of S_u × S_v, which is
    +z for both surfaces ((∓2 (u - 1/2), 0, 1))."""
    layout = paper_layout([_trough(sign)], 1e-3, direction="v", size=100.0, tabs=False,
                          fold_angle=0.01)
    (piece,) = layout.pieces
    (page,) = layout.pages
    a, b, c = (piece.points3d[piece.triangles[0, i]] for i in range(3))
    p, q, r = (piece.points2d[piece.triangles[0, i]] for i in range(3))
    winding = np.sign((q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0])
    viewer_z = np.sign(np.cross(b - a, c - a)[2] * winding)
    assert viewer_z > 0  # the printed side is the normal's side
    expected = "valley" if sign > 0 else "mountain"
    styles = [style for _, style in page.creases]
    # the rulings between the rail points are the folds (the quads are planar: the
    # diagonals do not bend)
    assert len(styles) == piece.count - 2
    assert set(styles) == {expected}


def test_fold_angle_threshold_and_tab_hinges():
    """A threshold above every bend leaves only the tab hinges: mountain folds (the tab
    folds behind its neighbour, away from the printed side)."""
    layout = paper_layout([sphere()], 0.05, size=80.0, fold_angle=90.0)
    for page in layout.pages:
        assert len(page.creases) == len(page.folds)
        assert {style for _, style in page.creases} <= {"mountain"}
    with pytest.raises(ValueError, match="fold_angle"):
        paper_layout([sphere()], 0.05, size=80.0, fold_angle=0.0)


def test_seam_between_patches_partial_and_reversed():
    """Two patches meeting along part of a curved boundary, parametrised the other way:
    A is the trough z = (x - 1/2)² over [0, 1]², B continues it beyond y = 1 over
    x in [1/2, 1] only, with x running backwards. Their rails are refined separately (no
    shared vertices), yet they get one seam, matched in 3-D: one label on both sides,
    one tab, and sides of equal length up to one edge of A's rail."""
    b_ctrl = np.zeros((3, 2, 3))
    b_ctrl[:, :, 0] = np.array([1.0, 0.75, 0.5])[:, None]
    b_ctrl[:, :, 1] = np.array([1.0, 2.0])[None]
    b_ctrl[:, :, 2] = np.array([0.25, 0.0, 0.0])[:, None]
    k3, k2 = np.array([0, 0, 0, 1, 1, 1.0]), np.array([0, 0, 1, 1.0])
    patch_b = Spline([k3, k2], b_ctrl)
    layout = paper_layout([_trough(1.0), patch_b], 1e-3, direction="v", size=100.0)
    _check_pages(layout)
    across = [s for s in layout.seams
              if {layout.pieces[t.piece].surface_index for t in layout.seams
                  if t.seam == s.seam} == {0, 1}]
    assert len(across) == 2 and len({s.seam for s in across}) == 1
    assert sum(s.tab for s in across) == 1
    a_side = next(s for s in across if layout.pieces[s.piece].surface_index == 0)
    b_side = next(s for s in across if layout.pieces[s.piece].surface_index == 1)
    rail = layout.pieces[a_side.piece].points3d
    step = np.linalg.norm(np.diff(rail[:layout.pieces[a_side.piece].count], axis=0), axis=1)
    assert abs(a_side.length(layout.pieces) - b_side.length(layout.pieces)) <= step.max()
    # the seam lies on the shared curve: B's side is its whole boundary y = 1
    chain = layout.pieces[b_side.piece].points3d[b_side.vertices]
    assert np.allclose(chain[:, 1], 1.0) and np.ptp(chain[:, 0]) == pytest.approx(0.5)


def _side_flap(y0, y1):
    """A ruled flap beyond the trough's end ruling x = 1, z = 1/4, over y in [y0, y1]:
    its rail C1 is that stretch of the line, its rail C2 a parabola, so the rails are
    refined into several edges and C1 lies along part of the trough's single edge."""
    k3, k2 = np.array([0, 0, 0, 1, 1, 1.0]), np.array([0, 0, 1, 1.0])
    ctrl = np.zeros((3, 2, 3))
    ctrl[:, :, 0] = np.array([1.0, 1.5])[None]
    ctrl[:, :, 1] = (y0 + (y1 - y0) * np.array([0.0, 0.5, 1.0]))[:, None]
    ctrl[:, :, 2] = 0.25 + np.array([0.0, 0.6])[None] * np.array([0.25, -0.25, 0.25])[:, None]
    return Spline([k3, k2], ctrl)


def test_seams_along_part_of_a_long_edge():
    """The trough's end ruling (one straight outline edge, length 1) meets two flaps over
    y in [0.1, 0.45] and [0.55, 0.9], each along several short edges of its rail. The edge
    is cut at the ends of both overlaps (new outline vertices on it, in 3-D and on paper),
    so each flap gets its seam: one label on both sides, one tab, both sides the shared
    stretch, of equal length in 3-D and on paper; no tab overlaps anything."""
    flaps = [_side_flap(0.1, 0.45), _side_flap(0.55, 0.9)]
    layout = paper_layout([_trough(1.0)] + flaps, 1e-3, direction="v", size=100.0,
                          rulings="iso")
    _check_pages(layout)
    groups = {}
    for side in layout.seams:
        groups.setdefault(side.seam, []).append(side)
    surfaces = {seam: sorted(layout.pieces[s.piece].surface_index for s in g)
                for seam, g in groups.items()}
    for flap, (y0, y1) in ((1, (0.1, 0.45)), (2, (0.55, 0.9))):
        seams = [seam for seam, pair in surfaces.items() if pair == [0, flap]]
        assert len(seams) == 1
        pair = groups[seams[0]]
        assert sum(s.tab for s in pair) == 1
        for side in pair:
            piece = layout.pieces[side.piece]
            chain = piece.points3d[side.vertices]
            assert np.allclose(chain[:, [0, 2]], [1.0, 0.25], atol=1e-12)
            assert sorted(chain[[0, -1], 1]) == pytest.approx([y0, y1], abs=1e-12)
            flat = piece.points2d[side.vertices]
            on_paper = np.linalg.norm(np.diff(flat, axis=0), axis=1).sum()
            assert on_paper == pytest.approx(side.length(layout.pieces), rel=1e-9)
        a, b = (s.length(layout.pieces) for s in pair)
        assert a == pytest.approx(y1 - y0, abs=1e-12) and b == pytest.approx(a, abs=1e-12)
    # the trough's cut edge: four new vertices, every outline edge a triangle side
    trough = next(p for p in layout.pieces if p.surface_index == 0)
    assert len(trough.points3d) == 2 * trough.count + 4
    sides = {tuple(sorted(e)) for t in trough.triangles for e in itertools.combinations(t, 2)}
    loop = trough.outline
    assert all(tuple(sorted((a, b))) in sides for a, b in zip(loop, np.roll(loop, -1)))
    # the Blender sheets keep the new vertices: every tab hinge is a chain of triangle sides
    for page in layout.pages:
        for _, triangles, _, hinges in page.sheets:
            sides = {tuple(sorted(e)) for t in triangles for e in itertools.combinations(t, 2)}
            assert all(tuple(sorted(pair)) in sides for chain in hinges
                       for pair in zip(chain[:-1], chain[1:]))
    texts = [label[0] for page in layout.pages for label in page.labels if label[4] == "seam"]
    assert sorted(texts) == sorted(f"S{s.seam}" for s in layout.seams)


def test_a_tab_trimmed_away_leaves_no_hinge(monkeypatch):
    """When trimming removes a tab entirely, its hinge is neither a fold line nor a
    crease on the page (the other tabs keep theirs)."""
    from core import planar
    from core.layout import paper as paper_module

    whole = paper_layout([sphere()], 0.05, size=80.0, page="A4")
    real_trim = paper_module.trim

    def drop_the_first_tab(sections, tabs):
        out = real_trim(sections, tabs)
        return [planar.empty()] + out[1:] if out else out

    monkeypatch.setattr(paper_module, "trim", drop_the_first_tab)
    cut = paper_layout([sphere()], 0.05, size=80.0, page="A4")
    for a, b in zip(whole.pages, cut.pages):
        if not a.folds:
            continue
        assert len(b.folds) == len(a.folds) - 1
        assert all(np.array_equal(x, y) for x, y in zip(b.folds, a.folds[1:]))
        hinge_creases = [c for c, style in a.creases if any(c is f for f in a.folds)]
        assert len(b.creases) == len(a.creases) - 1 and len(hinge_creases) == len(a.folds)
    # the seams left without a tab are reported: those of the pole caps (cones unrolled to
    # nearly a full disc, the two sides of their cut face each other: too narrow on
    # both), and now the seams of the tabs dropped (one per page; a cap's may be one)
    assert len(whole.untabbed) == 2
    lost = sum(bool(a.folds) for a in whole.pages)
    assert set(whole.untabbed) < set(cut.untabbed)
    assert len(cut.untabbed) <= len(whole.untabbed) + lost


def _ring(sweep_degrees, count=24):
    """A flat annular sector r in [1, 2], angles 0 .. ``sweep_degrees`` in z = 0 (u
    around, v radial: one strip with radial rulings): nearly closed, its end ruling at
    angle 0 faces the other end across a gap of 360° - sweep."""
    theta = np.radians(np.linspace(0.0, sweep_degrees, count))
    knots = np.concatenate([[0, 0, 0], np.linspace(0, 1, count - 2), [1, 1, 1]])
    ctrl = np.zeros((count, 2, 3))
    for j, r in enumerate((1.0, 2.0)):
        ctrl[:, j, 0], ctrl[:, j, 1] = r * np.cos(theta), r * np.sin(theta)
    return Spline([knots, np.array([0, 0, 1, 1.0])], ctrl)


def _flap():
    """A unit square hanging down from the segment x in [1, 2] of the x axis."""
    ctrl = np.zeros((2, 2, 3))
    ctrl[:, :, 0] = np.array([1.0, 2.0])[:, None]
    ctrl[:, :, 2] = np.array([0.0, -1.0])[None]
    k = np.array([0, 0, 1, 1.0])
    return Spline([k, k], ctrl)


def test_a_blocked_tab_moves_to_the_other_side_of_its_seam():
    """The ring's end ruling at angle 0 is a seam with the flap. The tab goes first to
    the ring's side (the later piece), but there the ring's other end, 2° away (0.7 mm
    on paper for a 5 mm tab), trims away most of it; the flap's side is free, so the
    tab moves there: the seam keeps exactly one tab, a whole one, on the flap, and
    nothing overlaps on the page."""
    from core.layout.seams import assign_tabs, find_seams
    from core.layout.tabs import USEFUL_SHARE, tab_polygon

    layout = paper_layout([_flap(), _ring(358.0)], 1e-3, direction="v", size=80.0)
    _check_pages(layout)
    assert len(layout.pieces) == 2
    (seam,) = {side.seam for side in layout.seams}
    first = assign_tabs(find_seams(layout.pieces, 4.0), layout.pieces)
    assert [side.piece for side in first if side.tab] == [1]  # the ring's side first
    assert layout.moved_tabs == [seam] and layout.untabbed == []
    tabbed = [side for side in layout.seams if side.tab]
    assert [side.piece for side in tabbed] == [0]  # now the flap's
    (page,) = layout.pages
    (tab,) = page.tabs
    (hinge,) = page.folds
    chain = layout.pieces[0].points2d[tabbed[0].vertices] * layout.scale
    assert np.linalg.norm(np.diff(hinge, axis=0), axis=1).sum() == pytest.approx(
        np.linalg.norm(np.diff(chain, axis=0), axis=1).sum(), rel=1e-9)
    nominal = Polygon(tab_polygon(chain, 5.0)).area
    assert Polygon(tab).area >= USEFUL_SHARE * nominal
    # a gap wide enough for the tab (10°, 3.5 mm at the inner radius) keeps it on the ring
    wide = paper_layout([_flap(), _ring(350.0)], 1e-3, direction="v", size=80.0)
    assert wide.moved_tabs == [] and [s.piece for s in wide.seams if s.tab] == [1]
