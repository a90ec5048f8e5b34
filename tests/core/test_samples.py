"""The bundled samples: Newell's teapot read from samples/teapot.txt and the wavy surface."""
import itertools

import numpy as np
import pytest

from core import Spline, samples


def test_teapot_has_32_bicubic_patches():
    patches = samples.teapot_patches()
    assert len(patches) == 32
    assert all(p.shape == (4, 4, 3) for p in patches)
    splines = samples.teapot()
    assert len(splines) == 32
    assert all(isinstance(s, Spline) for s in splines)
    assert all(s.orders == (4, 4) and s.shape == (4, 4) and s.is_clamped() for s in splines)


def test_teapot_known_points():
    patches = samples.teapot_patches()
    # rim patch 1, corners are points 1, 4, 13, 16 of the file
    np.testing.assert_array_equal(patches[0][0, 0], [1.4, 0.0, 2.4])
    np.testing.assert_array_equal(patches[0][0, 3], [0.0, -1.4, 2.4])
    np.testing.assert_array_equal(patches[0][3, 0], [1.5, 0.0, 2.4])
    np.testing.assert_array_equal(patches[0][3, 3], [0.0, -1.5, 2.4])
    # lid tip (point 204) and bottom centre (point 270) are degenerate patch rows
    np.testing.assert_array_equal(patches[20][0], np.tile([0.0, 0.0, 3.15], (4, 1)))
    np.testing.assert_array_equal(patches[28][0], np.zeros((4, 3)))
    lo = np.min([p.reshape(-1, 3).min(axis=0) for p in patches], axis=0)
    hi = np.max([p.reshape(-1, 3).max(axis=0) for p in patches], axis=0)
    np.testing.assert_allclose(lo, [-3.0, -2.0, 0.0])
    np.testing.assert_allclose(hi, [3.525, 2.0, 3.15])


def test_teapot_splines_interpolate_their_corners():
    for ctrl, spline in zip(samples.teapot_patches(), samples.teapot()):
        corners = spline.grid(np.array([0.0, 1.0]), np.array([0.0, 1.0]))
        # v runs against the file's order (outward normals)
        np.testing.assert_allclose(corners, ctrl[[0, -1]][:, [-1, 0]], atol=1e-12)


def test_teapot_normals_point_outwards():
    """S_u × S_v points out: the tessellation of all patches encloses a positive volume
    (divergence theorem, V = 1/3 ∮ p·n dA, summed over triangles)."""
    t = np.linspace(0.0, 1.0, 41)
    volume = 0.0
    for spline in samples.teapot():
        p = spline.grid(t, t)
        a, b, c, d = p[:-1, :-1], p[1:, :-1], p[1:, 1:], p[:-1, 1:]
        for x, y, z in ((a, b, c), (a, c, d)):  # b - a along u, d - a along v
            volume += np.einsum("...i,...i", x, np.cross(y, z)).sum() / 6.0
    assert volume == pytest.approx(25.92, rel=1e-2)


def _boundary_edges(ctrl):
    """The four boundary control polygons (4, 3) of a patch with their parameter lines."""
    return {
        "u0": ctrl[0, :], "u1": ctrl[-1, :], "v0": ctrl[:, 0], "v1": ctrl[:, -1],
    }


def _edge_params(name, t):
    fixed = np.zeros_like(t) if name.endswith("0") else np.ones_like(t)
    return (fixed, t) if name.startswith("u") else (t, fixed)


def test_teapot_patches_meet_along_shared_edges():
    splines = samples.teapot()
    patches = [s.coefs for s in splines]  # the nets as oriented for the splines
    t = np.linspace(0.0, 1.0, 9)
    shared = 0
    touching = set()
    for (a, pa), (b, pb) in itertools.combinations(enumerate(patches), 2):
        for name_a, edge_a in _boundary_edges(pa).items():
            if np.ptp(edge_a, axis=0).max() == 0:
                continue  # degenerate edge (lid tip, bottom centre)
            for name_b, edge_b in _boundary_edges(pb).items():
                same = np.array_equal(edge_a, edge_b)
                flipped = np.array_equal(edge_a, edge_b[::-1])
                if not (same or flipped):
                    continue
                curve_a = splines[a](*_edge_params(name_a, t))
                curve_b = splines[b](*_edge_params(name_b, t[::-1] if flipped and not same else t))
                np.testing.assert_allclose(curve_a, curve_b, atol=1e-12)
                shared += 1
                touching.update((a, b))
    assert touching == set(range(32)), "every patch shares an edge with another"
    assert shared == 52  # edges shared by two patches in Newell's data


def test_wavy_surface_shape_and_knots():
    s = samples.wavy_surface()
    assert s.shape == (10, 10) and s.orders == (4, 4) and s.dim == 3 and not s.rational
    assert s.domain == ((0.0, 1.0), (0.0, 1.0))
    for knots in s.knots:
        interior = knots[4:-4]
        assert len(interior) == 6
        assert np.ptp(np.diff(np.concatenate([[0.0], interior, [1.0]]))) > 0.05, "non-uniform"
    assert not np.array_equal(s.knots[0], s.knots[1])


def test_wavy_surface_is_a_graph_over_the_square():
    s = samples.wavy_surface()
    us = np.linspace(0.0, 1.0, 41)
    pts = s.grid(us, us)
    # x, y linear in (u, v): control points sit on the Greville abscissae
    np.testing.assert_allclose(pts[..., 0], (4.0 * us - 2.0)[:, None] * np.ones(41), atol=1e-12)
    np.testing.assert_allclose(pts[..., 1], (4.0 * us - 2.0)[None, :] * np.ones((41, 1)), atol=1e-12)
    z = pts[..., 2]
    assert np.ptp(z) > 1.0, "non-trivial waves"


@pytest.mark.parametrize("us, vs", [(np.linspace(0.0, 1.0, 121), np.linspace(0.0, 1.0, 121))])
def test_wavy_surface_has_a_saddle_and_bumps(us, vs):
    """Discrete Hessian of z(x, y): both signs of its determinant occur (saddle-shaped
    and bump-shaped regions), so curvature analysis has something to show."""
    z = samples.wavy_surface().grid(us, vs)[..., 2]
    h = 4.0 / (len(us) - 1)
    zxx = (z[2:, 1:-1] - 2 * z[1:-1, 1:-1] + z[:-2, 1:-1]) / h ** 2
    zyy = (z[1:-1, 2:] - 2 * z[1:-1, 1:-1] + z[1:-1, :-2]) / h ** 2
    zxy = (z[2:, 2:] - z[2:, :-2] - z[:-2, 2:] + z[:-2, :-2]) / (4 * h ** 2)
    det = zxx * zyy - zxy ** 2
    assert (det < -0.05).mean() > 0.1, "hyperbolic (saddle) region"
    assert (det > 0.05).mean() > 0.05, "elliptic (bump) region"
    # an interior local maximum (the bump) and an interior local minimum (the dimple)
    inner = z[1:-1, 1:-1]
    neighbours = np.stack([z[2:, 1:-1], z[:-2, 1:-1], z[1:-1, 2:], z[1:-1, :-2]])
    assert np.any(inner > neighbours.max(axis=0))
    assert np.any(inner < neighbours.min(axis=0))
