"""The "Freeform" result collection and one result per (source, kind)."""
import importlib

import bpy
import numpy as np
import pytest

import nurbs_factory as nf


@pytest.fixture(scope="module")
def conv(freeform_package):
    return importlib.import_module("freeform.operators.convert")


@pytest.fixture(scope="module")
def results(freeform_package):
    return importlib.import_module("freeform.operators.results")


def _source(name="Source"):
    rng = np.random.default_rng(1)
    return nf.surface_object(name, [nf.random_surface_spec(rng)])


def _fingerprint(ob):
    """Everything a result must never change on its source."""
    sp = ob.data.splines[0]
    co = np.empty(len(sp.points) * 4, dtype=np.float32)
    sp.points.foreach_get("co", co)
    flags = tuple(getattr(sp, a) for a in ("order_u", "order_v", "use_cyclic_u", "use_cyclic_v",
                                            "use_endpoint_u", "use_bezier_v", "resolution_u"))
    return (co.tobytes(), flags, tuple(map(tuple, ob.matrix_world)), ob.name, ob.data.name,
            tuple(c.name for c in ob.users_collection), tuple(ob.keys()))


def _grid(seed=0):
    return np.random.default_rng(seed).normal(0, 1, (4, 3, 3))


def test_result_collection_created_once(results, empty_blender):
    scene = bpy.context.scene
    coll = results.result_collection(scene)
    assert coll.name == "Freeform" and coll.name in scene.collection.children
    assert results.result_collection(scene) == coll
    assert len(bpy.data.collections) == 1


def test_result_collection_relinked_after_unlink(results, empty_blender):
    scene = bpy.context.scene
    coll = results.result_collection(scene)
    scene.collection.children.unlink(coll)
    assert results.result_collection(scene) == coll
    assert coll.name in scene.collection.children


def test_rerun_replaces_previous_result(conv, results, empty_blender):
    src = _source()
    before = _fingerprint(src)
    first = conv.mesh_object_from_grid("Source K", _grid(0), {"k": np.zeros((4, 3))},
                                       source=src, kind="curvature")
    first_mesh = first.data.name
    other_kind = conv.mesh_object_from_grid("Source H", _grid(1), source=src, kind="height")
    second = conv.mesh_object_from_grid("Source K", _grid(2), {"k": np.ones((4, 3))},
                                        source=src, kind="curvature")
    coll = bpy.data.collections["Freeform"]
    kinds = sorted((o["freeform_source"], o["freeform_kind"]) for o in coll.objects)
    assert kinds == [("Source", "curvature"), ("Source", "height")]
    assert second.name == "Source K" and second.data.name == "Source K"
    assert first_mesh not in bpy.data.meshes or bpy.data.meshes[first_mesh] == second.data
    assert len(bpy.data.meshes) == 2  # the replaced mesh data is gone
    assert other_kind.name in coll.objects
    assert _fingerprint(src) == before
    assert list(src.users_collection) == [bpy.context.scene.collection]


def test_results_of_other_sources_stay(conv, empty_blender):
    a = _source("A")
    _source("B")
    ra = conv.mesh_object_from_grid("A result", _grid(), source=a, kind="k")
    rb = conv.mesh_object_from_grid("B result", _grid(), source="B", kind="k")
    conv.mesh_object_from_grid("A result", _grid(3), source=a, kind="k")
    assert rb.name in bpy.data.objects and rb["freeform_source"] == "B"
    assert sum(o.get("freeform_source") == "A" for o in bpy.data.objects) == 1
    with pytest.raises(ReferenceError):
        ra.name


def test_every_writer_places_results(conv, empty_blender):
    src = _source()
    before = _fingerprint(src)
    rng = np.random.default_rng(4)
    from freeform.core import Spline
    surface = Spline([np.r_[[0.0] * 3, 0.4, [1.0] * 3], np.r_[[0.0] * 2, [1.0] * 2]],
                     rng.normal(0, 1, (4, 2, 3)))
    curve = Spline([np.r_[[0.0] * 4, 0.3, 0.3, [1.0] * 4]], rng.normal(0, 1, (6, 3)))
    made = [
        conv.surface_object_from_spline("offset", surface, source=src, kind="offset"),
        conv.curve_object_from_splines("contour", [curve], source=src, kind="contour"),
        conv.polyline_curve_object("outline", [rng.normal(0, 1, (4, 3))], source=src,
                                   kind="outline"),
        conv.mesh_object_from_grid("mesh", _grid(), source=src, kind="analysis"),
    ]
    again = conv.surface_object_from_spline("offset", surface, source=src, kind="offset")
    coll = bpy.data.collections["Freeform"]
    assert sorted(o.name for o in coll.objects) == ["contour", "mesh", "offset", "outline"]
    assert again.name == "offset" and coll.objects["offset"] == again
    with pytest.raises(ReferenceError):  # the first offset was removed
        made[0].name
    for ob in coll.objects:
        assert ob["freeform_source"] == "Source"
        assert list(ob.users_collection) == [coll]
    assert len(bpy.data.curves) == 4  # source + offset + contour + outline
    assert _fingerprint(src) == before


def test_replace_result_never_removes_the_source(results, empty_blender):
    src = _source()
    src["freeform_source"] = "Source"  # a user copied a result's properties onto it
    src["freeform_kind"] = "k"
    new = bpy.data.objects.new("res", bpy.data.meshes.new("res"))
    results.replace_result(bpy.context.scene, "Source", "k", new)
    assert "Source" in bpy.data.objects and new.name in bpy.data.collections["Freeform"].objects
