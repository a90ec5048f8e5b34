"""The drop-cutter of the manufacturing offset (core.toolpath.dropcutter) against analytic
cases: a ball on a plane, on an edge, on a vertex, on a sphere mesh; the cheap
``blocked`` test agrees with the exact heights."""
import numpy as np
import pytest

from core.toolpath.dropcutter import MeshGrid, blocked, drop_heights

RHO = 0.3


def test_ball_on_tilted_plane():
    tri = np.array([[[-5, -5, -2.5], [5, -5, 2.5], [5, 5, 2.5]],
                    [[-5, -5, -2.5], [5, 5, 2.5], [-5, 5, -2.5]]], float)
    xy = np.random.default_rng(1).uniform(-3, 3, (200, 2))
    z = drop_heights(MeshGrid(tri, RHO), xy, RHO)
    # the centre sits ρ along the unit normal (−0.5, 0, 1)/√1.25 above the plane z = x/2
    np.testing.assert_allclose(z, 0.5 * xy[:, 0] + RHO * np.sqrt(1.25), atol=1e-12)


def test_ball_on_edge():
    # a ridge along x at z = 0 whose facet falls steeply towards −y
    tri = np.array([[[-5, 0, 0], [5, 0, 0], [0, -1, -10]]], float)
    y = np.linspace(0.0, 0.999 * RHO, 50)
    xy = np.stack([np.zeros_like(y), y], 1)
    z = drop_heights(MeshGrid(tri, RHO), xy, RHO)
    np.testing.assert_allclose(z, np.sqrt(RHO ** 2 - y ** 2), atol=1e-12)
    assert drop_heights(MeshGrid(tri, RHO), [[0.0, 1.01 * RHO]], RHO)[0] == -np.inf


def test_ball_on_vertex():
    # a needle with its tip at the origin, falling steeply towards −x
    tri = np.array([[[0, 0, 0], [-1, -0.1, -10], [-1, 0.1, -10]]], float)
    d = np.linspace(0.0, 0.999 * RHO, 50)
    theta = np.linspace(-1.2, 1.2, 50)
    xy = np.stack([d * np.cos(theta), d * np.sin(theta)], 1)
    z = drop_heights(MeshGrid(tri, RHO), xy, RHO)
    np.testing.assert_allclose(z, np.sqrt(RHO ** 2 - d ** 2), atol=1e-12)


def sphere_mesh(radius, n=48):
    """A latitude-longitude triangulation with vertices on the sphere (inside it) and
    its sagitta bound: every sphere point is within ``sag`` of the mesh."""
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, 2 * n + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    V = radius * np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1)
    a, b, c, d = V[:-1, :-1], V[1:, :-1], V[1:, 1:], V[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3),
                           np.stack([a, c, d], -2).reshape(-1, 3, 3)])
    # a triangle of angular size h spans at most a cap of angular radius h (chord ≤ R h):
    # the sagitta R (1 − cos h) bounds the gap
    h = np.pi / n * np.sqrt(2)
    return tris, radius * (1 - np.cos(h))


def test_ball_on_sphere_mesh():
    R = 1.0
    tris, sag = sphere_mesh(R)
    d = np.random.default_rng(2).uniform(0, R + 0.9 * RHO, 400)
    a = np.random.default_rng(3).uniform(0, 2 * np.pi, 400)
    xy = np.stack([d * np.cos(a), d * np.sin(a)], 1)
    z = drop_heights(MeshGrid(tris, RHO), xy, RHO)
    exact = np.sqrt((R + RHO) ** 2 - d ** 2)  # the true sphere
    lower = np.sqrt(np.clip((R + RHO - sag) ** 2 - d ** 2, 0, None))
    assert (z <= exact + 1e-12).all()  # the mesh lies inside the sphere
    assert (z >= lower - 1e-12).all()  # and within the sagitta of it
    assert sag < 0.01


@pytest.mark.parametrize("seed", [0, 1])
def test_blocked_agrees_with_heights(seed):
    tris, _ = sphere_mesh(1.0, 24)
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.4, 1.4, (3000, 2))
    grid = MeshGrid(tris, RHO)
    zd = drop_heights(grid, xy, RHO)
    z = np.where(np.isfinite(zd), zd, 0.0) + rng.uniform(-0.05, 0.05, len(xy))
    np.testing.assert_array_equal(blocked(grid, xy, z, RHO), z < zd)
    # a smaller ball than the grid's reach is allowed, a larger one is refused
    assert blocked(grid, xy, z, 0.5 * RHO).sum() <= (z < zd).sum()
    with pytest.raises(ValueError, match="radius"):
        blocked(grid, xy, z, 2 * RHO)


def test_bad_triangles():
    with pytest.raises(ValueError, match="triangles"):
        MeshGrid(np.zeros((0, 3, 3)), 0.1)
    with pytest.raises(ValueError, match="reach"):
        MeshGrid(np.ones((1, 3, 3)), 0.0)
