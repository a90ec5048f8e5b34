"""Operands of the spline algebra (core.algebra): validation of the
inputs, with ``ValueError`` saying what does not match (parameter counts, domains equal up
to ``_SNAP`` of their width, zero weights, axes, constants), and construction of results.
"""
import numpy as np

from .plans import _SNAP, _domain
from ..spline import Spline


# ------------------------------------------------------------------ results
def _make(knots, coefs, rational=False):
    """A Spline from knots and coefficients this module computed (valid by construction)."""
    return Spline.trusted(knots, coefs, rational)


# ------------------------------------------------------------------ validation
def _require_spline(s, what):
    if not isinstance(s, Spline):
        raise ValueError(f"{what}: expected a Spline, got {type(s).__name__}")


def _check_weights(s, what):
    if s.rational:
        w = s.coefs[..., -1]
        zero = np.argwhere(w == 0.0)
        if zero.size:
            raise ValueError(
                f"{what}: rational spline has zero weight(s) at coefficient index "
                f"{tuple(int(i) for i in zero[0])}; weights must be non-zero")


def _check_axis(s, axis, what):
    if not isinstance(axis, (int, np.integer)) or not 0 <= axis < s.nvar:
        raise ValueError(f"{what}: axis {axis} out of range for a spline with "
                         f"{s.nvar} parameter(s)")


def _check_pair(s, t, what):
    _require_spline(s, what)
    _require_spline(t, what)
    if s.nvar != t.nvar:
        raise ValueError(f"{what}: parameter counts do not match: {s.nvar} vs {t.nvar}")
    for axis, ((a0, a1), (b0, b1)) in enumerate(zip(_domain(s), _domain(t))):
        tol = _SNAP * max(a1 - a0, b1 - b0)
        if abs(a0 - b0) > tol or abs(a1 - b1) > tol:
            raise ValueError(f"{what}: domains do not match on axis {axis}: "
                             f"[{a0}, {a1}] vs [{b0}, {b1}]")
    _check_weights(s, what)
    _check_weights(t, what)


def _is_constant(x):
    return not isinstance(x, Spline)


def _as_constant(c, what):
    arr = np.asarray(c, dtype=float)
    if arr.ndim > 1:
        raise ValueError(f"{what}: constants must be scalars or 1-D vectors, got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: constant has non-finite values")
    return arr
