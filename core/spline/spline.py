"""The tensor-product B-spline type at the heart of Freeform.

Shape convention: ``coefs`` has shape ``(n_0[, n_1, ...], D)`` where ``D = dim + 1`` for
rational splines (homogeneous form: the last column is the weight w, the others are
premultiplied by it) and ``D = dim`` otherwise. ``knots[k]`` has ``n_k + orders[k]`` values.
Parameters of axis k live in ``domain[k] = (knots[k][p_k], knots[k][n_k])``.

Everything is vectorised over samples: evaluation goes through local basis values
(Cox-de Boor, stable at any degree) and never loops in Python per point.
"""
import numpy as np

from . import basis as _basis

# Largest number of floats one gather in pointwise evaluation may touch at once.
_GATHER_BUDGET = 1 << 22


class Spline:
    """n-variate tensor-product B-spline, polynomial or rational (homogeneous form)."""

    __array_priority__ = 1000  # so numpy scalars defer to our operators

    def __init__(self, knots, coefs, rational=False):
        coefs = np.asarray(coefs, dtype=float)
        if isinstance(knots, np.ndarray) and knots.ndim == 1:
            knots = [knots]
        knots = tuple(_basis.as_knots(k) for k in knots)
        nvar = len(knots)
        if coefs.ndim == nvar:  # scalar coefficients given without the last axis
            coefs = coefs[..., None]
        if coefs.ndim != nvar + 1:
            raise ValueError(
                f"coefs must have shape (n_0, ..., n_{nvar - 1}, D) for {nvar} knot vector(s),"
                f" got {coefs.shape}")
        orders = tuple(len(k) - n for k, n in zip(knots, coefs.shape[:-1]))
        for axis, order in enumerate(orders):
            if order < 1:
                raise ValueError(
                    f"axis {axis}: order {order} < 1 ({len(knots[axis])} knots for "
                    f"{coefs.shape[axis]} coefficients)")
            k, n = knots[axis], coefs.shape[axis]
            if not k[order - 1] < k[n]:
                raise ValueError(f"axis {axis}: empty domain [{k[order - 1]}, {k[n]}]")
        if rational and coefs.shape[-1] < 2:
            raise ValueError("a rational spline needs at least one coordinate and a weight")
        if not np.all(np.isfinite(coefs)):
            raise ValueError("coefficients have non-finite values")
        self.knots = knots
        self.coefs = coefs
        self.orders = orders
        self.rational = bool(rational)

    @classmethod
    def trusted(cls, knots, coefs, rational=False):
        """A Spline from knots and coefficients that core code computed and knows to be
        valid (non-decreasing knots, orders >= 1, finite values): skips the argument
        checks of ``__init__`` (~20 us), which matters in chains of algebra."""
        coefs = np.asarray(coefs, dtype=float)
        knots = tuple(np.asarray(k, dtype=float) for k in knots)
        if coefs.ndim == len(knots):
            coefs = coefs[..., None]
        s = cls.__new__(cls)
        s.knots = knots
        s.coefs = coefs
        s.orders = tuple(len(k) - n for k, n in zip(knots, coefs.shape[:-1]))
        s.rational = bool(rational)
        return s

    # ------------------------------------------------------------------ basics
    @property
    def nvar(self):
        return len(self.knots)

    @property
    def dim(self):
        return self.coefs.shape[-1] - (1 if self.rational else 0)

    @property
    def shape(self):
        """Number of coefficients per parameter axis."""
        return self.coefs.shape[:-1]

    @property
    def degrees(self):
        return tuple(o - 1 for o in self.orders)

    @property
    def domain(self):
        return tuple((float(k[o - 1]), float(k[n]))
                     for k, o, n in zip(self.knots, self.orders, self.shape))

    @property
    def weights(self):
        """Weights (shape of the coefficient grid); ones when polynomial."""
        if self.rational:
            return self.coefs[..., -1]
        return np.ones(self.shape)

    def cartesian_coefs(self):
        """Control points in Cartesian form (divided by the weights when rational)."""
        if not self.rational:
            return self.coefs.copy()
        return self.coefs[..., :-1] / self.coefs[..., -1:]

    def copy(self):
        return Spline([k.copy() for k in self.knots], self.coefs.copy(), self.rational)

    def with_coefs(self, coefs, rational=None):
        """Same knots, new coefficients."""
        return Spline(self.knots, coefs, self.rational if rational is None else rational)

    def __repr__(self):
        kind = "rational " if self.rational else ""
        return (f"<{kind}Spline nvar={self.nvar} dim={self.dim} orders={self.orders} "
                f"shape={self.shape} domain={self.domain}>")

    # ------------------------------------------------------------- evaluation
    def _homogeneous_at(self, params):
        """Homogeneous values at broadcast parameter arrays, shape (N, D)."""
        flat = [p.ravel() for p in params]
        count = flat[0].size
        dcols = self.coefs.shape[-1]
        local = [_basis.local_basis(k, o, t) for k, o, t in zip(self.knots, self.orders, flat)]
        per_point = int(np.prod(self.orders)) * dcols
        chunk = max(1, _GATHER_BUDGET // per_point)
        out = np.empty((count, dcols))
        for start in range(0, count, chunk):
            sl = slice(start, min(count, start + chunk))
            index = []
            for axis, (spans, _) in enumerate(local):
                cols = spans[sl, None] - (self.orders[axis] - 1) + np.arange(self.orders[axis])
                shape = [cols.shape[0]] + [1] * self.nvar
                shape[axis + 1] = self.orders[axis]
                index.append(cols.reshape(shape))
            block = self.coefs[tuple(index)]  # (m, k0, k1, ..., D)
            for axis in range(self.nvar):
                vals = local[axis][1][sl]
                # contract the first local axis left after the sample axis
                block = np.einsum("mk...,mk->m...", block, vals)
            out[sl] = block
        return out

    def evaluate_homogeneous(self, *params):
        params = np.broadcast_arrays(*[np.asarray(p, dtype=float) for p in params])
        shape = params[0].shape
        return self._homogeneous_at(params).reshape(shape + (self.coefs.shape[-1],))

    def __call__(self, *params):
        """Cartesian values at parameters (broadcast), shape ``(..., dim)``."""
        if len(params) != self.nvar:
            raise ValueError(f"spline has {self.nvar} parameter(s), got {len(params)}")
        hom = self.evaluate_homogeneous(*params)
        if self.rational:
            return hom[..., :-1] / hom[..., -1:]
        return hom

    def basis_matrices(self, *samples):
        return [_basis.basis_matrix(k, o, np.asarray(t, dtype=float).ravel())
                for k, o, t in zip(self.knots, self.orders, samples)]

    def grid_homogeneous(self, *samples):
        mats = self.basis_matrices(*samples)
        out = self.coefs
        for axis, mat in enumerate(mats):
            out = np.tensordot(mat, out, axes=([1], [axis]))
            out = np.moveaxis(out, 0, axis)
        return out

    def grid(self, *samples):
        """Tensor-grid evaluation through basis matrices: shape (len(us)[, len(vs)], dim)."""
        if len(samples) != self.nvar:
            raise ValueError(f"spline has {self.nvar} parameter(s), got {len(samples)}")
        hom = self.grid_homogeneous(*samples)
        if self.rational:
            return hom[..., :-1] / hom[..., -1:]
        return hom

    # ------------------------------------------------------- knot operations
    def _apply_along(self, axis, matrix, new_knots):
        coefs = np.moveaxis(np.tensordot(matrix, self.coefs, axes=([1], [axis])), 0, axis)
        knots = list(self.knots)
        knots[axis] = new_knots
        return Spline(knots, coefs, self.rational)

    def _check_axis(self, axis):
        if not 0 <= axis < self.nvar:
            raise ValueError(f"axis {axis} out of range for a spline with {self.nvar} parameter(s)")

    def refine(self, axis, new_knots):
        """Same geometry on a refined knot vector (Oslo algorithm)."""
        self._check_axis(axis)
        new_knots = np.asarray(new_knots, dtype=float)
        if len(new_knots) == len(self.knots[axis]) and np.array_equal(new_knots, self.knots[axis]):
            return self
        start, alpha = _basis.refinement_band(self.knots[axis], self.orders[axis], new_knots)
        knots = list(self.knots)
        knots[axis] = new_knots
        return Spline(knots, _basis.apply_band(start, alpha, self.coefs, axis), self.rational)

    def insert_knots(self, axis, values):
        """Insert knot values (repeat a value to insert it several times)."""
        self._check_axis(axis)
        values = np.atleast_1d(np.asarray(values, dtype=float))
        lo, hi = self.domain[axis]
        if np.any(values < lo) or np.any(values > hi):
            raise ValueError(f"axis {axis}: knots {values} outside the domain [{lo}, {hi}]")
        if values.size == 0:
            return self
        return self.refine(axis, _basis.merge_knots(self.knots[axis], values))

    def _raise_multiplicity(self, axis, value, target):
        have = _basis.multiplicity(self.knots[axis], value)
        if have >= target:
            return self
        return self.refine(axis, _basis.merge_knots(self.knots[axis], [value] * (target - have)))

    def is_clamped(self):
        return all(_basis.is_clamped(k, o) for k, o in zip(self.knots, self.orders))

    def clamped(self):
        """Same geometry on the domain, with every end knot at multiplicity = order."""
        out = self
        for axis in range(self.nvar):
            k, o = out.knots[axis], out.orders[axis]
            if _basis.is_clamped(k, o):
                continue
            lo, hi = out.domain[axis]
            target = list(k[(k > lo) & (k < hi)])
            new_knots = np.concatenate([np.full(o, lo), target, np.full(o, hi)])
            # refine by inserting lo/hi to multiplicity o, then drop the outside part
            full = _basis.merge_knots(k, [lo] * max(0, o - _basis.multiplicity(k, lo))
                                      + [hi] * max(0, o - _basis.multiplicity(k, hi)))
            start, alpha = _basis.refinement_band(k, o, full)
            first = int(np.searchsorted(full, lo, side="left"))
            count = len(new_knots) - o
            keep = slice(first, first + count)
            coefs = _basis.apply_band(start[keep], alpha[keep], out.coefs, axis)
            knots = list(out.knots)
            knots[axis] = new_knots
            out = Spline(knots, coefs, out.rational)
        return out

    def split(self, axis, t):
        """Two splines, on [lo, t] and [t, hi] of ``axis``; exact (knot insertion)."""
        self._check_axis(axis)
        lo, hi = self.domain[axis]
        if not lo < t < hi:
            raise ValueError(f"axis {axis}: split value {t} not inside the domain ({lo}, {hi})")
        s = self.clamped()._raise_multiplicity(axis, t, self.orders[axis])
        k = s.knots[axis]
        order = s.orders[axis]
        first = int(np.searchsorted(k, t, side="left"))
        left_knots, right_knots = list(s.knots), list(s.knots)
        left_knots[axis] = k[:first + order]
        right_knots[axis] = k[first:]
        take = [slice(None)] * (self.nvar + 1)
        take[axis] = slice(None, first)
        left = Spline(left_knots, s.coefs[tuple(take)], s.rational)
        take[axis] = slice(first, None)
        right = Spline(right_knots, s.coefs[tuple(take)], s.rational)
        return left, right

    def subdomain(self, axis, lo, hi):
        """The spline restricted to [lo, hi] along ``axis`` (exact)."""
        dlo, dhi = self.domain[axis]
        if not (dlo <= lo < hi <= dhi):
            raise ValueError(f"axis {axis}: [{lo}, {hi}] not inside the domain [{dlo}, {dhi}]")
        s = self.clamped()
        if hi < dhi:
            s = s.split(axis, hi)[0]
        if lo > dlo:
            s = s.split(axis, lo)[1]
        return s

    def to_bezier(self):
        """Same geometry with every interior knot at full multiplicity (= degree), so
        the coefficients are the Bezier pieces' control points, shared at joins."""
        out = self.clamped()
        for axis in range(self.nvar):
            k, o = out.knots[axis], out.orders[axis]
            target = max(o - 1, 1)
            values, counts = _basis.distinct_interior(k, o)
            extra = np.repeat(values, np.maximum(0, target - counts))
            if extra.size:
                out = out.refine(axis, _basis.merge_knots(k, extra))
        return out

    def bezier_pieces(self):
        """Bezier pieces of the spline: ``(pieces, breaks)`` where ``pieces`` has shape
        ``(S_0[, S_1], k_0[, k_1], D)`` (homogeneous coefficients per piece) and
        ``breaks[k]`` are the S_k + 1 piece boundaries along axis k."""
        bez = self.to_bezier()
        arr = bez.coefs
        breaks = []
        for axis in range(self.nvar):
            k, o = bez.knots[axis], bez.orders[axis]
            brk = _basis.breakpoints(k, o)
            breaks.append(brk)
            # piece i spans [brk_i, brk_i+1]: its coefficients are mu-p .. mu, where mu is
            # the last knot equal to brk_i (valid for any multiplicity >= degree)
            mu = np.searchsorted(k, brk[:-1], side="right") - 1
            index = (mu - (o - 1))[:, None] + np.arange(o)[None, :]
            arr = np.take(arr, index, axis=2 * axis)  # axis -> (S, k)
        nvar = self.nvar
        perm = [2 * a for a in range(nvar)] + [2 * a + 1 for a in range(nvar)] + [2 * nvar]
        return np.transpose(arr, perm), breaks

    @classmethod
    def from_bezier_pieces(cls, pieces, breaks, rational=False):
        """Inverse of ``bezier_pieces``: pieces that share their boundary coefficients
        join with multiplicity = degree at the break; where they do not (a jump), the
        break gets multiplicity = order."""
        pieces = np.asarray(pieces, dtype=float)
        nvar = len(breaks)
        perm = []
        for a in range(nvar):
            perm += [a, nvar + a]
        arr = np.transpose(pieces, perm + [2 * nvar])  # (S0, k0, S1, k1, ..., D)
        knots = []
        for axis in range(nvar):
            brk = np.asarray(breaks[axis], dtype=float)
            count, o = arr.shape[axis], arr.shape[axis + 1]
            if len(brk) != count + 1:
                raise ValueError(f"axis {axis}: {count} pieces need {count + 1} breaks")
            arr = np.moveaxis(arr, [axis, axis + 1], [0, 1])  # (S, k, ...)
            if o == 1:
                jumps = np.ones(count - 1, dtype=bool)
            else:
                jumps = np.any(arr[:-1, -1] != arr[1:, 0],
                               axis=tuple(range(1, arr.ndim - 1)))
            # coefficients kept per piece: all but the last, unless a jump follows
            keep = np.ones((count, o), dtype=bool)
            keep[:-1, -1] = jumps
            merged = arr[keep]  # row-major over (piece, local): in order
            mult = np.where(jumps, o, o - 1)
            knots.append(np.concatenate([np.full(o, brk[0]), np.repeat(brk[1:-1], mult),
                                         np.full(o, brk[-1])]))
            arr = np.moveaxis(merged, 0, axis)
        return cls(knots, arr, rational)

    def isocurve(self, axis, t):
        """The spline with parameter ``axis`` fixed at ``t`` (one variable fewer)."""
        self._check_axis(axis)
        lo, hi = self.domain[axis]
        if not lo <= t <= hi:
            raise ValueError(f"axis {axis}: isocurve parameter {t} outside [{lo}, {hi}]")
        row = _basis.basis_matrix(self.knots[axis], self.orders[axis], np.array([float(t)]))[0]
        coefs = np.tensordot(row, self.coefs, axes=([0], [axis]))
        knots = [k for i, k in enumerate(self.knots) if i != axis]
        if not knots:
            raise ValueError("cannot take an isocurve of a curve; evaluate it instead")
        return Spline(knots, coefs, self.rational)

    def greville(self, axis=0):
        """Node values of the coefficients along ``axis``."""
        return _basis.greville(self.knots[axis], self.orders[axis])

    # ------------------------------------------------------------- helpers
    def reverse(self, axis=0):
        """Same geometry traversed backwards along ``axis`` over the same domain."""
        self._check_axis(axis)
        k = self.knots[axis]
        lo, hi = self.domain[axis]
        knots = list(self.knots)
        knots[axis] = (lo + hi) - k[::-1]
        return Spline(knots, np.flip(self.coefs, axis=axis), self.rational)

    def reparametrize(self, axis, lo, hi):
        """Affine reparametrisation of ``axis`` onto [lo, hi]."""
        self._check_axis(axis)
        if not hi > lo:
            raise ValueError(f"axis {axis}: new domain [{lo}, {hi}] is empty")
        old_lo, old_hi = self.domain[axis]
        knots = list(self.knots)
        knots[axis] = lo + (self.knots[axis] - old_lo) * ((hi - lo) / (old_hi - old_lo))
        return Spline(knots, self.coefs, self.rational)

    def numerator(self):
        """Polynomial spline of the homogeneous coordinates (the numerator; for a
        polynomial spline, the spline itself). Contouring a rational scalar uses only this
        (eq. 2.15)."""
        if not self.rational:
            return self
        return Spline(self.knots, self.coefs[..., :-1], False)

    def denominator(self):
        """Polynomial scalar spline of the weights (ones for a polynomial spline)."""
        if not self.rational:
            return Spline.constant(1.0, self.domain)
        return Spline(self.knots, self.coefs[..., -1:], False)

    def coef_bounds(self):
        """Convex-hull enclosure per Cartesian component: arrays (lo, hi) of shape (dim,).

        Rational splines need positive weights for the hull property."""
        pts = self.cartesian_coefs().reshape(-1, self.dim)
        if self.rational and np.any(self.coefs[..., -1] <= 0):
            raise ValueError("convex-hull bounds need positive weights")
        return pts.min(axis=0), pts.max(axis=0)

    @classmethod
    def constant(cls, value, domain, orders=None):
        """Constant spline over ``domain`` (list of (lo, hi)); order 1 unless given."""
        value = np.atleast_1d(np.asarray(value, dtype=float))
        domain = [tuple(d) for d in domain]
        orders = orders or [1] * len(domain)
        knots = [np.concatenate([np.full(o, lo), np.full(o, hi)])
                 for o, (lo, hi) in zip(orders, domain)]
        coefs = np.broadcast_to(value, tuple(orders) + value.shape).copy()
        return cls(knots, coefs)

    # ------------------------------------------------- algebra (core/algebra/)
    # Operator sugar: the one allowed import cycle of the project (core.spline ->
    # core.algebra -> core.spline). These methods import core.algebra when called, so
    # core.spline itself loads without it; tests/core/test_architecture.py allows exactly
    # this edge (ALLOWED_CYCLE_EDGES).
    def derivative(self, axis=0):
        from .. import algebra
        return algebra.derivative(self, axis)

    def elevate(self, axis=0, times=1):
        from .. import algebra
        return algebra.elevate(self, axis, times)

    def dot(self, other):
        from .. import algebra
        return algebra.dot(self, other)

    def cross(self, other):
        from .. import algebra
        return algebra.cross(self, other)

    def __getitem__(self, key):
        from .. import algebra
        return algebra.component(self, key)

    def __add__(self, other):
        from .. import algebra
        return algebra.add(self, other)

    def __radd__(self, other):
        from .. import algebra
        return algebra.add(self, other)

    def __sub__(self, other):
        from .. import algebra
        return algebra.subtract(self, other)

    def __rsub__(self, other):
        from .. import algebra
        return algebra.add(algebra.scale(self, -1.0), other)

    def __neg__(self):
        from .. import algebra
        return algebra.scale(self, -1.0)

    def __mul__(self, other):
        from .. import algebra
        return algebra.multiply(self, other)

    def __rmul__(self, other):
        from .. import algebra
        return algebra.multiply(self, other)

    def __truediv__(self, other):
        from .. import algebra
        return algebra.divide(self, other)

    def __rtruediv__(self, other):
        from .. import algebra
        if not isinstance(other, Spline):
            other = Spline.constant(other, self.domain)
        return algebra.divide(other, self)
