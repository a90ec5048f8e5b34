"""Live analysis: the depsgraph handler re-analyses a source when its control points or
transform change, cheaply when nothing did, and goes away on unregister.

In background mode the depsgraph is evaluated by ``view_layer.update()`` (which runs the
handler as in the UI); the idle timer does not run there, so ``live.flush()`` stands in
for it.
"""
import importlib

import bpy
import numpy as np
import pytest

from test_analyze import attr, make, saddle_spec, torus_spec, R, r_TUBE


@pytest.fixture
def live(freeform):
    module = importlib.import_module("freeform.operators.live")
    module.forget()
    for key in module.stats:
        module.stats[key] = 0
    return module


@pytest.fixture(scope="module")
def am(freeform_package):
    return importlib.import_module("freeform.operators.analysis_mesh")


def fresh_values(am, ob, prop, **options):
    splines = importlib.import_module("freeform.operators.convert").splines_from_object(ob, world=True)
    analysis = am.analyze_splines(ob.name, splines, am.Options(property=prop, **options),
                                  true_range=False)
    return analysis.values()[0]


def vertices(me):
    co = np.empty(len(me.vertices) * 3, dtype=np.float32)
    me.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def setup(prop="GAUSSIAN", spec=None, live_on=True, **kw):
    ob = make("Surface", spec or saddle_spec())
    assert bpy.ops.freeform.analyze(property=prop, **kw) == {'FINISHED'}
    bpy.context.scene.freeform_analysis.live = live_on
    bpy.context.view_layer.update()
    return ob, bpy.data.objects["Surface analysis"]


def move_point(ob, index=5, dz=0.3):
    sp = ob.data.splines[0]
    co = list(sp.points[index].co)
    co[2] += dz
    sp.points[index].co = co
    bpy.context.view_layer.update()


def test_handler_lifecycle(freeform_package, empty_blender):
    live = importlib.import_module("freeform.operators.live")
    freeform_package.register()
    try:
        assert live.on_depsgraph_update in bpy.app.handlers.depsgraph_update_post
        assert live.on_load_post in bpy.app.handlers.load_post
    finally:
        freeform_package.unregister()
    assert live.on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post
    assert live.on_load_post not in bpy.app.handlers.load_post
    assert not hasattr(bpy.types.Scene, "freeform_analysis")


def test_geometry_edit_reanalyses(live, am):
    ob, res = setup("GAUSSIAN")
    before = attr(res.data, "gaussian").copy()
    move_point(ob)
    assert live.stats["rebuilt"] == 1
    after = attr(res.data, "gaussian")
    assert not np.allclose(before, after)
    want = fresh_values(am, ob, "GAUSSIAN")
    assert np.array_equal(after, want.astype(np.float32))
    # the exact range is refreshed once the source is still (the idle timer; here flush)
    assert res["freeform_range_stale"]
    assert live.flush() == ["Surface"]
    assert not res["freeform_range_stale"]
    lo, hi = res["freeform_range"]
    assert lo <= want.min() and want.max() <= hi
    # and the mesh follows the new surface
    splines = importlib.import_module("freeform.operators.convert").splines_from_object(ob, world=True)
    s = splines[0]
    uv = attr(res.data, "freeform_uv").astype(float)
    assert np.allclose(vertices(res.data), s(uv[:, 0], uv[:, 1]), atol=1e-6)


def test_nothing_changed_is_cheap(live):
    ob, res = setup("MEAN")
    other = bpy.data.objects.new("Other", None)
    bpy.context.scene.collection.objects.link(other)
    other.location.x = 3.0
    bpy.context.view_layer.update()      # an unrelated object moved
    ob.select_set(False)
    bpy.context.view_layer.update()
    assert live.stats["rebuilt"] == 0 and live.stats["moved"] == 0
    ob.data.splines[0].points[0].select = True   # touches the curve, not its shape
    bpy.context.view_layer.update()
    assert live.stats["rebuilt"] == 0 and live.stats["moved"] == 0


def test_translation_and_rotation_need_no_rebuild(live, am):
    ob, res = setup("GAUSSIAN")
    before = attr(res.data, "gaussian").copy()
    ob.location = (1.0, -2.0, 0.5)
    ob.rotation_euler = (0.3, 0.2, 1.1)
    bpy.context.view_layer.update()
    assert live.stats["moved"] == 1 and live.stats["rebuilt"] == 0
    assert np.array_equal(attr(res.data, "gaussian"), before)   # K is intrinsic
    want = fresh_values(am, ob, "GAUSSIAN")
    assert np.allclose(attr(res.data, "gaussian"), want, rtol=1e-6, atol=1e-7)
    splines = importlib.import_module("freeform.operators.convert").splines_from_object(ob, world=True)
    uv = attr(res.data, "freeform_uv").astype(float)
    assert np.allclose(vertices(res.data), splines[0](uv[:, 0], uv[:, 1]), atol=1e-5)


def test_steepness_follows_a_rotation(live, am):
    ob, res = setup("STEEPNESS")
    ob.rotation_euler = (0.6, 0.0, 0.4)
    bpy.context.view_layer.update()
    assert live.stats["moved"] == 1 and live.stats["rebuilt"] == 0
    want = fresh_values(am, ob, "STEEPNESS")
    assert np.allclose(attr(res.data, "steepness"), want, atol=1e-4)


def test_scale_rebuilds(live, am):
    ob, res = setup("GAUSSIAN")
    before = attr(res.data, "gaussian").astype(float)
    ob.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    assert live.stats["rebuilt"] == 1
    assert np.allclose(attr(res.data, "gaussian"), before / 4.0, rtol=1e-6)


def test_topology_change_makes_a_new_mesh(live):
    ob, res = setup("MEAN")
    n_before = len(res.data.vertices)
    ob.data.splines[0].order_u = 3       # two spans along u now: more samples
    bpy.context.view_layer.update()
    assert live.stats["rebuilt"] == 1
    assert len(res.data.vertices) > n_before
    values = attr(res.data, "mean")
    assert len(values) == len(res.data.vertices) and np.all(np.isfinite(values))


def test_live_off_does_nothing(live):
    ob, res = setup("GAUSSIAN", live_on=False)
    before = attr(res.data, "gaussian").copy()
    move_point(ob)
    assert live.stats["updates"] == 0
    assert np.array_equal(attr(res.data, "gaussian"), before)


def test_reentry_guard(live):
    ob, res = setup("GAUSSIAN")
    live.busy = True
    try:
        move_point(ob)
    finally:
        live.busy = False
    assert live.stats["updates"] == 0


def test_trichotomy_regions_refresh_when_still(live):
    ob = make("Torus", torus_spec(R, r_TUBE))
    assert bpy.ops.freeform.analyze(property='TRICHOTOMY', resolution=2) == {'FINISHED'}
    bpy.context.scene.freeform_analysis.live = True
    bpy.context.view_layer.update()
    saddle = bpy.data.objects["Torus saddle"]
    z_before = vertices(saddle.data)[:, 2].mean()
    ob.location.z = 2.0
    bpy.context.view_layer.update()
    assert live.stats["moved"] == 1
    assert live.flush() == ["Torus"]
    saddle = bpy.data.objects["Torus saddle"]
    assert vertices(saddle.data)[:, 2].mean() == pytest.approx(z_before + 2.0, abs=1e-5)
    assert not bpy.data.objects["Torus analysis"]["freeform_range_stale"]
