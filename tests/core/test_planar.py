"""core.planar on whichever manifold3d major version this lane pins (the main lane 4.x, the
numpy-2 lane 3.x), and the pins themselves: both majors stay covered, and what is
installed is what the lane's lock names."""
import importlib.metadata
import sys
from pathlib import Path

import numpy as np
import pytest

from core import planar

ROOT = Path(__file__).resolve().parents[2]
sys.path.append(str(ROOT / "tools"))
import pins  # noqa: E402  (tools/pins.py)

LOCKS = {"dev": ROOT / "requirements-dev.txt", "np2": ROOT / "requirements-np2.txt"}


def square(x0, y0, x1, y1):
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def test_lane_runs_a_pinned_manifold3d_and_reports_its_major():
    installed = importlib.metadata.version("manifold3d")
    pinned = {lane: pins.read_pins(lock)["manifold3d"] for lane, lock in LOCKS.items()}
    assert installed in pinned.values()
    assert planar.major_version() == int(installed.split(".")[0])
    assert planar.HAS_FILL_RULE_CONSTRUCTORS == (planar.major_version() >= 4)


def test_the_two_lanes_pin_both_supported_majors():
    majors = {lane: int(pins.read_pins(lock)[name].split(".")[0])
              for lane, lock in LOCKS.items() for name in ["manifold3d"]}
    assert majors == {"dev": 4, "np2": 3}
    trimesh_majors = {lane: int(pins.read_pins(lock)["trimesh"].split(".")[0])
                      for lane, lock in LOCKS.items()}
    assert trimesh_majors == {"dev": 5, "np2": 4}
    assert pins.read_pins(LOCKS["dev"])["numpy"].startswith("1.26.")
    assert pins.read_pins(LOCKS["np2"])["numpy"].startswith("2.")


@pytest.mark.parametrize("flip_hole", [False, True])
def test_even_odd_makes_a_hole_whatever_the_loop_orientation(flip_hole):
    outer, hole = square(0, 0, 4, 3), square(1, 1, 2, 2)
    if flip_hole:
        hole = hole[::-1]
    region = planar.even_odd([outer, hole])
    assert region.area() == pytest.approx(12 - 1, abs=1e-9)
    assert len(planar.polygons(region)) == 2


def test_non_zero_counts_windings_and_even_odd_parity():
    a, b = square(0, 0, 2, 2), square(1, 1, 3, 3)
    # same orientation: the overlap has winding 2, filled by non-zero, left out by even-odd
    assert planar.non_zero([a, b]).area() == pytest.approx(4 + 4 - 1, abs=1e-9)
    assert planar.even_odd([a, b]).area() == pytest.approx(4 + 4 - 2, abs=1e-9)
    # opposite orientations cancel in the overlap (winding 0)
    assert planar.non_zero([a, b[::-1]]).area() == pytest.approx(4 + 4 - 2, abs=1e-9)


def test_degenerate_loops_give_the_empty_region():
    assert planar.even_odd([]).is_empty()
    assert planar.even_odd([np.zeros((2, 2))]).is_empty()
    assert planar.union([]).is_empty() and planar.empty().is_empty()


def test_union_rectangle_and_boolean_operators():
    parts = [planar.rectangle(0, 0, 1, 1), planar.rectangle(0.5, 0, 2, 1)]
    assert planar.union(parts).area() == pytest.approx(2.0, abs=1e-9)
    assert (parts[0] ^ parts[1]).area() == pytest.approx(0.5, abs=1e-9)  # intersection
    assert (parts[0] - parts[1]).area() == pytest.approx(0.5, abs=1e-9)


def test_offset_of_a_square_matches_the_minkowski_sum():
    r, segments = 0.25, 256
    grown = planar.offset(planar.rectangle(0, 0, 1, 1), r, "round", segments)
    exact = 1 + 4 * r + np.pi * r * r
    # inscribed polygon arcs: the area deficit is below that of the full circle's polygon
    deficit = np.pi * r * r - 0.5 * segments * r * r * np.sin(2 * np.pi / segments)
    assert exact - deficit - 1e-9 <= grown.area() <= exact + 1e-9
    square_join = planar.offset(planar.rectangle(0, 0, 1, 1), r, "miter")
    assert square_join.area() == pytest.approx((1 + 2 * r) ** 2, rel=1e-9)
    shrunk = planar.offset(planar.rectangle(0, 0, 1, 1), -r, "miter")
    assert shrunk.area() == pytest.approx((1 - 2 * r) ** 2, rel=1e-9)


def test_difference_and_covering_offset_contain_the_exact_minkowski_sum():
    ring = planar.difference(planar.rectangle(0, 0, 4, 3), planar.rectangle(1, 1, 2, 2))
    assert ring.area() == pytest.approx(11.0, abs=1e-9)
    r = 0.3
    for segments in (8, 24, 64):
        grown, radius = planar.covering_offset(planar.rectangle(0, 0, 1, 1), r, segments)
        assert radius == pytest.approx(r / np.cos(np.pi / segments))
        # the exact sum's boundary: the square's corners swept by the circle of radius r
        angle = np.linspace(0.0, 2 * np.pi, 4001)
        circle = r * np.stack([np.cos(angle), np.sin(angle)], -1)
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
        exact = (corners[:, None] + circle[None]).reshape(-1, 2)
        inside = planar.difference(planar.rectangle(-1, -1, 2, 2), grown)  # the outside
        loops = planar.polygons(inside)
        assert inside.area() > 0 and all(not _in_loops(loops, q) for q in exact[::40])
        # and not much more than it: area within the covering polygon of the circle
        assert grown.area() <= 1 + 4 * radius + np.pi * radius ** 2 + 1e-9


def _in_loops(loops, q):
    """Even-odd point-in-polygon of q in the loops (a ray to +x)."""
    count = 0
    for loop in loops:
        a, b = loop, np.roll(loop, -1, axis=0)
        crosses = (a[:, 1] > q[1]) != (b[:, 1] > q[1])
        x = a[:, 0] + (q[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(
            crosses, b[:, 1] - a[:, 1], 1.0)
        count += int(np.sum(crosses & (x > q[0])))
    return count % 2 == 1


def test_circle_is_the_inscribed_polygon():
    c = planar.circle(2.0, 64)
    assert c.area() == pytest.approx(0.5 * 64 * 4.0 * np.sin(2 * np.pi / 64), rel=1e-9)


def test_triangulate_covers_the_region_with_holes():
    region = planar.even_odd([square(0, 0, 4, 3), square(1, 1, 2, 2)])
    loops = planar.polygons(region)
    tris = planar.triangulate(loops)
    pts = np.concatenate(loops)
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    areas = 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    assert np.all(areas > 0)  # counter-clockwise
    assert areas.sum() == pytest.approx(11.0, abs=1e-9)


def test_trimesh_major_in_use_builds_measures_and_slices():
    """What the bundled trimesh does without its optional dependencies (only trimesh and
    manifold3d are bundled: ``slice_plane`` and ``section`` import shapely in trimesh 4 and
    5, which is test-only here, so slicing goes through manifold3d instead)."""
    import trimesh

    box = trimesh.creation.box(extents=(2.0, 3.0, 4.0))
    assert box.is_watertight
    assert box.volume == pytest.approx(24.0) and box.area == pytest.approx(52.0)
    segments = trimesh.intersections.mesh_plane(box, plane_normal=(0, 0, 1),
                                                plane_origin=(0, 0, 0.5))
    assert np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1).sum() == pytest.approx(10.0)
    assert int(trimesh.__version__.split(".")[0]) in (4, 5)
