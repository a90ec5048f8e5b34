"""The twist of a strip at a pole (Lemma 5.1 where both rails meet in one point).

When the rails meet at an end of the u domain, D = C2 - C1 vanishes there, and with it
the ruling normal n_r = (1 - s) C1' × D + s C2' × D: σ² = det(C1', D, C2')² / ‖n_r‖² is
0/0 at that end. Both carry the factor ‖D‖-order zero of D: if D = (u - u0) D̃, then
numerator and denominator of σ² share (u - u0)², and cancelling it gives σ's limit by
continuity, a rational function whose denominator is positive up to the pole.

In Bernstein form on the end span (local t from the pole) p(t) = t^k q(t) exactly when
p's first k coefficients vanish, and then q_j = b_(j+1) n / (j + 1) (one factor at a
time, degree n to n - 1): B_i^n(t) / t = (n / i) B_(i-1)^(n-1)(t). So the end span is split
off (exact knot insertion), the common zero rows of numerator and denominator are
divided out, and the rest of the domain is left as it is. A denominator that vanishes at
an end where the numerator does not (a true singularity) is reported as None.
"""
import numpy as np

from ..spline import Spline, basis

ZERO_RTOL = 1e-10  # a Bernstein row this small relative to the largest is zero (rounding)


def _divide_by_t(rows, k):
    """Bernstein rows (n + 1, ...) of t^k q(t) -> rows (n + 1 - k, ...) of q."""
    for _ in range(k):
        n = len(rows) - 1
        scale = n / np.arange(1, n + 1, dtype=float)
        rows = rows[1:] * scale.reshape((-1,) + (1,) * (rows.ndim - 1))
    return rows


def _zero_rows(rows):
    """Number of leading rows of ``rows`` (n + 1, ...) that vanish (to rounding)."""
    size = max(float(np.abs(rows).max()), 1e-300)
    small = np.all(np.abs(rows.reshape(len(rows), -1)) <= ZERO_RTOL * size, axis=1)
    return int(np.argmin(small)) if not small.all() else len(rows)


def _cancel(piece, axis, at_start):
    """``piece`` (one Bézier span along ``axis``) with the common factor of numerator and
    weight at its start (or end) divided out; None when the weight vanishes there to a
    higher order than the numerator."""
    coefs = np.moveaxis(piece.coefs, axis, 0)
    if not at_start:
        coefs = coefs[::-1]
    k = _zero_rows(coefs[..., -1])
    if k == 0:
        return piece
    if k >= len(coefs) or _zero_rows(coefs[..., :-1]) < k:
        return None
    coefs = _divide_by_t(coefs, k)
    if not at_start:
        coefs = coefs[::-1]
    order = len(coefs)
    lo, hi = piece.domain[axis]
    knots = list(piece.knots)
    knots[axis] = np.array([lo] * order + [hi] * order, dtype=float)
    return Spline.trusted(knots, np.ascontiguousarray(np.moveaxis(coefs, 0, axis)), True)


def cancel_pole_factors(quotient, axis=0):
    """``quotient`` (a rational scalar spline whose weight vanishes at an end of
    ``axis``) as pieces along that axis with the vanishing factor cancelled at each such
    end: a list of rational splines covering the domain (``[quotient]`` when no end
    weight vanishes), or None when a weight vanishes at an end where the numerator does
    not (σ unbounded there)."""
    q = quotient.clamped()
    lo, hi = q.domain[axis]
    ends = np.moveaxis(q.coefs, axis, 0)[..., -1]
    size = max(float(np.abs(ends).max()), 1e-300)
    vanish = [bool(np.all(np.abs(ends[i]) <= ZERO_RTOL * size)) for i in (0, -1)]
    if not any(vanish):
        return [quotient]
    breaks = basis.breakpoints(q.knots[axis], q.orders[axis])
    inner = breaks[1:-1]
    first = inner[0] if inner.size else 0.5 * (lo + hi)
    last = inner[-1] if inner.size else 0.5 * (lo + hi)
    parts = []
    rest = q
    if vanish[0]:
        head, rest = rest.split(axis, first)
        parts.append(_cancel(head, axis, True))
    tail = None
    if vanish[1]:
        if last > rest.domain[axis][0]:
            rest, tail = rest.split(axis, last)
        else:  # one span left: it is the end span
            tail, rest = rest, None
        tail = _cancel(tail, axis, False)
    if rest is not None:
        parts.append(rest)
    if vanish[1]:
        parts.append(tail)
    if any(part is None for part in parts):
        return None
    return parts
