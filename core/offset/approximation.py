"""Offsets of planar curves and of surfaces with a guaranteed error bound (thesis, ch. 3).

The offset approximation moves every control point P_i along the unit normal at its node
value (Greville abscissa) t_i: O_i = P_i + d(t_i) N(t_i), keeping the weights (sec. 3.1,
"direct polygon transformation"). Its error is measured between corresponding points,
δ(t) = O(t) − C(t), through the symbolic ε = ‖δ‖² − d² (eq. 3.5-3.8), a scalar (rational)
spline whose Bernstein coefficients bound it; the bound is turned into distance units
rigorously. Regions whose bound exceeds the tolerance are refined (Alg. 3.1) or the
control points are perturbed first (Alg. 3.2).

This module holds the algorithm; its parts live beside it, one concept each:

- ``geometry``: working coordinates, unit normals, input checks (Def. 3.1, eq. 3.3);
- ``pieces``: one knot configuration in Bézier form (``_KnotConfiguration``: banded
  extraction, node bases, knot insertion);
- ``error``: ε = E / D on the pieces and its rigorous, tightened bound (eq. 3.6-3.8);
- ``trim``: self-intersection loops (sec. 3.4, eq. 3.9);
- ``distance``: distance functions for variable offsets;
- the Bernstein kernels (products, elevation, halving) are ``core.spline.bezier``'s, batched
  over pieces; no Python loop runs per point or per piece.

Shapes (kept throughout):

- ``work``: the geometry being offset, a :class:`Spline` in working coordinates: plane
  coordinates (dim 2) for curves, space (dim 3) for surfaces; coefs ``(n_0[, n_1], D)``.
- ``disp``: ``(n_0[, n_1], dim)``, the Cartesian displacement δ_i of every control point;
  the offset has control points P_i + δ_i and the source's weights w_i, so
  δ(t) = Σ w_i δ_i B_i(t) / w(t) shares the source's denominator.
- Bézier pieces are flattened: a scalar over pieces is ``(P, k_0[, k_1])``, one row per
  piece (patch), with ``box`` ``(P, nvar, 2)`` its parameter box and ``span`` ``(P, nvar)``
  its knot-span index along each axis (into ``breaks``).
"""
import math

import numpy as np

from .. import budget
from ..spline import Spline
from .error import _error_model
from .geometry import _CurveGeometry, _scale, _SurfaceGeometry
from .pieces import _insert_banded, _KnotConfiguration

__all__ = ["offset", "OffsetError"]

_EPS = np.finfo(float).eps


class OffsetError(RuntimeError):
    """The offset did not reach the tolerance within the work limits."""


class _Distance:
    """Offset distance: a constant or a scalar spline d(t) / d(u, v) (sec. 3.3)."""

    def __init__(self, distance, source):
        if isinstance(distance, Spline):
            if distance.dim != 1 or distance.nvar != source.nvar:
                raise ValueError(
                    f"a variable distance must be a scalar spline with {source.nvar} "
                    f"parameter(s), got dim={distance.dim}, nvar={distance.nvar}")
            for axis, ((a, b), (c, e)) in enumerate(zip(distance.domain, source.domain)):
                if abs(a - c) > 1e-12 * (1 + abs(c)) or abs(b - e) > 1e-12 * (1 + abs(e)):
                    raise ValueError(
                        f"distance spline axis {axis} has domain [{a}, {b}], the geometry "
                        f"[{c}, {e}]: they must match")
            if distance.rational and np.any(distance.coefs[..., -1] <= 0):
                raise ValueError("distance spline needs positive weights")
            self.spline = distance
            self.value = None
            self.max_abs = float(np.abs(distance.cartesian_coefs()).max())
        else:
            value = float(distance)
            if not np.isfinite(value):
                raise ValueError(f"offset distance must be finite, got {distance}")
            self.spline = None
            self.value = value
            self.max_abs = abs(value)

    def at_nodes(self, nodes):
        """Distance at the node grid (tuple of per-axis node arrays): (n_0[, n_1])."""
        shape = tuple(len(n) for n in nodes)
        if self.spline is None:
            return np.full(shape, self.value)
        return self.spline.grid(*nodes)[..., 0]


def _check_tol(tol):
    """The tolerance as a positive finite float (ValueError naming it otherwise)."""
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tolerance must be a positive number, got {tol!r}") from None
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tolerance must be positive and finite, got {tol}")
    return tol


# ======================================================================= algorithm
def _node_deltas(layout, work, disp):
    """δ(t_i) at the nodes: (n_0[, n_1], dim)."""
    if work.rational:
        w = work.weights
        val = layout.at_nodes(np.concatenate([disp * w[..., None], w[..., None]], axis=-1))
        return val[..., :-1] / val[..., -1:]
    return layout.at_nodes(disp)


def _refine_spans(work, layout, err, bound, tol, geom_normals_fn, rate, max_split=6,
                  both=False):
    """Knot values to insert per axis in the spans whose bound exceeds ``tol``.

    A span (patch) with bound b is cut into m = ceil((b / tol) ** (1 / rate)) equal parts
    (2 <= m <= ``max_split``): the offset error falls as h ** rate under refinement
    (rate 2 for the node-normal offset, Schoenberg's variation diminishing operator, more
    after perturbation), so one refinement step usually suffices per region.

    For surfaces only the direction(s) that need it are refined: per bad patch, the
    normal turns across it along u and along v are compared (the offset error of a span
    grows as d times the square of the turn), and a direction is refined where its
    squared turn is at least a third of the larger one (``both``: every direction, the
    fallback when the last refinement did not lower the bound)."""
    bad = bound > tol
    spans = err.span[bad]
    parts = np.clip(np.ceil((bound[bad] / tol) ** (1.0 / rate)), 2, max_split).astype(int)
    breaks = err.breaks
    for axis in range(err.nvar):
        width = np.diff(breaks[axis])[spans[:, axis]]
        narrow = width <= 1e-9 * (breaks[axis][-1] - breaks[axis][0])
        if np.any(narrow):
            at = tuple(float(np.mean(err.box[bad][np.argmax(narrow), a]))
                       for a in range(err.nvar))
            raise OffsetError(
                f"the offset error does not fall with refinement near parameter {at} "
                f"(bound {bound[bad][np.argmax(narrow)]:.3g} > tol {tol:.3g} on a span of "
                f"width {width[np.argmax(narrow)]:.3g}): the geometry is singular there")
    if err.nvar == 1:
        return [_split_knots(breaks[0], spans[:, 0], parts)]
    turn_u, turn_v = _patch_turns(work, layout, breaks, spans, geom_normals_fn)
    need = np.maximum(turn_u, turn_v)
    ref_u = (turn_u >= need / 3.0) | both
    ref_v = (turn_v >= need / 3.0) | both
    neither = ~(ref_u | ref_v)
    ref_u |= neither
    ref_v |= neither
    return [_split_knots(breaks[0], spans[ref_u, 0], parts[ref_u]),
            _split_knots(breaks[1], spans[ref_v, 1], parts[ref_v])]


def _split_knots(brk, spans, parts):
    """Interior knots cutting span i of ``brk`` into parts[i] equal pieces (the most any
    piece asks for, per span)."""
    if spans.size == 0:
        return np.zeros(0)
    most = np.zeros(len(brk) - 1, int)
    np.maximum.at(most, spans, parts)
    idx = np.flatnonzero(most)
    extra = most[idx] - 1                       # knots per refined span
    span = np.repeat(idx, extra)
    start = np.repeat(np.cumsum(extra) - extra, extra)
    step = (np.arange(len(span)) - start + 1) / np.repeat(extra + 1, extra)
    return brk[span] + step * (brk[span + 1] - brk[span])


def _patch_turns(work, layout, breaks, pairs, normals_fn, samples=5):
    """Normal turns across patches (i, j) along u and along v: two (len(pairs),).

    The unit normal is sampled on a samples × samples grid of each patch; the turn along
    u is the largest, over the v samples, of the polygonal length Σ ‖n_{k+1} − n_k‖ of
    the normals along u (so an S-shaped section, whose end normals agree, still counts).

    Only the sample rows and columns of the given patches are evaluated (the grid is
    separable: a value depends on its own u and v alone), a sixth of the full grid on
    the teapot's refinements."""
    frac = np.linspace(0.0, 1.0, samples)
    bu, bv = breaks
    us = np.unique(np.concatenate([bu[:-1, None] + frac * np.diff(bu)[:, None]]).ravel())
    vs = np.unique(np.concatenate([bv[:-1, None] + frac * np.diff(bv)[:, None]]).ravel())
    step = samples - 1
    rows = step * pairs[:, 0][:, None] + np.arange(samples)   # (m, samples) into us
    cols = step * pairs[:, 1][:, None] + np.arange(samples)   # (m, samples) into vs
    used_u, rows = np.unique(rows, return_inverse=True)
    used_v, cols = np.unique(cols, return_inverse=True)
    rows, cols = rows.reshape(-1, samples), cols.reshape(-1, samples)
    n = normals_fn(work, layout, (us[used_u], vs[used_v]))  # grid (len(used_u), ..., 3)
    patch = n[rows[:, :, None], cols[:, None, :]]              # (m, su, sv, 3)
    turn_u = np.linalg.norm(np.diff(patch, axis=1), axis=-1).sum(axis=1).max(axis=1)
    turn_v = np.linalg.norm(np.diff(patch, axis=2), axis=-1).sum(axis=2).max(axis=1)
    return turn_u ** 2, turn_v ** 2


def _insert(work, disp, knots_per_axis, keep_disp):
    """Refine ``work`` (and the displacement's numerator w δ with it, when it is kept)
    at the given knots (banded knot insertion)."""
    coefs = work.coefs
    if keep_disp:
        w = work.weights[..., None]
        coefs = np.concatenate([coefs, disp * w, w], axis=-1)
    knots = list(work.knots)
    for axis, values in enumerate(knots_per_axis):
        if len(values):
            knots[axis], coefs = _insert_banded(knots[axis], work.orders[axis], coefs, axis,
                                                values)
    D = work.coefs.shape[-1]
    new = Spline.trusted(knots, coefs[..., :D], work.rational)   # knot insertion: valid
    if keep_disp:
        disp = coefs[..., D:-1] / coefs[..., -1:]
    return new, disp


def _log(history, **entry):
    if history is not None:
        history.append(entry)


def offset(spline, distance, tol, method="refine", *, binormal=None, history=None,
           max_points=200_000, max_perturb=60):
    """Offset of a planar curve or a surface with a guaranteed error bound (thesis, ch. 3).

    Parameters
    ----------
    spline : Spline
        A planar curve (2-D, or 3-D lying in a plane) or a 3-D surface; rational allowed
        (positive weights).
    distance : float or Spline
        Offset distance d, or a scalar spline d(t) / d(u, v) on the same domain (sec. 3.3).
        Curves move along the offset normal N_o = B_o × T (Definition 3.1): to the left
        of the direction of travel seen from B_o, which is +z for curves in the x-y
        plane (2-D curves), the plane's normal oriented to +z (else +y, else +x) for
        other planar 3-D curves, or ``binormal`` when given (a 3-vector; for 2-D curves a
        sign, -1 swapping sides). Surfaces move along S_u × S_v / ‖S_u × S_v‖.
    tol : float
        Tolerance on |‖O(t) − C(t)‖ − d(t)|, in distance units.
    method : 'refine' or 'perturb'
        'refine' is Alg. 3.1: control points moved along the normal at their node values,
        knots inserted in every span (patch) whose bound exceeds ``tol``, all at once,
        until none does (a span with bound b is cut into about (b / tol)^(1/2) equal
        parts, the error falling as h²); surfaces refine only the direction(s) that need
        it. 'perturb' is Alg. 3.2: the control points are moved by the error at their
        node while the bound improves (see :func:`_perturb`: the move is the error
        vector, whose normal part is the thesis's move), then the spans still above
        ``tol`` are refined, the perturbed offset with them, and perturbation resumes.
        'perturb' needs far fewer control points (34 against 88 on the bench cubic); an
        exact offset representable on the same knots and weights (circle, sphere of
        revolution, the arcs and lines of Fig. 3.5) is reached with no new control point.
    binormal : 3-vector or ±1, optional
        B_o for curves (see ``distance``).
    history : list, optional
        Appended with one dict per step: ``step``, ``stage`` ('offset', 'perturb',
        'refine'), ``bound`` (that step's per-piece bound, distance units; for 'refine'
        the bound that triggered the refinement) and ``points`` (control-point count),
        for progress reports.
    max_points, max_perturb : int
        Work limits: control points before :class:`OffsetError`, perturbation steps per
        refinement level.

    Returns
    -------
    (offset, bound)
        ``offset``: a Spline on the same parameter domain (same dimension, rational
        iff the input is), refined where needed. ``bound``: a guaranteed
        max over the domain of |‖O(t) − C(t)‖ − d(t)|, at most ``tol``.

    The bound is rigorous: ε = ‖δ‖² − d² (eq. 3.6/3.8) is built symbolically as E / D
    over Bézier pieces (D = w² > 0), so on each piece ε lies between the extreme ratios
    of its coefficients; the exact monotone map of that interval (and of the range of
    |d| on the piece) to |‖δ‖ − d| is taken (``core.offset.error._distance_bound``),
    which is never smaller than the true error, unlike |ε| / 2d (eq. 3.7, which drops
    ε²). Pieces are subdivided (de Casteljau) until the bound is within 10 % of the
    largest error found at the piece corners, so it is also tight. A rounding allowance
    of 64 ulp of the geometry's size is added.

    Raises ValueError on bad input, naming the parameter: a tolerance that is not
    positive, a curve off its plane, a vanishing tangent or a corner (curves), a
    vanishing S_u × S_v (collapsed boundary edges, poles, are allowed: their limit normal
    is used) or a crease (surfaces); OffsetError when the work limits are reached.
    """
    tol = _check_tol(tol)
    if method not in ("refine", "perturb"):
        raise ValueError(f"method must be 'refine' or 'perturb', got {method!r}")
    if not isinstance(spline, Spline):
        raise ValueError(f"offset needs a Spline, got {type(spline).__name__}")
    if spline.nvar == 1:
        geom = _CurveGeometry(spline, binormal)
    elif spline.nvar == 2:
        if binormal is not None:
            raise ValueError("binormal applies to planar curves only")
        geom = _SurfaceGeometry(spline)
    else:
        raise ValueError(f"offsets need a curve or a surface, got {spline.nvar} parameters")
    dist = _Distance(distance, spline)
    work = geom.work
    allowance = 64 * _EPS * (_scale(work) + dist.max_abs)
    perturb = method == "perturb"
    disp = None
    previous = None
    step = 0
    while True:
        budget.tick("the offset refinement")
        layout = _KnotConfiguration(work, dist)
        normals = geom.normals(work, layout, layout.nodes)
        d_nodes = dist.at_nodes(layout.nodes)
        if disp is None or not perturb:
            disp = d_nodes[..., None] * normals
        err = _error_model(layout, work, disp, dist)
        # refine reads the hull only for the history
        hull = err.classify(tol, depth=3) if perturb else \
            err.bounds() if history is not None else None
        step += 1
        if history is not None:
            _log(history, step=step, stage="offset", bound=float(hull.max()),
                 points=int(np.prod(work.shape)))
        if perturb and hull.max() > tol:
            carried = step > 1
            disp, err, hull, step, moved = _perturb(layout, work, disp, err, hull, normals,
                                                    d_nodes, dist, tol, history, step,
                                                    max_perturb)
            if carried and not moved:
                # the perturbed offset carried from the coarser net is stuck (its
                # refinement is the same curve): restart from the node-normal offset
                fresh = d_nodes[..., None] * normals
                f_err = _error_model(layout, work, fresh, dist)
                f_hull = f_err.classify(tol, depth=3)
                f = _perturb(layout, work, fresh, f_err, f_hull, normals, d_nodes, dist, tol,
                             history, step, max_perturb)
                step = f[3]
                if f[2].max() < hull.max():
                    disp, err, hull = f[:3]
        bound = err.classify(tol)
        if bound.max() <= tol:
            break
        if math.prod(work.shape) > max_points:
            worst = int(np.argmax(bound))
            raise OffsetError(
                f"offset bound {bound.max():.3g} still above tol {tol:.3g} with "
                f"{int(np.prod(work.shape))} control points (worst near parameter "
                f"{tuple(np.round(err.box[worst].mean(axis=1), 9))}); increase tol or "
                f"max_points")
        stuck = previous is not None and bound.max() > 0.95 * previous
        previous = float(bound.max())
        knots = _refine_spans(work, layout, err, bound, tol, geom.normals,
                              rate=3.0 if perturb else 2.0, both=stuck)
        work, disp = _insert(work, disp, knots, keep_disp=perturb)
        _log(history, step=step, stage="refine", bound=float(bound.max()),
             points=int(np.prod(work.shape)))
    final = err.tight_bound(floor=allowance) + allowance
    return geom.lift(work, disp), final


def _perturb(layout, work, disp, err, hull, normals, d_nodes, dist, tol, history, step,
             max_perturb, stall=0.03):
    """Alg. 3.2: perturb the control points by the error at their nodes while the maximum
    error bound improves (by more than ``stall``, relative: the iteration converges
    linearly, and its tail gains less than a refinement would); returns the best state.
    The bound compared is the one tightened against ``tol`` (``core.offset.error._Error.classify``): a loose
    hull elsewhere must not veto a step that lowers the error where it matters.

    The error at node t_i is the vector δ(t_i) − d(t_i) N(t_i), and control point i moves
    by minus it. Its component along N(t_i) is the thesis's move "in the normal direction
    by the error amount" (to first order ‖δ(t_i)‖ − d); its tangential component removes
    the drift of δ(t) away from the normal that ‖δ‖ cannot see: moving along the normal
    only, the 10×10 wavy sample surface offset by 0.3 to 4e-3 meets a bound of 0.0024
    with points 0.073 from their exact offset points (δ tilted by 14 degrees) and 0.008
    from the exact offset surface (OpenCASCADE); with the vector move, bound 0.0032,
    0.0049 and 0.0030. On the circle and the arcs of Fig. 3.3 and 3.5 the error at the
    nodes is normal, and the two moves coincide."""
    best = (disp, err, hull)
    last = float(hull.max())
    moved = False
    for _ in range(max_perturb):
        disp = disp - (_node_deltas(layout, work, disp) - d_nodes[..., None] * normals)
        err = _error_model(layout, work, disp, dist)
        hull = err.classify(tol, depth=3)
        current = float(hull.max())
        step += 1
        _log(history, step=step, stage="perturb", bound=current,
             points=int(np.prod(work.shape)))
        if not current < last:
            break
        best = (disp, err, hull)
        moved = True
        improved = current < (1.0 - stall) * last
        last = current
        if current <= tol or not improved:
            break
    return best + (step, moved)

