"""Zero-set functions: scalar property splines turned into polynomial splines with the
same zero set and sign inside the domain (collapsed edges divided out), and their
contours and sign regions in (u, v); shared by analyze, tool_regions and silhouette.

Numeric helpers on Bezier pieces (pure numpy) over ``core.solve``. Pieces are
(S0, S1, k0, k1): Bezier piece (i, j) of order (k0, k1).
"""
import numpy as np

from ..solve import contours, sign_regions
from ..spline import Spline
from ..spline import bezier as _bezier

CONTOUR_TOL = 1e-4    # chord tolerance in (u, v), relative to the domain size


def piece_array(spline):
    """Scalar polynomial spline -> (S0, S1, k0, k1) Bezier pieces and breaks."""
    pieces, breaks = spline.bezier_pieces()
    return pieces[..., 0], breaks


def _deflate_side(c, axis, side, tol_abs):
    """Divide the pieces along one domain side by their local parameter s (side 0) or
    1 - s (side 1) while their row on that side vanishes (a collapsed edge: the normal and
    everything built on it vanish there identically). Bernstein identity
    s B_{i-1}^{n-1} = (i/n) B_i^n; the quotient is raised back to degree n, so the piece
    keeps its order. Inside the domain the factor is positive: the zero set is unchanged,
    and at the far side of the piece s = 1, so values stay continuous across knot lines."""
    k = c.shape[2 + axis]
    p = np.moveaxis(c, (axis, 2 + axis), (0, 1)).copy()   # (S_a, k_a, S_b, k_b)
    idx = 0 if side == 0 else -1
    e = p[idx]                                            # (k_a, S_b, k_b)
    done = 0
    while done < k - 1:
        row = e[0] if side == 0 else e[-1]
        if np.abs(row).max() > tol_abs:
            break
        n = k - 1
        i = np.arange(1, k) if side == 0 else np.arange(0, k - 1)
        factor = n / i if side == 0 else n / (n - i)
        g = (e[1:] if side == 0 else e[:-1]) * factor[:, None, None]
        e = np.tensordot(_bezier.elevation_matrix(k - 1, 1), g, axes=([1], [0]))
        done += 1
    p[idx] = e
    return np.moveaxis(p, (0, 1), (axis, 2 + axis)), done


def zero_set_function(pieces, breaks, noise=0.0, sides=None):
    """A polynomial scalar Spline with the same zero set and sign as the pieces inside the
    domain: pieces whose coefficients are all within ``noise`` become exactly 0 (flat:
    rounding of an identically vanishing function), then boundary rows that vanish
    identically are divided out (``_deflate_side``). ``sides``, a list, receives the
    (axis, side) of every domain side along which the function vanished: a zero line on
    the boundary that the contours of the result no longer show (``boundary_zero_lines``
    puts the real ones back)."""
    c = np.array(pieces, dtype=float)
    if noise > 0:
        flat = np.abs(c).reshape(c.shape[:2] + (-1,)).max(axis=-1) <= noise
        c[flat] = 0.0
    scale = float(np.abs(c).max()) if c.size else 0.0
    if scale > 0:
        tol_abs = max(1e-12 * scale, noise)
        for _ in range(2):
            changed = 0
            for axis in (0, 1):
                for side in (0, 1):
                    c, done = _deflate_side(c, axis, side, tol_abs)
                    changed += done
                    if done and sides is not None and (axis, side) not in sides:
                        sides.append((axis, side))
            if not changed:
                break
    return Spline.from_bezier_pieces(c[..., None], breaks)


def boundary_zero_lines(spline, sides, samples=65):
    """(u, v) polylines of the domain sides along which a zero-set function vanished
    (see ``zero_set_function``), except collapsed edges (poles: the normal is undefined
    there, the zero is not real) and the second copy of a closed seam."""
    ctrl = spline.cartesian_coefs()
    size = model_size(spline)
    (u0, u1), (v0, v1) = spline.domain
    out = []
    kept = set()
    for axis, side in sorted(sides):
        row = np.take(ctrl, 0 if side == 0 else -1, axis=axis)
        if np.ptp(row, axis=0).max() <= 1e-9 * size:
            continue  # collapsed edge
        other = np.take(ctrl, -1 if side == 0 else 0, axis=axis)
        if (axis, 1 - side) in kept and np.abs(row - other).max() <= 1e-9 * size:
            continue  # the seam of a closed direction, already there
        t = np.linspace(*(spline.domain[1 - axis]), samples)
        fixed = np.full(samples, (u0, u1)[side] if axis == 0 else (v0, v1)[side])
        out.append(np.stack([fixed, t] if axis == 0 else [t, fixed], axis=-1))
        kept.add((axis, side))
    return out


def level_function(scalar, level=0.0, noise_rel=0.0, sides=None):
    """Zero-set function of ``scalar - level`` (rational: numerator - level·denominator,
    positive weights), see ``zero_set_function``. ``noise_rel`` is relative to the largest
    coefficient magnitude of the terms."""
    pieces, breaks = scalar.bezier_pieces()
    if scalar.rational:
        c = pieces[..., 0] - level * pieces[..., 1]
        scale = max(float(np.abs(pieces[..., 0]).max()),
                    abs(level) * float(np.abs(pieces[..., 1]).max()))
    else:
        c = pieces[..., 0] - level
        scale = max(float(np.abs(pieces[..., 0]).max()), abs(level))
    return zero_set_function(c, breaks, noise_rel * scale, sides)


def slope_band_function(forms, up, angle, sides=None):
    """Zero-set function of the steepness S = angle (eq. 6.5 squared):
    (N·up)² - cos²(angle) ‖N‖² over the fundamental forms ``forms``; ``up`` (3,)."""
    N = forms.N
    m = Spline(N.knots, (N.coefs @ np.asarray(up, dtype=float))[..., None])
    c2 = float(np.cos(np.radians(angle)) ** 2)
    f = m * m - c2 * forms.nn
    pieces, breaks = piece_array(f)
    return zero_set_function(pieces, breaks, 1e-12 * float(np.abs(pieces).max() or 1.0),
                             sides)


def contour_tolerance(spline, rel=CONTOUR_TOL):
    (u0, u1), (v0, v1) = spline.domain
    return rel * max(u1 - u0, v1 - v0)


def zero_contours(fn, tol):
    """``core.solve.contours`` of a zero-set function at 0."""
    return contours(fn, 0.0, tol)


def zero_regions(fn, tol):
    """``core.solve.sign_regions`` of a zero-set function at 0, (u, v) polygons only:
    surface areas are integrated over the region meshes (``operators/region_meshes.py``), whose
    triangles never cross a knot line."""
    return sign_regions(fn, 0.0, tol)


def model_size(spline):
    pts = spline.cartesian_coefs().reshape(-1, spline.dim)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0
