"""Batched Bernstein kernels over arrays of Bezier pieces (the hot loops live here).

One convention throughout: a kernel takes the *order* k (number of coefficients, degree
k - 1) and a *parameter* axis a (array axis 1 + a of a batch).

Shape convention: a batch of tensor-product Bezier pieces is an array ``(N, k_0[, k_1], C)``:
N pieces, ``k_a`` Bernstein coefficients (order) along parameter axis a, C components
(homogeneous when rational: the weight is one of the components). Univariate batches for
root finding are ``(M, d + 1)`` (scalar coefficients only). Every kernel works on the whole
batch with a handful of array operations; Python loops run over the degree or over the
parameter axes, never over pieces, points or control points.

Kernels:
- ``product``: eq. 2.12-2.14, any bilinear form of the components at once (products,
  dot and cross products, homogeneous numerator and weight together);
- ``elevation_matrix``: eq. 2.8/2.9 closed form (raising by t = product with 1 of order t+1);
- ``derivative``, ``halve``: eq. 2.2/2.3 on pieces, and de Casteljau halving along any
  parameter axis of a tensor batch as one exact matrix product; ``split_half`` the same
  halving with the two halves sharing their middle coefficient bit for bit (the
  solvers' subdivision), ``split_uniform`` a row cut into m equal parts at once;
  ``sign_changes`` Descartes' count on coefficient rows;
- scalar batches ``(N, k_0[, k_1])`` (no component axis): ``multiply`` (eq. 2.13/2.14 by
  the outer product), ``elevate_to`` / ``elevate_common``, ``corners``; ``bernstein``
  evaluates the basis at parameters;
- ``blossom_weights`` / ``reduction_rows``: the B-spline coefficients of a piecewise
  polynomial given by its Bezier pieces, on any knot vector the pieces are smooth enough
  for (dual functionals: a coefficient is the blossom of any one piece under its support);
- ``subdivide``, ``evaluate``, ``roots``: de Casteljau subdivision and Bernstein root finding
  (subdivision until one sign change isolates a root, then safeguarded Newton);
  ``roots_split``: the same roots with one split into 32 sub-intervals for the common
  case of simple, separated roots (``roots`` for the rest);
- composition (``core.algebra.compose``): ``composed_bases`` (Bernstein bases composed
  with curve pieces), ``composed_patch`` (their contraction with patches),
  ``split_weights`` (restriction of pieces to sub-intervals).
"""
import math
from functools import lru_cache

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .. import budget

__all__ = ["binomials", "product_weights", "product", "elevation_matrix", "elevate",
           "derivative", "halving_matrices", "halve", "multiply", "elevate_to",
           "elevate_common", "corners", "bernstein", "split_half", "split_uniform",
           "sign_changes", "blossom_weights", "reduction_rows",
           "reduction_matrix", "subdivide", "evaluate", "roots", "roots_split",
           "composed_bases", "composed_patch", "split_weights"]


def _frozen(array):
    array.setflags(write=False)
    return array


@lru_cache(maxsize=None)
def binomials(n):
    """Row ``C(n, 0..n)`` as floats (exact up to n = 1029 for doubles' range)."""
    row = np.ones(n + 1)
    for i in range(1, n + 1):
        row[i] = row[i - 1] * (n - i + 1) / i
    return _frozen(np.round(row))


@lru_cache(maxsize=512)
def product_weights(k1, k2):
    """Matrix A (k1*k2, k1+k2-1) of eq. 2.12: ``R = (P outer Q).reshape(-1) @ A`` is the
    Bernstein product of a piece of order k1 and one of order k2 (along one axis);
    ``A[(i, j), i + j] = C(m, i) C(n, j) / C(m + n, i + j)`` with m = k1-1, n = k2-1."""
    m, n = k1 - 1, k2 - 1
    i = np.arange(k1)[:, None]
    j = np.arange(k2)[None, :]
    w = np.outer(binomials(m), binomials(n)) / binomials(m + n)[i + j]
    A = np.zeros((k1, k2, k1 + k2 - 1))
    A[i, j, i + j] = w
    return _frozen(A.reshape(k1 * k2, k1 + k2 - 1))


@lru_cache(maxsize=512)
def _product_tensor(k1, k2):
    """``product_weights`` as (k1, k2 * K) for contracting the first factor's index,
    transposed (K, k1 * k2) for contracting both indices at once, and as (K, k2 * k1)
    with the second factor's index first."""
    A = product_weights(k1, k2)
    K = k1 + k2 - 1
    swapped = A.reshape(k1, k2, K).transpose(2, 1, 0).reshape(K, k2 * k1)
    return (_frozen(np.ascontiguousarray(A.reshape(k1, k2 * K))),
            _frozen(np.ascontiguousarray(A.T)),
            _frozen(np.ascontiguousarray(swapped)))


def product(P, Q, form=None):
    """Bernstein product of batched pieces, eq. 2.13 (curves) / 2.14 (surfaces).

    ``P`` (N, k_0[, k_1], C1) and ``Q`` (N, l_0[, l_1], C2) are N pairs of pieces over the
    same parameter boxes; ``form`` (C1, C2, E) is the bilinear map of the components
    (``out_e = sum_cd form[c, d, e] P_c Q_d``); None means C1 == C2 == 1 (scalar product).
    Returns (N, k_0 + l_0 - 1[, k_1 + l_1 - 1], E).

    Cost, surfaces: no outer product P x Q is formed (that was ten times slower): the
    first factor's v index is spread over the product's (Toeplitz embedding), one batched
    matrix product with the second factor sums over its v index and components, and the
    u indices are summed along anti-diagonals (``_product2``)."""
    P = np.asarray(P, dtype=float)
    Q = np.asarray(Q, dtype=float)
    nvar = P.ndim - 2
    if Q.ndim != P.ndim or P.shape[0] != Q.shape[0]:
        raise ValueError(f"piece batches do not match: {P.shape} and {Q.shape}")
    N = P.shape[0]
    ks, ls = P.shape[1:-1], Q.shape[1:-1]
    if form is None:
        if P.shape[-1] != 1 or Q.shape[-1] != 1:
            raise ValueError("product without a form needs scalar pieces")
        Pf = P[..., None]  # (N, k.., 1, 1): c=d=e=0
        E = 1
    else:
        form = np.asarray(form, dtype=float)
        if form.shape[:2] != (P.shape[-1], Q.shape[-1]):
            raise ValueError(f"form {form.shape} does not fit components "
                             f"{P.shape[-1]} x {Q.shape[-1]}")
        E = form.shape[2]
        Pf = np.tensordot(P, form, axes=([-1], [0]))  # (N, k.., C2, E)
    _check_product(N, ks, ls, Q.shape[-1], E)
    if nvar == 1:
        (k0,), (l0,) = ks, ls
        C2 = Q.shape[-1]
        K0 = k0 + l0 - 1
        # Y[n, k, (i, e)] = sum_d Q[n, k, d] Pf[n, i, d, e]
        Y = np.matmul(Q, Pf.transpose(0, 2, 1, 3).reshape(N, C2, k0 * E))
        Y = Y.reshape(N, l0, k0, E).transpose(2, 1, 0, 3).reshape(k0 * l0, N * E)
        R = _product_tensor(k0, l0)[1] @ Y  # (K0, N*E)
        return R.reshape(K0, N, E).transpose(1, 0, 2)
    if nvar == 2:
        return _product2(P, Pf, Q, E)
    # general number of parameters: outer product, then one axis at a time
    letters_p = "abcdfghi"[:nvar]
    letters_q = "jklmopqr"[:nvar]
    O = np.einsum(f"n{letters_p}xe,n{letters_q}x->n" + "".join(
        p + q for p, q in zip(letters_p, letters_q)) + "e", Pf, Q)
    for axis in range(nvar):
        A = product_weights(ks[axis], ls[axis])
        # axes after n: (K_0..K_{axis-1}, k_axis, l_axis, k.., l.., e)
        pos = 1 + axis
        shape = O.shape
        O = O.reshape(shape[:pos] + (shape[pos] * shape[pos + 1],) + shape[pos + 2:])
        O = np.moveaxis(np.tensordot(O, A, axes=([pos], [0])), -1, pos)
    return O


def _check_product(N, ks, ls, C2, E):
    """Work budget of ``product``: its largest intermediate arrays (per piece: the skew
    copy X, the matrix product Y and the result R of ``_product2``; the outer product
    otherwise), estimated before any is allocated."""
    if len(ks) == 2:
        (k0, k1), (l0, l1) = ks, ls
        K0, K1 = k0 + l0 - 1, k1 + l1 - 1
        per_piece = k0 * E * K1 * (l1 * C2 + l0) + K0 * E * K1
    else:
        per_piece = 2 * math.prod(ks) * math.prod(ls) * E * C2
    budget.check(8.0 * N * per_piece, f"a Bernstein product of {N:,} pieces",
                 "raise the tolerance or the work budget")


# Surface products, measured at the sizes of bench/bench_algebra.py: spreading the v index
# by a strided "skew" copy (Toeplitz embedding) beat the dense product with the mostly-zero
# anti-diagonal tensor at every size (2-11x: the dense product wastes a factor ~K); for
# the u anti-diagonal sums, one slice addition per index beats the dense matrix product
# above k * l * K ~ 4000 multiply-adds per column.
_LOOP_U = 4000


def _binomial_grid(k0, k1, axes):
    """C(k0-1, i) C(k1-1, j) over the listed axes (ones elsewhere), shape (k0, k1)."""
    scale = np.ones((k0, k1))
    if 0 in axes:
        scale = scale * binomials(k0 - 1)[:, None]
    if 1 in axes:
        scale = scale * binomials(k1 - 1)[None, :]
    return scale


def _product2(P, Pf, Q, E):
    """Surface case of ``product``, eq. 2.14 with the binomials folded into the factors
    (C(m,i) C(n,j) / C(m+n,i+j)): (1) X[n, l, d, i, e, s] = Pf[n, i, s-l, d, e], a strided
    skew copy; (2) one batched matrix product with the second factor over (l, d);
    (3) the anti-diagonal sums over the u indices (dense weighted matrix, or one slice
    addition per index of the shorter factor)."""
    N, k0, k1 = P.shape[:3]
    _, l0, l1, C2 = Q.shape
    K0, K1 = k0 + l0 - 1, k1 + l1 - 1
    loop_u = k0 * l0 * K0 > _LOOP_U
    axes = (0, 1) if loop_u else (1,)
    Pf = Pf * _binomial_grid(k0, k1, axes)[None, :, :, None, None]
    Q = Q * _binomial_grid(l0, l1, axes)[None, :, :, None]
    X = np.zeros((N, l1, C2, k0, E, K1))
    st = X.strides
    view = as_strided(X, shape=(N, l1, C2, k0, E, k1),
                      strides=(st[0], st[1] + st[5], st[2], st[3], st[4], st[5]))
    view[...] = Pf.transpose(0, 3, 1, 4, 2)[:, None]
    # Y[n, k, (i, e, s)] = sum_{l, d} Q[n, k, l, d] X[n, (l, d), (i, e, s)]
    Y = np.matmul(Q.reshape(N, l0, l1 * C2), X.reshape(N, l1 * C2, k0 * E * K1))
    if loop_u:
        # R[n, i + k] += Y[n, k, i]: one slice addition per index of the shorter side
        Y = Y.reshape(N, l0, k0, E, K1)
        R = np.zeros((N, K0, E, K1))
        if k0 <= l0:
            for i in range(k0):
                R[:, i:i + l0] += Y[:, :, i]
        else:
            for k in range(l0):
                R[:, k:k + k0] += Y[:, k]
    else:
        # per piece: R[n] = A0^T (K0, (k, i)) @ Y[n] ((k, i), (e, s)), batched
        R = np.matmul(_product_tensor(k0, l0)[2], Y.reshape(N, l0 * k0, E * K1))
        R = R.reshape(N, K0, E, K1)
    R = R / _binomial_grid(K0, K1, axes)[None, :, None, :]
    return R.transpose(0, 1, 3, 2)  # (N, K0, K1, E)


@lru_cache(maxsize=512)
def elevation_matrix(order, times):
    """Matrix E (order+times, order): Bernstein coefficients raised by ``times`` degrees
    (eq. 2.9 applied ``times`` times, in closed form as the product with the constant 1
    of order times+1, eq. 2.12)."""
    p = order - 1
    r = np.arange(order + times)[:, None]
    i = np.arange(order)[None, :]
    j = r - i
    ok = (j >= 0) & (j <= times)
    jc = np.clip(j, 0, times)
    E = np.where(ok, binomials(p)[i] * binomials(times)[jc] / binomials(p + times)[r], 0.0)
    return _frozen(E)


def elevate(pieces, axis, times):
    """Degree-raise batched pieces ``(N, k.., C)`` along parameter ``axis`` by ``times``."""
    if times == 0:
        return pieces
    E = elevation_matrix(pieces.shape[1 + axis], times)
    return np.moveaxis(np.tensordot(E, pieces, axes=([1], [1 + axis])), 0, 1 + axis)


def derivative(pieces, axis, length):
    """Derivative along parameter ``axis`` of batched pieces ``(N, k.., [C])`` whose
    parameter boxes have lengths ``length`` (N,) along it, eq. 2.2/2.3 rescaled to the
    box: order k - 1 with coefficients (k - 1) (P_{i+1} - P_i) / length (an order-1
    piece gives zeros of order 1)."""
    k = pieces.shape[axis + 1]
    if k == 1:
        return np.zeros_like(pieces)
    scale = ((k - 1) / length).reshape((-1,) + (1,) * (pieces.ndim - 1))
    return np.diff(pieces, axis=axis + 1) * scale


@lru_cache(maxsize=512)
def halving_matrices(order):
    """Matrices (left, right), each (order, order), of de Casteljau subdivision at the
    middle (the subdivision of sec. 2.2): ``coefs @ left`` are the Bernstein
    coefficients on [0, 1/2], ``coefs @ right`` those on [1/2, 1]. The entries
    C(i, j) / 2^i are exact dyadic numbers, so each new coefficient is one dot product
    of positive weights summing to 1."""
    p = order - 1
    left = np.zeros((order, order))
    right = np.zeros((order, order))
    for i in range(order):   # over the degree
        left[:i + 1, i] = binomials(i) / 2.0 ** i
        right[i:, i] = binomials(p - i) / 2.0 ** (p - i)
    return _frozen(left), _frozen(right)


def _along(pieces, matrix, axis):
    """Apply ``matrix`` (k_in, k_out) to the coefficients along parameter ``axis`` (array
    axis 1 + axis) of a batch."""
    if pieces.ndim == 2:
        return pieces @ matrix
    moved = np.moveaxis(pieces, axis + 1, -1) @ matrix
    return np.moveaxis(moved, -1, axis + 1)


def halve(pieces, axis=0):
    """Split batched pieces ``(N, k.., [C])`` at the middle of parameter ``axis``:
    ``(left, right)``, each of the same shape (``halving_matrices``; one matrix product
    per half, along any axis of a tensor-product batch)."""
    left, right = halving_matrices(pieces.shape[axis + 1])
    return _along(pieces, left, axis), _along(pieces, right, axis)


# ---------------------------------------------------------------- scalar batches
# A scalar batch ``(N, k_0[, k_1])`` has no component axis: one scalar polynomial per
# piece, every axis after the first a parameter axis (the error terms of core.offset).

MULTIPLY_CHUNK = 1 << 21  # outer-product coefficients per chunk of a large ``multiply``


def multiply(f, g):
    """Bernstein product of scalar batches ``f`` (N, k_0[, k_1]) and ``g`` (N, l_0[, l_1]),
    eq. 2.13 / 2.14: the outer product of the coefficients contracted with
    ``product_weights`` along each axis; (N, k_0 + l_0 - 1[, k_1 + l_1 - 1]).

    Slower than ``product`` on surfaces, but every output coefficient is one weighted
    sum of the exact products f_i g_j (``product`` folds the binomials into the factors
    first, at a few more roundings)."""
    # math.prod: np.prod on a shape tuple costs microseconds, and this is a hot path
    per_piece = math.prod(f.shape[1:]) * math.prod(g.shape[1:])
    budget.check(8.0 * f.shape[0] * per_piece * 2,
                 f"a Bernstein product of {f.shape[0]:,} pieces",
                 "raise the tolerance or the work budget")
    rows = max(1, MULTIPLY_CHUNK // per_piece)
    if f.ndim == 3 and f.shape[0] > rows and g.shape[0] == f.shape[0]:
        # a batch of surface pieces the budget allows can still take seconds: in chunks
        # of pieces (one matrix product per piece: the same values), the time limit
        # looked at between them. Curve batches are one matrix product for all pieces,
        # whose roundings would depend on the chunk's size; they are small.
        out = []
        for start in range(0, f.shape[0], rows):
            budget.tick("a Bernstein product")
            out.append(_multiply(f[start:start + rows], g[start:start + rows]))
        return np.concatenate(out)
    return _multiply(f, g)


def _multiply(f, g):
    if f.ndim == 2:
        ka, kb = f.shape[1], g.shape[1]
        if kb == 1:
            return f * g
        if ka == 1:
            return g * f
        outer = f[:, :, None] * g[:, None, :]
        return outer.reshape(f.shape[0], ka * kb) @ product_weights(ka, kb)
    (ka, la), (kb, lb) = f.shape[1:], g.shape[1:]
    outer = f[:, :, None, :, None] * g[:, None, :, None, :]
    outer = outer.reshape(f.shape[0], ka * kb, la * lb)
    out = product_weights(ka, kb).T @ outer
    return out @ product_weights(la, lb)


@lru_cache(maxsize=512)
def _raising(order, new_order):
    """``elevation_matrix`` transposed, (order, new_order), for ``coefs @ matrix``."""
    return _frozen(np.ascontiguousarray(elevation_matrix(order, new_order - order).T))


def elevate_to(f, orders):
    """Raise a scalar batch ``f`` (N, k_0[, k_1]) to the per-axis ``orders`` (each at
    least f's; eq. 2.9 in closed form): one matrix product per axis (the small batches
    of the offset error model pay ``elevate``'s tensordot set-up ten times over), order-1
    pieces repeated."""
    for axis, k_new in enumerate(orders):
        k = f.shape[axis + 1]
        if k != k_new:
            f = np.repeat(f, k_new, axis=axis + 1) if k == 1 \
                else _along(f, _raising(k, k_new), axis)
    return f


def elevate_common(*batches):
    """Scalar batches raised to their common orders (the largest along each axis), so
    that they can be added coefficient-wise (eq. 2.6 / 2.7)."""
    orders = tuple(max(f.shape[axis + 1] for f in batches)
                   for axis in range(batches[0].ndim - 1))
    return [elevate_to(f, orders) for f in batches]


def corners(f):
    """Values of a scalar batch (N, k_0[, k_1]) at the corners of its parameter boxes:
    (N, 2 ** nvar), the corner index's bits the ends (0 low, 1 high) along u[, v]."""
    if f.ndim == 2:
        return f[:, [0, -1]]
    return f[:, [0, 0, -1, -1], [0, -1, 0, -1]]


def bernstein(order, t):
    """Bernstein basis of the given order at local parameters ``t`` (any shape):
    ``t.shape + (order,)``, B_i(t) = C(p, i) t^i (1 - t)^(p - i) with p = order - 1 (all
    terms positive: relative error O(p eps) per value, as for de Casteljau)."""
    t = np.asarray(t, dtype=float)[..., None]
    p = order - 1
    i = np.arange(order)
    return binomials(p) * t ** i * (1.0 - t) ** (p - i)


@lru_cache(maxsize=None)
def _stacked_halves(k):
    """Stacked de Casteljau matrices at t = 1/2, shape (2k, k): rows 0..k-1 give the left
    half's coefficients, rows k..2k-1 the right half's. Entries C(j, i) / 2^j are exact."""
    p = k - 1
    mat = np.zeros((2 * k, k))
    for j in range(k):
        for i in range(j + 1):
            mat[j, i] = math.comb(j, i) / 2.0 ** j  # left: B_i^j(1/2)
        for i in range(j, k):
            mat[k + j, i] = math.comb(p - j, i - j) / 2.0 ** (p - j)  # right: B_{i-j}^{p-j}
    return _frozen(mat)


def split_half(pieces, axis=0, row_exact=False):
    """Split every piece of a batch ``(N, k..[, C])`` in half along parameter ``axis``
    (array axis 1 + axis; de Casteljau at 1/2, one stacked matrix product).

    Returns ``(left, right)`` of the same shape; ``right``'s first coefficient along
    ``axis`` is a copy of ``left``'s last, so the two halves agree exactly at the cut (the
    solvers' subdivision; ``halve`` computes both halves independently).

    ``row_exact``: each piece's halves do not depend, bit for bit, on the other pieces of
    the batch (an einsum, summing over the coefficients in one fixed order; a BLAS
    product rounds a row differently with the batch's size and thread split): batched
    solves then give every problem the answer of its lone call."""
    array_axis = axis + 1
    k = pieces.shape[array_axis]
    if k == 1:
        return pieces.copy(), pieces.copy()
    last = array_axis == pieces.ndim - 1
    moved = pieces if last else np.moveaxis(pieces, array_axis, -1)
    if row_exact:
        both = np.einsum("...k,jk->...j", moved, _stacked_halves(k))
    else:
        both = moved @ _stacked_halves(k).T
    left, right = both[..., :k], both[..., k:]
    right[..., 0] = left[..., -1]
    if last:
        return left, right
    return np.moveaxis(left, -1, array_axis), np.moveaxis(right, -1, array_axis)


@lru_cache(maxsize=None)
def _uniform_split(k, m):
    """Stacked matrices (m k, k) giving the coefficients of an order-k Bernstein row on
    each of the m equal sub-intervals [j/m, (j+1)/m]: block j = de Casteljau's left part
    at (j+1)/m followed by the right part at j/(j+1) (convex weights throughout)."""
    p = k - 1
    blocks = []
    for j in range(m):
        a, b = j / m, (j + 1) / m
        left = np.zeros((k, k))  # coefficients on [0, b]
        for r in range(k):
            left[r, :r + 1] = bernstein(r + 1, b)
        t = a / b
        right = np.zeros((k, k))  # right part at t of a row on [0, 1]
        for r in range(k):
            right[r, r:] = bernstein(p - r + 1, t)
        blocks.append(right @ left)
    return _frozen(np.concatenate(blocks))


@lru_cache(maxsize=None)
def _uniform_split_t(k, m):
    """``_uniform_split`` transposed, (k, m k), contiguous (the row-exact einsum)."""
    return _frozen(np.ascontiguousarray(_uniform_split(k, m).T))


def split_uniform(rows, m, row_exact=False):
    """Cut every row (N, k) of scalar Bernstein coefficients into m equal parts: returns
    (N, m, k); neighbouring parts share their end coefficient exactly. ``row_exact``:
    as in ``split_half`` (an einsum with a fixed summation order per row, so each row's
    parts do not depend on the other rows of the batch)."""
    n, k = rows.shape
    if row_exact:
        out = np.einsum("nk,km->nm", rows, _uniform_split_t(k, m)).reshape(n, m, k)
    else:
        out = (rows @ _uniform_split(k, m).T).reshape(n, m, k)
    out[:, :-1, -1] = out[:, 1:, 0]
    out[:, 0, 0] = rows[:, 0]
    out[:, -1, -1] = rows[:, -1]
    return out


def sign_changes(values, axis=-1):
    """Strict sign changes along ``axis``, zeros ignored (Descartes' count for Bernstein
    coefficients: an upper bound on the roots in the open interval, of equal parity)."""
    s = np.sign(np.moveaxis(values, axis, -1))
    n = s.shape[-1]
    idx = np.where(s != 0, np.arange(n), -1)
    last = np.maximum.accumulate(idx, axis=-1)
    filled = np.where(last >= 0, np.take_along_axis(s, np.maximum(last, 0), axis=-1), 0.0)
    return np.count_nonzero(filled[..., 1:] * filled[..., :-1] < 0, axis=-1)


def blossom_weights(a, b, args):
    """Weights (N, p+1) such that the blossom of a degree-p Bezier piece on [a, b] at the
    p arguments ``args`` (N, p) is ``weights @ coefs`` (de Casteljau with one parameter
    per level; exact for arguments outside [a, b] too, at an amplification of rounding
    errors of prod(|1 - s| + |s|)).

    A level whose argument is an end of [a, b] (s = 0 or 1) is exact (it pads or shifts
    the weights by one place), so only the other arguments are run through de Casteljau,
    in their order, and the result is shifted by the count of s = 1: the same weights
    bit for bit (up to the sign of zeros), in a few levels instead of p where the
    arguments are knots of high multiplicity (the dual functionals of
    ``reduction_rows``)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    args = np.asarray(args, dtype=float)
    N, p = args.shape
    s = (args - a[:, None]) / (b - a)[:, None]
    at_a, at_b = s == 0.0, s == 1.0
    general = ~(at_a | at_b)
    count = np.count_nonzero(general, axis=1)
    levels = int(count.max(initial=0))
    if levels == p:  # nothing to skip
        return _casteljau_weights(s)
    # the general arguments first, in their order; rows with fewer pad with s = 0 (exact)
    order = np.argsort(~general, axis=1, kind="stable")[:, :levels]
    sg = np.take_along_axis(s, order, axis=1)
    sg[np.arange(levels)[None, :] >= count[:, None]] = 0.0
    w = _casteljau_weights(sg)  # (N, levels + 1)
    shift = np.count_nonzero(at_b, axis=1)
    out = np.zeros((N, p + 1))
    j = np.arange(levels + 1)[None, :]
    keep = j <= count[:, None]
    rows = np.broadcast_to(np.arange(N)[:, None], keep.shape)
    out[rows[keep], (shift[:, None] + j)[keep]] = w[keep]
    return out


def _casteljau_weights(s):
    """de Casteljau on the weights, one level per column of ``s`` (N, levels)."""
    N, levels = s.shape
    w = np.ones((N, 1))
    for r in range(levels):
        sr = s[:, r:r + 1]
        new = np.zeros((N, r + 2))
        new[:, :-1] = w * (1.0 - sr)
        new[:, 1:] += w * sr
        w = new
    return w


def reduction_rows(breaks, knots, order):
    """B-spline coefficients on ``knots`` (clamped, n + order values, every interior knot
    one of the breaks) from S Bezier pieces of order ``order`` over ``breaks`` (S+1
    values), as ``(piece, W)``: coefficient j is ``W[j] @ pieces[piece[j]]`` (W (n, order)).

    Exact when the piecewise polynomial has the continuity the knot multiplicities
    require: then every piece under the support of B_j has the same blossom at the
    knots t_{j+1..j+p}, the dual functional of B_j. Each row takes the piece with the
    least rounding amplification prod(|1 - s| + |s|) of its blossom arguments, so rows
    are plain copies wherever the arguments are the piece's ends (multiplicity >= the
    degree) and blends only near knots of higher continuity."""
    breaks = np.asarray(breaks, dtype=float)
    knots = np.asarray(knots, dtype=float)
    S = len(breaks) - 1
    n = len(knots) - order
    p = order - 1
    mults = np.searchsorted(knots, breaks[1:-1], side="right") - np.searchsorted(
        knots, breaks[1:-1], side="left")
    if np.all(mults >= max(p, 1)) and n == S * order - np.count_nonzero(mults < order):
        # Bezier form: every coefficient is a piece's own coefficient (shared ones taken
        # from the earlier piece), no blossoms needed
        keep = np.ones((S, order), dtype=bool)
        keep[1:, 0] = mults >= order
        index = np.flatnonzero(keep.ravel())
        W = np.zeros((n, order))
        W[np.arange(n), index % order] = 1.0
        return index // order, W
    j = np.arange(n)
    left = knots[j]
    right = knots[j + order]
    first = np.searchsorted(breaks, left, side="left")
    first = np.clip(first, 0, S - 1)
    last = np.searchsorted(breaks, right, side="right") - 2
    width = int(np.clip(np.max(last - first + 1), 1, order))
    cand = first[:, None] + np.arange(width)[None, :]  # (n, width) candidate pieces
    valid = (cand <= S - 1)
    cand_c = np.clip(cand, 0, S - 1)
    valid &= breaks[cand_c + 1] <= right[:, None] + 0.0
    valid &= breaks[cand_c] >= left[:, None]
    valid[:, 0] |= ~valid.any(axis=1)  # always keep one (degenerate supports)
    if p > 0:
        args = knots[j[:, None] + 1 + np.arange(p)[None, :]]  # (n, p)
        a = breaks[cand_c]
        b = breaks[cand_c + 1]
        s = (args[:, None, :] - a[..., None]) / (b - a)[..., None]
        amp = np.prod(np.abs(1.0 - s) + np.abs(s), axis=2)
        amp = np.where(valid, amp, np.inf)
        pick = np.argmin(amp, axis=1)
    else:
        args = np.zeros((n, 0))
        pick = np.argmax(valid, axis=1)
    piece = cand_c[j, pick]
    a, b = breaks[piece], breaks[piece + 1]
    # rows whose arguments are all ends of their piece are copies of one coefficient
    at_b = args == b[:, None]
    copy = np.all(at_b | (args == a[:, None]), axis=1)
    W = np.zeros((n, order))
    W[np.flatnonzero(copy), np.count_nonzero(at_b[copy], axis=1)] = 1.0
    blend = np.flatnonzero(~copy)
    if blend.size:
        W[blend] = blossom_weights(a[blend], b[blend], args[blend])
    return piece, W


def reduction_matrix(breaks, knots, order):
    """``reduction_rows`` as a matrix (n, S*order) on the flattened pieces, and ``index``
    (n,), the selected column per row when the matrix is a pure selection (else None)."""
    piece, W = reduction_rows(breaks, knots, order)
    n = W.shape[0]
    S = len(breaks) - 1
    mat = np.zeros((n, S * order))
    cols = piece[:, None] * order + np.arange(order)[None, :]
    np.put_along_axis(mat, cols, W, axis=1)
    index = None
    if np.all((W == 0.0) | (W == 1.0)) and np.all(W.sum(axis=1) == 1.0):
        index = cols[np.arange(n), np.argmax(W, axis=1)]
    return mat, index


def subdivide(coefs, t=0.5):
    """De Casteljau split of batched univariate pieces (M, d+1) at local parameter t
    (scalar or (M,)): returns (left, right), each (M, d+1)."""
    coefs = np.asarray(coefs, dtype=float)
    M, k = coefs.shape
    t = np.broadcast_to(np.asarray(t, dtype=float), (M,))[:, None]
    left = np.empty_like(coefs)
    right = np.empty_like(coefs)
    work = coefs
    left[:, 0] = work[:, 0]
    right[:, -1] = work[:, -1]
    for r in range(1, k):
        work = work[:, :-1] + t * (work[:, 1:] - work[:, :-1])
        left[:, r] = work[:, 0]
        right[:, k - 1 - r] = work[:, -1]
    return left, right


def evaluate(coefs, t, derivative=False):
    """Values (M,) of batched univariate pieces (M, d+1) at local parameters t (M,) by
    de Casteljau; with ``derivative=True`` returns (values, first derivatives)."""
    coefs = np.asarray(coefs, dtype=float)
    t = np.asarray(t, dtype=float)[:, None]
    d = coefs.shape[1] - 1
    work = coefs
    if d == 0:
        value = work[:, 0].copy()
        return (value, np.zeros_like(value)) if derivative else value
    for _ in range(d - 1):
        work = work[:, :-1] + t * (work[:, 1:] - work[:, :-1])
    value = work[:, 0] + t[:, 0] * (work[:, 1] - work[:, 0])
    if derivative:
        return value, d * (work[:, 1] - work[:, 0])
    return value


def roots(coefs, atol=0.0, max_depth=48):
    """Roots in [0, 1] of batched univariate Bernstein polynomials.

    ``coefs`` (M, d+1); ``atol`` (scalar or (M,)) is the size below which a coefficient
    counts as zero. Returns ``(owner, t)``: owner indices into the batch and the roots,
    sorted by (owner, t), duplicates removed. A polynomial that is zero within ``atol``
    over a whole interval reports no roots there (it touches the level everywhere and
    crosses nowhere); roots at interval ends are reported from the end coefficients.

    Subdivision (the first three levels as one matrix product onto eighths, then batched
    de Casteljau at midpoints) discards intervals whose coefficients
    have one sign (convex hull), and isolates intervals whose end values have opposite
    signs and whose coefficients change sign once (then, by the variation diminishing
    property and parity, there is exactly one root, and it is simple); those are solved
    by Newton's method safeguarded by bisection, all at once. Multiple roots and clusters
    below 2^-max_depth are reported once at the midpoint of their last interval."""
    coefs = np.asarray(coefs, dtype=float)
    M, k = coefs.shape
    tol_all = np.broadcast_to(np.asarray(atol, dtype=float), (M,))
    # the first three bisection levels at once: coefficients on the 8 sub-intervals of
    # [0, 1] by one matrix product (exact: blossoms of each polynomial)
    split8 = _split_matrix(k, 8)
    c = (coefs @ split8).reshape(M * 8, k)
    owner = np.repeat(np.arange(M), 8)
    lo = np.tile(np.arange(8) / 8.0, M)
    hi = np.tile(np.arange(1, 9) / 8.0, M)
    found_o, found_t = [], []
    iso = []
    index = np.arange(k)
    for depth in range(max_depth + 1):
        tol = tol_all[owner]
        pos = c > tol[:, None]
        neg = c < -tol[:, None]
        any_pos = pos.any(axis=1)
        any_neg = neg.any(axis=1)
        crossing = any_pos & any_neg
        # one sign change: every positive coefficient before every negative one, or the
        # reverse, with non-zero ends
        last_pos = np.max(np.where(pos, index, -1), axis=1)
        last_neg = np.max(np.where(neg, index, -1), axis=1)
        first_pos = np.argmax(pos, axis=1)
        first_neg = np.argmax(neg, axis=1)
        ends = (pos[:, 0] & neg[:, -1]) | (neg[:, 0] & pos[:, -1])
        single = ends & ((last_pos < first_neg) | (last_neg < first_pos))
        zero_lo = np.abs(c[:, 0]) <= tol
        zero_hi = np.abs(c[:, -1]) <= tol
        # intervals left behind record their zero ends (roots at ends or midpoints)
        behind = (any_pos | any_neg) & (~crossing if depth < max_depth else True)
        found_o += [owner[behind & zero_lo], owner[behind & zero_hi]]
        found_t += [lo[behind & zero_lo], hi[behind & zero_hi]]
        if np.any(single):
            iso.append((owner[single], lo[single], hi[single], c[single]))
        split = crossing & ~single
        if depth == max_depth:
            found_o.append(owner[split])
            found_t.append(0.5 * (lo[split] + hi[split]))
            break
        # an interval with a zero end that keeps a sign change down to 2^-24 holds a
        # root at that end (recorded by its neighbour): stop there
        split &= ~(((hi - lo) < 2.0 ** -24) & (zero_lo | zero_hi))
        if not np.any(split):
            break
        owner, lo, hi, c = owner[split], lo[split], hi[split], c[split]
        left, right = subdivide(c, 0.5)
        mid = 0.5 * (lo + hi)
        owner = np.concatenate([owner, owner])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        c = np.concatenate([left, right])
    if iso:
        o = np.concatenate([x[0] for x in iso])
        a = np.concatenate([x[1] for x in iso])
        b = np.concatenate([x[2] for x in iso])
        cc = np.concatenate([x[3] for x in iso])
        found_o.append(o)
        found_t.append(a + (b - a) * _newton_bracketed(cc))
    o = np.concatenate(found_o)
    t = np.concatenate(found_t)
    if o.size == 0:
        return o.astype(int), t
    order = np.lexsort((t, o))
    o, t = o[order], t[order]
    keep = np.concatenate([[True], (np.diff(o) != 0) | (np.diff(t) > 0)])
    return o[keep], t[keep]


@lru_cache(maxsize=64)
def _split_matrix(k, parts):
    """Matrix (k, parts * k): Bernstein coefficients on [0, 1] to those on the ``parts``
    equal sub-intervals (row-blocks of the result), by blossoms."""
    d = k - 1
    lo = np.repeat(np.arange(parts) / parts, k)
    hi = lo + 1.0 / parts
    r = np.tile(np.arange(k), parts)
    args = np.where(np.arange(d)[None, :] < (d - r)[:, None], lo[:, None], hi[:, None])
    W = blossom_weights(np.zeros(parts * k), np.ones(parts * k), args.reshape(parts * k, d))
    return _frozen(np.ascontiguousarray(W.T))


@lru_cache(maxsize=64)
def _sample_basis(k, count=17):
    """Nodes (count,) and Bernstein basis (k, count) of degree k - 1 at them."""
    t = np.linspace(0.0, 1.0, count)
    return _frozen(t), _frozen(np.ascontiguousarray(bernstein(k, t).T))


def _newton_bracketed(c, steps=60):
    """The single root in [0, 1] of each row of c (M, d+1), whose end values have
    opposite signs: Newton from the secant point of the bracketing pair among 17 samples,
    bisection when a step leaves the bracket; once every row takes Newton steps below 1e-6, one last step (quadratic
    convergence) gives full precision."""
    M, k = c.shape
    neg_left = c[:, 0] < 0  # f(a) < 0 < f(b) when True
    # start: the sign change among 17 samples (one matrix product), secant inside it
    nodes, basis17 = _sample_basis(k)
    vals = c @ basis17  # (M, 17)
    change = np.argmax((vals[:, 1:] < 0) != (vals[:, :1] < 0), axis=1)
    rows = np.arange(M)
    a, b = nodes[change], nodes[change + 1]
    fa, fb = vals[rows, change], vals[rows, change + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(fa != fb, a - fa * (b - a) / (fb - fa), 0.5 * (a + b))
    t = np.clip(t, a, b)
    eps = 2 * np.finfo(float).eps
    for _ in range(steps):
        f, df = evaluate(c, t, derivative=True)
        below = (f < 0) == neg_left  # t is on the a side of the root
        a = np.where(below, t, a)
        b = np.where(below, b, t)
        safe = np.where(df != 0, df, 1.0)
        newton = t - f / safe
        ok = (df != 0) & (newton >= a) & (newton <= b)
        new = np.where(ok, newton, 0.5 * (a + b))
        new = np.where(f == 0, t, new)
        step = np.abs(new - t)
        t = new
        if np.all(step <= eps):
            break
        if np.all(ok | (f == 0)) and np.all(step <= 1e-6):
            # quadratic convergence: one more Newton step reaches full precision
            f, df = evaluate(c, t, derivative=True)
            safe = np.where(df != 0, df, 1.0)
            newton = t - f / safe
            good = (df != 0) & (newton >= a) & (newton <= b)
            return np.where(good, newton, t)
    return t


# ------------------------------------------------------------ composition kernels
# (core.algebra.compose, thesis 6.2): small constant tensors cached by their sizes, so
# that each step over a batch of pieces is one broadcast product and one matrix product.

@lru_cache(maxsize=64)
def _basis_step(go, T, r):
    """Matrix (go * 2 * T * r, (T + go - 1) * (r + 1)) of one step of the recursion
    B^r_i = Y B^{r-1}_i + X B^{r-1}_{i-1} on Bernstein coefficients: rows (a, c, t, i)
    of the outer product of (Y, X) (order go, c = 0 for Y) and B^{r-1} (order T, index
    i < r), columns (s, i') of B^r (order T + go - 1), weights of eq. 2.12."""
    d = go - 1
    K = T + d
    w = product_weights(go, T).reshape(go, T, K)  # w[a, t, a + t]
    G = np.zeros((go, 2, T, r, K, r + 1))
    i = np.arange(r)
    for c in (0, 1):
        G[:, c, :, i, :, i + c] = w[None]
    return _frozen(np.ascontiguousarray(G.reshape(go * 2 * T * r, K * (r + 1))))


def composed_bases(XY, order):
    """Bernstein bases of degree order - 1 composed with curve pieces: ``XY`` (N, go, 2)
    holds per piece the coefficients of Y = w - c and X = c (c the curve's coordinate
    mapped to [0, 1] of the patch, w its weight, 1 for a polynomial curve); returns
    (N, (order - 1) (go - 1) + 1, order), the coefficients of
    B_i(c / w) w^(order - 1) = C(p, i) X^i Y^(p - i) for i < order, by the recursion
    B^r_i = Y B^{r-1}_i + X B^{r-1}_{i-1} (eq. 6.2/6.3, homogeneous), one matrix
    product per degree."""
    N, go, _ = XY.shape
    if order == 1:
        return np.ones((N, 1, 1))
    B = XY
    T = go
    for r in range(2, order):
        O = XY[:, :, :, None, None] * B[:, None, None, :, :]  # (N, go, 2, T, r)
        B = (O.reshape(N, -1) @ _basis_step(go, T, r)).reshape(N, T + go - 1, r + 1)
        T += go - 1
    return B


def composed_patch(U, V, P):
    """Sum_ij P_ij U_i V_j per piece, in Bernstein form: ``U`` (N, Tu, k0) and ``V``
    (N, Tv, k1) the composed bases along u and v (``composed_bases``), ``P`` (N, k0, k1,
    E) the patches' coefficients; returns (N, Tu + Tv - 1, E) (eq. 2.13 for the final
    products U_i V_j, contracted first with the patch: two batched matrix products and one
    with the weights of eq. 2.12)."""
    N, Tu, k0 = U.shape
    Tv = V.shape[1]
    E = P.shape[-1]
    Z = np.matmul(V[:, None], P)  # (N, k0, Tv, E): sum_j V_bj P_ij
    Y = np.matmul(U, Z.reshape(N, k0, Tv * E)).reshape(N, Tu * Tv, E)
    # the weights of eq. 2.12 as one matrix product over all pieces and components
    # (a broadcast product would run one small product per piece)
    Yt = Y.transpose(1, 0, 2).reshape(Tu * Tv, N * E)
    R = _product_tensor(Tu, Tv)[1] @ Yt  # (Tu + Tv - 1, N * E)
    return R.reshape(-1, N, E).transpose(1, 0, 2)  # (N, Tu + Tv - 1, E)


def roots_split(coefs, atol=0.0, parts=32, unique=True):
    """``roots`` for batches where most polynomials have simple, well separated roots:
    every polynomial is cut into ``parts`` equal intervals at once (one matrix product);
    where each interval is either free of sign changes or isolates one (a single sign
    change with non-zero ends), the roots are the zero ends of the former and the Newton
    roots (``_newton_isolated``) of the latter; every other polynomial (multiple roots,
    tangencies, clusters, zero ends inside a crossing) goes through ``roots``. Same
    output convention as ``roots``: (owner, t) sorted, duplicates removed; with
    ``unique=False`` unsorted, a zero at a division point once per interval it ends
    (for callers that merge close values anyway: a few array operations fewer)."""
    coefs = np.asarray(coefs, dtype=float)
    M, k = coefs.shape
    if M == 0:
        return np.zeros(0, dtype=int), np.zeros(0)
    tol_all = atol if getattr(atol, "shape", None) == (M,) else np.broadcast_to(
        np.asarray(atol, dtype=float), (M,))
    # coefficients on the sub-intervals, laid out (k, parts, M): reductions over the
    # coefficient index are then element-wise operations on contiguous rows
    c = (_split_matrix_t(k, parts) @ coefs.T).reshape(k, parts, M)
    c[0, 1:] = c[-1, :-1]  # shared ends bitwise equal (the value at the division point)
    # signs beyond the tolerance; an interval isolates one root when its sign sequence
    # runs monotonically from one non-zero end to the other of opposite sign (total
    # variation 2 = max - min: Descartes' one change); other crossings are left to roots
    sg = (c > tol_all).view(np.int8) - (c < -tol_all).view(np.int8)
    lo_s = np.minimum.reduce(sg, axis=0)
    hi_s = np.maximum.reduce(sg, axis=0)
    crossing = (hi_s - lo_s) == 2
    if k > 2:
        variation = np.add.reduce(np.abs(sg[1:] - sg[:-1]), axis=0, dtype=np.int16)
        single = crossing & (variation == 2)
        hard = np.logical_or.reduce(crossing ^ single, axis=0)  # (M,)
    else:
        single = crossing
        hard = np.zeros(M, dtype=bool)
    # intervals of one sign touching zero at an end: the zero ends are roots
    behind = (hi_s != lo_s) ^ crossing
    any_hard = bool(np.logical_or.reduce(hard))
    if any_hard:
        behind &= ~hard
        single &= ~hard
    p_lo, o_lo = (behind & (sg[0] == 0)).nonzero()
    p_hi, o_hi = (behind & (sg[-1] == 0)).nonzero()
    p_s, o_s = single.nonzero()
    found_o = [o_lo, o_hi, o_s]
    found_t = [p_lo / parts, (p_hi + 1) / parts]
    found_t.append((p_s + _newton_isolated(c[:, p_s, o_s].T)) / parts if o_s.size
                   else np.zeros(0))
    if any_hard:
        rows = np.flatnonzero(hard)
        o_h, t_h = roots(coefs[rows], tol_all[rows])
        found_o.append(rows[o_h])
        found_t.append(t_h)
    o = np.concatenate(found_o)
    t = np.concatenate(found_t).astype(float)
    if o.size == 0 or not unique:
        return o.astype(int), t
    order = np.lexsort((t, o))
    o, t = o[order], t[order]
    keep = np.empty(len(o), dtype=bool)
    keep[0] = True
    keep[1:] = (o[1:] != o[:-1]) | (t[1:] > t[:-1])
    return o[keep], t[keep]


@lru_cache(maxsize=64)
def _split_matrix_t(k, parts):
    """``_split_matrix`` transposed with its columns in (coefficient, part) order:
    (k * parts, k), for sub-interval coefficients laid out (k, parts, M). Built in that
    order directly: with three parts or more some row's blossom arguments all lie inside
    (0, 1), so ``blossom_weights`` on [0, 1] is plain de Casteljau on the arguments,
    row by row (the same weights bit for bit, without its bookkeeping)."""
    if parts < 3:
        S = _split_matrix(k, parts).reshape(k, parts, k).transpose(2, 1, 0)
        return _frozen(np.ascontiguousarray(S.reshape(k * parts, k)))
    d = k - 1
    lo = np.arange(parts) / parts
    hi = lo + 1.0 / parts
    r = np.arange(k)[:, None, None]
    args = np.where(np.arange(d)[None, None, :] < d - r, lo[None, :, None],
                    hi[None, :, None])  # (k, parts, d): d - r at lo, r at hi
    return _frozen(_casteljau_weights(args.reshape(k * parts, d)))


@lru_cache(maxsize=16)
def _exponents(k):
    """Exponents 0..k-1 (floats) and 1..k-1 of the power form of order k."""
    e = np.arange(k, dtype=float)
    return _frozen(e), _frozen(e[1:].copy())


@lru_cache(maxsize=16)
def _power_matrix(k):
    """Matrix (k, k): Bernstein coefficients of order k to power coefficients on [0, 1]
    (``coefs @ matrix``), a_j = sum_i c_i C(p, j) C(j, i) (-1)^(j - i) for i <= j."""
    p = k - 1
    i = np.arange(k)[:, None]
    j = np.arange(k)[None, :]
    jc = np.maximum(j, i)
    Cji = _pascal(k).T  # C(j, i) at [i, j], 0 for i > j
    mat = np.where(i <= j, binomials(p)[jc] * Cji * (-1.0) ** (j - i), 0.0)
    return _frozen(mat)


def _pascal(k):
    """Binomials C(n, j) at [n, j] for n, j < k (0 for j > n), exact: the rows of
    ``binomials`` (built once each) as one table instead of k * k Python lookups."""
    table = np.zeros((k, k))
    for n in range(k):
        table[n, :n + 1] = binomials(n)
    return table


@lru_cache(maxsize=16)
def _power_pair_matrix(k):
    """Matrix (k, 2k): Bernstein coefficients of order k to the power coefficients of f
    and f' interleaved, (a_0, a_1, a_1, 2 a_2, ..., a_{k-1}, 0) (``_power_matrix``)."""
    P = _power_matrix(k)
    pair = np.zeros((k, k, 2))
    pair[:, :, 0] = P
    pair[:, :-1, 1] = P[:, 1:] * _exponents(k)[1]
    return _frozen(pair.reshape(k, 2 * k))


def _newton_isolated(c, max_power=6):
    """The single root in [0, 1] of each row of c (M, d+1) whose coefficients change sign
    once between non-zero end values: Newton from the secant point of the end values on
    the power form (f and f' from one batched product per step; low degrees only),
    polished by one Newton step on the Bernstein form (de Casteljau); rows that do not
    converge inside [0, 1] go through the safeguarded ``_newton_bracketed``."""
    M, k = c.shape
    if k > max_power or k < 2:
        return _newton_bracketed(c)
    f0 = c[:, 0]
    t = f0 / (f0 - c[:, -1])
    e = _exponents(k)[0]
    A = (c @ _power_pair_matrix(k)).reshape(M, k, 2)  # (f, f') = (1, t, t^2, ..) @ A
    with np.errstate(all="ignore"):
        # a zero derivative gives an infinite or undefined step, a diverging row
        # overflows: such rows end outside [0, 1] or undefined, caught by the check below
        for _ in range(10):
            fd = np.matmul((t[:, None] ** e)[:, None, :], A)  # (M, 1, 2)
            step = fd[:, 0, 0] / fd[:, 0, 1]
            t = t - step
            if np.maximum.reduce(np.abs(step)) <= 1e-6:  # quadratic: the polishing
                break  # step below ends it
        # the polishing step on the Bernstein form (de Casteljau)
        f, df = evaluate(c, t, derivative=True)
        new = t - f / df
    ok = (np.abs(new - t) <= 1e-6) & (new >= 0.0) & (new <= 1.0)
    if not ok.all():
        bad = ~ok
        new[bad] = _newton_bracketed(c[bad])
    return new


@lru_cache(maxsize=16)
def _split_tables(go):
    """Index and weight tables of ``split_weights`` for order go: Q-index (go, go) and
    binomials (go, go) of the s0 factors (row r: degree d - r), the same for s1 (row r:
    degree r), and the convolution (go * go, go)."""
    d = go - 1
    r = np.arange(go)[:, None]
    j = np.arange(go)[None, :]
    q0 = d - r
    ok0 = j <= q0
    idx0 = np.where(ok0, q0 - j, 0)
    pascal = _pascal(go)  # C(q, j), 0 where j > q: the masks below hold already
    K0 = np.where(ok0, pascal[q0[:, 0]], 0.0)
    ok1 = j <= r
    idx1 = np.where(ok1, r - j, 0)
    K1 = np.where(ok1, pascal[r[:, 0]], 0.0)
    # conv[a, b, s] = 1 where a + b = s (products of the two factors' powers of z)
    a = np.arange(go)
    conv = np.equal.outer(a[:, None] + a[None, :], a).astype(float)
    return (_frozen(idx0), _frozen(K0), _frozen(idx1), _frozen(K1),
            _frozen(conv.reshape(go * go, go)))


def split_weights(s0, s1, order):
    """Matrices (N, order, order) taking the Bezier coefficients of a piece on [0, 1] to
    those of its restriction to [s0, s1] (N each, inside [0, 1]): row r is the blossom
    at d - r arguments s0 and r arguments s1, as the product of
    ((1 - s0) + s0 z)^(d - r) and ((1 - s1) + s1 z)^r (sums of positive terms)."""
    s0 = np.asarray(s0, dtype=float)
    s1 = np.asarray(s1, dtype=float)
    N = s0.shape[0]
    if order == 1:
        return np.ones((N, 1, 1))
    idx0, K0, idx1, K1, conv = _split_tables(order)
    e = _exponents(order)[0]
    A0 = (s0[:, None] ** e)[:, None, :] * ((1.0 - s0)[:, None] ** e)[:, idx0] * K0
    A1 = (s1[:, None] ** e)[:, None, :] * ((1.0 - s1)[:, None] ** e)[:, idx1] * K1
    O = A0[:, :, :, None] * A1[:, :, None, :]  # (N, r, j, l)
    return (O.reshape(N * order, order * order) @ conv).reshape(N, order, order)
