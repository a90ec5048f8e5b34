"""Level sets of scalar surfaces (Alg. 2.1, section 2.2.1) and plane sections (eq. 2.15).

The level set is the boundary of the open set {f > level}, computed on the numerator of
f - level (positive weights). Values at the level count as below it: that reading is the
level set of f - level - epsilon for an infinitesimal epsilon, which is generic, so the
topology is always well defined (a contour through a grid vertex or tangent to a cell edge
needs no special case). Coefficients within the rounding noise of the level (a few ulps
of max |f|) are set to it first, so "at the level up to rounding" reads the same
everywhere.

1. Subdivision (batched over all active patches): a patch is dropped when its coefficients
   are all > 0 or all <= 0; it is a *graph cell* when the coefficients of f_u (or f_v) are
   all >= 0 (or all <= 0) and not all zero: the Bernstein basis is positive inside the
   cell, so f is strictly monotone along every v- (u-) isoline there, each isoline meets
   the level once at most and the contour in the cell is a set of arcs u = g(v)
   (v = g(u)). A patch whose coefficients are all at the level is a *singular cell* (it
   sits at a critical point on the level: saddle, cusp, isolated point), as is one left
   when the depth or cell budget runs out (``Contours.depth_limited``). Pieces identically
   at the level (Fig. 4.3) are flat regions and take no part in the rest.
2. Crossings on cell edges: every edge between two cells is cut into *segments*, each the
   whole edge of the smaller cell (dyadic nesting), and each solved once, from that cell's
   coefficients, with the segment's end values taken from one evaluation per vertex. So the
   crossings that two neighbours see on their common boundary are the same points, and the
   count around every cell is even.
3. Pairing inside each cell: in a graph cell the crossings sorted along the graph's
   parameter pair up consecutively; in other cells they are joined through the cell's
   critical point, opposite ones paired. Arcs in graph cells are traced by solving along
   isolines and refined until the chord deviation is below ``tol``.
4. Across knot lines (Bezier piece boundaries) the function may jump (a biquadratic
   surface's |L| is discontinuous there): each knot line is treated as a thin strip where
   the two sides' values are blended, whose contour runs along the line wherever the two
   sides disagree; where they agree the strip only joins the crossings of both sides.
5. Chaining: crossings are nodes, the connections found in cells, strips and strip ends
   are edges; walking them gives closed loops and open polylines ending on the domain
   boundary.
6. Critical points on the level (Fig. 4.5, 4.7): rounding decides on which side of a
   saddle the contours pass (they miss it by the blur sqrt(noise / |f''|) ~ 1e-7). The
   patches that stayed unresolved down to the noise floor mark them; Newton on the
   gradient of the original piece finds each, and every contour passing within the blur
   is routed through it, so a figure-eight stays one connected set. A critical point that
   no contour reaches is an isolated point of the level set (``Contours.points``).

Shape conventions: patch coefficients ``(N, k0, k1)``, index 0 along u, 1 along v. Cells
carry integer boxes on a 2^depth grid per Bezier piece, so neighbour relations are exact.
"""
import numpy as np

from .bounds import EPS, bernstein, scalar_pieces, subdivide
from .spline import Spline
from .zeros import crossings, polygon_start, solve_bracketed

MAX_DEPTH = 40                 # integer boxes need depth <= 40 (int64 keys)
MAX_CELLS = 1 << 17            # cells kept (leaves + dropped) before the budget is hit
ACTIVE_FLOATS = 1 << 21        # coefficients of the patches subdivided at once (memory cap)
ZERO_ULPS = 16                 # values within ZERO_ULPS (k0 + k1) eps max|f| are the level
NEAR_CRITICAL = 1e4            # unresolved patches below this many `zero`s: near a critical point
MAX_CRITICAL = 64              # more critical points on the level than this: a degenerate input

# cell kinds
NEG, POS, GRAPH_U, GRAPH_V, SINGULAR = 0, 1, 2, 3, 4
# edge codes of a cell: bottom (v = v0), top, left (u = u0), right
BOTTOM, TOP, LEFT, RIGHT = 0, 1, 2, 3
_OPPOSITE = np.array([TOP, BOTTOM, RIGHT, LEFT])


class Contours:
    """Level set of a scalar surface in its (u, v) domain.

    ``polylines``: list of (k, 2) arrays of (u, v) vertices, every vertex on the level set
    to rounding (solved along an isoline of a cell), chords within ``tol`` of the curve;
    closed loops repeat their first vertex. ``closed``: bool per polyline. Open polylines
    end on the domain boundary (or, in degenerate input, at a singular point).
    ``flat_regions``: list of (k, 2) closed polygons (counter-clockwise; holes clockwise)
    of the parts of the domain where the surface equals the level identically.
    ``singular_points``: (m, 2) critical points on the level through which contours pass
    (saddles: several polylines meet there). ``points``: (p, 2) isolated points of the
    level set (an extremum exactly at the level). ``depth_limited``: True when the
    subdivision depth or cell budget was hit (the cells concerned are treated as singular).
    ``cells``: number of cells of the subdivision (leaves and dropped), for diagnostics.
    ``xyz``: for plane sections, the polylines mapped onto the surface (else None)."""

    def __init__(self, polylines, closed, flat_regions, singular_points, points,
                 depth_limited, level, tol, cells):
        self.polylines = polylines
        self.closed = np.asarray(closed, dtype=bool)
        self.flat_regions = flat_regions
        self.singular_points = singular_points
        self.points = points
        self.depth_limited = depth_limited
        self.level = level
        self.tol = tol
        self.cells = cells
        self.xyz = None

    def __len__(self):
        return len(self.polylines)

    def __repr__(self):
        return (f"Contours({len(self.polylines)} polylines ({int(self.closed.sum())} closed), "
                f"{len(self.flat_regions)} flat regions, {len(self.singular_points)} singular"
                f" points{', depth limited' if self.depth_limited else ''})")


# --------------------------------------------------------------------- subdivision
class _Cells:
    """Subdivision result: per cell ``pid`` (flat Bezier piece index), ``lev``, ``iu``,
    ``iv`` (dyadic box), ``kind``; leaves (graph and singular cells) also have ``coefs``
    (rows aligned with ``leaf``, the cell index of each leaf)."""


def _subdivide_cells(pieces, flat, zero, max_depth, max_cells, max_active):
    """Batched quadtree subdivision of the Bezier pieces (module docstring, step 1).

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
        left, right = subdivide(c[split], 1)
        halves = np.concatenate([left, right])
        bottom, top = subdivide(halves, 2)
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
    vals = np.einsum("ni,nij,nj->n", bernstein(k0 - 1, s), pieces[pid[first]],
                     bernstein(k1 - 1, t))
    return vals[group]


# --------------------------------------------------------------------- the driver
def contours(surface, level=0.0, tol=1e-5, max_depth=MAX_DEPTH, max_cells=MAX_CELLS):
    """Level set ``surface(u, v) == level`` of a scalar surface; see ``Contours``.

    ``tol`` is the chord tolerance, absolute in (u, v) units: curved pieces are refined
    until the middle of each chord's arc is within ``tol`` of the chord (every vertex is
    on the level set to rounding whatever ``tol``). Rational surfaces are contoured on the
    numerator (eq. 2.15), weights must be positive. Vector-valued input, NaNs and
    non-positive weights raise ValueError; a level outside the range returns no contours
    after one pass over the coefficients. ``max_depth`` (<= 40) and ``max_cells`` bound
    the subdivision: when either is hit ``Contours.depth_limited`` is set (degenerate
    input, e.g. a surface touching the level along a whole curve)."""
    coefs, (bu, bv) = scalar_pieces(surface, level, 2, "surface")
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    max_depth = int(min(max_depth, MAX_DEPTH))
    S0, S1, k0, k1 = coefs.shape
    pieces = coefs.reshape(S0 * S1, k0, k1).copy()
    # rounding noise of the coefficients and their subdivisions: values this close to
    # the level are the level
    zero = ZERO_ULPS * (k0 + k1) * EPS * float(np.abs(pieces).max())
    pieces[np.abs(pieces) <= zero] = 0.0
    flat = ~pieces.reshape(S0 * S1, -1).any(axis=1)
    geo = _Geometry(bu, bv, S1, max_depth)
    flat_regions = _flat_polygons(flat.reshape(S0, S1), bu, bv)
    empty = np.zeros((0, 2))
    if pieces.max() <= 0 or pieces.min() > 0:
        return Contours([], [], flat_regions, empty, empty, False, float(level), tol, S0 * S1)

    max_active = max(64, ACTIVE_FLOATS // (k0 * k1))
    cells = _subdivide_cells(pieces, flat, zero, max_depth, max_cells, max_active)
    seg = _segments(cells, max_depth)
    nodes = _crossings(cells, seg, pieces, geo, zero)
    graph = _Graph(nodes.uv)
    _pair_cells(cells, seg, nodes, graph, geo, tol)
    _strips(seg, nodes, graph, geo, S0, S1)
    polylines, closed = graph.chain()
    # critical points on the level (saddle, extremum, cusp): rounding decides on which
    # side of them the contours pass, so route the contours that pass close through them
    crit, radius = _critical_on_level(cells, pieces, geo, zero, nodes.touch)
    sing, srad = _merge_points(graph.singular, graph.singular_size, geo)
    crit = np.concatenate([sing.reshape(-1, 2), crit])
    radius = np.concatenate([srad, radius])
    polylines = _route_through(polylines, crit, radius)
    # a loop that collapsed onto a critical point is an isolated point of the level set
    lone = [len(p) < 3 and np.all(p == p[0]) for p in polylines]
    keep = [i for i, x in enumerate(lone) if not x]
    reached = np.zeros(len(crit), bool)
    for p in (polylines[i] for i in keep):
        for k, q in enumerate(crit):
            reached[k] |= bool(np.any(np.all(p == q, axis=1)))
    polylines = [polylines[i] for i in keep]
    closed = closed[keep] if len(closed) else closed
    sing, points = crit[reached], crit[~reached]
    return Contours(polylines, closed, flat_regions, sing, points, cells.limited,
                    float(level), tol, len(cells.pid))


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


# ------------------------------------------------------------------------- pairing
class _Graph:
    """Connections between nodes, each with the (u, v) points strictly between them."""

    def __init__(self, node_uv):
        self.uv = [np.asarray(node_uv, dtype=float).reshape(-1, 2)]
        self.count = len(self.uv[0])
        self.a, self.b, self.geom = [], [], []
        self.singular, self.singular_size = [], []

    def add_nodes(self, uv):
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        first = self.count
        self.uv.append(uv)
        self.count += len(uv)
        return np.arange(first, self.count)

    def connect(self, a, b, geom=None):
        """Connections a[i] - b[i]; geom: list of (m_i, 2) arrays or None."""
        a = np.asarray(a, dtype=np.int64).ravel()
        b = np.asarray(b, dtype=np.int64).ravel()
        self.a.append(a)
        self.b.append(b)
        self.geom.extend(geom if geom is not None else [None] * len(a))

    def chain(self):
        """Walk the connections into polylines: open ones between nodes of degree != 2,
        then the remaining cycles."""
        uv = np.concatenate(self.uv)
        if not self.a:
            return [], np.zeros(0, bool)
        a = np.concatenate(self.a)
        b = np.concatenate(self.b)
        m = len(a)
        ends = np.concatenate([a, b])
        conn = np.concatenate([np.arange(m), np.arange(m)])
        order = np.argsort(ends, kind="stable")
        ends_sorted = ends[order]
        conn_sorted = conn[order]
        start = np.searchsorted(ends_sorted, np.arange(self.count), side="left")
        stop = np.searchsorted(ends_sorted, np.arange(self.count), side="right")
        deg = stop - start
        adj = conn_sorted.tolist()
        start_l, deg_l = start.tolist(), deg.tolist()
        a_l, b_l = a.tolist(), b.tolist()
        used = [False] * m
        polylines, closed = [], []

        def walk(node, c):
            pts = [uv[node][None]]
            first = node
            while True:
                used[c] = True
                forward = a_l[c] == node
                nxt = b_l[c] if forward else a_l[c]
                g = self.geom[c]
                if g is not None and len(g):
                    pts.append(g if forward else g[::-1])
                pts.append(uv[nxt][None])
                node = nxt
                if deg_l[node] != 2 or node == first:
                    break
                s = start_l[node]
                c2 = adj[s] if adj[s] != c else adj[s + 1]
                if used[c2]:
                    break
                c = c2
            return np.concatenate(pts), node == first

        for node in np.flatnonzero(deg != 2).tolist():
            s = start_l[node]
            for c in adj[s:s + deg_l[node]]:
                if not used[c]:
                    pts, _ = walk(node, c)
                    polylines.append(pts)
                    closed.append(False)
        for c in range(m):
            if not used[c]:
                node = a_l[c]
                pts, loop = walk(node, c)
                polylines.append(pts)
                closed.append(loop)
        out, flags = [], []
        for pts, cl in zip(polylines, closed):
            keep = np.r_[True, np.any(pts[1:] != pts[:-1], axis=1)]
            pts = pts[keep]
            if len(pts) < 2 and not cl:
                continue
            if cl and len(pts) < 3:
                continue
            out.append(pts)
            flags.append(cl)
        return out, np.array(flags, dtype=bool)


def _pair_cells(cells, seg, nodes, graph, geo, tol):
    """Pair the crossings on every cell's boundary (graph cells: consecutive along the
    graph parameter, arcs traced; other cells: through the critical point)."""
    cell, node, code = nodes.inc_cell, nodes.inc_node, nodes.inc_code
    kind = cells.kind[cell]
    size = (np.int64(1) << geo.D) >> cells.lev[cell]
    rel_u = (nodes.U[node] - cells.iu[cell] * size) / size
    rel_v = (nodes.V[node] - cells.iv[cell] * size) / size
    # key along the graph parameter (v in GRAPH_U cells, u in GRAPH_V cells); crossings
    # on the parameter's first/last edge sort before/after those on the side edges
    key = np.where(kind == GRAPH_U,
                   np.where(code == BOTTOM, -1.0, np.where(code == TOP, 2.0, rel_v)),
                   np.where(code == LEFT, -1.0, np.where(code == RIGHT, 2.0, rel_u)))
    order = np.lexsort((key, cell))
    cell, node = cell[order], node[order]
    if cell.size:
        starts = np.flatnonzero(np.r_[True, cell[1:] != cell[:-1]])
    else:
        starts = np.zeros(0, int)
    counts = np.diff(np.r_[starts, len(cell)])
    gcell = cell[starts]
    gkind = cells.kind[gcell]
    simple = ((gkind == GRAPH_U) | (gkind == GRAPH_V)) & (counts % 2 == 0)
    rank = np.arange(len(cell)) - np.repeat(starts, counts)
    pa = np.flatnonzero(np.repeat(simple, counts) & (rank % 2 == 0))
    _trace_arcs(cells, nodes, graph, geo, cell[pa], node[pa], node[pa + 1], tol)
    star = np.flatnonzero(~simple)
    _stars(cells, nodes, graph, geo, gcell[star], node, starts[star], counts[star])


def _stars(cells, nodes, graph, geo, cid, node, starts, counts):
    """Join the crossings of each listed cell through its critical point: sorted by angle,
    crossing i is paired with crossing i + n/2 (the branches of a saddle), an odd one out
    ends at the point."""
    if len(cid) == 0:
        return
    centre, _, _ = _critical_points(cells, geo, cid)
    singular = cells.kind[cid] == SINGULAR
    graph.singular.extend(centre[singular].tolist())
    size = (np.int64(1) << geo.D) >> cells.lev[cid[singular]]
    graph.singular_size.extend((size / float(np.int64(1) << geo.D)).tolist())
    for s, n, c in zip(starts.tolist(), counts.tolist(), centre):
        ids = node[s:s + n]
        d = nodes.uv[ids] - c
        ids = ids[np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")]
        half = n // 2
        if half:
            graph.connect(ids[:half], ids[half:2 * half], [c[None]] * half)
        if n % 2:
            graph.connect(ids[-1:], graph.add_nodes(c))


def _critical_points(cells, geo, cid):
    """Newton on the gradient inside each cell, from its middle; the middle when Newton
    leaves the cell. Returns (uv (n, 2), f there, rounding bound of f)."""
    leaf = cells.leaf_of[cid]
    n = len(cid)
    st = np.full((n, 2), 0.5)
    vals = np.zeros(n)
    noise = np.zeros(n)
    has = leaf >= 0
    if has.any():
        c = cells.coefs[leaf[has]]
        k0, k1 = c.shape[1:]
        x = np.full((len(c), 2), 0.5)
        cu = np.diff(c, axis=1) * (k0 - 1)
        cv = np.diff(c, axis=2) * (k1 - 1)
        cuu = np.diff(cu, axis=1) * (k0 - 2) if k0 > 2 else np.zeros((len(c), 1, k1))
        cvv = np.diff(cv, axis=2) * (k1 - 2) if k1 > 2 else np.zeros((len(c), k0, 1))
        cuv = np.diff(cu, axis=2) * (k1 - 1) if k1 > 1 else np.zeros((len(c), max(k0 - 1, 1), 1))

        def ev(coef, s, t):
            return np.einsum("ni,nij,nj->n", bernstein(coef.shape[1] - 1, s), coef,
                             bernstein(coef.shape[2] - 1, t))

        for _ in range(8):
            s, t = x[:, 0], x[:, 1]
            gu, gv = ev(cu, s, t), ev(cv, s, t)
            huu, hvv, huv = ev(cuu, s, t), ev(cvv, s, t), ev(cuv, s, t)
            det = huu * hvv - huv * huv
            with np.errstate(all="ignore"):
                ds = (hvv * gu - huv * gv) / det
                dt = (huu * gv - huv * gu) / det
            step = np.stack([ds, dt], axis=1)
            step = np.where(np.isfinite(step), step, 0.0)
            x = x - step
        inside = np.all((x >= 0) & (x <= 1), axis=1)
        x[~inside] = 0.5
        st[has] = x
        basis_s, basis_t = bernstein(k0 - 1, x[:, 0]), bernstein(k1 - 1, x[:, 1])
        vals[has] = np.einsum("ni,nij,nj->n", basis_s, c, basis_t)
        noise[has] = 8 * (k0 + k1) * EPS * np.abs(c).reshape(len(c), -1).max(axis=1)
    size = (np.int64(1) << geo.D) >> cells.lev[cid]
    U = cells.iu[cid] * size + st[:, 0] * size
    V = cells.iv[cid] * size + st[:, 1] * size
    return geo.uv(cells.pid[cid], U, V), vals, noise


def _trace_arcs(cells, nodes, graph, geo, cid, na, nb, tol):
    """Arcs of graph cells between crossings na[i] and nb[i] (sorted along the graph
    parameter), refined by solving along isolines until the chord deviation <= tol.

    GRAPH_V cells are handled as GRAPH_U cells with u and v swapped, so that every arc is
    x = g(y) in its cell: each new vertex solves f(x, y_mid) = 0 on the y_mid isoline."""
    m = len(cid)
    if m == 0:
        return
    size = (np.int64(1) << geo.D) >> cells.lev[cid]
    lo = geo.uv(cells.pid[cid], cells.iu[cid] * size, cells.iv[cid] * size)
    hi = geo.uv(cells.pid[cid], (cells.iu[cid] + 1) * size, (cells.iv[cid] + 1) * size)
    A, B = nodes.uv[na], nodes.uv[nb]
    geoms = [None] * m
    for swap in (False, True):
        sel = np.flatnonzero((cells.kind[cid] == GRAPH_V) == swap)
        if sel.size == 0:
            continue
        coefs = cells.coefs[cells.leaf_of[cid[sel]]]
        flip = slice(None, None, -1) if swap else slice(None)
        if swap:
            coefs = np.ascontiguousarray(np.swapaxes(coefs, 1, 2))
        part = _trace_group(coefs, lo[sel][:, flip], hi[sel][:, flip],
                            A[sel][:, flip], B[sel][:, flip], tol)
        for i, g in zip(sel.tolist(), part):
            if g is not None:
                geoms[i] = g[:, flip]
    graph.connect(na, nb, geoms)


def _trace_group(coefs, lo, hi, A, B, tol):
    """Vertices strictly inside each arc x = g(y) from A to B (A below B in y), as a list
    of (k, 2) arrays or None."""
    m = len(coefs)
    arc = np.arange(m)
    P, Q = A, B
    pts_arc, pts_xy = [], []
    # the first round always splits chords longer than a few tol (a midpoint test alone
    # can be fooled by an S-shaped arc)
    force = np.hypot(*(B - A).T) > 4 * tol
    for rnd in range(48):
        if len(arc) == 0:
            break
        M = _arc_midpoints(coefs, arc, lo, hi, P, Q)
        d = Q - P
        length = np.hypot(d[:, 0], d[:, 1])
        w = M - P
        cross = np.abs(d[:, 0] * w[:, 1] - d[:, 1] * w[:, 0])
        split = cross > tol * length
        if rnd == 0:
            split |= force
        split &= length > 1e-3 * tol
        arc, P, Q, M = arc[split], P[split], Q[split], M[split]
        pts_arc.append(arc)
        pts_xy.append(M)
        arc = np.concatenate([arc, arc])
        P, Q = np.concatenate([P, M]), np.concatenate([M, Q])
    geoms = [None] * m
    ids = np.concatenate(pts_arc) if pts_arc else np.zeros(0, int)
    if ids.size:
        xy = np.concatenate(pts_xy)
        order = np.lexsort((xy[:, 1], ids))  # along y, the graph parameter
        ids, xy = ids[order], xy[order]
        cuts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        for s, e in zip(cuts.tolist(), np.r_[cuts[1:], len(ids)].tolist()):
            geoms[ids[s]] = xy[s:e]
    return geoms


def _arc_midpoints(coefs, arc, lo, hi, P, Q):
    """Point of the level set on the y-isoline through the middle of chord PQ, in the
    (swapped) graph cell of each arc: solves f(x, y_mid) = 0 for x in the cell."""
    mid = 0.5 * (P + Q)
    a_lo, a_hi = lo[arc], hi[arc]
    ty = np.clip((mid[:, 1] - a_lo[:, 1]) / (a_hi[:, 1] - a_lo[:, 1]), 0.0, 1.0)
    c = coefs[arc]
    rows = (c @ bernstein(c.shape[2] - 1, ty)[:, :, None])[:, :, 0]
    pos0 = rows[:, 0] > 0
    start = polygon_start(rows, pos0)
    ok = np.flatnonzero(pos0 != (rows[:, -1] > 0))
    s = solve_bracketed(rows[ok], np.zeros(ok.size), np.ones(ok.size), pos0[ok], start[ok])
    out = mid.copy()
    out[ok, 0] = a_lo[ok, 0] * (1.0 - s) + a_hi[ok, 0] * s
    return out


# -------------------------------------------------------------------------- strips
def _strips(seg, nodes, graph, geo, S0, S1):
    """Knot lines between Bezier pieces as thin strips (module docstring, step 4)."""
    full = np.int64(1) << geo.D
    s = nodes.seg
    # piece-boundary nodes: (piece, side of the piece, position along the side)
    onb = seg.other[s] < 0
    bnodes = np.flatnonzero(onb)
    code = seg.code[s[bnodes]]
    pid = seg.pid[s[bnodes]]
    pi, pj = np.divmod(pid, S1)
    pos = nodes.pos[bnodes] / float(full)
    # strip id: vertical strips (u = const) between (i-1, j) and (i, j): 'V', i, j
    # horizontal strips (v = const) between (i, j-1) and (i, j): 'H', i, j
    # A side = the lower/left piece, B side = the upper/right piece
    vert = (code == LEFT) | (code == RIGHT)
    si = np.where(code == LEFT, pi, np.where(code == RIGHT, pi + 1, pi))
    sj = np.where(code == BOTTOM, pj, np.where(code == TOP, pj + 1, pj))
    inner = np.where(vert, (si > 0) & (si < S0), (sj > 0) & (sj < S1))
    bnodes, vert, si, sj, pos = bnodes[inner], vert[inner], si[inner], sj[inner], pos[inner]
    # vertex values at piece corners: from the segments that end there
    corner = _piece_corner_values(seg, full, S0, S1)
    # strip ends: a crossing where the two sides' corner values disagree
    end_nodes = {}
    strips = []  # (kind, i, j)
    for i in range(1, S0):
        for j in range(S1):
            strips.append((1, i, j))
    for i in range(S0):
        for j in range(1, S1):
            strips.append((0, i, j))
    end_uv, end_key = [], []
    for vt, i, j in strips:
        if vt:  # u = bu[i], v from bv[j] to bv[j+1]; A = piece (i-1, j), B = (i, j)
            a_lo, a_hi = corner[(i - 1, j)][1, 0], corner[(i - 1, j)][1, 1]
            b_lo, b_hi = corner[(i, j)][0, 0], corner[(i, j)][0, 1]
            p_lo, p_hi = (geo.bu[i], geo.bv[j]), (geo.bu[i], geo.bv[j + 1])
        else:   # v = bv[j], u from bu[i] to bu[i+1]; A = (i, j-1), B = (i, j)
            a_lo, a_hi = corner[(i, j - 1)][0, 1], corner[(i, j - 1)][1, 1]
            b_lo, b_hi = corner[(i, j)][0, 0], corner[(i, j)][1, 0]
            p_lo, p_hi = (geo.bu[i], geo.bv[j]), (geo.bu[i + 1], geo.bv[j])
        for end, (va, vb, p) in enumerate(((a_lo, b_lo, p_lo), (a_hi, b_hi, p_hi))):
            if (va > 0) != (vb > 0):
                end_key.append((vt, i, j, end))
                end_uv.append(p)
    ids = graph.add_nodes(np.array(end_uv).reshape(-1, 2))
    for key, nid in zip(end_key, ids.tolist()):
        end_nodes[key] = nid
    # pair along each strip: events sorted along it, the strip's own ends first/last
    sid_all = np.where(vert, si * (S1 + 1) + sj, (S0 + 1) * (S1 + 1) + si * (S1 + 1) + sj)
    order = np.lexsort((pos, sid_all))
    bn, sid = bnodes[order], sid_all[order]
    groups = {}
    if bn.size:
        cuts = np.flatnonzero(np.r_[True, sid[1:] != sid[:-1]])
        for s0, s1 in zip(cuts, np.r_[cuts[1:], bn.size]):
            groups[int(sid[s0])] = bn[s0:s1].tolist()
    pa, pb = [], []
    for vt, i, j in strips:
        key = i * (S1 + 1) + j if vt else (S0 + 1) * (S1 + 1) + i * (S1 + 1) + j
        ev = groups.get(key, [])
        lo_end = end_nodes.get((vt, i, j, 0))
        hi_end = end_nodes.get((vt, i, j, 1))
        seq = ([lo_end] if lo_end is not None else []) + ev + (
            [hi_end] if hi_end is not None else [])
        for a, b in zip(seq[0::2], seq[1::2]):
            pa.append(a)
            pb.append(b)
    graph.connect(pa, pb)
    # corners where four pieces meet: pair the strip ends around the vertex
    ca, cb = [], []
    for i in range(1, S0):
        for j in range(1, S1):
            # pieces counter-clockwise: SW, SE, NE, NW and their values at this vertex
            vals = [corner[(i - 1, j - 1)][1, 1], corner[(i, j - 1)][0, 1],
                    corner[(i, j)][0, 0], corner[(i - 1, j)][1, 0]]
            # strips between consecutive pieces: S (vertical below), E (horizontal
            # right), N (vertical above), W (horizontal left), with their end at the vertex
            ends = [end_nodes.get((1, i, j - 1, 1)), end_nodes.get((0, i, j, 0)),
                    end_nodes.get((1, i, j, 0)), end_nodes.get((0, i - 1, j, 1))]
            present = [e for e in ends if e is not None]
            if len(present) == 2:
                ca.append(present[0])
                cb.append(present[1])
            elif len(present) == 4:
                # cut off the positive pieces: pair the two strips beside each of them
                if vals[0] > 0:   # SW and NE positive: (W, S) and (E, N)
                    ca += [ends[3], ends[1]]
                    cb += [ends[0], ends[2]]
                else:             # SE and NW positive: (S, E) and (N, W)
                    ca += [ends[0], ends[2]]
                    cb += [ends[1], ends[3]]
    graph.connect(ca, cb)


def _piece_corner_values(seg, full, S0, S1):
    """{(i, j): 2x2 array of the piece's values at its corners [u-end, v-end]} from the
    canonical segment end values."""
    out = {}
    pi, pj = np.divmod(seg.pid, S1)
    horiz = seg.orient == 0
    for which, val in ((0, seg.val0), (1, seg.val1)):
        U = np.where(horiz, seg.lo if which == 0 else seg.hi, seg.line)
        V = np.where(horiz, seg.line, seg.lo if which == 0 else seg.hi)
        cu = (U == 0) | (U == full)
        cv = (V == 0) | (V == full)
        sel = np.flatnonzero(cu & cv)
        for k in sel.tolist():
            key = (int(pi[k]), int(pj[k]))
            arr = out.setdefault(key, np.zeros((2, 2)))
            arr[int(U[k] == full), int(V[k] == full)] = val[k]
    for i in range(S0):
        for j in range(S1):
            out.setdefault((i, j), np.zeros((2, 2)))
    return out


# ---------------------------------------------------------------------- flat parts
def _flat_polygons(mask, bu, bv):
    """Boundary loops of the union of flat pieces (grid cells of the piece grid), as
    closed (u, v) polygons: outer loops counter-clockwise, holes clockwise."""
    if not mask.any():
        return []
    edges = {}
    S0, S1 = mask.shape
    for i, j in zip(*np.nonzero(mask)):
        # counter-clockwise directed edges of cell (i, j) on the vertex grid
        for a, b in (((i, j), (i + 1, j)), ((i + 1, j), (i + 1, j + 1)),
                     ((i + 1, j + 1), (i, j + 1)), ((i, j + 1), (i, j))):
            if (b, a) in edges:
                del edges[(b, a)]
            else:
                edges[(a, b)] = True
    nxt = {}
    for a, b in edges:
        nxt.setdefault(a, []).append(b)
    loops = []
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        cur = start
        while True:
            outs = nxt[cur]
            b = outs.pop()
            if not outs:
                del nxt[cur]
            cur = b
            if cur == start:
                break
            loop.append(cur)
        pts = np.array([(bu[i], bv[j]) for i, j in loop + [start]], dtype=float)
        # drop collinear vertices
        d1 = pts[1:-1] - pts[:-2]
        d2 = pts[2:] - pts[1:-1]
        straight = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) == 0
        keep = np.r_[True, ~straight, True]
        loops.append(pts[keep])
    return loops


def _critical_on_level(cells, pieces, geo, zero, touch=None):
    """Critical points of f at the level, near the patches recorded during subdivision
    (unresolved with values near the rounding floor): grouped, then Newton on the gradient
    of the original Bezier piece from each group's middle; kept when |f| is at the
    rounding floor there. Returns points (m, 2) and their radius of influence: several
    times the distance over which rounding blurs the level (sqrt(zero / |lambda|), lambda
    the smaller Hessian eigenvalue), at least a few of the patches' size."""
    pts, rad = _touching_critical(pieces, geo, zero, touch)
    pid, lev, iu, iv = cells.near
    if pid.size == 0:
        return _merge_close(pts, rad)
    size = (np.int64(1) << geo.D) >> lev
    lo = geo.uv(pid, iu * size, iv * size)
    hi = geo.uv(pid, (iu + 1) * size, (iv + 1) * size)
    # keep the finest recorded patches around each point: sort by size, then group
    order = np.argsort(size, kind="stable")
    pts, rad = list(pts), list(rad)
    taken = np.zeros(pid.size, bool)
    solves = 0
    for i in order.tolist():
        if taken[i]:
            continue
        solves += 1
        if solves > MAX_CRITICAL:  # the level along a curve, not at points: give up
            return np.zeros((0, 2)), np.zeros(0)
        mid = 0.5 * (lo[i] + hi[i])
        x, value, lam = _piece_critical(pieces, int(pid[i]), mid, geo)
        diag = float(np.hypot(*(hi[i] - lo[i])))
        # every recorded patch containing or touching the point belongs to it
        inside = np.all((lo <= x + diag) & (hi >= x - diag), axis=1)
        taken |= inside
        if abs(value) > 64 * zero or not np.all(np.isfinite(x)):
            continue
        blur = np.sqrt(zero / lam) if lam > 0 else diag
        pts.append(x)
        rad.append(max(16.0 * blur, 4.0 * diag))
    if not pts:
        return np.zeros((0, 2)), np.zeros(0)
    return _merge_close(np.array(pts), np.array(rad))


def _touching_critical(pieces, geo, zero, touch, max_count=4 * MAX_CRITICAL):
    """Critical points on the level found from where cell edges touch it: Newton on the
    gradient of the piece from each candidate; kept when f is at the rounding floor there
    and the Hessian is clearly nondegenerate (a contact of the level along a curve, as at
    the edge of a flat region, has a zero eigenvalue and is no point)."""
    if touch is None or len(touch[0]) == 0 or len(touch[0]) > max_count:
        return np.zeros((0, 2)), np.zeros(0)
    pts, rad = [], []
    for pid, uv in zip(touch[0].tolist(), touch[1]):
        i, j = divmod(pid, geo.S1)
        h = max(geo.bu[i + 1] - geo.bu[i], geo.bv[j + 1] - geo.bv[j])
        x, value, lam = _piece_critical(pieces, pid, uv, geo)
        if abs(value) > 64 * zero or lam * h * h <= 1e4 * zero:
            continue
        if any(np.hypot(*(x - q)) <= 1e-12 * h for q in pts):
            continue
        pts.append(x)
        rad.append(16.0 * np.sqrt(zero / lam))
    return np.array(pts).reshape(-1, 2), np.array(rad)


def _merge_close(pts, rad, rel=1e-3):
    """Points closer than ``rel`` times their radius are one point (the larger radius)."""
    keep_p, keep_r = [], []
    for p, r in zip(pts, rad):
        if keep_p:
            d = np.hypot(*(np.array(keep_p) - p).T)
            close = np.flatnonzero(d <= rel * np.maximum(r, np.array(keep_r)))
            if close.size:
                keep_r[close[0]] = max(r, keep_r[close[0]])
                continue
        keep_p.append(p)
        keep_r.append(r)
    return np.array(keep_p).reshape(-1, 2), np.array(keep_r)


def _piece_critical(pieces, pid, uv, geo):
    """Critical point of Bezier piece ``pid`` near ``uv`` (Newton on the gradient)."""
    i, j = divmod(pid, geo.S1)
    u0, u1, v0, v1 = geo.bu[i], geo.bu[i + 1], geo.bv[j], geo.bv[j + 1]
    x = np.array([(uv[0] - u0) / (u1 - u0), (uv[1] - v0) / (v1 - v0)])
    c = pieces[pid]
    k0, k1 = c.shape
    if k0 < 3 or k1 < 3:
        return np.asarray(uv, dtype=float), float(
            bernstein(k0 - 1, x[0]) @ c @ bernstein(k1 - 1, x[1])), 0.0
    cu = (k0 - 1) * np.diff(c, axis=0)
    cv = (k1 - 1) * np.diff(c, axis=1)
    cuu, cuv = (k0 - 2) * np.diff(cu, axis=0), (k1 - 1) * np.diff(cu, axis=1)
    cvv = (k1 - 2) * np.diff(cv, axis=1)

    def ev(coef):
        return bernstein(coef.shape[0] - 1, x[0]) @ coef @ bernstein(coef.shape[1] - 1, x[1])

    start = x.copy()
    for _ in range(20):
        g = np.array([ev(cu), ev(cv)])
        h = np.array([[ev(cuu), ev(cuv)], [ev(cuv), ev(cvv)]])
        try:
            step = np.linalg.solve(h, g)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        x = x - step
        if np.abs(step).max() < 1e-16:
            break
    if np.abs(x - start).max() > 0.01 or not np.all(np.isfinite(x)):
        x = start  # Newton wandered off: keep the starting point
    value = float(ev(c))
    # not a critical point unless the gradient vanishes to rounding (in local units)
    grad = max(abs(float(ev(cu))), abs(float(ev(cv))))
    if grad > 64 * (k0 + k1) * EPS * float(np.abs(c).max()):
        value = np.inf
    h = np.array([[ev(cuu), ev(cuv)], [ev(cuv), ev(cvv)]])
    # the Hessian in (u, v) units
    scale = np.array([1.0 / (u1 - u0), 1.0 / (v1 - v0)])
    lam = float(np.abs(np.linalg.eigvalsh(h * np.outer(scale, scale))).min())
    return np.array([u0 + (u1 - u0) * x[0], v0 + (v1 - v0) * x[1]]), value, lam


def _merge_points(points, sizes, geo):
    """Singular cells' points (budget-limited cells joined through their middle), merged
    when closer than a few cell sizes; returns the points and their radius (twice the
    cell diagonal). More than MAX_CRITICAL of them is a degenerate input (the level along
    a curve): none are returned then, so nothing is routed."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0 or len(pts) > MAX_CRITICAL:
        return np.zeros((0, 2)), np.zeros(0)
    span = max(geo.bu[-1] - geo.bu[0], geo.bv[-1] - geo.bv[0])
    rad = 4.0 * np.asarray(sizes, dtype=float) * span
    return _merge_close(pts, rad, rel=1.0)


def _route_through(polylines, points, radius):
    """Make every polyline that passes within ``radius`` of a critical point go through
    it: each pass (run of vertices within the radius, where rounding blurs the level)
    is replaced by the point."""
    if len(points) == 0:
        return polylines
    out = []
    for p in polylines:
        closed = len(p) > 3 and np.array_equal(p[0], p[-1])
        body = p[:-1].copy() if closed else p.copy()
        n = len(body)
        for q, r in zip(points, radius):
            d = np.hypot(body[:, 0] - q[0], body[:, 1] - q[1])
            close = d <= r
            if not close.any():
                continue
            shift = 0
            if closed and close[0] and not close.all():
                shift = int(np.argmin(close))  # first vertex outside: runs do not wrap
            cl = np.roll(close, -shift)
            edges = np.flatnonzero(np.diff(np.r_[0, cl.astype(int), 0]))
            keep = np.ones(n, bool)
            for a, b in zip(edges[0::2], edges[1::2]):
                run = (np.arange(a, b) + shift) % n
                body[run] = q          # the pass goes straight through the point
                keep[run[1:]] = False  # (its other vertices are within the blur)
            body, n = body[keep], int(keep.sum())
        p = np.concatenate([body, body[:1]]) if closed else body
        keep = np.r_[True, np.any(p[1:] != p[:-1], axis=1)]
        out.append(p[keep])
    return out


# -------------------------------------------------------------------- plane sections
def plane_contours(surface, plane, tol=1e-5, **kwargs):
    """Intersection of a surface (dim 3, rational allowed) with the plane
    A x + B y + C z + D = 0, ``plane = (A, B, C, D)``, via eq. 2.15: the scalar
    A X + B Y + C Z + D W is linear in the homogeneous coefficients (W = weight, 1 when
    polynomial), so it is built directly on the surface's knots and contoured at 0.
    Returns ``Contours`` with ``xyz``: the polylines mapped onto the surface."""
    if not isinstance(surface, Spline):
        raise TypeError(f"surface must be a core.Spline, got {type(surface).__name__}")
    if surface.nvar != 2 or surface.dim != 3:
        raise ValueError(f"plane_contours needs a surface in 3-D (nvar 2, dim 3), got "
                         f"nvar {surface.nvar}, dim {surface.dim}")
    plane = np.asarray(plane, dtype=float).ravel()
    if plane.size != 4 or not np.all(np.isfinite(plane)):
        raise ValueError(f"plane must be four finite numbers (A, B, C, D), got {plane}")
    if not np.any(plane[:3]):
        raise ValueError("plane normal (A, B, C) is zero")
    hom = surface.coefs
    if surface.rational:
        if np.any(hom[..., -1] <= 0):
            raise ValueError("surface: weights must be positive")
        scalar = hom[..., :3] @ plane[:3] + plane[3] * hom[..., 3]
    else:
        scalar = hom @ plane[:3] + plane[3]
    result = contours(Spline(surface.knots, scalar[..., None]), 0.0, tol, **kwargs)
    result.xyz = [surface(p[:, 0], p[:, 1]) for p in result.polylines]
    return result
