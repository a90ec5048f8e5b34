"""``freeform.to_bezier`` on real Blender objects: a Bézier curve whose evaluated points
lie within the reported bound of the source NURBS curve (and back), the bound ≤ the
tolerance, corners kept, sources untouched, the CLI subcommand."""
import numpy as np

import bpy

from nurbs_factory import curve_object
from tests.helpers.blender_scene import bezier_samples, polyline_distance, select_only


def _circle_spec():
    """A rational quadratic circle of radius 2 (the 9-point NURBS circle)."""
    r = np.sqrt(0.5)
    pts = 2.0 * np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1],
                          [1, -1], [1, 0]], float)
    w = np.array([1, r, 1, r, 1, r, 1, r, 1])
    ctrl = np.stack([pts[:, 0], pts[:, 1], np.zeros(9), w], axis=-1)
    # Blender's point "co" holds Cartesian xyz and the weight
    return {"type": "NURBS", "ctrl": ctrl, "order": 3, "endpoint": True, "bezier": True,
            "cyclic": False, "resolution": 16}


def _wave_spec():
    t = np.linspace(0, 1, 10)
    ctrl = np.stack([t, 0.2 * np.sin(6 * t), 0.1 * t * t, np.ones_like(t)], axis=-1)
    return {"type": "NURBS", "ctrl": ctrl, "order": 6, "endpoint": True, "bezier": False,
            "cyclic": False, "resolution": 16}


def _result(source_name):
    return [ob for ob in bpy.data.objects
            if ob.get("freeform_source") == source_name and ob.get("freeform_kind") == "bezier"]



def _source_samples(ob, count=20000):
    from freeform.operators import convert

    (spline,) = convert.splines_from_object(ob, world=True)
    lo, hi = spline.domain[0]
    pts = spline(np.linspace(lo, hi, count))
    return np.concatenate([pts, np.zeros((len(pts), 3 - pts.shape[1]))], 1) \
        if pts.shape[1] < 3 else pts



def test_circle_becomes_a_bezier_circle_within_the_bound(freeform):
    src = curve_object("Ring", [_circle_spec()])
    before = [tuple(p.co) for p in src.data.splines[0].points]
    select_only(src)
    tol = 1e-4
    assert bpy.ops.freeform.to_bezier(tolerance=tol) == {'FINISHED'}
    (result,) = _result("Ring")
    assert result.name == "Ring bezier"
    assert result.users_collection[0].name == "Freeform"
    bound = result["freeform_bound"]
    assert 0 < bound <= tol
    assert result["freeform_pieces"] >= 5
    pts = bezier_samples(result, 400)
    radial = np.abs(np.linalg.norm(pts[:, :2], axis=1) - 2.0)
    assert radial.max() <= bound + 1e-6   # float32 storage of the handles
    assert [tuple(p.co) for p in src.data.splines[0].points] == before
    types = {p.handle_left_type for p in result.data.splines[0].bezier_points[1:-1]}
    assert types == {'ALIGNED'}


def test_wave_within_bound_both_ways_and_rerun_replaces(freeform):
    src = curve_object("Wave", [_wave_spec()])
    select_only(src)
    for tol in (1e-3, 1e-4):
        assert bpy.ops.freeform.to_bezier(tolerance=tol) == {'FINISHED'}
    (result,) = _result("Wave")
    bound = result["freeform_bound"]
    assert bound <= 1e-4
    cubic_pts, source_pts = bezier_samples(result, 200), _source_samples(src)
    assert polyline_distance(cubic_pts, source_pts).max() <= bound + 1e-6   # float32 storage
    assert polyline_distance(source_pts[::10], bezier_samples(result, 2000)).max() <= bound + 1e-6


def test_bad_tolerance_is_refused(freeform):
    src = curve_object("Line", [_wave_spec()])
    select_only(src)
    from freeform.operators import to_bezier
    try:
        to_bezier.convert_objects(bpy.context, [src], 0.0)
    except to_bezier.BezierFailure as error:
        assert "tol" in str(error)
    else:
        raise AssertionError("tolerance 0 accepted")
    assert not _result("Line")


def test_cli_to_bezier_writes_blend(freeform, tmp_path):
    from freeform.operators import cli

    curve_object("Wave", [_wave_spec()])
    out = tmp_path / "bezier.blend"
    code = cli.main(["to-bezier", "--tolerance", "1e-3", "--objects", "Wave", "--out", str(out)])
    assert code == 0 and out.exists()
    assert len(_result("Wave")) == 1
    assert cli.main(["to-bezier", "--objects", "Nope"]) == cli.EXIT_FAILED
    assert cli.main(["to-bezier", "--tolerance", "0"]) == cli.EXIT_FAILED
    folder = tmp_path / "many"
    code = cli.main(["to-bezier", "--tolerance", "1e-3", "--files", str(out), "--out", str(folder)])
    assert code == 0 and (folder / "bezier.blend").exists()
