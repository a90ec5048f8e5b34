"""The "As Bézier" output option (operators/bezier_output.py) on real results: a curve
offset and a silhouette rewritten in place as Bézier splines whose points lie within the
reported Bézier bound of the result they replace (the NURBS offset, the contour
polyline), the bound ≤ the Bézier tolerance; without the option the results stay as
they were."""
import numpy as np

import bpy

from nurbs_factory import curve_object, surface_object
from tests.helpers.blender_scene import bezier_samples, polyline_distance, select_only


def _planar_curve_spec():
    t = np.linspace(0, 1, 8)
    ctrl = np.stack([t, 0.15 * np.sin(5 * t), np.zeros_like(t), np.ones_like(t)], axis=-1)
    return {"type": "NURBS", "ctrl": ctrl, "order": 4, "endpoint": True, "bezier": False,
            "cyclic": False, "resolution": 16}


def _bump_spec():
    """z = 1 − x² − y² on [-1, 1]² as a biquadratic Bézier patch (exact)."""
    t = np.array([-1.0, 0.0, 1.0])
    sq = np.array([1.0, -1.0, 1.0])            # Bernstein coefficients of x² on [-1, 1]
    X, Y = np.meshgrid(t, t, indexing="ij")
    Z = 1.0 - sq[:, None] - sq[None, :]
    ctrl = np.stack([X, Y, Z, np.ones_like(X)], axis=-1)
    return {"ctrl": ctrl, "order": (3, 3), "endpoint": (True, True), "bezier": (False, False),
            "cyclic": (False, False), "resolution": (4, 4)}



def _exact_samples(ob, count=20000):
    from freeform.operators import convert

    pts = []
    for spline in convert.splines_from_object(ob, world=True):
        lo, hi = spline.domain[0]
        p = spline(np.linspace(lo, hi, count))
        pts.append(np.concatenate([p, np.zeros((len(p), 3 - p.shape[1]))], 1)
                   if p.shape[1] < 3 else p)
    return np.concatenate(pts)



def test_curve_offset_as_bezier_within_its_bound(freeform):
    src = curve_object("Wave", [_planar_curve_spec()])
    select_only(src)
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-5) == {'FINISHED'}
    exact = bpy.data.objects["Wave offset"]
    assert all(sp.type == 'NURBS' for sp in exact.data.splines)   # option off: unchanged
    exact_pts = _exact_samples(exact)
    select_only(src)
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-5, as_bezier=True,
                                   bezier_tolerance=1e-3) == {'FINISHED'}
    result = bpy.data.objects["Wave offset"]
    bound = result["freeform_bezier_bound"]
    # the offset is a cubic NURBS here: its Bézier pieces come back exactly
    assert 0 <= bound <= 1e-3 and result["freeform_bezier_pieces"] >= 1
    assert result["freeform_bound"] <= 1e-5
    # 1e-6: float32 storage of the handles
    assert polyline_distance(bezier_samples(result, 200), exact_pts).max() <= bound + 1e-6
    assert polyline_distance(exact_pts[::40], bezier_samples(result, 2000)).max() <= bound + 1e-6


def _poly_points(ob):
    (sp,) = ob.data.splines
    co = np.empty(len(sp.points) * 4, dtype=np.float32)
    sp.points.foreach_get("co", co)
    return co.reshape(-1, 4)[:, :3].astype(float)


def test_silhouette_as_bezier_follows_the_polyline(freeform):
    bump = surface_object("Bump", [_bump_spec()])
    select_only(bump)
    assert bpy.ops.freeform.silhouette(direction='X') == {'FINISHED'}
    poly = _poly_points(bpy.data.objects["Bump silhouette"])   # option off: a polyline
    assert np.abs(poly[:, 0]).max() < 1e-6                      # the parabola x = 0
    select_only(bump)
    assert bpy.ops.freeform.silhouette(direction='X', as_bezier=True,
                                       bezier_tolerance=1e-3) == {'FINISHED'}
    sil = bpy.data.objects["Bump silhouette"]
    bound = sil["freeform_bezier_bound"]
    assert 0 < bound <= 1e-3
    pts = bezier_samples(sil, 200)
    # within the bound of the polyline both ways (1e-6: float32 storage)
    assert polyline_distance(pts, poly).max() <= bound + 1e-6
    assert polyline_distance(poly, bezier_samples(sil, 2000)).max() <= bound + 1e-6
    assert np.abs(pts[:, 0]).max() <= bound + 1e-6
    assert np.ptp(pts[:, 1]) > 1.9                      # the whole parabola, end to end


def test_slope_bands_as_bezier(freeform):
    bump = surface_object("Bump", [_bump_spec()])
    select_only(bump)
    assert bpy.ops.freeform.analyze(property='STEEPNESS', slope_angles="45") == {'FINISHED'}
    poly = bpy.data.objects["Bump slope bands"]
    assert all(sp.type == 'POLY' for sp in poly.data.splines)     # option off: polylines
    before = np.concatenate([_poly_points_of(sp) for sp in poly.data.splines])
    select_only(bump)
    assert bpy.ops.freeform.analyze(property='STEEPNESS', slope_angles="45", as_bezier=True,
                                    bezier_tolerance=1e-3) == {'FINISHED'}
    bands = bpy.data.objects["Bump slope bands"]
    bound = bands["freeform_bezier_bound"]
    assert 0 < bound <= 1e-3
    pts = bezier_samples(bands, 200)
    # slope 45° on z = 1 − x² − y²: the circle x² + y² = 1/4 (inside the patch)
    radius = np.hypot(pts[:, 0], pts[:, 1])
    assert np.abs(radius - 0.5).max() <= bound + np.abs(np.hypot(before[:, 0], before[:, 1])
                                                        - 0.5).max() + 1e-6


def _poly_points_of(sp):
    co = np.empty(len(sp.points) * 4, dtype=np.float32)
    sp.points.foreach_get("co", co)
    return co.reshape(-1, 4)[:, :3].astype(float)
