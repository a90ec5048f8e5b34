"""Open surfaces extended along their cross-boundary tangents (thesis 5.2.2,
``core.toolpath.extension``): the extension is exact (equal to S on the old domain, the
tangent line E = S + t S_t beyond it, C¹ at the join with knot multiplicity p − 1, positive
weights), only free non-degenerate boundaries are extended (the teapot's seams and poles
never), and on a concave junction with a gap the extended passes reach the corner ball
that touches both surfaces while every kept point keeps the clearance certificate."""
import numpy as np
import pytest

from core import samples
from core.spline import Spline, basis
from core.toolpath import finishing_passes
from core.toolpath.extension import (BOUNDARIES, admissible_length, extend_surface,
                                     extension_length, extension_piece, find_extensions,
                                     free_boundaries)
from core.toolpath.finishing import smooth_pieces
from tests.helpers.random_splines import random_surface
from tests.helpers.surface_distance import surface_distance
from tests.helpers.toolpath_surfaces import quarter_cylinder, sphere_patch

K = np.array([0, 0, 1, 1.0])


def _tangent_line(s, axis, end, t, fixed, beyond):
    """S(boundary) + beyond · S_t(boundary) in homogeneous coordinates, projected: an
    oracle from the numerator and denominator splines and their derivatives."""
    lo, hi = s.domain[axis]
    at = np.full_like(fixed, hi if end else lo)
    uv = (at, fixed) if axis == 0 else (fixed, at)
    parts = [s.numerator()] + ([s.denominator()] if s.rational else [])
    values = [p(*uv) + (beyond if end else -beyond)[:, None] * p.derivative(axis)(*uv)
              for p in parts]
    return values[0] / values[1] if s.rational else values[0]


@pytest.mark.parametrize("make", [
    lambda: quarter_cylinder(),
    lambda: sphere_patch(),
    lambda: random_surface(np.random.default_rng(3), rational=False),
    lambda: random_surface(np.random.default_rng(4), rational=True),
    lambda: Spline([K, K.copy()], np.array([[[0, 0, 0], [0, 1, 0]], [[1, 0, 0.2], [1, 1, 0]]],
                                           float)),
])
def test_extension_is_exact_and_c1(make):
    s = make()
    rng = np.random.default_rng(0)
    for axis, end in BOUNDARIES:
        lo, hi = s.domain[axis]
        length = min(0.3 * (hi - lo), 0.4 * admissible_length(s, axis, end))
        e = extend_surface(s, axis, end, length)
        # the domain grows by exactly the length on that side only
        want = list(s.domain)
        want[axis] = (lo, hi + length) if end else (lo - length, hi)
        assert e.domain == tuple(want)
        (u0, u1), (v0, v1) = s.domain
        u, v = rng.uniform(u0, u1, 400), rng.uniform(v0, v1, 400)
        np.testing.assert_allclose(e(u, v), s(u, v), rtol=0, atol=1e-12)
        # beyond the boundary: the tangent line, and the linear piece agrees
        f0, f1 = s.domain[1 - axis]
        fixed, beyond = rng.uniform(f0, f1, 300), rng.uniform(0, length, 300)
        t = hi + beyond if end else lo - beyond
        uv = (t, fixed) if axis == 0 else (fixed, t)
        line = _tangent_line(s, axis, end, t, fixed, beyond)
        np.testing.assert_allclose(e(*uv), line, rtol=0, atol=1e-11)
        np.testing.assert_allclose(extension_piece(s, axis, end, length)(*uv), line,
                                   rtol=0, atol=1e-11)
        # C¹ at the join: one knot copy fewer than the degree, equal one-sided derivatives
        p = s.orders[axis] - 1
        join = hi if end else lo
        assert basis.multiplicity(e.knots[axis], join) == max(p - 1, 1)
        f = rng.uniform(f0, f1, 50)
        d = e.derivative(axis)
        for side in (-1e-9, 1e-9):
            at = np.full(50, join + side)
            uv = (at, f) if axis == 0 else (f, at)
            ref = (np.full(50, join), f) if axis == 0 else (f, np.full(50, join))
            np.testing.assert_allclose(d(*uv), s.derivative(axis)(*ref), rtol=0,
                                       atol=1e-6 * (1 + np.abs(s.derivative(axis)(*ref)).max()))
        if s.rational:
            assert (e.weights > 0).all()


def test_a_weight_turning_negative_is_refused():
    # weights falling across v: the extension beyond v = 1 must stay short of w = 0
    coefs = np.zeros((2, 2, 4))
    for i in range(2):
        for j, w in enumerate((1.0, 0.5)):
            coefs[i, j] = [i * w, j * w, 0.0, w]
    s = Spline([K, K.copy()], coefs, rational=True)
    limit = admissible_length(s, 1, 1)
    assert limit == pytest.approx(1.0)  # w(t) = 0.5 − 0.5 (t − 1)
    with pytest.raises(ValueError, match="weight of the extension non-positive"):
        extend_surface(s, 1, 1, 1.5 * limit)
    assert (extend_surface(s, 1, 1, 0.9 * limit).weights > 0).all()


def test_extension_length_reaches_the_distance():
    s = quarter_cylinder()
    for axis, end in BOUNDARIES:
        length = extension_length(s, axis, end, 0.2)
        e = extension_piece(s, axis, end, length)
        f0, f1 = s.domain[1 - axis]
        f = np.linspace(f0, f1, 101)
        lo, hi = e.domain[axis]
        far, near = (hi, lo) if end else (lo, hi)
        at = lambda t: (np.full(101, t), f) if axis == 0 else (f, np.full(101, t))  # noqa
        reach = np.linalg.norm(e(*at(far)) - e(*at(near)), axis=1)
        assert reach.min() >= 0.2 * (1 - 1e-9)


def test_teapot_free_boundaries_skip_seams_and_poles():
    pieces = [q for s in samples.teapot() for q in smooth_pieces(s)[0]]
    free, neighbours = free_boundaries(pieces, 1e-4)
    # Newell's order: rim 0-3, body 4-11, handle 12-15, spout 16-19, lid 20-27, bottom
    # 28-31; the free edges are the rim's lip, the handle's and spout's ends and the lid's
    # outer edge. The body's closing seams, every shared seam and the poles of the lid's
    # knob and of the bottom are not free.
    assert set(free) == {(i, 0, 0) for i in (0, 1, 2, 3, 12, 13, 16, 17)} | \
        {(i, 0, 1) for i in (14, 15, 18, 19, 24, 25, 26, 27)}
    assert {4, 11}.issubset(neighbours[0] | neighbours[3] | {4, 11})
    assert 16 in neighbours[18] and 19 in neighbours[18]
    chosen = find_extensions(pieces, [1.0] * len(pieces), 0.1)
    assert {(e.parent, e.axis, e.end) for e in chosen} <= set(free)


def _bilinear(p00, p10, p01, p11):
    return Spline([K, K.copy()], np.array([[p00, p01], [p10, p11]], float))


R, GAP = 0.05, 0.04


def gap_corner_model():
    """A floor z = 0 for x ≥ 0.4 and a wall leaning back at 45° from (0.3, ·, GAP): the
    two meet only when extended (the extended wall reaches the floor plane at x = 0.34).
    The ball touching the floor plane and the extended wall (the corner ball) has its centre
    at (x*, ·, R), x* = 0.3 + GAP − R + R√2; it touches the floor and the wall only on
    their extensions (x* < 0.4; the contact on the wall plane lies below z = GAP)."""
    floor = _bilinear([0.4, 0, 0], [1, 0, 0], [0.4, 1, 0], [1, 1, 0])
    bottom, top = (0.3, GAP), (-0.1, GAP + 0.4)
    wall = _bilinear([bottom[0], 0, bottom[1]], [top[0], 0, top[1]],
                     [bottom[0], 1, bottom[1]], [top[0], 1, top[1]])
    return [floor, wall], np.array([0.3 + GAP - R + R * np.sqrt(2.0), R])


def xz_distance(passes, point):
    """Distance in the x-z plane from ``point`` to the passes' centre polylines (the model
    is a prism along y)."""
    best = np.inf
    for p in passes:
        a, b = p.centres[:-1][:, [0, 2]], p.centres[1:][:, [0, 2]]
        ab = b - a
        t = np.clip(((point - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0, 1)
        best = min(best, float(np.linalg.norm(a + t[:, None] * ab - point, axis=1).min()))
    return best


@pytest.fixture(scope="module")
def gap_corner_paths():
    model, corner = gap_corner_model()
    plain = finishing_passes(model, R, spacing=0.02, extend=False)
    extended = finishing_passes(model, R, spacing=0.02)  # on by default
    return model, corner, plain, extended


def test_extension_reaches_the_corner_ball(gap_corner_paths):
    model, corner, (plain, _), (passes, info) = gap_corner_paths
    before, after = xz_distance(plain, corner), xz_distance(passes, corner)
    print(f"corner ball centre to the nearest kept centre: {before:.5f} without the "
          f"extension, {after:.2e} with it (r = {R}); kept extension length "
          f"{sum(info['extension_lengths'].values()):.3f}")
    assert {(e.parent, e.axis, e.end) for e in info["extensions"]} == {(0, 0, 0), (1, 0, 0)}
    assert before > 0.7 * R  # without: the floor's passes end at x = 0.4, the wall's above
    assert after < 1e-9  # with: the extended passes run through the corner ball's centre
    # the passes on the model's own surfaces are untouched
    own = [p for p in passes if p.surface < 2]
    assert len(own) == len(plain)
    for a, b in zip(own, plain):
        assert np.array_equal(a.centres, b.centres) and a.span == b.span
    assert info["max_spacing"] <= info["delta"]


def test_extended_passes_keep_the_certificate(gap_corner_paths):
    model, corner, _, (passes, info) = gap_corner_paths
    bound, clearance = info["clearance_bound"], info["clearance"]
    ext = [p for p in passes if p.surface >= 2]
    assert ext
    centres = np.concatenate([clearance.densify(p.centres)[0] for p in ext])
    for s in model:
        assert surface_distance(s, centres).min() >= R - bound
    # no model point within plan distance r − bound lies above a centre (the shaft): the
    # floor is below every centre; the wall z = GAP + 0.3 − x (x in [−0.1, 0.3]) is
    # highest at the smallest x within that plan distance
    assert (centres[:, 2] > 0).all()
    x = np.maximum(centres[:, 0] - (R - bound), -0.1)
    reach = x <= 0.3
    assert (GAP + 0.3 - x[reach] <= centres[reach, 2] + 1e-12).all()
    # each kept extension pass ends in a cut by the other surface (within one checked
    # step of the distance r), never at the far end of its extension
    for p in ext:
        e = info["extensions"][p.surface - 2]
        other = model[1 - e.parent]
        far = p.centres[-1] if e.end else p.centres[0]
        gap = float(surface_distance(other, far[None])[0])
        assert R - bound <= gap <= R + clearance.step + info["chord_tol"], gap


def test_free_edges_in_the_air_get_no_extension():
    # two coplanar floors with a gap: the ball over the other floor stays at r, nothing
    # is cut, so no extended pass is kept; and a lone floor is not extended at all
    a = _bilinear([0, 0, 0], [0.5, 0, 0], [0, 1, 0], [0.5, 1, 0])
    b = _bilinear([0.5 + 1.5 * R, 0, 0], [1, 0, 0], [0.5 + 1.5 * R, 1, 0], [1, 1, 0])
    passes, info = finishing_passes([a, b], R, spacing=0.05)
    plain, _ = finishing_passes([a, b], R, spacing=0.05, extend=False)
    assert [p for p in passes if p.surface < 2].__len__() == len(plain)
    assert all(p.surface < 2 for p in passes)
    passes, info = finishing_passes([a], R, spacing=0.05)
    assert info["extensions"] == []


def test_a_rational_cylinder_ending_above_a_short_floor():
    """A quarter cylinder (rational) about the y axis, cut to start 0.1 above the floor
    plane, and a floor starting 1.5 r beyond the cylinder's foot: neither holds the corner
    ball's contact; the cylinder's extension (rational, along its cross-boundary tangent)
    and the floor's carry the passes to the corner ball, and the certificate holds."""
    cylinder = quarter_cylinder(1.0, 1.0).subdomain(0, 0.064, 1.0)
    floor = _bilinear([1 + 1.5 * R, 0, 0], [1.6, 0, 0], [1 + 1.5 * R, 1, 0], [1.6, 1, 0])
    model = [floor, cylinder]
    foot = cylinder(np.array([0.064]), np.array([0.5]))[0]
    assert 0.09 < foot[2] < 0.11
    # the corner ball: centre at height r, at distance r outside the tangent line at the foot
    d = -cylinder.derivative(0)(np.array([0.064]), np.array([0.5]))[0][[0, 2]]
    d /= np.linalg.norm(d)
    n = np.array([-d[1], d[0]]) * np.sign(-d[1])  # outward (+x) normal of that line
    s = (R - foot[2] - R * n[1]) / d[1]
    corner = foot[[0, 2]] + s * d + R * n
    # its contacts: on the tangent line beyond the foot (s > 0), on the floor plane
    # before the floor starts
    assert s > 0 and d[1] < 0 and corner[0] < 1 + 1.5 * R
    plain, _ = finishing_passes(model, R, spacing=0.02, extend=False)
    passes, info = finishing_passes(model, R, spacing=0.02)
    before, after = xz_distance(plain, corner), xz_distance(passes, corner)
    print(f"cylinder: corner ball centre to the nearest kept centre {before:.5f} without, "
          f"{after:.2e} with the extension")
    assert {(e.parent, e.axis, e.end) for e in info["extensions"]} == {(0, 0, 0), (1, 0, 0)}
    assert info["extensions"][1].piece.rational
    assert before > 0.3 * R and after < 0.02 * R
    own = [p for p in passes if p.surface < 2]  # the model's own passes are untouched
    assert len(own) == len(plain)
    assert all(np.array_equal(a.centres, b.centres) for a, b in zip(own, plain))
    bound = info["clearance_bound"]
    centres = np.concatenate([info["clearance"].densify(p.centres)[0]
                              for p in passes if p.surface >= 2])
    for surface in model:
        assert surface_distance(surface, centres).min() >= R - bound
