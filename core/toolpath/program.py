"""G-code for a :class:`Toolpath`: one writer, dialects LinuxCNC, grbl and ISO/Fanuc.

Coordinates are tool-tip positions in scene units, turned into mm or inch by
``unit_scale`` (scene metres per unit, Blender's unit scale; 1 unit = 1 m by default)
and shifted so that the work origin is the program's zero: the world origin (default,
so X Y Z map straight back onto the scene), the stock's top corner (min x, min y, max z)
or its top centre, or any scene point. Cutting, link and ramp moves are G1 at the feed F
(ramps and plunges at the plunge feed), retracts and rapids G0. Coordinates are modal
(a word is written when it changes at the printed precision).

The polylines are already within the chord tolerance of the curves (``flatten``). With
``arcs`` the feed moves are refitted as G1 lines and G2/G3 arcs (``arcs.fit_blocks``),
each proven within the arc tolerance (default: the chord tolerance) of the polyline it
replaces, both ways; the printed program is within that tolerance of the line-only one
(the fit leaves room for the printing's rounding). All three dialects take G2/G3 alike
in the G17 (XY) plane: the end point X Y (Z for a helix, linear in the angle) and the
centre as I J *relative to the start* (LinuxCNC's default G91.1, grbl's only form, and
Fanuc's I J), so one arc block serves them all; none uses the R form (ambiguous for
half turns).
"""
import io
import os
import tempfile

import numpy as np

from .arcs import fit_blocks

DIALECTS = ("linuxcnc", "grbl", "fanuc")
UNITS = {"mm": (1000.0, "G21", 4), "inch": (1000.0 / 25.4, "G20", 5)}
ORIGINS = ("world", "stock-corner", "stock-center")
_ORIGIN_TEXT = {"world": "world origin", "stock-corner": "stock top corner",
                "stock-center": "stock top centre"}
_FEED_KINDS = ("cut", "link")       # at the cutting feed
_ENTRY_KINDS = ("plunge", "ramp")   # at the plunge feed


class Program(str):
    """The program text, with its block counts: ``arcs`` (G2/G3), ``lines`` (G1),
    ``rapids`` (G0), ``origin`` (the work origin in scene coordinates) and
    ``origin_name`` (a preset name or 'point'), ``arc_tolerance`` (scene units, None
    without arcs)."""

    @property
    def blocks(self):
        """Motion blocks (G0, G1, G2, G3)."""
        return self.arcs + self.lines + self.rapids


def _check(dialect, units):
    if dialect not in DIALECTS:
        raise ValueError(f"dialect must be one of {', '.join(DIALECTS)}, got {dialect!r}")
    if units not in UNITS:
        raise ValueError(f"units must be 'mm' or 'inch', got {units!r}")


def work_origin(origin, stock=None):
    """(scene point (3,), name) of an ``origin`` preset ('world', 'stock-corner': min x,
    min y, max z of ``stock``; 'stock-center': the centre of its top) or a 3-vector."""
    if isinstance(origin, str):
        if origin not in ORIGINS:
            raise ValueError(f"origin must be one of {', '.join(ORIGINS)} or a 3-vector, "
                             f"got {origin!r}")
        if origin == "world":
            return np.zeros(3), origin
        if stock is None:
            raise ValueError(f"origin {origin!r} needs a stock (lo, hi corners)")
        lo, hi = (np.asarray(c, float) for c in stock)
        xy = lo[:2] if origin == "stock-corner" else 0.5 * (lo[:2] + hi[:2])
        return np.array([xy[0], xy[1], hi[2]]), origin
    point = np.asarray(origin, float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ValueError(f"origin must be a preset name or a finite 3-vector, got {origin!r}")
    return point, "point"


def _header(dialect, unit_code, spindle, coolant, chord, origin_line, arc_line):
    lines = []
    if dialect == "fanuc":
        lines += ["%", "O0001 (FREEFORM TOOLPATH)"]
    elif dialect == "linuxcnc":
        lines += ["%", "(Freeform toolpath)"]
    else:
        lines += ["(Freeform toolpath)"]
    comments = [origin_line] + ([arc_line] if arc_line else [])
    # ISO controls read comments in capitals (as the program name above)
    lines += [c.upper() for c in comments] if dialect == "fanuc" else comments
    lines.append(f"{unit_code} G90 G17 G94")
    if dialect == "linuxcnc":
        lines.append(f"G64 P{chord}")
    if dialect == "fanuc":
        lines.append("G40 G49 G80")
    lines.append(f"S{spindle:d} M3")
    if coolant:
        lines.append("M8")
    return lines


def _footer(dialect, coolant):
    lines = (["M9"] if coolant else []) + ["M5"]
    if dialect == "fanuc":
        return lines + ["M30", "%"]
    if dialect == "linuxcnc":
        return lines + ["M2", "%"]
    return lines + ["M2"]


class _Writer:
    """Modal block output in program units (``scale`` per scene unit, ``shift`` the
    work origin in scene units)."""

    def __init__(self, out, scale, shift, digits):
        self.out, self.scale, self.shift, self.digits = out, scale, shift, digits
        self.fmt = f"{{:.{digits}f}}"
        self.zero = self.fmt.format(0.0)
        self.last = [None, None, None]
        self.mode = self.feed = None
        self.counts = {"G0": 0, "G1": 0, "G2": 0, "G3": 0}

    def text(self, value):
        """A coordinate word's number at the printed precision (no '-0.0000')."""
        text = self.fmt.format(value)
        return self.fmt.format(0.0) if float(text) == 0.0 else text

    def program(self, points):
        return (np.asarray(points, float).reshape(-1, 3) - self.shift) * self.scale

    def _line(self, mode, words, feed):
        line = []
        if self.mode != mode:
            line.append(mode)
            self.mode = mode
        line += words
        if feed is not None and self.feed != feed:
            line.append(f"F{feed}")
            self.feed = feed
        self.out.append(" ".join(line))
        self.counts[mode] += 1

    def texts(self, values):
        """``text`` of many numbers: one %-format of them all (the same digits as
        ``str.format``: both round through the same correctly rounded conversion), with
        '-0.0000' written as '0.0000'."""
        values = np.asarray(values, float).ravel().tolist()
        out = ((f"%.{self.digits}f " * len(values)) % tuple(values)).split()
        negative_zero = "-" + self.zero
        return [self.zero if t == negative_zero else t for t in out]

    def straight(self, mode, points, feed=None):
        text = self.texts(self.program(points))
        last = self.last
        for i in range(0, len(text), 3):
            x, y, z = text[i:i + 3]
            words = []
            if x != last[0]:
                words.append("X" + x)
            if y != last[1]:
                words.append("Y" + y)
            if z != last[2]:
                words.append("Z" + z)
            if words:
                self._line(mode, words, feed)
                last = [x, y, z]
        self.last[:] = last

    def arc(self, end, centre, ccw, feed):
        """One G2/G3 from the last printed position to ``end`` (scene) about the XY
        ``centre`` (scene). The centre is moved onto the perpendicular bisector of the
        *printed* ends, so the radii from start and end differ only by the rounding of
        I J; an arc whose printed ends coincide in XY is written as a line."""
        p = self.program(end)[0]
        text = [self.text(v) for v in p]
        start = np.array([float(v) for v in self.last[:2]])
        stop = np.array([float(v) for v in text[:2]])
        chord = stop - start
        if not chord.any():
            self.straight("G1", [end], feed)
            return
        c = (np.asarray(centre, float) - self.shift[:2]) * self.scale
        mid = 0.5 * (start + stop)
        normal = np.array([-chord[1], chord[0]]) / np.hypot(*chord)
        c = mid + float((c - mid) @ normal) * normal
        offset = [self.text(v) for v in c - start]
        words = [f"X{text[0]}", f"Y{text[1]}"]
        if text[2] != self.last[2]:
            words.append(f"Z{text[2]}")
        words += [f"I{offset[0]}", f"J{offset[1]}"]
        self._line("G3" if ccw else "G2", words, feed)
        self.last[:] = text


def gcode(toolpath, dialect="linuxcnc", units="mm", unit_scale=1.0, origin="world",
          stock=None, spindle=10000, coolant=False, arcs=False, arc_tolerance=None):
    """The program (a :class:`Program`: the text with its block counts). Feeds of the
    toolpath are scene units per minute; they are written in the program's units per
    minute. ``origin``: a preset of ``ORIGINS`` or a scene point (see ``work_origin``;
    the stock presets use ``stock`` or else the toolpath's own ``stock``). ``arcs``: fit
    G2/G3 arcs within ``arc_tolerance`` (scene units; default the toolpath's chord
    tolerance) of the feed moves' polylines, and inside the stock's plan when a stock is
    known."""
    _check(dialect, units)
    factor, unit_code, digits = UNITS[units]
    scale = factor * float(unit_scale)
    stock = stock if stock is not None else getattr(toolpath, "stock", None)
    shift, origin_name = work_origin(origin, stock)
    # arcs stay inside the stock's plan when it is known (a chord never leaves it)
    box = None if stock is None else (np.asarray(stock[0], float)[:2],
                                      np.asarray(stock[1], float)[:2])
    chord_tol = float(toolpath.info.get("chord_tol", 0.0))
    chord = f"{chord_tol * scale:.{digits}f}"
    unit_name = "mm" if units == "mm" else "inch"
    origin_line = (f"(work origin: {_ORIGIN_TEXT.get(origin_name, 'scene point')} at scene "
                   + " ".join(f"{v:.6g}" for v in shift) + ")")
    arc_tol = fit_tol = None
    if arcs:
        arc_tol = chord_tol if arc_tolerance is None else float(arc_tolerance)
        if not arc_tol > 0:
            raise ValueError(f"arc tolerance must be positive, got {arc_tolerance!r}")
        # the printed ends move by half a digit per axis and the centre by the rounding
        # of I J: leave four digits of the tolerance for that
        fit_tol = arc_tol - 4.0 * 10.0 ** -digits / scale
        if not fit_tol > 0:
            raise ValueError(f"arc tolerance {arc_tol:g} is below the printed precision")
    arc_line = (f"(arcs: G2/G3 within {arc_tol * scale:.{digits}f} {unit_name} of the "
                "lines)") if arcs else None
    out = _header(dialect, unit_code, int(spindle), coolant, chord, origin_line, arc_line)
    writer = _Writer(out, scale, shift, digits)
    feed = f"{toolpath.feed * scale:.1f}"
    plunge = f"{toolpath.plunge_feed * scale:.1f}"
    for m in toolpath.moves:
        if m.kind in ("rapid", "retract"):
            writer.straight("G0", m.points)
            continue
        rate = plunge if m.kind in _ENTRY_KINDS else feed
        if not arcs or len(m.points) < 3:
            writer.straight("G1", m.points, rate)
            continue
        blocks = fit_blocks(m.points, fit_tol, box=box)
        for kind, end, centre, ccw in zip(blocks.kind, blocks.end, blocks.centre, blocks.ccw):
            if kind == "arc":
                writer.arc(end, centre, ccw, rate)
            else:
                writer.straight("G1", [end], rate)
    program = Program("\n".join(out + _footer(dialect, coolant)) + "\n")
    program.arcs = writer.counts["G2"] + writer.counts["G3"]
    program.lines = writer.counts["G1"]
    program.rapids = writer.counts["G0"]
    program.origin, program.origin_name = shift, origin_name
    program.arc_tolerance = arc_tol
    return program


def save_program(path, text):
    """Write ``text`` to ``path`` atomically (a temporary file renamed into place): on
    any error no partial file is left behind. Returns ``path``."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".freeform-", suffix=".ngc", dir=directory)
    try:
        with io.open(fd, "w", encoding="ascii", newline="\n") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a program is not
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_gcode(path, toolpath, **options):
    """Write the program (``gcode`` options) to ``path`` atomically; returns ``path``."""
    return save_program(path, gcode(toolpath, **options))
