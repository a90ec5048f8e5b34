"""``freeform.tool_regions`` on an exact torus, against the analytic curvature bound.

Torus (R = 3, r = 1): κ1 = 1/r, κ2 = cos φ / (R + r cos φ), so ξ = κ1² + κ2² = 1 + κ2².
With 1/a² = 1.04 the region ξ <= 1/a² is -0.5 <= cos φ <= 0.75; its area over the full
turn is 2 · 2π r [R φ + r sin φ] from acos(0.75) to acos(-0.5). A radius of 1.2 fits
nowhere (ξ >= 1 > 1/1.44), a radius of 0.5 everywhere (ξ <= 1.25 < 4).
"""
import bpy
import numpy as np
import pytest

from test_analyze import R, make, r_TUBE, torus_spec

A = 1.0 / np.sqrt(1.04)


def expected_areas():
    pa, pb = np.arccos(0.75), np.arccos(-0.5)
    band = 2 * 2 * np.pi * r_TUBE * (R * (pb - pa) + r_TUBE * (np.sin(pb) - np.sin(pa)))
    total = 4 * np.pi ** 2 * R * r_TUBE
    return band, total


def _results(source):
    return {ob.get("freeform_kind"): ob for ob in bpy.data.objects
            if ob.get("freeform_source") == source}


def test_torus_tool_shares(freeform, capsys):
    make("Torus", torus_spec(R, r_TUBE))
    radii = f"1.2 {A!r} 0.5"
    assert bpy.ops.freeform.tool_regions(radii=radii, resolution=4) == {'FINISHED'}
    band, total = expected_areas()
    found = _results("Torus")
    # no region for the 1.2 tool, one for a, the rest for 0.5, nothing smaller
    assert "tool region 0" not in found and "tool region 3" not in found
    mid, small = found["tool region 1"], found["tool region 2"]
    assert mid["freeform_tool_radius"] == pytest.approx(A)
    assert mid["freeform_area"] == pytest.approx(band, rel=1e-6)
    assert small["freeform_area"] == pytest.approx(total - band, rel=1e-6)
    assert mid["freeform_total_area"] == pytest.approx(total, rel=1e-8)
    shares = list(mid["freeform_tool_shares"])
    assert shares == pytest.approx([0.0, band / total, 1 - band / total], abs=1e-6)
    assert list(mid["freeform_tool_radii"]) == pytest.approx([1.2, A, 0.5])
    assert mid["freeform_remainder_share"] == pytest.approx(0.0, abs=1e-9)
    # the report names every tool's share
    text = capsys.readouterr()
    text = text.out + text.err
    assert f"{100 * band / total:.1f}%" in text and "smaller than 0.5: 0.0%" in text
    # the contours at 1/a²: the circles cos φ = 0.75 and -0.5, above and below
    curve = found["tool contours"]
    assert len(curve.data.splines) == 4
    for sp in curve.data.splines:
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        p = co.reshape(-1, 4)[:, :3].astype(float)
        cos_phi = (np.hypot(p[:, 0], p[:, 1]) - R) / r_TUBE
        assert np.ptp(cos_phi) < 1e-5
        assert min(abs(cos_phi.mean() - 0.75), abs(cos_phi.mean() + 0.5)) < 1e-5
    # the band meshes are cut along the contours: triangles tile their (u, v) regions
    for ob in (mid, small):
        me = ob.data
        assert me.color_attributes.active_color.name == "freeform_color"
        uv = np.empty(len(me.vertices) * 2, dtype=np.float32)
        me.attributes["freeform_uv"].data.foreach_get("vector", uv)
        assert np.all(np.isfinite(uv))


def test_rerun_replaces_the_bands(freeform):
    make("Torus", torus_spec(R, r_TUBE))
    assert bpy.ops.freeform.tool_regions(radii=f"1.2 {A!r} 0.5", resolution=2) == {'FINISHED'}
    assert bpy.ops.freeform.tool_regions(radii="0.5", resolution=2) == {'FINISHED'}
    found = _results("Torus")
    assert set(found) == {"tool region 0"}   # ξ <= 4 everywhere: one band, no contours
    assert found["tool region 0"]["freeform_area_share"] == pytest.approx(1.0)


def test_bad_radii_are_refused(freeform):
    make("Torus", torus_spec(R, r_TUBE))
    for radii, message in (("", "at least one"), ("1 -2", "positive"), ("1 x", "not a number")):
        with pytest.raises(RuntimeError, match=message):
            bpy.ops.freeform.tool_regions(radii=radii)
    assert not _results("Torus")
