"""Seams between flat pieces: boundary edges that are one edge in 3-D.

Neighbouring strips of one surface share their rail vertices exactly (``refine_rails``),
a closed surface's strip meets itself along its first and last ruling, and a split strip
meets its other part along the split ruling. Every boundary edge of every piece is keyed
by its two 3-D end points (rounded to 1e-9 of the model's size, unordered); a key found
twice is a seam edge, and consecutive seam edges of a piece with the same partner piece
form one seam. Both sides of a seam get its label; one side gets the tab.
"""
import numpy as np


class SeamSide:
    """One side of a seam: ``piece`` index, ``vertices`` (indices into the piece's
    points, in outline order), ``seam`` label number, ``tab`` True on the tabbed side."""

    def __init__(self, piece, vertices, seam, tab=False):
        self.piece, self.vertices, self.seam, self.tab = piece, vertices, seam, tab


def _runs(flags):
    """Maximal runs of consecutive True positions in a cyclic boolean array: list of
    index arrays (a run may wrap around the end)."""
    n = len(flags)
    if flags.all():
        return [np.arange(n)]
    start = int(np.argmin(flags))  # a False position: runs cannot wrap past it
    order = (np.arange(n) + start) % n
    runs, current = [], []
    for i in order:
        if flags[i]:
            current.append(i)
        elif current:
            runs.append(np.array(current)), current.clear()
    if current:
        runs.append(np.array(current))
    return runs


def _contiguous(run, partner_edges, same_piece):
    """Split a run of edges where the partner edges stop being consecutive (a seam is
    one chain on both sides) or, on a piece meeting itself, where the run reaches an
    edge that is the partner of one already in it (the two sides of a closing seam)."""
    parts, current, mine = [], [run[0]], {int(partner_edges[0])}
    for prev, edge, partner in zip(partner_edges[:-1], run[1:], partner_edges[1:]):
        if abs(int(partner) - int(prev)) != 1 or (same_piece and int(edge) in mine):
            parts.append(np.array(current))
            current, mine = [], set()
        current.append(edge)
        mine.add(int(partner))
    parts.append(np.array(current))
    return parts


def find_seams(pieces, size):
    """Seam sides of ``pieces`` (FlatPiece list); ``size`` is the model's extent (for the
    rounding of the keys). Returns a list of SeamSide, two per seam, tab on the piece that
    comes later in assembly order (the one glued on)."""
    quantum = 1e-9 * max(size, 1e-300)
    edge_keys, owners = [], []
    for p, piece in enumerate(pieces):
        loop = piece.outline
        q = np.round(piece.points3d[loop] / quantum).astype(np.int64)
        a, b = q, np.roll(q, -1, axis=0)
        keys = [tuple(sorted((tuple(x), tuple(y)))) for x, y in zip(a, b)]
        edge_keys.append(keys)
        owners.append(p)
    count = {}
    for keys in edge_keys:
        for key in keys:
            count[key] = count.get(key, 0) + 1
    where = {}
    for p, keys in enumerate(edge_keys):
        for i, key in enumerate(keys):
            if count[key] == 2:
                where.setdefault(key, []).append((p, i))
    sides, seam_of_run = [], {}
    for p, keys in enumerate(edge_keys):
        partner = [next(((q, j) for q, j in where[k] if (q, j) != (p, i)), None)
                   if count[k] == 2 else None for i, k in enumerate(keys)]
        piece_of = np.array([-1 if x is None else x[0] for x in partner])
        for q in np.unique(piece_of[piece_of >= 0]):
            for run in _runs(piece_of == q):
                for part in _contiguous(run, [partner[i][1] for i in run], p == q):
                    loop = pieces[p].outline
                    vertices = np.concatenate([loop[part], loop[(part[-1:] + 1) % len(loop)]])
                    ident = min(keys[i] for i in part)
                    seam = seam_of_run.setdefault(ident, len(seam_of_run) + 1)
                    sides.append(SeamSide(p, vertices, seam))
    by_seam = {}
    for side in sides:
        by_seam.setdefault(side.seam, []).append(side)
    for group in by_seam.values():
        group.sort(key=lambda side: side.piece)
        group[-1].tab = True
    return sides
