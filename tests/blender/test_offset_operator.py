"""``freeform.offset`` on real Blender objects: results exact in shape, the reported bound
holds against the source geometry, sources untouched, bad input refused cleanly."""
import numpy as np
import pytest

import bpy

from nurbs_factory import surface_object, curve_object, tessellate
from tests.helpers.blender_scene import control_points, select_only


def _wavy_spec(nu=6, nv=5, order=4, amplitude=0.08):
    x, y = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    z = amplitude * np.sin(3 * x) * np.cos(2 * y)
    ctrl = np.stack([x, y, z, np.ones_like(x)], axis=-1)
    return {"ctrl": ctrl, "order": (order, order), "endpoint": (True, True),
            "bezier": (False, False), "cyclic": (False, False), "resolution": (6, 6)}


def _planar_curve_spec():
    t = np.linspace(0, 1, 8)
    ctrl = np.stack([t, 0.15 * np.sin(5 * t), np.zeros_like(t), np.ones_like(t)], axis=-1)
    return {"type": "NURBS", "ctrl": ctrl, "order": 4, "endpoint": True, "bezier": False,
            "cyclic": False, "resolution": 16}


def _distance_to_samples(points, samples):
    """Unsigned distance of each point to a dense point sample of the source."""
    d2 = ((points[:, None, :] - samples[None, :, :]) ** 2).sum(axis=-1)
    return np.sqrt(d2.min(axis=1))


def _result(source_name, kind="offset"):
    return [ob for ob in bpy.data.objects
            if ob.get("freeform_source") == source_name and ob.get("freeform_kind") == kind]


def test_surface_offset_meets_reported_bound(freeform):
    from freeform.operators import convert

    src = surface_object("Wavy", [_wavy_spec()])
    before = control_points(src).copy()
    select_only(src)
    d, tol = 0.1, 1e-3
    assert bpy.ops.freeform.offset(distance=d, tolerance=tol) == {'FINISHED'}
    (result,) = _result("Wavy")
    assert result.name == "Wavy offset"
    assert result.name in bpy.data.collections["Freeform"].objects
    bound = result["freeform_bound"]
    assert 0 <= bound <= tol
    assert result["freeform_control_points"] >= 30
    np.testing.assert_array_equal(control_points(src), before)  # source untouched

    # every vertex Blender tessellates on the offset lies at d from the source surface
    (source_spline,) = convert.splines_from_object(src)
    us = np.linspace(*source_spline.domain[0], 260)
    vs = np.linspace(*source_spline.domain[1], 260)
    samples = source_spline.grid(us, vs).reshape(-1, 3)
    verts = tessellate(result)[0]
    dist = _distance_to_samples(verts[::7], samples)
    # the dense sample overestimates the distance by at most ~h^2/(8 d) ≈ 2e-5
    assert np.all(np.abs(dist - d) <= bound + 5e-5), np.abs(dist - d).max()

    # rerun replaces the previous result
    assert bpy.ops.freeform.offset(distance=d, tolerance=tol) == {'FINISHED'}
    assert len(_result("Wavy")) == 1


def test_variable_distance_ramp_along_u(freeform):
    from freeform.operators import convert

    src = surface_object("Ramp", [_wavy_spec(order=3)])
    select_only(src)
    assert bpy.ops.freeform.offset(distance=0.05, distance_end=0.15, ramp='U',
                                   tolerance=1e-3) == {'FINISHED'}
    (result,) = _result("Ramp")
    (source_spline,) = convert.splines_from_object(src)
    (off,) = convert.splines_from_object(result)
    (ulo, uhi), (vlo, vhi) = off.domain
    vs = np.linspace(vlo, vhi, 9)
    samples = source_spline.grid(np.linspace(*source_spline.domain[0], 300),
                                 np.linspace(*source_spline.domain[1], 300)).reshape(-1, 3)
    start = _distance_to_samples(off(np.full(9, ulo), vs), samples)
    end = _distance_to_samples(off(np.full(9, uhi), vs), samples)
    # at the u ends the offset is at the ramp's end distances (distance to the nearest
    # source point is at most the offset distance there)
    assert np.all(np.abs(start - 0.05) <= 2e-3) and np.all(end <= 0.15 + 2e-3)
    assert np.all(end >= 0.12)


def test_planar_curve_offset_is_written_as_curve(freeform):
    src = curve_object("Wave", [_planar_curve_spec()])
    select_only(src)
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-4, method='PERTURB') == {'FINISHED'}
    (result,) = _result("Wave")
    assert result.type == 'CURVE'
    assert result["freeform_bound"] <= 1e-4


def test_surface_fold_is_reported(freeform):
    # strong waves along x (radius ~0.5 at the crests), gentle along y (radius > 1): an
    # offset of 0.8 passes one principal radius but not the other there, so the offset
    # folds over itself in patches (ν < 0, eq. 3.9) bounded by the ν = 0 contours
    src = surface_object("Waves", [_wavy_spec(nu=10, nv=6, amplitude=0.25)])
    select_only(src)
    assert bpy.ops.freeform.offset(distance=0.8, tolerance=1e-2) == {'FINISHED'}
    folds = _result("Waves", "offset_folds")
    assert len(folds) == 1 and folds[0].type == 'CURVE'
    assert len(folds[0].data.splines) >= 1
    # rerun with a safe distance removes the fold report
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-3) == {'FINISHED'}
    assert _result("Waves", "offset_folds") == []


def test_non_planar_curve_is_refused_and_scene_unchanged(freeform):
    spec = _planar_curve_spec()
    spec["ctrl"][:, 2] = np.linspace(0, 0.3, 8) ** 2  # lift it out of any plane
    src = curve_object("Twisted", [spec])
    select_only(src)
    objects_before = set(bpy.data.objects.keys())
    with pytest.raises(RuntimeError, match="Twisted, spline 0"):
        bpy.ops.freeform.offset(distance=0.05, tolerance=1e-3)
    assert set(bpy.data.objects.keys()) == objects_before


def test_cli_offset_writes_blend(freeform, tmp_path):
    from freeform.operators import cli

    surface_object("Patch", [_wavy_spec()])
    out = tmp_path / "offset.blend"
    code = cli.main(["offset", "--distance", "0.05", "--tolerance", "1e-3",
                     "--objects", "Patch", "--out", str(out)])
    assert code == 0 and out.exists()
    assert len(_result("Patch")) == 1
    assert cli.main(["offset", "--distance", "0.05", "--objects", "Nope"]) == cli.EXIT_FAILED
    assert cli.main(["offset", "--distance", "0.05", "--tolerance", "0"]) == cli.EXIT_FAILED
