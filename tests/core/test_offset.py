"""Offsets with guaranteed error bounds (thesis ch. 3): the bound is valid and tight on
10^5 random samples, the thesis's figures (3.3 circle, 3.5 arcs and lines, 3.7 sphere)
behave as its tables say, and OpenCASCADE's exact offset surface agrees (test-only
oracle)."""
import numpy as np
import pytest

from core import Spline, basis
from core.offset import OffsetError, offset
from core.samples import wavy_surface

SAMPLES = 100_000
R2 = np.sqrt(0.5)


# ------------------------------------------------------------------ geometry
def wavy_cubic():
    """Planar cubic with 10 control points in the unit square (the bench curve)."""
    t = np.linspace(0.0, 1.0, 10)
    ctrl = np.stack([t, 0.3 * np.sin(2 * np.pi * t) + 0.1 * np.cos(5 * t)], axis=1)
    return Spline(basis.uniform_knots(0.0, 1.0, 4, 10), ctrl)


def rational_cubic():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 8)
    ctrl = np.stack([t, 0.25 * np.cos(3 * t) + 0.05 * rng.normal(size=8)], axis=1)
    w = rng.uniform(0.6, 1.8, size=8)
    knots = basis.clamped_knots(0.0, 1.0, 4, [0.2, 0.35, 0.6, 0.8])
    return Spline(knots, np.concatenate([ctrl * w[:, None], w[:, None]], axis=1), True)


def circle():
    """Unit circle of four rational quadratic 90-degree arcs (Fig. 3.3), counter-clockwise."""
    pts = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                    (1, 0)], float)
    w = np.array([1, R2, 1, R2, 1, R2, 1, R2, 1])
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float)
    return Spline(knots, np.concatenate([pts * w[:, None], w[:, None]], axis=1), True)


def arcs_and_lines(radius=0.3, spread=1.0):
    """Fig. 3.5: three 120-degree arcs (rational quadratic, middle weight cos 60°) joined
    tangentially by three lines, counter-clockwise; returns the curve and the centres."""
    centres = [spread * np.array([np.cos(a), np.sin(a)])
               for a in np.radians([90.0, 210.0, 330.0])]
    pts, wts = [], []
    for k, c in enumerate(centres):
        mid = np.radians(90.0 + 120.0 * k)
        a0, a1 = mid - np.radians(60), mid + np.radians(60)
        start = c + radius * np.array([np.cos(a0), np.sin(a0)])
        corner = c + 2 * radius * np.array([np.cos(mid), np.sin(mid)])
        end = c + radius * np.array([np.cos(a1), np.sin(a1)])
        nxt = centres[(k + 1) % 3] + radius * np.array([np.cos(a1), np.sin(a1)])
        if not pts:
            pts.append(start), wts.append(1.0)
        pts += [corner, end, 0.5 * (end + nxt), nxt]
        wts += [0.5, 1.0, 1.0, 1.0]
    pts, wts = np.array(pts), np.array(wts)
    knots = np.concatenate([[0, 0, 0], np.repeat(np.arange(1, 6), 2), [6, 6, 6]]).astype(float)
    curve = Spline(knots, np.concatenate([pts * wts[:, None], wts[:, None]], axis=1), True)
    return curve, centres


def sphere():
    """Unit sphere: a rational biquadratic surface of revolution (poles at v = 0, 1)."""
    cpts = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                     (1, 0)], float)
    cw = np.array([1, R2, 1, R2, 1, R2, 1, R2, 1])
    prof = np.array([(0, -1), (1, -1), (1, 0), (1, 1), (0, 1)], float)  # (radius, z)
    pw = np.array([1, R2, 1, R2, 1])
    ctrl = np.zeros((9, 5, 3))
    ctrl[..., 0] = cpts[:, None, 0] * prof[None, :, 0]
    ctrl[..., 1] = cpts[:, None, 1] * prof[None, :, 0]
    ctrl[..., 2] = prof[None, :, 1]
    w = cw[:, None] * pw[None, :]
    ku = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) / 4
    kv = np.array([0, 0, 0, 1, 1, 2, 2, 2], float) / 2
    return Spline([ku, kv], np.concatenate([ctrl * w[..., None], w[..., None]], -1), True)


def sampled_error(source, off, distance, rng, count=SAMPLES):
    """max |‖O(t) − C(t)‖ − d(t)| over random parameters of the domain."""
    params = [rng.uniform(lo, hi, count) for lo, hi in source.domain]
    gap = np.linalg.norm(off(*params) - source(*params), axis=-1)
    d = distance(*params)[:, 0] if isinstance(distance, Spline) else distance
    return float(np.abs(gap - np.abs(d)).max())


def assert_valid_and_tight(source, off, bound, distance, tol, rng):
    err = sampled_error(source, off, distance, rng)
    assert err <= bound, f"sampled error {err} above the bound {bound}"
    assert bound <= tol
    assert bound <= 2.0 * err, f"bound {bound} not within 2x of the sampled {err}"
    assert off.domain == source.domain
    return err


# ------------------------------------------------------------ bound validity
@pytest.mark.parametrize("method", ["refine", "perturb"])
@pytest.mark.parametrize("make,distance,tol", [
    (wavy_cubic, 0.1, 1e-4),
    (wavy_cubic, -0.05, 1e-5),
    (rational_cubic, 0.08, 1e-4),
])
def test_curve_bound_valid_and_tight(make, distance, tol, method):
    curve = make()
    off, bound = offset(curve, distance, tol, method=method)
    assert off.rational == curve.rational and off.dim == 2
    assert_valid_and_tight(curve, off, bound, distance, tol, np.random.default_rng(1))


def test_perturbation_needs_fewer_points_than_the_c_library():
    """The bench case: IRIT needs 445 points (subdivision) or 195 (adaptive, missing the
    tolerance); both methods here meet it with fewer."""
    curve = wavy_cubic()
    for method, most in (("refine", 194), ("perturb", 60)):
        off, bound = offset(curve, 0.1, 1e-4, method=method)
        assert off.shape[0] <= most and bound <= 1e-4


@pytest.mark.parametrize("method", ["refine", "perturb"])
def test_variable_distance(method):
    """Sec. 3.3: d(t) a scalar spline; ε = ψ − d² and the bound uses the range of d."""
    curve = wavy_cubic()
    dist = Spline(basis.uniform_knots(0.0, 1.0, 3, 5),
                  np.array([0.05, 0.1, 0.15, 0.02, 0.08])[:, None])
    off, bound = offset(curve, dist, 1e-4, method=method)
    assert_valid_and_tight(curve, off, bound, dist, 1e-4, np.random.default_rng(2))


def test_variable_distance_rational_spline_on_a_surface():
    surf = wavy_surface()
    w = np.array([1.0, 2.0, 1.0])
    ctrl = np.array([0.1, 0.3, 0.2])
    coefs = np.stack([ctrl * w, w], axis=-1)
    du = Spline([basis.uniform_knots(0, 1, 3, 3)], coefs, True)
    # d(u, v) = d(u): a tensor product with a constant in v
    dist = Spline([du.knots[0], np.array([0.0, 1.0])], coefs[:, None, :], True)
    off, bound = offset(surf, dist, 4e-3)
    rng = np.random.default_rng(3)
    u, v = rng.random(SAMPLES), rng.random(SAMPLES)
    err = np.abs(np.linalg.norm(off(u, v) - surf(u, v), axis=-1) - dist(u, v)[:, 0]).max()
    assert err <= bound <= 4e-3 and bound <= 2 * err


def test_planar_3d_curve_matches_the_2d_offset():
    curve = wavy_cubic()
    rng = np.random.default_rng(4)
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    if rot[2, 2] < 0:   # keep the plane's normal (rot @ z) pointing to +z
        rot = rot @ np.diag([1.0, -1.0, -1.0])
    lifted = np.concatenate([curve.coefs, np.zeros((10, 1))], axis=1) @ rot.T + [1, 2, 3]
    c3 = Spline(curve.knots, lifted)
    off3, bound3 = offset(c3, 0.1, 1e-4)
    off2, bound2 = offset(curve, 0.1, 1e-4)
    t = rng.random(2000)
    assert np.allclose((off3(t) - c3(t)) @ rot, np.column_stack(
        [off2(t) - curve(t), np.zeros(len(t))]), atol=1e-12)
    assert bound3 == pytest.approx(bound2, rel=1e-9, abs=1e-15)
    # binormal= flips the side
    flip, _ = offset(c3, 0.1, 1e-4, binormal=-(rot @ [0, 0, 1.0]))
    assert np.allclose((flip(t) - c3(t)) @ rot[:, :2], -(off2(t) - curve(t)), atol=1e-12)


# ------------------------------------------------------------------ figures
def test_fig_3_3_circle_is_exact_without_refinement():
    """Perturbation moves only the corner points, along (±a, ±a), and converges to the
    exact offset circle with the same nine control points (Fig. 3.3, 3.4)."""
    c = circle()
    for d in (0.5, -0.25):   # inside and outside of a counter-clockwise circle
        history = []
        off, bound = offset(c, d, 1e-10, method="perturb", history=history)
        assert off.shape == (9,) and np.array_equal(off.knots[0], c.knots[0])
        assert np.allclose(off.weights, c.weights)
        assert bound <= 1e-10
        assert all(h["stage"] != "refine" for h in history)
        steps = [h["bound"] for h in history]
        assert all(b < a for a, b in zip(steps, steps[1:]))  # Fig. 3.4: monotone
        t = np.linspace(0, 4, 20001)
        assert np.abs(np.linalg.norm(off(t), axis=1) - (1 - d)).max() <= 1e-10
        # the joints (the end points of the arcs) have no error from the start
        assert np.allclose(np.linalg.norm(off(np.arange(5.0)), axis=1), 1 - d, atol=1e-15)


def test_fig_3_5_arcs_and_lines_errors_fall_monotonically():
    """Table 3.1: perturbation lowers the error at every step until the tolerance; the
    lines are exact from the start and the arcs converge to exact arcs."""
    curve, centres = arcs_and_lines()
    d = -0.2   # outwards
    history = []
    off, bound = offset(curve, d, 1e-8, method="perturb", history=history)
    steps = [h["bound"] for h in history]
    assert len(steps) >= 6 and steps[0] > 1e-3
    assert all(b < a for a, b in zip(steps, steps[1:]))
    assert off.shape == curve.shape and bound <= 1e-8
    # arcs: at radius 0.5 from their centres
    for k, c in enumerate(centres):
        t = np.linspace(2 * k, 2 * k + 1, 501)
        assert np.abs(np.linalg.norm(off(t) - c, axis=1) - 0.5).max() <= 1e-8
    # lines: the initial offset is already exact there (error zero along the lines)
    first, _ = offset(curve, d, 1.0)   # the plain node-normal offset (bound above 1e-3)
    t = np.linspace(1, 2, 101)
    assert np.abs(np.linalg.norm(first(t) - curve(t), axis=1) - 0.2).max() <= 1e-14


def test_fig_3_7_sphere_perturbation_improves():
    """Table 3.3: on the unit sphere perturbation improves the offset at every step with
    the same control points; here it even converges (the vector move at the nodes)."""
    s = sphere()
    history = []
    off, bound = offset(s, 0.5, 1e-3, method="perturb", history=history)
    steps = [h["bound"] for h in history if h["points"] == 45]
    assert steps[0] > 0.1 and all(b < a for a, b in zip(steps, steps[1:]))
    assert steps[-1] < steps[0] / 4
    assert bound <= 1e-3
    rng = np.random.default_rng(5)
    assert_valid_and_tight(s, off, bound, 0.5, 1e-3, rng)
    plain, plain_bound = offset(s, 0.5, 1e-3, method="refine")
    assert np.prod(off.shape) < np.prod(plain.shape)
    assert_valid_and_tight(s, plain, plain_bound, 0.5, 1e-3, rng)


# ----------------------------------------------------------------- surfaces
@pytest.mark.parametrize("method", ["refine", "perturb"])
def test_surface_bound_valid_and_tight(method):
    s = wavy_surface()
    off, bound = offset(s, 0.2, 4e-3, method=method)
    assert off.dim == 3 and not off.rational
    assert_valid_and_tight(s, off, bound, 0.2, 4e-3, np.random.default_rng(6))


def test_surface_refines_only_the_direction_that_needs_it():
    """An extrusion (straight along v) is refined along u only."""
    curve = wavy_cubic()
    prof = curve.coefs
    ctrl = np.zeros((10, 2, 3))
    ctrl[:, :, 0] = prof[:, None, 0]
    ctrl[:, :, 2] = prof[:, None, 1]
    ctrl[:, 1, 1] = 1.0
    s = Spline([curve.knots[0], np.array([0.0, 0.0, 1.0, 1.0])], ctrl)
    off, bound = offset(s, 0.1, 1e-4)
    assert off.shape[1] == 2 and off.shape[0] > 10
    assert_valid_and_tight(s, off, bound, 0.1, 1e-4, np.random.default_rng(7))


def test_teapot_patches():
    """All 32 Bézier patches of the teapot, poles (lid, bottom) included: valid bounds."""
    from core.samples import teapot
    rng = np.random.default_rng(10)
    for k, patch in enumerate(teapot()):
        off, bound = offset(patch, 0.05, 1e-3, method=("refine", "perturb")[k % 2])
        u, v = rng.random(20_000), rng.random(20_000)
        err = np.abs(np.linalg.norm(off(u, v) - patch(u, v), axis=1) - 0.05).max()
        assert err <= bound <= 1e-3, k


def test_opencascade_exact_offset_surface():
    """OpenCASCADE's Geom_OffsetSurface gives exact offset points: at them our error
    measure agrees, and every sampled offset point lies within tol of the exact offset
    surface."""
    pytest.importorskip("OCP")
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.Geom import Geom_OffsetSurface
    from OCP.gp import gp_Pnt
    from tests.helpers.occ import occ_surface
    s = wavy_surface()
    d, tol = 0.3, 4e-3
    exact = Geom_OffsetSurface(occ_surface(s), d)
    rng = np.random.default_rng(8)
    u, v = rng.uniform(0.01, 0.99, 150), rng.uniform(0.01, 0.99, 150)
    base = s(u, v)
    exact_pts = np.array([_xyz(exact.Value(float(a), float(b))) for a, b in zip(u, v)])
    assert np.abs(np.linalg.norm(exact_pts - base, axis=1) - d).max() <= 1e-12
    h = 1e-6
    normal = np.cross(s(u + h, v) - s(u - h, v), s(u, v + h) - s(u, v - h))
    assert np.all(np.sum((exact_pts - base) * normal, axis=1) > 0)  # same side: S_u x S_v
    for method in ("refine", "perturb"):
        off, bound = offset(s, d, tol, method=method)
        ours = off(u, v)
        gap = np.abs(np.linalg.norm(ours - base, axis=1) - np.linalg.norm(exact_pts - base,
                                                                            axis=1))
        assert gap.max() <= bound
        dist = [GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, p)), exact).LowerDistance()
                for p in ours]
        assert max(dist) <= tol


def _xyz(p):
    return [p.X(), p.Y(), p.Z()]


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("tol", [0.0, -1e-3, float("nan"), "x"])
def test_bad_tolerance(tol):
    with pytest.raises(ValueError, match="tolerance"):
        offset(wavy_cubic(), 0.1, tol)


def test_non_planar_curve_names_the_place():
    c = wavy_cubic()
    ctrl = np.concatenate([c.coefs, np.zeros((10, 1))], axis=1)
    ctrl[6, 2] = 0.05
    with pytest.raises(ValueError, match=r"not planar: control point 6 \(node t=0\.714"):
        offset(Spline(c.knots, ctrl), 0.1, 1e-4)


def test_vanishing_tangent_names_the_parameter():
    knots = np.array([0, 0, 0, 1, 2, 2, 2], float)
    ctrl = np.array([(0, 0), (1, 0), (1, 0), (2, 1)], float)
    with pytest.raises(ValueError, match=r"tangent vanishes at t=1\b"):
        offset(Spline(knots, ctrl), 0.1, 1e-4)


def test_corner_names_the_parameter():
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 2], float)
    ctrl = np.array([(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)], float)
    with pytest.raises(ValueError, match=r"corner at t=1\b"):
        offset(Spline(knots, ctrl), 0.1, 1e-4)


def test_degenerate_surface_normal_names_the_place():
    """S(u, v) = (u², v, u³) on [-1, 1] x [0, 1]: S_u = 0 along u = 0."""
    ku = np.array([-1, -1, -1, -1, 1, 1, 1, 1], float)
    kv = np.array([0, 0, 1, 1], float)
    # power-to-Bernstein on [-1, 1]: x = u², z = u³ at the cubic control points
    x = np.array([1, -1 / 3, -1 / 3, 1])
    z = np.array([-1, 1, -1, 1])
    ctrl = np.zeros((4, 2, 3))
    ctrl[..., 0] = x[:, None]
    ctrl[..., 2] = z[:, None]
    ctrl[:, 1, 1] = 1
    s = Spline([ku, kv], ctrl)
    assert np.allclose(s(np.array([0.5]), np.array([0.3]))[0], [0.25, 0.3, 0.125])
    with pytest.raises(ValueError, match=r"normal S_u x S_v vanishes at \(u, v\)=\(0,"):
        offset(s, 0.1, 1e-3)


def test_surface_crease_names_the_knot_line():
    """A bilinear surface folded along u = 0.5 (C0 knot line): the normal jumps."""
    ku = np.array([0, 0, 0.5, 1, 1], float)
    kv = np.array([0, 0, 1, 1], float)
    ctrl = np.zeros((3, 2, 3))
    ctrl[:, :, 0] = np.array([0, 1, 2])[:, None]
    ctrl[:, :, 1] = np.array([0, 1])[None, :]
    ctrl[1, :, 2] = 0.5
    with pytest.raises(ValueError, match=r"crease along u=0\.5 "):
        offset(Spline([ku, kv], ctrl), 0.1, 1e-3)


def test_sphere_poles_are_not_degenerate():
    off, bound = offset(sphere(), 0.25, 1e-2, method="perturb")
    assert bound <= 1e-2
    assert np.allclose(off(np.array([0.3, 0.3]), np.array([0.0, 1.0])),
                       [[0, 0, -1.25], [0, 0, 1.25]], atol=1e-2)


def test_bad_distance_and_method():
    c = wavy_cubic()
    with pytest.raises(ValueError, match="method"):
        offset(c, 0.1, 1e-3, method="fast")
    with pytest.raises(ValueError, match="domain"):
        offset(c, Spline(np.array([0, 0, 2, 2.0]), np.array([[0.1], [0.2]])), 1e-3)
    with pytest.raises(ValueError, match="scalar spline"):
        offset(c, c, 1e-3)


def test_work_limit_raises():
    with pytest.raises(OffsetError, match="still above tol"):
        offset(circle(), 0.5, 1e-12, method="refine", max_points=500)
