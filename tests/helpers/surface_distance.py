"""Distance from points to a surface for the toolpath tests (an oracle: a dense grid for
the start, Gauss-Newton on the foot point)."""
import numpy as np


def surface_distance(surface, points):
    """Distance from points to the surface: nearest of a 41x41 grid, then Gauss-Newton
    on the foot point (clamped to the domain)."""
    (u0, u1), (v0, v1) = surface.domain
    us, vs = np.linspace(u0, u1, 41), np.linspace(v0, v1, 41)
    grid = surface.grid(us, vs).reshape(-1, 3)
    U, V = np.meshgrid(us, vs, indexing="ij")
    U, V = U.ravel(), V.ravel()
    best = np.empty(len(points), int)
    for chunk in np.array_split(np.arange(len(points)), max(1, len(points) // 2000)):
        d = ((points[chunk, None, :] - grid[None]) ** 2).sum(-1)
        best[chunk] = d.argmin(1)
    u, v = U[best], V[best]
    Su, Sv = surface.derivative(0), surface.derivative(1)
    for _ in range(20):
        r = surface(u, v) - points
        a, b = Su(u, v), Sv(u, v)
        J = np.stack([a, b], -1)  # (n, 3, 2)
        JTJ = np.einsum("nki,nkj->nij", J, J) + 1e-15 * np.eye(2)
        step = np.linalg.solve(JTJ, np.einsum("nki,nk->ni", J, r)[..., None])[..., 0]
        u = np.clip(u - step[:, 0], u0, u1)
        v = np.clip(v - step[:, 1], v0, v1)
    return np.linalg.norm(surface(u, v) - points, axis=1)
