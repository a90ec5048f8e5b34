"""Self-intersections of offsets (thesis 3.4): trimmed curve offsets keep no loop and no
point closer than d - tol to the curve (checked by dense sampling, independently of the
trimming code); surface offsets flag their flipped regions (eq. 3.9)."""
import numpy as np
import pytest

from core import Spline
from core.offset import offset, offset_self_intersection, trimmed_offset
from core.samples import wavy_surface

R2 = np.sqrt(0.5)
TOL = 1e-4


def ellipse(a=1.0, b=0.4):
    pts = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                    (1, 0)], float) * [a, b]
    w = np.array([1, R2, 1, R2, 1, R2, 1, R2, 1])
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float)
    return Spline(knots, np.concatenate([pts * w[:, None], w[:, None]], axis=1), True)


def peanut():
    """Closed (periodic, unclamped) cubic with a narrow waist: width about 0.8."""
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rad = 1 + 0.6 * np.cos(2 * th)
    pts = np.stack([rad * np.cos(th), rad * np.sin(th)], axis=1)
    return Spline(np.arange(31.0), np.concatenate([pts, pts[:3]]))


def bend():
    """Open cubic with a tight bend (radius of curvature 0.2 at the apex)."""
    ctrl = np.array([(-1.0, 1.0), (-0.5, 0.3), (-0.1, 0.0), (0.1, 0.0), (0.5, 0.3),
                     (1.0, 1.0)])
    knots = np.array([0, 0, 0, 0, 1, 2, 3, 3, 3, 3], float) / 3
    return Spline(knots, ctrl)


def dense(pieces, count=1500):
    return [p(np.linspace(*p.domain[0], count)) for p in pieces]


def min_distance(points, curve, count=8000):
    """Brute-force distance from points to a dense polyline of the curve (within the
    chords' sag, below 1e-6 here, of the distance to the curve)."""
    (lo, hi), = curve.domain
    samples = curve(np.linspace(lo, hi, count))
    a, b = samples[:-1], samples[1:]
    ab = b - a
    out = np.empty(len(points))
    for start in range(0, len(points), 256):
        p = points[start:start + 256, None, :]
        s = np.clip(np.sum((p - a) * ab, -1) / np.sum(ab * ab, -1), 0, 1)
        out[start:start + 256] = np.linalg.norm(a + s[..., None] * ab - p, axis=-1).min(1)
    return out


def crossings(polylines):
    """Proper crossings between the segments of the polylines (not at shared ends)."""
    segs, owner, index = [], [], []
    for k, poly in enumerate(polylines):
        segs.append(np.stack([poly[:-1], poly[1:]], axis=1))
        owner.append(np.full(len(poly) - 1, k))
        index.append(np.arange(len(poly) - 1))
    segs, owner, index = np.concatenate(segs), np.concatenate(owner), np.concatenate(index)
    p, r = segs[:, 0], segs[:, 1] - segs[:, 0]
    found = 0
    for start in range(0, len(segs), 512):
        sl = slice(start, start + 512)
        qp = p[None, :] - p[sl, None]
        den = r[sl, None, 0] * r[None, :, 1] - r[sl, None, 1] * r[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (qp[..., 0] * r[None, :, 1] - qp[..., 1] * r[None, :, 0]) / den
            u = (qp[..., 0] * r[sl, None, 1] - qp[..., 1] * r[sl, None, 0]) / den
        eps = 1e-9
        hit = (s > eps) & (s < 1 - eps) & (u > eps) & (u < 1 - eps) & (den != 0)
        same = (owner[sl, None] == owner[None, :]) & (np.abs(index[sl, None] - index[None, :])
                                                      <= 1)
        hit &= ~same
        found += int(hit.sum())
    return found // 2


def check_clean(curve, d, pieces, bound):
    assert bound <= TOL
    polys = dense(pieces)
    assert crossings(polys) == 0
    pts = np.concatenate(dense(pieces, 500))
    assert min_distance(pts, curve).min() >= abs(d) - TOL - 1e-6
    # no backwards part left: the offset runs along the curve (τ >= 0)
    from core import algebra
    dc, (lo, hi) = algebra.derivative(curve), curve.domain[0]
    for p in pieces:
        t = np.linspace(*p.domain[0], 400)
        assert np.all(np.sum(dc(t) * algebra.derivative(p)(t), axis=1) >= 0)
        assert lo <= p.domain[0][0] < p.domain[0][1] <= hi


def test_local_loops_are_trimmed():
    """Fig. 3.10/3.12: the inner offset of an ellipse by more than its smallest radius of
    curvature (0.16) has a swallowtail at each end; τ < 0 between the cusps."""
    c, d = ellipse(), 0.25
    off, _ = offset(c, d, TOL, method="perturb")
    (lo, hi), = c.domain
    t = np.linspace(lo, hi, 20001)
    from core import algebra
    tau = np.sum(algebra.derivative(c)(t) * algebra.derivative(off)(t), axis=1)
    assert np.any(tau < 0)   # the untrimmed offset runs backwards near the vertices
    pieces, bound = trimmed_offset(c, d, TOL)
    assert len(pieces) == 2   # the upper and the lower arc, meeting at the crossings
    check_clean(c, d, pieces, bound)
    ends = np.array([p(np.array(p.domain[0])) for p in pieces]).reshape(-1, 2)
    assert np.allclose(ends[1], ends[2], atol=1e-9) and np.allclose(ends[3], ends[0],
                                                                      atol=1e-9)


def test_global_loops_are_trimmed():
    """Fig. 3.11/3.13: the inner offset of a peanut by more than half its waist crosses
    itself at the waist; the loops closer than d are purged, the two lobes stay."""
    c, d = peanut(), 0.5
    pieces, bound = trimmed_offset(c, d, TOL)
    check_clean(c, d, pieces, bound)
    assert len(pieces) == 3   # right lobe split by the seam, then the left lobe
    x = [p(np.array([np.mean(p.domain[0])]))[0, 0] for p in pieces]
    assert x[0] > 0 and x[1] < 0 and x[2] > 0


def test_open_curve_with_a_tight_bend():
    c, d = bend(), 0.3
    pieces, bound = trimmed_offset(c, d, TOL)
    assert len(pieces) == 2
    check_clean(c, d, pieces, bound)
    (lo, hi), = c.domain
    assert pieces[0].domain[0][0] == lo and pieces[1].domain[0][1] == hi


def test_no_loop_gives_one_piece():
    c = ellipse()
    pieces, bound = trimmed_offset(c, -0.3, TOL)   # outwards
    assert len(pieces) == 1 and pieces[0].domain == c.domain
    check_clean(c, -0.3, pieces, bound)


def test_trimmed_offset_bad_input():
    with pytest.raises(ValueError, match="tolerance"):
        trimmed_offset(ellipse(), 0.1, 0)
    with pytest.raises(ValueError, match="planar curve"):
        trimmed_offset(wavy_surface(), 0.1, 1e-3)


# -------------------------------------------------------------------- surfaces
def _normal(s, u, v, h=1e-6):
    return np.cross(s(u + h, v) - s(u - h, v), s(u, v + h) - s(u, v - h))


def test_surface_self_intersection_flag_and_regions():
    s = wavy_surface()
    small, _ = offset(s, 0.2, 1e-2)
    ok = offset_self_intersection(s, small)
    assert not ok.self_intersects and ok.lower > 0 and ok.warning is None
    assert ok.contours is None

    big, _ = offset(s, 1.0, 1e-2)
    bad = offset_self_intersection(s, big)
    assert bad.self_intersects and bad and bad.min_value < 0
    assert "self-intersects" in bad.warning
    # ν is the property spline: it is negative where the offset's normal flips
    u, v = map(np.atleast_1d, bad.min_at)
    u, v = np.clip(u, 1e-5, 1 - 1e-5), np.clip(v, 1e-5, 1 - 1e-5)
    assert np.sum(_normal(s, u, v) * _normal(big, u, v)) < 0
    assert bad.nu(u, v)[0, 0] < 0
    rng = np.random.default_rng(9)
    uu, vv = rng.uniform(0.01, 0.99, 4000), rng.uniform(0.01, 0.99, 4000)
    sign = np.sign(np.sum(_normal(s, uu, vv) * _normal(big, uu, vv), axis=1))
    nu = bad.nu(uu, vv)[:, 0]
    clear = np.abs(nu) > 1e-6 * np.abs(nu).max()
    assert np.all(np.sign(nu[clear]) == sign[clear])
    # the boundary contours lie on ν = 0
    assert bad.contours is not None and len(bad.contours.polylines) > 0
    pts = np.concatenate(bad.contours.polylines)
    assert np.abs(bad.nu(pts[:, 0], pts[:, 1])[:, 0]).max() <= 1e-6 * np.abs(nu).max()


def test_surface_self_intersection_bad_input():
    with pytest.raises(ValueError, match="3-D surface"):
        offset_self_intersection(ellipse(), ellipse())


def test_surface_self_intersection_regions_have_areas():
    s = wavy_surface()
    big, _ = offset(s, 1.0, 1e-2)
    bad = offset_self_intersection(s, big)
    assert bad.regions and all(r.sign < 0 for r in bad.regions)
    for r in bad.regions:
        u, v = r.point
        assert bad.nu(np.array([u]), np.array([v]))[0, 0] < 0
        assert r.area_uv > 0


def test_planar_3d_curve_is_trimmed_in_its_plane():
    c = ellipse()
    rot = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    if rot[2, 2] < 0:
        rot = rot @ np.diag([1.0, -1.0, -1.0])
    cart, w = c.cartesian_coefs(), c.weights
    lifted = np.concatenate([cart, np.zeros((len(cart), 1))], axis=1) @ rot.T
    c3 = Spline(c.knots, np.concatenate([lifted * w[:, None], w[:, None]], axis=1), True)
    pieces, bound = trimmed_offset(c3, 0.25, TOL)
    flat, _ = trimmed_offset(c, 0.25, TOL)
    assert len(pieces) == len(flat) == 2
    for p3, p2 in zip(pieces, flat):
        assert np.allclose(p3.domain, p2.domain, atol=1e-9)
        t = np.linspace(*p3.domain[0], 200)
        assert np.allclose(p3(t) @ rot, np.column_stack([p2(t), np.zeros(200)]), atol=1e-9)
