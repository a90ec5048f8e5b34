"""Height-map simulation of ball-end toolpaths: the exact capsule bottom against a dense
sweep of the ball, a plane's scallop against the closed form, a lowered path reported as
a gouge of its depth, and scallop mode on the wavy surface and a sphere patch leaving at
most h (+ chord and grid tolerance) over the milled area, without gouges."""
import numpy as np
import pytest

from core.spline import Spline
from core.toolpath import finishing_passes, order_passes
from core.toolpath.simulation import capsule_bottom, mill, simulate
from tests.helpers.toolpath_surfaces import sphere_patch, wavy_issue


def test_capsule_bottom_is_the_swept_ball():
    rng = np.random.default_rng(3)
    r = 0.3
    for _ in range(5):
        a, b = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        X, Y = rng.uniform(-1.3, 1.3, (2, 1500))
        exact = capsule_bottom(X, Y, a, b, r)
        t = np.linspace(0.0, 1.0, 4001)[:, None]
        c = a + t * (b - a)  # (T, 3) ball centres
        rho2 = (X[None] - c[:, :1]) ** 2 + (Y[None] - c[:, 1:2]) ** 2
        with np.errstate(invalid="ignore"):
            z = np.where(rho2 <= r * r, c[:, 2:] - np.sqrt(r * r - rho2), np.inf)
        swept = z.min(axis=0)
        hit = np.isfinite(swept)
        assert np.array_equal(np.isfinite(exact)[hit], hit[hit])
        # the dense sweep only ever lies above the exact envelope, and close to it
        assert np.all(exact[hit] <= swept[hit] + 1e-12)
        assert np.abs(exact[hit] - swept[hit]).max() < 2e-4  # (sweep step)² / 8r + ...


def plane(z=0.0, size=0.2):
    k = np.array([0, 0, 1, 1.0])
    x = np.array([0.0, size])
    X, Y = np.meshgrid(x, x, indexing="ij")
    return Spline([k, k.copy()], np.stack([X, Y, np.full_like(X, z)], -1))


def test_plane_scallop_and_gouge():
    r, delta, cell = 0.02, 0.02, 5e-4
    s = plane()
    passes, info = finishing_passes([s], r, spacing=delta, direction="u", chord_tol=1e-5)
    tp = order_passes(passes, info)
    sim = simulate(tp, [s], cell)
    spacing = info["max_spacing"]  # uniform on a plane
    h = r - np.sqrt(r * r - spacing * spacing / 4)
    slope = (spacing / 2) / np.sqrt(r * r - spacing * spacing / 4)  # flank at the cusp
    assert h - slope * cell - sim.grid_tolerance <= sim.max_scallop <= h + sim.grid_tolerance
    assert sim.max_gouge <= info["offset_bound"] + 1e-12 and sim.gouge_share == 0.0
    assert sim.milled.sum() > 0.9 * np.isfinite(sim.design).sum()
    # the same path 0.004 lower: a gouge of that depth everywhere the ball touched
    for m in tp.moves:
        m.points = m.points - [0.0, 0.0, 0.004]
    low = simulate(tp, [s], cell)
    assert low.max_gouge == pytest.approx(0.004, abs=info["offset_bound"] + 1e-9)
    assert low.gouge_share > 0.05


def test_mill_lowers_only_under_the_ball():
    xs = ys = np.linspace(-1, 1, 81)
    height = np.zeros((81, 81))
    mill(height, xs, ys, 0.025, np.array([[0.0, 0.0, -0.1]]), 0.2)
    X, Y = np.meshgrid(xs, ys)
    inside = X ** 2 + Y ** 2 < 0.2 ** 2 - 0.1 ** 2 - 0.02  # ball below z = 0 there
    assert np.all(height[inside] < 0) and np.all(height[X ** 2 + Y ** 2 > 0.2 ** 2] == 0)
    assert height.min() == pytest.approx(-0.1)


@pytest.mark.parametrize("name, surface, radius, scallop, cell", [
    ("wavy", wavy_issue(), 0.03, 0.003, 0.004),
    ("sphere", sphere_patch(), 0.05, 0.002, 0.004),
])
def test_scallop_mode_holds_on_the_simulated_stock(name, surface, radius, scallop, cell):
    passes, info = finishing_passes([surface], radius, scallop=scallop, chord_tol=1e-4)
    tp = order_passes(passes, info)
    sim = simulate(tp, [surface], cell)
    tolerance = info["chord_tol"] + sim.grid_tolerance
    assert sim.max_scallop <= scallop + tolerance, (name, sim)
    assert sim.max_scallop >= 0.4 * scallop  # the simulation sees the scallops
    assert sim.max_gouge <= info["offset_bound"] + tolerance, (name, sim)
    assert sim.gouge_share == 0.0
    assert sim.milled.sum() > 0.5 * np.isfinite(sim.design).sum()


def test_bad_cell():
    s = plane()
    passes, info = finishing_passes([s], 0.02, spacing=0.02)
    with pytest.raises(ValueError, match="cell"):
        simulate(order_passes(passes, info), [s], 0.0)


def test_smooth_pieces_repairs_rounding_and_splits_creases():
    from core import samples
    from core.offset import offset
    from core.toolpath import smooth_pieces

    bezier = samples.wavy_surface().to_bezier()  # C0 knots everywhere, smooth surface
    rounded = bezier.with_coefs(bezier.coefs.astype(np.float32).astype(float))  # Blender data
    (whole,), moved = smooth_pieces(rounded)
    assert 0 < moved <= 1e-6 * np.abs(rounded.coefs).max()
    u, v = np.random.default_rng(1).random((2, 500))
    assert np.abs(whole(u, v) - rounded(u, v)).max() <= moved
    offset(whole, 0.1, 1e-3)
    with pytest.raises(ValueError, match="crease"):  # what the rounding alone would do
        offset(rounded, 0.1, 1e-3)
    # a real crease: a roof of two planes joined C0 along u = 0.5
    k = np.array([0, 0, 0, 0.5, 0.5, 1, 1, 1.0])
    x = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    X, Y = np.meshgrid(x, np.array([0.0, 0.5, 1.0]), indexing="ij")
    roof = Spline([k, np.array([0, 0, 0, 1, 1, 1.0])],
                  np.stack([X, Y, 0.3 - 0.6 * np.abs(X - 0.5)], -1))
    pieces, moved = smooth_pieces(roof)
    assert len(pieces) == 2 and moved == 0.0
    assert [p.domain[0] for p in pieces] == [(0.0, 0.5), (0.5, 1.0)]
    uu = 0.5 * u
    assert np.allclose(pieces[0](uu, v), roof(uu, v)) and np.allclose(pieces[1](uu + 0.5, v),
                                                                     roof(uu + 0.5, v))
