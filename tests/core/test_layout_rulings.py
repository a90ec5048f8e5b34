"""Developable rulings used in the layout (issue 12): the strip laid out along the
monotone branch of F(u, w) = det(C1'(u), C2'(w), C2(w) - C1(u)) = 0, its proven bound,
twist and unrolling.

Oracles: surfaces built as ruled surfaces between rails whose developable rulings are
known in closed form (a cylinder and a cone over a cubic arc, the top rail reparametrised
by φ(w) = 0.8 w + 0.2 w², so C2(w) lies on the ruling through C1(φ(w))); the flat layout
of a cylinder is a strip with straight rails and rungs of the cylinder's height, a cone's
rungs meet in the apex's image; the distance bound checked both ways by dense sampling
with a foot-point polish (Gauss-Newton), on those surfaces and on the whole teapot.
"""
import numpy as np
import pytest

from core.layout import paper_layout, ruled_approximation, ruled_approximations, ruled_twist
from core.layout.rulings import (correspondence_bound, correspondence_estimate,
                                 monotone_correspondence, rail_screens)
from core.layout.twist import isoparametric_developable
from core.layout.unrolling import triangle_areas, unroll
from core.samples import teapot
from core.spline import Spline, bezier

RNG = np.random.default_rng(1218)
ARC = np.array([[1.0, 0.0], [1.0, 0.5523], [0.5523, 1.0], [0.0, 1.0]])  # ~ a quarter circle


def _phi(w):
    return 0.8 * w + 0.2 * w ** 2


def _arc(u):
    """The cubic base curve B(u) in the plane z = 0."""
    xy = bezier.bernstein(4, np.atleast_1d(u)) @ ARC
    return np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)


def _sextic(points_at):
    """The degree-6 Bezier curve through points_at(w) at 7 parameters (exact for a
    polynomial of degree <= 6 in w)."""
    w = np.linspace(0.0, 1.0, 7)
    return np.linalg.solve(bezier.bernstein(7, w), points_at(w))


def _ruled_between(rail1, rail2):
    """S(u, v) = (1 - v) C1(u) + v C2(u): the isoparametric ruled surface itself."""
    k7, k2 = np.r_[[0.0] * 7, [1.0] * 7], np.r_[[0.0] * 2, [1.0] * 2]
    return Spline([k7, k2], np.stack([rail1, rail2], axis=1))


def _cylinder():
    lift = np.array([0.0, 0.0, 1.0])
    return _ruled_between(_sextic(_arc), _sextic(lambda w: _arc(_phi(w)) + lift))


APEX = np.array([0.0, 0.0, 2.0])


def _cone():
    return _ruled_between(_sextic(_arc),
                          _sextic(lambda w: APEX + 0.5 * (_arc(_phi(w)) - APEX)))


def _gauss_newton(f, x, lo, hi, target, steps=12, h=1e-7):
    """Foot points of ``target`` on f over the box [lo, hi] (Gauss-Newton with a central
    difference Jacobian, clamped): the distances found, each an upper end of the true
    distance (a point of the surface)."""
    for _ in range(steps):
        r = f(x) - target
        J = np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(2)], -1)
        JTJ = np.einsum("nki,nkj->nij", J, J) + 1e-18 * np.eye(2)
        step = np.linalg.solve(JTJ, np.einsum("nki,nk->ni", J, r)[..., None])[..., 0]
        x = np.clip(x - step, lo, hi)
    return np.linalg.norm(f(x) - target, axis=1)


def _work(surface, strip):
    """S with the rail parameter first: (t, v) -> S, v along the strip's span."""
    if strip.direction == "v":
        return lambda x: surface(x[:, 0], x[:, 1])
    return lambda x: surface(x[:, 1], x[:, 0])


def _sampled_distance(surface, strip, count):
    """max over ``count`` points each way of the distance between S over the span and
    the strip laid out (strip.points), foot points polished from the parametric guess."""
    (t0, t1) = strip.rails[0].domain[0]
    v0, v1 = strip.span
    S = _work(surface, strip)
    t, s = RNG.uniform(t0, t1, count), RNG.uniform(0, 1, count)
    on_strip = strip.points(t, s)
    to_s = _gauss_newton(S, np.stack([t, v0 + s * (v1 - v0)], 1), [t0, v0], [t1, v1],
                         on_strip)
    t, v = RNG.uniform(t0, t1, count), RNG.uniform(v0, v1, count)
    on_s = S(np.stack([t, v], 1))
    D = lambda x: strip.points(x[:, 0], x[:, 1])  # noqa: E731
    to_strip = _gauss_newton(D, np.stack([t, (v - v0) / (v1 - v0)], 1), [t0, 0.0], [t1, 1.0],
                             on_s)
    return max(float(to_s.max()), float(to_strip.max()))


@pytest.mark.parametrize("make", [_cylinder, _cone])
def test_reparametrised_cylinder_and_cone_use_their_developable_rulings(make):
    surface, tol = make(), 0.1
    (iso,) = ruled_approximation(surface, tol, "v", rulings="iso")
    (strip,) = ruled_approximation(surface, tol, "v", rulings="auto")
    assert iso.ruling == "isoparametric" and iso.twist > 0.05  # S itself is twisted
    assert strip.ruling == "developable" and strip.correspondence is not None
    # the branch found is the closed-form one: C2(w) on the ruling through C1(φ(w))
    u, w = strip.correspondence.T
    assert np.abs(u - _phi(w)).max() < 2e-3
    # twist ≈ 0 up to the contour tolerance: on F = 0 at the vertices, off it by the chord
    # error (1e-3 of the domain) at the midpoints, where the isoparametric strip is off by
    # |u - w| ~ 0.05
    assert strip.twist < 0.05 * iso.twist
    # bound: the iso bound (S is ruled: 0 to rounding) + the correspondence's deviation
    assert iso.bound < 1e-12
    assert strip.bound == pytest.approx(strip.iso_bound + correspondence_bound(
        *strip.rails, strip.correspondence), rel=1e-12)
    assert strip.bound <= tol
    assert _sampled_distance(surface, strip, 20_000) <= strip.bound


def test_unrolled_cylinder_is_a_flat_strip_without_creases():
    surface, tol = _cylinder(), 0.1
    (strip,) = ruled_approximation(surface, tol, "v", rulings="auto")
    (iso,) = ruled_approximation(surface, tol, "v", rulings="iso")
    (piece,) = unroll([strip], 0.01)
    (iso_piece,) = unroll([iso], 0.01)
    for p in (piece, iso_piece):
        assert p.edge_error < 1e-9 and p.chord_bound <= 0.01
        assert p.area2d() == pytest.approx(p.area3d(), rel=1e-9)
    m = piece.count
    # pairs along the correspondence: rail B's parameters are rail A's images
    assert np.allclose(piece.params, np.interp(piece.params_b, *strip.correspondence[:, ::-1].T))
    # every rung is a ruling of the cylinder: length 1 (its height) up to the contour's
    # chord error squared; the isoparametric rungs are slanted
    rung = np.linalg.norm(piece.points3d[m:] - piece.points3d[:m], axis=1)
    iso_rung = np.linalg.norm(iso_piece.points3d[iso_piece.count:]
                              - iso_piece.points3d[:iso_piece.count], axis=1)
    assert np.abs(rung - 1).max() < 1e-5 < 1e-3 < np.abs(iso_rung - 1).max()
    # on paper a cylinder is a rectangle: rail A straight, rail B parallel to it at 1
    A2, B2 = piece.points2d[:m], piece.points2d[m:]
    axis = (A2[-1] - A2[0]) / np.linalg.norm(A2[-1] - A2[0])
    normal = np.array([-axis[1], axis[0]])
    assert np.abs((A2 - A2[0]) @ normal).max() < 1e-4
    assert np.abs((B2 - A2[0]) @ normal - 1).max() < 1e-4


def test_unrolled_cone_rungs_meet_at_the_apex():
    surface = _cone()
    spread = {}
    for rulings in ("auto", "iso"):
        (strip,) = ruled_approximation(surface, 0.1, "v", rulings=rulings)
        (piece,) = unroll([strip], 0.01)
        assert piece.edge_error < 1e-9
        m = piece.count
        A2, B2 = piece.points2d[:m], piece.points2d[m:]
        # a ruling through the apex reaches it at twice B's distance from A
        apex2 = A2 + 2.0 * (B2 - A2)
        spread[rulings] = np.ptp(apex2, axis=0).max()
        if rulings == "auto":
            slant = np.linalg.norm(piece.points3d[:m] - APEX, axis=1)
            assert np.linalg.norm(A2 - apex2.mean(0), axis=1) == pytest.approx(slant, abs=2e-3)
    # first order in the contour's chord error (1e-3 of the domain): the paired rail
    # points are on the branch's chords, not on the branch
    assert spread["auto"] < 2e-3 < 2e-2 < spread["iso"]


def test_circular_cylinder_keeps_its_isoparametric_rulings():
    """A rational circle swept along z: the isoparametric rulings are developable already
    (σ's numerator vanishes), so they are used, with twist 0."""
    r2 = np.sqrt(0.5)
    ring = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                     [1, 0]], float)
    weights = np.array([1, r2, 1, r2, 1, r2, 1, r2, 1])
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) / 4
    pts = np.zeros((9, 2, 4))
    pts[:, :, :2] = ring[:, None] * weights[:, None, None]
    pts[:, 1, 2] = 2.0 * weights
    pts[:, :, 3] = weights[:, None]
    cylinder = Spline([knots, np.array([0, 0, 1, 1], float)], pts, rational=True)
    (strip,) = ruled_approximation(cylinder, 1e-3, "v", rulings="auto")
    assert strip.ruling == "developable" and strip.correspondence is None
    assert strip.twist == 0.0 and strip.bound <= 1e-3


def test_hyperbolic_paraboloid_falls_back_to_isoparametric():
    k = np.array([0, 0, 1, 1], float)
    saddle = Spline([k, k], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 1]]], float))
    (strip,) = ruled_approximation(saddle, 0.1, "v", rulings="auto")
    assert strip.ruling == "isoparametric" and strip.correspondence is None
    assert strip.twist == pytest.approx(1.0, rel=1e-3)


def test_monotone_correspondence_rejects_fans_and_snaps_corners():
    assert monotone_correspondence(np.array([[0.0, 1e-8], [0.5, 0.5], [1.0, 1.0]]),
                                   (0.0, 1.0))[0].tolist() == [0.0, 0.0]
    assert monotone_correspondence(np.array([[0.0, 0.0], [0.0, 0.5], [1.0, 1.0]]),
                                   (0.0, 1.0)) is None


def _sampled_developable_twist(strip, count):
    """max |σ| of the developable strip D(t, s) = (1 - s) C1(a(t)) + s C2(b(t)) at
    ``count`` random (t, s) and at the correspondence's segment midpoints, from the
    rails and the piecewise-linear a, b (``strip.rail_parameters``), not from the
    reparametrised rails the bound is computed on: σ = ⟨D_t × D_s, D_ts⟩ / ‖D_t × D_s‖
    with D_t = (1 - s) a' C1'(a) + s b' C2'(b), D_s = C2(b) - C1(a), D_ts = b' C2'(b) -
    a' C1'(a) (Lemma 5.1)."""
    from core.algebra import derivative

    uw = strip.correspondence
    tk = 0.5 * (uw[:, 0] + uw[:, 1])
    t = np.concatenate([RNG.uniform(tk[0], tk[-1], count), 0.5 * (tk[:-1] + tk[1:])])
    s = np.concatenate([RNG.uniform(0.0, 1.0, count), np.full(len(tk) - 1, 0.5)])
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    da = (uw[k + 1, 0] - uw[k, 0]) / (tk[k + 1] - tk[k])
    db = (uw[k + 1, 1] - uw[k, 1]) / (tk[k + 1] - tk[k])
    a, b = strip.rail_parameters(t)
    c1, c2 = strip.rails
    d1, d2 = da[:, None] * derivative(c1)(a), db[:, None] * derivative(c2)(b)
    normal = np.cross((1 - s)[:, None] * d1 + s[:, None] * d2, c2(b) - c1(a))
    sigma = np.einsum("nc,nc->n", normal, d2 - d1) / np.linalg.norm(normal, axis=1)
    return float(np.abs(sigma).max())


@pytest.mark.parametrize("make", [_cylinder, _cone])
def test_developable_strip_twist_is_a_proven_max(make):
    """``.twist`` of a strip on a developable correspondence is the hull maximum of the
    exact σ² of D (``rulings.developable_twist``): above σ sampled at 10⁵ points (and
    at every segment midpoint, where D is furthest from F = 0), and tight."""
    (strip,) = ruled_approximation(make(), 0.1, "v", rulings="auto")
    assert strip.correspondence is not None
    sampled = _sampled_developable_twist(strip, 100_000)
    assert 0 < sampled <= strip.twist <= 1.01 * sampled


def test_bad_rulings_option():
    with pytest.raises(ValueError, match="rulings"):
        ruled_approximation(_cylinder(), 0.1, rulings="best")
    with pytest.raises(ValueError, match="rulings"):
        paper_layout([_cylinder()], 0.1, rulings=True)


def test_teapot_with_developable_rulings_keeps_every_bound():
    """The whole teapot at 1 % of its diagonal, ruled along u (where most strips find a
    developable correspondence): every strip's proven bound <= tol and above the
    distance sampled both ways with foot-point polish; the layout's pieces keep their
    edge lengths."""
    pot = teapot()
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in pot])
    tol = 0.01 * float(np.linalg.norm(pts.max(0) - pts.min(0)))
    strips = ruled_approximations(pot, tol, "u", rulings="auto")
    used = [s for st in strips for s in st if s.correspondence is not None]
    assert len(used) >= 20
    total = sum(len(st) for st in strips)
    per = 100_000 // total
    for surface, surface_strips in zip(pot, strips):
        for strip in surface_strips:
            assert strip.bound <= tol
            assert _sampled_distance(surface, strip, per) <= strip.bound * (1 + 1e-9)
    for strip in used:  # the contour's chord error (CONTOUR_RTOL) sets the residual twist
        iso_twist = ruled_twist(*strip.rails)
        # a proven max of |σ| over D (sampled below it)
        assert _sampled_developable_twist(strip, 2_000) <= strip.twist * (1 + 1e-9)
        assert strip.twist <= iso_twist
        assert strip.twist < 0.3 * iso_twist or iso_twist < 1e-3
    pieces = [p for i, st in enumerate(strips) for p in unroll(st, tol, i)]
    assert max(p.edge_error for p in pieces) < 1e-9
    assert max(p.chord_bound for p in pieces) <= tol
    flat = sum(triangle_areas(p.points2d, p.triangles).sum() for p in pieces)
    assert flat == pytest.approx(sum(p.area3d() for p in pieces), rel=1e-9)


def test_batched_rail_screens_equal_the_per_strip_ones():
    """rail_screens on control points (teapot: polynomial single-Bezier rails) against the
    exact algebra of twist.isoparametric_developable and correspondence_estimate."""
    pot, pairs = teapot(), []
    for direction in ("u", "v"):
        pairs += [s.rails for st in ruled_approximations(pot, 0.05, direction, "middle")
                  for s in st]
    cylinder = _cylinder()  # a lone pair of order-7 rails
    pairs.append((cylinder.isocurve(1, 0.0), cylinder.isocurve(1, 1.0)))
    developable, estimate = rail_screens(pairs)
    assert developable.any() and not developable.all()
    for (c1, c2), flag, value in zip(pairs, developable, estimate):
        assert flag == isoparametric_developable(c1, c2)
        assert value == pytest.approx(correspondence_estimate(c1, c2), rel=1e-9, abs=1e-15)
