"""Issue 14, case by case: degenerate geometry is a case (undefined, named, skipped with a
warning), the work budget refuses with a message instead of growing, bad numbers are
refused (never clamped), polls say what to select, mixed objects are handled per spline
and every failing CLI exit prints one ``freeform: error:`` line."""
import sys
import types

import bpy
import numpy as np
import pytest

import nurbs_factory as nf

from test_offset_operator import _wavy_spec


def _spec(ctrl, order=(4, 4), cyclic=(False, False), endpoint=(True, True)):
    return {"ctrl": ctrl, "order": order, "endpoint": endpoint, "bezier": (False, False),
            "cyclic": cyclic, "resolution": (2, 2)}


def _with_weight(xyz, w=1.0):
    return np.concatenate([xyz, np.full(xyz.shape[:-1] + (1,), w)], axis=-1)


def _equal(n=4):
    return _with_weight(np.ones((n, n, 3)))


def _collinear(nu=4, nv=4):
    s = (np.arange(nu, dtype=float)[:, None] + np.arange(nv)[None, :])[..., None]
    return _with_weight(s * np.array([1.0, 0.5, 0.25]))


def _duplicated_rows(n=4):
    u = np.linspace(0.0, 1.0, n)
    xyz = np.stack([u[:, None] + 0 * u[None, :], 0 * u[:, None] + 0 * u[None, :],
                    np.zeros((n, n))], axis=-1)
    return _with_weight(xyz)


DEGENERATE = {"equal": _equal(), "collinear": _collinear(), "duplicated rows": _duplicated_rows()}


def _select(*objects):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    for ob in objects:
        ob.select_set(True)
    bpy.context.view_layer.objects.active = objects[0]


def _surface(name, ctrl, **kw):
    ob = nf.surface_object(name, [_spec(ctrl, **kw)])
    _select(ob)
    return ob


def _results(source):
    return {ob.get("freeform_kind"): ob for ob in bpy.data.objects
            if ob.get("freeform_source") == source}


@pytest.fixture
def small_budget(freeform, monkeypatch):
    """Preferences with a 256 MiB work budget (the default is 1 GiB)."""
    prefs = types.SimpleNamespace(work_budget_mib=256, time_limit=0.0, samples_per_span=12)
    monkeypatch.setattr(freeform.ui.preferences, "get", lambda context=None: prefs)
    return prefs


# ------------------------------------------------------------------ degenerate geometry
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_degenerate_surface_through_every_property(freeform, capsys, case):
    from freeform.core.analysis import PROPERTIES

    _surface("Flat", DEGENERATE[case])
    for pid in PROPERTIES:
        assert bpy.ops.freeform.analyze(property=pid, range_mode='TRUE', resolution=2) \
            == {'FINISHED'}, pid
        ob = _results("Flat")["analysis"]
        text = capsys.readouterr().out
        n = len(ob.data.vertices)
        values = np.empty(n, dtype=np.float32 if PROPERTIES[pid].kind != "categorical"
                          else np.int32)
        ob.data.attributes[pid.lower()].data.foreach_get("value", values)
        assert np.all(np.isfinite(values)), pid
        if pid in ("SPEED", "TWIST"):  # no normal needed: defined everywhere
            assert ob["freeform_undefined"] == 0 and not ob["freeform_range_undefined"], pid
            assert np.all(np.isfinite(ob["freeform_range"])), pid
            continue
        assert ob["freeform_undefined"] == n, pid       # every vertex undefined (grey)
        assert ob["freeform_range_undefined"] and "freeform_range" not in ob, pid
        assert "Flat: range undefined (degenerate spline 0" in text, pid
        assert "Flat, spline 0: " in text and "undefined on all its points" in text, pid


@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_degenerate_surface_is_skipped_by_the_other_operators(freeform, capsys, case):
    _surface("Flat", DEGENERATE[case])
    good = nf.surface_object("Good", [_wavy_spec()])
    _select(bpy.data.objects["Flat"], good)
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-2) == {'FINISHED'}
    assert bpy.ops.freeform.tool_regions(radii="0.5") == {'FINISHED'}
    assert bpy.ops.freeform.silhouette(direction='Z') == {'FINISHED'}
    text = capsys.readouterr().out
    for what in ("offset direction", "no tool regions", "no silhouette"):
        assert f"Flat, spline 0: " in text and f"skipped (no " in text and what in text
    assert "offset" in _results("Good") and not _results("Flat")
    # only degenerate surfaces selected: the refusal names the reason
    _select(bpy.data.objects["Flat"])
    with pytest.raises(RuntimeError, match="Flat, spline 0: .*skipped"):
        bpy.ops.freeform.offset(distance=0.05, tolerance=1e-2)
    with pytest.raises(RuntimeError, match="every selected surface is degenerate"):
        bpy.ops.freeform.tool_regions(radii="0.5")


def test_collinear_6x2_tool_regions_do_not_hang(freeform):
    """Once ran past 90 s in core/solve/regions.py: now the degenerate spline is refused."""
    _surface("Line", _collinear(6, 2), order=(4, 2))
    with pytest.raises(RuntimeError, match="Line, spline 0: the surface normal .* vanishes "
                                           "identically"):
        bpy.ops.freeform.tool_regions(radii="0.1 0.01")


def test_silhouette_of_an_all_equal_weighted_cyclic_surface(freeform, capsys):
    """Once took 28 s: the surface has no normal, it is skipped with one warning."""
    ctrl = _equal(5)
    ctrl[..., 3] = np.linspace(0.5, 3.0, 25).reshape(5, 5)
    _surface("Point", ctrl, cyclic=(True, True), endpoint=(False, False))
    assert bpy.ops.freeform.silhouette(direction='Z') == {'FINISHED'}
    text = capsys.readouterr().out
    assert "Point, spline 0: all control points coincide; skipped (no normal" in text
    assert not _results("Point")


# ------------------------------------------------------------------ the work budget
def _five_point_cubic():
    ctrl = np.array([[0, 0, 0, 1], [1, 1.2, 0, 1], [2, -1.0, 0, 1], [3, 0.8, 0, 1],
                     [4, 0, 0, 1]], dtype=float)
    return nf.curve_object("Cubic", [{"type": "NURBS", "ctrl": ctrl, "order": 4,
                                      "endpoint": True, "bezier": False, "cyclic": False,
                                      "resolution": 12}])


def test_planar_cubic_at_the_smallest_tolerance_is_bounded(freeform, small_budget):
    """Planar 5-point cubic, offset 0.1, tolerance 1e-9, trimming: finishes within the
    tolerance or refuses with the budget's message, never grows past the budget."""
    import tracemalloc

    _select(_five_point_cubic())
    tracemalloc.start()
    try:
        outcome = bpy.ops.freeform.offset(distance=0.1, tolerance=1e-9, trim=True)
    except RuntimeError as error:
        assert "work budget" in str(error)
        outcome = None
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak < 3 * (small_budget.work_budget_mib << 20)  # a few steps at the cap at most
    if outcome is not None:
        assert outcome == {'FINISHED'}
        assert _results("Cubic")["offset"]["freeform_bound"] <= 1e-9


def test_offset_at_distance_1000_refuses_with_what_it_needs(freeform, small_budget):
    src = nf.surface_object("Wavy", [_wavy_spec()])
    _select(src)
    with pytest.raises(RuntimeError) as info:
        bpy.ops.freeform.offset(distance=1000.0, tolerance=1e-3)
    text = str(info.value)
    assert "Wavy, spline 0: offset at tolerance 0.001: " in text
    assert "above the work budget of 256 MiB" in text and "a tolerance of 0.1 needs about" in text
    assert "Preferences > Add-ons > Freeform > Work Budget" in text
    assert not _results("Wavy")                  # the scene is as it was
    assert sys.last_traceback is None if hasattr(sys, "last_traceback") else True


def test_scaled_surface_offset_perturb(freeform, small_budget):
    spec = _wavy_spec()
    spec["ctrl"][..., :3] *= 1000.0
    _select(nf.surface_object("Big", [spec]))
    assert bpy.ops.freeform.offset(distance=100.0, tolerance=1e-3, method='PERTURB') \
        == {'FINISHED'}
    assert _results("Big")["offset"]["freeform_bound"] <= 1e-3


def test_time_limit_stops_with_a_message(freeform, small_budget):
    small_budget.time_limit = 1e-6
    _select(nf.surface_object("Wavy", [_wavy_spec()]))
    with pytest.raises(RuntimeError, match="time limit"):
        bpy.ops.freeform.offset(distance=0.1, tolerance=1e-6)
    assert not _results("Wavy")


# ------------------------------------------------------------------ numbers and polls
def test_radii_nan_and_inf_are_refused(freeform):
    _surface("Wavy", _wavy_spec()["ctrl"])
    for radii in ("nan", "1 inf", "-inf"):
        with pytest.raises(RuntimeError, match="not a finite number"):
            bpy.ops.freeform.tool_regions(radii=radii)
    assert not _results("Wavy")


def test_tolerance_zero_and_nan_are_refused_not_clamped(freeform):
    _select(nf.surface_object("Wavy", [_wavy_spec()]))
    for tol in (0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(RuntimeError, match="tolerance must be a positive finite number"):
            bpy.ops.freeform.offset(distance=0.1, tolerance=tol)
    with pytest.raises(RuntimeError, match="distance must be a finite number"):
        bpy.ops.freeform.offset(distance=float("nan"))
    with pytest.raises(RuntimeError, match="resolution must be at least 1"):
        bpy.ops.freeform.analyze(resolution=0)
    with pytest.raises(RuntimeError, match="not a finite number"):
        bpy.ops.freeform.analyze(range_mode='USER', range_min=float("nan"))
    assert not _results("Wavy")


def test_polls_say_what_to_select(freeform):
    mesh = bpy.data.objects.new("Cube", bpy.data.meshes.new("Cube"))
    bpy.context.scene.collection.objects.link(mesh)
    _select(mesh)
    for op, what in ((bpy.ops.freeform.analyze, "Select a NURBS surface to analyse"),
                     (bpy.ops.freeform.tool_regions, "Select a NURBS surface to split"),
                     (bpy.ops.freeform.silhouette, "Select a NURBS surface to draw"),
                     (bpy.ops.freeform.offset, "Select a NURBS surface or a curve")):
        with pytest.raises(RuntimeError, match=what) as info:
            op()
        assert "context is incorrect" not in str(info.value)
    with pytest.raises(RuntimeError, match=r"selected: Cube \(mesh\)"):
        bpy.ops.freeform.analyze()


def test_surface_object_with_a_poly_spline_is_offset_per_spline(freeform, capsys):
    ob = nf.surface_object("Mixed", [_wavy_spec()])
    poly = ob.data.splines.new('POLY')
    poly.points.add(2)
    poly.points.foreach_set("co", np.array([[0, 0, 1, 1], [1, 0, 1, 1], [2, 0, 1, 1]],
                                           dtype=np.float32).ravel())
    _select(ob)
    assert bpy.ops.freeform.offset(distance=0.05, tolerance=1e-2) == {'FINISHED'}
    assert "Mixed: 1 spline(s) with one row (spline 1) skipped" in capsys.readouterr().out
    assert len(_results("Mixed")["offset"].data.splines) == 1


# ------------------------------------------------------------------ CLI
def test_cli_offset_on_an_empty_scene_says_why(freeform, capsys):
    cli = freeform.operators.cli
    assert cli.main(["offset", "--distance", "0.1"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["freeform: error: offset: no NURBS surface or curve to offset "
                   "(the scene has none)"]


def test_cli_every_failure_is_one_error_line(freeform, capsys):
    cli = freeform.operators.cli
    src = nf.surface_object("Flat", [_spec(_equal())])
    assert src.name == "Flat"
    for argv in (["offset", "--distance", "0.1"],                 # degenerate only
                 ["offset", "--distance", "0.1", "--tolerance", "0"],
                 ["offset", "--distance", "nan"],
                 ["offset", "--objects", "Nope", "--distance", "0.1"],
                 []):
        code = cli.main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert code != 0, argv
        assert len([e for e in err if e.startswith("freeform: error: ")]) == 1, (argv, err)
