"""Curves out: piecewise cubic Bézier approximations within a proven tolerance (sec. 6.1).

- ``cubic_approximation(curve, tol)``: Alg. 6.1 for any one-parameter spline (``method=
  "fast"``: span by span, for polynomial curves, about ten times faster);
- ``fit_cubics(points, tol)``: the same for polylines (e.g. ``core.contours`` results);
- ``CubicApproximation``: the ordered (n, 4, dim) pieces with their proven ``bound``.

Modules: ``source`` (the curve as Bézier pieces and corners), ``hermite`` (the cubic of a
piece and its tangent speeds), ``distance`` (the symbolic error and its proven maximum),
``approximate`` (the subdivision of Alg. 6.1), ``spans`` (its fast route: span by span,
closed-form speeds, the parametric bound on the error's coefficients), ``result``,
``scaled`` (Bernstein products as convolutions of scaled coefficients, for the
composition and the error model).
"""
from .approximate import cubic_approximation, fit_cubics
from .result import CubicApproximation

__all__ = ["cubic_approximation", "fit_cubics", "CubicApproximation"]
