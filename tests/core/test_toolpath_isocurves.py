"""Alg. 5.1 adaptive isocurves: coverage and spacing proven pointwise (10^5 random points
per surface), exact sub-isocurves, the symbolic Δ² against core.algebra, and the saving
against uniform complete isocurves with the same guarantee."""
import numpy as np
import pytest

from core import samples
from core.algebra import dot, subtract
from core.toolpath import adaptive_isocurves, adaptive_isocurves_batch, uniform_isocurves
from core.toolpath.spacing import RunningNet, squared_spacing
from tests.helpers.toolpath_surfaces import quarter_cylinder, steep_wall, teapot_body, wavy_issue

SURFACES = {
    "wavy": (wavy_issue, 0.01),
    "teapot_body": (teapot_body, 0.05),
    "teapot_lid": (lambda: samples.teapot()[20], 0.05),  # a pole at u = 0
    "steep_wall": (steep_wall, 0.02),
    "quarter_cylinder": (quarter_cylinder, 0.05),  # rational, vertical at one end
}


def _point(surface, direction, run, fixed):
    return surface(run, fixed) if direction == "u" else surface(fixed, run)


def _coverage(surface, result, n_points, rng):
    """For random (run, fixed): the nearest sub-isocurves below and above ``fixed`` among
    those whose span covers ``run``; returns their iso-distance at ``run``."""
    d = result.direction
    run_axis, fixed_axis = (0, 1) if d == "u" else (1, 0)
    (r0, r1), (s0, s1) = surface.domain[run_axis], surface.domain[fixed_axis]
    run = rng.uniform(r0, r1, n_points)
    fixed = rng.uniform(s0, s1, n_points)
    F = np.array([c.fixed for c in result])
    T0 = np.array([c.span[0] for c in result])
    T1 = np.array([c.span[1] for c in result])
    if result.closed:  # the seam is reported once, at the low end; it is also the top
        seam = F == s0
        F, T0, T1 = np.r_[F, F[seam] * 0 + s1], np.r_[T0, T0[seam]], np.r_[T1, T1[seam]]
    out = np.empty(n_points)
    for chunk in np.array_split(np.arange(n_points), 20):
        covers = (T0[None] <= run[chunk, None]) & (run[chunk, None] <= T1[None])
        below = np.where(covers & (F[None] <= fixed[chunk, None]), F[None], -np.inf).max(1)
        above = np.where(covers & (F[None] >= fixed[chunk, None]), F[None], np.inf).min(1)
        assert np.all(np.isfinite(below)) and np.all(np.isfinite(above)), "point not covered"
        gap = _point(surface, d, run[chunk], below) - _point(surface, d, run[chunk], above)
        out[chunk] = np.linalg.norm(gap, axis=-1)
    return out


@pytest.mark.parametrize("name", sorted(SURFACES))
@pytest.mark.parametrize("direction", ["u", "v"])
def test_coverage_and_spacing_pointwise(name, direction):
    make, delta = SURFACES[name]
    surface = make()
    result = adaptive_isocurves(surface, delta, direction)
    assert result.max_spacing <= delta
    dist = _coverage(surface, result, 100_000, np.random.default_rng(11))
    assert dist.max() <= result.max_spacing * (1 + 1e-9) + 1e-12
    # the certificate is not loose: the spacing really gets close to delta somewhere
    assert dist.max() >= 0.5 * delta


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_curves_are_exact_isocurves(name):
    surface = SURFACES[name][0]()
    for direction in "uv":
        result = adaptive_isocurves(surface, SURFACES[name][1], direction)
        for c in list(result)[:: max(1, len(result) // 40)]:
            t = np.linspace(*c.span, 9)
            assert c.curve.domain[0] == pytest.approx(c.span, abs=1e-14)
            expected = _point(surface, direction, t, np.full_like(t, c.fixed))
            np.testing.assert_allclose(c.curve(t), expected, atol=1e-12)


def test_closed_body_starts_one_level_down():
    result = adaptive_isocurves(teapot_body(), 0.05, "u")
    assert result.closed
    fixed = sorted({c.fixed for c in result})
    assert fixed[0] == 0.0 and 1.0 not in fixed and 0.5 in fixed
    assert not adaptive_isocurves(teapot_body(), 0.05, "v").closed


def test_pairs_certificate_holds_on_symbolic_spacing():
    """Every final pair's bound against the Δ² built by core.algebra (subtract, dot) and
    its sampled maximum; the batched coefficients against the algebra's spline."""
    surface = wavy_issue()
    result = adaptive_isocurves(surface, 0.05, "u")
    net = RunningNet(surface, 0)
    for s_lo, s_hi, t0, t1, bound in result.pairs[::7]:
        c1 = surface.isocurve(1, s_lo).subdomain(0, t0, t1)
        c2 = surface.isocurve(1, s_hi).subdomain(0, t0, t1)
        diff = subtract(c1, c2)
        d2 = dot(diff, diff)
        t = np.linspace(t0, t1, 50)
        assert d2(t).max() <= bound * (1 + 1e-12)
        assert bound <= 0.05 ** 2
    piece = 2
    num, den = squared_spacing(net, np.array([0.1]), np.array([0.3]), np.array([piece]),
                               np.array([0.25]), np.array([0.75]))
    lo, hi = net.breaks[piece], net.breaks[piece + 1]
    t = np.linspace(0, 1, 11)
    from core.spline.bezier import evaluate
    ours = evaluate(np.repeat(num, 11, 0), t) / evaluate(np.repeat(den, 11, 0), t)
    diff = subtract(surface.isocurve(1, 0.1), surface.isocurve(1, 0.3))
    np.testing.assert_allclose(ours, dot(diff, diff)(lo + (hi - lo) * (0.25 + 0.5 * t))[:, 0],
                               rtol=1e-12, atol=1e-15)


def test_rational_spacing_matches_algebra():
    surface = quarter_cylinder()
    net = RunningNet(surface, 1)  # running along the axis y, fixed angle parameter
    num, den = squared_spacing(net, np.array([0.2]), np.array([0.7]), np.array([0]),
                               np.array([0.0]), np.array([1.0]))
    from core.spline.bezier import evaluate
    t = np.linspace(0, 1, 7)
    ours = evaluate(np.repeat(num, 7, 0), t) / evaluate(np.repeat(den, 7, 0), t)
    diff = subtract(surface.isocurve(0, 0.2), surface.isocurve(0, 0.7))
    np.testing.assert_allclose(ours, dot(diff, diff)(t)[:, 0], rtol=1e-12)


@pytest.mark.parametrize("direction", ["u", "v"])
def test_adaptive_beats_uniform(direction):
    surface = wavy_issue()
    adaptive = adaptive_isocurves(surface, 0.01, direction)
    count, length, _ = uniform_isocurves(surface, 0.01, direction)
    assert adaptive.total_length < length
    print(f"{direction}: adaptive {len(adaptive)} / {adaptive.total_length:.1f}, uniform "
          f"{count} / {length:.1f}, ratio {length / adaptive.total_length:.2f}")


def test_lengths_match_sampled_polyline():
    surface = wavy_issue()
    for c in list(adaptive_isocurves(surface, 0.05, "v"))[::5]:
        pts = c.curve(np.linspace(*c.span, 4001))
        assert c.length == pytest.approx(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum(),
                                         rel=1e-6)


@pytest.mark.parametrize("direction", ["u", "v"])
def test_batch_equals_lone_calls_bit_for_bit(direction):
    """One recursion over many surfaces of mixed kinds (polynomial bicubics, a rational
    one, a closed C0 body, a pole, the teapot patches) gives each surface exactly its
    lone call's curves, lengths, pairs and proof."""
    surfaces = [wavy_issue(), quarter_cylinder(), teapot_body(), samples.teapot()[20],
                steep_wall()] + samples.teapot()[:12]
    for delta in (0.01, 0.05):
        batch = adaptive_isocurves_batch(surfaces, delta, direction)
        assert len(batch) == len(surfaces)
        for surface, b in zip(surfaces, batch):
            a = adaptive_isocurves(surface, delta, direction)
            assert len(a) == len(b) > 0
            for field in ("fixed", "t0", "t1", "lengths", "pairs"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
            assert (a.max_spacing, a.closed, a.levels, a.total_length) == \
                (b.max_spacing, b.closed, b.levels, b.total_length)
            assert [(c.fixed, c.span, c.length) for c in a] == \
                [(c.fixed, c.span, c.length) for c in b]
    assert adaptive_isocurves_batch([], 0.05, direction) == []


def test_batch_bad_input_names_the_surface():
    with pytest.raises(ValueError, match=r"surfaces\[1\]: surface"):
        adaptive_isocurves_batch([wavy_issue(), wavy_issue().isocurve(0, 0.5)], 0.05)
    with pytest.raises(ValueError, match="delta"):
        adaptive_isocurves_batch([wavy_issue()], -1.0)
    with pytest.raises(ValueError, match="delta"):
        adaptive_isocurves_batch([], -1.0)
    with pytest.raises(ValueError, match=r"surfaces\[0\]: delta .* \(tol\)"):
        adaptive_isocurves_batch([quarter_cylinder(), wavy_issue()], 0.001, "u", tol=0.01)


@pytest.mark.parametrize("bad, message", [
    (dict(delta=0.0), "delta"), (dict(delta=-1.0), "delta"), (dict(delta=np.nan), "delta"),
    (dict(direction="w"), "direction")])
def test_bad_input(bad, message):
    args = dict(delta=0.05, direction="u") | bad
    with pytest.raises(ValueError, match=message):
        adaptive_isocurves(wavy_issue(), **args)
    with pytest.raises(ValueError, match="surface"):
        adaptive_isocurves(wavy_issue().isocurve(0, 0.5), 0.05)
