"""Sub-isocurves of large surfaces (the offsets the tool centre rides), cheaply.

``Spline.isocurve`` contracts the whole coefficient array with a dense basis row and
``Spline.subdomain`` inserts knots along the whole curve; on an offset surface of
~70 x 75 control points that costs about half a millisecond per pass, thousands of times
per model (every finishing pass, every surface link, every exact tip curve). Here only
what the result depends on is touched: the ``order`` coefficient rows whose basis
functions are non-zero at the fixed value (B-splines have local support, thesis 2.1),
and a window of the running knots that reaches ``2 order`` spans beyond the sub-span on
each side, so that clamping the window's ends inserts knots only where the later split
at the sub-span's ends does not look (knot insertion changes only the ``order``
coefficients around the inserted knot). The result is the same spline as
``surface.isocurve(...).subdomain(...)``."""
import numpy as np

from ..spline import Spline, basis


def sub_isocurve(surface, fixed_axis, fixed, t0, t1):
    """S with parameter ``fixed_axis`` fixed at ``fixed``, on [t0, t1] of the other
    parameter (t0 < t1; the whole running domain when they are its ends)."""
    knots, order = surface.knots[fixed_axis], surface.orders[fixed_axis]
    lo, hi = surface.domain[fixed_axis]
    if not lo <= fixed <= hi:
        raise ValueError(f"axis {fixed_axis}: isocurve parameter {fixed} outside [{lo}, {hi}]")
    spans, values = basis.local_basis(knots, order, np.array([float(fixed)]))
    first = int(spans[0]) - (order - 1)
    rows = np.take(surface.coefs, np.arange(first, first + order), axis=fixed_axis)
    coefs = np.tensordot(values[0], rows, axes=([0], [fixed_axis]))
    run_axis = 1 - fixed_axis
    run_knots, run_order = surface.knots[run_axis], surface.orders[run_axis]
    n = len(run_knots) - run_order
    mu0, mu1 = basis.find_spans(run_knots, run_order, np.array([float(t0), float(t1)]))
    start = max(0, int(mu0) - 2 * run_order)
    stop = min(n, int(mu1) + 2 * run_order)
    curve = Spline([run_knots[start:stop + run_order]], coefs[start:stop], surface.rational)
    dlo, dhi = surface.domain[run_axis]
    if t0 > dlo or t1 < dhi:
        curve = curve.subdomain(0, max(t0, dlo), min(t1, dhi))
    return curve
