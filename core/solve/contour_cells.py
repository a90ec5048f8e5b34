"""Cells and edge crossings of the level-set computation (Alg. 2.1, section 2.2.1): steps
1 and 2 of ``core.solve.contours``.

1. Subdivision: the Bezier pieces of the numerator of f - level are split, batched, into
   dropped cells (one sign), graph cells (f_u or f_v of one sign: the contour is a set of
   arcs u = g(v) or v = g(u)) and singular cells (at the level up to rounding, or left
   when the depth or cell budget runs out).
2. Crossings on cell edges: every edge between two cells is cut into segments, each the
   whole edge of the smaller cell, solved once from that cell's coefficients with end
   values from one evaluation per vertex, so neighbours see the same crossings.

Shape conventions: patch coefficients ``(N, k0, k1)``, index 0 along u, 1 along v. Cells
carry integer boxes on a 2^depth grid per Bezier piece, so neighbour relations are exact.
"""
import numpy as np

from .. import budget
from ..spline.bezier import bernstein, split_half
from .roots import crossings

NEAR_CRITICAL = 1e4            # unresolved patches below this many `zero`s: near a critical point

# cell kinds
NEG, POS, GRAPH_U, GRAPH_V, SINGULAR = 0, 1, 2, 3, 4
# edge codes of a cell: bottom (v = v0), top, left (u = u0), right
BOTTOM, TOP, LEFT, RIGHT = 0, 1, 2, 3
_OPPOSITE = np.array([TOP, BOTTOM, RIGHT, LEFT])


# --------------------------------------------------------------------- subdivision
class _Cells:
    """Subdivision result: per cell ``pid`` (flat Bezier piece index), ``lev``, ``iu``,
    ``iv`` (dyadic box), ``kind``; leaves (graph and singular cells) also have ``coefs``
    (rows aligned with ``leaf``, the cell index of each leaf)."""


def _subdivide_cells(pieces, flat, zero, max_depth, max_cells, max_active):
    """Batched quadtree subdivision of the Bezier pieces (``core.solve.contours``, step 1).

    Coefficients within ``zero`` of the level are set to it (rounding noise), so a value
    that is the level up to rounding reads as at the level everywhere. A patch is a graph
    cell when f_u's coefficients are all >= 0 (or all <= 0) and not all zero: by positivity
    of the Bernstein basis f_u > 0 in the open cell, so each isoline changes sign once."""
    n, k0, k1 = pieces.shape
    c = pieces
    pid = np.arange(n)
    lev = np.zeros(n, np.int64)
    iu = np.zeros(n, np.int64)
    iv = np.zeros(n, np.int64)
    out = []  # (pid, lev, iu, iv, kind, coefs of leaves, leaf mask)
    near = []
    limited = False
    total = 0
    for depth in range(max_depth + 1):
        budget.tick("the contour subdivision")
        m = len(c)
        flatc = c.reshape(m, -1)
        cmax, cmin = flatc.max(axis=1), flatc.min(axis=1)
        kind = np.full(m, -1)
        kind[cmax <= 0] = NEG
        kind[cmin > 0] = POS
        if depth == 0:
            kind[flat] = NEG
        else:
            kind[(cmax == 0) & (cmin == 0)] = SINGULAR  # at the level up to rounding
        rest = kind < 0
        nrest = int(rest.sum())
        cr = c[rest]
        gu = np.zeros(nrest, bool)
        gv = np.zeros(nrest, bool)
        if nrest and k0 > 1:
            du = (cr[:, 1:] - cr[:, :-1]).reshape(nrest, -1)
            lo, hi = du.min(axis=1), du.max(axis=1)
            gu = ((lo >= 0) & (hi > 0)) | ((hi <= 0) & (lo < 0))
        if nrest and k1 > 1:
            dv = (cr[:, :, 1:] - cr[:, :, :-1]).reshape(nrest, -1)
            lo, hi = dv.min(axis=1), dv.max(axis=1)
            gv = ((lo >= 0) & (hi > 0)) | ((hi <= 0) & (lo < 0))
        kind[rest] = np.where(gu, GRAPH_U, np.where(gv, GRAPH_V, -1))
        split = kind < 0
        nsplit = int(split.sum())
        total += m - nsplit
        if nsplit and (depth == max_depth or nsplit > max_active
                       or total + 4 * nsplit > max_cells):
            kind[split] = SINGULAR
            split[:] = False
            nsplit = 0
            limited = True
        leaf = kind >= GRAPH_U
        out.append((pid[~split], lev[~split], iu[~split], iv[~split], kind[~split],
                    c[leaf], leaf[~split]))
        # unresolved patches whose values are near the rounding floor, and patches at
        # the level up to rounding: they surround a critical point on the level
        close = np.flatnonzero((split & (np.maximum(-cmin, cmax) <= NEAR_CRITICAL * zero))
                               | (kind == SINGULAR))
        if close.size and sum(len(x[0]) for x in near) < 4096:
            near.append((pid[close], lev[close], iu[close], iv[close]))
        if nsplit == 0:
            break
        left, right = split_half(c[split], 0)
        halves = np.concatenate([left, right])
        budget.tick("the contour subdivision")  # a level halves up to max_active cells twice
        bottom, top = split_half(halves, 1)
        c = np.concatenate([bottom, top])
        c[np.abs(c) <= zero] = 0.0
        # children order: (u-half, v-half) = (0,0), (1,0), (0,1), (1,1)
        ps, ls, us, vs = pid[split], lev[split] + 1, 2 * iu[split], 2 * iv[split]
        pid = np.tile(ps, 4)
        lev = np.tile(ls, 4)
        iu = np.concatenate([us, us + 1, us, us + 1])
        iv = np.concatenate([vs, vs, vs + 1, vs + 1])
    cells = _Cells()
    cells.pid, cells.lev, cells.iu, cells.iv, cells.kind, coefs, leafmask = (
        np.concatenate(x) for x in zip(*out))
    cells.coefs = coefs.reshape(-1, k0, k1)
    cells.leaf = np.flatnonzero(leafmask)
    cells.leaf_of = np.full(len(cells.pid), -1)
    cells.leaf_of[cells.leaf] = np.arange(len(cells.leaf))
    cells.limited = limited
    if near:
        cells.near = tuple(np.concatenate(x) for x in zip(*near))
    else:
        cells.near = tuple(np.zeros(0, np.int64) for _ in range(4))
    return cells


# ------------------------------------------------------------------------ segments
class _Segments:
    """Elementary edge segments: ``orient`` (0: along u at v = line, 1: along v at
    u = line), ``pid``, ``line``, ``lo``, ``hi`` (integer coordinates on the piece's
    2^D grid), ``owner`` (the cell whose whole edge it is), ``code`` (which edge of the
    owner), ``other`` (the cell across, -1 on a piece boundary)."""


def _segments(cells, D):
    full = np.int64(1) << D
    size = full >> cells.lev
    u0, v0 = cells.iu * size, cells.iv * size
    u1, v1 = u0 + size, v0 + size
    ncell = len(size)
    idx = np.arange(ncell)
    parts = []
    for orient, (line_lo, line_hi, lo, hi) in enumerate([(v0, v1, u0, u1), (u0, u1, v0, v1)]):
        code_lo, code_hi = (BOTTOM, TOP) if orient == 0 else (LEFT, RIGHT)
        # the cell's low edge has the cell on side 1, its high edge on side 0
        line = np.concatenate([line_lo, line_hi])
        a = np.concatenate([lo, lo])
        b = np.concatenate([hi, hi])
        cell = np.concatenate([idx, idx])
        code = np.concatenate([np.full(ncell, code_lo), np.full(ncell, code_hi)])
        side = np.concatenate([np.ones(ncell, int), np.zeros(ncell, int)])
        pid = cells.pid[cell]
        boundary = (line == 0) | (line == full)
        sel = np.flatnonzero(boundary)
        parts.append((np.full(sel.size, orient), pid[sel], line[sel], a[sel], b[sel],
                      cell[sel], code[sel], np.full(sel.size, -1)))
        inner = np.flatnonzero(~boundary)
        if inner.size == 0:
            continue
        g = pid[inner] * (full + 1) + line[inner]
        _, rank = np.unique(g, return_inverse=True)
        rank = rank.astype(np.int64)
        key = rank * (full + 1) + a[inner]
        s0 = side[inner] == 0
        for mine, theirs, strict in ((~s0, s0, True), (s0, ~s0, False)):
            mi, ti = inner[mine], inner[theirs]
            order = np.argsort(key[theirs])
            tkey = key[theirs][order]
            j = np.searchsorted(tkey, key[mine], side="right") - 1
            jj = order[np.maximum(j, 0)]
            t_idx = ti[jj]
            ok = (j >= 0) & (rank[theirs][jj] == rank[mine]) & (b[t_idx] >= b[mi])
            if strict:  # equal edges are emitted once, from side 0
                ok &= ~((a[t_idx] == a[mi]) & (b[t_idx] == b[mi]))
            sel, other = mi[ok], cell[t_idx[ok]]
            parts.append((np.full(sel.size, orient), pid[sel], line[sel], a[sel], b[sel],
                          cell[sel], code[sel], other))
    seg = _Segments()
    (seg.orient, seg.pid, seg.line, seg.lo, seg.hi, seg.owner, seg.code,
     seg.other) = (np.concatenate(x) for x in zip(*parts))
    return seg


def _vertex_values(pieces, pid, uu, vv, D):
    """One evaluation per distinct vertex (pid, U, V) of the piece's Bezier patch."""
    order = np.lexsort((vv, uu, pid))
    p, u, v = pid[order], uu[order], vv[order]
    new = np.r_[True, (p[1:] != p[:-1]) | (u[1:] != u[:-1]) | (v[1:] != v[:-1])]
    first = order[new]
    group = np.empty(len(order), np.int64)
    group[order] = np.cumsum(new) - 1
    scale = float(np.int64(1) << D)
    s = uu[first] / scale
    t = vv[first] / scale
    k0, k1 = pieces.shape[1:]
    vals = np.einsum("ni,nij,nj->n", bernstein(k0, s), pieces[pid[first]],
                     bernstein(k1, t))
    return vals[group]


class _Geometry:
    """Maps integer piece coordinates to (u, v)."""

    def __init__(self, bu, bv, S1, D):
        self.bu = np.asarray(bu, dtype=float)
        self.bv = np.asarray(bv, dtype=float)
        self.S1 = S1
        self.D = D
        self.scale = float(np.int64(1) << D)

    def uv(self, pid, U, V):
        """(u, v) of piece-local coordinates U, V (floats, in grid units)."""
        i, j = np.divmod(pid, self.S1)
        x = np.asarray(U, dtype=float) / self.scale
        y = np.asarray(V, dtype=float) / self.scale
        u = self.bu[i] * (1.0 - x) + self.bu[i + 1] * x
        v = self.bv[j] * (1.0 - y) + self.bv[j + 1] * y
        return np.stack([u, v], axis=-1)



# ----------------------------------------------------------------------- crossings
class _Nodes:
    """Crossings: ``seg`` (segment), ``t`` (segment-local), ``uv``; plus the incidence of
    nodes on cells: ``inc_cell``, ``inc_node``, ``inc_code`` (the cell's edge)."""


def _crossings(cells, seg, pieces, geo, zero):
    D = geo.D
    # canonical values at both ends of every segment
    horiz = seg.orient == 0
    eu0 = np.where(horiz, seg.lo, seg.line)
    ev0 = np.where(horiz, seg.line, seg.lo)
    eu1 = np.where(horiz, seg.hi, seg.line)
    ev1 = np.where(horiz, seg.line, seg.hi)
    nseg = len(seg.lo)
    vals = _vertex_values(pieces, np.concatenate([seg.pid, seg.pid]),
                          np.concatenate([eu0, eu1]), np.concatenate([ev0, ev1]), D)
    vals[np.abs(vals) <= zero] = 0.0
    val0, val1 = vals[:nseg], vals[nseg:]
    seg.val0, seg.val1 = val0, val1

    node_seg, node_t = [], []
    touch_seg, touch_t = [], []
    leaf = cells.leaf_of[seg.owner]
    for codes in ((BOTTOM, TOP), (LEFT, RIGHT)):
        sel = np.flatnonzero((leaf >= 0) & np.isin(seg.code, codes))
        if sel.size == 0:
            continue
        c = cells.coefs[leaf[sel]]
        code = seg.code[sel]
        if codes[0] == BOTTOM:
            rows = np.where((code == BOTTOM)[:, None], c[:, :, 0], c[:, :, -1])
        else:
            rows = np.where((code == LEFT)[:, None], c[:, 0, :], c[:, -1, :])
        rows = rows.copy()
        rows[:, 0], rows[:, -1] = val0[sel], val1[sel]
        r, t, tr, tt = crossings(rows, touch=zero)
        node_seg.append(sel[r])
        node_t.append(t)
        touch_seg.append(sel[tr])
        touch_t.append(tt)
    # a dropped cell's edge has its cell's sign; a vertex that reads otherwise (rounding)
    # is a crossing at that end
    dropped = np.flatnonzero(leaf < 0)
    cell_pos = cells.kind[seg.owner[dropped]] == POS
    for end, val in ((0.0, val0), (1.0, val1)):
        odd = dropped[(val[dropped] > 0) != cell_pos]
        node_seg.append(odd)
        node_t.append(np.full(odd.size, end))
    nodes = _Nodes()
    nodes.seg = np.concatenate(node_seg).astype(np.int64)
    nodes.t = np.concatenate(node_t)
    s = nodes.seg
    pos = seg.lo[s] + (seg.hi[s] - seg.lo[s]) * nodes.t  # along the segment, grid units
    nodes.pos = pos
    hz = seg.orient[s] == 0
    U = np.where(hz, pos, seg.line[s])
    V = np.where(hz, seg.line[s], pos)
    nodes.uv = geo.uv(seg.pid[s], U, V)
    nodes.U, nodes.V = U, V
    # incidence on cells: the owner sees the node on edge `code`, the other cell on the
    # opposite edge
    n = len(s)
    other = seg.other[s]
    has = other >= 0
    nodes.inc_cell = np.concatenate([seg.owner[s], other[has]])
    nodes.inc_node = np.concatenate([np.arange(n), np.flatnonzero(has)])
    nodes.inc_code = np.concatenate([seg.code[s], _OPPOSITE[seg.code[s][has]]])
    # where an edge touches the level (an extremum of the edge at the level) and vertices
    # at the level: candidates for critical points on the level that no patch around
    # them had to resolve (an extremum exactly on a grid line)
    ts = np.concatenate(touch_seg).astype(np.int64) if touch_seg else np.zeros(0, np.int64)
    tt = np.concatenate(touch_t) if touch_t else np.zeros(0)
    tpos = seg.lo[ts] + (seg.hi[ts] - seg.lo[ts]) * tt
    thz = seg.orient[ts] == 0
    interior = seg.other >= 0
    v0z = np.flatnonzero((val0 == 0) & interior)
    v1z = np.flatnonzero((val1 == 0) & interior)
    cand_pid = np.concatenate([seg.pid[ts], seg.pid[v0z], seg.pid[v1z]])
    cand_U = np.concatenate([np.where(thz, tpos, seg.line[ts]), eu0[v0z], eu1[v1z]])
    cand_V = np.concatenate([np.where(thz, seg.line[ts], tpos), ev0[v0z], ev1[v1z]])
    # one candidate per distinct point
    key = np.unique(np.stack([cand_pid, cand_U, cand_V], axis=1), axis=0)
    cand_pid = key[:, 0].astype(np.int64)
    cand_U, cand_V = key[:, 1].astype(float), key[:, 2].astype(float)
    nodes.touch = (cand_pid, geo.uv(cand_pid, cand_U, cand_V))
    return nodes

