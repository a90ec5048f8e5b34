"""Surfaces of the toolpath tests and bench (issue 11): the issue's wavy 8x8 bicubic, the
teapot's closed rim-and-body, a near-vertical wall and a rational quarter cylinder."""
import numpy as np

from core import samples
from core.spline import basis
from core.spline import Spline


def wavy_issue():
    """Control points (x_i, y_j, 0.3 sin(5 x_i) cos(4 y_j)) on an 8x8 grid of [0, 1]^2,
    clamped uniform cubic knots (the issue's bench surface)."""
    knots = basis.clamped_knots(0.0, 1.0, 4, np.linspace(0.0, 1.0, 6)[1:-1])
    x = np.linspace(0.0, 1.0, 8)
    X, Y = np.meshgrid(x, x, indexing="ij")
    return Spline([knots, knots.copy()], np.stack([X, Y, 0.3 * np.sin(5 * X) * np.cos(4 * Y)], -1))


def teapot_body():
    """The teapot's first 12 patches (rim, upper and lower body; 3 along the profile u,
    4 around v) joined into one C0-knotted surface, closed in v."""
    patches = samples.teapot()[:12]
    around = (0, 3, 2, 1)  # Newell's quarters in order of increasing v
    pieces = np.array([[patches[4 * row + col].coefs for col in around] for row in range(3)])
    for row in range(3):  # the quarters join around, and the seam closes
        for col in range(4):
            assert np.allclose(pieces[row, col][:, -1], pieces[row, (col + 1) % 4][:, 0])
    return Spline.from_bezier_pieces(pieces, [np.linspace(0, 1, 4), np.linspace(0, 1, 5)])


def steep_wall():
    """A bicubic 8x8 surface over [0, 1]^2 whose height rises by 0.6 over 0.02 in x
    (slope about 88 degrees at the middle)."""
    knots = basis.clamped_knots(0.0, 1.0, 4, np.linspace(0.0, 1.0, 6)[1:-1])
    x = np.array([0.0, 0.15, 0.3, 0.49, 0.51, 0.7, 0.85, 1.0])
    y = np.linspace(0.0, 1.0, 8)
    X, Y = np.meshgrid(x, y, indexing="ij")
    Z = np.where(X > 0.5, 0.6, 0.0) + 0.05 * np.sin(3 * Y)
    return Spline([knots, knots.copy()], np.stack([X, Y, Z], -1))


def quarter_cylinder(radius=1.0, length=2.0):
    """Rational quadratic x linear: x = r cos t, z = r sin t, t in [0, pi/2], y along the
    axis; vertical at t = 0 (exact circle arcs, weights sqrt(2)/2)."""
    w = np.sqrt(0.5)
    arc = np.array([[radius, 0.0, 1.0], [radius, radius, w], [0.0, radius, 1.0]])
    coefs = np.zeros((3, 2, 4))
    for j, y in enumerate((0.0, length)):
        coefs[:, j, 0] = arc[:, 0] * arc[:, 2]
        coefs[:, j, 1] = y * arc[:, 2]
        coefs[:, j, 2] = arc[:, 1] * arc[:, 2]
        coefs[:, j, 3] = arc[:, 2]
    return Spline([np.array([0, 0, 0, 1, 1, 1.0]), np.array([0, 0, 1, 1.0])], coefs, rational=True)


def sphere_patch(radius=1.0, polar=(np.radians(15.0), np.radians(55.0))):
    """A quarter zone of the sphere of ``radius`` about the origin between two polar
    angles from +z (rational biquadratic, exact: a circular profile arc revolved by a
    quarter circle); no poles, constant curvature 1/radius."""
    a, b = polar
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    profile = np.array([[radius * np.sin(a), radius * np.cos(a), 1.0],
                        [radius * np.sin(mid) / np.cos(half), radius * np.cos(mid) / np.cos(half),
                         np.cos(half)],
                        [radius * np.sin(b), radius * np.cos(b), 1.0]])  # (rho, z, w)
    w = np.sqrt(0.5)
    around = np.array([[1.0, 0.0, 1.0], [1.0, 1.0, w], [0.0, 1.0, 1.0]])  # (cos, sin, w)
    rho, z, wp = profile.T
    c, s, wa = around.T
    W = wp[:, None] * wa[None]
    coefs = np.stack([rho[:, None] * c[None] * W, rho[:, None] * s[None] * W,
                      z[:, None] * np.ones(3)[None] * W, W], -1)
    knots = np.array([0, 0, 0, 1, 1, 1.0])
    return Spline([knots, knots.copy()], coefs, rational=True)
