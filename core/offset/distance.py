"""Offset distances: a constant, or the linear ramp of a variable-distance offset (sec. 3.3,
Fig. 3.9) as an exact scalar spline on the source's domain."""
import numpy as np

from ..spline import Spline


def distance_function(spline, distance, distance_end=None, ramp='NONE'):
    """The offset distance for ``spline``: a number, or a scalar spline on the same domain
    that is linear along the ramp axis ('U' or 'V'; order 2 there, order 1 elsewhere).
    A ramp along V of a curve raises ValueError."""
    if ramp == 'NONE' or distance_end is None or distance_end == distance:
        return float(distance)
    if ramp not in ('U', 'V'):
        raise ValueError(f"ramp must be 'NONE', 'U' or 'V', got {ramp!r}")
    axis = {'U': 0, 'V': 1}[ramp]
    if axis >= spline.nvar:
        raise ValueError(f"a ramp along {ramp} needs a surface; curves ramp along U")
    knots, shape = [], []
    for k, (lo, hi) in enumerate(spline.domain):
        order = 2 if k == axis else 1
        knots.append(np.r_[np.full(order, lo), np.full(order, hi)])
        shape.append(order)
    coefs = np.full(tuple(shape) + (1,), float(distance))
    index = [0] * spline.nvar
    index[axis] = 1
    coefs[tuple(index)] = float(distance_end)
    return Spline(knots, coefs)
