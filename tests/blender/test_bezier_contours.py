"""Contour results written "As Bézier" (operators/bezier_output.py) against analytic
contours: the parabolic line of z = x³ + y² (the curve x = 0, z = y²) and the fold lines
of the offset of the trough z = x² past its radius of curvature (two straight lines),
each Bézier curve's points within its reported bound of the polyline it replaces, and
within bound + chord of the exact contour, both ways (the chord: how far the polyline
written without the option lies from the exact contour). Also the Live refresh, the tool
region contours and the CLI flags ``--bezier --bezier-tolerance``."""
import importlib

import bpy
import numpy as np

from nurbs_factory import surface_object
from tests.helpers.blender_scene import bezier_samples, polyline_distance, select_only

FLOAT32 = 1e-6   # the handles are stored as float32
SAMPLES = 4001   # exact samples per contour: the parabola's chords sag below 1e-7


def _patch_spec(xs, ys, zs):
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    ctrl = np.stack([X, Y, zs, np.ones_like(X)], axis=-1)
    return {"ctrl": ctrl, "order": (len(xs), len(ys)), "endpoint": (True, True),
            "bezier": (False, False), "cyclic": (False, False), "resolution": (4, 4)}


def _cubic_spec():
    """z = x³ + y² on [-1, 1]² as a Bézier patch of orders (4, 3), exactly: the
    Bernstein coefficients of x³ on [-1, 1] are the blossom x1 x2 x3 at ±1, of y² 1, -1,
    1. K has the sign of z_xx z_yy = 12 x: the parabolic line is x = 0, z = y²."""
    cube = np.array([-1.0, 1.0, -1.0, 1.0])
    square = np.array([1.0, -1.0, 1.0])
    return _patch_spec(np.array([-1.0, -1 / 3, 1 / 3, 1.0]), np.array([-1.0, 0.0, 1.0]),
                       cube[:, None] + square[None, :])


def _trough_spec():
    """z = x² on [-1, 1] x [-1, 1] (orders (3, 2)): principal curvature 2 / (1 + 4x²)^1.5
    across, 0 along; the normal S_u x S_v = (−2x, 0, 1) points to the centres of
    curvature."""
    square = np.array([1.0, -1.0, 1.0])
    return _patch_spec(np.array([-1.0, 0.0, 1.0]), np.array([-1.0, 1.0]),
                       np.repeat(square[:, None], 2, axis=1))


def _points(ob):
    out = []
    for sp in ob.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        out.append(co.reshape(-1, 4)[:, :3].astype(float))
    return out


def _edges(polylines, count=50):
    """Dense points along every edge of the polylines."""
    v = np.linspace(0.0, 1.0, count)[:, None, None]
    return np.concatenate([(p[:-1] + v * (p[1:] - p[:-1])).reshape(-1, 3) for p in polylines])


def _distinct(points):
    """Points without the repeats at the joins of the pieces (``polyline_distance`` looks
    at the two segments of the nearest vertex, and one of them would be empty)."""
    return points[np.r_[True, np.any(np.diff(points, axis=0) != 0, axis=1)]]


def _check_against(ob, polylines, exact):
    """Bézier points within bound of the polylines (the proof) and within bound + chord of
    the exact contour samples ``exact`` (a list of dense polylines), both ways."""
    bound = ob["freeform_bezier_bound"]
    tol = ob["freeform_bezier_tolerance"]
    assert 0 < bound <= tol and ob["freeform_bezier_pieces"] >= len(polylines)
    assert all(sp.type == 'BEZIER' for sp in ob.data.splines)
    assert len(ob.data.splines) == len(polylines)
    coarse, dense = bezier_samples(ob, 50), _distinct(bezier_samples(ob, 500))
    poly = np.concatenate(polylines)
    near = lambda a, lines: np.min([polyline_distance(a, e) for e in lines], axis=0)
    assert near(coarse, polylines).max() <= bound + FLOAT32
    assert polyline_distance(poly, dense).max() <= bound + FLOAT32
    chord = max(near(_edges(polylines), exact).max(),
                np.max([near(e[::40], polylines).max() for e in exact]))
    assert near(coarse, exact).max() <= bound + chord + FLOAT32
    for e in exact:
        assert polyline_distance(e[::40], dense).max() <= bound + chord + FLOAT32
    return bound, chord


def _parabolic_line():
    s = np.linspace(-1.0, 1.0, SAMPLES)
    return [np.stack([np.zeros_like(s), s, s * s], axis=1)]


def test_parabolic_line_as_bezier_within_bound_and_chord(freeform):
    ob = surface_object("Cubic", [_cubic_spec()])
    select_only(ob)
    assert bpy.ops.freeform.analyze(property='TRICHOTOMY') == {'FINISHED'}
    line = bpy.data.objects["Cubic parabolic"]
    assert all(sp.type == 'POLY' for sp in line.data.splines)       # option off
    polylines = _points(line)
    select_only(ob)
    # 1e-3, about the polyline's own chord error: a tolerance far below it spends cubics
    # on the polyline's kinks (1e-4: 310 cubics for these 33 points)
    assert bpy.ops.freeform.analyze(property='TRICHOTOMY', as_bezier=True,
                                    bezier_tolerance=1e-3) == {'FINISHED'}
    bound, chord = _check_against(bpy.data.objects["Cubic parabolic"], polylines,
                                  _parabolic_line())
    assert chord < 1e-2       # the oracle is meaningful: the contour follows x = 0, z = y²


def _fold_lines(d=0.8):
    """The fold lines of the trough's offset at distance d: where the curvature across is
    1/d, x0 = ±sqrt(((2d)^(2/3) − 1) / 4), the offset point (x0 − 2 d x0 / q, y,
    x0² + d / q), q = sqrt(1 + 4 x0²), for every y: two straight lines."""
    x0 = np.sqrt(((2.0 * d) ** (2.0 / 3.0) - 1.0) / 4.0)
    q = np.sqrt(1.0 + 4.0 * x0 * x0)
    y = np.linspace(-1.0, 1.0, SAMPLES)
    lines = []
    for x in (-x0, x0):
        lines.append(np.stack([np.full_like(y, x - 2.0 * d * x / q), y,
                               np.full_like(y, x0 * x0 + d / q)], axis=1))
    return lines


def test_offset_folds_as_bezier_within_bound_and_chord(freeform):
    ob = surface_object("Trough", [_trough_spec()])
    select_only(ob)
    assert bpy.ops.freeform.offset(distance=0.8, tolerance=1e-4) == {'FINISHED'}
    folds = bpy.data.objects["Trough offset folds"]
    assert all(sp.type == 'POLY' for sp in folds.data.splines)      # option off
    polylines = _points(folds)
    assert len(polylines) == 2
    select_only(ob)
    assert bpy.ops.freeform.offset(distance=0.8, tolerance=1e-4, as_bezier=True,
                                   bezier_tolerance=1e-4) == {'FINISHED'}
    result = bpy.data.objects["Trough offset folds"]
    bound, chord = _check_against(result, polylines, _fold_lines())
    assert chord < 1e-2
    # the offset surface itself is not a curve result: left as it was
    assert bpy.data.objects["Trough offset"].type == 'SURFACE'


def test_live_refresh_rewrites_parabolic_lines_as_bezier(freeform):
    live = importlib.import_module("freeform.operators.live")
    live.forget()
    ob = surface_object("Cubic", [_cubic_spec()])
    select_only(ob)
    assert bpy.ops.freeform.analyze(property='TRICHOTOMY', as_bezier=True,
                                    bezier_tolerance=1e-3) == {'FINISHED'}
    scene = bpy.context.scene
    scene.freeform_analysis.live = True
    bpy.context.view_layer.update()
    ob.location.x += 0.5          # a rigid move: the idle refresh redraws the line
    bpy.context.view_layer.update()
    assert "Cubic" in live.flush(scene)
    bpy.context.view_layer.update()   # the old curve results were removed
    line = bpy.data.objects["Cubic parabolic"]
    exact = [e + np.array([0.5, 0.0, 0.0]) for e in _parabolic_line()]
    assert all(sp.type == 'BEZIER' for sp in line.data.splines)
    bound = line["freeform_bezier_bound"]
    assert 0 < bound <= 1e-3
    assert np.abs(bezier_samples(line, 100)[:, 0] - 0.5).max() < 1e-2
    assert polyline_distance(bezier_samples(line, 100), exact[0]).max() < 1e-2
    # analysed again without the option: the refresh writes polylines
    select_only(ob)
    assert bpy.ops.freeform.analyze(property='TRICHOTOMY') == {'FINISHED'}
    ob.location.x -= 0.5
    bpy.context.view_layer.update()
    live.flush(scene)
    bpy.context.view_layer.update()
    assert all(sp.type == 'POLY' for sp in bpy.data.objects["Cubic parabolic"].data.splines)
    scene.freeform_analysis.live = False
    live.forget()


def test_tool_region_contours_as_bezier(freeform):
    ob = surface_object("Trough", [_trough_spec()])
    select_only(ob)
    # ξ = κ² across = 4 / (1 + 4x²)³: the level 1/r² = 1 at x = ±sqrt((4^(1/3) − 1) / 4)
    assert bpy.ops.freeform.tool_regions(radii="1") == {'FINISHED'}
    contours = bpy.data.objects["Trough tool contours"]
    polylines = _points(contours)
    select_only(ob)
    assert bpy.ops.freeform.tool_regions(radii="1", as_bezier=True,
                                         bezier_tolerance=1e-4) == {'FINISHED'}
    x0 = np.sqrt((4.0 ** (1.0 / 3.0) - 1.0) / 4.0)
    y = np.linspace(-1.0, 1.0, SAMPLES)
    exact = [np.stack([np.full_like(y, x), y, np.full_like(y, x * x)], axis=1)
             for x in (-x0, x0)]
    result = bpy.data.objects["Trough tool contours"]
    _check_against(result, polylines, exact)


def test_cli_bezier_flags(freeform, capsys, tmp_path):
    cli = freeform.operators.cli
    surface_object("Trough", [_trough_spec()])
    code = cli.main(["offset", "--distance", "0.8", "--tolerance", "1e-4", "--objects",
                     "Trough", "--bezier", "--bezier-tolerance", "1e-4"])
    assert code == cli.EXIT_OK
    out = capsys.readouterr().out
    folds = bpy.data.objects["Trough offset folds"]
    assert all(sp.type == 'BEZIER' for sp in folds.data.splines)
    line = next(t for t in out.splitlines() if "as Bézier:" in t)
    assert f"{folds['freeform_bezier_pieces']} cubics" in line
    assert f"bound {folds['freeform_bezier_bound']:.3g}" in line
    assert cli.main(["offset", "--distance", "0.8", "--objects", "Trough", "--bezier",
                     "--bezier-tolerance", "0"]) == cli.EXIT_FAILED
    assert "--bezier-tolerance" in capsys.readouterr().err
    assert cli.main(["offset", "--distance", "0.8", "--objects", "Trough",
                     "--bezier-tolerance", "1e-3"]) == cli.EXIT_FAILED
    assert "--bezier-tolerance needs --bezier" in capsys.readouterr().err
    surface_object("Cubic", [_cubic_spec()])
    code = cli.main(["analyze", "--property", "TRICHOTOMY", "--objects", "Cubic", "--out",
                     str(tmp_path), "--no-render",
                     "--no-blend", "--bezier", "--bezier-tolerance", "1e-3"])
    assert code == cli.EXIT_OK
    assert "as Bézier:" in capsys.readouterr().out
    line = bpy.data.objects["Cubic parabolic"]
    assert all(sp.type == 'BEZIER' for sp in line.data.splines)
    assert 0 < line["freeform_bezier_bound"] <= 1e-3


def test_tool_regions_invoke_reads_the_scene_settings(freeform):
    """``invoke`` (the panel's button) takes the radii from the scene settings; it used to
    shadow the ``settings`` module and raise UnboundLocalError. Background Blender has no
    window to invoke from, so ``invoke`` runs on a stand-in for the operator."""
    from types import SimpleNamespace

    tool_regions = importlib.import_module("freeform.operators.tool_regions")
    settings = bpy.context.scene.freeform_analysis
    settings.tool_radii = "1 0.5"
    settings.resolution = 7
    stand_in = SimpleNamespace(radii="", resolution_mode='SPAN', resolution=12,
                               properties=SimpleNamespace(is_property_set=lambda name: False),
                               execute=lambda context: {'FINISHED'})
    cls = tool_regions.FREEFORM_OT_tool_regions
    stand_in.defaults = lambda context: cls.defaults(stand_in, context)
    assert cls.invoke(stand_in, bpy.context, None) == {'FINISHED'}  # background: at once
    assert stand_in.radii == "1 0.5" and stand_in.resolution == 7
