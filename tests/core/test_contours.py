"""core.contours, core.plane_contours, core.sign_regions: level sets of scalar surfaces with
exactly known answers (circles, ellipses, saddles, a lemniscate, flat patches)."""
import math
from core.budget import work_budget

import numpy as np
import pytest

from core import Spline, basis, contours, plane_contours, sign_regions, zeros


# ------------------------------------------------------------------------ helpers
def power_to_bernstein(a, lo, hi):
    """Bernstein coefficients on [lo, hi] of sum a_i u^i (exact conversion)."""
    n = len(a) - 1
    b = np.zeros(n + 1)  # coefficients in t, u = lo + (hi - lo) t
    for i, ai in enumerate(a):
        for j in range(i + 1):
            b[j] += ai * math.comb(i, j) * lo ** (i - j) * (hi - lo) ** j
    return np.array([sum(math.comb(k, j) / math.comb(n, j) * b[j] for j in range(k + 1))
                     for k in range(n + 1)])


def polynomial_patch(A, box):
    """Tensor-product Bezier patch of f(u, v) = sum A[i, j] u^i v^j on box."""
    A = np.asarray(A, dtype=float)
    u0, u1, v0, v1 = box
    Mu = np.array([power_to_bernstein(np.eye(A.shape[0])[i], u0, u1) for i in range(A.shape[0])])
    Mv = np.array([power_to_bernstein(np.eye(A.shape[1])[j], v0, v1) for j in range(A.shape[1])])
    k0, k1 = A.shape
    knots = [np.r_[np.full(k0, u0), np.full(k0, u1)], np.r_[np.full(k1, v0), np.full(k1, v1)]]
    return Spline(knots, Mu.T @ A @ Mv)


def ellipse(a, b, ca, cb, r, box=(0, 1, 0, 1)):
    """f = ((u-ca)/a)^2 + ((v-cb)/b)^2 - r^2 as a biquadratic patch."""
    A = np.zeros((3, 3))
    A[2, 0], A[1, 0] = 1 / a ** 2, -2 * ca / a ** 2
    A[0, 2], A[0, 1] = 1 / b ** 2, -2 * cb / b ** 2
    A[0, 0] = (ca / a) ** 2 + (cb / b) ** 2 - r * r
    return polynomial_patch(A, box)


def on_level(s, res, level=0.0, atol=1e-12):
    """Every vertex is on the level set: |f - level| <= atol, or, on a knot line where f
    jumps, the level lies between the values on either side."""
    for p in res.polylines:
        f = s(p[:, 0], p[:, 1])[:, 0]
        off = np.flatnonzero(np.abs(f - level) > atol)
        for i in off:
            d, t = 1e-9, 1e-6  # across the knot line, and along it
            q = p[i] + np.array([[d, 0], [-d, 0], [d, t], [d, -t], [-d, t], [-d, -t],
                                 [0, d], [0, -d], [t, d], [-t, d], [t, -d], [-t, -d]])
            q = np.clip(q, 0.0, 1.0)
            side = s(q[:, 0], q[:, 1])[:, 0] - level
            assert side.min() <= atol and side.max() >= -atol, (p[i], f[i])


def ends_ok(res, box):
    u0, u1, v0, v1 = box
    for p, closed in zip(res.polylines, res.closed):
        if closed:
            assert np.array_equal(p[0], p[-1])
            continue
        for q in (p[0], p[-1]):
            on_box = min(abs(q[0] - u0), abs(q[0] - u1), abs(q[1] - v0), abs(q[1] - v1)) < 1e-12
            on_sing = len(res.singular_points) and np.hypot(
                *(res.singular_points - q).T).min() < 1e-12
            assert on_box or on_sing, q


def connected(polylines, tol=0.0):
    """Number of connected components of the union of polylines (shared vertices)."""
    n = len(polylines)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i
    for i in range(n):
        for j in range(i + 1, n):
            d = np.hypot(polylines[i][:, None, 0] - polylines[j][None, :, 0],
                         polylines[i][:, None, 1] - polylines[j][None, :, 1])
            if d.min() <= tol:
                parent[find(i)] = find(j)
    return len({find(i) for i in range(n)})


def random_spline(rng, order, pieces, mult=1, rational=False):
    interior = np.repeat(np.sort(rng.uniform(0.1, 0.9, pieces - 1)), mult)
    k = basis.clamped_knots(0.0, 1.0, order, interior)
    n = len(k) - order
    c = rng.normal(size=(n, n))
    if not rational:
        return Spline([k, k], c)
    w = rng.uniform(0.3, 3.0, size=(n, n))
    return Spline([k, k], np.stack([c * w, w], axis=-1), rational=True)


# --------------------------------------------------------------- exact level sets
@pytest.mark.parametrize("a,b,ca,cb,r", [(1, 1, 0.4, 0.55, 0.3), (1, 1, 0.5, 0.5, 0.25),
                                         (1.7, 0.6, 0.47, 0.52, 0.25), (1, 1, 0.9, 0.2, 0.3)])
def test_circles_and_ellipses_on_the_true_curve(a, b, ca, cb, r):
    tol = 1e-6
    s = ellipse(a, b, ca, cb, r)
    res = contours(s, 0.0, tol)
    on_level(s, res)
    ends_ok(res, (0, 1, 0, 1))
    for p in res.polylines:
        # distance to the true ellipse, to first order |f| / |grad f|: 1e-9 is asked
        u, v = (p[:, 0] - ca) / a, (p[:, 1] - cb) / b
        g = np.hypot(2 * u / a, 2 * v / b)
        assert np.all(np.abs(u * u + v * v - r * r) / g <= 1e-9)
    if ca + r < 1 and ca - r > 0 and cb + r < 1 and cb - r > 0 and a == b == 1:
        # a full circle: one closed loop, chords within tol of the arc
        assert len(res.polylines) == 1 and res.closed[0]
        p = res.polylines[0]
        mid = 0.5 * (p[1:] + p[:-1])
        sagitta = r - np.hypot(mid[:, 0] - ca, mid[:, 1] - cb)
        assert sagitta.max() <= tol * (1 + 1e-9)
        disc = sign_regions(s, 0.0, tol).below[0]
        assert abs(disc.area_uv - np.pi * r * r) <= 2 * np.pi * r * tol


def test_tiny_loop_found_where_sampling_misses_it():
    # a loop of diameter 1e-3 centred between the samples of a 200 x 200 grid
    h = 1 / 199
    ca, cb, r = 0.5 * h + 100 * h, 0.5 * h + 73 * h, 5e-4
    s = ellipse(1, 1, ca, cb, r)
    us = np.linspace(0, 1, 200)
    assert np.all(s.grid(us, us)[..., 0] > 0)  # the sampling sees nothing
    res = contours(s, 0.0, 1e-7)
    assert len(res.polylines) == 1 and res.closed[0]
    p = res.polylines[0]
    assert np.abs(np.hypot(p[:, 0] - ca, p[:, 1] - cb) - r).max() <= 1e-12
    on_level(s, res)


@pytest.mark.parametrize("box", [(-1, 1, -1, 1), (-1, 1.3, -0.7, 1), (-0.83, 1.21, -1.1, 0.37)])
def test_saddle_lines_stay_one_connected_set(box):
    # f = u^2 - v^2: the zero set is the two lines u = +-v crossing at the saddle
    A = np.zeros((3, 3))
    A[2, 0], A[0, 2] = 1.0, -1.0
    s = polynomial_patch(A, box)
    res = contours(s, 0.0, 1e-6)
    on_level(s, res, atol=1e-12)
    ends_ok(res, box)
    assert connected(res.polylines) == 1
    verts = np.concatenate(res.polylines)
    assert np.hypot(verts[:, 0], verts[:, 1]).min() <= 1e-12  # through the saddle
    # on the lines to rounding: values within ~1e-13 of the level are the level, at a
    # distance |f| / |grad f| ~ 1e-13 / (2 r), which grows near the saddle
    off = np.abs(np.abs(verts[:, 0]) - np.abs(verts[:, 1]))
    r = np.hypot(verts[:, 0], verts[:, 1])
    assert np.all(off <= np.maximum(1e-12, 1e-13 / np.maximum(r, 1e-300)))
    # four regions, alternately above and below, of the exact areas
    reg = sign_regions(s, 0.0, 1e-6)
    assert len(reg.above) == 2 and len(reg.below) == 2
    u0, u1, v0, v1 = box

    def quadrant_area(sign):
        # area of {u^2 > v^2} (sign 1) or {u^2 < v^2} in the box: for each v the measure
        # of |u| > |v| in [u0, u1] is piecewise linear in v; a fine midpoint rule is exact
        # to ~1e-12 for it
        n = 1_000_000
        v = v0 + (np.arange(n) + 0.5) * (v1 - v0) / n
        meas = np.clip(u1 - np.abs(v), 0, None) + np.clip(-np.abs(v) - u0, 0, None)
        total = meas.sum() * (v1 - v0) / n
        return total if sign > 0 else (u1 - u0) * (v1 - v0) - total
    assert sum(r.area_uv for r in reg.above) == pytest.approx(quadrant_area(1), abs=1e-5)
    assert sum(r.area_uv for r in reg.below) == pytest.approx(quadrant_area(-1), abs=1e-5)


@pytest.mark.parametrize("box", [(-1.3, 1.3, -0.6, 0.6), (-1.3, 1.25, -0.61, 0.57)])
def test_lemniscate_keeps_its_figure_eight(box):
    # Bernoulli's lemniscate (u^2 + v^2)^2 = 2 c^2 (u^2 - v^2), lobes of area c^2 each
    c2 = 0.64
    A = np.zeros((5, 5))
    A[4, 0], A[0, 4], A[2, 2], A[2, 0], A[0, 2] = 1, 1, 2, -2 * c2, 2 * c2
    s = polynomial_patch(A, box)
    res = contours(s, 0.0, 1e-6)
    on_level(s, res, atol=1e-12)
    assert connected(res.polylines) == 1
    assert all(res.closed)
    verts = np.concatenate(res.polylines)
    assert np.hypot(verts[:, 0], verts[:, 1]).min() <= 1e-12  # through the saddle
    reg = sign_regions(s, 0.0, 1e-6)
    lobes = sorted(r.area_uv for r in reg.below)
    assert len(lobes) == 2 and lobes == pytest.approx([c2, c2], abs=1e-5)


@pytest.mark.parametrize("centre", [(0.4321, 0.37), (0.5, 0.37), (0.5, 0.5)])
def test_extremum_at_the_level_is_an_isolated_point(centre):
    """f = (u - a)^2 + (v - b)^2 at level 0: the level set is one point (also where it
    falls on grid lines of the subdivision, which no patch then has to resolve)."""
    s = ellipse(1, 1, *centre, 0.0)
    res = contours(s, 0.0, 1e-6)
    assert len(res.polylines) == 0
    assert res.points.shape == (1, 2) and np.abs(res.points[0] - centre).max() <= 1e-12


def test_degenerate_contact_returns_flagged():
    # f = -(u - v)^2 touches the level along a whole diagonal: the cell budget runs out
    # and says so (the work budget's time limit turns a regression into a hang into a failure)
    A = np.zeros((3, 3))
    A[2, 0], A[1, 1], A[0, 2] = -1.0, 2.0, -1.0
    s = polynomial_patch(A, (0, 1, 0, 1))
    with work_budget(seconds=120):
        res = contours(s, 0.0, 1e-6)
    assert res.depth_limited


def test_flat_patch_is_a_region():
    rng = np.random.default_rng(2)
    knots = basis.uniform_knots(0, 1, 3, 7)  # biquadratic, 5 x 5 pieces
    c = rng.normal(size=(7, 7)) + 0.3
    c[1:4, 2:5] = 0.0  # piece (1, 2) is identically zero, its neighbours touch zero
    s = Spline([knots, knots], c)
    res = contours(s, 0.0, 1e-6)
    assert not res.depth_limited
    assert len(res.flat_regions) == 1
    ring = res.flat_regions[0]
    assert len(ring) == 5 and np.array_equal(ring[0], ring[-1])
    corners = sorted(map(tuple, ring[:-1]))
    assert np.allclose(corners, [(0.2, 0.4), (0.2, 0.6), (0.4, 0.4), (0.4, 0.6)])
    on_level(s, res, atol=1e-12)
    ends_ok(res, (0, 1, 0, 1))
    for p in res.polylines:  # no contour runs through the flat patch's inside
        inside = (p[:, 0] > 0.2 + 1e-9) & (p[:, 0] < 0.4 - 1e-9) & (p[:, 1] > 0.4 + 1e-9) & (
            p[:, 1] < 0.6 - 1e-9)
        assert not inside.any()
    reg = sign_regions(s)
    assert len(reg.flat) == 1 and reg.flat[0].area_uv == pytest.approx(0.04)
    n = 1500
    us = (np.arange(n) + 0.5) / n
    g = s.grid(us, us)[..., 0]
    assert sum(r.area_uv for r in reg.above) == pytest.approx((g > 1e-12).mean(), abs=2e-3)
    assert sum(r.area_uv for r in reg) == pytest.approx(1.0)


# ---------------------------------------------------------- general surfaces
CASES = [(3, 3, 1, False), (4, 4, 1, True), (6, 2, 2, False), (15, 5, 13, False),
         (3, 3, 3, False), (5, 3, 5, True)]


@pytest.mark.parametrize("index", range(len(CASES)))
def test_random_surfaces_match_exact_isolines(index):
    """Crossings of the contours with v-isolines (at parameters no subdivision produces)
    agree with the roots of the isocurve found by core.zeros."""
    order, pieces, mult, rational = CASES[index]
    rng = np.random.default_rng(70 + index)
    s = random_spline(rng, order, pieces, mult, rational)
    level = float(rng.normal(scale=0.2))
    tol = 1e-5
    res = contours(s, level, tol)
    on_level(s, res, level, atol=1e-9)
    ends_ok(res, (0, 1, 0, 1))
    assert not res.depth_limited
    brk = np.unique(s.knots[0])
    for v in rng.uniform(0.01, 0.99, 12):
        iso = s.isocurve(1, v)
        roots = zeros(iso, level).roots
        # where the function jumps across the level at a knot, the contour runs along it
        inner = brk[1:-1]
        left = iso(inner - 1e-12)[:, 0] - level
        right = iso(inner + 1e-12)[:, 0] - level
        jumps = inner[(left > 0) != (right > 0)]
        roots = np.sort(np.r_[roots, jumps[np.abs(left - right)[(left > 0) != (right > 0)] > 1e-6]])
        hits = []
        for p in res.polylines:
            dv = p[:, 1] - v
            i = np.flatnonzero(dv[:-1] * dv[1:] < 0)
            t = dv[i] / (dv[i] - dv[i + 1])
            hits += list(p[i, 0] + t * (p[i + 1, 0] - p[i, 0]))
        hits = np.sort(hits)
        assert len(hits) == len(roots), (v, hits, roots)
        # a chord is within tol of its arc; across the isoline that is tol / sin(angle)
        assert np.all(np.abs(hits - roots) <= 1e-3)


def test_discontinuous_pieces_regions_match_sampling():
    """Knots of full multiplicity: the function jumps across knot lines (a biquadratic
    surface's |L| does); the regions follow the knot lines where the sides disagree."""
    rng = np.random.default_rng(9)
    k = np.r_[[0] * 3, [1 / 3] * 3, [2 / 3] * 3, [1] * 3]
    s = Spline([k, k], rng.normal(size=(9, 9)))
    res = contours(s, 0.0, 1e-6)
    ends_ok(res, (0, 1, 0, 1))
    reg = sign_regions(s, 0.0, 1e-6)
    n = 1800
    us = (np.arange(n) + 0.5) / n
    g = s.grid(us, us)[..., 0]
    assert sum(r.area_uv for r in reg.above) == pytest.approx((g > 0).mean(), abs=2e-3)
    assert sum(r.area_uv for r in reg) == pytest.approx(1.0)
    for r in reg:
        value = s(np.array([r.point[0]]), np.array([r.point[1]]))[0, 0]
        assert (value > 0) == (r.sign > 0)


def test_rational_surface_and_level():
    rng = np.random.default_rng(11)
    s = random_spline(rng, 4, 3, 1, rational=True)
    level = 0.25
    res = contours(s, level, 1e-6)
    on_level(s, res, level, atol=1e-10)
    ends_ok(res, (0, 1, 0, 1))


def test_plane_sections():
    rng = np.random.default_rng(12)
    k = basis.uniform_knots(0, 1, 4, 6)
    X, Y = np.meshgrid(np.linspace(-1, 1, 6), np.linspace(-1, 1, 6), indexing="ij")
    P = np.stack([X, Y, 1 - X ** 2 - Y ** 2 + 0.1 * rng.normal(size=X.shape)], -1)
    w = rng.uniform(0.6, 1.5, (6, 6))
    surf = Spline([k, k], np.concatenate([P * w[..., None], w[..., None]], -1), rational=True)
    plane = (0.3, -0.2, 1.0, -0.2)
    res = plane_contours(surf, plane, 1e-6)
    assert len(res.polylines) >= 1 and len(res.xyz) == len(res.polylines)
    for xyz, uv in zip(res.xyz, res.polylines):
        assert xyz.shape == (len(uv), 3)
        assert np.abs(xyz @ np.array(plane[:3]) + plane[3]).max() <= 1e-12
    with pytest.raises(ValueError, match="3-D"):
        plane_contours(Spline([k, k], np.ones((6, 6, 2))), plane)
    with pytest.raises(ValueError, match="normal"):
        plane_contours(surf, (0, 0, 0, 1))


def test_surface_area_on_geometry():
    a, b, r = 0.4, 0.55, 0.3
    s = ellipse(1, 1, a, b, r)
    # geometry z = u v (bilinear): area element sqrt(1 + u^2 + v^2)
    g = Spline([np.r_[0, 0, 1, 1.], np.r_[0, 0, 1, 1.]],
               np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 1]]], float))
    reg = sign_regions(s, 0.0, 1e-6, geometry=g)
    disc = reg.below[0]
    # reference: polar Gauss quadrature over the exact disc
    x, w = np.polynomial.legendre.leggauss(60)
    rr, ww = 0.5 * r * (x + 1), 0.5 * r * w
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    U = a + rr[:, None] * np.cos(th)
    V = b + rr[:, None] * np.sin(th)
    ref = float(np.sum(ww[:, None] * rr[:, None] * np.sqrt(1 + U * U + V * V)) * 2 * np.pi / 400)
    assert abs(disc.area - ref) <= max(disc.area_error, 1e-9)
    assert disc.area_error <= 1e-5
    total = sum(x.area for x in reg)
    ref_total = 0.0
    gx, gw = np.polynomial.legendre.leggauss(40)
    gu = 0.5 * (gx + 1)
    UU, VV = np.meshgrid(gu, gu, indexing="ij")
    ref_total = float(np.sum(np.outer(gw, gw) * 0.25 * np.sqrt(1 + UU ** 2 + VV ** 2)))
    assert total == pytest.approx(ref_total, abs=1e-5)


def test_bad_input_and_level_outside_range():
    k = basis.uniform_knots(0, 1, 3, 4)
    with pytest.raises(ValueError, match="scalar"):
        contours(Spline([k, k], np.ones((4, 4, 3))))
    with pytest.raises(ValueError, match="surface"):
        contours(Spline([k], np.ones(4)))
    with pytest.raises(ValueError, match="tol"):
        contours(Spline([k, k], np.ones((4, 4))), tol=-1)
    s = random_spline(np.random.default_rng(1), 15, 5, 13)
    res = contours(s, 100.0)
    assert len(res.polylines) == 0 and not res.flat_regions
