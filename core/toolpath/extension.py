"""Open surfaces extended along their cross-boundary tangents where their offsets must meet
(thesis 5.2.2: "For open surfaces, one solution that forms correct intersection curves is
to extend them in the cross boundary tangent directions").

The extension. Across the boundary v = v1 of S (homogeneous coefficients when rational)

    E(u, v) = S(u, v1) + (v − v1) · S_v(u, v1),     v in [v1, v1 + L],

exactly: S(·, v1) is the last coefficient row P_n of the clamped S and S_v(·, v1) the last
row p (P_n − P_{n−1}) / (v1 − t_n) of its derivative, both in the u basis of S. E is linear
in v; ``extend_surface`` writes it degree-elevated to S's degree p in v (its Bézier rows
P_n + (j / p) L S_v, j = 0..p) and joins it to S with the knot v1 of multiplicity p − 1:
E matches S and S_v at v1, so the spline is C¹ there and the knot of multiplicity p (the
C⁰ join) loses one copy exactly (the dropped row is the one Boehm insertion would put
back). One Spline, equal to S on the old domain. Rational: the extension's weights are
w + (v − v1) w_v, linear in v, positive on the extension iff positive at its far end, which
bounds L (``admissible_length``). The same for v = v0 and for the u boundaries.

Which boundaries: of the model's smooth pieces, a boundary is extended when it is *free*
(no interior sample lies on another boundary of the model within ``tol``: shared smooth
seams and the teapot body's closing seam never), not degenerate (a pole: the boundary's
control points coincide; nor a vanishing cross-boundary speed), and its extension's ball
centres come within r of a surface that is not a neighbour of the piece (sharing a
boundary): the extended offset must meet another surface's offset (a sampled test: it only
decides what to try; what is kept is decided below).

How far: L is the parameter length that carries the extension ``reach`` (default 2 r)
away from the boundary at every sampled boundary point: E(u, v1 + L) − S(u, v1) has length
L w ‖S_v‖ / (w + L w_v) (the Cartesian speed ‖S_v‖, weight w and weight derivative w_v at
the boundary; for a polynomial S, L ‖S_v‖), so L = max over the samples of
reach · w / (w ‖S_v‖ − reach · w_v), times 1.05.

The passes on an extension: the extension piece (E on [v1, v1 + L], linear in v) gets its
own adaptive isocurves (Alg. 5.1) running *across* the boundary, so the spacing
certificate of the piece is its own proof (``max_spacing`` of the model is the largest of
all pieces, extensions included); its own offset by r with its own proven bound, which
may not exceed the model's own (else the extension is left out), so the clearance bound
and the passes on the original surfaces are unchanged. All passes go through the same
trim (``clearance.trim_passes``): every kept point of an extended pass has the
certificate of every other pass against the *real* surfaces (the extensions are not
part of the model's mesh). Then the rule of the extension: along each cross line (the full extension offset isocurve at the pass's fixed
parameter, flattened and densified as the trim does) the first checked point from the
boundary that fails (trim's test) must be a cut by Ô: within one tool radius of path
after it the ball itself (not the shaft) comes within the check radius ρ of the model mesh
(``ball_meets``, exact point-triangle distances). Then the extension's kept points before
that first failure stay; otherwise (the extension runs into air beyond a free edge, or
only the shaft stops it) the line's extension points are dropped.
"""
import numpy as np

from .. import budget
from ..offset import offset
from ..spline import Spline
from .clearance import facing_up
from .flatten import flatten_isocurves, flatten_passes
from .isocurves import adaptive_isocurves
from .spacing import RunningNet

BOUNDARIES = ((0, 0), (0, 1), (1, 0), (1, 1))  # (axis, end): end 0 is the low parameter
_SAMPLES = 17  # boundary samples for the tests of shared and degenerate boundaries
_POLYLINE = 513  # samples of the other boundaries' polylines (shared test)
_LENGTH_MARGIN = 1.05
_PROBE_LINES, _PROBE_STEPS = 17, 9  # the sampled test of use: cross lines x steps
# model samples about 0.25 r apart; "who is met" looks 1.25 r far (the sampling's slack)
_SAMPLE_SPACING, _SAMPLE_CELL = 0.25, 1.25


def boundary_rows(surface, axis, end):
    """(row, tangent, other knots) of the clamped ``surface`` at its boundary ``axis``
    = low (end 0) or high (end 1) value: the homogeneous coefficient rows of S and of
    ∂S/∂t_axis there, in the basis of the other axis (exact, the end rows of the spline
    and of its derivative)."""
    s = surface.clamped()
    if s.orders[axis] < 2:
        raise ValueError(f"axis {axis}: order {s.orders[axis]} has no boundary tangent")
    rows = np.moveaxis(s.coefs, axis, 0)
    k, p = s.knots[axis], s.orders[axis] - 1
    n = len(rows) - 1
    if end:
        return rows[n], p * (rows[n] - rows[n - 1]) / (k[-1] - k[n]), s.knots[1 - axis]
    return rows[0], p * (rows[1] - rows[0]) / (k[p + 1] - k[0]), s.knots[1 - axis]


def admissible_length(surface, axis, end):
    """The largest parameter length L for which the extension's weights stay positive
    (inf for a polynomial surface): far-end weights w ± L w_t > 0 at every coefficient."""
    if not surface.rational:
        return np.inf
    row, tangent, _ = boundary_rows(surface, axis, end)
    w, slope = row[..., -1], (tangent[..., -1] if end else -tangent[..., -1])
    falling = slope < 0
    if not falling.any():
        return np.inf
    return float((w[falling] / -slope[falling]).min())


def _check_length(surface, axis, end, length):
    length = float(length)
    if not np.isfinite(length) or length <= 0:
        raise ValueError(f"extension length must be positive, got {length}")
    if not length < admissible_length(surface, axis, end):
        raise ValueError(f"extension length {length:g} makes a weight of the extension "
                         f"non-positive (at most {admissible_length(surface, axis, end):g})")
    return length


def extend_surface(surface, axis, end, length):
    """``surface`` extended across its boundary ``axis`` = low (end 0) / high (end 1) by
    the parameter ``length`` along its cross-boundary tangent (module docstring): one
    Spline, degree-elevated to the surface's degree along ``axis``, joined C¹ with knot
    multiplicity p − 1 (p for p = 1), equal to the surface on its old domain."""
    length = _check_length(surface, axis, end, length)
    s = surface.clamped()
    row, tangent, _ = boundary_rows(s, axis, end)
    rows = np.moveaxis(s.coefs, axis, 0)
    k, p = s.knots[axis], s.orders[axis] - 1
    j = np.arange(p + 1, dtype=float) / p
    shape = (-1,) + (1,) * row.ndim
    if end:
        bezier = row[None] + (j * length).reshape(shape) * tangent[None]
        new_rows = np.concatenate([rows, bezier[1:]])
        knots = np.concatenate([k[:-1], np.full(p + 1, k[-1] + length)])
        join = len(rows) - 1
    else:
        bezier = row[None] + ((j - 1.0) * length).reshape(shape) * tangent[None]
        new_rows = np.concatenate([bezier[:-1], rows])
        knots = np.concatenate([np.full(p + 1, k[0] - length), k[1:]])
        join = p
    if p >= 2:  # C¹ at the join: one copy of the knot goes with the join row
        new_rows = np.delete(new_rows, join, axis=0)
        at = int(np.searchsorted(knots, k[-1] if end else k[0], side="left"))
        knots = np.delete(knots, at)
    all_knots = list(s.knots)
    all_knots[axis] = knots
    return Spline(all_knots, np.moveaxis(new_rows, 0, axis), s.rational)


def extension_piece(surface, axis, end, length):
    """The extension alone: E on [t1, t1 + L] (end 1) or [t0 − L, t0] (end 0), linear
    along ``axis`` (order 2), the same geometry as ``extend_surface`` beyond the old
    domain."""
    length = _check_length(surface, axis, end, length)
    row, tangent, other = boundary_rows(surface, axis, end)
    lo, hi = surface.domain[axis]
    if end:
        rows, t = np.stack([row, row + length * tangent]), (hi, hi + length)
    else:
        rows, t = np.stack([row - length * tangent, row]), (lo - length, lo)
    knots = [None, None]
    knots[axis], knots[1 - axis] = np.array([t[0], t[0], t[1], t[1]]), other
    return Spline(knots, np.moveaxis(rows, 0, axis), surface.rational)


def _homogeneous(knots, row, t):
    return Spline(knots, row)(t)  # the rows are homogeneous: evaluate them as polynomial


def _boundary_sample(surface, axis, end, count):
    """(params, boundary points (count, 3), homogeneous S and S_t there)."""
    row, tangent, other = boundary_rows(surface, axis, end)
    lo, hi = surface.domain[1 - axis]
    t = np.linspace(lo, hi, count)
    H, D = _homogeneous([other], row, t), _homogeneous([other], tangent, t)
    points = H[:, :3] / H[:, 3:] if surface.rational else H
    return t, points, H, D


def extension_length(surface, axis, end, reach):
    """The parameter length carrying the extension ``reach`` away from the boundary at
    every sampled boundary point (module docstring), or None where it cannot (a vanishing
    cross-boundary speed, a rational boundary that approaches a limit, a weight that
    would turn non-positive)."""
    _, _, H, D = _boundary_sample(surface, axis, end, 4 * _SAMPLES)
    if surface.rational:
        w, dw = H[:, -1], (D[:, -1] if end else -D[:, -1])
        speed = np.linalg.norm(D[:, :3] * w[:, None] - H[:, :3] * D[:, 3:], axis=1) / w ** 2
    else:
        w, dw = np.ones(len(H)), np.zeros(len(H))
        speed = np.linalg.norm(D, axis=1)
    size = float(np.ptp(H[:, :3] / (w[:, None] if surface.rational else 1.0), axis=0).max())
    denominator = w * speed - reach * dw
    if not (speed > 1e-9 * max(size, reach)).all() or not (denominator > 0).all():
        return None
    length = _LENGTH_MARGIN * float((reach * w / denominator).max())
    if not length < 0.5 * admissible_length(surface, axis, end):
        return None
    return length


def _segment_distance(points, a, b):
    """Distances (P, S) from points (P, 3) to segments a→b (S, 3)."""
    ab = b - a
    t = np.einsum("psk,sk->ps", points[:, None] - a[None], ab) / \
        np.maximum((ab * ab).sum(1), 1e-300)
    foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - foot, axis=-1)


def free_boundaries(surfaces, tol):
    """(free, neighbours): ``free`` the (piece, axis, end) boundaries none of whose
    interior samples lies within ``tol`` of another boundary of the model (own other
    boundaries included: a closed surface's seam), ``neighbours[i]`` the pieces sharing a
    boundary with piece i."""
    keys = [(i, a, e) for i in range(len(surfaces)) for a, e in BOUNDARIES]
    lines = np.stack([_boundary_sample(surfaces[i], a, e, _POLYLINE)[1] for i, a, e in keys])
    samples = lines[:, ::(_POLYLINE - 1) // (_SAMPLES - 1)][:, 1:-1]
    lo, hi = lines.min(1) - tol, lines.max(1) + tol
    slo, shi = samples.min(1), samples.max(1)
    # candidate pairs: the samples' box meets the other line's grown box
    overlap = ((slo[:, None] <= hi[None]) & (shi[:, None] >= lo[None])).all(-1)
    np.fill_diagonal(overlap, False)
    shared = np.zeros(len(keys), bool)
    neighbours = [set() for _ in surfaces]
    for k, other in zip(*np.nonzero(overlap)):
        i, j = keys[k][0], keys[other][0]
        if shared[k] and (i == j or j in neighbours[i]):
            continue  # this pair could add nothing
        a, b = lines[other, :-1], lines[other, 1:]
        # only the segments whose box comes within tol of the samples' box
        near = ((np.minimum(a, b) <= shi[k] + tol) & (np.maximum(a, b) >= slo[k] - tol)).all(1)
        if not near.any():
            continue
        if (_segment_distance(samples[k], a[near], b[near]).min(1) <= tol).any():
            shared[k] = True
            if i != j:
                neighbours[i].add(j)
                neighbours[j].add(i)
    return [key for key, s in zip(keys, shared) if not s], neighbours


def _degenerate(surface, axis, end, tol):
    """A pole: the boundary's sampled points all within ``tol`` of their mean."""
    _, points, _, _ = _boundary_sample(surface, axis, end, _SAMPLES)
    return float(np.linalg.norm(points - points.mean(0), axis=1).max()) <= tol


def _sampled_normals(surface, u, v, sign):
    n = np.cross(surface.derivative(0)(u, v), surface.derivative(1)(u, v))
    length = np.linalg.norm(n, axis=1)
    return sign * n / np.where(length > 0, length, 1.0)[:, None], length > 0


class _SampledModel:
    """Points sampled on every piece's uniform parameter grid (about ``spacing`` apart),
    binned in cubes of side ``cell`` for "which centres come within ``cell`` of a point of
    these pieces" queries."""

    def __init__(self, surfaces, spacing, cell, indices):
        points, owners = [], []
        for index in indices:
            s = surfaces[index]
            lo, hi = s.coef_bounds()
            n = int(np.clip(np.ceil(float(np.linalg.norm(hi - lo)) / spacing) + 1, 5, 129))
            (u0, u1), (v0, v1) = s.domain
            grid = s.grid(np.linspace(u0, u1, n), np.linspace(v0, v1, n)).reshape(-1, 3)
            points.append(grid)
            owners.append(np.full(len(grid), index))
        points, owners = np.concatenate(points), np.concatenate(owners)
        self.cell, self.origin = float(cell), points.min(0) - 2.0 * cell
        key = self._key(np.floor((points - self.origin) / self.cell).astype(np.int64))
        order = np.argsort(key, kind="stable")
        self.points, self.owners, self.keys = points[order], owners[order], key[order]

    @staticmethod
    def _key(ijk):
        ijk = np.maximum(ijk, 0)  # centres below the origin: no point is there anyway
        return (ijk[..., 0] * 1_000_003 + ijk[..., 1]) * 1_000_033 + ijk[..., 2]

    def near(self, centres, excluded, radius=None):
        """Per centre: a point of a piece not in ``excluded`` lies within ``radius``
        (at most, and by default, ``cell``)."""
        radius = self.cell if radius is None else min(float(radius), self.cell)
        ijk = np.floor((centres - self.origin) / self.cell).astype(np.int64)
        shifts = np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), -1).reshape(-1, 3)
        keys = self._key(ijk[:, None] + shifts[None]).ravel()
        start = np.searchsorted(self.keys, keys, "left")
        count = np.searchsorted(self.keys, keys, "right") - start
        centre = np.repeat(np.arange(len(keys)) // len(shifts), count)
        at = np.repeat(start, count) + np.arange(int(count.sum())) - \
            np.repeat(np.cumsum(count) - count, count)
        keep = ~np.isin(self.owners[at], list(excluded))
        centre, at = centre[keep], at[keep]
        close = np.linalg.norm(self.points[at] - centres[centre], axis=1) < radius
        out = np.zeros(len(centres), bool)
        out[centre[close]] = True
        return out


class Extension:
    """One extended boundary: ``parent`` (piece index), ``axis``, ``end``, ``length``
    (parameter), ``reach`` (distance), ``piece`` (the extension alone, a Spline), and
    after ``build_passes``: ``index`` (its surface index among the passes), ``offset``,
    ``bound``, ``isocurves``."""

    def __init__(self, parent, axis, end, length, reach, piece, excluded, samples):
        self.parent, self.axis, self.end = parent, axis, end
        self.length, self.reach, self.piece = length, reach, piece
        self.excluded, self.samples = excluded, samples  # the parent and its neighbours
        self.index = self.offset = self.bound = self.isocurves = None

    @property
    def direction(self):
        """The running direction of its passes: across the boundary."""
        return "u" if self.axis == 0 else "v"

    @property
    def boundary(self):
        """The running parameter value of the original boundary."""
        lo, hi = self.piece.domain[self.axis]
        return lo if self.end else hi


def find_extensions(surfaces, signs, radius, up=(0.0, 0.0, 1.0), reach=None, tol=None):
    """The boundaries of the model's smooth pieces ``surfaces`` to extend (module
    docstring), as :class:`Extension` s. ``reach``: the extension's length in distance
    units (default 2 r); ``tol``: how close a boundary must lie to another to be shared
    (default 1e-3 r, or 1e-6 of the model's size if larger).

    The sampled test of use: on some of 17 cross lines (9 centres each) of the extension
    the ball centre at the boundary faces up and is clear of the other (non-neighbour)
    surfaces' samples (where it is not, the surface's own passes are cut before the
    boundary already and the extension cannot add anything), and a centre farther out on
    that line comes within r of them.
    """
    r = float(radius)
    reach = 2.0 * r if reach is None else float(reach)
    if not reach > 0:
        raise ValueError(f"extension reach must be positive, got {reach}")
    lo = np.min([s.coef_bounds()[0] for s in surfaces], axis=0)
    hi = np.max([s.coef_bounds()[1] for s in surfaces], axis=0)
    size = float(np.linalg.norm(hi - lo))
    tol = max(1e-3 * r, 1e-6 * size) if tol is None else float(tol)
    free, neighbours = free_boundaries(surfaces, tol)
    candidates = []
    for i, axis, end in free:
        budget.tick("extensions")  # the time limit holds between boundaries
        s = surfaces[i]
        if _degenerate(s, axis, end, tol):
            continue
        length = extension_length(s, axis, end, reach)
        if length is None:
            continue
        piece = extension_piece(s, axis, end, length)
        # the ball centres on the extension (sampled): do they meet a non-neighbour?
        (t0, t1), (f0, f1) = piece.domain[axis], piece.domain[1 - axis]
        run = np.linspace(t0, t1, _PROBE_STEPS) if end else \
            np.linspace(t1, t0, _PROBE_STEPS)  # from the boundary outwards
        F, T = (a.ravel() for a in np.meshgrid(np.linspace(f0, f1, _PROBE_LINES), run,
                                               indexing="ij"))
        U, V = (T, F) if axis == 0 else (F, T)
        normals, ok = _sampled_normals(piece, U, V, signs[i])
        if not ok.all():
            continue  # a vanishing normal on the extension: no offset there
        excluded = neighbours[i] | {i}
        if len(excluded) < len(surfaces):
            candidates.append((i, axis, end, length, piece, excluded,
                               piece(U, V) + r * normals, normals))
    if not candidates:
        return []
    # samples only of the pieces that come near some candidate's centres (2 r: the keep
    # rule's points lie on the extension's offset, near these centres)
    lo = np.array([c[6].min(0) for c in candidates]) - 2.0 * r
    hi = np.array([c[6].max(0) for c in candidates]) + 2.0 * r
    boxes = [s.coef_bounds() for s in surfaces]
    indices = [j for j, (blo, bhi) in enumerate(boxes)
               if ((blo <= hi) & (bhi >= lo)).all(1).any()]
    samples = _SampledModel(surfaces, _SAMPLE_SPACING * r, _SAMPLE_CELL * r, indices)
    out = []
    for i, axis, end, length, piece, excluded, centres, normals in candidates:
        near = samples.near(centres, excluded, r).reshape(_PROBE_LINES, -1)
        start_free = ~near[:, 0] & (normals.reshape(_PROBE_LINES, -1, 3)[:, 0] @ up >= 0)
        if (start_free & near[:, 1:].any(1)).any():
            out.append(Extension(i, axis, end, length, reach, piece, excluded, samples))
    return out


def build_passes(extensions, signs, radius, delta, offset_tol, chord_tol, up, make_pass,
                 first_index, max_bound=np.inf):
    """Adaptive isocurves across the boundary on every extension piece (their own
    spacing proof), its offset by r (its own bound) and the flattened passes, built by
    ``make_pass(tips, centres, surface, fixed, span, direction, params)``. Extensions
    whose offset fails, or whose bound exceeds ``max_bound`` (the model's own: so the
    clearance bound, and with it the model's own passes, never change), are dropped.
    Returns (kept extensions, passes)."""
    kept, passes = [], []
    for ext in extensions:
        budget.tick("extension passes")
        try:
            iso = adaptive_isocurves(ext.piece, delta, ext.direction)
            off, bound = offset(ext.piece, signs[ext.parent] * radius, offset_tol)
        except ValueError:
            continue  # no valid offset or coverage: leave this boundary alone
        if bound > max_bound:
            continue
        ext.index = first_index + len(kept)
        ext.offset, ext.bound, ext.isocurves = off, bound, iso
        for c, (centres, params) in zip(iso, flatten_passes(off, iso, chord_tol)):
            passes.append(make_pass(centres - radius * up, centres, ext.index, c.fixed,
                                    c.span, ext.direction, params))
        kept.append(ext)
    return kept, passes


def _point_triangle_distance(points, tris):
    """Exact distance per pair from points (M, 3) to triangles (M, 3, 3)."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n = np.cross(b - a, c - a)
    nn = (n * n).sum(1)
    good = nn > 0
    safe = np.where(good, nn, 1.0)
    w = points - a
    # barycentric coordinates of the projection onto the plane
    beta = (np.cross(w, c - a) * n).sum(1) / safe
    gamma = (np.cross(b - a, w) * n).sum(1) / safe
    inside = good & (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
    plane = np.abs((w * n).sum(1)) / np.sqrt(safe)
    edges = np.full(len(points), np.inf)
    for p, q in ((a, b), (b, c), (c, a)):
        pq = q - p
        t = np.clip(((points - p) * pq).sum(1) / np.maximum((pq * pq).sum(1), 1e-300), 0, 1)
        edges = np.minimum(edges, np.linalg.norm(points - p - t[:, None] * pq, axis=1))
    return np.where(inside, np.minimum(plane, edges), edges)


def ball_meets(clearance, centres):
    """Per centre (N, 3): the ball of the check radius ρ there (without the shaft) comes
    within ρ of a triangle of the model mesh, exactly (a ball that meets a triangle
    blocks the tool, so only blocked centres are tested; a triangle within ρ of c has its
    drop-cutter height at c_xy at least c_z, so ``MeshGrid.pairs`` above c_z finds it)."""
    centres = np.asarray(centres, float).reshape(-1, 3)
    out = np.zeros(len(centres), bool)
    candidate = np.flatnonzero(~clearance.clear(centres))
    if not len(candidate):
        return out
    rho = clearance.check_radius
    local = centres[candidate] @ clearance.frame.T
    margin = 1e-9 * (1.0 + float(np.abs(local).max()))
    point, tri = clearance.grid.pairs(local[:, :2], local[:, 2] - margin, rho)
    if len(point):
        d = _point_triangle_distance(local[point], clearance.grid.triangles[tri])
        out[candidate[np.unique(point[d < rho])]] = True
    return out


def _cross_line_limits(ext, clearance, surfaces, signs, fixed_values, chord_tol, radius):
    """Per fixed value: the running parameter of the first failing checked point of the
    whole extension cross line from the boundary, when that failure is a cut by Ô (else
    the boundary itself: nothing of the extension is kept on that line)."""
    up = clearance.up
    net = RunningNet(ext.offset, 0 if ext.direction == "u" else 1, fixed_bezier=False)
    lo, hi = ext.offset.domain[0 if ext.direction == "u" else 1]
    count = len(fixed_values)
    whole = flatten_isocurves(net, fixed_values, np.full(count, lo), np.full(count, hi),
                              chord_tol)
    lines, groups, params = [], [], []
    for k, (centres, t) in enumerate(whole):
        if not ext.end:  # walk from the boundary outwards
            centres, t = centres[::-1], t[::-1]
        dense, seg, frac = clearance.densify(centres)
        nxt = np.minimum(seg + 1, len(t) - 1)
        lines.append(dense)
        params.append(t[seg] + frac * (t[nxt] - t[seg]))
        groups.append(np.full(len(dense), k))
    dense, group, dparams = np.concatenate(lines), np.concatenate(groups), \
        np.concatenate(params)
    fixed = np.asarray(fixed_values, float)[group]
    u, v = (dparams, fixed) if ext.direction == "u" else (fixed, dparams)
    ok = facing_up(surfaces, signs, np.full(len(dense), ext.index), u, v, up)
    ok[ok] = clearance.clear(dense[ok])
    limits = np.full(len(fixed_values), ext.boundary)
    fails = np.flatnonzero(~ok)
    if not len(fails):
        return limits
    first = np.full(len(fixed_values), len(dense))
    np.minimum.at(first, group[fails], fails)
    first[first == len(dense)] = -1
    # the failing points within one tool radius of path after each first failure
    steps = np.r_[0.0, np.linalg.norm(np.diff(dense, axis=0), axis=1)]
    steps[np.r_[True, group[1:] != group[:-1]]] = 0.0
    along = np.cumsum(steps)
    has = first >= 0
    start = np.where(has, first, 0)[group]
    after = (np.arange(len(dense)) >= start) & has[group] & \
        (along - along[start] <= radius) & ~ok
    cut = np.zeros(len(fixed_values), bool)
    probe = np.flatnonzero(after)
    if len(probe):  # the ball meets the mesh there, near a surface not a neighbour
        met = probe[ball_meets(clearance, dense[probe])]
        if len(met):
            met = met[np.r_[True, group[met][1:] != group[met][:-1]]]  # first per line
            cut[group[met[ext.samples.near(dense[met], ext.excluded)]]] = True
    limits[cut] = dparams[first[cut]]
    return limits


def keep_extended(kept, extensions, clearance, surfaces, signs, chord_tol, radius,
                  make_piece):
    """The trimmed passes with the rule of the extension applied (module docstring):
    the points of an extension pass are kept only before the first failure of its cross
    line from the boundary, and only when that failure is a cut by Ô. ``make_piece(p,
    centres, params)`` builds a sub-run of pass p (at least two points). Returns (passes,
    per extension: kept cutting length)."""
    by_index = {ext.index: ext for ext in extensions}
    lengths = {ext.index: 0.0 for ext in extensions}
    limits = {}
    for ext in extensions:
        fixed = sorted({p.fixed for p in kept if p.surface == ext.index})
        if fixed:
            limits[ext.index] = dict(zip(fixed, _cross_line_limits(
                ext, clearance, surfaces, signs, fixed, chord_tol, radius)))
    out = []
    for p in kept:
        ext = by_index.get(p.surface)
        if ext is None:
            out.append(p)
            continue
        limit = limits[ext.index][p.fixed]
        inside = p.params < limit if ext.end else p.params > limit
        if inside.all():
            out.append(p)
        else:
            # the points before the limit are a prefix or suffix of the run (monotone)
            take = np.flatnonzero(inside)
            if len(take) < 2:
                continue
            out.append(make_piece(p, p.centres[take], p.params[take]))
        lengths[ext.index] += out[-1].length
    return out, lengths
