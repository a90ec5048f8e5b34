"""Exact sample surfaces the layout needs beyond ``core.samples``: the unit sphere of
Fig. 5.11 as the standard 9×5 rational biquadratic surface of revolution.

Shapes: ``coefs`` (9, 5, 4) homogeneous, u around the z axis (a full circle, knots at
quarters, multiplicity 2), v along the meridian from the south pole (v = 0) to the north
pole (v = 1, a semicircle, knot 1/2 of multiplicity 2).
"""
import numpy as np

from ..spline import Spline

_H = np.sqrt(0.5)


def sphere(radius=1.0):
    """The sphere of ``radius`` about the origin, exact (rational quadratic in u and v)."""
    if not radius > 0:
        raise ValueError(f"radius must be positive, got {radius}")
    circle = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                       (1, 0)], float)
    circle_w = np.array([1, _H, 1, _H, 1, _H, 1, _H, 1])
    profile = np.array([(0, -1), (1, -1), (1, 0), (1, 1), (0, 1)], float)  # (rho, z)
    profile_w = np.array([1, _H, 1, _H, 1])
    ctrl = np.empty((9, 5, 3))
    ctrl[..., 0] = circle[:, None, 0] * profile[None, :, 0]
    ctrl[..., 1] = circle[:, None, 1] * profile[None, :, 0]
    ctrl[..., 2] = profile[None, :, 1]
    ctrl *= radius
    w = circle_w[:, None] * profile_w[None, :]
    ku = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) / 4
    kv = np.array([0, 0, 0, 1, 1, 2, 2, 2], float) / 2
    return Spline([ku, kv], np.concatenate([ctrl * w[..., None], w[..., None]], -1), True)
