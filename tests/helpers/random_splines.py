"""Random splines for the core tests: non-uniform knot vectors with multiplicities,
splines of any order and dimension, graph-like random surfaces.

Every draw from ``rng`` happens in a fixed order, so a seed always gives the same spline.
"""
import numpy as np

from core import Spline, basis


def random_knots(rng, order, n, lo=0.0, hi=1.0, clamped=True, max_mult=None, margin=0.02):
    """Non-uniform knot vector with random interior multiplicities (up to ``max_mult``,
    default the order); interior knots keep ``margin`` (a fraction of the domain) from
    its ends."""
    count = n - order  # interior knots
    max_mult = order if max_mult is None else max_mult
    interior = []
    while len(interior) < count:
        value = rng.uniform(lo + margin * (hi - lo), hi - margin * (hi - lo))
        mult = int(rng.integers(1, max_mult + 1))
        interior.extend([value] * min(mult, count - len(interior)))
    interior = np.sort(interior)
    if clamped:
        return np.concatenate([np.full(order, lo), interior, np.full(order, hi)])
    left = np.sort(rng.uniform(lo - 1, lo, order - 1))
    right = np.sort(rng.uniform(hi, hi + 1, order - 1))
    return np.concatenate([left, [lo], interior, [hi], right])


def random_spline(rng, nvar, dim=None, rational=None, orders=None, max_order=8,
                  extra=5, domain=None, clamped=True, max_mult=None, margin=0.02,
                  weight_range=(0.4, 2.5)):
    """Random ``nvar``-variate spline: orders up to ``max_order`` (unless given), up to
    ``extra`` coefficients more than the order per axis, normal control points of
    dimension ``dim`` (random 1-3), rational at random unless ``rational`` says, weights
    uniform in ``weight_range``."""
    orders = orders or [int(rng.integers(1, max_order + 1)) for _ in range(nvar)]
    domain = domain or [(0.0, 1.0)] * nvar
    shape = [o + int(rng.integers(0, extra + 1)) for o in orders]
    knots = [random_knots(rng, o, n, lo, hi, clamped, max_mult, margin)
             for o, n, (lo, hi) in zip(orders, shape, domain)]
    dim = dim or int(rng.integers(1, 4))
    rational = bool(rng.integers(0, 2)) if rational is None else rational
    cart = rng.normal(size=tuple(shape) + (dim,))
    if rational:
        w = rng.uniform(*weight_range, size=tuple(shape) + (1,))
        return Spline(knots, np.concatenate([cart * w, w], axis=-1), True)
    return Spline(knots, cart)


def random_surface(rng, orders=(4, 4), shape=(6, 6), rational=True, knot_range=(0.1, 0.9),
                   jitter=0.05, height=0.4, weight_range=(0.5, 2.0)):
    """A graph-like random B-spline surface over [0, 3]² with non-uniform clamped knots
    (interior knots uniform in ``knot_range``): Greville points moved by normal noise of
    scale ``jitter`` in x, y and ``height`` in z; weights uniform in ``weight_range``."""
    knots = [basis.clamped_knots(0.0, 1.0, o, np.sort(rng.uniform(*knot_range, n - o)))
             for o, n in zip(orders, shape)]
    gu, gv = basis.greville(knots[0], orders[0]), basis.greville(knots[1], orders[1])
    X, Y = np.meshgrid(gu * 3, gv * 3, indexing="ij")
    pts = np.stack([X + rng.normal(scale=jitter, size=X.shape),
                    Y + rng.normal(scale=jitter, size=X.shape),
                    rng.normal(scale=height, size=X.shape)], -1)
    if not rational:
        return Spline(knots, pts)
    w = rng.uniform(*weight_range, size=X.shape)
    return Spline(knots, np.concatenate([pts * w[..., None], w[..., None]], -1), True)
