"""Ruled approximation (thesis Alg. 5.2, eq. 5.5, 5.7, Lemma 5.1).

Oracles: 10^5 random points per surface where S and the strip R̂ are evaluated
pointwise (‖S - R̂‖ bounds the distance both ways), the ruled property checked pointwise
(R̂(u, v) on the segment C1(u) C2(u)), analytic twists (a hyperbolic paraboloid, sphere
bands are cone frustums) and a finite-difference twist on the wavy surface.
"""
import numpy as np
import pytest

from core.layout import ruled_approximation, ruled_approximations, ruled_twist, sphere
from core.layout.rulings import developable_rulings
from core.samples import teapot, wavy_surface
from core.spline import Spline, bezier

RNG = np.random.default_rng(20261217)
SAMPLES = 100_000


def _params(strip, surface, count):
    """Random (u, v) over the strip's span in S's parametrisation."""
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    lo, hi = strip.span
    if strip.direction == "v":
        v_lo, v_hi = lo, hi
    else:
        u_lo, u_hi = lo, hi
    return RNG.uniform(u_lo, u_hi, count), RNG.uniform(v_lo, v_hi, count)


def _check_strips(surface, strips, tol):
    per = max(SAMPLES // len(strips), 2000)
    worst = 0.0
    for strip in strips:
        assert strip.bound <= tol
        u, v = _params(strip, surface, per)
        gap = np.linalg.norm(surface(u, v) - strip.surface(u, v), axis=-1)
        assert gap.max() <= strip.bound * (1 + 1e-9) + 1e-14
        worst = max(worst, gap.max())
        # R̂ is ruled: R̂(u, v) lies on the segment between the rails at the same u
        along = u if strip.direction == "v" else v
        c1, c2 = strip.rails[0](along), strip.rails[1](along)
        point = strip.surface(u, v)
        d = c2 - c1
        dd = np.einsum("ij,ij->i", d, d)
        ok = dd > 1e-20
        s = np.einsum("ij,ij->i", point - c1, d)[ok] / dd[ok]
        assert s.min() >= -1e-9 and s.max() <= 1 + 1e-9
        off = point[ok] - c1[ok] - s[:, None] * d[ok]
        assert np.abs(off).max() < 1e-9 * max(1.0, np.abs(point).max())
    # the strips tile the domain
    spans = [s.span for s in strips]
    lo, hi = surface.domain[1 if strips[0].direction == "v" else 0]
    assert spans[0][0] == lo and spans[-1][1] == hi
    assert all(a[1] == b[0] for a, b in zip(spans[:-1], spans[1:]))
    return worst


@pytest.mark.parametrize("direction, count", [("v", 16), ("u", 32)])
def test_unit_sphere_at_one_percent(direction, count):
    """Fig. 5.11: the peer's counts (16 bands, 32 gores) or fewer, every bound proven."""
    s = sphere()
    strips = ruled_approximation(s, 0.01, direction)
    assert len(strips) <= count
    worst = _check_strips(s, strips, 0.01)
    assert worst > 0.25 * 0.01  # the bound is not vacuous: it is near the true deviation
    assert all(strip.twist == 0.0 for strip in strips)  # bands / gores: cones, developable


def test_greedy_split_gives_fewer_sphere_strips():
    s = sphere()
    strips = ruled_approximation(s, 0.01, "v", split="greedy")
    assert len(strips) < 16
    _check_strips(s, strips, 0.01)


@pytest.mark.parametrize("direction", ["u", "v"])
def test_teapot_rim_and_body(direction):
    patches = teapot()[:12]
    total = 0
    for patch in patches:
        strips = ruled_approximation(patch, 0.05, direction)
        _check_strips(patch, strips, 0.05)
        total += len(strips)
    assert total <= {"u": 28, "v": 64}[direction]


def test_batched_surfaces_match_one_by_one():
    """ruled_approximations fits the teapot's patches level by level together: the same
    strips as one surface at a time."""
    patches = teapot()[:8]
    together = ruled_approximations(patches, 0.05, "u", "middle")
    for patch, strips in zip(patches, together):
        alone = ruled_approximation(patch, 0.05, "u", "middle")
        assert [s.span for s in strips] == [s.span for s in alone]
        assert np.allclose([s.bound for s in strips], [s.bound for s in alone], rtol=1e-12)


@pytest.mark.parametrize("split", ["curvature", "middle", "greedy"])
def test_wavy_surface(split):
    s = wavy_surface()
    for direction in "uv":
        strips = ruled_approximation(s, 0.02, direction, split=split)
        _check_strips(s, strips, 0.02)


def test_rational_weights_that_do_not_factor():
    """The common-denominator path of 5.3.1: random positive weights on the wavy net."""
    s = wavy_surface()
    w = RNG.uniform(0.5, 2.0, s.shape)
    rat = Spline(s.knots, np.concatenate([s.coefs * w[..., None], w[..., None]], -1), True)
    strips = ruled_approximation(rat, 0.05, "v")
    _check_strips(rat, strips, 0.05)


def _kappa_v_peak(s):
    """Where |κ_n^v| = |⟨n, S_vv⟩| / ‖S_v‖² peaks, by central differences on a grid."""
    u, v = np.meshgrid(np.linspace(0.02, 0.98, 49), np.linspace(0.02, 0.98, 481), indexing="ij")
    h = 1e-4
    su = (s(u + h, v) - s(u - h, v)) / (2 * h)
    sv = (s(u, v + h) - s(u, v - h)) / (2 * h)
    svv = (s(u, v + h) - 2 * s(u, v) + s(u, v - h)) / h ** 2
    n = np.cross(su, sv)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    kappa = np.abs(np.einsum("...c,...c", n, svv)) / np.einsum("...c,...c", sv, sv)
    return v.ravel()[np.argmax(kappa)]


def test_curvature_split_is_at_the_kappa_peak():
    """5.3.2: a bend concentrated near v = 0.3 is split there, not at the middle."""
    knots = np.array([0, 0, 0, 0, 1, 1, 1, 1], float)
    ctrl = np.zeros((4, 4, 3))
    ctrl[..., 0] = np.linspace(0, 1, 4)[:, None]
    ctrl[..., 1] = np.linspace(0, 1, 4)[None, :]
    ctrl[..., 2] = np.array([0.0, 0.9, 0.1, 0.0])[None, :]
    s = Spline([knots, knots], ctrl)
    peak = _kappa_v_peak(s)
    curvature = ruled_approximation(s, 0.01, "v", split="curvature")
    middle = ruled_approximation(s, 0.01, "v", split="middle")
    _check_strips(s, curvature, 0.01)
    cuts = np.array([strip.span[1] for strip in curvature[:-1]])
    assert np.abs(cuts - peak).min() < 5e-3
    dyadic = np.array([strip.span[1] for strip in middle[:-1]]) * 2 ** 12
    assert np.allclose(dyadic, np.round(dyadic))
    assert np.abs(cuts * 2 ** 12 - np.round(cuts * 2 ** 12)).max() > 1e-6


def test_hyperbolic_paraboloid_twist():
    """S = (u, v, uv): σ = 1 / sqrt(1 + s² + u²), max 1 at u = s = 0 (Lemma 5.1)."""
    k = np.array([0, 0, 1, 1], float)
    s = Spline([k, k], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 1]]], float))
    strips = ruled_approximation(s, 1e-6, "v")
    assert len(strips) == 1 and strips[0].bound < 1e-12
    assert strips[0].twist == pytest.approx(1.0, rel=1e-6)


def test_twist_matches_finite_differences():
    s = wavy_surface()
    c1, c2 = s.isocurve(1, 0.3), s.isocurve(1, 0.4)
    u = np.linspace(0, 1, 801)
    h = 1e-6

    def ruled(uu, ss):
        return (1 - ss)[:, None] * c1(uu) + ss[:, None] * c2(uu)

    best = 0.0
    for sv in np.linspace(0, 1, 21):
        ss = np.full_like(u, sv)
        ru = (ruled(np.clip(u + h, 0, 1), ss) - ruled(np.clip(u - h, 0, 1), ss)) / (
            np.clip(u + h, 0, 1) - np.clip(u - h, 0, 1))[:, None]
        rs = c2(u) - c1(u)
        rus = (c2(np.clip(u + h, 0, 1)) - c1(np.clip(u + h, 0, 1)) - c2(np.clip(u - h, 0, 1))
               + c1(np.clip(u - h, 0, 1))) / (np.clip(u + h, 0, 1) - np.clip(u - h, 0, 1))[:, None]
        n = np.cross(ru, rs)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        best = max(best, np.abs(np.einsum("ij,ij->i", n, rus)).max())
    twist = ruled_twist(c1, c2)
    assert best <= twist * (1 + 1e-6)
    assert twist == pytest.approx(best, rel=1e-3)


def _sampled_twist(c1, c2, count=401):
    """max |σ| = |⟨n_r, R_us⟩| pointwise on a (count x 41) grid of (u, s), from the rails'
    exact derivatives evaluated at each point. Where the rails meet (a pole) σ is 0/0:
    points whose ruling normal is rounding-level are left out (σ's limit there is
    approached by the samples next to them)."""
    u = np.linspace(*c1.domain[0], count)
    d1, d2 = c1.derivative()(u), c2.derivative()(u)
    gap = c2(u) - c1(u)
    best = 0.0
    for sv in np.linspace(0, 1, 41):
        n = np.cross((1 - sv) * d1 + sv * d2, gap)
        length = np.linalg.norm(n, axis=1)
        keep = length > 1e-9 * length.max()
        n = n[keep] / length[keep, None]
        best = max(best, np.abs(np.einsum("ij,ij->i", n, (d2 - d1)[keep])).max())
    return best


@pytest.mark.parametrize("patch", [18, 19, 20, 21, 22, 23])
def test_teapot_spout_and_lid_twists_are_finite(patch):
    """The ruling normal's squared norm has negative Bernstein coefficients there though
    it never vanishes: the twist comes from the refined quotient, not ``inf``."""
    for strip in ruled_approximation(teapot()[patch], 0.0828, "v"):
        best = _sampled_twist(*strip.rails)
        assert np.isfinite(strip.twist)
        assert best <= strip.twist * (1 + 1e-6)
        assert strip.twist == pytest.approx(best, rel=1e-2)


def test_pole_strip_twist_is_its_limit():
    """The teapot lid's knob (patches 20-23) collapses to a pole at u = 0: both rails of
    every strip meet there, σ is 0/0, and the twist is its limit by continuity (the
    common factor cancelled, ``core.layout.pole``): finite, an upper bound of the
    sampled σ away from the pole, and tight (within 1 %), at two tolerances."""
    for tol in (0.01, 0.002):
        for strip in ruled_approximation(teapot()[20], tol, "v", split="middle"):
            c1, c2 = strip.rails
            assert np.allclose(c1(0.0), c2(0.0))  # the rails meet: a pole strip
            best = _sampled_twist(c1, c2, 2001)
            assert np.isfinite(strip.twist)
            assert best <= strip.twist * (1 + 1e-6)
            assert strip.twist == pytest.approx(best, rel=1e-2)


def test_flat_surface_is_one_strip():
    k = np.array([0, 0, 0, 1, 1, 1], float)
    g = np.linspace(0, 1, 3)
    ctrl = np.stack([*np.meshgrid(g, g ** 2, indexing="ij"), np.zeros((3, 3))], -1)
    s = Spline([k, k], ctrl)
    strips = ruled_approximation(s, 1e-3)
    assert len(strips) == 1 and strips[0].bound < 1e-12 and strips[0].twist == 0.0



@pytest.mark.parametrize("kwargs, match", [
    (dict(tol=0.0), "tol"), (dict(tol=-1.0), "tol"), (dict(tol=float("nan")), "tol"),
    (dict(tol=0.1, direction="w"), "direction"), (dict(tol=0.1, split="best"), "split")])
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ruled_approximation(sphere(), **kwargs)


def test_not_a_surface():
    with pytest.raises(ValueError, match="surface"):
        ruled_approximation(sphere().isocurve(0, 0.3), 0.1)


def test_developable_rulings_of_a_reparametrised_cylinder():
    """Rails (u, 0, u²) and (φ, 1, φ²) with φ(w) = (w + w²) / 2: a parabolic cylinder,
    developable along C1(u) -- C2(w) with φ(w) = u, twisted along w = u."""
    k2, k4 = np.r_[[0.0] * 3, [1.0] * 3], np.r_[[0.0] * 5, [1.0] * 5]
    rail1 = Spline(k2, np.array([[0, 0, 0], [0.5, 0, 0], [1, 0, 1]], float))  # (u, 0, u²)
    w = np.linspace(0, 1, 5)
    phi = 0.5 * (w + w ** 2)
    basis5 = bezier.bernstein(5, w)  # order 5: the quartic's Bernstein basis at w
    rail2 = Spline(k4, np.linalg.solve(basis5, np.stack([phi, np.ones(5), phi ** 2], 1)))
    t = np.linspace(0, 1, 11)
    p = 0.5 * (t + t ** 2)
    assert np.allclose(rail2(t), np.stack([p, np.ones_like(t), p ** 2], 1))
    assert ruled_twist(rail1, rail2) > 0.01
    rulings = developable_rulings(rail1, rail2)
    assert rulings.kind == "developable"
    u, ww = rulings.uw[:, 0], rulings.uw[:, 1]
    assert np.abs(ww - 0.5 * (np.sqrt(1 + 8 * u) - 1)).max() < 1e-6


def test_developable_rulings_none_and_flat():
    k = np.array([0, 0, 1, 1], float)
    saddle = Spline([k, k], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 1]]], float))
    (strip,) = ruled_approximation(saddle, 1e-6, "v")
    assert strip.developable_rulings().kind == "none"  # det = -1 everywhere
    flat = Spline([k, k], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [2, 1, 0]]], float))
    (strip,) = ruled_approximation(flat, 1e-6, "v")
    assert strip.developable_rulings().kind == "flat"


def test_sphere_bands_are_developable_along_their_rulings():
    strips = ruled_approximation(sphere(), 0.01)
    band = strips[5].developable_rulings()
    assert band.kind == "developable"
    assert np.abs(band.uw[:, 0] - band.uw[:, 1]).max() < 1e-6  # the meridians themselves
