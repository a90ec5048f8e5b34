"""Property surfaces (core.properties) against analytic oracles on exact NURBS.

Shapes are built here as exact rational NURBS: a sphere and a torus as surfaces of
revolution (9-point circle x circle arc), a cylinder, the saddle z = xy as a bilinear patch
and, re-represented, as a rational bicubic, tilted planes and bilinear patches. The oracles
use the *geometry* of the evaluated points (e.g. the tube angle of a torus point), never
the parametrisation, so they check the symbolic pipeline end to end.
"""
import math

import numpy as np
import pytest

from core import Spline, basis
from core import analysis as P
from core.analysis import SurfaceForms
from core.analysis.ranges import common_pieces, enclose
from core.analysis.surface import BasisCache
from tests.helpers.random_splines import random_surface

S2 = math.sqrt(0.5)
RNG_SEED = 20261212


# ====================================================================== shapes


def circle9(radius=1.0, centre=(0.0, 0.0)):
    """Full circle as a rational quadratic: knots, (9, 2) points, (9,) weights."""
    pts = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                    [1, 0]], float) * radius + np.asarray(centre)
    w = np.array([1, S2, 1, S2, 1, S2, 1, S2, 1])
    knots = np.array([0, 0, 0, .25, .25, .5, .5, .75, .75, 1, 1, 1], float)
    return knots, pts, w


def revolve(profile_knots, profile, profile_w):
    """Surface of revolution about z: u around the axis (9-point circle), v along the
    profile given as (rho, z) points with weights."""
    ku, cpts, cw = circle9()
    rho, z = profile[:, 0], profile[:, 1]
    X = cpts[:, None, 0] * rho[None, :]
    Y = cpts[:, None, 1] * rho[None, :]
    Z = np.broadcast_to(z[None, :], X.shape)
    W = cw[:, None] * profile_w[None, :]
    pts = np.stack([X, Y, Z], -1)
    return Spline([ku, profile_knots], np.concatenate([pts * W[..., None], W[..., None]], -1),
                  rational=True)


def sphere(r=1.0):
    """Rational biquadratic sphere, poles at v = 0 and v = 1 (semicircle profile)."""
    pts = np.array([[0, -1], [1, -1], [1, 0], [1, 1], [0, 1]], float) * r
    w = np.array([1, S2, 1, S2, 1])
    knots = np.array([0, 0, 0, .5, .5, 1, 1, 1], float)
    return revolve(knots, pts, w)


def torus(R=2.0, r=0.5):
    knots, pts, w = circle9(r, centre=(R, 0.0))
    return revolve(knots, pts, w)


def cylinder(r=0.7, height=2.0):
    knots = np.array([0, 0, 1, 1], float)
    return revolve(knots, np.array([[r, 0.0], [r, height]]), np.ones(2))


def bilinear(P00, P10, P01, P11):
    k = np.array([0, 0, 1, 1], float)
    return Spline([k, k], np.array([[P00, P01], [P10, P11]], float))


def saddle():
    """z = xy on [-1, 1]², the bilinear patch through (±1, ±1, ±1)."""
    return bilinear([-1, -1, 1], [1, -1, -1], [-1, 1, -1], [1, 1, 1])


def saddle_rational(rho=1.7, sigma=0.6):
    """The same point set as :func:`saddle`, as a bicubic with a rational parametrisation:
    degree-raised Bézier patch with weights rho^i sigma^j (a Möbius reparametrisation)."""
    s = saddle().elevate(0, 2).elevate(1, 2)
    w = np.outer(rho ** np.arange(4), sigma ** np.arange(4))
    return Spline(s.knots, np.concatenate([s.coefs * w[..., None], w[..., None]], -1), True)


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def tilted_plane(angle_deg, spin_deg=30.0):
    """A planar, non-affinely parametrised bilinear patch tilted by ``angle_deg`` from the
    xy plane (tilt about x, then a spin about z)."""
    flat = np.array([[0, 0], [2, 0.3], [-0.2, 1.5], [2.5, 2.0]], float)
    pts = np.column_stack([flat, np.zeros(4)])
    R = rotation([0, 0, 1], math.radians(spin_deg)) @ rotation([1, 0, 0], math.radians(angle_deg))
    pts = pts @ R.T
    return bilinear(pts[0], pts[1], pts[2], pts[3])


def fd_normal(s, u, v, h=1e-6):
    """Unnormalised normal by central differences (an oracle independent of forms.py)."""
    su = (s(np.clip(u + h, 0, 1), v) - s(np.clip(u - h, 0, 1), v))
    sv = (s(u, np.clip(v + h, 0, 1)) - s(u, np.clip(v - h, 0, 1)))
    return np.cross(su, sv)


def grid_points(s, us, vs):
    return s.grid(us, vs)


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


# ====================================================================== registry

IDS = ["TRICHOTOMY", "GAUSSIAN", "MEAN", "MAX_CURVATURE", "MIN_RADIUS", "CURVATURE_BOUND",
       "PSI", "PHI", "NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V", "STEEPNESS", "SPEED",
       "TWIST", "TWIST_NORMAL", "TWIST_TANGENT", "DEVELOPABILITY"]
UNITS = {"TRICHOTOMY": "", "GAUSSIAN": "1/m²", "MEAN": "1/m", "MAX_CURVATURE": "1/m",
         "MIN_RADIUS": "m", "CURVATURE_BOUND": "1/m²", "PSI": "1/m²", "PHI": "1/m²",
         "NORMAL_CURVATURE_U": "1/m", "NORMAL_CURVATURE_V": "1/m", "STEEPNESS": "degrees",
         "SPEED": "m", "TWIST": "m", "TWIST_NORMAL": "m", "TWIST_TANGENT": "m",
         "DEVELOPABILITY": "1/m²"}
SIGNED = {"GAUSSIAN", "MEAN", "NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V", "TWIST_NORMAL"}


def test_registry_ids_units_kinds():
    assert list(P.PROPERTIES) == IDS
    for pid, spec in P.PROPERTIES.items():
        assert spec.unit == UNITS[pid], pid
        assert spec.signed == (pid in SIGNED), pid
        assert spec.kind == ("categorical" if pid == "TRICHOTOMY" else
                             "diverging" if pid in SIGNED else "sequential")
        assert "eq." in spec.doc or "thesis" in spec.doc, pid  # cites its equation


@pytest.mark.parametrize("pid", IDS)
def test_evaluate_grid_shapes_and_one_grid_call_per_component(pid, monkeypatch):
    s = torus()
    prop = P.build(pid, s)
    assert prop.id == pid and prop.unit == UNITS[pid]
    calls = []
    real = BasisCache.grid
    monkeypatch.setattr(BasisCache, "grid",
                        lambda self, spline, us, vs: calls.append(1) or real(self, spline, us, vs))
    us, vs = np.linspace(0, 1, 7), np.linspace(0, 1, 5)
    values, undefined = prop.evaluate_grid(us, vs)
    assert values.shape == (7, 5) and undefined.shape == (7, 5) and undefined.dtype == bool
    assert values.dtype == (np.int8 if pid == "TRICHOTOMY" else np.float64)
    assert len(calls) == len(prop.components) + ("w" not in prop.components)
    assert all(not c.rational for c in prop.components.values())


def test_build_accepts_shared_forms_and_rejects_bad_input():
    s = torus()
    forms = SurfaceForms(s)
    a = P.build("GAUSSIAN", forms)
    b = P.build("MEAN", forms)
    assert a.forms is b.forms and a.components["nn"] is b.components["nn"]
    with pytest.raises(KeyError):
        P.build("CURVATURE", s)
    with pytest.raises(ValueError):
        P.build("GAUSSIAN", Spline([np.array([0, 0, 1, 1.])], np.zeros((2, 3))))
    bad = s.copy()
    bad.coefs[0, 0, -1] = -1.0
    with pytest.raises(ValueError):
        P.build("GAUSSIAN", bad)


# ====================================================================== sphere


R_SPHERE = 1.7
US = np.linspace(0.0, 1.0, 41)
VS = np.linspace(0.0, 1.0, 41)


def test_sphere_curvatures_and_poles():
    s = sphere(R_SPHERE)
    pts = s.grid(US, VS)
    # orientation of n̂ (outward +1 / inward -1) from finite differences
    uu, vv = np.meshgrid(US[1:-1], VS[1:-1], indexing="ij")
    out = np.sign(np.einsum("...k,...k", fd_normal(s, uu, vv), s(uu, vv)))
    assert np.all(out == out.flat[0])
    o = out.flat[0]
    r = R_SPHERE
    expect = {"GAUSSIAN": 1 / r ** 2, "MEAN": -o / r, "CURVATURE_BOUND": 2 / r ** 2,
              "PSI": 4 / r ** 2, "NORMAL_CURVATURE_U": -o / r, "NORMAL_CURVATURE_V": -o / r,
              "DEVELOPABILITY": 1 / r ** 2}
    pole = np.zeros((len(US), len(VS)), bool)
    pole[:, [0, -1]] = True
    for pid, value in expect.items():
        vals, undefined = P.build(pid, s).evaluate_grid(US, VS)
        assert np.array_equal(undefined, pole), pid
        assert np.all(np.isnan(vals[pole]))
        assert rel_err(vals[~pole], value) < 1e-8, pid
    # principal curvatures are ill-conditioned at umbilics: sqrt(eps) relative
    maxk, und = P.build("MAX_CURVATURE", s).evaluate_grid(US, VS)
    assert rel_err(maxk[~und], 1 / r) < 1e-7
    rad, und = P.build("MIN_RADIUS", s).evaluate_grid(US, VS)
    assert rel_err(rad[~und], r) < 1e-7
    phi, und = P.build("PHI", s).evaluate_grid(US, VS)
    assert np.all(phi[~und] >= 0) and np.max(phi[~und]) < 1e-12 / r ** 2
    cls, und = P.build("TRICHOTOMY", s).evaluate_grid(US, VS)
    assert np.all(cls[und] == -1)
    assert np.all(cls[~und] == (1 if o > 0 else 2))  # outward normal: convex
    assert np.allclose(np.linalg.norm(pts, axis=-1), r)


def test_sphere_values_stay_accurate_near_the_poles():
    """Outside the undefined mask (‖n̂‖² >= 1e-8 max) the values keep 1e-8."""
    s = sphere(R_SPHERE)
    vs = np.array([1e-5, 4e-5, 1e-4, 1e-3, 1e-2, 1 - 1e-4, 1 - 5e-5])
    for pid, value in (("GAUSSIAN", 1 / R_SPHERE ** 2), ("NORMAL_CURVATURE_U", None)):
        vals, undefined = P.build(pid, s).evaluate_grid(US, vs)
        assert undefined[:, 0].all() and not undefined[:, 3:6].any()
        good = vals[~undefined]
        ref = value if value is not None else good[0]
        assert rel_err(good, ref) < 1e-8


def test_sphere_true_range_excludes_the_poles():
    s = sphere(R_SPHERE)
    rng = P.build("GAUSSIAN", s).true_range()
    assert rng.excluded and 0 < rng.excluded_fraction < 0.01 and rng.bounded and rng.tight
    assert abs(rng.lo - 1 / R_SPHERE ** 2) < 1e-9 and abs(rng.hi - 1 / R_SPHERE ** 2) < 1e-9
    ex = rng.excluded_boxes
    assert ex.shape[1] == 4
    assert np.all((ex[:, 2] == 0.0) | (ex[:, 3] == 1.0))  # every excluded box touches a pole
    # steepness is 0 at the poles themselves: samples inside excluded boxes may go below lo
    st = P.build("STEEPNESS", s)
    r = st.true_range()
    us = vs = np.linspace(0, 1, 301)
    vals, und = st.evaluate_grid(us, vs)
    U, V = np.meshgrid(us, vs, indexing="ij")
    inside = np.zeros(U.shape, bool)
    for u0, u1, v0, v1 in r.excluded_boxes:
        inside |= (U >= u0) & (U <= u1) & (V >= v0) & (V <= v1)
    keep = ~und & ~inside
    assert r.lo - 1e-9 <= vals[keep].min() and vals[keep].max() <= r.hi + 1e-9


# ====================================================================== torus


def test_torus_curvatures():
    R, r = 2.0, 0.5
    s = torus(R, r)
    us, vs = np.linspace(0, 1, 37), np.linspace(0, 1, 29)
    pts = s.grid(us, vs)
    rho = np.hypot(pts[..., 0], pts[..., 1])
    cos_t = (rho - R) / r
    U, V = np.meshgrid(us, vs, indexing="ij")
    centre = np.stack([pts[..., 0] * R / rho, pts[..., 1] * R / rho, np.zeros_like(rho)], -1)
    o = np.sign(np.einsum("...k,...k", fd_normal(s, U, V), pts - centre))
    assert np.all(o == o.flat[0])
    o = o.flat[0]
    K = cos_t / (r * (R + r * cos_t))
    H = -o * (R + 2 * r * cos_t) / (2 * r * (R + r * cos_t))
    k_tube = -o / r
    k_par = -o * cos_t / (R + r * cos_t)  # normal curvature of the parallel circles (u)
    checks = {"GAUSSIAN": K, "MEAN": H, "NORMAL_CURVATURE_U": k_par,
              "NORMAL_CURVATURE_V": np.full_like(K, k_tube),
              "MAX_CURVATURE": np.full_like(K, 1 / r), "MIN_RADIUS": np.full_like(K, r),
              "PSI": (2 * H) ** 2, "PHI": (k_par - k_tube) ** 2,
              "CURVATURE_BOUND": k_par ** 2 + k_tube ** 2, "DEVELOPABILITY": np.abs(K)}
    for pid, ref in checks.items():
        vals, undefined = P.build(pid, s).evaluate_grid(us, vs)
        assert not undefined.any()
        assert rel_err(vals, ref) < 1e-8, pid
    cls, _ = P.build("TRICHOTOMY", s).evaluate_grid(us, vs)
    clear = np.abs(cos_t) > 1e-3
    convex = 1 if o > 0 else 2
    assert np.all(cls[clear] == np.where(cos_t[clear] > 0, convex, 3))


def test_torus_ranges():
    R, r = 2.0, 0.5
    s = torus(R, r)
    K = P.build("GAUSSIAN", s).true_range()
    assert abs(K.lo + 1 / (r * (R - r))) < 1e-9 and abs(K.hi - 1 / (r * (R + r))) < 1e-9
    assert K.method == "core.bounds"
    H = P.build("MEAN", s).true_range()
    hs = sorted([(R + 2 * r) / (2 * r * (R + r)), (R - 2 * r) / (2 * r * (R - r))])
    assert np.allclose(sorted(np.abs([H.lo, H.hi])), hs, rtol=1e-6, atol=0)
    # max |κ| is constant (1/r) while ψ and φ vary: no finite subdivision is tight to 1e-6;
    # the enclosure holds and says so
    m = P.build("MAX_CURVATURE", s).true_range(budget=2e8)
    assert m.lo <= 1 / r <= m.hi and m.hi - m.lo < 2e-3
    assert m.attained_lo == pytest.approx(1 / r, rel=1e-9)
    assert not m.tight or m.hi - m.lo <= 2e-6 / r


# ====================================================================== cylinder, planes


def test_cylinder_developable_and_flat():
    r = 0.7
    s = cylinder(r)
    us, vs = np.linspace(0, 1, 33), np.linspace(0, 1, 9)
    K, und = P.build("GAUSSIAN", s).evaluate_grid(us, vs)
    assert not und.any() and np.max(np.abs(K)) < 1e-12 / r ** 2
    H, _ = P.build("MEAN", s).evaluate_grid(us, vs)
    assert rel_err(np.abs(H), 1 / (2 * r)) < 1e-8 and np.all(np.sign(H) == np.sign(H[0, 0]))
    cls, _ = P.build("TRICHOTOMY", s).evaluate_grid(us, vs)
    assert np.all(cls == 0)
    prop = P.build("DEVELOPABILITY", s)
    assert prop.verdict.developable and prop.verdict.residual < 1e-13
    assert P.developable(s).developable
    for other in (sphere(), torus(), saddle(), saddle_rational()):
        v = P.developable(other)
        assert not v.developable and v.residual > 1e-3


@pytest.mark.parametrize("angle", [0.0, 12.5, 45.0, 80.0])
def test_tilted_plane_constant_steepness(angle):
    s = tilted_plane(angle)
    us, vs = np.linspace(0, 1, 17), np.linspace(0, 1, 13)
    st = P.build("STEEPNESS", s)
    vals, und = st.evaluate_grid(us, vs)
    assert not und.any()
    assert np.max(np.abs(vals - angle)) < 1e-9
    rng = st.true_range()
    assert abs(rng.lo - angle) < 1e-7 and abs(rng.hi - angle) < 1e-7
    # exact n_z² spline
    nz2 = st.exact(np.array([0.3]), np.array([0.6]))[0, 0]
    assert abs(nz2 - math.cos(math.radians(angle)) ** 2) < 1e-12
    # flat: K, l12 vanish; the twist is all tangential (Fig. 6.14)
    for pid in ("GAUSSIAN", "MEAN", "TWIST_NORMAL"):
        v, _ = P.build(pid, s).evaluate_grid(us, vs)
        assert np.max(np.abs(v)) < 1e-12, pid
    tw, _ = P.build("TWIST", s).evaluate_grid(us, vs)
    tt, _ = P.build("TWIST_TANGENT", s).evaluate_grid(us, vs)
    assert tw.min() > 0.1 and rel_err(tt, tw) < 1e-12
    assert P.developable(s).developable


def test_steepness_up_axis():
    s = tilted_plane(0.0)  # horizontal: vertical to any axis in the xy plane
    vals, _ = P.build("STEEPNESS", s, up=(1.0, 0.0, 0.0)).evaluate_grid([0.2, 0.7], [0.5])
    assert np.allclose(vals, 90.0)
    vals, _ = P.build("STEEPNESS", s, up=(0.0, 0.0, -3.0)).evaluate_grid([0.2, 0.7], [0.5])
    assert np.allclose(vals, 0.0)
    with pytest.raises(ValueError):
        P.build("STEEPNESS", s, up=(0, 0, 0))


# ====================================================================== saddle z = xy


@pytest.mark.parametrize("make", [saddle, saddle_rational])
def test_saddle_curvatures(make):
    s = make()
    us, vs = np.linspace(0, 1, 23), np.linspace(0, 1, 19)
    pts = s.grid(us, vs)
    x, y = pts[..., 0], pts[..., 1]
    assert np.allclose(pts[..., 2], x * y)
    U, V = np.meshgrid(us, vs, indexing="ij")
    up = np.sign(fd_normal(s, U, V)[..., 2])
    assert np.all(up == up.flat[0])
    o = up.flat[0]
    q = 1 + x * x + y * y
    K = -1 / q ** 2
    H = -o * x * y / q ** 1.5
    disc = np.sqrt(H * H - K)
    checks = {"GAUSSIAN": K, "MEAN": H, "MAX_CURVATURE": np.abs(H) + disc,
              "PSI": 4 * H * H, "PHI": 4 * (H * H - K), "CURVATURE_BOUND": 4 * H * H - 2 * K,
              "DEVELOPABILITY": np.abs(K)}
    for pid, ref in checks.items():
        vals, und = P.build(pid, s).evaluate_grid(us, vs)
        assert not und.any()
        assert rel_err(vals, ref) < 1e-8, pid
    cls, _ = P.build("TRICHOTOMY", s).evaluate_grid(us, vs)
    assert np.all(cls == 3)
    # steepness of z = xy: cos S = 1 / sqrt(q)
    st, _ = P.build("STEEPNESS", s).evaluate_grid(us, vs)
    assert np.max(np.abs(st - np.degrees(np.arccos(1 / np.sqrt(q))))) < 1e-9


def test_saddle_normal_curvatures_and_normal_twist():
    """Bilinear z = xy with x = 2u - 1, y = 2v - 1: the isocurves are straight lines
    (κ_u = κ_v = 0) and l12 = ⟨n, S_uv⟩ = 4 / sqrt(1 + x² + y²)."""
    s = saddle()
    us, vs = np.linspace(0, 1, 15), np.linspace(0, 1, 11)
    pts = s.grid(us, vs)
    q = 1 + pts[..., 0] ** 2 + pts[..., 1] ** 2
    for pid in ("NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V"):
        vals, _ = P.build(pid, s).evaluate_grid(us, vs)
        assert np.max(np.abs(vals)) < 1e-14
    l12, _ = P.build("TWIST_NORMAL", s).evaluate_grid(us, vs)
    assert rel_err(l12, 4 / np.sqrt(q)) < 1e-12
    r = P.build("TWIST_NORMAL", s).true_range()
    assert abs(r.hi - 4.0) < 1e-6 * 4 and abs(r.lo - 4 / math.sqrt(3)) < 1e-6 * 4


# ====================================================================== bilinear patches


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bilinear_twist_and_speed(seed):
    rng = np.random.default_rng(RNG_SEED + seed)
    P00, P10, P01, P11 = rng.normal(size=(4, 3)) + np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0],
                                                             [2, 2, 0]])
    s = bilinear(P00, P10, P01, P11)
    us, vs = np.linspace(0, 1, 13), np.linspace(0, 1, 11)
    U, V = np.meshgrid(us, vs, indexing="ij")
    Su = (1 - V)[..., None] * (P10 - P00) + V[..., None] * (P11 - P01)
    Sv = (1 - U)[..., None] * (P01 - P00) + U[..., None] * (P11 - P10)
    T = P00 - P10 - P01 + P11
    n = np.cross(Su, Sv)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    l12 = n @ T
    speed = np.sqrt((Su ** 2).sum(-1) + (Sv ** 2).sum(-1))
    tangential = np.linalg.norm(T - l12[..., None] * n, axis=-1)
    checks = {"TWIST": np.full(U.shape, np.linalg.norm(T)), "SPEED": speed,
              "TWIST_NORMAL": l12, "TWIST_TANGENT": tangential}
    for pid, ref in checks.items():
        prop = P.build(pid, s)
        vals, und = prop.evaluate_grid(us, vs)
        assert not und.any()
        assert rel_err(vals, ref) < 1e-10, pid
        # the exact spline is the square (signed: with ``sign``)
        sq = prop.exact.grid(us, vs)[..., 0]
        assert rel_err(sq, ref ** 2) < 1e-10, pid
    sp = P.build("SPEED", s).true_range()
    assert sp.lo <= speed.min() + 1e-12 and speed.max() <= sp.hi + 1e-12
    assert P.build("SPEED", s).needs_normal is False


# ====================================================================== exactness


@pytest.mark.parametrize("rational", [False, True])
def test_exact_splines_match_live_values(rational):
    s = random_surface(np.random.default_rng(RNG_SEED + 7), rational=rational)
    us, vs = np.linspace(0, 1, 21), np.linspace(0, 1, 17)
    for pid in IDS:
        prop = P.build(pid, s)
        vals, und = prop.evaluate_grid(us, vs)
        assert not und.any()
        ex = prop.exact.grid(us, vs)[..., 0]
        if prop.exact_is == "value":
            ref = ex if pid != "TRICHOTOMY" else None
            if ref is not None:
                assert rel_err(vals, ref) < 1e-9, pid
        elif prop.exact_is == "square":
            assert rel_err(vals ** 2, ex) < 1e-9, pid
            if prop.sign is not None:
                sg = prop.sign.grid(us, vs)[..., 0]
                big = np.abs(vals) > 1e-9 * np.abs(vals).max()
                assert np.all(np.sign(sg[big]) == np.sign(vals[big])), pid
        elif prop.exact_is == "bound":  # ξ: max|κ|² <= ξ <= 2 max|κ|²
            m = vals if pid == "MAX_CURVATURE" else 1 / vals
            assert np.all(m ** 2 <= ex * (1 + 1e-9)) and np.all(ex <= 2 * m ** 2 * (1 + 1e-9))
        elif prop.exact_is == "K":
            assert rel_err(vals, np.abs(ex)) < 1e-9
        elif prop.exact_is == "nz2":
            assert rel_err(np.cos(np.radians(vals)) ** 2, ex) < 1e-9
        num, den = prop.exact.numerator(), prop.exact.denominator()
        assert not num.rational and not den.rational
    K = P.build("GAUSSIAN", s).exact
    assert K.rational  # a quotient: readable numerator and denominator


def test_trichotomy_classes_follow_K_and_l11():
    s = random_surface(np.random.default_rng(RNG_SEED + 3), rational=True)
    us, vs = np.linspace(0, 1, 61), np.linspace(0, 1, 61)
    cls, _ = P.build("TRICHOTOMY", s).evaluate_grid(us, vs)
    K, _ = P.build("GAUSSIAN", s).evaluate_grid(us, vs)
    ku, _ = P.build("NORMAL_CURVATURE_U", s).evaluate_grid(us, vs)
    size = SurfaceForms(s).size
    flat = np.abs(K) * size ** 2 <= P.DEFAULT_FLAT_TOL
    assert np.all(cls[flat] == 0)
    assert np.all(cls[~flat & (K < 0)] == 3)
    assert np.all(cls[~flat & (K > 0) & (ku < 0)] == 1)
    assert np.all(cls[~flat & (K > 0) & (ku > 0)] == 2)
    assert len(np.unique(cls)) >= 3


# ====================================================================== true range


def _knotted_samples(s, n):
    """n uniform samples per axis plus every breakpoint (curvature has kinks there)."""
    out = []
    for axis in range(2):
        lo, hi = s.domain[axis]
        brk = basis.breakpoints(s.knots[axis], s.orders[axis])
        out.append(np.union1d(np.linspace(lo, hi, n), brk))
    return out


def _zoomed_extreme(values_at, us, vs, grid, sign, rounds=2, n=41):
    """Refine the extreme sample of ``grid`` (sign +1: max, -1: min) by local tensor grids
    of n×n around it, ``rounds`` times (each zoom spans ±2 previous spacings)."""
    i, j = np.unravel_index(np.nanargmax(sign * grid), grid.shape)
    best = sign * grid[i, j]
    u, v = us[i], vs[j]
    du = (us[-1] - us[0]) / (len(us) - 1)
    dv = (vs[-1] - vs[0]) / (len(vs) - 1)
    for _ in range(rounds):
        lu = np.clip(np.linspace(u - 2 * du, u + 2 * du, n), us[0], us[-1])
        lv = np.clip(np.linspace(v - 2 * dv, v + 2 * dv, n), vs[0], vs[-1])
        g = sign * values_at(lu, lv)
        a, b = np.unravel_index(np.nanargmax(g), g.shape)
        if g[a, b] > best:
            best, u, v = g[a, b], lu[a], lv[b]
        du, dv = 4 * du / (n - 1), 4 * dv / (n - 1)
    return sign * best


SMOOTH = ["GAUSSIAN", "MEAN", "NORMAL_CURVATURE_U", "NORMAL_CURVATURE_V", "TWIST_NORMAL",
          "PSI", "CURVATURE_BOUND", "SPEED"]


@pytest.mark.parametrize("rational", [False, True])
def test_true_range_encloses_and_matches_fine_sampling(rational):
    """Enclosure of every sample, and ends within 1e-6 of a fine sampling wherever the
    extremum is smooth (square-root kinks at zeros, e.g. the minimum of ‖S_uv‖, are
    compared with the attained values instead)."""
    s = random_surface(np.random.default_rng(RNG_SEED + (11 if rational else 5)),
                       shape=(5, 5), rational=rational)
    fine = _knotted_samples(s, 2000 if not rational else 1000)
    coarse = _knotted_samples(s, 500)
    for pid in IDS:
        us, vs = fine if pid in SMOOTH else coarse
        prop = P.build(pid, s)
        rng = prop.true_range(1e-6)
        assert rng.bounded and not rng.excluded, pid
        if pid == "TRICHOTOMY":  # classes live; the range is the one of |L| (eq. 4.10)
            prop = P.build("TRICHOTOMY", s)
            vals = prop.exact.grid(us, vs)[..., 0].ravel()
            at_value = lambda u, v: prop.exact(np.array([u]), np.array([v]))[0, 0]
        else:
            vals, und = prop.evaluate_grid(us, vs)
            vals = vals[~und].astype(float)
            at_value = lambda u, v: float(prop.evaluate(u, v)[0])
        scale = np.max(np.abs(vals))
        slack = 1e-12 * scale
        assert rng.lo - slack <= vals.min() and vals.max() <= rng.hi + slack, pid
        assert rng.lo <= rng.attained_lo <= rng.attained_hi <= rng.hi, pid
        for at, value in ((rng.attained_lo_at, rng.attained_lo),
                          (rng.attained_hi_at, rng.attained_hi)):
            if not np.isnan(at[0]):  # a real value, at the reported place (rounding of
                # sqrt(a² - 4 nn Kn) near small max|κ| allows ~1e-8 there)
                assert abs(at_value(at[0], at[1]) - value) <= 1e-7 * max(scale, abs(value)), pid
        if rng.tight:
            assert rng.attained_lo - rng.lo <= 1.01e-6 * scale + 1e-12 and \
                rng.hi - rng.attained_hi <= 1.01e-6 * scale + 1e-12, pid
        if pid in SMOOTH:
            # the sampled extremes, refined around the best sample (a 2000² grid alone
            # misses sharp curvature extrema by ~1e-5 on these bumpy surfaces)
            def values_at(lu, lv):
                v, u = prop.evaluate_grid(lu, lv)
                return np.where(u, np.nan, v)
            grid, und = prop.evaluate_grid(us, vs)
            grid = np.where(und, np.nan, grid)
            smin = _zoomed_extreme(values_at, us, vs, grid, -1)
            smax = _zoomed_extreme(values_at, us, vs, grid, +1)
            assert rng.tight, pid
            assert rng.lo <= smin + slack and smax <= rng.hi + slack, pid
            assert abs(rng.lo - smin) <= 1e-6 * scale, pid
            assert abs(rng.hi - smax) <= 1e-6 * scale, pid


def test_unbounded_rational_reports_inf():
    """A denominator vanishing where the normal does not: ±inf and bounded=False."""
    k = basis.clamped_knots(0.0, 1.0, 3)
    num = Spline([k, k], np.ones((3, 3)))
    den_c = np.array([0.25, -0.25, 0.25])[:, None] * np.ones((1, 3))  # (u - 1/2)²
    part = Spline([k, k], np.stack([np.ones((3, 3)), den_c], -1), True)
    pieces, boxes, kinds = common_pieces([part])
    res = enclose(pieces, kinds, boxes, lambda p: P.part_bounds(p[0], kinds[0]),
                     lambda c: c[0], None, 0.0, 1e-6, 0.0, 1e-3, budget=1e7)
    assert not res["bounded"] and res["hi"] == np.inf and not res["tight"]
    assert res["lo"] == pytest.approx(1.0 / 0.25) or res["lo"] <= 4.0
    del num


def test_min_radius_of_a_plane_is_infinite():
    s = tilted_plane(20.0)
    prop = P.build("MIN_RADIUS", s)
    vals, _ = prop.evaluate_grid([0.1, 0.9], [0.5])
    assert np.all(vals > 1e12)  # rounding leaves |κ| ~ 1e-17, not exactly 0
    rng = prop.true_range()
    assert rng.lo > 1e12


def test_developability_verdict_scale_free():
    rng = np.random.default_rng(RNG_SEED)
    # a ruled developable: a cone piece (lines through an apex), scaled by 1000
    apex = np.array([0.0, 0.0, 3.0])
    ku, base, w = circle9(1.0)
    pts_base = np.column_stack([base, np.zeros(9)])
    near = apex + 0.3 * (pts_base - apex)
    W = np.column_stack([w, w])
    pts = np.stack([near, pts_base], axis=1) * 1000.0
    cone = Spline([ku, np.array([0, 0, 1, 1.0])],
                  np.concatenate([pts * W[..., None], W[..., None]], -1), True)
    v = P.developable(cone)
    assert v.developable, v
    bumped = cone.copy()
    bumped.coefs[4, 1, :3] += rng.normal(size=3) * 50.0 * bumped.coefs[4, 1, 3]
    assert not P.developable(bumped).developable


# ====================================================================== trichotomy regions
# Figures 4.3/4.5 (a biquadratic and a bicubic on the same control mesh) and 4.6 (isolated
# convex and concave regions in a saddle). The thesis does not give the meshes; these have
# the described features, and the region counts come from a fine sampling of the exact
# signs of Lh (the |L| numerator) and l̂11 at cell centres (no sample on a knot line).


def mesh_surface(z, order):
    n = z.shape[0]
    k = basis.uniform_knots(0.0, 1.0, order, n)
    x = np.arange(n, dtype=float)
    X, Y = np.meshgrid(x, x, indexing="ij")
    return Spline([k, k.copy()], np.stack([X, Y, z], -1))


def fig43_mesh(noise=0.0, seed=102):
    """6×6 mesh: a raised and a lowered 2×2 block on a plane; the two off-diagonal corner
    3×3 blocks stay planar, so the biquadratic (3 interior knots per direction, 16
    patches) has two flat corner patches. ``noise`` perturbs every other control point
    (uniform ±noise): the symmetric mesh is degenerate on purpose (regions touching at
    points and along the straight boundary rows), a perturbed one is generic."""
    z = np.zeros((6, 6))
    z[1:3, 1:3] = 1.0
    z[3:5, 3:5] = -1.0
    planar = np.zeros((6, 6), bool)
    planar[0:3, 3:6] = True
    planar[3:6, 0:3] = True
    if noise:
        z += np.where(planar, 0.0, np.random.default_rng(seed).uniform(-noise, noise, (6, 6)))
    return z


def fig46_mesh():
    """6×6 saddle mesh with a bump and two shallow dips (bicubic: 9 patches)."""
    x = np.arange(6.0)
    X, Y = np.meshgrid(x, x, indexing="ij")
    z = 0.04 * ((X - 2.5) ** 2 - (Y - 2.5) ** 2)
    z[1, 3] += 0.5
    z[3, 2] -= 0.3
    z[4, 4] -= 0.3
    return z


def label_regions(cls, closed=(3,)):
    """Connected components of equal classes: (labels, {class: count}). Classes in
    ``closed`` connect through diagonal neighbours too (8-connectivity; for closed sets
    like {Lh <= 0}), the others through edges only (4-connectivity).

    Runs of equal class along each row are the nodes; runs of neighbouring rows that share
    a column (or a corner, for closed classes) are joined by a vectorised union-find."""
    h, w = cls.shape
    change = np.ones((h, w), bool)
    change[:, 1:] = cls[:, 1:] != cls[:, :-1]
    run = (np.cumsum(change.ravel()) - 1).reshape(h, w)
    run_cls = cls.ravel()[change.ravel()]
    # vertical contacts: only where a run starts in either row is a new pair possible
    top, bot = run[:-1], run[1:]
    same = cls[:-1] == cls[1:]
    starts = change[:-1] | change[1:]
    a, b = [top[same & starts]], [bot[same & starts]]
    diag = np.isin(cls, closed)
    for dt, db in ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1))):
        ok = (cls[:-1, dt] == cls[1:, db]) & diag[:-1, dt]
        a.append(top[:, dt][ok])
        b.append(bot[:, db][ok])
    a, b = np.concatenate(a), np.concatenate(b)
    parent = np.arange(run_cls.size)
    while True:
        ra, rb = parent[a], parent[b]
        diff = ra != rb
        if not np.any(diff):
            break
        np.minimum.at(parent, np.maximum(ra[diff], rb[diff]), np.minimum(ra[diff], rb[diff]))
        while True:
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
    lab = parent[run]
    return lab, {int(c): len(np.unique(parent[run_cls == c])) for c in np.unique(cls)}


def sampled_trichotomy(s, n):
    us = (np.arange(n) + 0.5) / n
    f = SurfaceForms(s)
    Lh = f.Lh.grid(us, us)[..., 0]
    D11 = f.D11.grid(us, us)[..., 0]
    return np.where(Lh == 0, 0, np.where(Lh < 0, 3, np.where(D11 < 0, 1, 2)))


def generic43():
    return fig43_mesh(noise=0.2)


TRICHOTOMY_CASES = [  # (name, mesh, order, sampled counts {class: regions})
    ("fig4.3 biquadratic", generic43, 3, {0: 2, 1: 1, 2: 1, 3: 4}),
    ("fig4.5 bicubic, same mesh", generic43, 4, {1: 1, 2: 1, 3: 2}),
    ("fig4.6 isolated regions", fig46_mesh, 4, {1: 3, 2: 4, 3: 1}),
]


@pytest.mark.parametrize("name,mesh,order,expected", TRICHOTOMY_CASES)
def test_trichotomy_regions_against_fine_sampling(name, mesh, order, expected):
    s = mesh_surface(mesh(), order)
    # the oracle: stable under refinement
    for n in (1000, 2000):
        assert label_regions(sampled_trichotomy(s, n), closed=())[1] == expected, (name, n)
    # the trimmed regions (core.sign_regions on Lh, one interior point per region)
    regions = P.trichotomy_regions(s, areas=(order == 3))
    counts = {}
    for region in regions:
        counts[region.cls] = counts.get(region.cls, 0) + 1
    assert counts == expected, name
    assert sum(r.area_uv for r in regions) == pytest.approx(1.0, abs=1e-6)
    if order == 3:  # areas on the surface; the flat corner patches are exactly 1/16
        assert all(r.area > 0 for r in regions)
        assert sorted(r.area_uv for r in regions if r.cls == 0) == pytest.approx([1 / 16] * 2)
    f = SurfaceForms(s)
    for r in regions:  # each region's class is the class at its interior point
        u, v = np.array([r.point[0]]), np.array([r.point[1]])
        Lh, D11 = f.Lh(u, v)[0, 0], f.D11(u, v)[0, 0]
        assert r.cls == (0 if Lh == 0 else 3 if Lh < 0 else 1 if D11 < 0 else 2)
    # the live classes agree with the exact signs away from the flat band
    n = 300
    c = (np.arange(n) + 0.5) / n
    live, _ = P.build("TRICHOTOMY", s).evaluate_grid(c, c)
    exact = sampled_trichotomy(s, n)
    assert np.mean(live == exact) > 0.99
    assert np.all((live == exact) | (live == 0))


def test_bicubic_convex_and_concave_meet_at_a_point():
    """Fig. 4.5: the union of the convex and the concave region has a figure-eight
    boundary: they touch at one point (here the centre, by symmetry)."""
    s = mesh_surface(fig43_mesh(), 4)
    n = 1400
    cls = sampled_trichotomy(s, n)
    us = (np.arange(n) + 0.5) / n
    U, V = np.meshgrid(us, us, indexing="ij")
    r_convex = np.hypot(U[cls == 1] - 0.5, V[cls == 1] - 0.5).min()
    r_concave = np.hypot(U[cls == 2] - 0.5, V[cls == 2] - 0.5).min()
    assert r_convex < 2.0 / n and r_concave < 2.0 / n
    K, _ = P.build("GAUSSIAN", s).evaluate(0.5, 0.5)
    assert abs(float(K)) < 1e-12


@pytest.mark.parametrize("order,flat", [(3, 2), (4, 0)])
def test_symmetric_meshes_as_in_the_thesis(order, flat):
    """The degenerate symmetric mesh: Fig. 4.3 (biquadratic: one convex, one concave, two
    flat regions with isoparametric boundaries) and Fig. 4.5 (bicubic, same mesh: only
    one convex and one concave region, meeting at a single point)."""
    regions = P.trichotomy_regions(mesh_surface(fig43_mesh(), order))
    by = {c: [r for r in regions if r.cls == c] for c in range(4)}
    assert len(by[1]) == 1 and len(by[2]) == 1 and len(by[0]) == flat
    for r in by[0]:  # isoparametric: the flat regions are the corner patches
        assert len(np.unique(np.round(r.outer, 12), axis=0)) == 4


def test_small_region_next_to_a_corner():
    """A convex region ~0.006 × 0.004 near (1, 0), Lh up to 0.11 (scale 1) inside, next to
    the corner where Lh = 0 (an early core.contours missed it)."""
    z = np.zeros((6, 6))
    z[1:3, 1:3], z[3:5, 3:5] = 1.0, -1.0
    planar = np.zeros((6, 6), bool)
    planar[0:3, 3:6] = planar[3:6, 0:3] = True
    z += np.where(planar, 0.0, np.random.default_rng(7).uniform(-0.1, 0.1, (6, 6)))
    s = mesh_surface(z, 4)
    f = SurfaceForms(s)
    assert f.Lh(np.array([0.996]), np.array([0.003]))[0, 0] > 0.05  # the region is there
    convex = [r for r in P.trichotomy_regions(s) if r.cls == 1]
    assert any(r.outer[:, 0].min() > 0.99 and r.outer[:, 1].max() < 0.01 for r in convex)
