"""An independent G-code reader for the toolpath tests (not the writer's code): absolute
G0/G1 moves and G2/G3 arcs in the G17 plane (centre I J relative to the start, Z linear
in the angle: a helix), units from G20/G21, comments and program markers skipped."""
import re

import numpy as np


class Motion:
    """One motion block: ``mode`` 0-3, ``start`` and ``end`` (3,) in program units, and
    for arcs the XY ``centre`` (2,)."""

    def __init__(self, mode, start, end, centre=None):
        self.mode, self.start, self.end = mode, np.array(start), np.array(end)
        self.centre = None if centre is None else np.array(centre)

    def points(self, step):
        """Points along the block at most ``step`` apart (both ends included)."""
        if self.mode in (0, 1):
            n = max(int(np.ceil(np.linalg.norm(self.end - self.start) / step)), 1)
            t = np.linspace(0.0, 1.0, n + 1)[:, None]
            return self.start + t * (self.end - self.start)
        c = self.centre
        a0 = np.arctan2(*(self.start[:2] - c)[::-1])
        a1 = np.arctan2(*(self.end[:2] - c)[::-1])
        sweep = (a1 - a0) % (2 * np.pi) if self.mode == 3 else -((a0 - a1) % (2 * np.pi))
        r = np.linalg.norm(self.start[:2] - c)
        n = max(int(np.ceil(abs(sweep) * r / step)), 1)
        t = np.linspace(0.0, 1.0, n + 1)
        ang = a0 + t * sweep
        z = self.start[2] + t * (self.end[2] - self.start[2])
        return np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang), z])


def read_motions(text):
    """(scale to mm, [Motion]) of every block that moves."""
    mode, pos, units, motions, plane = None, [0.0, 0.0, 0.0], None, [], 17
    for raw in text.splitlines():
        line = re.sub(r"\(.*?\)", "", raw).strip().upper()
        if not line or line == "%" or line.startswith("O"):
            continue
        codes = re.findall(r"([A-Z])\s*(-?\d+\.?\d*)", line)
        start, moved, centre = list(pos), False, {}
        for letter, value in codes:
            if letter == "G":
                g = float(value)
                if g in (0, 1, 2, 3):
                    mode = int(g)
                elif g in (20, 21):
                    units = int(g)
                elif g in (17, 18, 19):
                    plane = int(g)
                elif g in (91, 90.1):
                    raise AssertionError(f"relative mode: {raw}")
            elif letter in "XYZ":
                pos["XYZ".index(letter)] = float(value)
                moved = True
            elif letter in "IJK":
                centre[letter] = float(value)
        if moved:
            assert mode in (0, 1, 2, 3), f"motion without G0-G3: {raw}"
            if mode in (2, 3):
                assert plane == 17, f"arc outside G17: {raw}"
                assert "K" not in centre, f"K in G17: {raw}"
                c = (start[0] + centre.get("I", 0.0), start[1] + centre.get("J", 0.0))
                motions.append(Motion(mode, start, pos, c))
            else:
                assert not centre, f"I/J on a straight move: {raw}"
                motions.append(Motion(mode, start, pos))
    return (1.0 if units == 21 else 25.4), motions


def read_gcode(text):
    """(scale to mm, moves): moves a list of (mode, (x, y, z)) in program units after
    each line that moves (the end of an arc for G2/G3)."""
    scale, motions = read_motions(text)
    return scale, [(m.mode, tuple(m.end)) for m in motions]
