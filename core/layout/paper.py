"""The paper-craft pipeline (thesis 5.3): surfaces → ruled strips (Alg. 5.2) → flat
pieces (Fig. 5.12) → seams, tabs (Fig. 5.14), labels → pages (packed by shape).

Lengths on paper are mm; ``scale`` is mm per scene unit, or ``size`` fits the model's
largest bounding-box side to that many mm. Page geometry is in mm with the origin at the
page's lower left corner (PDF's convention; the SVG writer flips y).
"""
import math

import numpy as np

from .. import budget, planar
from ..steps import run_to_end
from .drawing import ROUNDING, fit_page
from .folds import TAB_FOLD, creases
from .pack import Packer, page_size, rotate
from .ruled import RULINGS, ruled_approximations, use_developable_rulings
from .seams import assign_tabs, find_seams
from .tabs import GONE_AREA, place_tabs, trim
from .unrolling import (FlatPiece, outline_vertex_map, triangle_areas, unroll,
                        unroll_quads)

DIRECTIONS = ("u", "v", "auto")
MARKS_MARGIN = 3.0  # mm: room for the registration marks
LABEL_SIZE = 3.0  # mm, text height of piece numbers and seam labels
FOOTER = 13.0  # mm above the bottom margin kept for the calibration bar, scale, legend


class Page:
    """One sheet: ``width``, ``height``, ``margin`` (mm), ``scale`` (mm per unit),
    ``number`` (1-based), and its drawing in page mm: ``cuts`` (outer loops of each piece
    with its tabs), ``pieces`` and ``tabs`` (loops), ``folds`` (tab hinge polylines),
    ``creases`` ((polyline, 'mountain' or 'valley') per fold line: the pieces' bends and
    the tab hinges), ``labels`` ((text, x, y, size, kind) with kind 'piece' or 'seam'),
    ``placed`` ((piece number, angle, (dx, dy)) per piece on the page), ``sheets``
    (per piece, in the order of ``pieces``: ``(points (n, 2) page mm, triangles (T, 3),
    bends, hinges)``, the unrolled triangulation, whose boundary is the piece's outline,
    with the lines of ``creases`` by vertex index: ``bends`` ((vertex pair, style) per
    fold inside the piece) and ``hinges`` (vertex chains of its tab hinges, ``TAB_FOLD``),
    for the Blender sheets), ``marks``
    (registration marks drawn), ``drawing_tol`` and, once fitted (``drawing.fit_page``),
    ``curves`` and ``drawing_bound`` (mm). Pieces stay inside the margins and above a
    footer of ``FOOTER`` mm (the calibration bar, the scale line, the legend)."""

    def __init__(self, number, width, height, margin, scale, marks=False, drawing_tol=0.05):
        self.number, self.width, self.height = number, width, height
        self.margin, self.scale = margin, scale
        self.cuts, self.pieces, self.tabs, self.folds, self.labels = [], [], [], [], []
        self.creases, self.placed, self.sheets = [], [], []
        self.marks, self.drawing_tol = marks, drawing_tol
        self.curves, self.drawing_bound = None, None


class PaperLayout:
    """Result of :func:`paper_layout`: ``pages``, ``strips`` (per surface), ``pieces``
    (FlatPiece, numbered 1.. in this order), ``seams`` (SeamSide list), ``scale``, and the
    figures the UI reports: ``bound`` (worst proven strip deviation), ``twist`` (worst
    |σ|), ``chord_bound``, ``edge_error``, ``drawing_bound`` (mm: drawn cubics against
    the laid-out lines), ``directions`` (per surface), ``rulings`` (per strip:
    'developable' or 'isoparametric', the rulings it is laid out along), ``moved_tabs``
    (labels of the seams whose tab went to the other side, its first side being blocked:
    ``tabs.place_tabs``) and ``untabbed`` (labels of the seams left without a tab to
    glue: too narrow on both sides, below ``tabs.USEFUL_SHARE`` of its area, or trimmed
    away on its page)."""

    def __init__(self, **fields):
        self.__dict__.update(fields)

    @property
    def drawing_bound(self):
        """mm: the proven distance between the writers' cubics and the laid-out lines
        (the pages are fitted on first use, ``drawing.fit_page``)."""
        return max(page.drawing_bound if page.curves is not None
                   else fit_page(page, page.drawing_tol) for page in self.pages)

    @property
    def strip_count(self):
        return sum(len(s) for s in self.strips)


def _check_lengths(margin, tab_width, gap):
    for name, value in (("margin", margin), ("tab_width", tab_width), ("gap", gap)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a length >= 0 mm, got {value!r}")


def _check_drawing(fold_angle, drawing_tol, marks, margin):
    if not (fold_angle > 0):  # also refuses NaN; inf: no fold lines inside pieces
        raise ValueError(f"fold_angle must be > 0 degrees, got {fold_angle!r}")
    if not (math.isfinite(drawing_tol) and drawing_tol > 2 * ROUNDING):
        raise ValueError(f"drawing_tol must be a length in mm above {2 * ROUNDING:.2g} (the "
                         f"rounding of the written coordinates), got {drawing_tol!r}")
    if marks and margin < MARKS_MARGIN:
        raise ValueError(f"marks need a margin of at least {MARKS_MARGIN:g} mm, got {margin!r}")


def model_extent(surfaces):
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in surfaces])
    return pts.min(axis=0), pts.max(axis=0)


def directed_strips(surfaces, tol, direction, split, rulings="iso"):
    """``(directions, strips per surface)``; 'auto' takes, per surface, the direction
    with fewer strips (v on a tie)."""
    if direction != "auto":
        return [direction] * len(surfaces), ruled_approximations(surfaces, tol, direction,
                                                                 split, rulings)
    by_v = ruled_approximations(surfaces, tol, "v", split)
    by_u = ruled_approximations(surfaces, tol, "u", split)
    pick = ["u" if len(u) < len(v) else "v" for v, u in zip(by_v, by_u)]
    chosen = [u if d == "u" else v for d, v, u in zip(pick, by_v, by_u)]
    return pick, use_developable_rulings(chosen, tol) if rulings == "auto" else chosen


def split_piece(piece):
    """The piece cut at the ruling in the middle of its parameter range (two pieces)."""
    m = piece.count
    if m < 3:
        return None
    A, B = piece.points3d[:m], piece.points3d[m:]
    mid = (m - 1) // 2
    out = []
    for lo, hi in ((0, mid), (mid, m - 1)):
        pts2, tris = unroll_quads(A[lo:hi + 1], B[lo:hi + 1])
        out.append(FlatPiece(np.concatenate([A[lo:hi + 1], B[lo:hi + 1]]), pts2, tris,
                             piece.params[lo:hi + 1], piece.strip, piece.surface_index,
                             piece.chord_bound, piece.params_b[lo:hi + 1]))
    return out


def _normal_at(surface, derivatives, u, v):
    du, dv = derivatives
    return np.cross(np.asarray(du(u, v), float).ravel(), np.asarray(dv(u, v), float).ravel())


def print_along_normal(piece, surface, derivatives):
    """Mirror ``piece`` on the paper when needed so that its printed side is the side of
    the surface normal S_u × S_v (then every piece, whichever direction its strips run,
    shows the same side of the model, and the fold styles agree across pieces): the
    largest triangle's printed-side normal (3-D normal times its winding sign on paper)
    is compared with S_u × S_v at the triangle's parameters. Mirroring keeps every edge
    length; the outline is reversed so that it stays counter-clockwise."""
    m = piece.count
    tri = piece.triangles[int(np.argmax(triangle_areas(piece.points3d, piece.triangles)))]
    a, b, c = piece.points3d[tri]
    p, q, r = piece.points2d[tri]
    winding = (q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0]
    printed = np.cross(b - a, c - a) * np.sign(winding)
    along = float(np.mean(piece.params[tri % m]))
    lo, hi = piece.strip.span
    across = float(np.mean(np.where(tri < m, lo, hi)))
    u, v = (along, across) if piece.strip.direction == "v" else (across, along)
    if float(np.dot(printed, _normal_at(surface, derivatives, u, v))) < 0:
        piece.points2d = piece.points2d * np.array([-1.0, 1.0])
        piece.outline = piece.outline[::-1].copy()


def canonical(loop):
    """The loop counter-clockwise from its lowest-then-leftmost vertex (ties within 1 nm
    broken by x), so the output does not depend on where a manifold3d version starts."""
    loop = np.asarray(loop, dtype=float)
    x, y = loop[:, 0], loop[:, 1]
    if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
        loop = loop[::-1]
    key = np.round(loop, 6)
    start = int(np.lexsort((key[:, 0], key[:, 1]))[0])
    return np.roll(loop, -start, axis=0)


def _section(points):
    return planar.non_zero([points])


def _label_point(piece2d, triangles):
    """A point well inside the piece: the centroid of its largest triangle."""
    areas = triangle_areas(piece2d, triangles)
    t = triangles[int(np.argmax(areas))]
    return piece2d[t].mean(axis=0)


def _sheet(points, piece, bends, hinges):
    """``(points, triangles, bends, hinges)`` of a piece for ``Page.sheets``: its vertices
    welded onto its outline (the repeats of a collapsed rail dropped, with the triangles
    they made degenerate), so that every outline edge, every tab hinge included, is a
    side of a triangle; ``hinges`` are (vertex chain, hinge polyline) pairs."""
    rep = outline_vertex_map(piece)
    used, index = np.unique(rep, return_inverse=True)
    tri = index[piece.triangles]
    solid = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
    bends = [(index[e], style) for e, style in bends if index[e[0]] != index[e[1]]]
    return (points[used], tri[solid], bends,
            [(index[np.asarray(v)], h) for v, h in hinges])


def paper_layout(*args, **options):
    """Lay ``surfaces`` out as paper pieces on pages: :func:`paper_layout_steps` run to
    its end. Returns a :class:`PaperLayout`."""
    return run_to_end(paper_layout_steps(*args, **options))


def paper_layout_steps(surfaces, tol, direction="v", scale=None, size=None, page="A4",
                 margin=10.0, tabs=True, tab_width=5.0, chord_tol=None, split="curvature",
                 gap=2.0, rulings="auto", fold_angle=3.0, marks=False, drawing_tol=0.05):
    """Lay ``surfaces`` (core.Spline list) out as paper pieces on pages; a generator
    yielding after the strips, each surface's unrolling, the page fitting, the seams and
    the packing (so that the Blender operator can stop between them), returning the
    :class:`PaperLayout`.

    ``tol``: the proven ruled-approximation tolerance (scene units); ``chord_tol``: the
    triangulation tolerance (default ``tol``); ``direction``: 'u', 'v' or 'auto' (per
    surface, the one giving fewer strips); ``scale`` mm per scene unit or ``size`` mm for
    the model's largest side (default: fit 150 mm); ``page``: 'A4', 'Letter', 'A3' or
    (width, height) mm; ``margin``, ``tab_width``, ``gap`` in mm. ``rulings``: 'auto'
    lays each strip out along its developable ruling correspondence where one runs across
    within ``tol`` (``core.layout.ruled.choose_ruling``; paper bends without creases),
    'iso' keeps the isoparametric rulings; ``PaperLayout.rulings`` lists the ruling used
    per strip ('developable' or 'isoparametric'). ``fold_angle`` (degrees): interior
    edges bending at least this much are drawn as mountain or valley folds (``folds``;
    ``math.inf`` for none); ``marks``: corner registration marks on every page;
    ``drawing_tol`` (mm): the writers' cubic Béziers stay this close to the laid-out
    lines (fitted when first written; ``PaperLayout.drawing_bound`` the proven figure).
    Every piece shows the side of the surface normal S_u × S_v (``print_along_normal``)."""
    surfaces = list(surfaces)
    if not surfaces:
        raise ValueError("surfaces: nothing to lay out")
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
    if rulings not in RULINGS:
        raise ValueError(f"rulings must be one of {RULINGS}, got {rulings!r}")
    _check_lengths(margin, tab_width, gap)
    _check_drawing(fold_angle, drawing_tol, marks, margin)
    width, height = page_size(page)
    if width <= 2 * margin + 20.0 or height <= 2 * margin + FOOTER + 10.0:
        raise ValueError(f"margin {margin} mm leaves no printable area on a {width} x {height}"
                         " mm page")
    lo, hi = model_extent(surfaces)
    extent = float(np.max(hi - lo))
    if scale is not None and size is not None:
        raise ValueError("give scale (mm per unit) or size (mm), not both")
    if scale is None:
        size = 150.0 if size is None else size
        if not (math.isfinite(size) and size > 0):
            raise ValueError(f"size must be a positive length in mm, got {size!r}")
        scale = size / max(extent, 1e-300)
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be positive mm per unit, got {scale!r}")
    chord_tol = tol if chord_tol is None else chord_tol

    directions, strips = directed_strips(surfaces, tol, direction, split, rulings)
    yield "strips"
    pieces = []
    for index, st in enumerate(strips):
        budget.tick("unrolling")
        pieces += unroll(st, chord_tol, index)
        yield "unrolled"

    # pieces larger than the printable area are split along a ruling
    area_w, area_h = width - 2 * margin, height - 2 * margin - FOOTER
    packer = Packer(area_w, area_h, gap)
    allowance = tab_width if tabs else 0.0
    queue, fitted = list(pieces), []
    while queue:
        budget.tick("fitting pieces on pages")
        piece = queue.pop(0)
        grown = planar.offset(_section(piece.points2d[piece.outline] * scale), allowance,
                              "miter")
        if packer.fits_empty(grown):
            fitted.append(piece)
            continue
        halves = split_piece(piece)
        if halves is None:
            dims = np.sort(np.ptp(piece.points2d * scale, axis=0) + 2 * allowance + gap)
            largest = scale * min(min(area_w, area_h) / dims[0], max(area_w, area_h) / dims[1])
            raise ValueError(f"a piece does not fit the printable {area_w:g} x {area_h:g} mm "
                             f"at {scale:g} mm per unit; the largest scale that fits is about "
                             f"{0.95 * largest:.4g} mm per unit")
        queue[:0] = halves
    pieces = fitted
    yield "fitted"
    derivatives = {}
    for piece in pieces:
        index = piece.surface_index
        if index not in derivatives:
            derivatives[index] = (surfaces[index].derivative(0), surfaces[index].derivative(1))
        print_along_normal(piece, surfaces[index], derivatives[index])

    seams = assign_tabs(find_seams(pieces, float(np.linalg.norm(hi - lo))), pieces)
    yield "seams"
    by_piece = {}
    for side in seams:
        by_piece.setdefault(side.piece, []).append(side)

    flats = [piece.points2d * scale for piece in pieces]
    sections = [_section(flat[piece.outline]) for flat, piece in zip(flats, pieces)]
    chains = [flats[side.piece][side.vertices] for side in seams]
    tab_sides, moved, narrow = (place_tabs(seams, chains, sections, tab_width)
                                if tabs and tab_width > 0 else ({}, [], []))
    units = []
    for p, piece in enumerate(pieces):
        flat = flats[p]
        loop, section = flat[piece.outline], sections[p]
        tab_list = [tab for _, tab in tab_sides.get(p, [])]
        folds = [chains[i] for i, _ in tab_sides.get(p, [])]
        hinge_vertices = [seams[i].vertices for i, _ in tab_sides.get(p, [])]
        tab_seams = [seams[i].seam for i, _ in tab_sides.get(p, [])]
        unit = planar.union([section] + tab_list)
        units.append((p, flat, loop, section, tab_list, folds, unit, hinge_vertices, tab_seams))

    pages = []
    order = sorted(range(len(units)), key=lambda i: -units[i][6].area())
    placement = {}
    for i in order:
        budget.tick("packing")
        where = packer.place(units[i][6])
        if where is None:  # cannot happen: every piece was checked against an empty page
            raise ValueError("packing: a piece does not fit an empty page")
        placement[i] = where
    yield "packed"
    for n in range(len(packer.pages)):
        pages.append(Page(n + 1, width, height, margin, scale, marks, drawing_tol))

    origin = np.array([margin, margin + FOOTER])

    def move(points, angle, offset):
        return rotate(np.asarray(points, dtype=float), angle) + np.asarray(offset) + origin

    page_tabs = {n: [] for n in range(len(pages))}
    page_hinges = {n: [] for n in range(len(pages))}  # parallel to page_tabs
    page_tab_seams = {n: [] for n in range(len(pages))}  # the seam label of each tab
    untabbed = []
    for i in range(len(units)):
        p, flat, loop, section, tab_list, folds, unit, hinge_vertices, tab_seams = units[i]
        n, angle, offset = placement[i]
        sheet = pages[n]
        sheet.placed.append((p + 1, angle, offset))
        sheet.pieces.append(move(loop, angle, offset))
        hinges = [move(c, angle, offset) for c in folds]
        page_hinges[n] += hinges
        sheet.folds += hinges
        bends = creases(pieces[p], math.radians(fold_angle))
        sheet.creases += [(move(flat[e], angle, offset), style) for e, style in bends]
        sheet.creases += [(h, TAB_FOLD) for h in hinges]
        # the same fold lines by vertex index; a hinge keeps its polyline (``id``) until
        # the tabs are trimmed below, where a tab trimmed away drops it
        sheet.sheets.append(_sheet(move(flat, angle, offset), pieces[p], bends,
                                   list(zip(hinge_vertices, hinges))))
        moved_tabs = [t.rotate(math.degrees(angle)).translate(
            (offset[0] + origin[0], offset[1] + origin[1])) for t in tab_list]
        page_tabs[n] += moved_tabs
        page_tab_seams[n] += tab_seams
        number_at = move(_label_point(flat, pieces[p].triangles)[None], angle, offset)[0]
        sheet.labels.append((str(p + 1), float(number_at[0]), float(number_at[1]),
                             LABEL_SIZE, "piece"))
        for side in by_piece.get(p, []):
            chain = move(flat[side.vertices], angle, offset)
            mid = len(chain) // 2
            a, b = chain[max(mid - 1, 0)], chain[min(mid, len(chain) - 1)]
            if len(chain) % 2 == 0 or mid == 0:
                at = 0.5 * (a + b)
            else:
                at = chain[mid]
            d = b - a
            inward = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-300)
            at = at + 1.2 * LABEL_SIZE * inward
            sheet.labels.append((f"S{side.seam}", float(at[0]), float(at[1]),
                                 0.7 * LABEL_SIZE, "seam"))
    for n, sheet in enumerate(pages):
        sections = [_section(loop) for loop in sheet.pieces]
        trimmed = trim(sections, page_tabs[n])
        # a tab that trimming removed entirely leaves no hinge to fold
        gone = {id(h) for t, h in zip(trimmed, page_hinges[n]) if t.area() <= GONE_AREA}
        untabbed += [seam for t, seam in zip(trimmed, page_tab_seams[n]) if t.area() <= GONE_AREA]
        if gone:
            sheet.folds = [f for f in sheet.folds if id(f) not in gone]
            sheet.creases = [(c, style) for c, style in sheet.creases if id(c) not in gone]
        sheet.sheets = [(points, triangles, bends, [v for v, h in hinges if id(h) not in gone])
                        for points, triangles, bends, hinges in sheet.sheets]
        sheet.tabs = [canonical(loop) for t in trimmed for loop in planar.polygons(t)]
        sheet.cuts = [canonical(loop) for loop in planar.polygons(planar.union(sections + trimmed))]

    all_strips = [s for st in strips for s in st]
    return PaperLayout(
        rulings=[s.ruling for s in all_strips],
        pages=pages, strips=strips, pieces=pieces, seams=seams, scale=scale,
        moved_tabs=moved, untabbed=sorted(set(narrow) | set(untabbed)),
        directions=directions, bound=max(s.bound for s in all_strips),
        twist=max(s.twist for s in all_strips),
        chord_bound=max(p.chord_bound for p in pieces),
        edge_error=max(p.edge_error for p in pieces))
