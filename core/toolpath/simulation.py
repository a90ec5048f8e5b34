"""Height-map (Z-buffer) simulation of a 3-axis ball-end toolpath (thesis 5.2: the check
that the proven spacing leaves the scallop it promises).

The stock is a box (lo, hi); its top is sampled on a grid of square cells (cell centres
``xs`` x ``ys``, height array (ny, nx)). Every move segment of the tool tip sweeps the
ball (centre = tip + r up) along a straight line: the swept solid is a capsule, and the
height it leaves at a cell is where the cell's vertical line first meets the capsule,
found exactly per cell (the cylinder around the segment's axis, a quadratic in z, where
its axial parameter is in [0, 1]; otherwise the end spheres). The shaft above the ball
only removes what is higher, so the field is min(stock top, lowest capsule entry).
Segments are processed one at a time, vectorised over the cells of their bounding box.

The design surface is rasterised on the same grid (triangles of a parameter grid
Z-buffered with their (u, v)), then every cell's foot point is polished by Newton on
S_xy(u, v) = (x, y), so the design height is the surface's own, not the triangles'. The
remaining material is measured along the surface normal (a ray from the design point to
the milled field, bilinear in the cells): positive = material left (scallop), negative =
removed below the design surface (gouge).

``grid_tolerance`` = cell² / (4 r): the most the bilinear field can stand above a ball
groove of radius r between cell centres (second difference c² / (8 r) along each axis),
so a simulated scallop is within it of the true one on the samples it sees.
"""
import numpy as np

from .. import budget
from ..algebra import derivative

_CHUNK = 2_000_000  # cell-triangle (rasteriser) or cell-segment (mill) pairs per numpy pass


class Simulation:
    """Result of :func:`simulate` (lengths in the toolpath's units).

    ``xs`` (nx,), ``ys`` (ny,): cell centres; ``height`` (ny, nx): milled field;
    ``design`` (ny, nx): top design-surface height (NaN where no surface is below);
    ``remaining`` (ny, nx): material left along the normal (NaN outside the milled
    area); ``milled`` (ny, nx) bool: the milled area (design surface below, cut by the
    tool, at least two cells inside the surface's outline); ``max_scallop``,
    ``max_gouge`` (≥ 0), ``gouge_share`` (share of the milled area deeper than
    ``gouge_tol``), ``cell``, ``grid_tolerance``."""

    def __init__(self, xs, ys, height, design, remaining, milled, cell, radius, gouge_tol):
        self.xs, self.ys, self.height, self.design = xs, ys, height, design
        self.remaining, self.milled, self.cell = remaining, milled, float(cell)
        self.grid_tolerance = self.cell ** 2 / (4.0 * float(radius))
        values = remaining[milled]
        self.max_scallop = float(values.max()) if values.size else 0.0
        self.max_gouge = float(max(0.0, -values.min())) if values.size else 0.0
        self.gouge_tol = float(gouge_tol)
        self.gouge_share = float((values < -gouge_tol).mean()) if values.size else 0.0

    def points(self):
        """(nx, ny, 3) milled surface points, x-major (a mesh grid)."""
        X, Y = np.meshgrid(self.xs, self.ys, indexing="xy")
        return np.stack([X, Y, self.height], -1).transpose(1, 0, 2)

    def __repr__(self):
        return (f"Simulation({len(self.xs)}x{len(self.ys)} cells of {self.cell:.3g}: "
                f"scallop {self.max_scallop:.4g}, gouge {self.max_gouge:.3g})")


def capsule_bottom(X, Y, a, b, r):
    """Lowest z where vertical lines at (X, Y) enter the capsule of radius r around the
    segment a-b (inf where they miss)."""
    X, Y = np.asarray(X, float), np.asarray(Y, float)
    flat = capsule_bottoms(X.reshape(1, -1), Y.reshape(1, -1), np.asarray(a, float)[None],
                           np.asarray(b, float)[None], r)
    return flat.reshape(X.shape)


def capsule_bottoms(X, Y, a, b, r):
    """:func:`capsule_bottom` of S segments at once: X, Y (S, P) cell centres, a, b (S, 3)
    segment ends; returns (S, P). The cylinder part is the lower root of the quadratic
    |w⊥ + z e⊥|² = r² in z (w = (X, Y, 0) − a, e⊥ = ẑ − d_z d), kept where its axial
    parameter is in [0, 1]; the end spheres cover the rest."""
    rr = r * r
    best = np.full(X.shape, np.inf)
    with np.errstate(invalid="ignore"):
        for end in (a, b):
            rho2 = (X - end[:, :1]) ** 2 + (Y - end[:, 1:2]) ** 2
            z = end[:, 2:3] - np.sqrt(rr - rho2)
            best = np.where(rho2 <= rr, np.minimum(best, z), best)
        axis = b - a
        length = np.linalg.norm(axis, axis=1)
        d = axis / np.where(length > 0, length, 1.0)[:, None]
        e_perp = np.array([0.0, 0.0, 1.0]) - d[:, 2:3] * d
        B2 = np.einsum("si,si->s", e_perp, e_perp)
        # a vertical (or empty) segment: its lowest points are an end sphere's
        use = (length > 0) & (B2 >= 1e-12)
        B2 = np.where(use, B2, 1.0)[:, None]
        d0, d1, d2 = (d[:, i:i + 1] for i in range(3))
        wx, wy, wz = X - a[:, :1], Y - a[:, 1:2], -a[:, 2:3]
        wd = wx * d0 + wy * d1 + wz * d2
        Ax, Ay, Az = wx - wd * d0, wy - wd * d1, wz - wd * d2
        AB = Ax * e_perp[:, :1] + Ay * e_perp[:, 1:2] + Az * e_perp[:, 2:3]
        A2 = Ax * Ax + Ay * Ay + Az * Az
        disc = AB * AB - B2 * (A2 - rr)
        z = (-AB - np.sqrt(disc)) / B2
        t = (wd + z * d2) / np.where(use, length, 1.0)[:, None]  # axial parameter
        hit = (disc >= 0) & (t >= 0.0) & (t <= 1.0) & use[:, None]
    return np.where(hit, np.minimum(best, z), best)


def mill(height, xs, ys, cell, points, radius):
    """Lower ``height`` (ny, nx) by the ball swept along the polyline ``points`` (n, 3)
    of tool-tip positions. Segments are batched by the size of the cell window around
    them (padded to the batch's largest), about ``_CHUNK`` cells per numpy pass."""
    r = float(radius)
    centres = np.asarray(points, float) + np.array([0.0, 0.0, r])
    nx, ny = len(xs), len(ys)
    if len(centres) == 1:
        centres = np.repeat(centres, 2, axis=0)
    a, b = centres[:-1], centres[1:]
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    i0 = np.maximum(np.ceil((lo[:, 0] - xs[0]) / cell).astype(int), 0)
    i1 = np.minimum(np.floor((hi[:, 0] - xs[0]) / cell).astype(int), nx - 1)
    j0 = np.maximum(np.ceil((lo[:, 1] - ys[0]) / cell).astype(int), 0)
    j1 = np.minimum(np.floor((hi[:, 1] - ys[0]) / cell).astype(int), ny - 1)
    keep = (i0 <= i1) & (j0 <= j1)
    a, b, i0, i1, j0, j1 = a[keep], b[keep], i0[keep], i1[keep], j0[keep], j1[keep]
    w, h = i1 - i0 + 1, j1 - j0 + 1
    order = np.lexsort((w, h))  # similar windows together: little padding
    flat = height.reshape(-1)
    start = 0
    while start < len(order):
        budget.tick("milling simulation")
        # the batch grows while its padded size (count x largest rows x largest columns) fits
        rest = order[start:]
        padded = (np.arange(1, len(rest) + 1) * np.maximum.accumulate(h[rest])
                  * np.maximum.accumulate(w[rest]))
        stop = start + max(1, int(np.searchsorted(padded, _CHUNK, side="right")))
        idx = order[start:stop]
        hmax, wmax = int(h[idx].max()), int(w[idx].max())
        jj = j0[idx, None, None] + np.arange(hmax)[None, :, None]
        ii = i0[idx, None, None] + np.arange(wmax)[None, None, :]
        inside = (jj <= j1[idx, None, None]) & (ii <= i1[idx, None, None])
        jj, ii = np.broadcast_arrays(np.minimum(jj, ny - 1), np.minimum(ii, nx - 1))
        shape = (len(idx), hmax * wmax)
        z = capsule_bottoms(xs[ii].reshape(shape), ys[jj].reshape(shape), a[idx], b[idx], r)
        z = np.where(inside.reshape(shape), z, np.inf)
        np.minimum.at(flat, (jj * nx + ii).reshape(-1), z.reshape(-1))
        start = stop
    return height


def _raster_design(surface, xs, ys, cell, samples):
    """Z-buffer of one surface's parameter-grid triangles: top z, u, v per cell (NaN
    where no triangle covers the cell centre)."""
    (u0, u1), (v0, v1) = surface.domain
    us, vs = np.linspace(u0, u1, samples), np.linspace(v0, v1, samples)
    P = surface.grid(us, vs)  # (nu, nv, 3)
    U, V = np.meshgrid(us, vs, indexing="ij")
    quads = [(slice(None, -1), slice(None, -1)), (slice(1, None), slice(None, -1)),
             (slice(1, None), slice(1, None)), (slice(None, -1), slice(1, None))]
    corners = [np.concatenate([P[q].reshape(-1, 3), U[q].reshape(-1, 1), V[q].reshape(-1, 1)],
                              axis=1) for q in quads]  # 4 x (M, 5: x y z u v)
    T = np.concatenate([np.stack([corners[i], corners[j], corners[k]], 1)
                        for i, j, k in ((0, 1, 2), (0, 2, 3))])  # (2M, 3, 5)
    nx, ny = len(xs), len(ys)
    i0 = np.clip(np.ceil((T[:, :, 0].min(1) - xs[0]) / cell), 0, nx).astype(np.int64)
    i1 = np.clip(np.floor((T[:, :, 0].max(1) - xs[0]) / cell), -1, nx - 1).astype(np.int64)
    j0 = np.clip(np.ceil((T[:, :, 1].min(1) - ys[0]) / cell), 0, ny).astype(np.int64)
    j1 = np.clip(np.floor((T[:, :, 1].max(1) - ys[0]) / cell), -1, ny - 1).astype(np.int64)
    wi, wj = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    counts = wi * wj
    top = np.full(nx * ny, -np.inf)
    top_u, top_v = np.full(nx * ny, np.nan), np.full(nx * ny, np.nan)
    keep = np.nonzero(counts)[0]
    bounds = np.searchsorted(np.cumsum(counts[keep]), np.arange(_CHUNK, counts.sum(), _CHUNK))
    for part in np.split(keep, bounds):
        if part.size == 0:
            continue
        c = counts[part]
        tri = np.repeat(part, c)
        local = np.arange(c.sum()) - np.repeat(np.cumsum(c) - c, c)  # index in the bbox
        ci = i0[tri] + local % wi[tri]
        cj = j0[tri] + local // wi[tri]
        px, py = xs[ci], ys[cj]
        A, B, C = T[tri, 0], T[tri, 1], T[tri, 2]
        det = (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (B[:, 1] - A[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            l1 = ((px - A[:, 0]) * (C[:, 1] - A[:, 1]) - (C[:, 0] - A[:, 0]) * (py - A[:, 1])) / det
            l2 = ((B[:, 0] - A[:, 0]) * (py - A[:, 1]) - (px - A[:, 0]) * (B[:, 1] - A[:, 1])) / det
        l0 = 1.0 - l1 - l2
        eps = 1e-12
        inside = (det != 0) & (l0 >= -eps) & (l1 >= -eps) & (l2 >= -eps)
        lam = np.stack([l0, l1, l2], -1)[inside]
        vals = np.einsum("nk,nkc->nc", lam, np.stack([A, B, C], 1)[inside][..., 2:])
        flat = (cj * nx + ci)[inside]
        order = np.lexsort((vals[:, 0], flat))
        flat, vals = flat[order], vals[order]
        last = np.r_[flat[1:] != flat[:-1], True]
        flat, vals = flat[last], vals[last]
        better = vals[:, 0] > top[flat]
        top[flat[better]] = vals[better, 0]
        top_u[flat[better]], top_v[flat[better]] = vals[better, 1], vals[better, 2]
    return top.reshape(ny, nx), top_u.reshape(ny, nx), top_v.reshape(ny, nx)


def _polish(surface, x, y, u, v, iterations=2):
    """Newton on S_xy(u, v) = (x, y) from the rasterised (u, v) (already within the
    triangles' linear error, so two steps reach rounding); returns the points, unit
    normals (facing up) and a converged flag."""
    (u0, u1), (v0, v1) = surface.domain
    Su, Sv = derivative(surface, 0), derivative(surface, 1)
    size = float(np.linalg.norm(np.subtract(*surface.coef_bounds()[::-1])))
    for step in range(iterations + 1):
        p, a, b = surface(u, v), Su(u, v), Sv(u, v)
        fx, fy = p[:, 0] - x, p[:, 1] - y
        if step == iterations:
            break
        det = a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]
        det = np.where(np.abs(det) > 1e-300, det, 1e-300)
        u = np.clip(u - (b[:, 1] * fx - b[:, 0] * fy) / det, u0, u1)
        v = np.clip(v - (a[:, 0] * fy - a[:, 1] * fx) / det, v0, v1)
    n = np.cross(a, b)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    n *= np.where(n[:, 2:] < 0, -1.0, 1.0)
    ok = np.hypot(fx, fy) <= 1e-9 * size
    return p, n, ok


def design_field(surfaces, xs, ys, cell, samples=None):
    """Top design height (ny, nx), its points and up-facing unit normals (ny, nx, 3);
    NaN where no surface lies below a cell centre."""
    ny, nx = len(ys), len(xs)
    top = np.full((ny, nx), -np.inf)
    points = np.full((ny, nx, 3), np.nan)
    normals = np.full((ny, nx, 3), np.nan)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    for s in surfaces:
        m = samples or int(np.clip(16 * max(len(s.knots[0]), len(s.knots[1])), 65, 257))
        z, u, v = _raster_design(s, xs, ys, cell, m)
        hit = np.isfinite(z)
        p, n, ok = _polish(s, X[hit], Y[hit], u[hit], v[hit])
        zp = np.where(ok, p[:, 2], -np.inf)
        better = zp > top[hit]
        idx = tuple(a[better] for a in np.nonzero(hit))
        top[idx] = zp[better]
        points[idx], normals[idx] = p[better], n[better]
    top[~np.isfinite(top)] = np.nan
    return top, points, normals


def _bilinear(field, xs, ys, cell, x, y):
    fx = np.clip((x - xs[0]) / cell, 0.0, len(xs) - 1.000001)
    fy = np.clip((y - ys[0]) / cell, 0.0, len(ys) - 1.000001)
    i, j = fx.astype(np.int64), fy.astype(np.int64)
    s, t = fx - i, fy - j
    return ((1 - s) * (1 - t) * field[j, i] + s * (1 - t) * field[j, i + 1]
            + (1 - s) * t * field[j + 1, i] + s * t * field[j + 1, i + 1])


def normal_gap(height, xs, ys, cell, points, normals, iterations=6):
    """Signed distance along the (up) normal from design points to the milled field:
    the ray P + s n meets the bilinear field (s > 0: material left)."""
    s = (_bilinear(height, xs, ys, cell, points[:, 0], points[:, 1]) - points[:, 2]) \
        * normals[:, 2]
    for _ in range(iterations):
        q = points + s[:, None] * normals
        s = s + (_bilinear(height, xs, ys, cell, q[:, 0], q[:, 1]) - q[:, 2]) * normals[:, 2]
    return s


def _erode(mask, steps):
    out = mask.copy()
    for _ in range(steps):
        inner = out.copy()
        inner[1:] &= out[:-1]
        inner[:-1] &= out[1:]
        inner[:, 1:] &= out[:, :-1]
        inner[:, :-1] &= out[:, 1:]
        out = inner
    return out


def simulate(toolpath, surfaces, cell, stock=None, gouge_tol=None):
    """Mill the stock box (``stock`` = (lo, hi) corners; default: the toolpath's tips
    widened by the radius, from the lowest tip up to the model's top plus the radius)
    with every move of ``toolpath`` (a :class:`~core.toolpath.links.Toolpath` of a ball of radius
    ``toolpath.info['radius']``, up = +z) on a grid of square ``cell``s; returns a
    :class:`Simulation` with the remaining material measured against ``surfaces``.
    ``gouge_tol`` (default: offset bound + chord tolerance + grid tolerance) is the
    depth below which removed material is not counted as a gouge."""
    info = toolpath.info
    r = float(info["radius"])
    if not np.allclose(info["up"], (0.0, 0.0, 1.0)):
        raise ValueError("the height-map simulation needs up = +z (3-axis)")
    cell = float(cell)
    if not np.isfinite(cell) or cell <= 0:
        raise ValueError(f"simulation cell must be positive, got {cell}")
    tips = np.concatenate([m.points for m in toolpath.moves if m.kind == "cut"])
    if stock is None:
        top = max(float(s.coef_bounds()[1][2]) for s in surfaces) + r
        lo = np.r_[tips[:, :2].min(0) - r, tips[:, 2].min()]
        hi = np.r_[tips[:, :2].max(0) + r, top]
    else:
        lo, hi = (np.asarray(c, float) for c in stock)
    nx = int(np.floor((hi[0] - lo[0]) / cell)) + 1
    ny = int(np.floor((hi[1] - lo[1]) / cell)) + 1
    if nx * ny > 25_000_000:
        raise ValueError(f"simulation cell {cell:g} gives {nx}x{ny} cells; use a larger one")
    xs, ys = lo[0] + cell * np.arange(nx), lo[1] + cell * np.arange(ny)
    height = np.full((ny, nx), float(hi[2]))
    for move in toolpath.moves:
        mill(height, xs, ys, cell, move.points, r)
    design, points, normals = design_field(surfaces, xs, ys, cell)
    covered = np.isfinite(design)
    milled = _erode(covered, 2) & (height < hi[2])
    remaining = np.full((ny, nx), np.nan)
    remaining[milled] = normal_gap(height, xs, ys, cell, points[milled], normals[milled])
    grid_tol = cell * cell / (4.0 * r)
    if gouge_tol is None:
        gouge_tol = info.get("offset_bound", 0.0) + info.get("chord_tol", 0.0) + grid_tol
    return Simulation(xs, ys, height, design, remaining, milled, cell, r, gouge_tol)
