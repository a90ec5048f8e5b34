"""Ball-end finishing, links and G-code: golden files per dialect, an independent
G-code reader, gouge check of every cutting move against the surface, rapids at the safe
height, the program re-read into the same polyline, scallop spacing geometry."""
from pathlib import Path

import numpy as np
import pytest

from core.spline import Spline
from core.toolpath.finishing import finishing_passes
from core.toolpath.program import DIALECTS, gcode, write_gcode
from core.toolpath.links import order_passes
from core.toolpath.scallop import scallop_height, scallop_spacing
from tests.helpers.gcode_reader import read_gcode
from tests.helpers.surface_distance import surface_distance
from tests.helpers.toolpath_surfaces import wavy_issue

GOLDEN = Path(__file__).parent / "golden"


def plane():
    """A 20 mm square plane at z = 10 mm (scene units: metres)."""
    k = np.array([0, 0, 1, 1.0])
    x = np.array([0.0, 0.02])
    X, Y = np.meshgrid(x, x, indexing="ij")
    return Spline([k, k.copy()], np.stack([X, Y, np.full_like(X, 0.01)], -1))


def plane_path():
    passes, info = finishing_passes([plane()], 0.003, spacing=0.01, direction="u")
    return order_passes(passes, info, feed=1.2, plunge_feed=0.3)


@pytest.mark.parametrize("dialect", DIALECTS)
@pytest.mark.parametrize("units", ["mm", "inch"])
def test_golden(dialect, units):
    text = gcode(plane_path(), dialect=dialect, units=units, spindle=12000)
    golden = GOLDEN / f"plane_{dialect}_{units}.ngc"
    if not golden.exists():  # first run writes the file; it is then reviewed and committed
        golden.write_text(text)
    assert text == golden.read_text()


@pytest.fixture(scope="module")
def wavy_path():
    passes, info = finishing_passes([wavy_issue()], 0.03, spacing=0.04, chord_tol=2e-4)
    return order_passes(passes, info, feed=1.0, plunge_feed=0.5)


def test_gouge_free_and_safe(wavy_path, tmp_path):
    tp = wavy_path
    info = tp.info
    path = write_gcode(tmp_path / "wavy.ngc", tp, dialect="linuxcnc", units="mm")
    to_mm, moves = read_gcode(Path(path).read_text())
    pts = np.array([p for _, p in moves]) / (1000.0 / to_mm)  # back to scene units
    modes = np.array([m for m, _ in moves])
    r = info["radius"]
    # sample every feed move (segments from the previous position) ...
    a, b = pts[:-1], pts[1:]
    feed = modes[1:] == 1
    t = np.linspace(0.0, 1.0, 6)[None, :, None]
    samples = (a[feed, None] + t * (b[feed, None] - a[feed, None])).reshape(-1, 3)
    centres = samples + r * np.array([0.0, 0.0, 1.0])
    dist = surface_distance(wavy_issue(), centres)
    allowed = r - (info["offset_bound"] + info["chord_tol"]) - 2e-7  # 1e-4 mm printing
    # plunges end on the surface's offset; every feed sample keeps the ball off the surface
    assert dist.min() >= allowed, (dist.min(), allowed)
    # ... rapids at or above the safe height, plunges at feed
    rapid_to = pts[1:][modes[1:] == 0]
    assert np.all(rapid_to[:, 2] >= tp.safe_height - 1e-7)
    horizontal = (modes[1:] == 0) & (np.linalg.norm(b[:, :2] - a[:, :2], axis=1) > 0)
    assert np.all(a[horizontal, 2] >= tp.safe_height - 1e-7)
    # inside the stock box: the model's box widened by the tool, up to the safe height
    lo, hi = wavy_issue().coef_bounds()
    assert np.all(pts[:, :2] >= lo[:2] - r - 1e-7) and np.all(pts[:, :2] <= hi[:2] + r + 1e-7)
    assert np.all(pts[:, 2] <= tp.safe_height + 1e-7) and np.all(pts[:, 2] >= lo[2] - r)
    # re-read into the same polyline (printing rounding 5e-5 mm << chord tolerance)
    ours = np.round(np.concatenate([m.points for m in tp.moves]) * 1000.0, 4)  # as printed
    ours = ours[np.r_[True, np.any(np.diff(ours, axis=0) != 0, axis=1)]]
    assert ours.shape == pts.shape
    assert np.abs(pts * 1000.0 - ours).max() <= 1e-9


def test_lengths_and_time(wavy_path):
    tp = wavy_path
    assert tp.cutting_length > 0 and tp.air_length > 0
    expected = 60 * (tp.cutting_length / 1.0 + tp.length("plunge") / 0.5
                     + tp.length("retract", "rapid") / 10.0)
    assert tp.time == pytest.approx(expected)
    assert tp.length("link") > 0  # neighbouring passes joined on the surface


def test_no_partial_file_on_error(tmp_path):
    target = tmp_path / "x.ngc"
    with pytest.raises(ValueError, match="dialect"):
        write_gcode(target, plane_path(), dialect="heidenhain")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bad, message", [
    (dict(radius=0.0), "radius"), (dict(radius=-1.0), "radius"),
    (dict(spacing=0.0), "spacing"), (dict(spacing=100.0), "spacing"),
    (dict(spacing=None, scallop=0.01), "scallop"), (dict(direction="x"), "direction")])
def test_bad_input(bad, message):
    args = dict(radius=0.003, spacing=0.01) | bad
    with pytest.raises(ValueError, match=message):
        finishing_passes([plane()], **args)


@pytest.mark.parametrize("curvature", [0.0, 0.3, 2.0, 20.0])
def test_scallop_geometry(curvature):
    r, h = 0.5, 0.01
    d = scallop_spacing(r, h, curvature)
    assert scallop_height(r, d, curvature) == pytest.approx(h, rel=1e-9)
    if curvature:
        assert d < scallop_spacing(r, h)  # convex sections need closer passes
    # independent check: two circles of radius r around centres at R + r, cusp nearer O
    if curvature:
        R = 1 / curvature
        th = np.arcsin(d * curvature / 2)
        c = (R + r) * np.array([np.sin(th), np.cos(th)])
        y = np.linspace(R, R + r, 200001)
        gap = np.abs(np.hypot(c[0], y - c[1]) - r)
        assert y[gap.argmin()] - R == pytest.approx(h, abs=1e-5)
    assert scallop_spacing(r, h) == pytest.approx(2 * np.sqrt(2 * r * h - h * h))
