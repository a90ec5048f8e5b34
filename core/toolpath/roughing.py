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
sets of the distance to its boundary), so the disc of the tool sweeps all of it. Loops
are cut at the feed, joined by retract / rapid / plunge.
"""
import numpy as np

from .. import planar
from ..algebra import derivative
from .links import Move, Toolpath

SEGMENTS = 64  # round-join segments per circle in the planar offsets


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
    all_loops = []
    for z in layers:
        # the shadow only grows downwards: add the triangles newly above z - a - ε
        count = int(np.searchsorted(-top_of_tris[order], -(z - allowance - eps), side="right"))
        if count > taken:
            new = planar.non_zero(_plan_loops(tris[order[taken:count]]))
            shadow, taken = planar.union([shadow, new]), count
        keep, _ = planar.covering_offset(shadow, r + allowance + eps + chord, SEGMENTS) \
            if not shadow.is_empty() else (shadow, 0.0)
        region = planar.difference(rect, keep)
        # each level straight from the region (offsetting the previous level instead
        # multiplies the round joins' vertices level after level)
        loops, level, j = [], region, 0
        while not level.is_empty():
            loops += planar.polygons(level)
            j += 1
            level = planar.offset(region, -j * s, "round", SEGMENTS)
        all_loops.append(loops)
    safe = hi[2] + r if safe_height is None else float(safe_height)
    if safe < hi[2]:
        raise ValueError(f"safe height {safe:g} is below the stock top {hi[2]:g}")
    feed = float(feed)
    plunge_feed = feed if plunge_feed is None else float(plunge_feed)
    rapid = 10.0 * feed if rapid is None else float(rapid)
    if min(feed, plunge_feed, rapid) <= 0:
        raise ValueError("feeds must be positive")
    moves, here = [], None
    for z, loops in zip(layers, all_loops):
        for loop in loops:
            # manifold3d keeps sections on Clipper2's fixed-point grid (~1e-9 off the
            # rectangle); clamp so the program stays inside the stock exactly
            loop = np.clip(loop, lo[:2], hi[:2])
            path = np.column_stack([np.vstack([loop, loop[:1]]), np.full(len(loop) + 1, z)])
            top = np.array([path[0, 0], path[0, 1], safe])
            if here is None:
                moves.append(Move("rapid", [top, top]))
            else:
                lifted = np.array([here[0], here[1], safe])
                moves += [Move("retract", [here, lifted]), Move("rapid", [lifted, top])]
            moves += [Move("plunge", [top, path[0]]), Move("cut", path)]
            here = path[-1]
    if here is not None:
        moves.append(Move("retract", [here, np.array([here[0], here[1], safe])]))
    info = {"radius": r, "up": np.array([0.0, 0.0, 1.0]), "chord_tol": chord,
            "allowance": allowance, "tessellation_bound": eps, "stepover": s,
            "stepdown": stepdown}
    return Roughing(moves, safe, feed, plunge_feed, rapid, info, layers, all_loops,
                    (lo, hi))
