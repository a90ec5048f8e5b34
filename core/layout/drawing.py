"""What a page shows, as one list of styled primitives both writers draw (so the SVG and
the PDF cannot disagree): cut lines, piece and tab fills, mountain and valley fold lines,
labels, the line-style legend, optional registration marks, the calibration bar and the
scale line. Coordinates are page mm, origin at the lower left.

Roles (the SVG classes / PDF marked-content tags): ``cut`` (outer boundary of each piece
with its tabs, solid), ``piece`` and ``tab`` (fills, no stroke), ``mountain`` and
``valley`` (fold lines, two dash patterns; tab hinges are mountain folds, see
``core.layout.folds``), ``label`` (piece numbers, seam labels), ``legend`` (a sample of
each line style with its name), ``marks`` (corner crop marks outside the printable area,
when asked), ``calibration`` (a bar of ``bar_length`` mm with end ticks, 100 mm when the
page allows) and ``scale`` (the scale and page number).

Cut outlines and fold lines are drawn as cubic Béziers (the fills stay the exact laid-out
polygons): ``fit_page`` fits each polyline with
``core.curves.fit_cubics`` within the page's drawing tolerance, split at its corners
(turns above ``CORNER``) so corners stay sharp; the proven bound, plus the rounding of the
written coordinates, is ``page.drawing_bound``.
"""
import math

import numpy as np

from ..curves import fit_cubics

ROLES = ("piece", "tab", "cut", "mountain", "valley", "label", "legend", "marks",
         "calibration", "scale")
CURVED = ("cut", "mountain", "valley")  # drawn as cubic Béziers
BAR_LENGTHS = (100.0, 50.0, 20.0, 10.0)
CORNER = math.radians(30.0)  # a turn above this is a corner of the drawn path
# the thesis' tangent speeds (a = b = 1): on the layout's polylines both faster and fewer
# cubics than "optimal" (sphere at 0.01, 0.05 mm: 1506 cubics in 3.5 s against 2014 in
# 5.5 s, under load)
SPEEDS = "source"
# runs shorter than this are written as their own segments: a smooth curve through
# two or three segments within the tolerance takes more cubics than there are segments
# (teapot: 125 three-point runs gave 536 cubics for 250 segments)
MIN_FIT_POINTS = 5
DIGITS = 3  # decimals of mm written (both writers)
ROUNDING = 0.5 * 10.0 ** -DIGITS * math.sqrt(2.0)  # written control points move this much
LEGEND_Y = 10.0  # mm above the bottom margin: the legend row
MARK_LENGTH, MARK_GAP = 5.0, 1.0  # mm: crop mark arms, and their gap to the corner


def bar_length(page):
    room = page.width - 2 * page.margin
    return next((b for b in BAR_LENGTHS if b <= room), BAR_LENGTHS[-1])


def scale_text(page, count):
    return (f"Freeform paper layout - page {page.number} of {count} - scale "
            f"{page.scale:.6g} mm per unit - print at 100 %")


def _corners(points, closed, tol):
    """Indices of the vertices kept as corners (the ends of an open polyline always
    count): a turn θ above CORNER, or one that a smooth curve cannot cut within ``tol``
    inside the shorter neighbouring half-edge ℓ (it would pass the vertex at about
    ℓ θ / 4: a corner when ℓ θ > 4 tol)."""
    d = np.diff(np.vstack([points, points[:1]]) if closed else points, axis=0)
    n = len(points)
    if closed:
        before, after = np.roll(d, 1, axis=0), d
        index = np.arange(n)
    else:
        before, after = d[:-1], d[1:]
        index = np.arange(1, n - 1)
    turn = np.arctan2(np.abs(before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]),
                      np.einsum("ij,ij->i", before, after))
    half = 0.5 * np.minimum(np.linalg.norm(before, axis=1), np.linalg.norm(after, axis=1))
    corners = index[(turn > CORNER) | (half * turn > 4.0 * tol)]
    if not closed:
        corners = np.concatenate([[0], corners, [n - 1]])
    return corners


def _line(a, b):
    """The segment a-b as a cubic Bézier (exact: control points at thirds)."""
    return np.array([[a, (2 * a + b) / 3, (a + 2 * b) / 3, b]])


def cubic_path(points, closed, tol):
    """The polyline ``points`` (k, 2) as cubic Bézier pieces (n, 4, 2) in order (each
    starting where the previous ends; closed paths end at their start) within ``tol``
    mm: ``(pieces, bound)``, the bound proven by ``fit_cubics`` per corner-to-corner run
    (a run that would take as many cubics as it has segments is written as its segments,
    exactly)."""
    pts = np.asarray(points, dtype=float)
    keep = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1) > 0
    if not closed:
        keep[0] = True
    pts = pts[keep]
    if len(pts) < 2:
        return np.zeros((0, 4, 2)), 0.0
    corners = _corners(pts, closed, tol)
    if closed:
        ring = np.vstack([pts, pts[:1]])
        if len(corners) == 0:
            runs = [ring]
        else:
            rolled = np.vstack([pts[corners[0]:], pts[:corners[0] + 1]])
            cuts = np.concatenate([corners - corners[0], [len(pts)]])
            runs = [rolled[a:b + 1] for a, b in zip(cuts[:-1], cuts[1:])]
    else:
        runs = [pts[a:b + 1] for a, b in zip(corners[:-1], corners[1:])]
    pieces, bound = [], 0.0
    for run in runs:
        fit = fit_cubics(run, tol, speeds=SPEEDS) if len(run) >= MIN_FIT_POINTS else None
        if fit is None or len(fit) >= len(run) - 1:
            # the run's own segments, as exact cubics, when they are no more
            pieces.append(np.concatenate([_line(a, b) for a, b in zip(run[:-1], run[1:])]))
            continue
        pieces.append(fit.pieces)
        bound = max(bound, fit.bound)
    return np.concatenate(pieces), bound


def _sources(page):
    """The page's curved primitives: ``[(role, points, closed)]``."""
    out = [("cut", c, True) for c in page.cuts]
    out += [(style, line, False) for line, style in page.creases]
    return out


def fit_page(page, tol):
    """Fit every outline and fold line of ``page`` with cubics within ``tol`` mm; sets
    ``page.curves`` ([(role, pieces (n, 4, 2), closed)]) and ``page.drawing_bound`` (the
    proven distance between drawn and laid-out lines, with the rounding of the written
    coordinates). Returns the bound."""
    if not tol > 2 * ROUNDING:
        raise ValueError(f"drawing_tol must exceed {2 * ROUNDING:.2g} mm (the rounding of "
                         f"the written coordinates), got {tol!r}")
    curves, bound = [], 0.0
    for role, points, closed in _sources(page):
        pieces, b = cubic_path(points, closed, tol - ROUNDING)
        if len(pieces):
            curves.append((role, pieces, closed))
            bound = max(bound, b)
    page.curves, page.drawing_tol = curves, tol
    page.drawing_bound = bound + ROUNDING
    return page.drawing_bound


def legend(page):
    """One sample line per line style with its name, on a row of the footer."""
    y = page.margin + LEGEND_Y
    step = min(32.0, (page.width - 2 * page.margin) / 3.0)
    out = []
    for i, (role, name) in enumerate((("cut", "cut"), ("mountain", "mountain fold"),
                                      ("valley", "valley fold"))):
        x = page.margin + i * step
        out.append(("legend", "sample", (role, np.array([[x, y], [x + 6.0, y]]))))
        out.append(("legend", "text", (name, x + 7.5, y - 0.8, 2.2)))
    return out


def crop_marks(page):
    """L-shaped marks at the four corners of the printable area, outside it (in the
    margin), ``MARK_LENGTH`` long at most."""
    arm = min(MARK_LENGTH, page.margin - MARK_GAP - 0.5)
    out = []
    for x, sx in ((page.margin, -1.0), (page.width - page.margin, 1.0)):
        for y, sy in ((page.margin, -1.0), (page.height - page.margin, 1.0)):
            out.append(("marks", "line", np.array([[x + sx * MARK_GAP, y],
                                                   [x + sx * (MARK_GAP + arm), y]])))
            out.append(("marks", "line", np.array([[x, y + sy * MARK_GAP],
                                                   [x, y + sy * (MARK_GAP + arm)]])))
    return out


def primitives(page, count):
    """``[(role, kind, data)]`` with kind 'loop' (a filled polygon (k, 2): the piece and
    tab fills, exact), 'curve' ((pieces (n, 4, 2), closed): cubic Béziers), 'line' (open polyline, straight segments), 'sample' ((style role, polyline):
    a legend line drawn in another role's style) or 'text' ((text, x, y, size))."""
    if getattr(page, "curves", None) is None:
        fit_page(page, page.drawing_tol)
    out = [("piece", "loop", p) for p in page.pieces]
    out += [("tab", "loop", t) for t in page.tabs]
    out += [(role, "curve", (pieces, closed)) for role, pieces, closed in page.curves]
    out += [("label", "text", (text, x, y, size)) for text, x, y, size, _ in page.labels]
    out += legend(page)
    if page.marks:
        out += crop_marks(page)
    length = bar_length(page)
    x0, y0 = page.margin, page.margin + 2.0
    out.append(("calibration", "line", np.array([[x0, y0], [x0 + length, y0]])))
    for x in (x0, x0 + length):
        out.append(("calibration", "line", np.array([[x, y0 - 1.5], [x, y0 + 1.5]])))
    out.append(("calibration", "text", (f"{length:g} mm", x0 + length + 2.0, y0 - 1.0, 2.5)))
    out.append(("scale", "text", (scale_text(page, count), x0, y0 + 3.0, 2.5)))
    return out
