"""Build real Blender NURBS/POLY/BEZIER objects for tests, tessellate them, and compute
the exact parameters Blender samples (shared/reference/blender-nurbs.md, "nurbs.md").

Independent of ``operators.convert`` on purpose: surfaces get their rows by the plain
extrude loop of nurbs.md "Control points" (the writer uses subdivision), and knots come
from a literal transcription of the rule below, so the tests cross-check both.

Spec dictionaries:
- surface spline: ``ctrl`` (nu, nv, 4) Cartesian xyz + weight, ``order``, ``endpoint``,
  ``bezier``, ``cyclic`` (pairs u, v), ``resolution`` (res_u, res_v);
- curve spline: ``type`` 'NURBS' (``ctrl`` (n, 4), ``order``, ``endpoint``, ``bezier``,
  ``cyclic``, ``resolution``), 'POLY' (``ctrl`` (n, 4), ``cyclic``) or 'BEZIER'
  (``triples`` (n, 3, 3): handle_left, co, handle_right; ``cyclic``, ``resolution``).
"""
import numpy as np

import bpy

F32 = np.float32


# ------------------------------------------------------------------- building
def _link(ob, collection=None):
    (collection or bpy.context.scene.collection).objects.link(ob)
    return ob


def surface_object(name, specs, collection=None):
    """A 'SURFACE' object with one NURBS spline per spec (see module docstring)."""
    data = bpy.data.curves.new(name, 'SURFACE')
    ob = _link(bpy.data.objects.new(name, data), collection)
    for spec in specs:
        nu, nv = spec["ctrl"].shape[:2]
        # one spline at a time: extrusion acts on every selected row
        data.splines.new('NURBS').points.add(nu - 1)
        bpy.context.view_layer.objects.active = ob
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.curve.select_all(action='DESELECT')
        sp = data.splines[-1]
        sp.points.foreach_set("select", np.ones(len(sp.points), bool))
        for _ in range(nv - 1):
            bpy.ops.curve.extrude(mode='TRANSLATION')
        bpy.ops.object.mode_set(mode='OBJECT')
    for sp, spec in zip(data.splines, specs):
        assert (sp.point_count_u, sp.point_count_v) == spec["ctrl"].shape[:2]
        sp.points.foreach_set("co", spec["ctrl"].transpose(1, 0, 2).astype(F32).ravel())
        sp.order_u, sp.order_v = spec["order"]
        sp.use_endpoint_u, sp.use_endpoint_v = spec["endpoint"]
        sp.use_bezier_u, sp.use_bezier_v = spec["bezier"]
        sp.use_cyclic_u, sp.use_cyclic_v = spec["cyclic"]
        sp.resolution_u, sp.resolution_v = spec["resolution"]
    return ob


def curve_object(name, specs, collection=None, dimensions='3D'):
    """A 'CURVE' object with one spline per spec (see module docstring)."""
    data = bpy.data.curves.new(name, 'CURVE')
    data.dimensions = dimensions
    for spec in specs:
        kind = spec["type"]
        sp = data.splines.new(kind)
        if kind == 'BEZIER':
            triples = np.asarray(spec["triples"], dtype=float)
            sp.bezier_points.add(len(triples) - 1)
            for point in sp.bezier_points:
                point.handle_left_type = point.handle_right_type = 'FREE'
            for i, attr in enumerate(("handle_left", "co", "handle_right")):
                sp.bezier_points.foreach_set(attr, triples[:, i].astype(F32).ravel())
        else:
            sp.points.add(len(spec["ctrl"]) - 1)
            sp.points.foreach_set("co", np.asarray(spec["ctrl"]).astype(F32).ravel())
        if kind == 'NURBS':
            sp.order_u = spec["order"]
            sp.use_endpoint_u = spec["endpoint"]
            sp.use_bezier_u = spec["bezier"]
        sp.use_cyclic_u = spec["cyclic"]
        if "resolution" in spec:
            sp.resolution_u = spec["resolution"]
    return _link(bpy.data.objects.new(name, data), collection)


def tessellate(ob):
    """Blender's own tessellation: (vertices (N, 3) float64, faces list, edges (E, 2))."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = ob.evaluated_get(depsgraph)
    me = evaluated.to_mesh()
    try:
        co = np.empty(len(me.vertices) * 3, dtype=F32)
        me.vertices.foreach_get("co", co)
        faces = [tuple(p.vertices) for p in me.polygons]
        edges = np.empty(len(me.edges) * 2, dtype=np.int32)
        me.edges.foreach_get("vertices", edges)
    finally:
        evaluated.to_mesh_clear()
    return co.reshape(-1, 3).astype(float), faces, edges.reshape(-1, 2)


# ------------------------------------------------------------------- knots, samples
def blender_knots(n, k, endpoint, bezier, cyclic):
    """nurbs.md "Knot vectors", transcribed literally (float32 like Blender)."""
    rep = k - 1 if bezier else 1
    head = (k - (1 if cyclic else 0)) if endpoint else (min(2, rep) if bezier else 1)
    tail = 2 * k - 1 if cyclic else (k if endpoint else 0)
    count = n + k + (k - 1 if cyclic else 0)
    off = 1 if (endpoint and cyclic) else 0
    knots = np.zeros(count, dtype=F32)
    cur = 1 if off else 0
    for i in range(off, count - tail):
        knots[i] = cur
        head -= 1
        if head == 0:
            cur += 1
            head = rep
    for i in range(tail):
        knots[count - tail + i] = cur + knots[i] - knots[0]
    return knots


def blender_valid(n, k, bezier, cyclic, endpoint):
    """nurbs.md "Validity" for one direction."""
    if n < 2 or n < k:
        return False
    if bezier:  # at order 2 too (n = 2 open bezier is invalid)
        if cyclic:
            return n % (k - 1) == 0
        if not endpoint:
            return n > k
    return True


def surface_samples(n, k, endpoint, bezier, cyclic, res):
    """Parameters of one surface direction as Blender samples them: n*res values,
    float32 accumulated stepping over the whole domain (nurbs.md "Tessellation")."""
    knots = blender_knots(n, k, endpoint, bezier, cyclic)
    tot = n * res
    start = knots[k - 1]
    end = knots[n + k - 1] if cyclic else knots[n]
    step = F32((end - start) / F32(tot if cyclic else tot - 1))
    steps = np.full(tot, step, dtype=F32)
    steps[0] = start
    return np.add.accumulate(steps, dtype=F32).astype(float)


def curve_samples(n, k, endpoint, bezier, cyclic, res):
    """Parameters of a NURBS curve as Blender 5.0 samples it: ``res`` per non-empty knot
    span, float32 ``knot + j * (delta / res)``, plus the end when open (nurbs.md "CURVE
    objects"; ``calculate_basis_cache`` in curve_nurbs.cc)."""
    knots = blender_knots(n, k, endpoint, bezier, cyclic)
    wrapped = n + (k - 1 if cyclic else 0)
    spans = [i for i in range(k - 1, wrapped) if knots[i] < knots[i + 1]]
    out = []
    for i in spans:
        knot_step = F32(F32(knots[i + 1] - knots[i]) / F32(res))
        j = np.arange(res, dtype=F32)
        out.append(knots[i] + j * knot_step)
    if not cyclic:
        out.append(np.array([knots[wrapped]], dtype=F32))
    return np.concatenate(out).astype(float)


def bezier_samples(n_points, cyclic, res):
    """Bezier curve parameters: ``res`` per segment at s + j/res, plus the end when open."""
    segments = n_points if cyclic else n_points - 1
    t = (np.arange(segments)[:, None] + np.arange(res)[None, :] / res).ravel()
    return np.append(t, float(segments)) if not cyclic else t


# ------------------------------------------------------------------- random specs
def _scale(rng):
    return float(10.0 ** rng.uniform(-1, 2))


def curve_evaluable(n, k, endpoint, bezier, cyclic):
    """CURVE objects go through 5.0's Curves evaluator, whose ``check_valid_eval_params``
    (curve_nurbs.cc) also rejects open-mode (no endpoint) Bezier knots with n <= k when
    cyclic; ``valid_message`` accepts that one case (k = 2, n = 2, cyclic), which Blender
    then draws as its control points."""
    return blender_valid(n, k, bezier, cyclic, endpoint) and not (bezier and not endpoint
                                                                  and n <= k)


def _direction(rng, curve=False):
    """(n, order, endpoint, bezier, cyclic) valid for Blender."""
    valid = curve_evaluable if curve else (
        lambda n, k, e, b, c: blender_valid(n, k, b, c, e))
    while True:
        k = int(rng.integers(2, 7))
        n = int(rng.integers(max(2, k), k + 6))
        endpoint, bezier = bool(rng.random() < 0.5), bool(rng.random() < 0.4)
        cyc = bool(rng.random() < 0.3)
        if valid(n, k, endpoint, bezier, cyc):
            return n, k, endpoint, bezier, cyc


def _weights(rng, shape):
    if rng.random() < 0.4:
        return np.ones(shape)
    return rng.uniform(0.3, 3.0, shape)


def random_surface_spec(rng):
    du, dv = _direction(rng), _direction(rng)
    nu, nv = du[0], dv[0]
    scale = _scale(rng)
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    xyz = np.stack([u, v, np.zeros_like(u)], axis=-1) + rng.normal(0, 0.3, (nu, nv, 3))
    ctrl = np.concatenate([scale * (xyz + rng.normal(0, 0.5, 3)), _weights(rng, (nu, nv, 1))],
                          axis=-1)
    return {"ctrl": ctrl, "order": (du[1], dv[1]), "endpoint": (du[2], dv[2]),
            "bezier": (du[3], dv[3]), "cyclic": (du[4], dv[4]),
            "resolution": (int(rng.integers(1, 6)), int(rng.integers(1, 6)))}


def random_curve_spec(rng, kind=None):
    kind = kind or str(rng.choice(['NURBS', 'NURBS', 'NURBS', 'POLY', 'BEZIER']))
    scale = _scale(rng)
    if kind == 'BEZIER':
        n = int(rng.integers(2, 7))
        triples = scale * rng.normal(0, 1, (n, 3, 3))
        return {"type": kind, "triples": triples, "cyclic": bool(rng.random() < 0.4),
                "resolution": int(rng.integers(1, 13))}
    n, k, endpoint, bezier, cyclic = _direction(rng, curve=True)
    ctrl = np.concatenate([scale * rng.normal(0, 1, (n, 3)), _weights(rng, (n, 1))], axis=-1)
    if kind == 'POLY':
        ctrl[:, 3] = 1.0
        return {"type": kind, "ctrl": ctrl, "cyclic": cyclic}
    return {"type": kind, "ctrl": ctrl, "order": k, "endpoint": endpoint, "bezier": bezier,
            "cyclic": cyclic, "resolution": int(rng.integers(1, 13))}


def spec_size(spec):
    """Extent of a spec's control points (the tolerance scale)."""
    pts = spec["triples"].reshape(-1, 3) if "triples" in spec else spec["ctrl"][..., :3]
    pts = pts.reshape(-1, 3)
    return float(np.max(pts.max(axis=0) - pts.min(axis=0)))
