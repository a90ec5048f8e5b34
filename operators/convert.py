"""Blender legacy curve and surface data <-> ``core.Spline``, exactly.

Every rule cited as "nurbs.md" is a section of ``shared/reference/blender-nurbs.md``.

Reading (Blender -> core):
- Control points: ``points[j*nu + i].co = (x, y, z, w)`` holds Cartesian xyz and the
  weight w; the homogeneous coefficient is (w x, w y, w z, w) (nurbs.md "Control points
  and weights"). Arrays here are ``ctrl`` (nu[, nv], 4) in that Cartesian+weight form.
- Knots are derived from ``order``/``use_endpoint``/``use_bezier``/``use_cyclic`` by
  ``blender_knots`` (nurbs.md "Knot vectors"). A cyclic direction is evaluated with n+k-1
  control points P[i mod n] over [knots[k-1], knots[n+k-1]]; open ones over
  [knots[k-1], knots[n]]. Both become clamped core splines over the *same* domain, so a
  parameter value names the same point for Blender and for us.
- A spline is rational only when some weight differs from 1 (Blender divides by sum N w
  only then, nurbs.md "Tessellation").
- POLY splines become order-2 splines, BEZIER curves piecewise cubic splines with the
  segment i on [i, i+1] (nurbs.md "CURVE objects").

Writing (core -> Blender) goes through ``blender_form``: legacy data holds only unit-spaced
knots with interior multiplicity 1 or k-1, so a spline is written directly when its knots
are (up to relabelling the breakpoints) Blender's endpoint vector, and otherwise
Bezier-extracted in homogeneous coordinates and written with ``use_endpoint`` and
``use_bezier`` (nurbs.md "Writing arbitrary NURBS back"). Either way breakpoint j of the
core spline becomes Blender parameter j, linearly in between.
"""
from collections import namedtuple

import numpy as np

import bpy

from .. import core
from ..core import Spline
from . import results
from .results import replace_result, result_collection  # noqa: F401 (re-exported)


class ConversionError(ValueError):
    """A curve or surface that cannot be converted exactly; the message names the object
    and the spline."""


# --------------------------------------------------------------------------- knots
def blender_knots(n, order, endpoint=False, bezier=False, cyclic=False):
    """Blender's knot vector for n points of the given order and flags (nurbs.md "Knot
    vectors", ``calcknots`` in curve.cc). Length n + k, plus k-1 when cyclic."""
    k = int(order)
    rep = k - 1 if bezier else 1
    if endpoint:
        head = k - (1 if cyclic else 0)
    else:
        head = min(2, rep) if bezier else 1
    tail = 2 * k - 1 if cyclic else (k if endpoint else 0)
    count = n + k + (k - 1 if cyclic else 0)
    knots = np.zeros(count)
    off = 1 if (endpoint and cyclic) else 0
    cur = 1.0 if off else 0.0
    for i in range(off, count - tail):
        knots[i] = cur
        head -= 1
        if head == 0:
            cur += 1.0
            head = rep
    for i in range(tail):  # sequential: for cyclic the tail may read its own output
        knots[count - tail + i] = cur + knots[i] - knots[0]
    return knots


def _trim_empty_supports(knots, coefs, order, axis):
    """Drop end coefficients whose basis function is identically zero (support of zero
    length; Blender's endpoint+bezier vectors with n != (k-1)S+1 have some, nurbs.md
    "Knot vectors"). The spline's values on its domain are unchanged."""
    while len(knots) - order > order and knots[-order - 1] == knots[-1]:
        knots = knots[:-1]
        coefs = np.delete(coefs, -1, axis=axis)
    while len(knots) - order > order and knots[0] == knots[order]:
        knots = knots[1:]
        coefs = np.delete(coefs, 0, axis=axis)
    return knots, coefs


def own_validity(n, order, bezier, cyclic, endpoint):
    """Blender's validity rule (nurbs.md "Validity"), for versions without
    ``Spline.valid_message``."""
    if n < 2:
        return "At least two points required"
    if n < order:
        return "Must have more control points than Order"
    if bezier:
        if cyclic and n % (order - 1):
            return f"{(order - 1) - n % (order - 1)} more point(s) needed for Bézier"
        if not cyclic and not endpoint and n <= order:
            return f"{order + 1 - n} more point(s) needed for Bézier"
    return None


# --------------------------------------------------------------------------- reading
def _label(obj, index):
    return f"object {obj.name!r} spline {index}"


def _read_floats(collection, attr, width):
    buf = np.empty(len(collection) * width, dtype=np.float32)
    collection.foreach_get(attr, buf)
    return buf.reshape(-1, width).astype(float)


def _check_finite(values, label, what):
    bad = ~np.all(np.isfinite(values), axis=-1)
    if np.any(bad):
        raise ConversionError(f"{label}: non-finite {what} at point {int(np.argmax(bad))}")


def _nurbs_axis_data(n, order, endpoint, bezier, cyclic, ctrl, axis):
    """Knots and control rows of one direction in Blender's own parameters: cyclic
    directions get the n+k-1 points P[i mod n] (nurbs.md "Knot vectors")."""
    knots = blender_knots(n, order, endpoint, bezier, cyclic)
    if cyclic:
        ctrl = np.take(ctrl, np.arange(n + order - 1) % n, axis=axis)
    return knots, ctrl


def _homogeneous(ctrl):
    """(…, 4) Cartesian+weight -> homogeneous coefficients and the rational flag."""
    weights = ctrl[..., 3:]
    if np.all(weights == 1.0):
        return ctrl[..., :3].copy(), False
    return np.concatenate([ctrl[..., :3] * weights, weights], axis=-1), True


def _nurbs_spline(sp, is_surface, label):
    nu = sp.point_count_u
    nv = sp.point_count_v if is_surface else 1
    flags = [(sp.order_u, sp.use_endpoint_u, sp.use_bezier_u, sp.use_cyclic_u)]
    if nv > 1:
        flags.append((sp.order_v, sp.use_endpoint_v, sp.use_bezier_v, sp.use_cyclic_v))
    for direction, (order, endpoint, bezier, cyclic) in enumerate(flags):
        n = (nu, nv)[direction]
        if hasattr(sp, "valid_message"):
            msg = sp.valid_message(direction)
        else:
            msg = own_validity(n, order, bezier, cyclic, endpoint)
        if msg:
            raise ConversionError(f"{label}: invalid in {'UV'[direction]}: {msg}")
    ctrl = _read_floats(sp.points, "co", 4)
    if len(ctrl) != nu * nv:
        raise ConversionError(f"{label}: {len(ctrl)} points for a {nu}x{nv} grid")
    _check_finite(ctrl, label, "coordinates or weight")
    if np.any(ctrl[:, 3] <= 0.0):
        bad = int(np.argmax(ctrl[:, 3] <= 0.0))
        raise ConversionError(f"{label}: weight {ctrl[bad, 3]:g} at point {bad} is not positive")
    # points[j*nu + i] -> ctrl[i, j]: u along a row, v across rows
    ctrl = ctrl.reshape(nv, nu, 4).transpose(1, 0, 2) if nv > 1 else ctrl
    coefs, rational = _homogeneous(ctrl)
    knots = []
    for axis, (order, endpoint, bezier, cyclic) in enumerate(flags):
        n = coefs.shape[axis]
        kv, coefs = _nurbs_axis_data(n, order, endpoint, bezier, cyclic, coefs, axis)
        kv, coefs = _trim_empty_supports(kv, coefs, order, axis)
        knots.append(kv)
    return Spline(knots, coefs, rational).clamped()


def _poly_spline(sp, label):
    pts = _read_floats(sp.points, "co", 4)[:, :3]
    _check_finite(pts, label, "coordinates")
    if sp.use_cyclic_u and len(pts) > 1:
        pts = np.concatenate([pts, pts[:1]])
    if len(pts) < 2:
        raise ConversionError(f"{label}: invalid: At least two points required")
    m = len(pts) - 1
    knots = np.concatenate([[0.0], np.arange(m + 1, dtype=float), [float(m)]])
    return Spline([knots], pts)


def _bezier_spline(sp, label):
    """Piecewise cubic: segment i runs co[i], handle_right[i], handle_left[i+1], co[i+1]
    on [i, i+1] (nurbs.md "CURVE objects")."""
    bp = sp.bezier_points
    n = len(bp)
    triples = np.stack([_read_floats(bp, a, 3) for a in ("handle_left", "co", "handle_right")],
                       axis=1)  # (n, 3 [left, co, right], 3)
    _check_finite(triples.reshape(-1, 3), label, "coordinates or handles")
    flat = triples.reshape(-1, 3)
    if sp.use_cyclic_u and n >= 1:
        ctrl = np.concatenate([flat[1:], flat[:2]])
    elif n >= 2:
        ctrl = flat[1:-1]
    else:
        raise ConversionError(f"{label}: invalid: At least two points required")
    segments = (len(ctrl) - 1) // 3
    knots = np.concatenate([np.zeros(4), np.repeat(np.arange(1.0, segments), 3),
                            np.full(4, float(segments))])
    return Spline([knots], ctrl)


def _transform(spline, matrix):
    """Apply a 4x4 matrix to a spline's coefficients: exact on homogeneous coefficients,
    and an affine matrix keeps polynomial splines polynomial."""
    m = np.asarray(matrix, dtype=float)
    coefs = spline.coefs
    if spline.rational:
        return spline.with_coefs(coefs @ m.T)
    if np.array_equal(m[3], (0.0, 0.0, 0.0, 1.0)):
        return spline.with_coefs(coefs @ m[:3, :3].T + m[:3, 3])
    hom = np.concatenate([coefs, np.ones(coefs.shape[:-1] + (1,))], axis=-1) @ m.T
    return spline.with_coefs(hom, rational=True)


def _spline_from_blender(obj, index, sp, world):
    label = _label(obj, index)
    is_surface = obj.type == 'SURFACE'
    if sp.type == 'NURBS':
        spline = _nurbs_spline(sp, is_surface, label)
    elif sp.type == 'POLY' and not (is_surface and sp.point_count_v > 1):
        spline = _poly_spline(sp, label)
    elif sp.type == 'BEZIER' and not is_surface:
        spline = _bezier_spline(sp, label)
    else:
        raise ConversionError(f"{label}: unsupported spline type {sp.type!r}")
    if world:
        spline = _transform(spline, obj.matrix_world)
    return spline


def _curve_data(obj):
    if obj is None or getattr(obj, "type", None) not in {'SURFACE', 'CURVE'}:
        kind = getattr(obj, "type", type(obj).__name__)
        name = getattr(obj, "name", repr(obj))
        raise ConversionError(f"object {name!r}: not a curve or surface ({kind})")
    splines = obj.data.splines
    if len(splines) == 0:
        raise ConversionError(f"object {obj.name!r}: has no splines")
    return splines


def splines_from_object(obj, world=False):
    """Every spline of a 'SURFACE' or 'CURVE' object as ``core.Spline``, exactly.

    Surface splines are bivariate (u along a point row, v across rows); curve splines,
    and surface splines of a single row, are univariate. Coordinates are object-local
    unless ``world``, which applies ``obj.matrix_world`` to the homogeneous coefficients.
    Raises ``ConversionError`` naming the object and the spline for anything Blender
    itself would not evaluate (with Blender's own message), for non-positive or
    non-finite weights and coordinates, and for non-curve or empty objects. Reads only.
    """
    splines = _curve_data(obj)
    return [_spline_from_blender(obj, i, sp, world) for i, sp in enumerate(splines)]


def collect_splines(objects, world=False):
    """``(list of (obj, splines), warnings)`` for operators: bad splines and objects are
    skipped with a one-line warning each instead of raising."""
    found, warnings = [], []
    for obj in objects:
        try:
            splines = _curve_data(obj)
        except ConversionError as exc:
            warnings.append(str(exc))
            continue
        good = []
        for i, sp in enumerate(splines):
            try:
                good.append(_spline_from_blender(obj, i, sp, world))
            except ConversionError as exc:
                warnings.append(str(exc))
        if good:
            found.append((obj, good))
    return found, warnings


# --------------------------------------------------------------------------- writing
MAX_ORDER = 64  # hard range of Spline.order_u/v (nurbs.md "Control points"); the UI shows 2..6

BlenderForm = namedtuple("BlenderForm", "spline endpoint bezier breaks")
BlenderForm.__doc__ = """A spline in Blender's own knots, ready to write.

``spline`` has exactly the knot vectors Blender derives from ``use_endpoint=True`` and
``bezier[axis]`` (nurbs.md "Knot vectors"); ``breaks[axis]`` are the source spline's
breakpoints: Blender parameter s on [j, j+1] is source parameter
``breaks[j] + (s - j) (breaks[j+1] - breaks[j])`` (``source_parameter``)."""


def source_parameter(breaks, s):
    """Source-spline parameter of Blender parameter ``s`` (piecewise linear, exact at
    breakpoints; nurbs.md "Writing arbitrary NURBS back")."""
    breaks = np.asarray(breaks, dtype=float)
    return np.interp(np.asarray(s, dtype=float), np.arange(len(breaks), dtype=float), breaks)


def _uniform(breaks):
    steps = np.diff(breaks)
    return bool(np.all(np.abs(steps - steps.mean()) <= 1e-10 * (breaks[-1] - breaks[0])))


def blender_form(spline):
    """``BlenderForm`` of a core spline (any clamped or unclamped knots).

    Per axis: if the interior knots are simple and uniformly spaced (or the degree is 1),
    the knots already are Blender's endpoint vector up to relabelling the breakpoints, and
    the coefficients are written as they are. Otherwise every interior knot is raised to
    multiplicity p by knot insertion (homogeneous coefficients, exact) and the result is
    Blender's endpoint+bezier vector with p*S+1 points (nurbs.md "Writing arbitrary NURBS
    back"). Raises ``ValueError`` for orders outside 2..64 and for interior knots of
    multiplicity > p (discontinuities Blender cannot hold)."""
    s = spline.clamped()
    endpoint, bezier, breaks = [], [], []
    for axis in range(s.nvar):
        knots, order = s.knots[axis], s.orders[axis]
        p = order - 1
        if not 2 <= order <= MAX_ORDER:
            raise ValueError(f"axis {axis}: order {order}; Blender holds orders 2..{MAX_ORDER}")
        values, counts = core.basis.distinct_interior(knots, order)
        if np.any(counts > p):
            raise ValueError(f"axis {axis}: knot {values[counts > p][0]:g} of multiplicity "
                             f"{counts.max()} > degree {p} (discontinuous)")
        brk = core.basis.breakpoints(knots, order)
        direct = p == 1 or (np.all(counts == 1) and _uniform(brk))
        if not direct:
            s = s.insert_knots(axis, np.repeat(values, p - counts))
        endpoint.append(True)
        bezier.append(not direct)
        breaks.append(brk)
    new_knots = []
    for axis in range(s.nvar):
        n, order = s.shape[axis], s.orders[axis]
        own = blender_knots(n, order, endpoint=True, bezier=bezier[axis])
        relabelled = np.searchsorted(breaks[axis], s.knots[axis]).astype(float)
        if not np.array_equal(own, relabelled):  # pragma: no cover - a bug if reached
            raise AssertionError(f"axis {axis}: knots {s.knots[axis]} do not map to {own}")
        new_knots.append(own)
    return BlenderForm(Spline(new_knots, s.coefs, s.rational), tuple(endpoint),
                       tuple(bezier), tuple(breaks))


def _cartesian_weighted(spline, label):
    """Coefficients as Blender's (…, 4) Cartesian xyz + weight, padded to 3-D."""
    if spline.dim > 3:
        raise ValueError(f"{label}: dimension {spline.dim} > 3")
    coefs = spline.coefs
    if spline.rational:
        w = coefs[..., -1:]
        if np.any(~(w > 0.0)):
            raise ValueError(f"{label}: weights must be positive for Blender")
        xyz = coefs[..., :-1] / w
    else:
        w = np.ones(coefs.shape[:-1] + (1,))
        xyz = coefs
    pad = np.zeros(coefs.shape[:-1] + (3 - spline.dim,))
    return np.concatenate([xyz, pad, w], axis=-1)


def _place(ob, name, collection, source, kind):
    """Link a new object into its collection; results go through ``replace_result``."""
    scene = bpy.context.scene
    if source is not None:
        source_name = source if isinstance(source, str) else source.name
        (collection or results.result_collection(scene)).objects.link(ob)
        results.replace_result(scene, source_name, kind, ob)
    else:
        (collection or scene.collection).objects.link(ob)
    return ob


def _edit_mode_rows(ob, sizes):
    """Give the single-row splines of surface ``ob`` their v rows (nurbs.md "Control
    points": the API cannot set point_count_v). Extrude twice, then subdivide between rows
    0 and 1 of each spline: constant operator calls per spline instead of nv extrusions
    (20x100: 9 ms against 210 ms). ``ob`` must be in the view layer; the active object,
    selection and mode are restored."""
    ctx = bpy.context
    view_layer = ctx.view_layer
    prev_active = view_layer.objects.active
    prev_mode = prev_active.mode if prev_active is not None else 'OBJECT'
    prev_selected = [o for o in view_layer.objects if o.select_get()]
    try:
        if prev_mode != 'OBJECT':
            bpy.ops.object.mode_set(mode='OBJECT')
        for o in prev_selected:
            o.select_set(False)
        view_layer.objects.active = ob
        ob.select_set(True)
        bpy.ops.object.mode_set(mode='EDIT')
        splines = ob.data.splines

        def select(rows_of):
            for sp, (nu, _), rows in zip(splines, sizes, rows_of):
                flags = np.zeros(len(sp.points), dtype=bool)
                flags[rows[0] * nu:rows[1] * nu] = True
                sp.points.foreach_set("select", flags)

        # after an extrusion only the new row is selected
        bpy.ops.curve.select_all(action='SELECT')
        bpy.ops.curve.extrude(mode='TRANSLATION')
        select([(1, 2) if nv >= 3 else (0, 0) for _, nv in sizes])
        if any(nv >= 3 for _, nv in sizes):
            bpy.ops.curve.extrude(mode='TRANSLATION')
        # one subdivision per distinct row count, on rows 0 and 1 of those splines
        missing = np.array([max(0, nv - 3) for _, nv in sizes])
        while np.any(missing > 0):
            count = int(missing[missing > 0].min())
            cuts = min(count, 1000)
            select([(0, 2) if m >= count else (0, 0) for m in missing])
            bpy.ops.curve.subdivide(number_cuts=cuts)
            missing[missing >= count] -= cuts
        bpy.ops.object.mode_set(mode='OBJECT')
    finally:
        ob.select_set(False)
        for o in prev_selected:
            o.select_set(True)
        view_layer.objects.active = prev_active
        if prev_mode != 'OBJECT' and prev_active is not None:
            try:
                bpy.ops.object.mode_set(mode=prev_mode)
            except (RuntimeError, TypeError):
                pass
    got = [(sp.point_count_u, sp.point_count_v) for sp in ob.data.splines]
    if got != [tuple(s) for s in sizes]:  # pragma: no cover - a Blender change
        raise RuntimeError(f"surface rows: built {got}, wanted {sizes}")


def _as_list(spline_or_list):
    if isinstance(spline_or_list, Spline):
        return [spline_or_list]
    return list(spline_or_list)


def _resolution(value, count):
    if value is None:
        return None
    value = np.broadcast_to(np.asarray(value, dtype=int), (count,))
    return [int(v) for v in value]


def surface_object_from_spline(name, spline_or_list, collection=None, source=None,
                               kind="surface", resolution=(4, 4)):
    """A NURBS 'SURFACE' object holding one or several bivariate core splines, exactly in
    shape (see ``blender_form`` for the parameter map; dimensions < 3 are padded with 0).

    ``resolution`` = (res_u, res_v) per spline (Blender samples nu*res_u by nv*res_v,
    nurbs.md "Tessellation"). With ``source`` (an object or a name) the object is a result
    of ``kind``, placed through ``results.replace_result``; otherwise it goes into
    ``collection`` (default: the scene collection)."""
    forms, ctrls = [], []
    for i, spline in enumerate(_as_list(spline_or_list)):
        if spline.nvar != 2:
            raise ValueError(f"spline {i}: a surface needs 2 parameters, got {spline.nvar}")
        form = blender_form(spline)
        forms.append(form)
        ctrls.append(_cartesian_weighted(form.spline, f"spline {i}"))
    if not forms:
        raise ValueError("no splines to write")
    res_u, res_v = (np.broadcast_to(np.asarray(resolution, dtype=int), (2,)).tolist())
    data = bpy.data.curves.new(name, 'SURFACE')
    for ctrl in ctrls:
        sp = data.splines.new('NURBS')
        sp.points.add(ctrl.shape[0] - 1)
        sp.resolution_u = sp.resolution_v = 1  # cheap depsgraph updates between operators
    ob = bpy.data.objects.new(name, data)
    scene = bpy.context.scene
    scene.collection.objects.link(ob)  # edit mode needs the object in the view layer
    try:
        _edit_mode_rows(ob, [c.shape[:2] for c in ctrls])
    except Exception:
        bpy.data.objects.remove(ob)
        bpy.data.curves.remove(data)
        raise
    for sp, form, ctrl in zip(data.splines, forms, ctrls):
        # ctrl[i, j] -> points[j*nu + i]
        sp.points.foreach_set("co", ctrl.transpose(1, 0, 2).astype(np.float32).ravel())
        sp.order_u, sp.order_v = form.spline.orders
        sp.use_cyclic_u = sp.use_cyclic_v = False
        sp.use_endpoint_u = sp.use_endpoint_v = True
        sp.use_bezier_u, sp.use_bezier_v = form.bezier
        sp.resolution_u, sp.resolution_v = res_u, res_v
    scene.collection.objects.unlink(ob)
    return _place(ob, name, collection, source, kind)


def curve_object_from_splines(name, splines, collection=None, source=None, kind="curve",
                              resolution=12):
    """A 3-D 'CURVE' object with one NURBS spline per univariate core spline (dimension
    <= 3, padded with 0; any order Blender accepts, 2..64; rational or not), exact in
    shape with the parameter map of ``blender_form``. ``resolution`` samples per knot
    span (nurbs.md "CURVE objects"; None keeps Blender's default). Placement as
    ``surface_object_from_spline``."""
    splines = _as_list(splines)
    if not splines:
        raise ValueError("no splines to write")
    data = bpy.data.curves.new(name, 'CURVE')
    data.dimensions = '3D'
    res = _resolution(resolution, len(splines))
    try:
        for i, spline in enumerate(splines):
            if spline.nvar != 1:
                raise ValueError(f"spline {i}: a curve needs 1 parameter, got {spline.nvar}")
            form = blender_form(spline)
            ctrl = _cartesian_weighted(form.spline, f"spline {i}")
            sp = data.splines.new('NURBS')
            sp.points.add(len(ctrl) - 1)
            sp.points.foreach_set("co", ctrl.astype(np.float32).ravel())
            sp.order_u = form.spline.orders[0]
            sp.use_cyclic_u = False
            sp.use_endpoint_u = True
            sp.use_bezier_u = form.bezier[0]
            if res is not None:
                sp.resolution_u = res[i]
    except Exception:
        bpy.data.curves.remove(data)
        raise
    ob = bpy.data.objects.new(name, data)
    return _place(ob, name, collection, source, kind)


def polyline_curve_object(name, polylines, closed=False, source=None, kind="polyline",
                          collection=None):
    """A 3-D 'CURVE' object with one POLY spline per (k, 2|3) array; ``closed`` is one
    flag or one per polyline (cyclic splines, no repeated end point)."""
    polylines = [np.asarray(p, dtype=float) for p in polylines]
    flags = np.broadcast_to(np.asarray(closed, dtype=bool), (len(polylines),))
    data = bpy.data.curves.new(name, 'CURVE')
    data.dimensions = '3D'
    for pts, flag in zip(polylines, flags):
        if pts.ndim != 2 or pts.shape[1] > 3 or len(pts) == 0:
            bpy.data.curves.remove(data)
            raise ValueError(f"polyline of shape {pts.shape}: need (k, 2|3), k >= 1")
        co = np.zeros((len(pts), 4), dtype=np.float32)
        co[:, :pts.shape[1]] = pts
        co[:, 3] = 1.0
        sp = data.splines.new('POLY')
        sp.points.add(len(pts) - 1)
        sp.points.foreach_set("co", co.ravel())
        sp.use_cyclic_u = bool(flag)
    ob = bpy.data.objects.new(name, data)
    return _place(ob, name, collection, source, kind)


# --------------------------------------------------------------------------- meshes
def grid_faces(nu, nv, cyclic=(False, False)):
    """Quad corner indices (F, 4) of an nu x nv vertex grid with vertex ``iu*nv + iv``
    (v fastest), wound like Blender's surface tessellation (nurbs.md "Tessellation":
    face (p1, p3, p4, p2), normals along dS/dv x dS/du)."""
    cu, cv = bool(cyclic[0]) and nu > 2, bool(cyclic[1]) and nv > 2
    iu = np.arange(nu if cu else nu - 1)
    iv = np.arange(nv if cv else nv - 1)
    a, b = np.meshgrid(iu, iv, indexing="ij")
    a1, b1 = (a + 1) % nu, (b + 1) % nv
    faces = np.stack([a * nv + b1, a1 * nv + b1, a1 * nv + b, a * nv + b], axis=-1)
    return faces.reshape(-1, 4)


_ATTRIBUTE_TYPES = {  # (kind of dtype, trailing width) -> (data_type, foreach field)
    ("f", 1): ('FLOAT', "value"), ("i", 1): ('INT', "value"), ("b", 1): ('BOOLEAN', "value"),
    ("f", 2): ('FLOAT2', "vector"), ("f", 3): ('FLOAT_VECTOR', "vector"),
    ("f", 4): ('FLOAT_COLOR', "color"),
}


def _attribute_type(values, grid_shape, name):
    values = np.asarray(values)
    if values.shape[:2] != tuple(grid_shape) or values.ndim not in (2, 3):
        raise ValueError(f"attribute {name!r}: shape {values.shape}, want {tuple(grid_shape)}"
                         f"[, k]")
    width = 1 if values.ndim == 2 else values.shape[2]
    kind = {"f": "f", "i": "i", "u": "i", "b": "b"}.get(values.dtype.kind)
    key = (kind, width)
    if key not in _ATTRIBUTE_TYPES:
        raise ValueError(f"attribute {name!r}: no Blender type for dtype {values.dtype} "
                         f"and width {width}")
    return values, _ATTRIBUTE_TYPES[key]


def mesh_object_from_grid(name, points, attributes=None, cyclic=(False, False), source=None,
                          kind="analysis", collection=None):
    """Quad mesh of an (nu, nv, 3) point grid (vertex ``iu*nv + iv``, see ``grid_faces``)
    with POINT attributes: (nu, nv) float -> FLOAT, int -> INT, bool -> BOOLEAN;
    (nu, nv, 2|3|4) float -> FLOAT2 | FLOAT_VECTOR | FLOAT_COLOR (the first colour
    attribute becomes the active and render colour). All through ``foreach_set``."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"points of shape {points.shape}: need (nu, nv, 3)")
    nu, nv = points.shape[:2]
    checked = {key: _attribute_type(val, (nu, nv), key)
               for key, val in (attributes or {}).items()}
    faces = grid_faces(nu, nv, cyclic) if nu > 1 and nv > 1 else np.zeros((0, 4), int)
    me = bpy.data.meshes.new(name)
    me.vertices.add(nu * nv)
    me.vertices.foreach_set("co", points.astype(np.float32).ravel())
    me.loops.add(faces.size)
    me.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    me.polygons.add(len(faces))
    me.polygons.foreach_set("loop_start", np.arange(0, faces.size, 4, dtype=np.int32))
    me.update(calc_edges=True)
    first_color = None
    for key, (values, (data_type, field)) in checked.items():
        attr = me.attributes.new(name=key, type=data_type, domain='POINT')
        dtype = {"INT": np.int32, "BOOLEAN": bool}.get(data_type, np.float32)
        attr.data.foreach_set(field, values.astype(dtype).ravel())
        if data_type == 'FLOAT_COLOR' and first_color is None:
            first_color = key
    if first_color is not None:
        colors = me.color_attributes
        colors.active_color = colors[first_color]
        colors.render_color_index = colors.find(first_color)
    ob = bpy.data.objects.new(name, me)
    return _place(ob, name, collection, source, kind)
