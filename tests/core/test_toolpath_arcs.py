"""G2/G3 arcs (issue 11): the closed-form bound of ``arcs.fit_blocks`` checked against
dense sampling both ways, arcs on a circle and a helix, golden programs per dialect with
arcs, the re-read arc program within the chord tolerance of the line-only program both
ways, consistent arc radii, the stock box and safe rapids, origin presets, block counts."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.toolpath.arcs import fit_blocks
from core.toolpath.finishing import finishing_passes
from core.toolpath.links import Move, Toolpath, order_passes
from core.toolpath.program import DIALECTS, gcode, work_origin
from core.toolpath.roughing import stock_box
from tests.helpers.gcode_reader import read_motions
from tests.helpers.toolpath_surfaces import sphere_patch, wavy_issue

GOLDEN = Path(__file__).parent / "golden"


def dense(polyline, step):
    """Points along a polyline at most ``step`` apart."""
    a, b = polyline[:-1], polyline[1:]
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(int), 1)
    t = np.concatenate([np.arange(k) / k for k in n])
    seg = np.repeat(np.arange(len(a)), n)
    return np.vstack([a[seg] + t[:, None] * (b - a)[seg], polyline[-1:]])


def distance_to_polyline(points, polyline, chunk=2000):
    """Distance of each point to the polyline (exact point-to-segment distances)."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(-1), 1e-300)
    out = []
    for i in range(0, len(points), chunk):
        p = points[i:i + chunk, None]
        t = np.clip(((p - a) * ab).sum(-1) / L2, 0.0, 1.0)
        out.append(np.linalg.norm(p - a - t[..., None] * ab, axis=-1).min(1))
    return np.concatenate(out)


def block_points(blocks, step):
    """Points along every block of a ``Blocks`` at most ``step`` apart (an independent
    evaluation of the arcs: angle swept from start to end in the block's sense, z linear
    in the angle), each with the chord error of that sampling (0 for lines)."""
    out, start = [], blocks.start
    for kind, end, c, ccw in zip(blocks.kind, blocks.end, blocks.centre, blocks.ccw):
        if kind == "line":
            out.append((dense(np.array([start, end]), step), 0.0))
        else:
            a0 = np.arctan2(start[1] - c[1], start[0] - c[0])
            a1 = np.arctan2(end[1] - c[1], end[0] - c[0])
            sweep = (a1 - a0) % (2 * np.pi) if ccw else -((a0 - a1) % (2 * np.pi))
            r = np.hypot(*(start[:2] - c))
            n = max(int(np.ceil(abs(sweep) * r / step)), 1)
            t = np.linspace(0, 1, n + 1)
            ang = a0 + t * sweep
            pts = np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang),
                                   start[2] + t * (end[2] - start[2])])
            # a helix sampled uniformly in the angle: its chords are within the XY
            # sagitta (z is linear in both)
            out.append((pts, r * (1 - np.cos(0.5 * abs(sweep) / n))))
        start = end
    return out


def check_hausdorff(points, blocks, step):
    """Sampled distance between each block and its run, both ways: block samples to the
    run's polyline (minus the sampling gap), the run's samples to the block's sampled
    polyline (minus the gap and that polyline's chord error): within the proven bound."""
    fine = block_points(blocks, step)
    coarse = block_points(blocks, 20 * step)
    for k, ((pts, _), (poly, sag)) in enumerate(zip(fine, coarse)):
        run = points[blocks.runs[k]:blocks.runs[k + 1] + 1]
        there = distance_to_polyline(pts, run).max() - step
        back = distance_to_polyline(dense(run, step), poly).max() - step - sag
        assert max(there, back) <= blocks.bound[k] * (1 + 1e-9) + 1e-12, (k, there, back)


def test_circle_and_helix_become_few_arcs_with_consistent_radii():
    t = np.linspace(0.0, 2 * np.pi, 41)
    sagitta = 1 - np.cos(np.pi / 40)  # of the inscribed 40-gon
    for pitch in (0.0, 0.05):  # a flat circle and a helix (Z linear in the angle)
        pts = np.column_stack([2 + np.cos(t), -1 + np.sin(t), 0.3 + pitch * t])
        blocks = fit_blocks(pts, 1.01 * sagitta)
        assert blocks.arcs == 2 and blocks.lines == 0  # two half turns
        assert blocks.bound.max() <= 1.01 * sagitta
        starts = np.vstack([pts[:1], blocks.end[:-1]])
        r0 = np.linalg.norm(starts[:, :2] - blocks.centre, axis=1)
        r1 = np.linalg.norm(blocks.end[:, :2] - blocks.centre, axis=1)
        assert np.all(np.abs(r0 - r1) <= 1e-9 * r0)
        assert np.allclose(blocks.centre, [2, -1], atol=1e-9)
        assert np.all(blocks.ccw)
        check_hausdorff(pts, blocks, 3e-4)
        rev = fit_blocks(pts[::-1], 1.01 * sagitta)
        assert rev.arcs == 2 and not rev.ccw.any()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10 ** 6), st.floats(1e-3, 5e-2), st.floats(0.0, 0.3))
def test_proven_bound_holds_on_random_wiggly_paths(seed, tol, climb):
    """Random noisy arcs, spirals and zig-zags with Z wobble: the sampled Hausdorff
    distance never exceeds the closed-form bound (so never the tolerance)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 60))
    t = np.sort(rng.uniform(0, rng.uniform(0.2, 3.0), n))
    radius = rng.uniform(0.2, 1.5) * (1 + rng.uniform(0, 0.5) * t / t.max())
    pts = np.column_stack([radius * np.cos(t), radius * np.sin(t), climb * t])
    pts += rng.normal(scale=tol * rng.uniform(0, 1.5), size=pts.shape)
    blocks = fit_blocks(pts, tol)
    assert np.all(blocks.bound <= tol)
    assert np.array_equal(blocks.end[-1], pts[-1])
    check_hausdorff(pts, blocks, tol / 20)


def ring_path():
    """A hand-made toolpath in metres: rapid, plunge, a circle of radius 5 mm at z 2 mm
    (vertices on the circle), a line, a helical ramp of half a turn down 1 mm."""
    t = np.linspace(0, 2 * np.pi, 73)
    ring = np.column_stack([0.01 + 0.005 * np.cos(t), 0.01 + 0.005 * np.sin(t),
                            np.full_like(t, 0.002)])
    s = np.linspace(0, np.pi, 37)
    helix = np.column_stack([0.022 + 0.005 * np.cos(np.pi + s),
                             0.01 + 0.005 * np.sin(np.pi + s), 0.002 - 0.001 * s / np.pi])
    helix = np.vstack([ring[-1:], helix])  # a line to the helix' start, then the helix
    top = np.array([0.015, 0.01, 0.006])
    moves = [Move("rapid", [top, top]), Move("plunge", [top, ring[0]]), Move("cut", ring),
             Move("cut", helix), Move("retract", [helix[-1], helix[-1] * [1, 1, 0] + [0, 0, 0.006]])]
    return Toolpath(moves, 0.006, 1.2, 0.3, 12.0, {"chord_tol": 1e-5})


@pytest.mark.parametrize("dialect", DIALECTS)
def test_golden_with_arcs(dialect):
    stock = (np.array([0.0, 0.0, -0.001]), np.array([0.03, 0.02, 0.004]))
    text = gcode(ring_path(), dialect=dialect, units="mm", arcs=True, origin="stock-corner",
                 stock=stock)
    golden = GOLDEN / f"ring_{dialect}_mm_arcs.ngc"
    if not golden.exists():  # first run writes the file; it is then reviewed and committed
        golden.write_text(text)
    assert text == golden.read_text()
    assert text.arcs == 3 and text.lines == 2  # 2 half circles, the helix; plunge, line
    assert "G2" in text or "G3" in text


def arc_gap(m, q):
    """Distance of the points q to the re-read arc ``m``'s point at their angle (Z linear
    in the angle), or to its nearer end when the angle is outside the sweep."""
    c = m.centre
    a0 = np.arctan2(*(m.start[:2] - c)[::-1])
    a1 = np.arctan2(*(m.end[:2] - c)[::-1])
    sense = 1.0 if m.mode == 3 else -1.0
    sweep = (sense * (a1 - a0)) % (2 * np.pi)
    r = np.linalg.norm(m.start[:2] - c)
    phi = (sense * (np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]) - a0)) % (2 * np.pi)
    inside = phi <= sweep
    ang = a0 + sense * np.minimum(phi, sweep)
    z = m.start[2] + np.minimum(phi, sweep) / sweep * (m.end[2] - m.start[2])
    on_arc = np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang), z])
    to_arc = np.linalg.norm(q - on_arc, axis=1)
    to_ends = np.minimum(np.linalg.norm(q - m.start, axis=1), np.linalg.norm(q - m.end, axis=1))
    return np.where(inside, to_arc, to_ends)


@pytest.fixture(scope="module")
def wavy_path():
    passes, info = finishing_passes([wavy_issue()], 0.03, spacing=0.04, chord_tol=2e-4)
    return order_passes(passes, info, feed=1.0, plunge_feed=0.5)


@pytest.fixture(scope="module")
def sphere_path():
    passes, info = finishing_passes([sphere_patch()], 0.05, spacing=0.05, direction="v",
                                    chord_tol=1e-4)
    return order_passes(passes, info)


@pytest.mark.parametrize("case", ["wavy_path", "sphere_path"])
def test_arc_program_matches_the_line_program(case, request):
    tp = request.getfixturevalue(case)
    chord_mm = tp.info["chord_tol"] * 1000.0
    lines = gcode(tp, units="mm")
    arcs = gcode(tp, units="mm", arcs=True)
    print(f"{case}: {lines.blocks} blocks line-only, {arcs.blocks} with arcs "
          f"({arcs.arcs} arcs, {arcs.lines} lines, {arcs.rapids} rapids)")
    assert arcs.blocks < lines.blocks and lines.arcs == 0
    assert arcs.arcs > 0
    _, m_lines = read_motions(lines)
    to_mm, m_arcs = read_motions(arcs)
    assert to_mm == 1.0
    step = chord_mm / 10  # the sampling gap, allowed on top of the tolerance
    line_path = np.vstack([m_lines[0].start] + [m.end for m in m_lines])
    # every block of the arc program ends on a vertex of the line program, in order:
    # compare each block with the run of line vertices it replaces, both ways
    k, worst = 0, 0.0
    for m in m_arcs:
        j = k
        while not np.array_equal(line_path[j], m.end):
            j += 1
        run = line_path[k:j + 1]
        assert np.array_equal(run[0], m.start)
        if m.mode in (2, 3) or j > k + 1:
            there = distance_to_polyline(m.points(step), run).max()
            # back: each of the run's samples to the block: the exact distance to a line,
            # or to the arc's point at the same angle about the centre (its end beyond
            # the sweep), an upper estimate
            q = dense(run, step)
            back = np.max(arc_gap(m, q)) if m.mode in (2, 3) else \
                distance_to_polyline(q, np.array([m.start, m.end])).max()
            worst = max(worst, there, back)
        k = j
    assert k == len(line_path) - 1
    assert worst <= chord_mm + step / 2, (worst, chord_mm)  # + the samples' gap
    print(f"largest distance between the programs: {worst:.5g} mm (chord {chord_mm:g} mm)")
    # (the first block starts where the machine happens to be: not the program's)
    arc_path = np.vstack([m.points(step * 100) for m in m_arcs[1:]])
    # every arc's printed ends are on one circle up to the printing (5e-5 mm per word)
    for m in m_arcs:
        if m.mode in (2, 3):
            r0 = np.linalg.norm(m.start[:2] - m.centre)
            r1 = np.linalg.norm(m.end[:2] - m.centre)
            assert abs(r0 - r1) <= 2e-4, (r0, r1)
            a0 = np.arctan2(*(m.start[:2] - m.centre)[::-1])
            a1 = np.arctan2(*(m.end[:2] - m.centre)[::-1])
            sweep = (a1 - a0) % (2 * np.pi) if m.mode == 3 else (a0 - a1) % (2 * np.pi)
            assert 0 < sweep <= np.pi * (1 + 1e-6)  # the sense the writer meant
    # inside the stock box, rapids at the safe height
    lo, hi = stock_box([wavy_issue() if case == "wavy_path" else sphere_patch()],
                       tp.info["radius"])
    arc_path_m = arc_path / 1000.0
    assert np.all(arc_path_m[:, :2] >= lo[:2] - 1e-7) and np.all(arc_path_m[:, :2] <= hi[:2] + 1e-7)
    assert np.all(arc_path_m[:, 2] <= tp.safe_height + 1e-7)
    assert np.all(arc_path_m[:, 2] >= lo[2] - tp.info["radius"])
    for m in m_arcs[1:]:
        if m.mode == 0:
            assert m.end[2] >= tp.safe_height * 1000 - 1e-4
            if np.any(m.end[:2] != m.start[:2]):
                assert m.start[2] >= tp.safe_height * 1000 - 1e-4


def test_origin_presets_shift_coordinates_exactly():
    tp = ring_path()
    stock = (np.array([-0.01, -0.02, -0.001]), np.array([0.03, 0.04, 0.004]))
    _, world = read_motions(gcode(tp, arcs=True, stock=stock))
    for name, origin_mm in (("stock-corner", [-10.0, -20.0, 4.0]),
                            ("stock-center", [10.0, 10.0, 4.0]),
                            ((0.001, 0.002, 0.003), [1.0, 2.0, 3.0])):
        text = gcode(tp, arcs=True, origin=name, stock=stock)
        assert "work origin" in text.splitlines()[2].lower()
        _, shifted = read_motions(text)
        assert len(shifted) == len(world)
        for a, b in zip(world, shifted):
            assert a.mode == b.mode
            assert np.allclose(b.end + origin_mm, a.end, rtol=0, atol=1e-9)
            if a.mode in (2, 3):
                assert np.allclose(b.centre + origin_mm[:2], a.centre, rtol=0, atol=1e-9)
    assert np.allclose(work_origin("stock-center", stock)[0], [0.01, 0.01, 0.004], rtol=0,
                       atol=1e-15)


@pytest.mark.parametrize("kwargs, word", [
    (dict(origin="table"), "origin"), (dict(origin=(1.0, 2.0)), "origin"),
    (dict(origin="stock-corner"), "stock"), (dict(arcs=True, arc_tolerance=0.0), "arc tolerance"),
    (dict(arcs=True, arc_tolerance=1e-9), "arc tolerance")])
def test_bad_program_options_name_the_parameter(kwargs, word):
    tp = ring_path()
    with pytest.raises(ValueError, match=word):
        gcode(tp, **kwargs)


def test_arc_program_keeps_the_ball_off_the_wavy_surface(wavy_path):
    """Gouge check of the arc program: every re-read feed block (arcs sampled) keeps the
    ball centre at ≥ r − (offset bound + chord + arc tolerance) from the surface: the
    arcs are within the arc tolerance of the lines, which are within the chord
    tolerance of the exact tool path."""
    from tests.helpers.surface_distance import surface_distance

    tp = wavy_path
    info = tp.info
    text = gcode(tp, units="mm", arcs=True)
    _, motions = read_motions(text)
    feed = [m for m in motions[1:] if m.mode in (1, 2, 3)]
    pts = np.vstack([m.points(2.0) for m in feed]) / 1000.0  # 2 mm apart, in metres
    dist = surface_distance(wavy_issue(), pts + [0.0, 0.0, info["radius"]])
    allowed = info["radius"] - (info["offset_bound"] + 2 * info["chord_tol"]) - 2e-7
    assert dist.min() >= allowed, (dist.min(), allowed)
