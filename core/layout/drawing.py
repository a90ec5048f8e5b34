"""What a page shows, as one list of styled primitives both writers draw (so the SVG and
the PDF cannot disagree): cut lines, piece and tab fills, fold lines, labels, the
calibration bar and the scale line. Coordinates are page mm, origin at the lower left.

Roles (the SVG classes / PDF marked-content tags): ``cut`` (outer boundary of each piece
with its tabs, solid), ``piece`` and ``tab`` (fills, no stroke), ``fold`` (tab hinges,
dashed: fold the tab back), ``label`` (piece numbers, seam labels), ``calibration`` (a
bar of ``bar_length`` mm with end ticks, 100 mm when the page allows) and ``scale`` (the
scale and page number).
"""
import numpy as np

ROLES = ("piece", "tab", "cut", "fold", "label", "calibration", "scale")
BAR_LENGTHS = (100.0, 50.0, 20.0, 10.0)


def bar_length(page):
    room = page.width - 2 * page.margin
    return next((b for b in BAR_LENGTHS if b <= room), BAR_LENGTHS[-1])


def scale_text(page, count):
    return (f"Freeform paper layout - page {page.number} of {count} - scale "
            f"{page.scale:.6g} mm per unit - print at 100 %")


def primitives(page, count):
    """``[(role, kind, data)]`` with kind 'loop' (closed polygon (k, 2)), 'line' (open
    polyline) or 'text' ((text, x, y, size))."""
    out = [("piece", "loop", p) for p in page.pieces]
    out += [("tab", "loop", t) for t in page.tabs]
    out += [("cut", "loop", c) for c in page.cuts]
    out += [("fold", "line", f) for f in page.folds]
    out += [("label", "text", (text, x, y, size)) for text, x, y, size, _ in page.labels]
    length = bar_length(page)
    x0, y0 = page.margin, page.margin + 2.0
    out.append(("calibration", "line", np.array([[x0, y0], [x0 + length, y0]])))
    for x in (x0, x0 + length):
        out.append(("calibration", "line", np.array([[x, y0 - 1.5], [x, y0 + 1.5]])))
    out.append(("calibration", "text", (f"{length:g} mm", x0 + length + 2.0, y0 - 1.0, 2.5)))
    out.append(("scale", "text", (scale_text(page, count), x0, y0 + 3.0, 2.5)))
    return out
