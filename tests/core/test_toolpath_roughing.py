"""Rough cutting (thesis 5.2.3): layers inside the stock, the flat tool never closer than
the allowance to the surface (a dense sample of the surface with its proven sampling
gap as the oracle), the open stock cleared, the program re-read move for move."""
import numpy as np
import pytest

from core.algebra import derivative
from core.spline import Spline
from core.toolpath import gcode, rough_passes
from tests.helpers.gcode_reader import read_gcode
from tests.helpers.toolpath_surfaces import wavy_issue


def cut_positions(toolpath, step):
    """Tool-tip positions along every feed move (cuts, links at depth or over the layer
    above, ramps and plunges), at most ``step`` apart."""
    out = []
    for m in toolpath.moves:
        if m.kind not in ("cut", "plunge", "link", "ramp"):
            continue
        a, b = m.points[:-1], m.points[1:]
        n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int), 1)
        t = np.concatenate([np.arange(k) / k for k in n])
        seg = np.repeat(np.arange(len(a)), n)
        out.append(a[seg] + t[:, None] * (b - a)[seg])
        out.append(m.points[-1:])
    return np.concatenate(out)


def tool_clearance(positions, samples, radius, reach):
    """Smallest distance from a flat end mill (a cylinder of ``radius`` from each tip up)
    to the sample points, or ``reach`` when none is nearer. Only samples that can be
    nearer are compared: in the plan-view buckets (of radius + reach) around the tip and
    higher than its tip minus ``reach``."""
    size = radius + reach
    qk = np.floor(samples[:, :2] / size).astype(int)
    pk = np.floor(positions[:, :2] / size).astype(int)
    best = reach
    for bucket in np.unique(pk, axis=0):
        here = positions[np.all(pk == bucket, axis=1)]
        near = samples[np.all(np.abs(qk - bucket) <= 1, axis=1)]
        near = near[near[:, 2] > here[:, 2].min() - reach]
        if not len(near):
            continue
        d = near[None, :, :2] - here[:, None, :2]
        h = np.sqrt((d ** 2).sum(-1))
        dz = here[:, None, 2] - near[None, :, 2]  # > 0: the point is below the tool's bottom
        outside = np.maximum(h - radius, 0.0)
        clearance = np.where(dz <= 0, np.where(h <= radius, -np.inf, h - radius),
                             np.sqrt(outside ** 2 + dz ** 2))
        best = min(best, float(clearance.min()))
    return best


def sampled(surface, n):
    """(n², 3) grid samples and the proven gap: every surface point lies within it of a
    sample (half the cell diagonal times the largest first-derivative control point)."""
    (u0, u1), (v0, v1) = surface.domain
    P = surface.grid(np.linspace(u0, u1, n), np.linspace(v0, v1, n)).reshape(-1, 3)
    speed = [float(np.linalg.norm(derivative(surface, a).coefs, axis=-1).max()) for a in (0, 1)]
    h = [(u1 - u0) / (n - 1), (v1 - v0) / (n - 1)]
    return P, 0.5 * np.hypot(h[0] * speed[0], h[1] * speed[1])


def test_roughing_keeps_the_allowance_on_the_wavy_surface():
    s = wavy_issue()
    r, allowance = 0.05, 0.02
    rough = rough_passes([s], r, stepdown=0.1, allowance=allowance)
    assert len(rough.layers) >= 5 and rough.length("cut") > 10.0
    step, reach = 0.005, 0.05
    positions = cut_positions(rough, step)
    samples, gap = sampled(s, 400)
    clearance = tool_clearance(positions, samples, r, reach)
    # the true distance is at most ``gap`` below the sampled one, and the tool between
    # two checked positions at most step / 2 closer
    assert clearance - gap - step / 2 >= allowance
    # and the pockets come close to the allowance somewhere (the path is not trivial)
    assert clearance < reach


def test_layers_are_inside_the_stock_and_rapids_at_the_safe_height():
    s = wavy_issue()
    rough = rough_passes([s], 0.05, stepdown=0.1, allowance=0.02, margin=0.1)
    lo, hi = rough.stock
    assert np.all(np.diff(rough.layers) < 0) and rough.layers[0] < hi[2]
    assert rough.layers[-1] >= lo[2]
    for m in rough.moves:
        if m.kind == "cut":
            assert np.all(m.points[:, 2] == m.points[0, 2])  # one layer per loop
            assert np.all(m.points >= lo - 1e-9) and np.all(m.points <= hi + 1e-9)
            assert np.allclose(m.points[0], m.points[-1])  # closed loops
        elif m.kind in ("rapid",):
            assert np.allclose(m.points[:, 2], rough.safe_height)
        elif m.kind in ("plunge", "retract"):
            assert np.allclose(m.points[0, :2], m.points[-1, :2])  # vertical


def test_open_stock_is_cleared_above_a_plane():
    """A plane at z = 0 under a stock 0.3 high: every layer above the allowance is the
    whole rectangle, and every point of it is within the tool radius of a loop."""
    k = np.array([0, 0, 1, 1.0])
    x = np.array([0.0, 1.0])
    X, Y = np.meshgrid(x, x, indexing="ij")
    plane = Spline([k, k.copy()], np.stack([X, Y, np.zeros_like(X)], -1))
    r = 0.1
    stock = (np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 0.3]))
    rough = rough_passes([plane], r, stepdown=0.1, allowance=0.05, stock=stock)
    assert np.allclose(rough.layers, [0.2, 0.1, 0.0])
    assert rough.loops[-1] == []  # the allowance forbids the layer on the plane
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 81), np.linspace(0, 1, 81)), -1).reshape(-1, 2)
    for loops in rough.loops[:2]:
        assert loops
        segs = np.concatenate([np.stack([l, np.roll(l, -1, 0)], 1) for l in loops])
        a, b = segs[:, 0], segs[:, 1]
        ab = b - a
        t = np.clip(((grid[:, None] - a) * ab).sum(-1) / (ab ** 2).sum(-1), 0, 1)
        d = np.linalg.norm(grid[:, None] - (a + t[..., None] * ab), axis=-1).min(1)
        assert d.max() <= r


def test_roughing_program_rereads_into_its_moves():
    rough = rough_passes([wavy_issue()], 0.05, stepdown=0.15, allowance=0.02)
    scale, moves = read_gcode(gcode(rough, units="mm"))
    assert scale == 1.0
    mm = np.concatenate([m.points[1:] for m in rough.moves]) * 1000.0
    text = np.array([[f"{v:.4f}" for v in p] for p in mm])
    # modal words: a position that prints the same as the previous one is not written
    changed = np.r_[True, np.any(text[1:] != text[:-1], axis=1)]
    got = np.array([p for _, p in moves])
    assert got.shape == mm[changed].shape
    assert np.abs(got - mm[changed]).max() <= 0.5e-4 + 1e-9  # the printed precision
    # every G0 (retracts and rapids) ends at the safe height
    assert all(abs(p[2] - 1000.0 * rough.safe_height) < 1e-3 for mode, p in moves if mode == 0)


@pytest.mark.parametrize("kwargs, word", [
    (dict(radius=0.0), "radius"), (dict(stepdown=-1.0), "stepdown"),
    (dict(allowance=-0.1), "allowance"), (dict(stepover=0.2), "stepover")])
def test_bad_roughing_input_names_the_parameter(kwargs, word):
    args = dict(radius=0.05, stepdown=0.1, allowance=0.02) | kwargs
    with pytest.raises(ValueError, match=word):
        rough_passes([wavy_issue()], **args)


def test_loops_are_linked_at_depth_and_entered_by_ramps():
    """Links: most loop changes stay down (at depth or over the layer above), fewer
    retracts than loops; entries ramp at the gentle angle along the loop's own plan path;
    the program re-reads the ramps and links as feed moves."""
    rough = rough_passes([wavy_issue()], 0.05, stepdown=0.1, allowance=0.02)
    links = rough.links
    loops = sum(map(len, rough.loops))
    print(f"roughing: {loops} loops, links {links}")
    assert links["depth"] > 0 and links["above"] > 0
    assert links["retract"] < loops / 4
    ramps = [m for m in rough.moves if m.kind == "ramp"]
    assert ramps
    slope = np.tan(rough.info["ramp_angle"]) * (1 + 1e-9)
    for k, m in enumerate(rough.moves):
        if m.kind != "ramp":
            continue
        d = np.diff(m.points, axis=0)
        run = np.linalg.norm(d[:, :2], axis=1)
        assert np.all(-d[:, 2] <= slope * run + 1e-12) and np.all(d[:, 2] <= 0)
        cut = rough.moves[k + 1]
        assert cut.kind == "cut" and np.allclose(cut.points[0], m.points[-1])
        # the ramp's plan path lies on the loop it enters (vertices on its segments)
        a, b = cut.points[:-1, :2], cut.points[1:, :2]
        ab = b - a
        t = np.clip(((m.points[:, None, :2] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
        gap = np.linalg.norm(m.points[:, None, :2] - a - t[..., None] * ab, axis=-1).min(1)
        assert gap.max() <= 1e-9
    # links at depth are horizontal, links over the layer above go up, across, and on
    for m in rough.moves:
        if m.kind == "link" and len(m.points) == 2:
            assert m.points[0, 2] == m.points[1, 2]
    assert rough.time > 0 and rough.cutting_length > rough.length("cut")
    scale, moves = read_gcode(gcode(rough, units="mm", arcs=True))
    assert all(abs(p[2] - 1000.0 * rough.safe_height) < 1e-3 for mode, p in moves if mode == 0)
