"""Pass spacing from a scallop height (thesis 5.2.1, closing remark: the iso-distance
bound is necessary for a scallop bound; the surface curvature bound makes it sufficient).

A ball of radius r touching a surface at two points a chord δ apart leaves a cusp of
height h between them. On a flat surface δ = 2 sqrt(2 r h - h²). Across a convex
section of curvature κ (radius R = 1/κ, centre O) the ball centres sit at R + r from O,
the contact points at angles ±θ, the cusp at R + h on the bisector, and the triangle
(O, centre, cusp) gives

    1 - cos θ = κ² h (2r - h) / (2 (1 + κh)(1 + κr)),    δ = 2 sin θ / κ,

written below without the cancellation at κ → 0. Convex sections scallop more than flat
ones and concave ones less, so spacing by the largest principal curvature magnitude over
the surface (a guaranteed range, ``core.analysis.max_curvature``) holds h everywhere
the ball reaches.
"""
import numpy as np

from ..analysis import max_curvature


def check_tool(radius, height=None):
    radius = float(radius)
    if not np.isfinite(radius) or radius <= 0:
        raise ValueError(f"tool radius must be positive, got {radius}")
    if height is not None:
        height = float(height)
        if not np.isfinite(height) or height <= 0:
            raise ValueError(f"scallop height must be positive, got {height}")
        if height >= radius:
            raise ValueError(f"scallop height {height} must be below the tool radius {radius}")
    return radius, height


def scallop_spacing(radius, height, curvature=0.0):
    """Chord δ between contact points that leaves a scallop of exactly ``height`` for a
    ball of ``radius`` across a convex section of ``curvature`` (0: flat)."""
    r, h = check_tool(radius, height)
    k = np.abs(np.asarray(curvature, dtype=float))
    base = h * (2.0 * r - h) / ((1.0 + k * h) * (1.0 + k * r))
    s2 = k * k * base / 4.0  # sin²(θ/2)
    return 2.0 * np.sqrt(np.clip(1.0 - s2, 0.0, 1.0)) * np.sqrt(base)


def scallop_height(radius, spacing, curvature=0.0):
    """Inverse of :func:`scallop_spacing`: the cusp height a chord ``spacing`` leaves
    (flat: r - sqrt(r² - δ²/4))."""
    r, _ = check_tool(radius)
    k = abs(float(curvature))
    d = float(spacing)
    if k == 0.0:
        return r - np.sqrt(max(r * r - d * d / 4.0, 0.0))
    R = 1.0 / k
    theta = np.arcsin(min(d * k / 2.0, 1.0))  # contact points at ±θ from the bisector
    # cusp: the point of the bisector at distance r from the ball centre at R + r that
    # is nearer O (the material left between the two balls)
    reach = r * r - ((R + r) * np.sin(theta)) ** 2
    return (R + r) * np.cos(theta) - np.sqrt(max(reach, 0.0)) - R


class ScallopSpacing:
    """δ for a scallop height on a surface: ``delta``, the curvature bound ``curvature``
    (1/length, from a guaranteed range) and the flat value ``flat``."""

    def __init__(self, delta, curvature, flat):
        self.delta, self.curvature, self.flat = float(delta), float(curvature), float(flat)

    def __repr__(self):
        return (f"ScallopSpacing(delta={self.delta:.6g}, curvature<={self.curvature:.6g}, "
                f"flat={self.flat:.6g})")


def spacing_for_scallop(surfaces, radius, height):
    """The iso-distance δ that holds scallop ``height`` for a ball of ``radius`` on every
    surface: the convex formula at the largest principal curvature bound over them."""
    r, h = check_tool(radius, height)
    kappa = 0.0
    for s in surfaces:
        rng = max_curvature(s).true_range()
        if not np.isfinite(rng.hi):
            raise ValueError("surface curvature is unbounded (a singular point): give a spacing")
        kappa = max(kappa, float(rng.hi))
    return ScallopSpacing(scallop_spacing(r, h, kappa), kappa, scallop_spacing(r, h))
