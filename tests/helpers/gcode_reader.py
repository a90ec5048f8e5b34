"""An independent G-code reader for the toolpath tests (not the writer's code): absolute
G0/G1 moves, units from G20/G21, comments and program markers skipped."""
import re


def read_gcode(text):
    """(scale to mm, moves): moves a list of (mode, (x, y, z)) in program units after
    each line that moves."""
    mode, pos, units, moves = None, [0.0, 0.0, 0.0], None, []
    for raw in text.splitlines():
        line = re.sub(r"\(.*?\)", "", raw).strip().upper()
        if not line or line == "%" or line.startswith("O"):
            continue
        codes = re.findall(r"([A-Z])\s*(-?\d+\.?\d*)", line)
        moved = False
        for letter, value in codes:
            if letter == "G":
                g = int(float(value))
                if g in (0, 1):
                    mode = g
                elif g in (20, 21):
                    units = g
                elif g == 91:
                    raise AssertionError("relative mode")
            elif letter in "XYZ":
                pos["XYZ".index(letter)] = float(value)
                moved = True
        if moved:
            assert mode in (0, 1), f"motion without G0/G1: {raw}"
            moves.append((mode, tuple(pos)))
    return (1.0 if units == 21 else 25.4), moves
