"""G-code for a :class:`Toolpath`: one writer, dialects LinuxCNC, grbl and ISO/Fanuc.

Coordinates are tool-tip positions in scene units, turned into mm or inch by
``unit_scale`` (scene metres per unit, Blender's unit scale; 1 unit = 1 m by default)
and shifted so that ``origin`` (scene coordinates) is the work zero. Cutting and link
moves are G1 at the feed F, plunges G1 at the plunge feed, retracts and rapids G0.
Coordinates are modal (a word is written when it changes at the printed precision).
The polylines are already within the chord tolerance of the curves (``flatten``); arcs
(G2/G3) are not fitted (lines only).
"""
import io
import os
import tempfile

import numpy as np

DIALECTS = ("linuxcnc", "grbl", "fanuc")
UNITS = {"mm": (1000.0, "G21", 4), "inch": (1000.0 / 25.4, "G20", 5)}


def _check(dialect, units):
    if dialect not in DIALECTS:
        raise ValueError(f"dialect must be one of {', '.join(DIALECTS)}, got {dialect!r}")
    if units not in UNITS:
        raise ValueError(f"units must be 'mm' or 'inch', got {units!r}")


def _header(dialect, unit_code, spindle, coolant, chord):
    lines = []
    if dialect == "fanuc":
        lines += ["%", "O0001 (FREEFORM TOOLPATH)"]
    elif dialect == "linuxcnc":
        lines += ["%", "(Freeform toolpath)"]
    else:
        lines += ["(Freeform toolpath)"]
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


def gcode(toolpath, dialect="linuxcnc", units="mm", unit_scale=1.0, origin=(0.0, 0.0, 0.0),
          spindle=10000, coolant=False, feed_scale=None):
    """The program as a string. Feeds of the toolpath are scene units per minute; they
    are written in the program's units per minute."""
    _check(dialect, units)
    factor, unit_code, digits = UNITS[units]
    scale = factor * float(unit_scale)
    chord = f"{toolpath.info.get('chord_tol', 0.0) * scale:.{digits}f}"
    out = _header(dialect, unit_code, int(spindle), coolant, chord)
    last = [None, None, None]
    state = {"mode": None, "feed": None}
    fmt = f"{{:.{digits}f}}"
    origin = np.asarray(origin, float)

    def emit(mode, points, feed=None):
        words_mode = mode
        for p in (np.asarray(points) - origin) * scale:
            text = [fmt.format(v) for v in p]
            words = [f"{axis}{t}" for axis, t, old in zip("XYZ", text, last) if t != old]
            if not words:
                continue
            line = []
            if state["mode"] != words_mode:
                line.append(words_mode)
                state["mode"] = words_mode
            line += words
            if feed is not None and state["feed"] != feed:
                line.append(f"F{feed}")
                state["feed"] = feed
            out.append(" ".join(line))
            last[:] = text
    feed = f"{toolpath.feed * scale:.1f}"
    plunge = f"{toolpath.plunge_feed * scale:.1f}"
    for m in toolpath.moves:
        if m.kind in ("rapid", "retract"):
            emit("G0", m.points)
        elif m.kind == "plunge":
            emit("G1", m.points, plunge)
        else:
            emit("G1", m.points, feed)
    return "\n".join(out + _footer(dialect, coolant)) + "\n"


def write_gcode(path, toolpath, **options):
    """Write the program to ``path`` atomically (a temporary file renamed into place):
    on any error no partial file is left behind."""
    text = gcode(toolpath, **options)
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
