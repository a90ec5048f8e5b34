"""Bundled sample geometry: Newell's teapot, a wavy B-spline test surface and the
standard 9-point NURBS circle.

Pure numpy, no bpy. Shapes: a Bézier patch's control net is ``ctrl`` (4, 4, 3), indexed
``ctrl[i, j]`` with ``i`` along the first parameter u and ``j`` along v; every surface is
returned as a :class:`core.Spline` with ``coefs`` (n_u, n_v, 3).

The teapot data live in ``samples/teapot.txt`` at the package root (the format is
described in that file's header: ``patches N`` with 16 one-based point indices per patch,
row-major 4×4, then ``points M`` with ``x y z`` per line).
"""
from pathlib import Path

import numpy as np

from .spline import basis
from .spline import Spline

TEAPOT_PATH = Path(__file__).resolve().parent.parent / "samples" / "teapot.txt"

# Interior knots of the wavy surface: deliberately non-uniform, different along u and v.
WAVY_INTERIOR_U = (0.12, 0.25, 0.33, 0.5, 0.62, 0.8)
WAVY_INTERIOR_V = (0.1, 0.3, 0.45, 0.55, 0.7, 0.9)
WAVY_HALF_WIDTH = 2.0


def read_teapot(path=TEAPOT_PATH):
    """Parse the teapot file: ``(indices (P, 16) zero-based, points (M, 3))``."""
    lines = [line.split() for line in Path(path).read_text().splitlines()]
    lines = [fields for fields in lines if fields and not fields[0].startswith("#")]
    if lines[0][0] != "patches":
        raise ValueError(f"{path}: expected 'patches N' first, got {' '.join(lines[0])!r}")
    n_patches = int(lines[0][1])
    indices = np.array(lines[1:1 + n_patches], dtype=int) - 1
    header = lines[1 + n_patches]
    if header[0] != "points":
        raise ValueError(f"{path}: expected 'points M' after the patches, got {' '.join(header)!r}")
    n_points = int(header[1])
    points = np.array(lines[2 + n_patches:2 + n_patches + n_points], dtype=float)
    if indices.shape != (n_patches, 16) or points.shape != (n_points, 3):
        raise ValueError(f"{path}: malformed data (patches {indices.shape}, points {points.shape})")
    if indices.min() < 0 or indices.max() >= n_points:
        raise ValueError(f"{path}: patch index outside 1..{n_points}")
    return indices, points


def teapot_patches(path=TEAPOT_PATH):
    """The teapot's 32 bicubic Bézier control nets, a list of (4, 4, 3) arrays."""
    indices, points = read_teapot(path)
    nets = points[indices].reshape(-1, 4, 4, 3)
    return list(nets)


def bezier_patch(ctrl):
    """A bicubic Bézier patch on [0, 1]² as a clamped order-4 spline."""
    knots = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    return Spline([knots, knots.copy()], np.asarray(ctrl, dtype=float))


def teapot(path=TEAPOT_PATH):
    """The teapot as 32 clamped bicubic splines, one per Bézier patch, oriented so that
    S_u × S_v points out of the pot. Newell's nets point it inwards (their tessellation
    encloses a negative signed volume), so v is reversed; u keeps the file's order."""
    return [bezier_patch(ctrl[:, ::-1]) for ctrl in teapot_patches(path)]


def wavy_height(x, y):
    """Height field of the wavy surface: a saddle, a bump, a dimple and small waves."""
    saddle = 0.18 * (x ** 2 - y ** 2)
    bump = 0.9 * np.exp(-((x - 0.8) ** 2 + (y - 0.7) ** 2) / 0.35)
    dimple = -0.8 * np.exp(-((x + 0.9) ** 2 + (y + 0.9) ** 2) / 0.5)
    waves = 0.12 * np.sin(2.7 * x) * np.cos(2.1 * y)
    return saddle + bump + dimple + waves


def wavy_surface():
    """A 10×10 bicubic B-spline surface over [-2, 2]², non-uniform interior knots.

    Control points sit above the Greville abscissae, so x and y are exactly linear in
    (u, v) (linear precision) and the surface is a graph z(x, y) close to
    :func:`wavy_height` sampled at the control points.
    """
    knots_u = basis.clamped_knots(0.0, 1.0, 4, WAVY_INTERIOR_U)
    knots_v = basis.clamped_knots(0.0, 1.0, 4, WAVY_INTERIOR_V)
    x = (2.0 * basis.greville(knots_u, 4) - 1.0) * WAVY_HALF_WIDTH
    y = (2.0 * basis.greville(knots_v, 4) - 1.0) * WAVY_HALF_WIDTH
    grid_x, grid_y = np.meshgrid(x, y, indexing="ij")
    ctrl = np.stack([grid_x, grid_y, wavy_height(grid_x, grid_y)], axis=-1)  # (10, 10, 3)
    return Spline([knots_u, knots_v], ctrl)


def nurbs_circle(radius=1.0, centre=(0.0, 0.0)):
    """The standard 9-point rational quadratic circle (four 90° arcs, knots 0, 0, 0, ¼,
    ¼, ½, ½, ¾, ¾, 1, 1, 1), counter-clockwise from (radius, 0) about ``centre``."""
    w = np.sqrt(0.5)
    pts = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                    [1, 0]], float) * radius + np.asarray(centre, float)
    weights = np.array([1, w, 1, w, 1, w, 1, w, 1])
    knots = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4]) / 4
    return Spline([knots], np.c_[pts * weights[:, None], weights], rational=True)
