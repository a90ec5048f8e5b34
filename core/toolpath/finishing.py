"""Ball-end 3-axis finishing along adaptive isocurves (thesis 5.2.2).

The tool centre runs on the offset of each surface by the tool radius r (``core.offset``,
whose proven bound e is added to the reported error), at the parameters of the adaptive
sub-isocurves of the *source* surface (so the spacing proof of Alg. 5.1 is about the
contact points), and the tip is centre − r·up. Each pass is the offset's isocurve
flattened within the chord tolerance (``flatten``: proven by the hull), so every point of
a cutting move is within e + chord of a point at distance r from the surface.

Tool side: for an open surface, the side of S_u × S_v that faces ``up`` on average (over
the control net's normals sampled at the Greville grid), or the opposite with ``flip``;
``side='normal'`` keeps S_u × S_v (the outside of a closed model whose surfaces are
oriented outwards, as ``core.samples.teapot``).
"""
import contextlib

import numpy as np

from .. import budget
from ..steps import run_to_end
from ..spline import basis
from ..algebra import cross, derivative
from ..offset import offset
from .clearance import ModelClearance, trim_passes, unreachable_share
from .extension import build_passes, find_extensions, keep_extended
from .flatten import flatten_passes
from .isocurves import adaptive_isocurves
from .scallop import check_tool, spacing_for_scallop
from .subcurve import sub_isocurve
from .workers import ordered_map


class Pass:
    """One cutting pass: ``tips`` (n, 3) the tool-tip polyline, ``centres`` (n, 3),
    ``surface`` (index), ``fixed``, ``span`` (running parameters at the ends, in the
    order travelled), ``direction``, ``params`` (n,) the running parameter per point
    (exact at the flattening's vertices, linear between them on subdivided segments)."""

    def __init__(self, tips, centres, surface, fixed, span, direction, params=None):
        self.tips, self.centres = tips, centres
        self.surface, self.fixed, self.span, self.direction = surface, fixed, span, direction
        self.params = params

    @property
    def length(self):
        return float(np.linalg.norm(np.diff(self.tips, axis=0), axis=1).sum())

    def reversed(self):
        return Pass(self.tips[::-1], self.centres[::-1], self.surface, self.fixed,
                    self.span[::-1], self.direction,
                    None if self.params is None else self.params[::-1])


def tool_side(surface, up=(0.0, 0.0, 1.0), flip=False, side="up"):
    """+1 or -1: the sign of the offset distance that puts the tool on the milled side."""
    if side not in ("up", "normal"):
        raise ValueError(f"side must be 'up' or 'normal', got {side!r}")
    sign = 1.0
    if side == "up":
        n = cross(derivative(surface, 0), derivative(surface, 1))
        us = np.linspace(*surface.domain[0], 9)
        vs = np.linspace(*surface.domain[1], 9)
        normals = n.grid(us, vs).reshape(-1, 3)
        lengths = np.linalg.norm(normals, axis=1)
        facing = (normals @ np.asarray(up, float))[lengths > 0] / lengths[lengths > 0]
        sign = 1.0 if facing.mean() >= 0 else -1.0
    return -sign if flip else sign


_ROUNDING = 1e-6  # relative: float32 data (Blender) joins C1 only up to this


def _joints(surface, axis):
    """(knot value, index of the joint control row) of every C⁰ knot of ``axis``
    (interior multiplicity = degree, the Bézier form Blender data often has)."""
    knots, order = surface.knots[axis], surface.orders[axis]
    values, counts = basis.distinct_interior(knots, order)
    out = []
    for t, count in zip(values, counts):
        if order > 2 and count == order - 1:
            out.append((float(t), int(np.searchsorted(knots, t, side="left")) - 1))
    return out


def smooth_pieces(surface):
    """The surface in pieces with a continuous normal, as the offset of ch. 3 needs.

    At a C⁰ knot (multiplicity = degree) the rows P[j-1], P[j], P[j+1] around the joint
    row j decide: when P[j+1] − P[j] = c (P[j] − P[j-1]) with one c > 0 for the whole
    row (the smooth surface written in Bézier form) up to the data's rounding
    (``_ROUNDING`` of the coefficients' size, homogeneous coefficients), P[j] is moved
    onto that relation (a move below the rounding) and the surface stays whole;
    otherwise (a real crease) it is split there (exact, knot insertion). Returns
    (pieces, moved): ``moved`` bounds how far the pieces are from the surface (the
    largest control-point move; to first order over the weights when rational)."""
    s = surface.clamped()
    coefs = s.coefs.copy()
    scale = float(np.abs(coefs).max()) or 1.0
    cuts = {0: [], 1: []}
    for axis in range(2):
        rows = np.moveaxis(coefs, axis, 0)  # a view: writes go into coefs
        for t, j in _joints(s, axis):
            before, joint, after = rows[j - 1], rows[j], rows[j + 1]
            a, b = joint - before, after - joint
            c = float((a * b).sum() / max((a * a).sum(), 1e-300))
            fixed = (after + c * before) / (1.0 + c) if c > 0 else joint
            if c > 0 and np.abs(fixed - joint).max() <= _ROUNDING * scale:
                rows[j] = fixed
            else:
                cuts[axis].append(t)
    moved = float(np.abs(coefs - s.coefs).max(initial=0.0))
    if s.rational and moved > 0:
        w = s.coefs[..., -1]
        moved *= (1.0 + float(np.abs(s.cartesian_coefs()).max())) / float(w.min())
    pieces = [s.with_coefs(coefs)]
    for axis in range(2):
        if not cuts[axis]:
            continue
        split = []
        for piece in pieces:
            rest = piece
            for t in cuts[axis]:
                left, rest = rest.split(axis, t)
                split.append(left)
            split.append(rest)
        pieces = split
    return pieces, moved


def _shorter_direction(surface, delta):
    best = None
    for d in "uv":
        r = adaptive_isocurves(surface, delta, d)
        if best is None or r.total_length < best.total_length:
            best = r
    return best


def default_chord_tolerance(radius):
    """The passes' chord tolerance when none is given: a thousandth of the tool radius."""
    return 1e-3 * radius


def finishing_passes(*args, **options):
    """Cutting passes on every surface: :func:`finishing_steps` run to its end. Returns
    (passes, info)."""
    return run_to_end(finishing_steps(*args, **options))


def finishing_steps(surfaces, radius, spacing=None, scallop=None, direction="auto",
                    up=(0.0, 0.0, 1.0), flip=False, side="up", offset_tol=None,
                    chord_tol=None, on_surface=None, manufacturing=True, mesh_tol=None,
                    area_samples=32, extend=True, extension_reach=None):
    """A generator: yields after each surface and each stage of Ô (so that a caller, the
    Blender operator's modal run, can stop between them) and returns (passes, info).
    Cutting passes on every surface. Exactly one of ``spacing`` (δ, iso-distance) and
    ``scallop`` (h, turned into δ by the curvature bound, ``core.toolpath.scallop``).
    Surfaces are milled in their smooth pieces (``smooth_pieces``; ``Pass.surface``
    indexes those, and the rounding they remove is added to the offset bound). ``on_surface(index)``, when given, is called after each (progress).

    With ``manufacturing`` (the default) the passes are cut to the manufacturing offset Ô
    of the whole model (eq. 5.2) and the 3-axis shaft check (``core.toolpath.clearance``,
    a mesh with chord bound ``mesh_tol``, default 1 % of r): every kept point has its
    ball and shaft at least r − ``info['clearance_bound']`` from every surface. The area
    whose finishing point cannot be reached is reported (``area_samples``² midpoints per
    surface); a model with no reachable area at all is an error naming it. With
    ``extend`` (the default; only with ``manufacturing``) open boundaries near another
    surface are extended along their cross-boundary tangents by ``extension_reach``
    (default 2 r; ``core.toolpath.extension``): their passes run on until they meet the
    other surface's offset (Ô cuts them there) and are dropped where they would not.

    Returns (passes, info) with info: delta, max_spacing, offset_bound, chord_tol,
    direction per surface, curvature bound (scallop mode); with ``manufacturing`` also
    clearance (the ``ModelClearance``), clearance_bound, mesh_bound, removed_length,
    unreachable_share (total), unreachable_shares and surface_areas (per surface),
    unreachable_surfaces (indices of surfaces with no reachable area), extensions (the
    ``extension.Extension`` s; their passes' ``surface`` index follows the pieces') and
    extension_lengths (kept cutting length per extension)."""
    r, _ = check_tool(radius)
    if (spacing is None) == (scallop is None):
        raise ValueError("give exactly one of spacing and scallop")
    surfaces = list(surfaces)
    if not surfaces:
        raise ValueError("surfaces is empty")
    size = max(float(np.linalg.norm(np.subtract(*s.coef_bounds()[::-1]))) for s in surfaces)
    split = [smooth_pieces(s) for s in surfaces]
    surfaces = [piece for pieces, _ in split for piece in pieces]
    moved = max(m for _, m in split)
    if direction not in ("u", "v", "auto"):
        raise ValueError(f"direction must be 'u', 'v' or 'auto', got {direction!r}")
    info = {}
    if scallop is not None:
        check_tool(r, scallop)
        sp = spacing_for_scallop(surfaces, r, scallop)
        delta = sp.delta
        info["curvature_bound"] = sp.curvature
        info["scallop"] = float(scallop)
    else:
        delta = float(spacing)
        if not np.isfinite(delta) or delta <= 0:
            raise ValueError(f"spacing must be positive, got {spacing}")
    if delta > size:
        raise ValueError(f"spacing {delta:g} is larger than the model ({size:g})")
    offset_tol = 1e-3 * r if offset_tol is None else float(offset_tol)
    chord_tol = default_chord_tolerance(r) if chord_tol is None else float(chord_tol)
    up = np.asarray(up, float) / np.linalg.norm(up)
    passes, bounds, spacings, directions, offsets, signs = [], [], [], [], [], []

    def surface_passes(item):  # one surface's share: independent of the others
        index, s = item
        budget.tick("finishing passes")  # the time limit holds between surfaces
        iso = _shorter_direction(s, delta) if direction == "auto" else \
            adaptive_isocurves(s, delta, direction)
        sign = tool_side(s, up, flip, side)
        off, bound = offset(s, sign * r, offset_tol)
        flat = flatten_passes(off, iso, chord_tol)
        mine = [Pass(centres - r * up, centres, index, c.fixed, c.span, iso.direction,
                     params) for c, (centres, params) in zip(iso, flat)]
        return iso, sign, off, bound, mine

    # computed ahead on a thread pool (``workers``), taken in surface order; a caller
    # stopping between surfaces closes it (the surfaces not started are cancelled)
    with contextlib.closing(ordered_map(surface_passes, enumerate(surfaces))) as results:
        for index, (iso, sign, off, bound, mine) in enumerate(results):
            signs.append(sign)
            bounds.append(bound)
            offsets.append(off)
            spacings.append(iso.max_spacing)
            directions.append(iso.direction)
            passes += mine
            if on_surface is not None:
                on_surface(index)
            yield "surface", index
    extensions = []
    if manufacturing and extend:  # extra pieces after the model's own (their own proofs)
        extensions, extra = build_passes(
            find_extensions(surfaces, signs, r, up, extension_reach), signs, r, delta,
            offset_tol, chord_tol, up, Pass, len(surfaces), max(bounds))
        passes += extra
        offsets += [e.offset for e in extensions]
        bounds += [e.bound for e in extensions]
        spacings += [e.isocurves.max_spacing for e in extensions]
        signs += [signs[e.parent] for e in extensions]
        yield "extensions", None
    info.update(delta=delta, max_spacing=max(spacings), offset_bound=max(bounds) + moved,
                chord_tol=chord_tol, directions=directions, radius=r, offsets=offsets,
                up=up, signs=signs, extensions=extensions)
    if manufacturing:
        passes = yield from _manufacturing_offset(surfaces, passes, info, mesh_tol,
                                                  area_samples)
    return passes, info


def _manufacturing_offset(surfaces, passes, info, mesh_tol, area_samples):
    """Ô and the shaft check (``clearance``), a generator yielding between its stages:
    returns the kept pieces of the passes; fills info."""
    r, up = info["radius"], info["up"]
    clear = ModelClearance(surfaces, r, info["offset_bound"], info["chord_tol"], mesh_tol,
                           up)
    yield "clearance mesh", None

    def piece(p, centres, params):
        return Pass(centres - r * up, centres, p.surface, p.fixed,
                    (float(params[0]), float(params[-1])), p.direction, params)

    extensions, signs = info["extensions"], info["signs"]
    if extensions:  # the model's passes trimmed alone, so their removed length is theirs
        own = [p for p in passes if p.surface < len(surfaces)]
        extended = surfaces + [e.piece for e in extensions]
        kept, _, removed = trim_passes(own, clear, piece, surfaces, signs)
        more, _, _ = trim_passes(passes[len(own):], clear, piece, extended, signs)
        more, lengths = keep_extended(more, extensions, clear, extended, signs,
                                      info["chord_tol"], r, piece)
        kept += more
        info["extension_lengths"] = lengths
    else:
        kept, _, removed = trim_passes(passes, clear, piece, surfaces, signs)
        info["extension_lengths"] = {}
    yield "trimmed", None
    shares, areas, total = unreachable_share(surfaces, signs[:len(surfaces)], clear,
                                             area_samples)
    none = [i for i, share in enumerate(shares) if share >= 1.0]
    if len(none) == len(surfaces) or not kept:
        which = f"surface {none[0]}" if len(surfaces) == 1 else "every surface of the model"
        raise ValueError(f"{which} has no milling-reachable area from up = "
                         f"{tuple(np.round(up, 6))} (tool radius {r:g})")
    # τ of the longest checked segment any checked path (passes, links) may have
    info.update(clearance=clear, clearance_bound=clear.base_bound + clear.tau(clear.step),
                mesh_bound=clear.mesh_bound, removed_length=removed,
                unreachable_share=total, unreachable_shares=shares, surface_areas=areas,
                unreachable_surfaces=none)
    return kept


def tip_curve(cut, info):
    """The exact tool-tip curve of a pass: the offset's isocurve at ``cut.fixed`` on its
    span, translated by −r·up (a Spline; rational when the offset is). Its flattening is
    ``cut.tips``."""
    off = info["offsets"][cut.surface]
    fixed_axis = 1 if cut.direction == "u" else 0
    curve = sub_isocurve(off, fixed_axis, cut.fixed, *sorted(cut.span))
    shift = info["radius"] * np.asarray(info["up"], float)
    coefs = curve.coefs.copy()
    if curve.rational:
        coefs[..., :3] -= coefs[..., 3:] * shift
    else:
        coefs -= shift
    return curve.with_coefs(coefs)
