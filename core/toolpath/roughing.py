"""Rough cutting (thesis 5.2.3): the stock above the model removed layer by layer with a
flat end mill, leaving an allowance for the finishing passes.

The model is triangulated on a parameter grid per surface, with the proven chord bound
``ε = ½ (M_uu h_u² + 2 M_uv h_u h_v + M_vv h_v²)`` (linear interpolation on a triangle,
M_.. the largest norms of the second-derivative splines' control points, convex hull).
At a layer z (the tool's flat bottom), the tool is a vertical cylinder of radius R from z
up. In 3-axis milling it may not enter the *shadow* of the model above it: the plan view
of every part of the model higher than z − a (a the allowance). The shadow is taken over
whole triangles (a triangle whose highest corner is above z − a − ε counts entirely), a
superset of the surface's shadow within ε. Keeping the tool axis at least R + a + ε (in
plan) from it keeps every point of the tool at least a from the surface: a surface point
higher than z − a is at least a away horizontally; a lower one is more than a below the
tool's bottom. The controller's blending tolerance (``chord_tol``, G64 P) is added to
the clearance as well. Because the tool only descends in z where the region is open above (the
shadow only grows downwards), plunges and the layer's cut stay clear as well; the same
holds for the closed teapot (its underside is in the shadow of its top).

Each layer's tool-centre region is the stock's plan rectangle minus that dilated shadow
(``core.planar``, manifold3d cross sections); it is pocketed by inward offsets at the
stepover s ≤ R: every point of the region is within s of a loop (the loops are the level
sets of the distance to its boundary), so the disc of the tool sweeps all of it.

Links (5.2.3: the tool stays down where it may). From the end of one loop to the start
of the next (rotated to start at its vertex nearest that end), in order of preference:

1. *at depth*: a straight feed move whose tool centre stays inside the band of the
   region already swept on this layer: before a loop of level j ≥ 1 every loop of the
   levels below j was cut, and they swept {x in the region: d(x, boundary) ≤ (j − 1) s
   + R} (consecutive levels are s ≤ R apart); the band is computed as the region minus
   its inward offset by that depth (manifold3d inscribes the offset's round joins, so
   the subtracted set is larger than the exact one and the band smaller). The centre
   stays in the region, so the allowance proof above holds, and the tool only passes
   through stock it has already cleared at this depth, but for at most its radius;
2. *over the layer above* (or the stock top for the first layer): up at feed to the
   previous layer's depth z', straight across with the centre inside that layer's region,
   down again by a ramp. The region above contains this one (the shadow grows
   downwards) and the layer above cleared every point within R of its region (each
   point of it is within s ≤ R of a loop, and points outside it are within R of its
   boundary loop), so the tool moves in air over a cleared floor and keeps the
   allowance;
3. otherwise retract to the safe height, rapid, and plunge at the plunge feed down to z'
   (in air, by 2.'s argument).

Entries: from z' the tool ramps down along the loop itself at ``RAMP_ANGLE`` (several
turns of a small loop make a helical entry), its plan path the loop's, inside this
layer's region and so inside every region above; the loop is then cut whole at depth
from where the ramp ends (re-cutting the ramp's floor). A loop shorter than π R (nearly
a point) takes a straight plunge at the plunge feed instead.
"""
import numpy as np

from .. import budget, planar
from ..algebra import derivative
from .links import Move, Toolpath

SEGMENTS = 64  # round-join segments per circle in the planar offsets
RAMP_ANGLE = np.radians(3.0)  # entry ramps: a gentle 3 degrees (end mills' usual 2-5)


class Roughing(Toolpath):
    """A :class:`~core.toolpath.links.Toolpath` of flat end mill moves (tool tip = the
    bottom centre) with ``layers`` (the z of each layer, top down), ``loops`` (per layer,
    the tool-centre loops (k, 2)), ``stock`` ((lo, hi) corners), ``allowance``,
    ``tessellation_bound`` (ε) and ``radius`` (the flat tool's)."""

    def __init__(self, moves, safe_height, feed, plunge_feed, rapid, info, layers, loops,
                 stock):
        super().__init__(moves, safe_height, feed, plunge_feed, rapid, info)
        self.layers, self.loops, self.stock = layers, loops, stock
        self.allowance = info["allowance"]
        self.tessellation_bound = info["tessellation_bound"]
        self.radius = info["radius"]

    @property
    def cutting_length(self):
        return self.length("cut", "link", "ramp")

    @property
    def time(self):
        """Estimated seconds: cuts and links at the feed, ramps and plunges at the plunge
        feed, retracts and rapids at the rapid rate."""
        return 60.0 * (self.length("cut", "link") / self.feed
                       + self.length("plunge", "ramp") / self.plunge_feed
                       + self.length("retract", "rapid") / self.rapid)

    @property
    def links(self):
        """Counts of the loop-to-loop links: {'depth', 'above', 'retract'}."""
        return dict(self.info["links"])


def _second_derivative_bounds(surface):
    """(M_uu, M_uv, M_vv): the largest control-point norms of the second derivatives
    (the splines lie in their control points' convex hull)."""
    su, sv = derivative(surface, 0), derivative(surface, 1)
    out = []
    for d in (derivative(su, 0), derivative(su, 1), derivative(sv, 1)):
        pts = d.cartesian_coefs() if d.rational else d.coefs
        out.append(float(np.linalg.norm(pts.reshape(-1, pts.shape[-1]), axis=1).max()))
    return out


def triangulate_model(surfaces, tol, most=256):
    """Triangles (T, 3, 3) of every surface on a uniform parameter grid fine enough for a
    chord bound ≤ ``tol`` (at most ``most`` samples a side); returns (triangles, ε) with
    ε the largest proven bound reached."""
    tris, bound = [], 0.0
    for s in surfaces:
        (u0, u1), (v0, v1) = s.domain
        muu, muv, mvv = _second_derivative_bounds(s)
        wu, wv = u1 - u0, v1 - v0
        k = 0.5 * (muu * wu * wu + 2.0 * muv * wu * wv + mvv * wv * wv)
        n = int(np.clip(np.ceil(np.sqrt(k / tol)) + 1, 8, most)) if k > 0 else 2
        bound = max(bound, k / (n - 1) ** 2)
        P = s.grid(np.linspace(u0, u1, n), np.linspace(v0, v1, n))
        a, b, c, d = P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]
        tris.append(np.stack([a, b, c], -2).reshape(-1, 3, 3))
        tris.append(np.stack([a, c, d], -2).reshape(-1, 3, 3))
    return np.concatenate(tris), bound


def _plan_loops(tris):
    """The triangles' plan views as counter-clockwise (3, 2) loops (degenerate ones
    dropped)."""
    xy = tris[:, :, :2]
    e1, e2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    keep = np.abs(area) > 1e-14
    xy, area = xy[keep], area[keep]
    xy[area < 0] = xy[area < 0][:, ::-1]
    return list(xy)


def stock_box(surfaces, margin):
    """The model's bounding box (of the control points: it contains the surfaces) grown
    by ``margin`` in x and y and on top."""
    lo = np.min([s.coef_bounds()[0] for s in surfaces], axis=0)
    hi = np.max([s.coef_bounds()[1] for s in surfaces], axis=0)
    return lo - [margin, margin, 0.0], hi + margin


def rough_passes(surfaces, radius, stepdown, allowance, stepover=None, stock=None,
                 margin=None, safe_height=None, feed=1.0, plunge_feed=None, rapid=None):
    """Roughing of ``surfaces`` (world space, up = +z) by a flat end mill of ``radius``:
    layers every ``stepdown`` from the stock top down to the model's lowest point, each
    pocketed at ``stepover`` (default 0.7 R, at most R) outside the model's shadow with
    ``allowance`` (see the module docstring). ``stock`` = (lo, hi) corners, default the
    bounding box grown by ``margin`` (default R). Returns a :class:`Roughing`."""
    r = float(radius)
    if not np.isfinite(r) or r <= 0:
        raise ValueError(f"rough tool radius must be positive, got {radius}")
    stepdown, allowance = float(stepdown), float(allowance)
    if not np.isfinite(stepdown) or stepdown <= 0:
        raise ValueError(f"stepdown must be positive, got {stepdown}")
    if not np.isfinite(allowance) or allowance < 0:
        raise ValueError(f"allowance must be zero or positive, got {allowance}")
    s = 0.7 * r if stepover is None else float(stepover)
    if not 0 < s <= r:
        raise ValueError(f"stepover must be in (0, rough tool radius], got {stepover}")
    surfaces = list(surfaces)
    if not surfaces:
        raise ValueError("surfaces is empty")
    if stock is None:
        stock = stock_box(surfaces, r if margin is None else float(margin))
    lo, hi = (np.asarray(c, float) for c in stock)
    if np.any(hi <= lo):
        raise ValueError("stock must have lo < hi in x, y and z")
    chord = 1e-3 * r  # the controller's path blending tolerance (G64 P), kept clear too
    tris, eps = triangulate_model(surfaces, max(0.25 * allowance, 1e-3 * r))
    model_lo = float(tris[..., 2].min())
    if model_lo < lo[2] - 1e-12:
        raise ValueError(f"stock bottom {lo[2]:g} is above the model's lowest point "
                         f"{model_lo:g}")
    layers = hi[2] - stepdown * np.arange(1, int(np.floor((hi[2] - model_lo) / stepdown)) + 1)
    if len(layers) == 0 or layers[-1] > model_lo + 1e-12:
        layers = np.append(layers, max(model_lo, lo[2]))
    layers = layers[layers < hi[2]]
    top_of_tris = tris[..., 2].max(axis=1)
    order = np.argsort(-top_of_tris)
    rect = planar.rectangle(lo[0], lo[1], hi[0], hi[1])
    shadow, taken = planar.empty(), 0
    all_loops, levels, regions = [], [], []
    for z in np.r_[hi[2], layers]:  # the stock top's region first (the links over it)
        budget.tick("roughing layers")
        # the shadow only grows downwards: add the triangles newly above z - a - ε
        count = int(np.searchsorted(-top_of_tris[order], -(z - allowance - eps), side="right"))
        if count > taken:
            new = planar.non_zero(_plan_loops(tris[order[taken:count]]))
            shadow, taken = planar.union([shadow, new]), count
        keep, _ = planar.covering_offset(shadow, r + allowance + eps + chord, SEGMENTS) \
            if not shadow.is_empty() else (shadow, 0.0)
        region = planar.difference(rect, keep)
        regions.append(region)
        if z == hi[2] and len(regions) == 1:
            continue
        # each level straight from the region (offsetting the previous level instead
        # multiplies the round joins' vertices level after level)
        loops, level_of, level, j = [], [], region, 0
        while not level.is_empty():
            budget.tick("roughing offsets")
            found = planar.polygons(level)
            loops += found
            level_of += [j] * len(found)
            j += 1
            level = planar.offset(region, -j * s, "round", SEGMENTS)
        all_loops.append(loops)
        levels.append(level_of)
    safe = hi[2] + r if safe_height is None else float(safe_height)
    if safe < hi[2]:
        raise ValueError(f"safe height {safe:g} is below the stock top {hi[2]:g}")
    feed = float(feed)
    plunge_feed = feed if plunge_feed is None else float(plunge_feed)
    rapid = 10.0 * feed if rapid is None else float(rapid)
    if min(feed, plunge_feed, rapid) <= 0:
        raise ValueError("feeds must be positive")
    moves, here, counts = [], None, {"depth": 0, "above": 0, "retract": 0}
    tops = np.r_[hi[2], layers[:-1]]  # the floor above each layer (the stock top first)
    for k, (z, loops) in enumerate(zip(layers, all_loops)):
        above = _Boundary(regions[k])  # the region of the layer above (or of the top)
        bands = {}
        for loop, level in zip(loops, levels[k]):
            # manifold3d keeps sections on Clipper2's fixed-point grid (~1e-9 off the
            # rectangle); clamp so the program stays inside the stock exactly
            loop = np.clip(loop, lo[:2], hi[:2])
            if here is not None:
                loop = np.roll(loop, -int(np.argmin(((loop - here[:2]) ** 2).sum(1))), axis=0)
            start = np.array([loop[0, 0], loop[0, 1], z])
            top = np.array([loop[0, 0], loop[0, 1], tops[k]])
            if here is not None and here[2] == z and level >= 1:
                if level not in bands:
                    depth = (level - 1) * s + r
                    bands[level] = _Boundary(planar.difference(
                        regions[k + 1], planar.offset(regions[k + 1], -depth, "round",
                                                      SEGMENTS)))
                if bands[level].contains_segment(here[:2], start[:2]):
                    moves.append(Move("link", [here, start]))
                    counts["depth"] += 1
                    moves.append(Move("cut", _closed(loop, z)))
                    here = moves[-1].points[-1]
                    continue
            if here is None:
                lifted = np.array([top[0], top[1], safe])
                moves += [Move("rapid", [lifted, lifted]), Move("plunge", [lifted, top])]
            elif above.contains_segment(here[:2], top[:2]):
                up = np.array([here[0], here[1], tops[k]])
                moves.append(Move("link", [here, up, top]))
                counts["above"] += 1
            else:
                lifted = np.array([here[0], here[1], safe])
                over = np.array([top[0], top[1], safe])
                moves += [Move("retract", [here, lifted]), Move("rapid", [lifted, over]),
                          Move("plunge", [over, top])]
                counts["retract"] += 1
            entry = _ramp(loop, tops[k], z, r)
            if entry is None:  # nearly a point: straight down at the plunge feed
                moves += [Move("plunge", [top, start]), Move("cut", _closed(loop, z))]
            else:
                ramp, cut = entry
                moves += [Move("ramp", ramp), Move("cut", cut)]
            here = moves[-1].points[-1]
    if here is not None:
        moves.append(Move("retract", [here, np.array([here[0], here[1], safe])]))
    info = {"radius": r, "up": np.array([0.0, 0.0, 1.0]), "chord_tol": chord,
            "allowance": allowance, "tessellation_bound": eps, "stepover": s,
            "stepdown": stepdown, "links": counts, "ramp_angle": RAMP_ANGLE}
    return Roughing(moves, safe, feed, plunge_feed, rapid, info, layers, all_loops,
                    (lo, hi))


def _closed(loop, z):
    """The loop (k, 2) as a closed path (k + 1, 3) at height z."""
    return np.column_stack([np.vstack([loop, loop[:1]]), np.full(len(loop) + 1, z)])


def _ramp(loop, z_top, z, radius, angle=RAMP_ANGLE):
    """Entry down the loop from ``z_top`` to ``z`` at ``angle`` (as many turns as it
    takes: a helical entry on a small loop), then the whole loop at ``z`` from where the
    ramp ended: (ramp (m, 3), cut (k, 3)); None when the loop is shorter than π R."""
    closed = np.vstack([loop, loop[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    perimeter = float(seg.sum())
    if perimeter < np.pi * radius:
        return None
    need = (z_top - z) / np.tan(angle)
    turns = int(np.ceil(need / perimeter - 1e-12)) if need > 0 else 0
    if turns == 0:
        return None
    path = np.vstack([loop] * turns + [loop[:1]])
    cum = np.r_[0.0, np.cumsum(np.tile(seg, turns))]
    stop = int(np.searchsorted(cum, need, side="left"))  # cum[stop - 1] < need <= cum[stop]
    t = (need - cum[stop - 1]) / (cum[stop] - cum[stop - 1])
    end = path[stop - 1] + t * (path[stop] - path[stop - 1])
    xy = np.vstack([path[:stop], end])
    length = np.r_[cum[:stop], need]
    ramp = np.column_stack([xy, z_top - (z_top - z) * length / need])
    # the loop at depth from the ramp's end round to it again
    i = (stop - 1) % len(loop)  # the ramp ended on the segment loop[i] -> loop[i + 1]
    ring = np.roll(loop, -(i + 1), axis=0)
    cut_xy = np.vstack([end, ring, end])
    if np.array_equal(cut_xy[1], end):  # the ramp ended on a vertex
        cut_xy = cut_xy[1:]
    return ramp, np.column_stack([cut_xy, np.full(len(cut_xy), z)])


class _Boundary:
    """The boundary edges of a planar section, for an exact segment-inside test."""

    def __init__(self, section):
        loops = planar.polygons(section)
        if loops:
            self.a = np.concatenate(loops)
            self.b = np.concatenate([np.roll(l, -1, axis=0) for l in loops])
        else:
            self.a = self.b = np.zeros((0, 2))

    def contains_segment(self, p, q, eps=1e-9):
        """True when the segment p→q lies in the section: its interior (from eps to
        1 − eps of its length) meets no boundary edge (a collinear touch counts as a
        meeting), and its midpoint is inside (even-odd crossings of a ray)."""
        if not len(self.a):
            return False
        p, q = np.asarray(p, float), np.asarray(q, float)
        d = q - p
        if not d.any():
            return False  # no move in plan: the caller lifts or links otherwise
        e = self.b - self.a
        w = self.a - p
        den = d[0] * e[:, 1] - d[1] * e[:, 0]
        t_num = w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]
        u_num = w[:, 0] * d[1] - w[:, 1] * d[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t, u = t_num / den, u_num / den
        parallel = np.abs(den) <= 1e-15 * (np.abs(d).sum() * np.abs(e).sum(1) + 1e-300)
        crossing = ~parallel & (t > eps) & (t < 1 - eps) & (u >= 0) & (u <= 1)
        if crossing.any():
            return False
        # collinear edges overlapping the segment's interior
        collinear = parallel & (np.abs(t_num) <= 1e-12 * (np.abs(e).sum(1) * (np.abs(w).sum(1) + 1)))
        if collinear.any():
            L2 = float(d @ d) or 1e-300
            s0 = (w[collinear] @ d) / L2
            s1 = ((self.b[collinear] - p) @ d) / L2
            if np.any((np.maximum(s0, s1) > eps) & (np.minimum(s0, s1) < 1 - eps)):
                return False
        m = p + 0.5 * d
        a, b = self.a, self.b
        straddle = (a[:, 1] > m[1]) != (b[:, 1] > m[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x = a[:, 0] + (m[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        return bool(np.count_nonzero(straddle & (x > m[0])) % 2)
