"""PDF writer, by hand (PDF 1.4, no library): one page per sheet, MediaBox the page in
points, content drawn in mm through one ``cm`` of 72 / 25.4, Helvetica (a standard font,
not embedded). Each role of ``core.layout.drawing`` is a marked-content sequence
(``/Cut BMC ... EMC``), so readers can tell the calibration bar from the pieces. Outlines
and fold lines are cubic Béziers (``c`` operators, ``drawing.fit_page``)."""
from pathlib import Path

from .drawing import DIGITS, primitives
from .svg import _write_atomic

PT_PER_MM = 72.0 / 25.4
STYLES = {  # role: (stroke gray, fill gray or None, line width mm, dash or None)
    "piece": (None, 0.95, 0.0, None), "tab": (None, 0.85, 0.0, None),
    "cut": (0.0, None, 0.25, None), "mountain": (0.33, None, 0.2, "[2 0.6 0.4 0.6] 0 d"),
    "valley": (0.33, None, 0.2, "[1.5 1] 0 d"), "marks": (0.0, None, 0.2, None),
    "calibration": (0.0, None, 0.3, None), "label": (None, 0.2, 0.0, None),
    "legend": (None, 0.0, 0.0, None), "scale": (None, 0.0, 0.0, None)}


def _num(x):
    return f"{x:.{DIGITS}f}".rstrip("0").rstrip(".") if abs(x) >= 5e-4 else "0"


def _xy(p):
    return f"{_num(p[0])} {_num(p[1])}"


def _path_ops(kind, data):
    """The path construction operators: ``m``/``l`` for polylines, ``m``/``c`` (one per
    cubic Bézier) for curves, ``h`` for closed ones."""
    if kind == "curve":
        pieces, closed = data
        ops = [f"{_xy(pieces[0][0])} m"]
        ops += [" ".join(_xy(p) for p in piece[1:]) + " c" for piece in pieces]
        return ops + (["h"] if closed else [])
    points = data[1] if kind == "sample" else data
    ops = [f"{_xy(points[0])} m"] + [f"{_xy(p)} l" for p in points[1:]]
    return ops + (["h"] if kind == "loop" else [])


def _text(s):
    return s.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")


def content_stream(page, count=1):
    out = [f"q {PT_PER_MM:.9f} 0 0 {PT_PER_MM:.9f} 0 0 cm 1 J 1 j"]
    current = None
    for role, kind, data in primitives(page, count):
        if role != current:
            if current is not None:
                out.append("EMC")
            out.append(f"/{role.capitalize()} BMC")
            current = role
        stroke, fill, width, dash = STYLES[data[0] if kind == "sample" else role]
        if kind == "text":
            text, x, y, size = data
            out.append(f"BT {fill or 0.0:g} g /F1 {_num(size)} Tf 1 0 0 1 {_num(x)} {_num(y)} Tm "
                       f"({_text(text)}) Tj ET")
            continue
        path = _path_ops(kind, data)
        closed = kind == "loop" or kind == "curve" and data[1]
        if fill is not None and closed:
            out.append(f"{fill:g} g " + " ".join(path) + " f")
        if stroke is not None:
            style = f"{stroke:g} G {_num(width)} w " + (dash + " " if dash else "[] 0 d ")
            out.append(style + " ".join(path) + " S")
    if current is not None:
        out.append("EMC")
    out.append("Q")
    return "\n".join(out).encode("latin-1", "replace")


def pdf_bytes(pages):
    """The whole document."""
    if not pages:
        raise ValueError("pages: nothing to write")
    objects = {1: b"<< /Type /Catalog /Pages 2 0 R >>",
               3: b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica "
                  b"/Encoding /WinAnsiEncoding >>"}
    kids = []
    for i, page in enumerate(pages):
        page_id, content_id = 4 + 2 * i, 5 + 2 * i
        stream = content_stream(page, len(pages))
        objects[content_id] = (f"<< /Length {len(stream)} >>\nstream\n".encode() + stream
                               + b"\nendstream")
        w, h = page.width * PT_PER_MM, page.height * PT_PER_MM
        objects[page_id] = (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w:.4f} {h:.4f}] "
                            f"/Resources << /Font << /F1 3 0 R >> >> "
                            f"/Contents {content_id} 0 R >>").encode()
        kids.append(f"{page_id} 0 R")
    objects[2] = f"<< /Type /Pages /Kids [{' '.join(kids)}] /Count {len(pages)} >>".encode()
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = {}
    for number in sorted(objects):
        offsets[number] = len(out)
        out += f"{number} 0 obj\n".encode() + objects[number] + b"\nendobj\n"
    xref = len(out)
    size = max(objects) + 1
    out += f"xref\n0 {size}\n0000000000 65535 f \n".encode()
    for number in range(1, size):
        out += f"{offsets[number]:010d} 00000 n \n".encode()
    out += f"trailer\n<< /Size {size} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n".encode()
    return bytes(out)


def write_pdf(pages, path):
    """Write the pages to ``path`` (whole or not at all)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"directory {str(path.parent)!r} does not exist")
    _write_atomic(path, pdf_bytes(pages))
    return path
