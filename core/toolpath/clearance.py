"""The manufacturing offset Ô of a many-surface model (thesis 5.2.2, eq. 5.2) and the
3-axis shaft check, by a certified mesh route, and the share of the model that cannot be
milled from this setup.

Certificate. All surfaces are triangulated with a proven chord bound ε
(``roughing.triangulate_model``: every surface point is within ε of the mesh). A pass
point c is *kept* when the tool of radius ρ (ball and shaft, ``dropcutter``) at c is clear
of the mesh: c_z ≥ z_drop(c_xy). The check radius is

    ρ = r − (e + chord + ε + σ),

e the offset bound, chord the flattening tolerance, σ a rounding margin (1 % of ε): a
pass point is within e + chord of a point at distance r from its own surface, so it is at
least ρ + σ from that surface's mesh, and a pass never rejects itself where no other
surface is near. The checked points are the pass polylines' vertices, with segments longer
than L subdivided first; between two checked points a, b (a segment of length ℓ ≤ L) every
point stays clear of the mesh with radius sqrt(ρ² − ℓ²/4) = ρ − τ (the tool is a ball swept
along a vertical ray; a ball's capsule argument applies to every ball of that sweep). So
every kept point of every kept pass has its ball and its shaft at least

    r − clearance_bound,   clearance_bound = e + chord + 2ε + σ + τ,

from *every* surface of the model (the mesh is within ε of the surfaces). L is chosen so
that τ ≈ ε / 2 (L = sqrt(4 ε ρ)). Points where the tool side of their own surface faces
down are dropped too (the contact point would then lie above the centre, inside the
shaft). Passes are cut where points fail: a kept piece ends at its last checked point that
passes, so the cut is conservative and located within one checked segment (≤ L) of the
true boundary of Ô. A kept piece keeps the flattening's own vertices between its ends; its
exact curve (``finishing.tip_curve``) is the offset's isocurve on the piece's span, whose
ends are interpolated linearly in the parameter along the end segments: that curve lies
within the chord tolerance of the certified polyline (one chord more in its bound).

Unreachable share: the area, per surface and in total, whose finishing point cannot be
reached: the tool side faces down (n·up < 0) or the tool at the exact ball centre
S + r n is not clear (cut away above, or the shaft meets the model). It is a quadrature
over a midpoint grid of each surface's parameter domain weighted by ‖S_u × S_v‖ (an
estimate, not a bound: its error is of the order of the unreachable region's boundary
length times the grid cell).
"""
import numpy as np

from .dropcutter import MeshGrid, blocked
from .roughing import triangulate_model

_ROUNDING_SHARE = 0.01  # σ as a share of ε


def _frame(up):
    """Rows (e1, e2, up): an orthonormal frame whose third axis is ``up``."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    helper = np.eye(3)[int(np.argmin(np.abs(up)))]
    e1 = np.cross(helper, up)
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(up, e1), up])


class ModelClearance:
    """The model's mesh on a drop-cutter grid and the check radius ρ (see the module).

    ``surfaces``: every surface of the model; ``radius`` r; ``offset_bound`` e and
    ``chord_tol`` of the passes; ``mesh_tol``: the chord bound asked of the triangulation
    (default 1 % of r); ``up``: the tool axis."""

    def __init__(self, surfaces, radius, offset_bound, chord_tol, mesh_tol=None,
                 up=(0.0, 0.0, 1.0)):
        r = float(radius)
        mesh_tol = 0.01 * r if mesh_tol is None else float(mesh_tol)
        if not mesh_tol > 0:
            raise ValueError(f"mesh tolerance must be positive, got {mesh_tol}")
        tris, eps = triangulate_model(list(surfaces), mesh_tol)
        self.radius, self.mesh_bound = r, float(eps)
        # an exact mesh (planes) still gets a positive margin
        self.rounding = _ROUNDING_SHARE * max(self.mesh_bound, 1e-4 * r)
        self.check_radius = r - (offset_bound + chord_tol + self.mesh_bound + self.rounding)
        if not self.check_radius > 0:
            raise ValueError(f"tool radius {r:g} is not larger than the offset, chord and "
                             f"mesh tolerances ({r - self.check_radius:g})")
        self.frame = _frame(up)
        self.up = self.frame[2]
        self.grid = MeshGrid(tris @ self.frame.T, self.check_radius)
        # the model's highest point along up is at most this (the mesh is within ε)
        self.top = float(self.grid.triangles[..., 2].max()) + self.mesh_bound
        self.base_bound = offset_bound + chord_tol + 2.0 * self.mesh_bound + self.rounding
        # checked segments at most this long: τ ≤ ε / 2 (an exact mesh, a plane, still
        # gets a positive step: τ ≤ 1e-4 r)
        self.step = np.sqrt(4.0 * max(self.mesh_bound, 1e-4 * r) * self.check_radius)

    def tau(self, length):
        """τ for checked points ``length`` apart (the capsule loss, module docstring)."""
        rho = self.check_radius
        length = min(float(length), 2.0 * rho)
        return rho - np.sqrt(rho * rho - 0.25 * length * length)

    def clear(self, centres):
        """Per tool centre (N, 3): the tool of radius ρ there is clear of the mesh."""
        local = np.asarray(centres, float).reshape(-1, 3) @ self.frame.T
        return ~blocked(self.grid, local[:, :2], local[:, 2], self.check_radius)

    def densify(self, points, group=None):
        """Polyline vertices with every segment longer than ``step`` subdivided evenly:
        (points, index of the source segment start per point, fraction along it). With
        ``group`` (per vertex), segments between groups are not subdivided."""
        points = np.asarray(points, float)
        seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
        pieces = np.maximum(1, np.ceil(seg / self.step).astype(np.int64))
        if group is not None:
            pieces[group[1:] != group[:-1]] = 1
        starts = np.repeat(np.arange(len(seg)), pieces)
        frac = (np.arange(len(starts)) - np.repeat(np.cumsum(pieces) - pieces, pieces)) \
            / np.repeat(pieces, pieces)
        out = points[starts] + frac[:, None] * (points[starts + 1] - points[starts])
        out = np.concatenate([out, points[-1:]])
        return out, np.r_[starts, len(points) - 1], np.r_[frac, 0.0]

    def path_clear(self, centres):
        """The whole polyline of tool centres stays clear (within ``clearance_bound``)."""
        dense, _, _ = self.densify(centres)
        return bool(self.clear(dense).all())


def _run_bounds(keep, group):
    """(start, stop) index pairs of the maximal runs of kept points within one group that
    span at least one segment."""
    edge = keep[1:] & keep[:-1] & (group[1:] == group[:-1])  # kept segments
    padded = np.r_[False, edge, False].astype(np.int8)
    d = np.diff(padded)
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return starts, stops  # segment s..stop-1, i.e. points start..stop


def facing_up(surfaces, signs, surface_index, u, v, up):
    """Per point: the tool side's normal sign·S_u × S_v at (u, v) of surface
    ``surface_index`` has a non-negative component along ``up``. Where it faces down the
    contact point lies above the centre within plan distance r: the shaft meets it."""
    out = np.ones(len(u), bool)
    for k in np.unique(surface_index):
        at = surface_index == k
        s = surfaces[k]
        n = np.cross(s.derivative(0)(u[at], v[at]), s.derivative(1)(u[at], v[at]))
        out[at] = signs[k] * (n @ up) >= 0
    return out


def trim_passes(passes, clearance, make_pass, surfaces, signs):
    """Cut every pass where its tool would come within ρ of the model mesh (Ô and the
    shaft) or where the tool side of its own surface faces down (``facing_up``).
    ``make_pass(p, centres, params)`` builds a kept piece of pass ``p``; returns (kept
    pieces, τ reached, removed cutting length)."""
    if not passes:
        return [], 0.0, 0.0
    counts = np.array([len(p.centres) for p in passes])
    group = np.repeat(np.arange(len(passes)), counts)
    centres = np.concatenate([p.centres for p in passes])
    params = np.concatenate([p.params for p in passes])
    dense, seg, frac = clearance.densify(centres, group)
    dgroup = group[seg]
    nxt = np.minimum(seg + 1, len(params) - 1)
    dparams = params[seg] + frac * (params[nxt] - params[seg])
    fixed = np.array([p.fixed for p in passes])[dgroup]
    running_u = np.array([p.direction == "u" for p in passes])[dgroup]
    u, v = np.where(running_u, dparams, fixed), np.where(running_u, fixed, dparams)
    keep = facing_up(surfaces, signs, np.array([p.surface for p in passes])[dgroup], u, v,
                     clearance.up)
    keep[keep] = clearance.clear(dense[keep])
    seglen = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    same = dgroup[1:] == dgroup[:-1]
    tau = clearance.tau(seglen[same].max(initial=0.0))
    starts, stops = _run_bounds(keep, dgroup)
    whole = np.bincount(dgroup[keep], minlength=len(passes)) == np.bincount(dgroup)
    vertex = frac == 0.0  # the flattening's own vertices; the rest only subdivide
    kept, kept_length = [], 0.0
    for a, b in zip(starts, stops):
        p = passes[dgroup[a]]
        kept_length += float(seglen[a:b].sum())
        if whole[dgroup[a]]:
            kept.append(p)
            continue
        take = np.flatnonzero(vertex[a:b + 1]) + a
        take = np.unique(np.r_[a, take, b])  # the cut ends are checked points
        kept.append(make_pass(p, dense[take], dparams[take]))
    removed = float(seglen[same].sum()) - kept_length
    return kept, float(tau), removed


def unreachable_share(surfaces, signs, clearance, samples=32):
    """(per-surface shares, areas, total share) of the area whose finishing point cannot
    be reached (module docstring), by an ``samples``² midpoint rule per surface (the
    exact ball centres of all surfaces checked in one drop-cutter batch)."""
    weights, unreachable, centres, domains = [], [], [], []
    for s, sign in zip(surfaces, signs):
        (u0, u1), (v0, v1) = s.domain
        us = u0 + (np.arange(samples) + 0.5) * (u1 - u0) / samples
        vs = v0 + (np.arange(samples) + 0.5) * (v1 - v0) / samples
        U, V = (a.ravel() for a in np.meshgrid(us, vs, indexing="ij"))
        P = s(U, V)
        n = np.cross(s.derivative(0)(U, V), s.derivative(1)(U, V))
        dA = np.linalg.norm(n, axis=1)
        good = dA > 0
        unit = np.where(good[:, None], n, 0.0) / np.where(good, dA, 1.0)[:, None] * sign
        weights.append(dA)
        unreachable.append(unit @ clearance.up < 0)
        centres.append((P + clearance.radius * unit)[~unreachable[-1]])
        domains.append((u1 - u0) * (v1 - v0))
    clear = np.split(clearance.clear(np.concatenate(centres)),
                     np.cumsum([len(c) for c in centres])[:-1])
    shares, areas = [], []
    for dA, blocked, ok, domain in zip(weights, unreachable, clear, domains):
        blocked[~blocked] = ~ok
        area = float(dA.sum())
        areas.append(area * domain / samples ** 2)
        shares.append(float(dA[blocked].sum()) / area if area > 0 else 1.0)
    areas = np.array(areas)
    total = float((np.array(shares) * areas).sum() / areas.sum()) if areas.sum() > 0 else 1.0
    return shares, areas.tolist(), total
