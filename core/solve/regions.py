"""The domain of a scalar surface split into regions above and below a level.

The contours (``core.solve.contours``) and the domain boundary form a planar graph; its faces
are the regions. Each face is walked as a ring of half-edges (the next half-edge out of a
vertex is the previous one in counter-clockwise order, so bounded faces come out
counter-clockwise); clockwise rings are holes, given to the smallest face around them.
A face's side of the level is read by evaluating the surface at a point far inside it
(the middle of the widest chord of a scanline through the face). Flat regions (identically
at the level) are reported as their own regions and cut out of the region around them.

Areas: in (u, v) exact for the polygon (shoelace). On a surface ``geometry`` (a 3-D spline
on the same domain) the area is the integral of ||S_u x S_v|| over the polygon, done by
Green's theorem, area = sum over edges of the integral of F dv with F(u, v) = integral from
u_ref to u of ||S_u x S_v||(s, v) ds: Gauss-Legendre along each edge (outer) and along
each u-line, cut at the geometry's knots (inner; edges are also cut at knot lines and
into parts of at most 1/64 of the domain), so every integrand is smooth. The error is
estimated by repeating the rules at lower order (3 and 3/4 of ``order`` points: an
overestimate of the error of the higher rule); the polygon itself differs from the
true region by at most the contour chord tolerance along its boundary, which adds at
most ``tol * perimeter * max ||S_u x S_v||`` (max from a 33 x 33 sample).
"""
import numpy as np

from .. import budget
from ..spline.bezier import bernstein
from .enclosure import check_scalar
from .sequence import SequenceResult
from .contour import contours as _contours
from ..spline import Spline


class Region:
    """One region: ``sign`` (+1 above the level, -1 at or below it, 0 identically at it),
    ``outer`` (k, 2) closed counter-clockwise (u, v) polygon (first vertex repeated),
    ``holes`` (list of closed clockwise polygons), ``point`` (a point inside it),
    ``area_uv``, and with a geometry ``area`` (on the surface) and ``area_error`` (bound
    estimate, see the module docstring); both None without a geometry."""

    def __init__(self, sign, outer, holes, point, area_uv):
        self.sign, self.outer, self.holes, self.point = sign, outer, holes, point
        self.area_uv = area_uv
        self.area = None
        self.area_error = None

    def __repr__(self):
        kind = {1: "above", -1: "below", 0: "flat"}[self.sign]
        extra = "" if self.area is None else f", area={self.area:.6g}"
        return (f"Region({kind}, {len(self.outer)} vertices, {len(self.holes)} holes, "
                f"area_uv={self.area_uv:.6g}{extra})")


class Regions(SequenceResult):
    """``regions`` (list of Region), ``contours`` (the Contours they were built from), and
    the views ``above``, ``below``, ``flat``."""

    def __init__(self, regions, contours):
        self.regions = regions
        self.contours = contours

    @property
    def above(self):
        return [r for r in self.regions if r.sign > 0]

    @property
    def below(self):
        return [r for r in self.regions if r.sign < 0]

    @property
    def flat(self):
        return [r for r in self.regions if r.sign == 0]

    _ragged = True

    def _sequence(self):
        return self.regions

    def __repr__(self):
        return (f"Regions({len(self.above)} above, {len(self.below)} below, "
                f"{len(self.flat)} flat)")


def sign_regions(surface, level=0.0, tol=1e-5, geometry=None, order=8):
    """Regions of the domain where ``surface`` is above / at or below ``level``, as (u, v)
    polygons with their areas; with ``geometry`` (a 3-D surface spline on the same domain)
    also their areas on that surface. ``tol``: the contour chord tolerance (see
    ``core.solve.contours``). ``order``: Gauss-Legendre points per edge and per knot interval.

    Regions are the faces cut out by the contours: two regions of one side that touch
    only at a point (a saddle on the level, Fig. 4.5) are two regions, and a region
    around a flat patch has the patch as a hole (the patch is its own region, sign 0)."""
    check_scalar(surface, 2, "surface")
    if geometry is not None:
        if not isinstance(geometry, Spline) or geometry.nvar != 2 or geometry.dim != 3:
            raise ValueError("geometry must be a 3-D surface spline (nvar 2, dim 3)")
        if not np.allclose(geometry.domain, surface.domain):
            raise ValueError(f"geometry domain {geometry.domain} differs from the surface "
                             f"domain {surface.domain}")
    cont = _contours(surface, level, tol)
    (u0, u1), (v0, v1) = surface.domain
    rings = _faces(cont.polylines, (u0, u1, v0, v1))
    outer = [r for r in rings if _area(r) > 0]
    holes = [r for r in rings if _area(r) < 0]
    # the unbounded face: the domain boundary walked clockwise
    total = (u1 - u0) * (v1 - v0)
    holes = [h for h in holes if not np.isclose(-_area(h), total, rtol=1e-12, atol=0)
             or not _touches_all_sides(h, (u0, u1, v0, v1))]
    faces = [[r, []] for r in outer]
    for h in holes:  # (each hole's containment test walks every outer ring)
        budget.tick("sorting the sign regions' holes")
        # a point on the hole's boundary that is no shared vertex: its longest edge's middle
        e = int(np.argmax(np.hypot(*np.diff(h, axis=0).T)))
        owner = _smallest_container(outer, 0.5 * (h[e] + h[e + 1]), exclude_area=-_area(h))
        if owner is not None:
            faces[owner][1].append(h)
    flat_polys = list(cont.flat_regions)
    flat_outer = [p for p in flat_polys if _area(p) > 0]
    flat_holes = [p for p in flat_polys if _area(p) < 0]
    regions = []
    for ring, hs in faces:
        budget.tick("classifying the sign regions")
        point = _inside_point(ring, hs)
        value = float(surface(np.array([point[0]]), np.array([point[1]]))[0, 0])
        sign = 1 if value > level else -1
        regions.append(Region(sign, ring, hs, point, _area(ring) + sum(_area(h) for h in hs)))
    for p in flat_outer:
        budget.tick("cutting flat patches out of the sign regions")
        inner = [h for h in flat_holes if _contains(p, h[0])]
        reg = Region(0, p, inner, _inside_point(p, inner), _area(p) + sum(_area(h) for h in inner))
        # cut it out of the (below) region around it
        probe = reg.point
        for r in regions:
            inside = _contains(r.outer, probe) and not any(_contains(h, probe) for h in r.holes)
            if r.sign < 0 and inside:
                r.holes.append(p[::-1].copy())
                r.area_uv -= reg.area_uv
                r.point = _inside_point(r.outer, r.holes)
                break
        regions.append(reg)
    if geometry is not None:
        _surface_areas(regions, geometry, tol, order)
    return Regions(regions, cont)


# ------------------------------------------------------------------ planar faces
def _faces(polylines, box):
    """Rings (closed (k, 2) arrays) of the faces of the planar graph formed by the
    polylines and the boundary of the box (u0, u1, v0, v1)."""
    u0, u1, v0, v1 = box
    pts, ea, eb = [], [], []
    offset = 0
    ends = []
    for p in polylines:
        n = len(p)
        closed = n > 2 and np.array_equal(p[0], p[-1])
        q = p[:-1] if closed else p
        m = len(q)
        pts.append(q)
        idx = np.arange(m) + offset
        if closed:
            ea.append(idx)
            eb.append(np.roll(idx, -1))
        else:
            ea.append(idx[:-1])
            eb.append(idx[1:])
            ends += [q[0], q[-1]]
        offset += m
    # the boundary: corners and every polyline end that lies on it, in boundary order
    span = max(u1 - u0, v1 - v0)
    eps = 1e-12 * span
    bpts = [np.array([u0, v0]), np.array([u1, v0]), np.array([u1, v1]), np.array([u0, v1])]
    for q in ends:
        if min(abs(q[0] - u0), abs(q[0] - u1), abs(q[1] - v0), abs(q[1] - v1)) <= eps:
            bpts.append(q)
    bpts = np.array(bpts)
    perim = _perimeter_param(bpts, box)
    order = np.argsort(perim, kind="stable")
    bpts = bpts[order]
    nb = len(bpts)
    pts.append(bpts)
    bidx = np.arange(nb) + offset
    ea.append(bidx)
    eb.append(np.roll(bidx, -1))
    P = np.concatenate(pts)
    A = np.concatenate(ea)
    B = np.concatenate(eb)
    # merge identical points (shared ends, singular points, boundary copies of ends)
    uniq, inv = np.unique(P, axis=0, return_inverse=True)
    inv = inv.ravel()
    A, B = inv[A], inv[B]
    keep = A != B
    A, B = A[keep], B[keep]
    # undirected edges once
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    _, first = np.unique(lo * (len(uniq) + 1) + hi, return_index=True)
    A, B = A[first], B[first]
    # half-edges: h = 2e (A->B), 2e+1 (B->A)
    org = np.empty(2 * len(A), np.int64)
    dst = np.empty(2 * len(A), np.int64)
    org[0::2], dst[0::2] = A, B
    org[1::2], dst[1::2] = B, A
    d = uniq[dst] - uniq[org]
    ang = np.arctan2(d[:, 1], d[:, 0])
    srt = np.lexsort((ang, org))
    pos = np.empty(len(srt), np.int64)
    pos[srt] = np.arange(len(srt))
    start = np.searchsorted(org[srt], np.arange(len(uniq)), side="left")
    deg = np.bincount(org, minlength=len(uniq))
    twin = np.arange(len(org)) ^ 1
    # next(h) = the half-edge out of dst(h) just before twin(h) in ccw order
    t = twin
    v = org[t]
    k = pos[t] - start[v]
    nxt = srt[start[v] + (k - 1) % deg[v]]
    rings = []
    seen = np.zeros(len(org), bool)
    nxt_l = nxt.tolist()
    for h0 in range(len(org)):
        if seen[h0]:
            continue
        budget.tick("walking the faces of the contours")
        ring = []
        h = h0
        while not seen[h]:
            seen[h] = True
            ring.append(org[h])
            h = nxt_l[h]
        r = uniq[np.array(ring + [ring[0]])]
        rings.append(r)
    return rings


def _perimeter_param(p, box):
    """Position of boundary points along the boundary, counter-clockwise from (u0, v0)."""
    u0, u1, v0, v1 = box
    w, h = u1 - u0, v1 - v0
    eps = 1e-12 * max(w, h)
    out = np.empty(len(p))
    for i, (x, y) in enumerate(p):
        if abs(y - v0) <= eps and x < u1 - eps:
            out[i] = x - u0
        elif abs(x - u1) <= eps and y < v1 - eps:
            out[i] = w + (y - v0)
        elif abs(y - v1) <= eps and x > u0 + eps:
            out[i] = w + h + (u1 - x)
        else:
            out[i] = 2 * w + h + (v1 - y)
    return out


def _touches_all_sides(ring, box):
    u0, u1, v0, v1 = box
    return (ring[:, 0].min() <= u0 and ring[:, 0].max() >= u1 and
            ring[:, 1].min() <= v0 and ring[:, 1].max() >= v1)


def _area(ring):
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def _contains(ring, q):
    """Point in closed polygon (even-odd rule)."""
    x, y = ring[:-1, 0], ring[:-1, 1]
    x2, y2 = ring[1:, 0], ring[1:, 1]
    cond = (y > q[1]) != (y2 > q[1])
    with np.errstate(all="ignore"):
        xc = x + (q[1] - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(cond & (q[0] < xc)) % 2)


def _smallest_container(rings, q, exclude_area):
    best, best_area = None, np.inf
    for i, r in enumerate(rings):
        a = _area(r)
        if a <= exclude_area * (1 + 1e-9) or a >= best_area:
            continue
        if _contains(r, q):
            best, best_area = i, a
    return best


def _inside_point(ring, holes):
    """A point well inside the polygon with holes: the middle of the widest interior
    interval of a horizontal scanline, tried at a few heights."""
    rings = [ring] + list(holes)
    ys = np.unique(np.concatenate([r[:, 1] for r in rings]))
    best, best_w = None, -1.0
    if len(ys) < 2:
        return ring[0].copy()
    cands = 0.5 * (ys[:-1] + ys[1:])
    gaps = ys[1:] - ys[:-1]
    picks = np.unique(np.r_[np.argsort(gaps)[-3:], np.searchsorted(cands, np.median(ys)) - 1,
                            len(cands) // 2])
    for y in cands[np.clip(picks, 0, len(cands) - 1)]:
        xs = []
        for r in rings:
            a, b = r[:-1], r[1:]
            cond = (a[:, 1] > y) != (b[:, 1] > y)
            t = (y - a[cond, 1]) / (b[cond, 1] - a[cond, 1])
            xs.append(a[cond, 0] + t * (b[cond, 0] - a[cond, 0]))
        xs = np.sort(np.concatenate(xs))
        for i in range(0, len(xs) - 1, 2):
            w = xs[i + 1] - xs[i]
            if w > best_w:
                best_w, best = w, np.array([0.5 * (xs[i] + xs[i + 1]), y])
    return best if best is not None else ring[0].copy()


# ----------------------------------------------------------------- surface areas
_GL = {}


def _gauss(n):
    if n not in _GL:
        x, w = np.polynomial.legendre.leggauss(n)
        _GL[n] = (0.5 * (x + 1.0), 0.5 * w)
    return _GL[n]


class _Jacobian:
    """||S_u x S_v|| of a 3-D surface spline at (u, v) points, from its Bezier pieces."""

    def __init__(self, geometry):
        pieces, (bu, bv) = geometry.bezier_pieces()
        if not geometry.rational:
            pieces = np.concatenate([pieces, np.ones(pieces.shape[:-1] + (1,))], axis=-1)
        self.pieces = pieces  # (S0, S1, k0, k1, 4)
        self.bu, self.bv = np.asarray(bu, float), np.asarray(bv, float)
        # the hodograph pieces once, not per quadrature node (the same numbers)
        k0, k1 = pieces.shape[2:4]
        self.du = (k0 - 1) * np.diff(pieces, axis=2) if k0 > 1 else \
            np.zeros_like(pieces[:, :, :1])
        self.dv = (k1 - 1) * np.diff(pieces, axis=3) if k1 > 1 else \
            np.zeros_like(pieces[:, :, :, :1])

    def __call__(self, u, v):
        bu, bv = self.bu, self.bv
        i = np.clip(np.searchsorted(bu, u, side="right") - 1, 0, len(bu) - 2)
        j = np.clip(np.searchsorted(bv, v, side="right") - 1, 0, len(bv) - 2)
        wu, wv = bu[i + 1] - bu[i], bv[j + 1] - bv[j]
        s, t = (u - bu[i]) / wu, (v - bv[j]) / wv
        c = self.pieces[i, j]  # (n, k0, k1, 4)
        k0, k1 = c.shape[1:3]
        Bs, Bt = bernstein(k0, s), bernstein(k1, t)
        cu, cv = self.du[i, j], self.dv[i, j]
        Ds, Dt = bernstein(max(k0 - 1, 1), s), bernstein(max(k1 - 1, 1), t)
        h = np.einsum("ni,nijd,nj->nd", Bs, c, Bt)
        hu = np.einsum("ni,nijd,nj->nd", Ds, cu, Bt) / wu[:, None]
        hv = np.einsum("ni,nijd,nj->nd", Bs, cv, Dt) / wv[:, None]
        w = h[:, 3:]
        X = h[:, :3] / w
        Su = (hu[:, :3] - X * hu[:, 3:]) / w
        Sv = (hv[:, :3] - X * hv[:, 3:]) / w
        return np.linalg.norm(np.cross(Su, Sv), axis=1)


def _split_at_knots(p, q, bu, bv):
    """Cut polygon edges p[i] -> q[i] where they cross a knot line of the geometry, so
    that the integrand is smooth along every part."""
    d = q - p
    taus = [np.zeros(len(p)), np.ones(len(p))]
    edge = [np.arange(len(p)), np.arange(len(p))]
    for axis, knots in ((0, bu[1:-1]), (1, bv[1:-1])):
        if knots.size == 0:
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (knots[None, :] - p[:, axis, None]) / d[:, axis, None]
        i, j = np.nonzero((t > 0) & (t < 1))
        taus.append(t[i, j])
        edge.append(i)
    tau, edge = np.concatenate(taus), np.concatenate(edge)
    order = np.lexsort((tau, edge))
    tau, edge = tau[order], edge[order]
    inner = np.flatnonzero(edge[1:] == edge[:-1])  # consecutive cuts of one edge
    e, t0, t1 = edge[inner], tau[inner], tau[inner + 1]
    return p[e] + t0[:, None] * d[e], p[e] + t1[:, None] * d[e]


_NODES_PER_STEP = 1 << 15  # quadrature nodes per Jacobian call (~16 MiB of gathered pieces)


def _green(ring, jac, order_o, order_i):
    """Integral of jac over the polygon ring (signed by orientation), Green's theorem:
    the sum over edges of the integral of F dv, F(u, v) = integral of jac from u_ref to
    u, with Gauss-Legendre rules along the edges (cut at knot lines) and along u (cut at
    the u knots)."""
    p, q = _split_at_knots(ring[:-1], ring[1:], jac.bu, jac.bv)
    # long edges (domain boundary, knot lines) in parts of at most 1/64 of the domain
    span = max(jac.bu[-1] - jac.bu[0], jac.bv[-1] - jac.bv[0])
    parts = np.maximum(1, np.ceil(np.hypot(*(q - p).T) * 64 / span)).astype(int)
    if parts.max() > 1:
        e = np.repeat(np.arange(len(p)), parts)
        j = np.arange(len(e)) - np.repeat(np.cumsum(parts) - parts, parts)
        t0, t1 = j / parts[e], (j + 1) / parts[e]
        d = q - p
        p, q = p[e] + t0[:, None] * d[e], p[e] + t1[:, None] * d[e]
    dv = q[:, 1] - p[:, 1]
    live = dv != 0
    p, q, dv = p[live], q[live], dv[live]
    if len(p) == 0:
        return 0.0
    xo, wo = _gauss(order_o)
    nodes = p[:, None, :] + xo[None, :, None] * (q - p)[:, None, :]  # (E, no, 2)
    un, vn = nodes[..., 0].ravel(), nodes[..., 1].ravel()
    u_ref = float(ring[:, 0].min())
    cuts = jac.bu[(jac.bu > u_ref) & (jac.bu < un.max())]
    edges = np.concatenate([[u_ref], cuts])
    budget.check(3 * 8.0 * un.size * edges.size,
                 f"an area quadrature over {un.size:,} nodes and {edges.size:,} knot intervals",
                 "raise the contour tolerance or the work budget")
    a = np.minimum(edges[None, :], un[:, None])                       # (M, K)
    b = np.minimum(np.r_[edges[1:], np.inf][None, :], un[:, None])    # (M, K)
    m, k = np.nonzero(b > a)  # the knot intervals each inner integral really spans
    width = (b - a)[m, k]
    xi, wi = _gauss(order_i)
    s = a[m, k, None] + xi * width[:, None]                           # (V, ni)
    su, sv = s.ravel(), np.repeat(vn[m], order_i)
    g = np.empty(su.size)
    for first in range(0, su.size, _NODES_PER_STEP):  # bounded memory, a tick per step
        budget.tick("integrating the sign regions' surface areas")
        part = slice(first, first + _NODES_PER_STEP)
        g[part] = jac(su[part], sv[part])
    g = g.reshape(s.shape)
    F = np.bincount(m, weights=(g @ wi) * width, minlength=len(un))
    return float(np.einsum("en,n,e->", F.reshape(nodes.shape[:2]), wo, dv))


def _surface_areas(regions, geometry, tol, order):
    jac = _Jacobian(geometry)
    lo = max(2, (3 * order) // 4)
    outer, outer_lo = 4, 3  # edges are short (cut at knots and at 1/64): F is smooth on them
    # a sample of the integrand for the chord-error term
    (u0, u1), (v0, v1) = geometry.domain
    gu, gv = np.meshgrid(np.linspace(u0, u1, 33), np.linspace(v0, v1, 33), indexing="ij")
    gmax = float(jac(gu.ravel(), gv.ravel()).max())
    for r in regions:
        budget.tick("integrating the sign regions' surface areas")
        rings = [r.outer] + list(r.holes)
        hi_val = sum(_green(x, jac, outer, order) for x in rings)
        lo_val = sum(_green(x, jac, outer_lo, lo) for x in rings)
        perim = sum(float(np.hypot(*np.diff(x, axis=0).T).sum()) for x in rings)
        r.area = hi_val
        r.area_error = abs(hi_val - lo_val) + tol * perim * gmax
