"""Unrolling ruled strips onto the plane (thesis 5.3.1, Fig. 5.12).

Each strip's rails are refined identically (``core.layout.refine``; for a strip with
developable rulings, rail B's vertices are the images of rail A's under the ruling
correspondence, ``refine.refine_corresponded``, so every quad spans two rulings of the
developable strip and is planar up to the contour's accuracy), each quad
A_k A_k+1 B_k+1 B_k is split along its shorter diagonal, and the 2n triangles are laid out
preserving every edge length. The layout is vectorised: at each base-rail vertex A_k the
triangle angles (atan2(‖a × b‖, a · b), stable for thin and degenerate triangles) give the
angle α_k from A_k→A_k+1 to A_k→B_k and β_k from A_k→B_k to A_k→A_k-1, so the rail turns by
π - α_k - β_k (a cumulative sum gives every edge direction) and B_k sits at ‖A_k B_k‖ along
θ_k + α_k. Every triangle then has two sides and their included angle from 3-D, so it is
congruent to its 3-D triangle: edge lengths are kept up to rounding. The base rail is the
one without zero-length edges (a pole collapses one rail to a point: the strip is a fan).

A strip whose outline crosses itself on the plane is split at a ruling in the middle of
its parameter range, recursively (a locally injective map of a disk whose boundary is
simple is injective, so a simple outline means no overlap).
"""
import numpy as np

from .refine import refine_corresponded, refine_rails


class FlatPiece:
    """One unrolled strip (or part of one).

    points3d (2m, 3): rail A then rail B (the strip's C1 and C2) at the common parameters;
    points2d (2m, 2): the same vertices on the plane; triangles (T, 3): indices into both;
    outline: vertex indices of the boundary loop (A forward, B backward, counter-clockwise);
    params (m,): the parameters of rail A (rail B's are the same for the isoparametric
rulings, their images under ``strip.correspondence`` otherwise: ``params_b``); strip: the
    RuledStrip; surface_index: the source
    surface; chord_bound: proven distance between the smooth strip and the triangles;
    edge_error: the worst relative edge-length change (rounding only)."""

    def __init__(self, points3d, points2d, triangles, params, strip, surface_index,
                 chord_bound, params_b=None):
        self.points3d = points3d
        self.points2d = points2d
        self.triangles = triangles
        self.params = params
        self.params_b = params if params_b is None else params_b
        self.strip = strip
        self.surface_index = surface_index
        self.chord_bound = float(chord_bound)
        self.outline = outline_indices(points2d, len(params))
        self.edge_error = edge_length_error(points3d, points2d, triangles)

    @property
    def count(self):
        return len(self.params)

    def insert_outline_vertex(self, position, t):
        """Put a new vertex on outline edge ``position`` (outline[position] to the next
        outline vertex) at fraction ``t``: appended after the 2m rail vertices, its 3-D and
        flat points the same affine combination of the edge's ends (the edge is straight in
        both, so both sub-edges keep the edge's length ratio exactly), and the triangle on
        that edge split in two at it, so every outline edge stays a triangle side (seams
        along part of an edge: ``seams.find_seams``). Returns the new vertex's index, or
        None where no triangle has that edge (the piece is left unchanged)."""
        loop = self.outline
        a, b = int(loop[position]), int(loop[(position + 1) % len(loop)])
        rep = outline_vertex_map(self)[self.triangles]
        has_a, has_b = rep == a, rep == b
        hit = np.flatnonzero(has_a.any(axis=1) & has_b.any(axis=1))
        if hit.size == 0:
            return None
        tri = self.triangles[hit[0]]
        i, j = int(np.argmax(has_a[hit[0]])), int(np.argmax(has_b[hit[0]]))
        new = len(self.points3d)
        self.points3d = np.vstack([self.points3d,
                                   (1 - t) * self.points3d[a] + t * self.points3d[b]])
        self.points2d = np.vstack([self.points2d,
                                   (1 - t) * self.points2d[a] + t * self.points2d[b]])
        first, second = tri.copy(), tri.copy()
        first[j], second[i] = new, new
        self.triangles = np.vstack([np.delete(self.triangles, hit[0], axis=0),
                                    first, second])
        self.outline = np.insert(loop, position + 1, new)
        self.edge_error = edge_length_error(self.points3d, self.points2d, self.triangles)
        return new

    def area2d(self):
        return triangle_areas(self.points2d, self.triangles).sum()

    def area3d(self):
        return triangle_areas(self.points3d, self.triangles).sum()


def outline_indices(points2d, m):
    """Boundary loop A_0 .. A_m-1, B_m-1 .. B_0 without repeated vertices (a collapsed
    rail, a pole, contributes one vertex)."""
    loop = np.concatenate([np.arange(m), np.arange(2 * m - 1, m - 1, -1)])
    pts = points2d[loop]
    size = max(float(np.ptp(pts, axis=0).max()), 1e-300)
    keep = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=-1) > 1e-12 * size
    return loop[keep]


def outline_vertex_of(points2d, m):
    """Per vertex of a flat piece (2m points), the vertex of its outline
    (``outline_indices``) at its place: itself, or for a repeat of a collapsed rail (a
    pole) the outline vertex it repeats, so the triangles can be welded onto the outline."""
    loop = np.concatenate([np.arange(m), np.arange(2 * m - 1, m - 1, -1)])
    keep = np.isin(loop, outline_indices(points2d, m))
    last = np.maximum.accumulate(np.where(keep, np.arange(len(loop)), -1))
    last[last < 0] = np.flatnonzero(keep)[-1]  # repeats before the first kept: cyclic
    rep = np.empty(2 * m, dtype=np.int64)
    rep[loop] = loop[last]
    return rep


def outline_vertex_map(piece):
    """``outline_vertex_of`` for a FlatPiece, the vertices inserted on its outline
    (``FlatPiece.insert_outline_vertex``, after the 2m rail vertices) mapping to themselves."""
    m = piece.count
    rep = outline_vertex_of(piece.points2d[:2 * m], m)
    return np.concatenate([rep, np.arange(2 * m, len(piece.points2d))])


def triangle_areas(points, triangles):
    a, b, c = (points[triangles[:, i]] for i in range(3))
    if points.shape[1] == 2:
        return 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=-1)


def _edges(triangles):
    return np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])


def edge_length_error(points3d, points2d, triangles):
    """max over triangle edges of |ℓ_2D - ℓ_3D| / ℓ_3D (edges of positive length)."""
    e = _edges(triangles)
    l3 = np.linalg.norm(points3d[e[:, 0]] - points3d[e[:, 1]], axis=-1)
    l2 = np.linalg.norm(points2d[e[:, 0]] - points2d[e[:, 1]], axis=-1)
    scale = max(float(l3.max()), 1e-300) if l3.size else 1.0
    keep = l3 > 1e-12 * scale
    if not keep.any():
        return 0.0
    return float(np.max(np.abs(l2[keep] - l3[keep]) / l3[keep]))


def _angle(apex, p, q):
    """Unsigned angle p-apex-q, rows (n, 3); 0 where a side has zero length."""
    a, b = p - apex, q - apex
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("ij,ij->i", a, b))


def triangulate(A, B):
    """Triangles of the quads between rails A, B (m, 3) along the shorter diagonal:
    ``(triangles (2(m-1), 3) into [A; B], diagonal (m-1,) bool: True for A_k B_k+1)``."""
    m = len(A)
    k = np.arange(m - 1)
    diag = (np.linalg.norm(A[:-1] - B[1:], axis=-1) <= np.linalg.norm(A[1:] - B[:-1], axis=-1))
    a0, a1, b0, b1 = k, k + 1, m + k, m + k + 1
    t1 = np.where(diag[:, None], np.stack([a0, a1, b1], 1), np.stack([a0, a1, b0], 1))
    t2 = np.where(diag[:, None], np.stack([a0, b1, b0], 1), np.stack([a1, b1, b0], 1))
    return np.stack([t1, t2], 1).reshape(-1, 3), diag


def layout(A, B, diag):
    """Planar positions (A2, B2) of rails A, B (m, 3) with quads split as ``diag`` says,
    rail A from the origin along +x, B on its left (see the module docstring)."""
    m = len(A)
    a0, a1, b0, b1 = A[:-1], A[1:], B[:-1], B[1:]
    # α_k (k < m - 1): angle at A_k inside quad k between A_k B_k and A_k A_k+1
    alpha = np.where(diag, _angle(a0, b0, b1) + _angle(a0, b1, a1), _angle(a0, b0, a1))
    # β_k (k >= 1): angle at A_k inside quad k - 1 between A_k A_k-1 and A_k B_k
    beta = np.where(diag, _angle(a1, a0, b1), _angle(a1, a0, b0) + _angle(a1, b0, b1))
    turn = np.pi - alpha[1:] - beta[:-1]
    theta = np.concatenate([[0.0], np.cumsum(turn)])  # direction of A_k A_k+1
    length = np.linalg.norm(a1 - a0, axis=-1)
    steps = length[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1)
    A2 = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    phi = np.concatenate([theta + alpha, [theta[-1] + np.pi - beta[-1]]])  # A_k B_k
    ruling = np.linalg.norm(B - A, axis=-1)
    B2 = A2 + ruling[:, None] * np.stack([np.cos(phi), np.sin(phi)], 1)
    return A2, B2


def _segments_cross(loop):
    """True when the closed polygon ``loop`` (n, 2) has two non-adjacent edges that cross
    or touch (zero-length edges dropped first)."""
    keep = np.linalg.norm(loop - np.roll(loop, 1, axis=0), axis=-1) > 1e-12 * max(
        float(np.ptp(loop, axis=0).max()), 1e-300)
    loop = loop[keep]
    n = len(loop)
    if n < 4:
        return False
    p, q = loop, np.roll(loop, -1, axis=0)
    e = q - p

    def side(points):
        """side[i, j] = orient(p_i, q_i, points_j) = e_i × points_j - e_i × p_i."""
        return (np.outer(e[:, 0], points[:, 1]) - np.outer(e[:, 1], points[:, 0])
                - (e[:, 0] * p[:, 1] - e[:, 1] * p[:, 0])[:, None])

    d_start, d_end = side(p), side(q)  # edge i against the ends of edge j
    # orientations at rounding level are zero (collinear, e.g. the straight rails of a
    # flat strip): their signs are noise, and a touch is not a crossing
    noise = 1e-12 * np.linalg.norm(e, axis=1)[:, None] * float(np.abs(loop).max() + np.ptp(loop))
    d_start = np.where(np.abs(d_start) <= noise, 0.0, d_start)
    d_end = np.where(np.abs(d_end) <= noise, 0.0, d_end)
    crossing = (d_start * d_end < 0) & (d_start.T * d_end.T < 0)
    i, j = np.triu_indices(n, 2)
    ok = (j - i) % n != n - 1  # adjacent through the closing edge
    return bool(np.any(crossing[i[ok], j[ok]]))


def _base_rail_ok(rail):
    lengths = np.linalg.norm(np.diff(rail, axis=0), axis=-1)
    return bool(np.all(lengths > 1e-12 * max(float(lengths.max()), 1e-300)))


def unroll_quads(A, B):
    """Triangles and planar vertices of the strip between rails A, B (m, 3):
    ``(points2d (2m, 2), triangles)``; raises ValueError if both rails have zero-length
    edges (no base rail to lay out from)."""
    triangles, diag = triangulate(A, B)
    if _base_rail_ok(A):
        A2, B2 = layout(A, B, diag)
    elif _base_rail_ok(B):
        # lay out from B: swapping the rails mirrors the strip, so mirror back (y -> -y)
        B2, A2 = layout(B, A, ~diag)
        A2, B2 = A2 * [1.0, -1.0], B2 * [1.0, -1.0]
    else:
        raise ValueError("strip: both rails have zero-length edges; it cannot be unrolled")
    for rail3, rail2 in ((A, A2), (B, B2)):  # a collapsed rail is one point on paper too
        if np.all(rail3 == rail3[:1]):
            rail2[:] = rail2.mean(axis=0)
    return np.concatenate([A2, B2]), triangles


def _pieces_of(A, B, params, bound, strip, surface_index, lo, hi, out):
    """``params`` (2, m): the parameters of rails A and B."""
    points2d, triangles = unroll_quads(A[lo:hi + 1], B[lo:hi + 1])
    m = hi - lo + 1
    outline = points2d[outline_indices(points2d, m)]
    if hi - lo >= 2 and _segments_cross(outline):
        mid = (lo + hi) // 2
        _pieces_of(A, B, params, bound, strip, surface_index, lo, mid, out)
        _pieces_of(A, B, params, bound, strip, surface_index, mid, hi, out)
        return
    points3d = np.concatenate([A[lo:hi + 1], B[lo:hi + 1]])
    out.append(FlatPiece(points3d, points2d, triangles, params[0][lo:hi + 1], strip,
                         surface_index, float(bound[lo:hi].max()), params[1][lo:hi + 1]))


def unroll(strips, chord_tol, surface_index=0):
    """Flat pieces of one surface's strips (in span order, as ``ruled_approximation``
    returns them): rails refined identically within ``chord_tol`` (shared seams), each
    strip unrolled, split where it would overlap itself."""
    if not strips:
        return []
    rails = [strips[0].rails[0]] + [strip.rails[1] for strip in strips]
    maps = [getattr(strip, "correspondence", None) for strip in strips]
    if all(m is None for m in maps):
        params, points, bound = refine_rails(rails, chord_tol)
        params = np.broadcast_to(params, (len(rails), len(params)))
    else:  # developable rulings: rail vertices paired along each correspondence
        params, points, bound = refine_corresponded(rails, maps, chord_tol)
    pieces = []
    for index, strip in enumerate(strips):
        _pieces_of(points[index], points[index + 1], params[index:index + 2], bound, strip,
                   surface_index, 0, len(bound), pieces)
    return pieces
