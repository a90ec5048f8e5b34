"""Pairing, arc tracing and chaining of the level-set computation (Alg. 2.1, Alg. 2.2,
section 2.2.1): steps 3 and 5 of ``core.solve.contours``.

3. Pairing inside each cell: in a graph cell the crossings sorted along the graph's
   parameter pair up consecutively and the arc between them is traced by solving along
   isolines until the chord deviation is below ``tol``; in other cells they are joined
   through the cell's critical point, opposite ones paired.
5. Chaining: crossings are nodes, the connections found in cells and strips are edges;
   walking them gives closed loops and open polylines ending on the domain boundary.

Shape conventions: patch coefficients ``(N, k0, k1)``, index 0 along u, 1 along v; (u, v)
points ``(n, 2)``.
"""
import numpy as np

from .. import budget
from ..spline.bezier import bernstein
from .enclosure import EPS
from .contour_cells import BOTTOM, GRAPH_U, GRAPH_V, LEFT, RIGHT, SINGULAR, TOP
from .roots import polygon_start, solve_bracketed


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
            return np.einsum("ni,nij,nj->n", bernstein(coef.shape[1], s), coef,
                             bernstein(coef.shape[2], t))

        for _ in range(8):
            # every cell's pieces at once: seconds per iteration on high-degree pieces
            budget.tick("the critical points on a contour")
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
        basis_s, basis_t = bernstein(k0, x[:, 0]), bernstein(k1, x[:, 1])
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
        budget.tick("tracing the contours")  # the arcs to split can double every round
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
    rows = (c @ bernstein(c.shape[2], ty)[:, :, None])[:, :, 0]
    pos0 = rows[:, 0] > 0
    start = polygon_start(rows, pos0)
    ok = np.flatnonzero(pos0 != (rows[:, -1] > 0))
    s = solve_bracketed(rows[ok], np.zeros(ok.size), np.ones(ok.size), pos0[ok], start[ok])
    out = mid.copy()
    out[ok, 0] = a_lo[ok, 0] * (1.0 - s) + a_hi[ok, 0] * s
    return out

