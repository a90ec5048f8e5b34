"""Vectorised drop-cutter of a 3-axis ball-end tool on a triangle mesh (the mesh route to
eq. 5.2 of thesis 5.2.2: no tool-centre position closer than r to any surface).

The tool at centre c is the ball B(c, ρ) together with its shaft, the vertical cylinder of
radius ρ above c: the convex set D(c) = B(c, ρ) ⊕ {s·up, s ≥ 0}. For one triangle T the
centres whose tool meets T form the convex set T ⊕ B(0, ρ) ⊕ {−s·up}: on the vertical line
through (x, y) a half-line ending at the height z_T(x, y), the highest point of that
line at distance ρ from T. So the tool at (x, y, z) is clear of the whole mesh exactly when
z ≥ z_drop(x, y) = max_T z_T(x, y) (−∞ where no triangle comes within ρ horizontally),
the classical drop-cutter height. z_T is the largest of three contact cases:

- vertex V with horizontal distance d ≤ ρ: V_z + sqrt(ρ² − d²);
- edge AB: in the vertical plane of the edge the ball's section is a circle of radius
  ρ' = sqrt(ρ² − d⊥²) resting on the line z = A_z + m s (slope m), centre height
  A_z + m s₀ + ρ' sqrt(1 + m²), valid when the contact s₀ + m ρ'/sqrt(1 + m²) lies on the edge;
- facet: the centre ρ above the plane along the upward unit normal n, valid when the
  contact (x, y) − ρ n_xy lies in the triangle.

Candidate triangles come from an XY bucket grid (triangles binned by their plan box grown
by ρ), batched over points; the work is bounded by ``core.budget`` before allocation.
"""
import numpy as np

from .. import budget
from .workers import ordered_map

_PAIR_BYTES = 8 * 60  # float64 temporaries per (point, triangle) pair in the kernels


def _over_vertices(op, a):
    """``op`` folded over axis 1 (length 3: a triangle's vertices) in index order, as the
    reduction over that axis would fold it, without its per-call set-up (these arrays are
    the whole mesh, and the reduction over a short axis costs more than the arithmetic)."""
    return op(op(a[:, 0], a[:, 1]), a[:, 2])


def _box_reach(x, y, box, zmax, radius):
    """Upper bound of the contact height of any triangle inside the box (``box`` rows
    lo_x, lo_y, hi_x, hi_y of the plan, top ``zmax``) for a ball above (x, y):
    z_T = max over q in T of q_z + sqrt(ρ² − h_q²) (h_q the plan distance), so
    zmax + sqrt(ρ² − d²) with d the plan distance to the box bounds it; −inf beyond
    reach. Per component (the pair batches are long and reductions over an axis of two
    cost more than the arithmetic)."""
    dx = np.maximum(np.maximum(box[0] - x, x - box[2]), 0.0)
    dy = np.maximum(np.maximum(box[1] - y, y - box[3]), 0.0)
    d2 = dx * dx + dy * dy
    rho2 = radius * radius
    return np.where(d2 <= rho2, zmax + np.sqrt(np.clip(rho2 - d2, 0.0, None)), -np.inf)


def _plane_reach(x, y, plane, radius):
    """Upper bound of the contact height over a set lying below the plane
    z = a + g·xy + w (``plane`` rows a, g_x, g_y, w, sqrt(1 + |g|²)): the ball dropped on
    that plane, a + g·p + w + ρ sqrt(1 + |g|²) (the maximum over all x of
    g·x + sqrt(ρ² − |x − p|²))."""
    return plane[0] + (plane[1] * x + plane[2] * y) + plane[3] + radius * plane[4]


def _plane_rows(planes):
    """Planes (n, 4) of ``_fit_planes`` / ``_triangle_planes`` as the rows (5, n) of
    ``_plane_reach`` (the slope factor computed once)."""
    g = planes[:, 1:3]
    return np.concatenate([planes.T, np.sqrt(1.0 + (g * g).sum(-1))[None]])


def _fit_planes(tris, start):
    """Per group of triangles (groups from ``start``): the least-squares plane of their
    vertices and the largest height of a vertex above it (a, g_x, g_y, w); a triangle is
    the hull of its vertices, so the whole group lies below a + g·xy + w. Steep groups
    get an infinite bound."""
    v = tris.reshape(-1, 3)
    vstart = 3 * start
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    one = np.ones_like(x)
    cols = [one, x, y]
    M = np.empty((len(start), 3, 3))
    b = np.empty((len(start), 3))
    for i, ci in enumerate(cols):
        b[:, i] = np.add.reduceat(ci * z, vstart)
        for j, cj in enumerate(cols):
            M[:, i, j] = np.add.reduceat(ci * cj, vstart)
    scale = np.abs(M).max((1, 2), keepdims=True)
    M += 1e-12 * scale * np.eye(3)
    coef = np.linalg.solve(M, b[..., None])[..., 0]
    group = np.repeat(np.arange(len(start)), np.diff(np.r_[vstart, len(v)]))
    resid = z - (coef[group, 0] + coef[group, 1] * x + coef[group, 2] * y)
    w = np.maximum.reduceat(resid, vstart)
    out = np.concatenate([coef, w[:, None]], 1)
    steep = ~np.isfinite(out).all(1) | ((coef[:, 1:] ** 2).sum(1) > 1e6)
    out[steep] = [np.inf, 0.0, 0.0, 0.0]
    return out


def _triangle_planes(tris):
    """Each triangle's own plane (a, g_x, g_y, w = 0); steep ones get an infinite bound."""
    A = tris[:, 0]
    n = np.cross(tris[:, 1] - A, tris[:, 2] - A)
    nn = np.linalg.norm(n, axis=1)
    steep = np.abs(n[:, 2]) <= 1e-3 * nn
    nz = np.where(steep, 1.0, n[:, 2])
    g = -n[:, :2] / nz[:, None]
    a = A[:, 2] - (g * A[:, :2]).sum(1)
    out = np.stack([a, g[:, 0], g[:, 1], np.zeros_like(a)], 1)
    out[steep] = [np.inf, 0.0, 0.0, 0.0]
    return out


class MeshGrid:
    """Triangles (T, 3, 3) grouped into spatial tiles (3-D cells of size ``cell``, at
    most ``tile`` triangles each) and the tiles binned on a plan grid, for queries whose
    reach (horizontal radius) is at most ``reach``. Queries prune tiles, then triangles,
    by the bound of ``_box_reach`` before the exact contact cases run."""

    def __init__(self, triangles, reach, cell=None, tile=64):
        tris = np.asarray(triangles, float)
        if tris.ndim != 3 or tris.shape[1:] != (3, 3) or not len(tris):
            raise ValueError(f"triangles must be a non-empty (T, 3, 3), got {tris.shape}")
        if not reach > 0:
            raise ValueError(f"reach must be positive, got {reach}")
        self.reach = float(reach)
        top, bottom = _over_vertices(np.maximum, tris), _over_vertices(np.minimum, tris)
        size = float(np.median(_over_vertices(np.maximum, top - bottom)))  # largest extent
        self.cell = max(float(cell) if cell else 4.0 * size, 1e-12)
        # tiles: triangles sorted by 3-D cell of their centroid, chunks of ``tile``
        centroid = _over_vertices(np.add, tris) / 3.0  # tris.mean(1), the same sums
        ijk = np.floor((centroid - centroid.min(0)) / self.cell).astype(np.int64)
        key = (ijk[:, 0] * (ijk[:, 1].max() + 1) + ijk[:, 1]) * (ijk[:, 2].max() + 1) \
            + ijk[:, 2]
        order = np.argsort(key, kind="stable")
        tris, key = tris[order], key[order]
        first = np.r_[True, key[1:] != key[:-1]]
        rank = np.arange(len(key)) - np.maximum.accumulate(np.where(first, np.arange(len(key)), 0))
        tile_id = np.cumsum(first | (rank % tile == 0)) - 1
        self.triangles = tris
        top, bottom = _over_vertices(np.maximum, tris), _over_vertices(np.minimum, tris)
        self.tri_lo, self.tri_hi = bottom[:, :2], top[:, :2]
        self.tri_zmax = top[:, 2]
        ntiles = int(tile_id[-1]) + 1
        self.tile_start = np.searchsorted(tile_id, np.arange(ntiles), "left")
        self.tile_count = np.diff(np.r_[self.tile_start, len(tris)])
        self.tile_lo = np.minimum.reduceat(self.tri_lo, self.tile_start)
        self.tile_hi = np.maximum.reduceat(self.tri_hi, self.tile_start)
        self.tile_zmax = np.maximum.reduceat(self.tri_zmax, self.tile_start)
        self.tile_plane = _plane_rows(_fit_planes(tris, self.tile_start))
        self.tri_plane = _plane_rows(_triangle_planes(tris))
        # plan boxes as rows (lo_x, lo_y, hi_x, hi_y) for the per-component bounds
        self.tile_box = np.concatenate([self.tile_lo.T, self.tile_hi.T])
        self.tri_box = np.concatenate([self.tri_lo.T, self.tri_hi.T])
        # plan buckets of the tiles' boxes grown by the reach
        lo, hi = self.tile_lo - reach, self.tile_hi + reach
        self.origin = lo.min(0)
        i0 = np.floor((lo - self.origin) / self.cell).astype(np.int64)
        i1 = np.floor((hi - self.origin) / self.cell).astype(np.int64)
        self.shape = i1.max(0) + 1
        span = i1 - i0 + 1
        counts = span[:, 0] * span[:, 1]
        budget.check(int(counts.sum()) * 24, "drop-cutter bucket grid")
        t = np.repeat(np.arange(ntiles), counts)
        k = np.arange(len(t)) - np.repeat(np.cumsum(counts) - counts, counts)
        w = span[t, 1]
        keys = (i0[t, 0] + k // w) * self.shape[1] + i0[t, 1] + k % w
        # within a cell, tiles by descending top: a query takes the prefix of the tiles
        # that reach above its zmin (``_sorted_key``)
        self.zlo, self.zspan = float(self.tile_zmax.min()), float(np.ptp(self.tile_zmax)) + 1.0
        ckeys = keys + self._depth(self.tile_zmax[t])
        order = np.argsort(ckeys, kind="stable")
        self.keys, self.bucket_tiles = ckeys[order], t[order]

    def _depth(self, z):
        """A fraction in [0, 0.5] growing as z falls: cell key + depth sorts each cell's
        tiles by descending top."""
        top = self.zlo + self.zspan
        return 0.5 * np.clip((top - z) / self.zspan, 0.0, 1.0)

    @staticmethod
    def _expand(index, start, count):
        """(repeated index, start + offset) of ``count`` consecutive items from each start."""
        total = int(count.sum())
        offs = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
        return np.repeat(index, count), np.repeat(start, count) + offs

    def tiles_near(self, xy, zmin, radius):
        """(point, tile) pairs whose tile may hold a contact above ``zmin`` (per point)."""
        ij = np.floor((xy - self.origin) / self.cell).astype(np.int64)
        inside = ((ij >= 0) & (ij < self.shape)).all(1)
        key = (ij[:, 0] * self.shape[1] + ij[:, 1]).astype(float)
        start = np.searchsorted(self.keys, key, "left")
        # tiles whose top + radius reaches above zmin (a rounding margin keeps it a superset)
        depth = self._depth(zmin - radius - 1e-9 * self.zspan) + 1e-9
        n = np.where(inside, np.searchsorted(self.keys, key + depth, "right") - start, 0)
        budget.check(int(n.sum()) * 40, "drop-cutter candidate tiles")
        point, slot = self._expand(np.arange(len(xy)), start, n)
        tile = self.bucket_tiles[slot]
        x, y = xy[point, 0], xy[point, 1]
        ok = np.minimum(_box_reach(x, y, self.tile_box[:, tile], self.tile_zmax[tile],
                                   radius),
                        _plane_reach(x, y, self.tile_plane[:, tile], radius)) > zmin[point]
        return point[ok], tile[ok]

    def triangles_near(self, xy, zmin, radius, point, tile):
        """(point, triangle) pairs of the given (point, tile) pairs whose triangle may
        hold a contact above ``zmin``."""
        budget.check(int(self.tile_count[tile].sum()) * 40, "drop-cutter candidate pairs")
        point, tri = self._expand(point, self.tile_start[tile], self.tile_count[tile])
        low = self.tri_zmax[tri] + radius > zmin[point]  # the cheapest bound first
        point, tri = point[low], tri[low]
        x, y = xy[point, 0], xy[point, 1]
        ok = np.minimum(_box_reach(x, y, self.tri_box[:, tri], self.tri_zmax[tri], radius),
                        _plane_reach(x, y, self.tri_plane[:, tri], radius)) > zmin[point]
        return point[ok], tri[ok]

    def pairs(self, xy, zmin=None, radius=None):
        """(point index, triangle index) of the triangles a ball of ``radius`` (default
        the reach) above each plan point may touch; with ``zmin`` (per point) only those
        whose contact height may exceed it. Pairs come grouped by point."""
        radius = self.reach if radius is None else float(radius)
        xy = np.asarray(xy, float).reshape(-1, 2)
        zmin = np.full(len(xy), -np.inf) if zmin is None else \
            np.broadcast_to(np.asarray(zmin, float), (len(xy),))
        point, tile = self.tiles_near(xy, zmin, radius)
        return self.triangles_near(xy, zmin, radius, point, tile)


def _vertex_heights(xy, vertices, radius):
    """Contact height of a ball of ``radius`` above ``xy`` (M, 2) on single points
    ``vertices`` (M, 3); −inf beyond reach. A lower bound of any z_T whose triangle has
    that vertex."""
    dx, dy = vertices[:, 0] - xy[:, 0], vertices[:, 1] - xy[:, 1]
    d2 = dx ** 2 + dy ** 2
    rho2 = radius * radius
    return np.where(d2 <= rho2, vertices[:, 2] + np.sqrt(np.clip(rho2 - d2, 0.0, None)),
                    -np.inf)


def blocked(grid, xy, z, radius=None, batch=1 << 13):
    """Per tool centre (plan ``xy`` (N, 2), height ``z`` (N,)): True where the tool of
    ``radius`` (ball and shaft) meets a triangle, i.e. z < z_drop(xy) (touching is clear).

    Decided cheaply first: a tile or triangle vertex whose own contact height is above z
    blocks the point (a lower bound of z_drop); tiles and triangles whose upper bounds
    (``_box_reach``, ``_plane_reach``) are at or below z are skipped; only the rest run the
    exact contact cases."""
    radius = grid.reach if radius is None else float(radius)
    if radius > grid.reach * (1 + 1e-12):
        raise ValueError(f"radius {radius:g} exceeds the grid's reach {grid.reach:g}")
    xy = np.asarray(xy, float).reshape(-1, 2)
    z = np.broadcast_to(np.asarray(z, float), (len(xy),))

    def batch_hits(lo):  # one batch of points, independent of the others
        budget.tick("drop-cutter")
        p, h = xy[lo:lo + batch], z[lo:lo + batch]
        point, tile = grid.tiles_near(p, h, radius)
        witness = grid.triangles[grid.tile_start[tile], 0]
        hit = np.zeros(len(p), bool)
        hit[point[_vertex_heights(p[point], witness, radius) > h[point]]] = True
        keep = ~hit[point]
        point, tri = grid.triangles_near(p, h, radius, point[keep], tile[keep])
        for k in range(3):
            hit[point[_vertex_heights(p[point], grid.triangles[tri, k], radius) > h[point]]] \
                = True
        keep = ~hit[point]
        point, tri = point[keep], tri[keep]
        budget.check(len(point) * _PAIR_BYTES, "drop-cutter contact heights")
        zt = contact_heights(p[point], grid.triangles[tri], radius)
        hit[point[zt > h[point]]] = True
        return hit

    # the batches on a thread pool (``workers``: numpy's kernels release the GIL)
    starts = range(0, len(xy), batch)
    return np.concatenate([np.zeros(0, bool)] + list(ordered_map(batch_hits, starts)))


def contact_heights(xy, tris, radius):
    """z_T for each pair: the centre height where a ball of ``radius`` above the plan point
    ``xy`` (M, 2) last touches triangle ``tris`` (M, 3, 3); −inf when it cannot touch."""
    rho2 = radius * radius
    best = np.full(len(xy), -np.inf)
    # vertices
    d2 = (tris[..., 0] - xy[:, :1]) ** 2 + (tris[..., 1] - xy[:, 1:]) ** 2
    with np.errstate(invalid="ignore"):
        zv = tris[..., 2] + np.sqrt(rho2 - d2)
    best = np.fmax(best, _over_vertices(np.maximum, np.where(d2 <= rho2, zv, -np.inf)))
    # edges
    for i, j in ((0, 1), (1, 2), (2, 0)):
        a, b = tris[:, i], tris[:, j]
        e = b[:, :2] - a[:, :2]
        L = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
        ok = L > 1e-14 * radius
        Ls = np.where(ok, L, 1.0)
        w = xy - a[:, :2]
        s0 = (w[:, 0] * e[:, 0] + w[:, 1] * e[:, 1]) / Ls
        dperp2 = (w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1]) - s0 * s0
        ok &= dperp2 <= rho2
        rp = np.sqrt(np.clip(rho2 - dperp2, 0.0, None))
        m = (b[:, 2] - a[:, 2]) / Ls
        k = np.sqrt(1.0 + m * m)
        s = s0 + m * rp / k
        ok &= (s >= 0.0) & (s <= L)
        best = np.fmax(best, np.where(ok, a[:, 2] + m * s0 + rp * k, -np.inf))
    # facet
    A = tris[:, 0]
    n = np.cross(tris[:, 1] - A, tris[:, 2] - A)
    n *= np.where(n[:, 2:] < 0, -1.0, 1.0)
    nn = np.linalg.norm(n, axis=1)
    ok = n[:, 2] > 1e-12 * nn
    n = n / np.where(nn > 0, nn, 1.0)[:, None]
    nz = np.where(ok, n[:, 2], 1.0)
    q = xy - radius * n[:, :2]
    # barycentric coordinates of the contact in the plan triangle
    p0, p1, p2 = tris[:, 0, :2], tris[:, 1, :2], tris[:, 2, :2]
    v0, v1, v2 = p1 - p0, p2 - p0, q - p0
    det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    dets = np.where(det != 0, det, 1.0)
    beta = (v2[:, 0] * v1[:, 1] - v2[:, 1] * v1[:, 0]) / dets
    gamma = (v0[:, 0] * v2[:, 1] - v0[:, 1] * v2[:, 0]) / dets
    ok &= (det != 0) & (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
    zplane = A[:, 2] - (n[:, 0] * (q[:, 0] - A[:, 0]) + n[:, 1] * (q[:, 1] - A[:, 1])) / nz
    best = np.fmax(best, np.where(ok, zplane + radius * nz, -np.inf))
    return best


def drop_heights(grid, xy, radius, zmin=None, batch=1 << 13):
    """z_drop at each plan point ``xy`` (N, 2) for a ball of ``radius`` ≤ ``grid.reach``:
    the lowest centre height at which the tool (ball and shaft) is clear of every triangle
    (−inf where none is within reach). With ``zmin`` (per point) triangles that cannot
    rise above it are skipped, so the result is exact only where it exceeds ``zmin``."""
    if radius > grid.reach * (1 + 1e-12):
        raise ValueError(f"radius {radius:g} exceeds the grid's reach {grid.reach:g}")
    xy = np.asarray(xy, float).reshape(-1, 2)
    out = np.full(len(xy), -np.inf)
    zmin = None if zmin is None else np.broadcast_to(np.asarray(zmin, float), len(xy))
    for lo in range(0, len(xy), batch):
        budget.tick("drop-cutter")
        sl = slice(lo, lo + batch)
        point, tri = grid.pairs(xy[sl], None if zmin is None else zmin[sl], radius)
        if not len(point):
            continue
        budget.check(len(point) * _PAIR_BYTES, "drop-cutter contact heights")
        z = contact_heights(xy[sl][point], grid.triangles[tri], radius)
        # pairs come grouped by point (np.repeat order): one reduction per group
        first = np.flatnonzero(np.r_[True, point[1:] != point[:-1]])
        out[lo + point[first]] = np.maximum.reduceat(z, first)
    return out
