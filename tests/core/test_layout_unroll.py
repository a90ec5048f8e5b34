"""Unrolling (thesis Fig. 5.12): identical rail refinement within a proven chord bound,
edge-length preserving layout, self-overlap splits.

Oracles: 3-D vs 2-D edge lengths and areas of every triangle, the smooth strip sampled
against the triangles at the same parameters, shapely (test-only) for simple outlines.
"""
import numpy as np
import pytest
from shapely.geometry import Polygon

from core.spline import basis
from core.layout import ruled_approximation, sphere
from core.layout.refine import refine_rails
from core.layout.unrolling import triangle_areas, unroll
from core.samples import teapot, wavy_surface
from core.spline import Spline

RNG = np.random.default_rng(5)


def _check_pieces(pieces):
    for piece in pieces:
        assert piece.edge_error < 1e-9
        a2 = triangle_areas(piece.points2d, piece.triangles)
        a3 = triangle_areas(piece.points3d, piece.triangles)
        assert np.allclose(a2, a3, rtol=1e-9, atol=1e-12 * a3.max())
        outline = Polygon(piece.points2d[piece.outline])
        assert outline.is_valid
        assert outline.area == pytest.approx(a2.sum(), rel=1e-9)


def _sampled_chord_deviation(piece, count=20000):
    """Smooth strip R(u, s) against the triangulated quad at the same (u, s)."""
    strip, params = piece.strip, piece.params
    c1, c2 = strip.rails
    u = RNG.uniform(params[0], params[-1], count)
    s = RNG.uniform(0, 1, count)
    smooth = (1 - s)[:, None] * c1(u) + s[:, None] * c2(u)
    k = np.clip(np.searchsorted(params, u, side="right") - 1, 0, len(params) - 2)
    a = (u - params[k]) / (params[k + 1] - params[k])
    m = len(params)
    P = piece.points3d
    A0, A1, B0, B1 = P[k], P[k + 1], P[m + k], P[m + k + 1]
    bilinear = ((1 - s) * (1 - a))[:, None] * A0 + ((1 - s) * a)[:, None] * A1 \
        + (s * (1 - a))[:, None] * B0 + (s * a)[:, None] * B1
    # distance from the bilinear point to the triangles is <= |d| / 4; bound the rest
    return np.linalg.norm(smooth - bilinear, axis=-1).max()


def test_sphere_layout():
    s = sphere()
    strips = ruled_approximation(s, 0.01)
    pieces = unroll(strips, 0.01)
    _check_pieces(pieces)
    assert len(pieces) == len(strips)
    assert max(p.chord_bound for p in pieces) <= 0.01
    for piece in pieces:
        assert _sampled_chord_deviation(piece) <= piece.chord_bound
    # area: every strip is within 0.01 + 0.01 of the unit sphere, inside it
    flat = sum(p.area2d() for p in pieces)
    assert 4 * np.pi * (1 - 0.02) ** 2 <= flat <= 4 * np.pi
    # seams: neighbouring strips share their rail vertices, so both sides have one length
    for left, right in zip(pieces[:-1], pieces[1:]):
        m = left.count
        top = left.points3d[m:]
        bottom = right.points3d[:m]
        assert np.array_equal(top, bottom)
        top2, bottom2 = left.points2d[m:], right.points2d[:m]
        assert np.linalg.norm(np.diff(top2, axis=0), axis=1).sum() == pytest.approx(
            np.linalg.norm(np.diff(bottom2, axis=0), axis=1).sum(), rel=1e-12)


@pytest.mark.parametrize("direction", ["u", "v"])
def test_teapot_and_wavy_layouts(direction):
    for surface, tol in [(p, 0.05) for p in teapot()[:12:3]] + [(wavy_surface(), 0.02)]:
        strips = ruled_approximation(surface, tol, direction)
        pieces = unroll(strips, tol)
        _check_pieces(pieces)
        for piece in pieces:
            assert piece.chord_bound <= tol
            assert _sampled_chord_deviation(piece, 4000) <= piece.chord_bound


def test_refine_rails_bound_is_proven():
    s = wavy_surface()
    rails = [s.isocurve(1, v) for v in (0.2, 0.35, 0.5)]
    params, points, bound = refine_rails(rails, 1e-3)
    assert bound.max() <= 1e-3
    for rail, pts in zip(rails, points):
        assert np.allclose(rail(params), pts, atol=1e-12)
        u = RNG.uniform(params[0], params[-1], 50000)
        k = np.clip(np.searchsorted(params, u, side="right") - 1, 0, len(params) - 2)
        a = ((u - params[k]) / (params[k + 1] - params[k]))[:, None]
        chord = (1 - a) * pts[k] + a * pts[k + 1]
        assert np.linalg.norm(rail(u) - chord, axis=-1).max() <= bound[k].max() + 1e-15


def _frilly_band(waves=9, count=64):
    """A ruled band between a unit circle and a wavy outer rail: its outer rail is longer
    than its development can hold in one turn, so the flat strip overlaps itself."""
    t = np.linspace(0, 1, count)
    angle = 2 * np.pi * t
    inner = np.stack([np.cos(angle), np.sin(angle), 0 * t], 1)
    outer = np.stack([2 * np.cos(angle), 2 * np.sin(angle), 0.6 * np.sin(waves * angle)], 1)
    knots = basis.uniform_knots(0.0, 1.0, 4, count)
    return Spline([knots, np.array([0, 0, 1, 1.0])], np.stack([inner, outer], 1))


def test_self_overlapping_strip_is_split():
    band = _frilly_band()
    strips = ruled_approximation(band, 1e-6)
    assert len(strips) == 1
    pieces = unroll(strips, 0.01)
    assert len(pieces) > 1
    _check_pieces(pieces)
    # the parts tile the strip's parameter range
    assert pieces[0].params[0] == 0.0 and pieces[-1].params[-1] == 1.0
    assert all(a.params[-1] == b.params[0] for a, b in zip(pieces[:-1], pieces[1:]))


def test_pole_strip_is_a_fan():
    s = sphere()
    strips = ruled_approximation(s, 0.05)
    pieces = unroll(strips[:1], 0.05)
    _check_pieces(pieces)
    m = pieces[0].count
    assert np.ptp(pieces[0].points2d[:m], axis=0).max() < 1e-12  # the pole: one point


def test_bad_chord_tolerance():
    strips = ruled_approximation(sphere(), 0.05)
    with pytest.raises(ValueError, match="chord_tol"):
        unroll(strips, 0.0)
