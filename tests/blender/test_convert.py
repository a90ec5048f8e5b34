"""Reading Blender NURBS/POLY/BEZIER data into core splines, checked against Blender's own
tessellation vertex for vertex (shared/reference/blender-nurbs.md, "nurbs.md").

Random cases are seeded (case i uses ``default_rng(offset + i)``) and batched a few dozen per
test so that a per-test factory reset stays cheap; a failure names its case.
"""
import importlib
import re

import bpy
import numpy as np
import pytest

import nurbs_factory as nf

TOL = 1e-6  # relative to the extent of the control points
SURFACE_CASES = 400
CURVE_CASES = 320
BATCH = 40


@pytest.fixture(scope="module")
def conv(freeform_package):
    return importlib.import_module("freeform.operators.convert")


def _remove(ob):
    data = ob.data
    bpy.data.objects.remove(ob)
    if data is not None and data.users == 0:
        bpy.data.curves.remove(data)


# ------------------------------------------------------------------- knots, validity
def test_knot_rule_examples(conv):
    """The n = 6 examples of nurbs.md "Knot vectors"."""
    def knots(k, **flags):
        return conv.blender_knots(6, k, **flags).tolist()

    assert knots(4, endpoint=True) == [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]
    assert knots(4, bezier=True) == [0, 0, 1, 1, 1, 2, 2, 2, 3, 3]
    assert knots(4, cyclic=True) == list(range(13))
    assert knots(3, endpoint=True, bezier=True) == [0, 0, 0, 1, 1, 2, 2, 2, 2]
    assert knots(4, cyclic=True, endpoint=True) == [0, 1, 1, 1, 2, 3, 4, 5, 5, 5, 6, 7, 8]


def test_knot_rule_matches_literal_transcription(conv):
    for n in range(2, 14):
        for k in range(2, 9):
            for flags in np.ndindex(2, 2, 2):
                ours = conv.blender_knots(n, k, *map(bool, flags))
                assert np.array_equal(ours, nf.blender_knots(n, k, *map(bool, flags))), (n, k, flags)
                assert np.all(np.diff(ours) >= 0)


def test_validity_rule_matches_blender(conv):
    """Our fallback rule (for Blenders without ``valid_message``) agrees with Blender."""
    data = bpy.data.curves.new("valid", 'CURVE')
    try:
        for n in range(2, 12):
            for k in range(2, 7):
                for endpoint, bezier, cyclic in np.ndindex(2, 2, 2):
                    sp = data.splines.new('NURBS')
                    sp.points.add(n - 1)
                    sp.order_u = k
                    sp.use_endpoint_u, sp.use_bezier_u, sp.use_cyclic_u = (
                        bool(endpoint), bool(bezier), bool(cyclic))
                    theirs = sp.valid_message(0)
                    ours = conv.own_validity(n, sp.order_u, bezier, cyclic, endpoint)
                    assert (theirs is None) == (ours is None), (n, k, endpoint, bezier, cyclic)
                    assert (theirs is None) == nf.blender_valid(n, sp.order_u, bezier, cyclic,
                                                                endpoint)
                    data.splines.remove(sp)
    finally:
        bpy.data.curves.remove(data)


# ------------------------------------------------------------------- surfaces
def _overshoot_model(spec, axis_samples):
    """Blender's values at samples past the end of an open non-endpoint direction.

    The last float32-accumulated sample lands a few ulps past the domain end; Blender then
    evaluates in the next knot span with the basis functions that exist, not renormalised
    when polynomial (``basisNurb``/``makeFaces`` in curve.cc): an error of order
    ulps x |P|, which grows with the distance from the origin. That is the spline on
    Blender's raw knots with one extra zero homogeneous coefficient, evaluated there.
    Only those samples use this model; all others are compared with the converted spline.
    (k zero coefficients, so that even a knot of multiplicity k-1 at the end is passed.)
    """
    from freeform.core import Spline
    ctrl = spec["ctrl"]
    rational = not np.all(ctrl[..., 3] == 1.0)
    coefs = ctrl[..., :3]
    if rational:
        coefs = np.concatenate([ctrl[..., :3] * ctrl[..., 3:], ctrl[..., 3:]], axis=-1)
    knots, samples = [], []
    for axis in range(2):
        n, k = ctrl.shape[axis], spec["order"][axis]
        endpoint, bezier, cyclic = (spec[f][axis] for f in ("endpoint", "bezier", "cyclic"))
        kv = nf.blender_knots(n, k, endpoint, bezier, cyclic).astype(float)
        t = axis_samples[axis]
        if cyclic:
            coefs = np.take(coefs, np.arange(n + k - 1) % n, axis=axis)
        elif endpoint:
            while kv[-k - 1] == kv[-1]:  # trailing points of zero support (endpoint+bezier)
                kv = kv[:-1]
                coefs = np.delete(coefs, -1, axis=axis)
            t = np.minimum(t, kv[-1])  # basisNurb clamps to the last knot
        else:  # k zero coefficients: the first span past the end lies inside the domain
            zeros = np.zeros_like(np.take(coefs, [0] * k, axis=axis))
            coefs = np.concatenate([coefs, zeros], axis=axis)
            kv = np.append(kv, kv[-1] + np.arange(1.0, k + 1))
        knots.append(kv)
        samples.append(t)
    return Spline(knots, coefs, rational).grid(*samples)


def _surface_expected(conv, spline, spec):
    """Our spline at Blender's samples (nurbs.md "Tessellation"), shape (totu, totv, 3)."""
    nu, nv = spec["ctrl"].shape[:2]
    samples = [nf.surface_samples(n, spec["order"][a], spec["endpoint"][a], spec["bezier"][a],
                                  spec["cyclic"][a], spec["resolution"][a])
               for a, n in enumerate((nu, nv))]
    clipped = [np.clip(t, lo, hi) for t, (lo, hi) in zip(samples, spline.domain)]
    expected = spline.grid(*clipped)
    past = [(t > hi) & (not spec["endpoint"][a]) & (not spec["cyclic"][a])
            for a, (t, (lo, hi)) in enumerate(zip(samples, spline.domain))]
    if np.any(past[0]) or np.any(past[1]):
        model = _overshoot_model(spec, samples)
        mask = past[0][:, None] | past[1][None, :]
        expected[mask] = model[mask]
    return expected, samples


def _check_surface_case(conv, case, worst):
    rng = np.random.default_rng(1000 + case)
    spec = nf.random_surface_spec(rng)
    ob = nf.surface_object(f"surface {case}", [spec])
    try:
        verts, faces, _ = nf.tessellate(ob)
        (spline,) = conv.splines_from_object(ob)
        expected, samples = _surface_expected(conv, spline, spec)
        totu, totv = len(samples[0]), len(samples[1])
        assert verts.shape == (totu * totv, 3), f"case {case}: {verts.shape}"
        dev = np.abs(expected.reshape(-1, 3) - verts).max() / nf.spec_size(spec)
        assert dev <= TOL, f"case {case}: deviation {dev:.3g} ({spec['order']}, " \
                           f"endpoint {spec['endpoint']}, bezier {spec['bezier']}, " \
                           f"cyclic {spec['cyclic']})"
        assert spline.rational == (not np.all(spec["ctrl"][..., 3] == 1.0))
        assert spline.is_clamped()
        want = sorted(map(tuple, conv.grid_faces(totu, totv, spec["cyclic"]).tolist()))
        assert sorted(faces) == want, f"case {case}: faces differ"
        worst.append(dev)
    finally:
        _remove(ob)


@pytest.mark.parametrize("batch", range(SURFACE_CASES // BATCH))
def test_surfaces_match_blender_tessellation(conv, empty_blender, batch):
    worst = []
    for case in range(batch * BATCH, (batch + 1) * BATCH):
        _check_surface_case(conv, case, worst)
    print(f"surfaces {batch}: worst relative deviation {max(worst):.3g}")


def test_surface_with_several_splines(conv, empty_blender):
    rng = np.random.default_rng(7)
    specs = [nf.random_surface_spec(rng) for _ in range(3)]
    ob = nf.surface_object("several", specs)
    verts, _, _ = nf.tessellate(ob)
    splines = conv.splines_from_object(ob)
    assert len(splines) == 3
    expected = np.concatenate([_surface_expected(conv, s, spec)[0].reshape(-1, 3)
                               for s, spec in zip(splines, specs)])
    size = max(nf.spec_size(s) for s in specs)
    assert np.abs(expected - verts).max() <= TOL * size


def test_cyclic_domain_is_blenders(conv, empty_blender):
    """A cyclic direction keeps Blender's parameter values: [k-1, n+k-1] of its knots."""
    rng = np.random.default_rng(3)
    ctrl = np.concatenate([rng.normal(0, 1, (6, 5, 3)), rng.uniform(0.5, 2, (6, 5, 1))], -1)
    spec = {"ctrl": ctrl, "order": (4, 3), "endpoint": (False, True), "bezier": (False, False),
            "cyclic": (True, True), "resolution": (2, 2)}
    ob = nf.surface_object("cyclic", [spec])
    (s,) = conv.splines_from_object(ob)
    # u: 0 1 2 ... 12 -> [3, 9]; v (cyclic + endpoint, k = 3): 0 1 1 2 3 4 5 5 6 7 -> [1, 5]
    assert s.domain == ((3.0, 9.0), (1.0, 5.0))
    t = np.linspace(*s.domain[1], 7)
    assert np.allclose(s(np.full(7, 3.0), t), s(np.full(7, 9.0), t))  # closed in u


# ------------------------------------------------------------------- curves
def _curve_expected(conv, spline, spec):
    if spec["type"] == 'POLY':
        return spec["ctrl"][:, :3]
    if spec["type"] == 'BEZIER':
        t = nf.bezier_samples(len(spec["triples"]), spec["cyclic"], spec["resolution"])
    else:
        n = len(spec["ctrl"])
        t = nf.curve_samples(n, spec["order"], spec["endpoint"], spec["bezier"], spec["cyclic"],
                             spec["resolution"])
    lo, hi = spline.domain[0]
    return spline(np.clip(t, lo, hi))


def _check_curve_case(conv, case, worst):
    rng = np.random.default_rng(5000 + case)
    specs = [nf.random_curve_spec(rng) for _ in range(int(rng.integers(1, 4)))]
    ob = nf.curve_object(f"curve {case}", specs)
    try:
        verts, _, _ = nf.tessellate(ob)
        splines = conv.splines_from_object(ob)
        assert [s.nvar for s in splines] == [1] * len(specs)
        expected = np.concatenate([_curve_expected(conv, s, spec)
                                   for s, spec in zip(splines, specs)])
        assert expected.shape == verts.shape, f"case {case}: {expected.shape} {verts.shape}"
        size = max(nf.spec_size(s) for s in specs)
        dev = np.abs(expected - verts).max() / size
        kinds = [(s["type"], s.get("order"), s.get("endpoint"), s.get("bezier"), s["cyclic"])
                 for s in specs]
        assert dev <= TOL, f"case {case}: deviation {dev:.3g} {kinds}"
        worst.append(dev)
    finally:
        _remove(ob)


@pytest.mark.parametrize("batch", range(CURVE_CASES // BATCH))
def test_curves_match_blender_tessellation(conv, empty_blender, batch):
    worst = []
    for case in range(batch * BATCH, (batch + 1) * BATCH):
        _check_curve_case(conv, case, worst)
    print(f"curves {batch}: worst relative deviation {max(worst):.3g}")


def test_curve_kinds_and_orders(conv, empty_blender):
    rng = np.random.default_rng(11)
    specs = [nf.random_curve_spec(rng, kind) for kind in ('POLY', 'BEZIER', 'NURBS')]
    specs[0]["cyclic"] = True
    ob = nf.curve_object("kinds", specs)
    poly, bez, nurbs = conv.splines_from_object(ob)
    assert poly.orders == (2,) and not poly.rational
    assert np.allclose(poly(poly.domain[0][1]), specs[0]["ctrl"][0, :3])  # closed
    assert bez.orders == (4,) and bez.domain[0][0] == 0.0
    n_bez = len(specs[1]["triples"])
    assert bez.domain[0][1] == (n_bez if specs[1]["cyclic"] else n_bez - 1)
    assert nurbs.orders == (specs[2]["order"],)


def test_2d_curve_reads_as_3d(conv, empty_blender):
    rng = np.random.default_rng(12)
    spec = nf.random_curve_spec(rng, 'NURBS')
    spec["ctrl"][:, 2] = 0.0
    ob = nf.curve_object("flat", [spec], dimensions='2D')
    (s,) = conv.splines_from_object(ob)
    assert s.dim == 3
    verts, _, _ = nf.tessellate(ob)
    assert np.abs(_curve_expected(conv, s, spec) - verts).max() <= TOL * nf.spec_size(spec)


# ------------------------------------------------------------------- Blender's primitives
def _spec_of(sp):
    """A factory spec read back from a Blender NURBS surface spline."""
    nu, nv = sp.point_count_u, sp.point_count_v
    co = np.empty(nu * nv * 4, dtype=np.float32)
    sp.points.foreach_get("co", co)
    return {"ctrl": co.reshape(nv, nu, 4).transpose(1, 0, 2).astype(float),
            "order": (sp.order_u, sp.order_v), "endpoint": (sp.use_endpoint_u, sp.use_endpoint_v),
            "bezier": (sp.use_bezier_u, sp.use_bezier_v), "cyclic": (sp.use_cyclic_u, sp.use_cyclic_v),
            "resolution": (sp.resolution_u, sp.resolution_v)}


def _single_row_samples(sp):
    """A one-row surface spline is drawn like a legacy curve (``BKE_nurb_makeCurve``):
    res * segments samples, float32 accumulated over the whole domain."""
    n, k, cyclic = sp.point_count_u, sp.order_u, sp.use_cyclic_u
    knots = nf.blender_knots(n, k, sp.use_endpoint_u, sp.use_bezier_u, cyclic)
    tot = sp.resolution_u * (n if cyclic else n - 1)
    start, end = knots[k - 1], knots[n + k - 1] if cyclic else knots[n]
    steps = np.full(tot, np.float32((end - start) / np.float32(tot - (0 if cyclic else 1))))
    steps[0] = start
    return np.add.accumulate(steps, dtype=np.float32).astype(float)


PRIMITIVES = ["surface.primitive_nurbs_surface_curve_add",
              "surface.primitive_nurbs_surface_circle_add",
              "surface.primitive_nurbs_surface_surface_add",
              "surface.primitive_nurbs_surface_cylinder_add",
              "surface.primitive_nurbs_surface_sphere_add",
              "surface.primitive_nurbs_surface_torus_add",
              "curve.primitive_bezier_curve_add", "curve.primitive_bezier_circle_add",
              "curve.primitive_nurbs_curve_add", "curve.primitive_nurbs_circle_add",
              "curve.primitive_nurbs_path_add"]


@pytest.mark.parametrize("idname", PRIMITIVES)
def test_blender_primitives(conv, empty_blender, idname):
    """Blender's own primitives (AUTO Bezier handles, spheres with weights, ...)."""
    module, name = idname.split(".")
    getattr(getattr(bpy.ops, module), name)(location=(1.0, 2.0, 3.0))
    ob = bpy.context.active_object
    (s,) = conv.splines_from_object(ob)
    sp = ob.data.splines[0]
    verts, _, _ = nf.tessellate(ob)
    if sp.type == 'BEZIER':
        t = nf.bezier_samples(len(sp.bezier_points), sp.use_cyclic_u, sp.resolution_u)
        expected = s(t)
    elif ob.type == 'CURVE':
        expected = s(nf.curve_samples(sp.point_count_u, sp.order_u, sp.use_endpoint_u,
                                      sp.use_bezier_u, sp.use_cyclic_u, sp.resolution_u))
    elif sp.point_count_v == 1:
        assert s.nvar == 1
        expected = s(np.clip(_single_row_samples(sp), *s.domain[0]))
    else:
        expected = _surface_expected(conv, s, _spec_of(sp))[0].reshape(-1, 3)
    assert expected.shape == verts.shape
    assert np.abs(expected - verts).max() <= TOL * max(ob.dimensions)


# ------------------------------------------------------------------- options
def test_world_transform(conv, empty_blender):
    rng = np.random.default_rng(21)
    spec = nf.random_surface_spec(rng)
    spec["ctrl"][..., 3] = rng.uniform(0.5, 2.0, spec["ctrl"].shape[:2])
    ob = nf.surface_object("moved", [spec])
    ob.location = (1.0, -2.0, 3.0)
    ob.rotation_euler = (0.3, -0.7, 1.1)
    ob.scale = (2.0, 0.5, 1.5)
    bpy.context.view_layer.update()
    (local,) = conv.splines_from_object(ob)
    (world,) = conv.splines_from_object(ob, world=True)
    m = np.array(ob.matrix_world)
    us, vs = (np.linspace(lo, hi, 9) for lo, hi in local.domain)
    pts = local.grid(us, vs)
    mapped = pts @ m[:3, :3].T + m[:3, 3]
    assert world.rational and np.allclose(world.grid(us, vs), mapped, rtol=0, atol=1e-9 * np.abs(mapped).max())


def test_rational_only_when_a_weight_differs(conv, empty_blender):
    rng = np.random.default_rng(22)
    spec = nf.random_curve_spec(rng, 'NURBS')
    spec["ctrl"][:, 3] = 1.0
    a = nf.curve_object("ones", [spec])
    spec["ctrl"][0, 3] = 1.5
    b = nf.curve_object("one differs", [spec])
    assert not conv.splines_from_object(a)[0].rational
    assert conv.splines_from_object(b)[0].rational


# ------------------------------------------------------------------- errors
def _snapshot(ob):
    return [_points(sp) for sp in ob.data.splines]


def _points(sp):
    pts = np.empty(len(sp.points) * 4, dtype=np.float32)
    sp.points.foreach_get("co", pts)
    return pts, sp.order_u, sp.use_cyclic_u, sp.use_bezier_u, sp.use_endpoint_u


def _same(a, b):
    return all(np.array_equal(x[0], y[0], equal_nan=True) and x[1:] == y[1:] for x, y in zip(a, b))


def test_invalid_spline_reported_with_blenders_message(conv, empty_blender):
    rng = np.random.default_rng(31)
    good = nf.random_curve_spec(rng, 'NURBS')
    bad = dict(nf.random_curve_spec(rng, 'NURBS'))
    bad["ctrl"] = bad["ctrl"][:5]
    bad.update(order=4, bezier=True, cyclic=True, endpoint=False)  # 5 % 3 != 0
    ob = nf.curve_object("Broken Curve", [good, bad])
    before = _snapshot(ob)
    message = ob.data.splines[1].valid_message(0)
    assert message
    with pytest.raises(conv.ConversionError) as info:
        conv.splines_from_object(ob)
    text = str(info.value)
    assert "'Broken Curve'" in text and "spline 1" in text and message in text
    assert "\n" not in text
    assert _same(before, _snapshot(ob))
    found, warnings = conv.collect_splines([ob])
    assert len(found) == 1 and len(found[0][1]) == 1 and len(warnings) == 1
    assert "spline 1" in warnings[0]


def test_invalid_surface_spline(conv, empty_blender):
    rng = np.random.default_rng(32)
    ctrl = np.concatenate([rng.normal(0, 1, (4, 4, 3)), np.ones((4, 4, 1))], -1)
    spec = {"ctrl": ctrl, "order": (2, 4), "endpoint": (False, False), "bezier": (False, True),
            "cyclic": (False, True), "resolution": (2, 2)}  # v: cyclic bezier, 4 % 3 != 0
    ob = nf.surface_object("Bad Surface", [spec])
    message = ob.data.splines[0].valid_message(1)
    assert message and ob.data.splines[0].valid_message(0) is None
    with pytest.raises(conv.ConversionError,
                       match=rf"'Bad Surface' spline 0: invalid in V: {re.escape(message)}"):
        conv.splines_from_object(ob)
    assert len(nf.tessellate(ob)[0]) == 0  # Blender draws nothing either


@pytest.mark.parametrize("value, what", [(0.0, "weight"), (-1.0, "weight"),
                                         (np.nan, "non-finite"), (np.inf, "non-finite")])
def test_bad_weights_rejected(conv, empty_blender, value, what):
    rng = np.random.default_rng(33)
    specs = [nf.random_curve_spec(rng, 'NURBS') for _ in range(3)]
    specs[2]["ctrl"][1, 3] = value
    ob = nf.curve_object("Weighty", specs)
    before = _snapshot(ob)
    with pytest.raises(conv.ConversionError, match=rf"'Weighty' spline 2: .*{what}"):
        conv.splines_from_object(ob)
    assert _same(before, _snapshot(ob))
    found, warnings = conv.collect_splines([ob])
    assert len(found[0][1]) == 2 and "spline 2" in warnings[0]


def test_bad_coordinates_rejected(conv, empty_blender):
    rng = np.random.default_rng(34)
    spec = nf.random_surface_spec(rng)
    spec["ctrl"][0, 1, 2] = np.nan
    ob = nf.surface_object("Nan Surface", [spec])
    with pytest.raises(conv.ConversionError, match=r"'Nan Surface' spline 0: non-finite"):
        conv.splines_from_object(ob)
    spec = nf.random_curve_spec(rng, 'BEZIER')
    spec["triples"][0, 2, 0] = np.inf
    ob = nf.curve_object("Inf Bezier", [spec])
    with pytest.raises(conv.ConversionError, match=r"'Inf Bezier' spline 0: non-finite"):
        conv.splines_from_object(ob)


def test_non_curve_objects(conv, empty_blender):
    mesh = bpy.data.objects.new("A Mesh", bpy.data.meshes.new("m"))
    empty = bpy.data.objects.new("An Empty", None)
    no_splines = bpy.data.objects.new("No Splines", bpy.data.curves.new("c", 'CURVE'))
    for ob, pattern in [(mesh, "'A Mesh': not a curve"), (empty, "'An Empty': not a curve"),
                        (no_splines, "'No Splines': has no splines")]:
        with pytest.raises(conv.ConversionError, match=pattern):
            conv.splines_from_object(ob)
    found, warnings = conv.collect_splines([mesh, empty, no_splines])
    assert found == [] and len(warnings) == 3
    assert issubclass(conv.ConversionError, ValueError)


# ------------------------------------------------------------------- writers
def _random_knots(rng, order, clamped=True):
    """Non-uniform knots with random interior multiplicities 1..p (or unclamped ends)."""
    p = order - 1
    pieces = int(rng.integers(1, 5))
    brk = np.cumsum(np.r_[rng.uniform(-2, 2), rng.uniform(0.1, 2.0, pieces)])
    interior = np.repeat(brk[1:-1], rng.integers(1, p + 1, pieces - 1))
    if clamped:
        return np.r_[[brk[0]] * order, interior, [brk[-1]] * order]
    head = brk[0] - np.sort(rng.uniform(0.1, 1.0, order))[::-1]
    tail = brk[-1] + np.sort(rng.uniform(0.1, 1.0, order))
    return np.r_[head[1:], brk[0], interior, brk[-1], tail[:-1]]


def _make_spline(rng, nvar, dim=3, orders=(2, 7), rational=None):
    from freeform.core import Spline
    knots, sizes = [], []
    for _ in range(nvar):
        order = int(rng.integers(*orders))
        if rng.random() < 0.2:  # uniform simple knots: written directly
            count = int(rng.integers(0, 4))
            kv = np.r_[[0.0] * order, np.arange(1.0, count + 1) * 0.5,
                       [0.5 * (count + 1)] * order]
        else:
            kv = _random_knots(rng, order, clamped=rng.random() < 0.8)
        knots.append(kv)
        sizes.append(len(kv) - order)
    rational = rng.random() < 0.6 if rational is None else rational
    pts = rng.normal(0, 1, tuple(sizes) + (dim,)) * 10.0 ** rng.uniform(-1, 1)
    if rational:
        w = rng.uniform(0.3, 3.0, tuple(sizes) + (1,))
        return Spline(knots, np.concatenate([pts * w, w], axis=-1), rational=True)
    return Spline(knots, pts)


def _extent(spline):
    pts = spline.cartesian_coefs().reshape(-1, spline.dim)
    return float(np.max(pts.max(axis=0) - pts.min(axis=0)))


def _pad3(values):
    return np.concatenate([values, np.zeros(values.shape[:-1] + (3 - values.shape[-1],))], -1)


@pytest.mark.parametrize("batch", range(3))
def test_surface_writer_round_trip(conv, empty_blender, batch):
    """Arbitrary knots with multiplicities, rational or not: Blender's tessellation of the
    written object matches the source spline at the mapped parameters, and reading it
    back gives the same geometry (nurbs.md "Writing arbitrary NURBS back")."""
    worst = [0.0, 0.0]
    for case in range(batch * 15, (batch + 1) * 15):
        rng = np.random.default_rng(9000 + case)
        spline = _make_spline(rng, 2, dim=int(rng.integers(1, 4)) if case % 5 == 0 else 3)
        resolution = tuple(int(r) for r in rng.integers(1, 4, 2))
        ob = conv.surface_object_from_spline(f"written {case}", spline, resolution=resolution)
        form = conv.blender_form(spline)
        verts, _, _ = nf.tessellate(ob)
        sp = ob.data.splines[0]
        n = (sp.point_count_u, sp.point_count_v)
        assert n == form.spline.shape and (sp.use_bezier_u, sp.use_bezier_v) == form.bezier
        samples = [nf.surface_samples(n[a], form.spline.orders[a], True, form.bezier[a], False,
                                      resolution[a]) for a in range(2)]
        mapped = [conv.source_parameter(b, t) for b, t in zip(form.breaks, samples)]
        expected = _pad3(spline.grid(*mapped))
        size = _extent(spline)
        dev = np.abs(expected.reshape(-1, 3) - verts).max() / size
        assert dev <= TOL, f"case {case}: Blender deviates {dev:.3g} from the source"
        (back,) = conv.splines_from_object(ob)
        grid = [np.linspace(lo, hi, 13) for lo, hi in back.domain]
        src = [conv.source_parameter(b, t) for b, t in zip(form.breaks, grid)]
        dev_back = np.abs(back.grid(*grid) - _pad3(spline.grid(*src))).max() / size
        assert dev_back <= TOL, f"case {case}: read back deviates {dev_back:.3g}"
        worst = [max(worst[0], dev), max(worst[1], dev_back)]
    print(f"surface writer {batch}: Blender {worst[0]:.3g}, read back {worst[1]:.3g}")


def test_surface_writer_direct_when_knots_are_blenders(conv, empty_blender):
    from freeform.core import Spline
    rng = np.random.default_rng(1)
    knots = [np.r_[[2.0] * 4, 2.5, 3.0, 3.5, [4.0] * 4], np.r_[[0.0] * 3, [1.0] * 3]]
    spline = Spline(knots, rng.normal(0, 1, (7, 3, 3)))
    form = conv.blender_form(spline)
    assert form.bezier == (False, False) and form.spline.shape == (7, 3)
    assert np.array_equal(form.spline.knots[0], [0, 0, 0, 0, 1, 2, 3, 4, 4, 4, 4])
    ob = conv.surface_object_from_spline("direct", spline)
    sp = ob.data.splines[0]
    assert (sp.point_count_u, sp.point_count_v, sp.order_u, sp.order_v) == (7, 3, 4, 3)
    assert sp.use_endpoint_u and not sp.use_bezier_u and not sp.use_cyclic_u


def test_surface_writer_several_splines(conv, empty_blender):
    from freeform.core import Spline
    rng = np.random.default_rng(2)
    big = Spline([np.r_[[0.0] * 4, np.arange(1.0, 17), [17.0] * 4],
                  np.r_[[0.0] * 4, np.arange(1.0, 97), [97.0] * 4]],
                 rng.normal(0, 1, (20, 100, 3)))
    ob = conv.surface_object_from_spline("big", big)
    assert [(s.point_count_u, s.point_count_v) for s in ob.data.splines] == [(20, 100)]
    patches = [_make_spline(rng, 2) for _ in range(32)]
    ob = conv.surface_object_from_spline("patches", patches)
    assert [(s.point_count_u, s.point_count_v) for s in ob.data.splines] == \
        [conv.blender_form(p).spline.shape for p in patches]
    back = conv.splines_from_object(ob)
    for original, read in zip(patches, back):
        form = conv.blender_form(original)
        grid = [np.linspace(lo, hi, 5) for lo, hi in read.domain]
        src = [conv.source_parameter(b, t) for b, t in zip(form.breaks, grid)]
        assert np.abs(read.grid(*grid) - original.grid(*src)).max() <= TOL * _extent(original)


def test_surface_writer_restores_selection_and_mode(conv, empty_blender):
    rng = np.random.default_rng(3)
    mesh_ob = bpy.data.objects.new("user mesh", bpy.data.meshes.new("user mesh"))
    other = bpy.data.objects.new("other", bpy.data.meshes.new("other"))
    for ob in (mesh_ob, other):
        bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = mesh_ob
    other.select_set(True)
    bpy.ops.object.mode_set(mode='EDIT')
    ob = conv.surface_object_from_spline("s", _make_spline(rng, 2))
    assert bpy.context.view_layer.objects.active == mesh_ob and mesh_ob.mode == 'EDIT'
    assert other.select_get() and not ob.select_get()
    bpy.ops.object.mode_set(mode='OBJECT')
    collection = bpy.data.collections.new("elsewhere")
    ob = conv.surface_object_from_spline("t", _make_spline(rng, 2), collection=collection)
    assert list(ob.users_collection) == [collection]


def test_writer_rejects_what_blender_cannot_hold(conv, empty_blender):
    from freeform.core import Spline
    rng = np.random.default_rng(4)
    jump = Spline([np.r_[[0.0] * 3, 1.0, 1.0, 1.0, [2.0] * 3], [0, 0, 1, 1.0]],
                  rng.normal(0, 1, (6, 2, 3)))
    with pytest.raises(ValueError, match="multiplicity"):
        conv.surface_object_from_spline("jump", jump)
    negative = Spline([[0, 0, 1, 1.0], [0, 0, 1, 1.0]],
                      np.concatenate([np.ones((2, 2, 3)), -np.ones((2, 2, 1))], -1), rational=True)
    with pytest.raises(ValueError, match="positive"):
        conv.surface_object_from_spline("negative", negative)
    with pytest.raises(ValueError, match="2 parameters"):
        conv.surface_object_from_spline("curve", Spline([[0, 0, 1, 1.0]], np.ones((2, 3))))
    with pytest.raises(ValueError, match="orders 2..64"):
        conv.curve_object_from_splines("steps", [Spline([[0, 1, 2.0]], np.ones((2, 3)))])
    with pytest.raises(ValueError, match="orders 2..64"):
        conv.curve_object_from_splines("high", [Spline([[0.0] * 65 + [1.0] * 65],
                                                       np.ones((65, 3)))])
    assert len(bpy.data.objects) == 0 and len(bpy.data.curves) == 0


@pytest.mark.parametrize("batch", range(2))
def test_curve_writer_round_trip(conv, empty_blender, batch):
    worst = 0.0
    for case in range(batch * 20, (batch + 1) * 20):
        rng = np.random.default_rng(9500 + case)
        splines = [_make_spline(rng, 1, dim=int(rng.integers(1, 4)), orders=(2, 10))
                   for _ in range(int(rng.integers(1, 4)))]
        res = int(rng.integers(1, 9))
        ob = conv.curve_object_from_splines(f"curve {case}", splines, resolution=res)
        verts, _, _ = nf.tessellate(ob)
        expected = []
        for spline in splines:
            form = conv.blender_form(spline)
            n, k = form.spline.shape[0], form.spline.orders[0]
            t = nf.curve_samples(n, k, True, form.bezier[0], False, res)
            expected.append(_pad3(spline(conv.source_parameter(form.breaks[0], t))))
        expected = np.concatenate(expected)
        size = max(_extent(s) for s in splines)
        assert expected.shape == verts.shape, f"case {case}"
        dev = np.abs(expected - verts).max() / size
        assert dev <= TOL, f"case {case}: deviation {dev:.3g}"
        for spline, back in zip(splines, conv.splines_from_object(ob)):
            form = conv.blender_form(spline)
            t = np.linspace(*back.domain[0], 17)
            got = back(t)
            want = _pad3(spline(conv.source_parameter(form.breaks[0], t)))
            assert np.abs(got - want).max() <= TOL * size, f"case {case}: read back"
        worst = max(worst, dev)
    print(f"curve writer {batch}: worst {worst:.3g}")


def test_polyline_writer(conv, empty_blender):
    rng = np.random.default_rng(5)
    lines = [rng.normal(0, 1, (5, 3)), rng.normal(0, 1, (3, 2))]
    ob = conv.polyline_curve_object("lines", lines, closed=[True, False])
    assert [s.type for s in ob.data.splines] == ['POLY', 'POLY']
    assert [s.use_cyclic_u for s in ob.data.splines] == [True, False]
    a, b = conv.splines_from_object(ob)
    assert np.allclose(a.coefs, np.r_[lines[0], lines[0][:1]], atol=1e-6)
    assert np.allclose(b.coefs, _pad3(lines[1]), atol=1e-6)
    verts, _, edges = nf.tessellate(ob)
    assert len(verts) == 8 and len(edges) == 5 + 2


@pytest.mark.parametrize("cyclic", [(False, False), (True, False), (False, True), (True, True)])
def test_mesh_writer_attributes_round_trip(conv, empty_blender, cyclic):
    rng = np.random.default_rng(6)
    nu, nv = 7, 5
    points = rng.normal(0, 1, (nu, nv, 3))
    attributes = {
        "curvature": rng.normal(0, 1, (nu, nv)),
        "region": rng.integers(-5, 5, (nu, nv)),
        "inside": rng.random((nu, nv)) < 0.5,
        "uv": rng.random((nu, nv, 2)),
        "normal": rng.normal(0, 1, (nu, nv, 3)),
        "Color": rng.random((nu, nv, 4)),
    }
    ob = conv.mesh_object_from_grid("grid", points, attributes, cyclic=cyclic)
    me = ob.data
    co = np.empty(nu * nv * 3, dtype=np.float32)
    me.vertices.foreach_get("co", co)
    assert np.allclose(co.reshape(nu, nv, 3), points, atol=1e-6)
    faces = sorted(tuple(p.vertices) for p in me.polygons)
    assert faces == sorted(map(tuple, conv.grid_faces(nu, nv, cyclic).tolist()))
    want_types = {"curvature": ('FLOAT', "value", np.float32), "region": ('INT', "value", np.int32),
                  "inside": ('BOOLEAN', "value", bool), "uv": ('FLOAT2', "vector", np.float32),
                  "normal": ('FLOAT_VECTOR', "vector", np.float32),
                  "Color": ('FLOAT_COLOR', "color", np.float32)}
    for name, (data_type, field, dtype) in want_types.items():
        attr = me.attributes[name]
        assert (attr.data_type, attr.domain) == (data_type, 'POINT')
        got = np.empty(attributes[name].size, dtype=dtype)
        attr.data.foreach_get(field, got)
        assert np.allclose(got.reshape(attributes[name].shape), attributes[name], atol=1e-6), name
    assert me.color_attributes.active_color.name == "Color"
    assert me.validate() is False  # nothing to fix
    with pytest.raises(ValueError, match="shape"):
        conv.mesh_object_from_grid("bad", points, {"x": np.zeros((nu, nv + 1))})
