"""The manufacturing offset Ô and the shaft check on the whole teapot (all 32 patches;
thesis 5.2.2, eq. 5.2), by independent oracles: every kept cutting point of the ordered
toolpath and of its re-read G-code keeps the ball centre at least r − clearance_bound from
*every* patch (dense grid plus Gauss-Newton foot points, tests/helpers/surface_distance),
no sampled patch point within plan distance r − clearance_bound of the axis lies above the
centre (the shaft), and the reported unreachable share matches an estimate from sampled
normals and occlusion by sampled surface points."""
from pathlib import Path

import numpy as np
import pytest

from core import samples
from core.spline import Spline
from core.toolpath import finishing_passes, order_passes, write_gcode
from tests.helpers.gcode_reader import read_gcode
from tests.helpers.plan_buckets import PlanBuckets
from tests.helpers.surface_distance import surface_distance

R = 0.1


@pytest.fixture(scope="module")
def teapot_path():
    patches = samples.teapot()
    passes, info = finishing_passes(patches, R, spacing=0.2, side="normal", area_samples=32,
                                    chord_tol=1e-3)
    return patches, order_passes(passes, info, feed=1.0)


@pytest.fixture(scope="module")
def dense_points(teapot_path):
    patches, _ = teapot_path
    t = np.linspace(0, 1, 121)
    return np.concatenate([s.grid(t, t).reshape(-1, 3) for s in patches])


def centre_distance_ok(patches, centres, r, bound):
    """Every centre at least r − bound from every patch (only patches whose box grown by
    r holds the centre can be nearer than r)."""
    worst = np.inf
    for s in patches:
        lo, hi = s.coef_bounds()  # the patch lies in its control points' box
        near = ((centres >= lo - r) & (centres <= hi + r)).all(1)
        if near.any():
            worst = min(worst, float(surface_distance(s, centres[near]).min()))
    assert worst >= r - bound, (worst, r - bound)
    return worst


def shaft_ok(dense_points, centres, radius):
    """No sampled surface point within plan distance ``radius`` lies above a centre."""
    buckets = PlanBuckets(dense_points, radius)
    for chunk in np.array_split(np.arange(len(centres)), max(1, len(centres) // 2000)):
        q, k = buckets.near(centres[chunk, :2])
        c, p = centres[chunk][q], dense_points[k]
        inside = np.linalg.norm(p[:, :2] - c[:, :2], axis=1) <= radius
        above = p[:, 2] - c[:, 2]
        assert (above[inside] <= 1e-9).all(), above[inside].max()


def test_program_clear_every_patch(teapot_path, dense_points, tmp_path):
    patches, tp = teapot_path
    info = tp.info
    bound = info["clearance_bound"]
    assert 0 < bound < 0.05 * R
    up = np.asarray(info["up"])
    tips = np.concatenate([m.points for m in tp.moves if m.kind in ("cut", "link")])
    # the program re-read by an independent parser: feed moves (cuts, links, plunges)
    path = write_gcode(tmp_path / "teapot.ngc", tp, dialect="linuxcnc", units="mm")
    to_mm, moves = read_gcode(Path(path).read_text())
    pts = np.array([p for _, p in moves]) / (1000.0 / to_mm)
    feed = pts[np.array([m for m, _ in moves]) == 1]
    feed = feed[feed[:, 2] < tp.safe_height]  # plunges' tops are far above the model
    # both sets, without the near-duplicates (the program repeats the cutting points)
    _, first = np.unique(np.round(np.concatenate([tips, feed]), 5), axis=0, return_index=True)
    centres = np.concatenate([tips, feed])[np.sort(first)] + R * up
    bound += 1e-6  # the program's 4-decimal mm rounding
    worst = centre_distance_ok(patches, centres, R, bound)
    print(f"teapot δ 0.2: {len(tips)} cutting points and {len(feed)} program points, "
          f"nearest patch at {worst:.5f} ≥ r − {bound:.2g}; "
          f"removed {info['removed_length']:.1f} of the path")
    shaft_ok(dense_points, centres, R - bound)


def test_unreachable_share(teapot_path, dense_points):
    patches, tp = teapot_path
    info = tp.info
    total = info["unreachable_share"]
    shares = np.asarray(info["unreachable_shares"])
    assert len(shares) == len(patches)
    # the underside: the four bottom patches face down and are wholly unreachable
    assert set(info["unreachable_surfaces"]) >= {28, 29, 30, 31}
    assert 0.0 < total < 1.0
    # independent estimate: random points, area weighted, blocked when the outward normal
    # faces down or a sampled surface point lies inside the ball (radius r) or above the
    # centre within plan distance r of the axis
    rng = np.random.default_rng(5)
    blocked_area, area = 0.0, 0.0
    buckets = PlanBuckets(dense_points, R)
    for s in patches:
        u, v = rng.uniform(0, 1, (2, 400))
        P = s(u, v)
        n = np.cross(s.derivative(0)(u, v), s.derivative(1)(u, v))
        w = np.linalg.norm(n, axis=1)
        n = n / np.maximum(w, 1e-300)[:, None]
        c = P + R * n
        hit = n[:, 2] < 0
        q, k = buckets.near(c[:, :2])
        d = dense_points[k] - c[q]
        plan = np.linalg.norm(d[:, :2], axis=1)
        # a margin of a few grid steps keeps the point's own neighbourhood from blocking
        margin = 0.02 * R
        inside = (np.linalg.norm(d, axis=1) < R - margin) | ((plan < R - margin) & (d[:, 2] > 0))
        hit[np.unique(q[inside])] = True
        blocked_area += float(w[hit].sum())
        area += float(w.sum())
    estimate = blocked_area / area
    print(f"unreachable share: reported {total:.4f}, sampled estimate {estimate:.4f}")
    assert abs(total - estimate) < 0.03


def flat(x0, x1, z, k=np.array([0, 0, 1, 1.0])):
    X, Y = np.meshgrid([x0, x1], [0.0, 1.0], indexing="ij")
    return Spline([k, k.copy()], np.stack([X, Y, np.full_like(X, z)], -1))


def test_single_surfaces_keep_working():
    # a plane stays whole: nothing cut, nothing unreachable
    passes, info = finishing_passes([flat(0.0, 1.0, 0.0)], 0.05, spacing=0.1)
    assert info["unreachable_share"] == 0.0 and info["removed_length"] < 1e-9
    # a wall leaning over the tool side: its normal faces down, nothing reachable
    k = np.array([0, 0, 1, 1.0])
    wall = Spline([k, k.copy()], np.array([[[0, 0, 0], [0, 1, 0]],
                                           [[-0.3, 0, 1], [-0.3, 1, 1]]], float))
    with pytest.raises(ValueError, match="surface 0 has no milling-reachable area"):
        finishing_passes([wall], 0.05, spacing=0.05, side="normal")
    # from its other side it leans away from the tool: all reachable
    passes, info = finishing_passes([wall], 0.05, spacing=0.05, side="normal", flip=True)
    assert info["unreachable_share"] == 0.0 and passes


def test_overhang_cuts_the_floor_under_it():
    """A floor z = 0 on [0, 1]² under a roof z = 0.3 on x ≤ 0.5: the floor is unreachable
    where the tool's shaft would meet the roof, x < 0.5 + r (share 0.5 + r)."""
    r = 0.05
    floor, roof = flat(0.0, 1.0, 0.0), flat(0.0, 0.5, 0.3)
    passes, info = finishing_passes([floor, roof], r, spacing=0.05, direction="u",
                                    area_samples=64)
    assert info["unreachable_shares"][1] == 0.0
    # the midpoint rule on 64 columns sees the boundary within one column
    assert abs(info["unreachable_shares"][0] - (0.5 + r)) <= 1.0 / 64
    tips = np.concatenate([p.tips for p in passes if p.surface == 0])
    assert tips[:, 0].min() >= 0.5 + r - info["clearance_bound"]
    # and the floor is milled up to within one checked step of that boundary
    assert tips[:, 0].min() <= 0.5 + r + info["clearance"].step


def test_no_reachable_area_is_an_error():
    k = np.array([0, 0, 1, 1.0])
    X, Y = np.meshgrid([0.0, 1.0], [0.0, 1.0], indexing="ij")
    plane = Spline([k, k.copy()], np.stack([X, Y, np.zeros_like(X)], -1))
    # the tool side forced below a horizontal plane: nothing can be reached from above
    with pytest.raises(ValueError, match="surface 0 has no milling-reachable area"):
        finishing_passes([plane], 0.05, spacing=0.1, side="up", flip=True)
