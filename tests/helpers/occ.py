"""OpenCASCADE (cadquery-ocp) counterparts of ``core`` splines: a test- and bench-only
oracle, never shipped.

Importing this module needs OCP: tests call ``pytest.importorskip("OCP")`` first, bench
scripts check for OCP and show '-' without it. The spline goes to
``Geom_BSplineSurface`` as poles, (weights,) distinct knots and multiplicities.
"""
import numpy as np
from OCP.Geom import Geom_BSplineSurface
from OCP.GeomLProp import GeomLProp_SLProps
from OCP.gp import gp_Pnt

try:  # OCCT 8 bindings: NCollection arrays
    from OCP.collections import Array1_double, Array1_int, Array2_double, Array2_gp_Pnt
except ImportError:  # older bindings
    from OCP.TColgp import TColgp_Array2OfPnt as Array2_gp_Pnt
    from OCP.TColStd import TColStd_Array1OfInteger as Array1_int
    from OCP.TColStd import TColStd_Array1OfReal as Array1_double
    from OCP.TColStd import TColStd_Array2OfReal as Array2_double


def _knots(k):
    """OCCT knots and multiplicities (1-based arrays) of a knot vector."""
    vals, mult = np.unique(k, return_counts=True)
    a, m = Array1_double(1, len(vals)), Array1_int(1, len(vals))
    for i, (x, c) in enumerate(zip(vals, mult)):
        a.SetValue(i + 1, float(x))
        m.SetValue(i + 1, int(c))
    return a, m


def occ_surface(s, weights=None):
    """``Geom_BSplineSurface`` of the bivariate spline ``s`` (clamped first; unchanged
    when it already is), not periodic.

    ``weights``: None passes the weights when ``s`` is rational; True always passes them
    (all ones for a polynomial spline); False never does (poles only).
    """
    s = s.clamped()
    cart = s.cartesian_coefs()
    nu, nv = s.shape
    poles = Array2_gp_Pnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            poles.SetValue(i + 1, j + 1, gp_Pnt(*map(float, cart[i, j])))
    (uk, um), (vk, vm) = _knots(s.knots[0]), _knots(s.knots[1])
    du, dv = s.degrees
    if weights is None:
        weights = s.rational
    if not weights:
        return Geom_BSplineSurface(poles, uk, vk, um, vm, du, dv, False, False)
    w = s.weights
    warr = Array2_double(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            warr.SetValue(i + 1, j + 1, float(w[i, j]))
    return Geom_BSplineSurface(poles, warr, uk, vk, um, vm, du, dv, False, False)


def occ_slprops(s, weights=None):
    """``GeomLProp_SLProps`` (derivatives to order 2, resolution 1e-12) on
    :func:`occ_surface`. OCCT 8.0.1 returns the previous point's curvature unless
    ``IsCurvatureDefined()`` is called after ``SetParameters``."""
    return GeomLProp_SLProps(occ_surface(s, weights), 2, 1e-12)
