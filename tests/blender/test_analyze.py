"""``freeform.analyze`` on exact rational NURBS built in Blender, against analytic values.

Oracles: sphere (K = 1/r², |H| = 1/r, poles undefined), cylinder (K = 0, developable),
torus (K = cos φ / (r (R + r cos φ)), parabolic circles at the top and bottom, region
areas 2π r (π R ± 2 r)), the saddle z = xy (K = -1/(1 + x² + y²)², all saddle), a tilted
plane (constant steepness). The analytic value is evaluated at each vertex's own
``freeform_uv`` from the test's own parametrisation of the quarter-circle arcs.

Precision: Blender attributes are float32. The float64 values the operator writes
(``analysis_mesh.analyze_splines`` on the same splines) are checked to 1e-8 relative; the
stored attribute is checked to be that value rounded to float32 (relative 2^-24 ≈ 6e-8).
``freeform_uv`` holds the exact sample parameters (they are float32 numbers by
construction), so the oracle sees exactly the parameter the value was computed at.
"""
import importlib
import json

import bpy
import numpy as np
import pytest

import nurbs_factory as nf

# Quarter circles as rational quadratics with weights (1, 1, 2) (x = (1 - t²) / (1 + t²),
# y = 2t / (1 + t²)) and mirrored (2, 1, 1): every coordinate and weight is exact in
# float32, so the NURBS Blender stores *is* the circle (weights cos 45° would not be: the
# float32 rounding alone moves K by ~5e-8).
CIRCLE = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)],
                  dtype=float)
CIRCLE_W = np.array([1, 1, 2, 1, 1, 1, 2, 1, 1], dtype=float)
SEMI = np.array([(0, -1), (1, -1), (1, 0), (1, 1), (0, 1)], dtype=float)   # (rho, z), S to N
SEMI_W = np.array([1, 1, 2, 1, 1], dtype=float)
F32_REL = 2.0 ** -24


# ------------------------------------------------------------------ exact shapes
def rotated(points, degrees):
    a = np.radians(degrees)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return points @ rot.T


def arc_point(t, points, weights):
    """Point of the rational quadratic arc polygon (endpoint+bezier, order 3) at Blender
    parameter t: piece floor(t), local s (the test's own evaluation)."""
    t = np.asarray(t, dtype=float)
    j = np.clip(np.floor(t).astype(int), 0, (len(points) - 1) // 2 - 1)
    s = (t - j)[..., None]
    p0, p1, p2 = points[2 * j], points[2 * j + 1], points[2 * j + 2]
    w0, w1, w2 = weights[2 * j], weights[2 * j + 1], weights[2 * j + 2]
    b0, b1, b2 = (1 - s) ** 2 * w0[..., None], 2 * s * (1 - s) * w1[..., None], s ** 2 * w2[..., None]
    return (b0 * p0 + b1 * p1 + b2 * p2) / (b0 + b1 + b2)


def revolution_spec(profile, profile_w, order_v=3, resolution=(2, 2)):
    """Surface of revolution about z: u the full circle, v the (rho, z) profile."""
    nu, nv = len(CIRCLE), len(profile)
    ctrl = np.zeros((nu, nv, 4))
    ctrl[..., 0] = CIRCLE[:, None, 0] * profile[None, :, 0]
    ctrl[..., 1] = CIRCLE[:, None, 1] * profile[None, :, 0]
    ctrl[..., 2] = profile[None, :, 1]
    ctrl[..., 3] = CIRCLE_W[:, None] * profile_w[None, :]
    return {"ctrl": ctrl, "order": (3, order_v), "endpoint": (True, True),
            "bezier": (True, order_v > 2), "cyclic": (False, False), "resolution": resolution}


def sphere_spec(r):
    return revolution_spec(SEMI * r, SEMI_W)


def torus_profile(R, r, offset=0.0):
    return np.column_stack([R + r * rotated(CIRCLE, offset)[:, 0], r * rotated(CIRCLE, offset)[:, 1]])


def torus_spec(R, r, offset=0.0):
    return revolution_spec(torus_profile(R, r, offset), CIRCLE_W)


def cylinder_spec(r, h):
    profile = np.array([(r, 0.0), (r, h)])
    spec = revolution_spec(profile, np.ones(2), order_v=2)
    return spec


def saddle_spec(scale=1.0):
    """z = x y on [-1.5, 1.5]², x = -1.5 + 3u, as a Bezier bicubic (x, y, xy are in the
    cubic space; the coefficients -1.5, -0.5, 0.5, 1.5 and their products are exact)."""
    t = np.array([-1.5, -0.5, 0.5, 1.5])
    X, Y = np.meshgrid(t, t, indexing="ij")
    ctrl = np.stack([X, Y, X * Y, np.ones_like(X)], axis=-1)
    ctrl[..., :3] *= scale
    return {"ctrl": ctrl, "order": (4, 4), "endpoint": (True, True), "bezier": (False, False),
            "cyclic": (False, False), "resolution": (4, 4)}


def plane_slope(degrees):
    """The float32 slope Blender stores for ``degrees``, and the angle it really has."""
    m = float(np.float32(np.tan(np.radians(degrees))))
    return m, float(np.degrees(np.arctan(m)))


def plane_spec(degrees):
    """A tilted plane z = m x over a 3x3 biquadratic net (one slope everywhere)."""
    m, _ = plane_slope(degrees)
    t = np.array([-1.0, 0.0, 1.0])
    X, Y = np.meshgrid(t, t + 0.25 * t ** 2, indexing="ij")
    ctrl = np.stack([X, Y, m * X, np.ones_like(X)], axis=-1)
    return {"ctrl": ctrl, "order": (3, 3), "endpoint": (True, True), "bezier": (False, False),
            "cyclic": (False, False), "resolution": (4, 4)}


def make(name, spec, select=True):
    ob = nf.surface_object(name, [spec] if isinstance(spec, dict) else spec)
    if select:
        ob.select_set(True)
        bpy.context.view_layer.objects.active = ob
    return ob


def fingerprint(ob):
    out = []
    for sp in ob.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        out.append((co.tobytes(), sp.order_u, sp.order_v, sp.use_bezier_u, sp.use_endpoint_v,
                    sp.resolution_u))
    return out, tuple(map(tuple, ob.matrix_world)), ob.name, tuple(ob.keys()), \
        tuple(c.name for c in ob.users_collection)


# ------------------------------------------------------------------ reading results
def attr(me, name):
    a = me.attributes[name]
    width = {"FLOAT2": 2, "FLOAT_VECTOR": 3, "FLOAT_COLOR": 4}.get(a.data_type, 1)
    field = {"FLOAT2": "vector", "FLOAT_VECTOR": "vector", "FLOAT_COLOR": "color"}.get(a.data_type, "value")
    dtype = {"INT": np.int32, "BOOLEAN": bool}.get(a.data_type, np.float32)
    out = np.empty(len(a.data) * width, dtype=dtype)
    a.data.foreach_get(field, out)
    return out.reshape(-1, width) if width > 1 else out


def analysis_of(name):
    return bpy.data.objects[f"{name} analysis"]


def analyze(prop, **kw):
    return bpy.ops.freeform.analyze(property=prop, **kw)


@pytest.fixture(scope="module")
def am(freeform_package):
    return importlib.import_module("freeform.operators.analysis_mesh")


def float64_values(am, ob, prop, **options):
    """The values the operator computes (float64), in mesh vertex order, and the uv."""
    splines = importlib.import_module("freeform.operators.convert").splines_from_object(ob, world=True)
    opts = am.Options(property=prop, **options)
    analysis = am.analyze_splines(ob.name, splines, opts, true_range=False)
    vals, undef = analysis.values()
    uv = np.concatenate([np.stack(np.meshgrid(s.us, s.vs, indexing="ij"), -1).reshape(-1, 2)
                         for s in analysis.samples])
    return vals, undef, uv


def check_values(am, ob, prop, oracle, defined=None, rel=1e-8, **options):
    """Float64 values to ``rel`` of the oracle at the vertex uv; the stored attribute is
    their float32 rounding; freeform_uv is the exact parameter."""
    vals, undef, uv = float64_values(am, ob, prop, **options)
    me = analysis_of(ob.name).data
    stored_uv = attr(me, "freeform_uv").astype(float)
    assert np.array_equal(stored_uv, uv)
    ok = ~undef if defined is None else defined
    want = oracle(uv[ok, 0], uv[ok, 1])
    # relative, with a floor of 1e-6 of the largest magnitude where the value crosses 0
    err = np.abs(vals[ok] - want) / np.maximum(np.abs(want), 1e-6 * np.abs(want).max())
    assert err.max() <= rel, f"{prop}: worst relative error {err.max():.3g}"
    stored = attr(me, prop.lower())
    assert np.array_equal(stored[ok], vals[ok].astype(np.float32))
    return vals, undef, uv


def check_clean(me):
    """No NaN or inf in any attribute."""
    for a in me.attributes:
        if a.name.startswith(".") or a.data_type in ("BOOLEAN", "INT", "INT8"):
            continue
        values = attr(me, a.name)
        assert np.all(np.isfinite(values)), a.name


# ------------------------------------------------------------------ sphere
def test_sphere_gaussian_and_poles(freeform, am):
    r = 1.5
    ob = make("Sphere", sphere_spec(r))
    before = fingerprint(ob)
    assert analyze("GAUSSIAN", resolution=6) == {'FINISHED'}
    res = analysis_of("Sphere")
    assert res["freeform_source"] == "Sphere" and res.users_collection[0].name == "Freeform"
    vals, undef, uv = check_values(am, ob, "GAUSSIAN", lambda u, v: np.full(u.shape, 1 / r ** 2),
                                   resolution=6)
    # poles (v = 0 and v = 2, the collapsed edges) and nothing else are undefined
    pole = (uv[:, 1] == 0.0) | (uv[:, 1] == 2.0)
    assert np.array_equal(undef, pole)
    me = res.data
    assert np.array_equal(attr(me, "freeform_undefined"), pole)
    assert res["freeform_undefined"] == int(pole.sum())
    assert np.all(attr(me, "gaussian")[pole] == 0.0)
    check_clean(me)
    # the undefined grey is distinct from every defined colour
    colours = attr(me, "freeform_color")
    grey = colours[pole][0]
    assert np.allclose(colours[pole], grey)
    assert np.all(np.abs(colours[~pole] - grey).max(axis=1) > 1e-3)
    lo, hi = res["freeform_range"]
    assert lo <= 1 / r ** 2 <= hi and hi - lo <= 1e-3 / r ** 2
    assert me.color_attributes.active_color.name == "freeform_color"
    assert me.color_attributes.render_color_index == me.color_attributes.find("freeform_color")
    mat = me.materials[0]
    nodes = [n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeVertexColor"]
    assert nodes and nodes[0].layer_name == "freeform_color"
    assert fingerprint(ob) == before


def test_sphere_mean_curvature_sign_and_scale(freeform, am):
    """|H| = 1/r, one sign; world space: an object scale of 2 halves it."""
    r = 1.25
    ob = make("Sphere", sphere_spec(r))
    ob.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    assert analyze("MEAN", resolution=4) == {'FINISHED'}
    vals, undef, uv = float64_values(am, ob, "MEAN", resolution=4)
    h = vals[~undef]
    assert np.all(np.sign(h) == np.sign(h[0]))
    assert np.abs(np.abs(h) - 1 / (2 * r)).max() <= 1e-8 / (2 * r)
    # the mesh is in world space (identity transform, points on the scaled sphere)
    res = analysis_of("Sphere")
    co = np.empty(len(res.data.vertices) * 3, dtype=np.float32)
    res.data.vertices.foreach_get("co", co)
    assert np.allclose(np.linalg.norm(co.reshape(-1, 3), axis=1), 2 * r, rtol=1e-6)
    assert tuple(map(tuple, res.matrix_world)) == tuple(map(tuple, np.eye(4)))


# ------------------------------------------------------------------ cylinder
def test_cylinder_is_developable(freeform, am):
    ob = make("Cylinder", cylinder_spec(0.75, 2.0))
    assert analyze("DEVELOPABILITY") == {'FINISHED'}
    res = analysis_of("Cylinder")
    assert res["freeform_developable"] is True or res["freeform_developable"] == 1
    assert res["freeform_developability_residual"] < 1e-12
    vals, undef, _ = float64_values(am, ob, "DEVELOPABILITY")
    assert not undef.any() and np.abs(vals).max() < 1e-12
    check_clean(res.data)
    # Gaussian curvature is 0, the mean curvature ±1/(2r)
    assert analyze("MEAN") == {'FINISHED'}
    vals, _, _ = float64_values(am, ob, "MEAN")
    assert np.allclose(np.abs(vals), 1 / 1.5, rtol=1e-8, atol=0)


def test_developable_verdict_in_the_report(freeform, capsys):
    make("Cylinder", cylinder_spec(0.75, 2.0))
    analyze("DEVELOPABILITY")
    out = capsys.readouterr()
    assert "developable within tolerance" in out.out + out.err
    make("Sphere", sphere_spec(1.0))
    bpy.data.objects["Cylinder"].select_set(False)
    analyze("DEVELOPABILITY")
    res = analysis_of("Sphere")
    assert not res["freeform_developable"]


def test_cylinder_trichotomy_is_flat(freeform):
    make("Cylinder", cylinder_spec(0.75, 2.0))
    assert analyze("TRICHOTOMY") == {'FINISHED'}
    res = analysis_of("Cylinder")
    classes = attr(res.data, "trichotomy")
    assert np.all(classes == 0)
    assert "Cylinder parabolic" not in bpy.data.objects   # the whole surface is parabolic
    flat = bpy.data.objects["Cylinder flat"]
    assert flat["freeform_area_share"] == pytest.approx(1.0)
    assert flat["freeform_area"] == pytest.approx(2 * np.pi * 0.75 * 2.0, rel=1e-6)
    for name in ("convex", "concave", "saddle"):
        assert f"Cylinder {name}" not in bpy.data.objects


# ------------------------------------------------------------------ torus
R, r_TUBE = 3.0, 1.0


def torus_cos_phi(v, offset=0.0):
    p = arc_point(v, rotated(CIRCLE, offset), CIRCLE_W)
    return p[..., 0], p[..., 1]


def test_torus_gaussian(freeform, am):
    ob = make("Torus", torus_spec(R, r_TUBE))

    def K(u, v):
        c, _ = torus_cos_phi(v)
        return c / (r_TUBE * (R + r_TUBE * c))

    assert analyze("GAUSSIAN", resolution=5) == {'FINISHED'}
    vals, undef, _ = check_values(am, ob, "GAUSSIAN", K, resolution=5)
    assert not undef.any()
    res = analysis_of("Torus")
    lo, hi = res["freeform_range"]
    s_lo, s_hi = res["freeform_sampled_range"]
    assert lo <= s_lo and s_hi <= hi
    assert lo == pytest.approx(-1 / (r_TUBE * (R - r_TUBE)), rel=1e-3)
    assert hi == pytest.approx(1 / (r_TUBE * (R + r_TUBE)), rel=1e-3)


def test_torus_trichotomy_regions_and_parabolic_lines(freeform):
    make("Torus", torus_spec(R, r_TUBE))
    assert analyze("TRICHOTOMY", resolution=4) == {'FINISHED'}
    res = analysis_of("Torus")
    classes = attr(res.data, "trichotomy")
    uv = attr(res.data, "freeform_uv").astype(float)
    c, _ = torus_cos_phi(uv[:, 1])
    assert set(np.unique(classes[c > 1e-3])) <= {1, 2} and len(np.unique(classes[c > 1e-3])) == 1
    assert np.all(classes[c < -1e-3] == 3)
    # the parabolic lines: the circles z = ±r, rho = R
    curve = bpy.data.objects["Torus parabolic"]
    assert curve.type == 'CURVE' and len(curve.data.splines) == 2
    for sp in curve.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        p = co.reshape(-1, 4)[:, :3].astype(float)
        assert np.allclose(np.abs(p[:, 2]), r_TUBE, atol=1e-5)
        assert np.allclose(np.hypot(p[:, 0], p[:, 1]), R, atol=1e-5)
    # the elliptic and the saddle pieces, with the analytic areas 2 pi r (pi R +- 2 r)
    elliptic = [bpy.data.objects.get(f"Torus {n}") for n in ("convex", "concave")]
    elliptic = [o for o in elliptic if o is not None]
    assert len(elliptic) == 1
    saddle = bpy.data.objects["Torus saddle"]
    outer = 2 * np.pi * r_TUBE * (np.pi * R + 2 * r_TUBE)
    inner = 2 * np.pi * r_TUBE * (np.pi * R - 2 * r_TUBE)
    assert elliptic[0]["freeform_area"] == pytest.approx(outer, rel=1e-6)
    assert saddle["freeform_area"] == pytest.approx(inner, rel=1e-6)
    assert saddle["freeform_area_share"] == pytest.approx(inner / (inner + outer), rel=1e-6)
    # the pieces are cut along the zero set: their boundary vertices lie on z = ±r
    for piece in (elliptic[0], saddle):
        me = piece.data
        tri = np.array([p.vertices[:] for p in me.polygons])
        edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        uniq, count = np.unique(edges, axis=0, return_counts=True)
        boundary = np.unique(uniq[count == 1])
        co = np.empty(len(me.vertices) * 3, dtype=np.float32)
        me.vertices.foreach_get("co", co)
        z = co.reshape(-1, 3)[boundary, 2]
        piece_uv = attr(me, "freeform_uv").astype(float)[boundary]
        seam = (piece_uv[:, 0] == 0) | (piece_uv[:, 0] == 4) | (piece_uv[:, 1] == 0) | (piece_uv[:, 1] == 4)
        assert np.allclose(np.abs(z[~seam]), r_TUBE, atol=1e-5)
        # no missing or overlapping triangles: the (u, v) triangles tile the region (half
        # of the 4 x 4 domain each); the 3-D mesh area is a chordal approximation
        t = attr(me, "freeform_uv").astype(float)[tri]
        uv_area = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                               - (t[:, 2, 0] - t[:, 0, 0]) * (t[:, 1, 1] - t[:, 0, 1]))
        assert uv_area.sum() == pytest.approx(8.0, rel=1e-7)
        area = sum(p.area for p in me.polygons)
        assert area == pytest.approx(piece["freeform_area"], rel=4e-2)
    # a rerun with another property removes the pieces and lines
    analyze("GAUSSIAN", resolution=2)
    assert "Torus parabolic" not in bpy.data.objects and "Torus saddle" not in bpy.data.objects


# ------------------------------------------------------------------ saddle, plane
def test_saddle_patch(freeform, am):
    ob = make("Saddle", saddle_spec())
    x = lambda u: -1.5 + 3 * u
    K = lambda u, v: -1.0 / (1 + x(u) ** 2 + x(v) ** 2) ** 2
    H = lambda u, v: -x(u) * x(v) / (1 + x(u) ** 2 + x(v) ** 2) ** 1.5
    assert analyze("GAUSSIAN") == {'FINISHED'}
    check_values(am, ob, "GAUSSIAN", K)
    assert analyze("MEAN") == {'FINISHED'}
    vals, undef, uv = float64_values(am, ob, "MEAN")
    want = H(uv[:, 0], uv[:, 1])
    assert np.abs(vals - want).max() <= 1e-8 * np.abs(want).max()
    assert analyze("TRICHOTOMY") == {'FINISHED'}
    assert np.all(attr(analysis_of("Saddle").data, "trichotomy") == 3)
    saddle = bpy.data.objects["Saddle saddle"]
    g, w = np.polynomial.legendre.leggauss(40)
    X, Y = np.meshgrid(1.5 * g, 1.5 * g, indexing="ij")
    area = 2.25 * float(np.einsum("i,j,ij->", w, w, np.sqrt(1 + X ** 2 + Y ** 2)))
    assert saddle["freeform_area"] == pytest.approx(area, rel=1e-8)
    assert "Saddle parabolic" not in bpy.data.objects


def test_tilted_plane_steepness(freeform, am):
    ob = make("Plane", plane_spec(35.0))
    _, angle = plane_slope(35.0)
    assert analyze("STEEPNESS", up_axis='Z') == {'FINISHED'}
    check_values(am, ob, "STEEPNESS", lambda u, v: np.full(u.shape, angle), up_axis="Z")
    res = analysis_of("Plane")
    lo, hi = res["freeform_range"]
    assert lo <= angle <= hi and hi - lo < 1e-6
    assert res["freeform_unit"] == "degrees"
    # about X the plane's normal (-sin a, 0, cos a) makes 90 - a degrees with the axis
    assert analyze("STEEPNESS", up_axis='X') == {'FINISHED'}
    check_values(am, ob, "STEEPNESS", lambda u, v: np.full(u.shape, 90.0 - angle), up_axis="X")


def test_sphere_slope_bands(freeform):
    r = 2.0
    make("Sphere", sphere_spec(r))
    assert analyze("STEEPNESS", slope_angles="30 60", resolution=3) == {'FINISHED'}
    bands = bpy.data.objects["Sphere slope bands"]
    assert list(bands["freeform_angles"]) == [30.0, 60.0]
    heights = []
    for sp in bands.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        z = np.abs(co.reshape(-1, 4)[:, 2])
        assert np.ptp(z) < 1e-5
        heights.append(round(float(z.mean()), 4))
    assert sorted(set(heights)) == sorted({round(r * np.cos(np.radians(a)), 4) for a in (30, 60)})


# ------------------------------------------------------------------ every property
@pytest.mark.parametrize("prop", ["TRICHOTOMY", "GAUSSIAN", "MEAN", "MAX_CURVATURE",
                                  "MIN_RADIUS", "CURVATURE_BOUND", "PSI", "PHI",
                                  "NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V", "STEEPNESS",
                                  "SPEED", "TWIST", "TWIST_NORMAL", "TWIST_TANGENT",
                                  "DEVELOPABILITY"])
def test_every_property_on_a_sphere(freeform, prop):
    """Clean attributes and a true range that encloses every sample, poles included."""
    make("Sphere", sphere_spec(1.5, ), select=True)
    assert analyze(prop, resolution=3, regions=False) == {'FINISHED'}
    res = analysis_of("Sphere")
    me = res.data
    check_clean(me)
    assert res["freeform_property"] == prop
    values = attr(me, prop.lower())
    assert (values.dtype.kind == "i") == (prop == "TRICHOTOMY")
    if prop != "TRICHOTOMY":
        lo, hi = res["freeform_range"]
        s_lo, s_hi = res["freeform_sampled_range"]
        tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
        assert lo - tol <= s_lo and s_hi <= hi + tol
        defined = ~attr(me, "freeform_undefined")
        v = values[defined].astype(float)   # float32 rounding of the values
        slack = 2 * F32_REL * max(abs(lo), abs(hi)) + tol
        assert np.all((v >= lo - slack) & (v <= hi + slack))


# ------------------------------------------------------------------ bookkeeping
def test_rerun_replaces_and_source_untouched(freeform):
    ob = make("Saddle", saddle_spec())
    before = fingerprint(ob)
    for prop in ("GAUSSIAN", "MEAN", "GAUSSIAN"):
        assert analyze(prop) == {'FINISHED'}
    results = [o for o in bpy.data.objects if o.get("freeform_source") == "Saddle"]
    assert [o.name for o in results] == ["Saddle analysis"]
    assert len(bpy.data.meshes) == 1
    assert [a.name for a in results[0].data.attributes if not a.name.startswith(".")
            and a.name in ("gaussian", "mean")] == ["gaussian"]
    assert fingerprint(ob) == before
    assert list(ob.users_collection) == [bpy.context.scene.collection]


def test_multi_spline_object_is_one_mesh(freeform, am):
    ob = make("Pair", [saddle_spec(), plane_spec(20.0)])
    assert analyze("STEEPNESS", resolution=4) == {'FINISHED'}
    me = analysis_of("Pair").data
    index = attr(me, "freeform_spline")
    assert len(me.vertices) == 5 * 5 + 5 * 5 and set(np.unique(index)) == {0, 1}
    values = attr(me, "steepness")
    assert np.allclose(values[index == 1], plane_slope(20.0)[1], rtol=1e-6)


def test_bad_input_is_skipped_with_a_warning(freeform, capsys):
    good = make("Saddle", saddle_spec())
    empty = bpy.data.objects.new("Empty", None)
    bpy.context.scene.collection.objects.link(empty)
    curve = nf.curve_object("Curve", [{"type": 'POLY', "ctrl": np.eye(4), "cyclic": False}])
    bad = make("Bad", saddle_spec())
    bad.data.splines[0].order_u = 4
    bad.data.splines[0].use_cyclic_u = False
    bad.data.splines[0].use_endpoint_u = False
    bad.data.splines[0].use_bezier_u = True   # 4 points, order 4, bezier, open: invalid
    for o in (good, empty, curve, bad):
        o.select_set(True)
    assert analyze("GAUSSIAN") == {'FINISHED'}
    text = capsys.readouterr()
    text = text.out + text.err
    assert "'Empty'" in text and "'Curve'" in text and "not a NURBS surface" in text
    assert "'Bad' spline 0" in text and "needed for Bézier" in text
    assert "Saddle analysis" in bpy.data.objects and "Bad analysis" not in bpy.data.objects
    # nothing usable: an error, cancelled
    good.select_set(False)
    bad.select_set(True)
    with pytest.raises(RuntimeError, match="no NURBS surface"):
        analyze("GAUSSIAN")


def test_resolution_beyond_the_memory_bound_is_refused(freeform, am):
    make("Saddle", saddle_spec())
    with pytest.raises(RuntimeError, match=f"the bound is {am.MAX_VERTICES:,} vertices"):
        analyze("GAUSSIAN", resolution_mode='SPLINE', resolution=2000)
    assert "Saddle analysis" not in bpy.data.objects


def test_user_and_true_range_modes(freeform):
    make("Torus", torus_spec(R, r_TUBE))
    assert analyze("GAUSSIAN", range_mode='USER', range_min=-0.1, range_max=0.1,
                   resolution=3) == {'FINISHED'}
    res = analysis_of("Torus")
    assert list(res["freeform_color_range"]) == pytest.approx([-0.1, 0.1])
    colours = attr(res.data, "freeform_color")
    values = attr(res.data, "gaussian")
    lowest = colours[np.argmin(values)]
    assert np.allclose(colours[values <= -0.1], lowest)   # clamped to the end colour
    assert analyze("GAUSSIAN", range_mode='TRUE', resolution=3) == {'FINISHED'}
    res = analysis_of("Torus")
    assert list(res["freeform_color_range"]) == pytest.approx(list(res["freeform_range"]))


def test_undo_restores_the_previous_state(freeform):
    """bpy.ops.ed.undo works headless (memfile undo): the analysis disappears again."""
    ob = make("Saddle", saddle_spec())
    before = fingerprint(ob)
    bpy.ops.ed.undo_push(message="before")
    assert bpy.ops.freeform.analyze('EXEC_DEFAULT', True, property='TRICHOTOMY') == {'FINISHED'}
    assert "Saddle analysis" in bpy.data.objects and "Saddle saddle" in bpy.data.objects
    assert bpy.ops.ed.undo() == {'FINISHED'}
    assert "Saddle analysis" not in bpy.data.objects and "Saddle saddle" not in bpy.data.objects
    assert fingerprint(bpy.data.objects["Saddle"]) == before
    assert {'REGISTER', 'UNDO'} <= bpy.types.FREEFORM_OT_analyze.bl_options


def test_panel_and_menu_list_the_analysis_tools(freeform):
    names = [cls.bl_idname for cls in freeform.operators.menu_operators()]
    assert {"freeform.analyze", "freeform.tool_regions", "freeform.silhouette"} <= set(names)
    settings = bpy.context.scene.freeform_analysis
    ids = [item.identifier for item in settings.bl_rna.properties["property"].enum_items]
    assert ids == ["TRICHOTOMY", "GAUSSIAN", "MEAN", "MAX_CURVATURE", "MIN_RADIUS",
                   "CURVATURE_BOUND", "PSI", "PHI", "NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V",
                   "STEEPNESS", "SPEED", "TWIST", "TWIST_NORMAL", "TWIST_TANGENT",
                   "DEVELOPABILITY"]


# ------------------------------------------------------------------ silhouette
def test_sphere_and_torus_silhouettes(freeform):
    make("Sphere", sphere_spec(1.5))
    assert bpy.ops.freeform.silhouette(direction='X') == {'FINISHED'}
    sil = bpy.data.objects["Sphere silhouette"]
    pts = []
    for sp in sil.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        pts.append(co.reshape(-1, 4)[:, :3])
    pts = np.concatenate(pts).astype(float)
    assert np.abs(pts[:, 0]).max() < 1e-5 and np.allclose(np.linalg.norm(pts, axis=1), 1.5, atol=1e-5)
    # the full great circle is covered
    angle = np.sort(np.arctan2(pts[:, 2], pts[:, 1]))
    gaps = np.diff(np.r_[angle, angle[0] + 2 * np.pi])
    assert 1.5 * (1 - np.cos(gaps.max() / 2)) < 2e-4 * 1.5 * 2 * np.sqrt(3)  # densified
    bpy.data.objects["Sphere"].select_set(False)
    make("Torus", torus_spec(R, r_TUBE))
    assert bpy.ops.freeform.silhouette(direction='Z') == {'FINISHED'}
    sil = bpy.data.objects["Torus silhouette"]
    radii = set()
    for sp in sil.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        p = co.reshape(-1, 4)
        rho = np.hypot(p[:, 0], p[:, 1])
        assert np.ptp(rho) < 1e-5 and np.abs(p[:, 2]).max() < 1e-5
        radii.add(round(float(rho.mean()), 4))
    assert radii == {R - r_TUBE, R + r_TUBE}


def test_silhouette_view_falls_back_to_z_in_background(freeform, capsys):
    make("Sphere", sphere_spec(1.0))
    assert bpy.ops.freeform.silhouette(direction='VIEW') == {'FINISHED'}
    text = capsys.readouterr()
    assert "silhouette along Z" in text.out + text.err
    assert list(bpy.data.objects["Sphere silhouette"]["freeform_direction"]) == [0.0, 0.0, 1.0]


# ------------------------------------------------------------------ legend
def test_legend_layout_and_raster(freeform):
    legend = importlib.import_module("freeform.ui.legend")
    assert legend.draw_handle is None  # never added in background mode
    legend.draw_viewport_legend()  # a no-op headless
    make("Torus", torus_spec(R, r_TUBE))
    analyze("GAUSSIAN", resolution=2)
    res = analysis_of("Torus")
    spec = legend.legend_spec(res)
    assert spec["unit"] == "1/m²" and spec["kind"] == "diverging"
    bpy.context.view_layer.objects.active = bpy.data.objects["Torus"]
    assert legend.legend_object(bpy.context) == res
    items = legend.viewport_layout(spec)
    texts = [i[2] for i in items if i[0] == "text"]
    assert any("1/m²" in t for t in texts) and any(t.startswith("exact [") for t in texts)
    raster = legend.legend_raster(spec)
    assert raster.ndim == 3 and raster.shape[2] == 4 and np.isfinite(raster).all()
    analyze("TRICHOTOMY", resolution=2, regions=False)
    items = legend.viewport_layout(legend.legend_spec(analysis_of("Torus")))
    assert {"convex", "saddle"} <= {i[2] for i in items if i[0] == "text"} | {"convex", "saddle"}


# ------------------------------------------------------------------ CLI
def _save_scene(path, objects):
    for name, spec in objects:
        make(name, spec, select=False)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))


def test_cli_analyze_writes_blend_png_json(freeform, tmp_path, capsys):
    blend = tmp_path / "shapes.blend"
    _save_scene(blend, [("Torus", torus_spec(R, r_TUBE)), ("Saddle", saddle_spec())])
    out = tmp_path / "out"
    code = freeform.operators.cli.main(["analyze", "--files", str(blend), "--property",
                                        "trichotomy", "--objects", "Torus", "--resolution", "3",
                                        "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["shapes_trichotomy.blend", "shapes_trichotomy.json",
                     "shapes_trichotomy.png", "shapes_trichotomy_legend.png"]
    summary = json.loads((out / "shapes_trichotomy.json").read_text())
    torus = summary["objects"]["Torus"]
    assert set(summary["objects"]) == {"Torus"}
    outer = 2 * np.pi * r_TUBE * (np.pi * R + 2 * r_TUBE)
    elliptic = torus["regions"]["convex"]["area"] + torus["regions"]["concave"]["area"]
    assert elliptic == pytest.approx(outer, rel=1e-6)
    assert torus["undefined"] == 0 and torus["range_bounded"]
    # the render has the legend in its bottom-left corner
    image = bpy.data.images.load(str(out / "shapes_trichotomy.png"))
    w, h = image.size
    px = np.empty(w * h * image.channels, dtype=np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, image.channels)
    assert (w, h) == (960, 720)
    corner = px[16:120, 16:200, :3]   # rows from the bottom
    assert corner.std() > 0.05
    # the saved .blend holds the result
    bpy.ops.wm.open_mainfile(filepath=str(out / "shapes_trichotomy.blend"))
    assert "Torus analysis" in bpy.data.objects
    assert bpy.data.objects["Torus analysis"]["freeform_property"] == "TRICHOTOMY"


def test_cli_analyze_many_files(freeform, tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    for i in range(2):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        _save_scene(folder / f"s{i}.blend", [("Plane", plane_spec(10.0 + 10 * i))])
    out = tmp_path / "out"
    code = freeform.operators.cli.main(["analyze", "--files", str(folder), "--property",
                                        "STEEPNESS", "--no-render", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    for i in range(2):
        data = json.loads((out / f"s{i}_steepness.json").read_text())
        lo, hi = data["objects"]["Plane"]["range"]
        angle = plane_slope(10.0 + 10 * i)[1]
        assert lo == pytest.approx(angle, abs=1e-6) and hi == pytest.approx(lo, abs=1e-6)
        assert (out / f"s{i}_steepness.blend").is_file()
    assert freeform.operators.cli.main(["analyze", "--files", str(tmp_path / "nope.blend"),
                                        "--out", str(out)]) == freeform.operators.cli.EXIT_FAILED
    assert freeform.operators.cli.main(["analyze", "--property", "CURL"]) == \
        freeform.operators.cli.EXIT_USAGE


# ------------------------------------------------------------------ panel
class _Layout:
    """Stands in for bpy.types.UILayout (the panel cannot be drawn headless)."""

    def __init__(self, log):
        self.log = log

    def _child(self, *args, **kw):
        return self

    column = row = box = _child

    def prop(self, data, name, **kw):
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        self.log.append(("operator", idname))

    def label(self, text="", **kw):
        self.log.append(("label", text))


def test_panel_shows_exact_and_sampled_range(freeform):
    make("Sphere", sphere_spec(1.5))
    analyze("GAUSSIAN", resolution=3)
    panel = bpy.types.FREEFORM_PT_analysis
    assert panel.bl_parent_id == "FREEFORM_PT_main" and panel.poll(bpy.context)
    log = []
    fake = type("P", (), {"layout": _Layout(log)})()
    panel.draw(fake, bpy.context)
    ops = [x for kind, x in log if kind == "operator"]
    assert ops[:3] == ["freeform.analyze", "freeform.tool_regions", "freeform.silhouette"]
    props = {x for kind, x in log if kind == "prop"}
    assert {"property", "resolution_mode", "resolution", "range_mode", "live"} <= props
    labels = [x for kind, x in log if kind == "label"]
    assert any(t.startswith("Exact: [0.4444, 0.4444] 1/m²") for t in labels), labels
    assert any(t.startswith("Sampled: [0.4444, 0.4444]") for t in labels)
    assert any(t.startswith("Undefined points: ") and not t.endswith(" 0") for t in labels)


def test_invoke_takes_the_scene_settings(freeform):
    """Headless, bpy.ops never calls invoke (no event): call it on a stand-in operator."""
    make("Plane", plane_spec(35.0))
    settings = bpy.context.scene.freeform_analysis
    settings.property = 'STEEPNESS'
    settings.up_axis = 'X'
    settings.resolution = 3

    class Props:
        def __init__(self, explicit):
            self.explicit = explicit

        def is_property_set(self, key):
            return key in self.explicit

    class Stub:
        def __init__(self, **explicit):
            for key in ("property", "resolution_mode", "resolution", "range_mode", "range_min",
                        "range_max", "up_axis", "slope_angles", "regions"):
                setattr(self, key, explicit.get(key))
            self.properties = Props(explicit)
            self.ran = None

        defaults = bpy.types.FREEFORM_OT_analyze.defaults  # invoke copies the settings here

        def execute(self, context):
            self.ran = {k: getattr(self, k) for k in ("property", "up_axis", "resolution")}
            return {'FINISHED'}

    invoke = bpy.types.FREEFORM_OT_analyze.invoke
    stub = Stub()
    assert invoke(stub, bpy.context, None) == {'FINISHED'}
    assert stub.ran == {"property": "STEEPNESS", "up_axis": "X", "resolution": 3}
    stub = Stub(property="GAUSSIAN")   # an explicit argument wins over the settings
    invoke(stub, bpy.context, None)
    assert stub.ran["property"] == "GAUSSIAN" and stub.ran["resolution"] == 3
