"""SVG writer: one file per page at true scale (width/height in mm, a viewBox of the page
in mm, so 1 user unit = 1 mm), every path in a group classed by its role
(``core.layout.drawing``) so a vector editor can restyle cut, fold and tab lines.
Outlines and fold lines are cubic Béziers (``C`` commands, ``drawing.fit_page``)."""
import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import escape

from .drawing import DIGITS, ROLES, primitives

STYLE = """
  .cut { fill: none; stroke: #000; stroke-width: 0.25; }
  .piece { fill: #f4efe6; stroke: none; }
  .tab { fill: #d9d4cb; stroke: none; }
  .mountain { fill: none; stroke: #555; stroke-width: 0.2; stroke-dasharray: 2 0.6 0.4 0.6; }
  .valley { fill: none; stroke: #555; stroke-width: 0.2; stroke-dasharray: 1.5 1; }
  .marks { fill: none; stroke: #000; stroke-width: 0.2; }
  .label { font-family: Helvetica, Arial, sans-serif; fill: #333; }
  .calibration { fill: none; stroke: #000; stroke-width: 0.3; }
  text.calibration, .scale, text.legend { font-family: Helvetica, Arial, sans-serif;
    fill: #000; stroke: none; }
"""


def _num(x):
    return f"{x:.{DIGITS}f}".rstrip("0").rstrip(".") if abs(x) >= 5e-4 else "0"


def _point(p, height):
    return f"{_num(p[0])},{_num(height - p[1])}"


def _path(points, height, closed):
    pts = " ".join(_point(p, height) for p in points)
    return f'M {pts}{" Z" if closed else ""}'


def _curve(pieces, height, closed):
    """Cubic Béziers (n, 4, 2) as one path: M, then one C per piece."""
    cs = " ".join("C " + " ".join(_point(p, height) for p in piece[1:]) for piece in pieces)
    return f'M {_point(pieces[0][0], height)} {cs}{" Z" if closed else ""}'


def svg_text(page, count=1):
    """The page as an SVG document (a string)."""
    groups = {role: [] for role in ROLES}
    h = page.height
    for role, kind, data in primitives(page, count):
        if kind == "text":
            text, x, y, size = data
            groups[role].append(f'<text class="{role}" x="{_num(x)}" y="{_num(h - y)}" '
                                f'font-size="{_num(size)}">{escape(text)}</text>')
        elif kind == "curve":
            pieces, closed = data
            groups[role].append(f'<path class="{role}" d="{_curve(pieces, h, closed)}"/>')
        elif kind == "loop":
            groups[role].append(f'<path class="{role}" d="{_path(data, h, True)}"/>')
        elif kind == "sample":
            style, points = data
            groups[role].append(f'<path class="{role} {style}" d="{_path(points, h, False)}"/>')
        else:
            groups[role].append(f'<path class="{role}" d="{_path(data, h, False)}"/>')
    body = "\n".join(f'<g id="{role}" class="{role}">\n' + "\n".join(items) + "\n</g>"
                     for role, items in groups.items() if items)
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(page.width)}mm" '
            f'height="{_num(h)}mm" viewBox="0 0 {_num(page.width)} {_num(h)}">\n'
            f"<style>{STYLE}</style>\n{body}\n</svg>\n")


def _write_atomic(path, data):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_svg(pages, directory, stem="layout"):
    """One SVG per page, ``directory/stem_page<N>.svg``; returns the paths. Each file is
    written whole (a temporary file renamed), never partially."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"directory {str(directory)!r} does not exist")
    if not pages:
        raise ValueError("pages: nothing to write")
    paths = []
    for page in pages:
        path = directory / f"{stem}_page{page.number}.svg"
        _write_atomic(path, svg_text(page, len(pages)).encode("utf-8"))
        paths.append(path)
    return paths
