"""``freeform.toolpath``, ``freeform.export_gcode`` and the CLI ``toolpath`` on real Blender
objects: the written pass curves ride the offset (ball centre at r from the source), the
reported spacing is the proven one, the G-code file (re-read by the tests' own parser)
keeps the ball off the surface, stays in the box and rapids at the safe height, scene
units go through the unit scale, and bad input writes nothing."""
from pathlib import Path

import numpy as np
import pytest

import bpy

from nurbs_factory import surface_object
from tests.helpers.gcode_reader import read_gcode
from tests.helpers.surface_distance import surface_distance
from tests.helpers.blender_scene import control_points, select_only

RADIUS = 0.05


def _wavy_spec(nu=6, nv=5, amplitude=0.08):
    x, y = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    z = amplitude * np.sin(3 * x) * np.cos(2 * y)
    ctrl = np.stack([x, y, z, np.ones_like(x)], axis=-1)
    return {"ctrl": ctrl, "order": (4, 4), "endpoint": (True, True),
            "bezier": (False, False), "cyclic": (False, False), "resolution": (6, 6)}


def _results(source, kind):
    return [ob for ob in bpy.data.objects
            if ob.get("freeform_source") == source and ob.get("freeform_kind") == kind]


def _source_spline(ob):
    from freeform.operators import convert

    (spline,) = convert.splines_from_object(ob, world=True)
    return spline


def _check_program(path, spline, result, to_scene, chord=None):
    """Re-read a written program: feed moves keep the ball at ≥ r − (bound + chord) from
    the surface, rapids at or above the safe height, everything inside the stock box."""
    to_mm, moves = read_gcode(Path(path).read_text())
    pts = np.array([p for _, p in moves]) * to_mm / 1000.0 / to_scene
    modes = np.array([m for m, _ in moves])
    a, b = pts[:-1], pts[1:]
    feed = modes[1:] == 1
    t = np.linspace(0.0, 1.0, 5)[None, :, None]
    samples = (a[feed, None] + t * (b[feed, None] - a[feed, None])).reshape(-1, 3)
    dist = surface_distance(spline, samples + [0.0, 0.0, RADIUS])
    printing = 1e-4 / 1000.0 / to_scene * 2  # mm at 4 decimals (or inch at 5)
    chord = result["freeform_chord_tolerance"] if chord is None else chord
    allowed = RADIUS - (result["freeform_offset_bound"] + chord)
    assert dist.min() >= allowed - printing, (dist.min(), allowed)
    safe = result["freeform_safe_height"]
    assert np.all(b[modes[1:] == 0, 2] >= safe - printing)
    lo, hi = spline.coef_bounds()
    assert np.all(pts[:, :2] >= lo[:2] - RADIUS - printing)
    assert np.all(pts[:, :2] <= hi[:2] + RADIUS + printing)
    assert np.all(pts[:, 2] <= safe + printing) and np.all(pts[:, 2] >= lo[2] - RADIUS)
    return pts, modes


def test_operator_writes_passes_links_and_tool(freeform):
    from freeform.operators import convert

    src = surface_object("Wavy", [_wavy_spec()])
    before = control_points(src).copy()
    select_only(src)
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.08,
                                     chord_tolerance=1e-4) == {'FINISHED'}
    (passes,) = _results("Wavy", "toolpath")
    (links,) = _results("Wavy", "toolpath links")
    (tool,) = _results("Wavy", "toolpath tool")
    freeform_collection = bpy.data.collections["Freeform"]
    assert {passes.name, links.name, tool.name} <= set(freeform_collection.objects.keys())
    np.testing.assert_array_equal(control_points(src), before)  # source untouched
    assert passes["freeform_max_spacing"] <= 0.08
    assert 0 < passes["freeform_offset_bound"] <= 1e-3 * RADIUS
    assert passes["freeform_passes"] == len(passes.data.splines) >= 10
    # the manufacturing offset Ô: a gentle single surface is reachable everywhere
    assert passes["freeform_unreachable_share"] == 0.0
    assert 0 < passes["freeform_clearance_bound"] < 0.1 * RADIUS
    assert passes["freeform_cutting_length"] > 10 * 0.9  # >= 10 passes across a unit square
    assert links.data.splines and all(sp.type == 'POLY' for sp in links.data.splines)
    assert all(sp.type == 'NURBS' for sp in passes.data.splines)
    # order buckets: the first pass in bucket 0, the last in the last bucket
    indices = [sp.material_index for sp in passes.data.splines]
    assert indices == sorted(indices) and indices[0] == 0 and indices[-1] == 7
    # the exact tip curves: ball centre (tip + r up) at r from the source everywhere
    spline = _source_spline(src)
    curves = convert.splines_from_object(passes)
    tips = np.concatenate([c(np.linspace(*c.domain[0], 15)) for c in curves])
    dist = surface_distance(spline, tips + [0.0, 0.0, RADIUS])
    assert np.abs(dist - RADIUS).max() <= passes["freeform_offset_bound"] + 1e-6
    # rerun replaces; poly output has the same pass count
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.08, curves='POLY') \
        == {'FINISHED'}
    (again,) = _results("Wavy", "toolpath")
    assert len(again.data.splines) == passes_count(again)


def passes_count(ob):
    return int(ob["freeform_passes"])


def test_scallop_mode_reports_the_curvature_bound(freeform):
    src = surface_object("Scallop", [_wavy_spec()])
    select_only(src)
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, use_scallop=True,
                                     scallop=0.002) == {'FINISHED'}
    (passes,) = _results("Scallop", "toolpath")
    flat = 2 * np.sqrt(2 * RADIUS * 0.002 - 0.002 ** 2)
    assert passes["freeform_curvature_bound"] > 0
    assert passes["freeform_delta"] < flat  # convex parts need closer passes
    assert passes["freeform_max_spacing"] <= passes["freeform_delta"]
    # the simulated stock: a mesh coloured by the remaining scallop, with a legend
    from freeform.ui import legend

    (stock,) = _results("Scallop", "toolpath stock")
    assert stock.type == 'MESH' and "scallop" in stock.data.attributes
    tolerance = passes["freeform_chord_tolerance"] + stock["freeform_grid_tolerance"]
    assert 0.2 * 0.002 <= stock["freeform_max_scallop"] <= 0.002 + tolerance
    assert stock["freeform_gouge_share"] == 0.0
    spec = legend.legend_spec(stock)
    assert spec["lo"] == 0.0 and spec["hi"] == pytest.approx(0.002)
    values = np.zeros(len(stock.data.vertices))
    stock.data.attributes["scallop"].data.foreach_get("value", values)
    assert values.max() == pytest.approx(stock["freeform_max_scallop"], rel=1e-6)
    # without simulation a rerun drops the stock
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, use_scallop=True, scallop=0.002,
                                     simulate=False) == {'FINISHED'}
    assert not _results("Scallop", "toolpath stock")


def test_export_gcode_rereads_within_tolerance(freeform, tmp_path):
    src = surface_object("Export", [_wavy_spec()])
    select_only(src)
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.08) == {'FINISHED'}
    (passes,) = _results("Export", "toolpath")
    select_only(passes)
    target = tmp_path / "wavy.ngc"
    assert bpy.ops.freeform.export_gcode(filepath=str(target), dialect='GRBL', units='INCH',
                                         chord_tolerance=2e-4) == {'FINISHED'}
    text = target.read_text()
    assert "G20" in text and text.rstrip().endswith("M2")
    _check_program(target, _source_spline(src), passes, to_scene=1.0, chord=2e-4)


def test_cli_units_files_and_programs(freeform, tmp_path):
    from freeform.operators import cli

    src = surface_object("Part", [_wavy_spec()])
    bpy.context.scene.unit_settings.scale_length = 0.001  # 1 unit = 1 mm
    out = tmp_path / "part.ngc"
    code = cli.main(["toolpath", "--tool-radius", str(RADIUS), "--scallop", "0.002",
                     "--objects", "Part", "--dialect", "fanuc", "--out", str(out)])
    assert code == cli.EXIT_OK and out.exists()
    assert out.read_text().startswith("%\nO0001")
    # scene units are millimetres here: program coordinates equal scene coordinates
    spline = _source_spline(src)
    to_mm, moves = read_gcode(out.read_text())
    pts = np.array([p for _, p in moves])
    assert np.abs(pts[:, :2]).max() <= 1.0 + RADIUS + 1e-4
    assert not _results("Part", "toolpath")  # the CLI writes the scene only with --blend
    # --files: one program per .blend into a folder
    blend = tmp_path / "part.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    folder = tmp_path / "programs"
    folder.mkdir()
    saved = tmp_path / "with_toolpath.blend"
    code = cli.main(["toolpath", "--tool-radius", str(RADIUS), "--spacing", "0.08",
                     "--files", str(blend), "--out", str(folder), "--blend", str(saved)])
    assert code == cli.EXIT_OK
    program = folder / "part.ngc"
    assert program.exists() and saved.exists()
    (passes,) = _results("Part", "toolpath")
    _check_program(program, spline, passes, to_scene=0.001)


@pytest.mark.parametrize("options, message", [
    (dict(tool_radius=0.0, spacing=0.05), "tool radius"),
    (dict(tool_radius=RADIUS, spacing=0.0), "spacing"),
    (dict(tool_radius=RADIUS, spacing=50.0), "spacing"),
    (dict(tool_radius=RADIUS, use_scallop=True, scallop=RADIUS), "scallop"),
    (dict(tool_radius=RADIUS, spacing=0.05, chord_tolerance=0.0), "chord tolerance"),
    # the tool under the surface: nothing is reachable from above (Ô, the shaft check)
    (dict(tool_radius=RADIUS, spacing=0.05, flip=True), "'Bad': no milling-reachable area"),
])
def test_bad_input_writes_nothing(freeform, options, message):
    src = surface_object("Bad", [_wavy_spec()])
    select_only(src)
    before = set(bpy.data.objects.keys())
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.freeform.toolpath(**options)
    assert set(bpy.data.objects.keys()) == before


def test_non_nurbs_object_is_named(freeform, tmp_path):
    from freeform.operators import cli

    src = surface_object("Good", [_wavy_spec()])
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    src.select_set(True)
    before = set(bpy.data.objects.keys())
    with pytest.raises(RuntimeError, match="'Cube': not a NURBS surface"):
        bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.05)
    assert set(bpy.data.objects.keys()) == before
    out = tmp_path / "x.ngc"
    assert cli.main(["toolpath", "--tool-radius", str(RADIUS), "--spacing", "0.05",
                     "--objects", "Good", cube.name, "--out", str(out)]) == cli.EXIT_FAILED
    assert cli.main(["toolpath", "--tool-radius", "-1", "--spacing", "0.05",
                     "--out", str(out)]) == cli.EXIT_FAILED
    assert cli.main(["toolpath", "--tool-radius", "1"]) == cli.EXIT_USAGE  # no spacing
    assert list(tmp_path.iterdir()) == []


def test_roughing_through_the_operator_and_the_cli(freeform, tmp_path):
    from freeform.operators import cli

    src = surface_object("Rough", [_wavy_spec()])
    select_only(src)
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.08, simulate=False,
                                     roughing=True, stepdown=0.1, allowance=0.01) == {'FINISHED'}
    (rough,) = _results("Rough", "toolpath roughing")
    assert rough["freeform_rough_layers"] >= 2 and rough["freeform_rough_allowance"] == pytest.approx(0.01, rel=1e-6)  # float32 prop
    out = tmp_path / "rough_part.ngc"
    code = cli.main(["toolpath", "--tool-radius", str(RADIUS), "--spacing", "0.08",
                     "--objects", "Rough", "--roughing", "--stepdown", "0.1",
                     "--allowance", "0.01", "--out", str(out)])
    assert code == cli.EXIT_OK and out.exists()
    program = tmp_path / "rough_part_rough.ngc"
    to_mm, moves = read_gcode(program.read_text())
    pts = np.array([p for _, p in moves]) * to_mm / 1000.0  # scene units (1 unit = 1 m)
    spline = _source_spline(src)
    lo, hi = spline.coef_bounds()
    cuts = pts[np.array([mode for mode, _ in moves]) == 1]
    # the flat tool's tips stay inside the stock: bounding box + tool radius, down to
    # the model's lowest control point at most
    assert np.all(cuts[:, :2] >= lo[:2] - RADIUS - 1e-6)
    assert np.all(cuts[:, :2] <= hi[:2] + RADIUS + 1e-6)
    assert np.all(cuts[:, 2] >= lo[2] - 1e-6) and np.all(cuts[:, 2] <= hi[2] + RADIUS)
    assert cli.main(["toolpath", "--tool-radius", str(RADIUS), "--spacing", "0.08",
                     "--objects", "Rough", "--roughing", "--stepdown", "-1",
                     "--out", str(tmp_path / "bad.ngc")]) == cli.EXIT_FAILED
    assert not (tmp_path / "bad.ngc").exists() and not (tmp_path / "bad_rough.ngc").exists()


def test_export_gcode_with_arcs_and_a_stock_origin(freeform, tmp_path):
    """Arcs on and the stock's top corner as work zero: fewer blocks, the header names
    the origin, every block ends on a vertex of the line-only world-origin program once
    shifted back by the corner (the model's box grown by the tool radius), and the CLI
    takes the same options."""
    from freeform.operators import cli
    from tests.helpers.gcode_reader import read_motions

    src = surface_object("Arcs", [_wavy_spec()])
    select_only(src)
    assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.08, simulate=False) \
        == {'FINISHED'}
    (passes,) = _results("Arcs", "toolpath")
    select_only(passes)
    lines, arcs = tmp_path / "lines.ngc", tmp_path / "arcs.ngc"
    # with arcs, the polylines take half the chord tolerance and the arcs the other half:
    # the line-only program at 1e-4 cuts the very polylines the arcs at 2e-4 refit
    assert bpy.ops.freeform.export_gcode(filepath=str(lines), chord_tolerance=1e-4) \
        == {'FINISHED'}
    assert bpy.ops.freeform.export_gcode(filepath=str(arcs), chord_tolerance=2e-4, arcs=True,
                                         origin='STOCK_CORNER') == {'FINISHED'}
    text = arcs.read_text()
    assert "(work origin: stock top corner" in text and "(arcs: G2/G3 within" in text
    _, m_lines = read_motions(lines.read_text())
    _, m_arcs = read_motions(text)
    assert len(m_arcs) < len(m_lines) and any(m.mode in (2, 3) for m in m_arcs)
    lo, hi = _source_spline(src).coef_bounds()
    corner_mm = 1000.0 * np.array([lo[0] - RADIUS, lo[1] - RADIUS, hi[2] + RADIUS])
    vertices = np.array([m.end for m in m_lines])
    ends = np.array([m.end for m in m_arcs]) + corner_mm
    nearest = np.abs(ends[:, None] - vertices[None]).max(-1).min(1)
    assert nearest.max() <= 1.5e-4  # printing at 4 decimals, twice
    # the same through the CLI
    out = tmp_path / "cli.ngc"
    assert cli.main(["toolpath", "--tool-radius", str(RADIUS), "--spacing", "0.08",
                     "--objects", "Arcs", "--arcs", "--origin", "stock-center",
                     "--chord-tolerance", "2e-4",
                     "--out", str(out)]) == cli.EXIT_OK
    cli_text = out.read_text()
    assert "(work origin: stock top centre" in cli_text
    assert any(m.mode in (2, 3) for m in read_motions(cli_text)[1])


def _plane_spec(corners):
    """A bilinear surface through four (x, y, z) corners (order 2 both ways)."""
    ctrl = np.concatenate([np.asarray(corners, float).reshape(2, 2, 3),
                           np.ones((2, 2, 1))], axis=-1)
    return {"ctrl": ctrl, "order": (2, 2), "endpoint": (True, True),
            "bezier": (False, False), "cyclic": (False, False), "resolution": (4, 4)}


def test_open_edges_extended_into_a_gap_corner_and_turned_off(freeform):
    # a floor from x = 0.4 and a wall leaning back from (0.3, ·, 0.04): their edges are
    # extended into the corner (core.toolpath.extension); Extend Open Edges off: not
    floor = surface_object("Floor", [_plane_spec([[[0.4, 0, 0], [0.4, 1, 0]],
                                                  [[1, 0, 0], [1, 1, 0]]])])
    wall = surface_object("Wall", [_plane_spec([[[0.3, 0, 0.04], [0.3, 1, 0.04]],
                                                [[-0.1, 0, 0.44], [-0.1, 1, 0.44]]])])
    lengths = {}
    for extend in (True, False):
        bpy.ops.object.select_all(action='DESELECT')
        floor.select_set(True)
        wall.select_set(True)
        bpy.context.view_layer.objects.active = floor
        assert bpy.ops.freeform.toolpath(tool_radius=RADIUS, spacing=0.05, simulate=False,
                                         extend=extend) == {'FINISHED'}
        (passes,) = [ob for ob in _results("Floor", "toolpath")]
        lengths[extend] = passes["freeform_extended_length"]
        assert '"extend": %s' % str(extend).lower() in passes["freeform_toolpath_options"]
    assert lengths[True] > 0 and lengths[False] == 0
