"""The geometry being offset: working coordinates, unit normals and the input checks
that make the offset direction well defined (thesis 3.1, Definition 3.1, eq. 3.3).

Curves are offset in the plane coordinates of their plane (dim 2), along the offset
normal N_o = B_o × T; surfaces in space, along S_u × S_v / ‖S_u × S_v‖, with the limit
normal on boundary edges collapsed to a point (poles). Bad input is refused with the
place named: a curve off its plane, a vanishing tangent or a corner; a vanishing
S_u × S_v or a crease. The checks bound ‖C'‖² and ‖S_u × S_v‖² below on Bézier pieces
(convex hull, subdividing where it is not decisive).

Shapes: the working spline's coefs are ``(n_0[, n_1], D)``; normals come as grids
``(m_0[, m_1], dim)``; Bézier pieces are flattened as in ``core.offset.pieces``, scalar
ones ``(P, k_0[, k_1])`` with boxes ``(P, nvar, 2)``.
"""
import numpy as np

from .. import budget
from ..solve import BoxBatch, branch_and_bound
from ..spline import bezier as _bez
from .error import _MAX_PIECES
from .pieces import _configuration_plan, _insert_banded, _knot_difference, _pieces
from ..spline import Spline


def _scale(work):
    """Size of the geometry: the largest Cartesian coefficient (never zero)."""
    return float(np.abs(work.cartesian_coefs()).max()) + 1e-300


def _add(a, b):
    """Sum of scalar Bézier batches of any orders (eq. 2.6 / 2.7 after raising)."""
    a, b = _bez.elevate_common(a, b)
    return a + b


def _sub(a, b):
    """Difference of scalar Bézier batches of any orders."""
    a, b = _bez.elevate_common(a, b)
    return a - b


# ================================================================= curve geometry
_LEFT_TURN = np.array([-1.0, 1.0])  # (T_x, T_y) reversed, times this: the left normal


class _CurveGeometry:
    """A planar curve in plane coordinates: ``work`` (dim 2), lifted back by ``lift``.

    The offset normal is N_o = B_o × T (Definition 3.1): the left normal (−T_y, T_x) in
    plane coordinates (e_1, e_2) with e_1 × e_2 = B_o."""

    nvar = 1

    def __init__(self, curve, binormal=None):
        if curve.dim not in (2, 3):
            raise ValueError(f"planar offsets need a 2-D or 3-D curve, got dim={curve.dim}")
        if curve.rational and np.any(curve.coefs[..., -1] <= 0):
            raise ValueError("rational curve needs positive weights")
        curve = curve.clamped()   # same geometry; every node value inside the domain
        self.source = curve
        cart = curve.cartesian_coefs()
        if curve.dim == 2:
            if binormal is not None and np.asarray(binormal, float).shape != ():
                raise ValueError("binormal is a sign (+1/-1) for 2-D curves")
            self.sign = 1.0 if binormal is None else float(np.sign(binormal))
            self.origin = np.zeros(2)
            self.frame = np.diag([1.0, self.sign])  # rows e1, e2: flipping e2 flips B_o
            plane = cart
        else:
            self.origin, self.frame = _curve_plane(curve, cart, binormal)
            plane = (cart - self.origin) @ self.frame.T
        w = curve.weights
        coefs = np.concatenate([plane * w[:, None], w[:, None]], axis=1) if curve.rational \
            else plane
        # the source's knots, finite plane coordinates: valid as constructed
        self.work = Spline.trusted(curve.knots, coefs, curve.rational)
        _check_curve_tangents(self.work)

    def lift(self, work, disp):
        """Offset spline in the source's space: work's control points plus δ, lifted."""
        src = self.source
        if len(work.knots[0]) != len(src.knots[0]):
            # refined: refine the source the same way to keep its out-of-plane residue
            extra = _knot_difference(work.knots[0], src.knots[0])
            knots, coefs = _insert_banded(src.knots[0], src.orders[0], src.coefs, 0, extra)
            src = Spline.trusted([knots], coefs, src.rational)   # knot insertion: valid
        cart = src.cartesian_coefs() + disp @ self.frame
        # the (refined) source's knots and finite coefficients: valid as constructed
        if work.rational:
            w = src.weights
            return Spline.trusted(src.knots, np.concatenate([cart * w[:, None], w[:, None]],
                                                            axis=1), True)
        return Spline.trusted(src.knots, cart)

    def normals(self, work, layout, params):
        """Unit offset normals N_o at the parameters: (m, 2)."""
        t = params[0]
        hom = layout.grid(work.coefs, params)
        dhom = layout.grid(work.coefs, params, (1,))
        if work.rational:   # C' times w², the exact direction
            tangent = dhom[:, :2] * hom[:, 2:] - hom[:, :2] * dhom[:, 2:]
        else:
            tangent = dhom
        length = np.linalg.norm(tangent, axis=1)
        bad = length <= 1e-14 * _scale(work)
        if np.any(bad):
            raise ValueError(f"curve tangent vanishes at t={t[np.argmax(bad)]:.9g}")
        tangent = tangent / length[:, None]
        return tangent[:, ::-1] * _LEFT_TURN   # (-T_y, T_x): negation is exact


def _curve_plane(curve, cart, binormal):
    """Origin and frame (rows e1, e2) of a planar 3-D curve; e1 × e2 = B_o."""
    origin = cart.mean(axis=0)
    centred = cart - origin
    size = float(np.abs(centred).max()) + 1e-300
    _, sing, vt = np.linalg.svd(centred, full_matrices=True)
    sing = np.concatenate([sing, np.zeros(3 - len(sing))])
    if binormal is not None:
        normal = np.asarray(binormal, float)
        if normal.shape != (3,) or not np.linalg.norm(normal) > 0:
            raise ValueError(f"binormal must be a non-zero 3-vector, got {binormal!r}")
        normal = normal / np.linalg.norm(normal)
    elif sing[1] <= 1e-12 * size:
        if np.ptp(cart[:, 2]) <= 1e-12 * size:
            normal = np.array([0.0, 0.0, 1.0])
        else:
            raise ValueError("the curve is a straight line out of the x-y plane: its plane "
                             "is undetermined; pass binormal=")
    else:
        normal = vt[2]
        for axis in (2, 1, 0):
            if abs(normal[axis]) > 1e-12:
                normal = normal * np.sign(normal[axis])
                break
    off = centred @ normal
    worst = int(np.argmax(np.abs(off)))
    if abs(off[worst]) > 1e-9 * size:
        node = curve.greville(0)[worst]
        raise ValueError(
            f"curve is not planar: control point {worst} (node t={node:.9g}) lies "
            f"{off[worst]:.3g} off the plane through the others; planar offsets need a "
            f"planar curve")
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = np.cross(helper, normal)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    return origin, np.stack([e1, e2])


def _check_curve_tangents(work):
    """Bad input: a vanishing tangent or a corner (tangent jump) makes N_o undefined.

    ‖C'‖² (times w⁴) is bounded below on its Bézier pieces (subdividing where the hull
    is not decisive); the joints of C0 pieces are checked for tangent continuity. The
    tangent is exact: eq. 2.2 on the pieces, and for rational curves the numerator
    p' w − p w' of the quotient rule (∝ C').

    The pieces come from the knot plan the offset iterations use on the same knots
    (``_configuration_plan``: the same breaks and extraction as ``_pieces``), which the
    first iteration then finds built."""
    plan = _configuration_plan(tuple(k.tobytes() for k in work.knots), tuple(work.orders))
    flat, breaks, box = plan.pieces(work.coefs), plan.breaks, plan.box
    length = box[:, 0, 1] - box[:, 0, 0]
    num = flat[..., :2]
    dnum = np.stack([_bez.derivative(num[..., c], 0, length) for c in range(2)], axis=-1)
    mul = _bez.multiply
    if work.rational:
        w = flat[..., 2]
        dw = _bez.derivative(w, 0, length)
        tang = [_sub(mul(dnum[..., c], w), mul(num[..., c], dw)) for c in range(2)]
    else:
        tang = [dnum[..., 0], dnum[..., 1]]
    speed = mul(tang[0], tang[0]) + mul(tang[1], tang[1])
    where = _vanishing(speed, box)
    if where is not None:
        raise ValueError(f"curve tangent vanishes at t={where[0]:.9g}: the offset normal is "
                         f"undefined there (degenerate parametrisation or cusp)")
    # tangent continuity at the piece joints (directions of the end derivatives)
    t_end = np.stack([tang[0][:, -1], tang[1][:, -1]], axis=1)[:-1]
    t_start = np.stack([tang[0][:, 0], tang[1][:, 0]], axis=1)[1:]
    if len(t_end):
        a = t_end / np.linalg.norm(t_end, axis=1, keepdims=True)
        b = t_start / np.linalg.norm(t_start, axis=1, keepdims=True)
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        dot = np.sum(a * b, axis=1)
        bad = (np.abs(cross) > 1e-7) | (dot < 0)
        if np.any(bad):
            i = int(np.argmax(bad))
            angle = np.degrees(np.arctan2(cross[i], dot[i]))
            raise ValueError(
                f"curve has a corner at t={breaks[0][i + 1]:.9g} (tangent turns by "
                f"{angle:.3g} degrees): the offset would break there; split the curve at "
                f"this parameter and offset the pieces")


def _vanishing(f, box, depth=10, rel=1e-20):
    """A parameter where the non-negative scalar pieces ``f`` (P, k...) vanish, or None.

    Branch and bound (``core.solve.branch_and_bound``): the hull minimum > 0 proves
    positivity; pieces it cannot decide are halved along every axis. A corner value at or
    below ``rel`` times the largest coefficient counts as a zero."""
    scale = float(np.abs(f).max()) + 1e-300
    if f.min(axis=tuple(range(1, f.ndim))).min() > 0.0 and \
            BoxBatch([f], box).corners(0).min() > rel * scale:
        return None  # round 0 of the search below decides it: the hull proves positivity
    found = {}

    def assess(batch, fresh, round_):
        if round_ == depth:
            return None
        f = batch.arrays[0]
        corners = batch.corners(0)
        small = corners <= rel * scale
        if np.any(small):
            found["at"] = batch.corner_params(*np.unravel_index(np.argmax(small), small.shape))
            return None
        undecided = f.min(axis=tuple(range(1, f.ndim))) <= 0.0
        if not np.any(undecided):
            found["at"] = None
            return None
        if int(undecided.sum()) > _MAX_PIECES:
            found["last"] = batch.take(undecided)
            return None
        return undecided, None

    last = branch_and_bound(BoxBatch([f], box), assess)
    if "at" in found:
        return found["at"]
    # undecided after the depth limit: report the smallest value if it is tiny
    last = found.get("last", last)
    corners = last.corners(0)
    piece, corner = np.unravel_index(np.argmin(corners), corners.shape)
    if corners[piece, corner] <= 1e-12 * scale:
        return last.corner_params(piece, corner)
    return None


# =============================================================== surface geometry
class _SurfaceGeometry:
    """A surface offset along its unit normal S_u × S_v / ‖S_u × S_v‖ (eq. 3.3).

    Boundary edges collapsed to a point (poles, as on a sphere of revolution) are
    allowed: the normal there is the limit S_u × S_uv (or S_uv × S_v)."""

    nvar = 2

    def __init__(self, surface):
        if surface.dim != 3:
            raise ValueError(f"surface offsets need a 3-D surface, got dim={surface.dim}")
        if surface.rational and np.any(surface.coefs[..., -1] <= 0):
            raise ValueError("rational surface needs positive weights")
        surface = surface.clamped()   # same geometry; every node value inside the domain
        self.source = surface
        self.work = surface
        self.collapsed = _collapsed_edges(surface)
        _check_surface_normals(surface, self.collapsed)

    def lift(self, work, disp):
        cart = work.cartesian_coefs() + disp
        if work.rational:
            w = work.weights
            return Spline(work.knots, np.concatenate([cart * w[..., None], w[..., None]],
                                                     axis=-1), True)
        return Spline(work.knots, cart)

    def normals(self, work, layout, params):
        return _surface_unit_normals(work, layout, params, self.collapsed)


def _collapsed_edges(s):
    """Which boundary edges are collapsed to a point: dict (axis, end) -> bool."""
    cart = s.cartesian_coefs()
    size = float(np.abs(cart).max()) + 1e-300
    out = {}
    for axis in range(2):
        for end, index in ((0, 0), (1, -1)):
            row = np.take(cart, index, axis=axis)  # (n_other, 3)
            out[(axis, end)] = bool(np.ptp(row, axis=0).max() <= 1e-12 * size)
    return out


def _surface_normal_parts(work, layout, params):
    """Grids of the direction numerators needed for the unit normal, each (mu, mv, 3):
    M ∝ S_u × S_v, and the factors of the limit normals on collapsed edges."""
    # four grids over every node of a configuration: the time limit between them
    h = layout.grid(work.coefs, params)
    budget.tick("the offset's normals")
    hu = layout.grid(work.coefs, params, (1, 0))
    budget.tick("the offset's normals")
    hv = layout.grid(work.coefs, params, (0, 1))
    budget.tick("the offset's normals")
    huv = layout.grid(work.coefs, params, (1, 1))
    if work.rational:
        p, w = h[..., :3], h[..., 3:]
        pu, wu = hu[..., :3], hu[..., 3:]
        pv, wv = hv[..., :3], hv[..., 3:]
        puv, wuv = huv[..., :3], huv[..., 3:]
        a_u = pu * w - p * wu          # ∝ S_u
        a_v = pv * w - p * wv          # ∝ S_v
        g_uv = puv * w + pv * wu - pu * wv - p * wuv   # ∝ S_uv where S_u or S_v = 0
    else:
        a_u, a_v, g_uv = hu, hv, huv
    return a_u, a_v, g_uv


def _surface_unit_normals(work, layout, params, collapsed):
    us, vs = params
    a_u, a_v, g_uv = _surface_normal_parts(work, layout, params)
    normal = np.cross(a_u, a_v)
    (ulo, uhi), (vlo, vhi) = work.domain
    # limits on collapsed edges: S_v ≈ (u - u0) S_uv, S_u ≈ (v - v0) S_uv
    if collapsed[(0, 0)]:
        sel = us == ulo
        normal[sel] = np.cross(a_u[sel], g_uv[sel])
    if collapsed[(0, 1)]:
        sel = us == uhi
        normal[sel] = -np.cross(a_u[sel], g_uv[sel])
    if collapsed[(1, 0)]:
        sel = vs == vlo
        normal[:, sel] = np.cross(g_uv[:, sel], a_v[:, sel])
    if collapsed[(1, 1)]:
        sel = vs == vhi
        normal[:, sel] = -np.cross(g_uv[:, sel], a_v[:, sel])
    length = np.linalg.norm(normal, axis=-1)
    scale = float(length.max()) + 1e-300
    bad = length <= 1e-12 * scale
    if np.any(bad):
        i, j = np.unravel_index(np.argmax(bad), bad.shape)
        raise ValueError(f"surface normal S_u x S_v vanishes at (u, v)=({us[i]:.9g}, "
                         f"{vs[j]:.9g})")
    return normal / length[..., None]


def _surface_normal_pieces(s, collapsed):
    """Bézier patches of the normal numerator M ∝ S_u × S_v, with the factor (u − u0)
    or (v − v0) divided out on patches along collapsed edges: list of 3 (P, k, l).
    Exact: partial derivatives by eq. 2.3, products by eq. 2.14."""
    flat, breaks, box, span = _pieces(s)
    lu = box[:, 0, 1] - box[:, 0, 0]
    lv = box[:, 1, 1] - box[:, 1, 0]
    dim = 3
    p = [flat[..., c] for c in range(dim)]
    pu = [_bez.derivative(f, 0, lu) for f in p]
    pv = [_bez.derivative(f, 1, lv) for f in p]
    mul = _bez.multiply

    def cross(a, b):
        return [_sub(mul(a[1], b[2]), mul(a[2], b[1])),
                _sub(mul(a[2], b[0]), mul(a[0], b[2])),
                _sub(mul(a[0], b[1]), mul(a[1], b[0]))]

    m = cross(pu, pv)
    if s.rational:
        w = flat[..., dim]
        wu = _bez.derivative(w, 0, lu)
        wv = _bez.derivative(w, 1, lv)
        # M = w P_u×P_v + w_v P×P_u + w_u P_v×P  (∝ S_u × S_v, w > 0)
        t1 = [mul(w, c) for c in m]
        t2 = [mul(wv, c) for c in cross(p, pu)]
        t3 = [mul(wu, c) for c in cross(pv, p)]
        m = [_add(_add(a, b), c) for a, b, c in zip(t1, t2, t3)]
    nu, nv = len(breaks[0]) - 1, len(breaks[1]) - 1
    for (axis, end), flag in collapsed.items():
        if not flag:
            continue
        target = 0 if end == 0 else (nu, nv)[axis] - 1
        sel = span[:, axis] == target
        m = [_divide_edge(c, sel, axis, end) for c in m]
    return m, box, (nu, nv)


def _divide_edge(f, sel, axis, end):
    """Divide the patches ``sel`` of f by s (end 0) or 1 − s (end 1) along ``axis``
    (their coefficient row on that edge is zero), then raise back to f's degree
    (eq. 2.9)."""
    if not np.any(sel):
        return f
    k = f.shape[axis + 1]
    q = k - 1
    g = np.moveaxis(f[sel], axis + 1, -1)
    j = np.arange(q)
    if end == 0:
        g = g[..., 1:] * (q / (j + 1.0))
    else:
        g = g[..., :-1] * (q / (q - j + 0.0))
    g = _bez.elevate_to(np.moveaxis(g, -1, axis + 1), f.shape[1:])
    out = f.copy()
    out[sel] = g
    return out


def _check_surface_normals(s, collapsed):
    """Bad input: S_u × S_v = 0 somewhere (bounded below on its Bézier patches, the
    collapsed edges' factor divided out), or a crease (the normal jumps across a knot
    line, where the patches join only C0)."""
    m, box, counts = _surface_normal_pieces(s, collapsed)
    mul = _bez.multiply
    norm2 = mul(m[0], m[0]) + mul(m[1], m[1]) + mul(m[2], m[2])
    where = _vanishing(norm2, box, depth=8)
    if where is not None:
        raise ValueError(f"surface normal S_u x S_v vanishes at (u, v)=({where[0]:.9g}, "
                         f"{where[1]:.9g}): the offset direction is undefined there")
    grid = np.stack(m, axis=-1).reshape(tuple(counts) + m[0].shape[1:] + (3,))
    for axis in range(2):
        if counts[axis] < 2:
            continue
        # the patches' edge rows on both sides of every interior knot line of ``axis``
        left = np.take(np.take(grid, np.arange(counts[axis] - 1), axis=axis), -1,
                       axis=axis + 2)
        right = np.take(np.take(grid, np.arange(1, counts[axis]), axis=axis), 0,
                        axis=axis + 2)
        k = left.shape[2]
        bern = _bez.bernstein(k, np.linspace(0.0, 1.0, 2 * k + 1))   # (m, k) on the line
        a = np.einsum("mk,ijkc->ijmc", bern, left)
        b = np.einsum("mk,ijkc->ijmc", bern, right)
        a /= np.linalg.norm(a, axis=-1, keepdims=True)
        b /= np.linalg.norm(b, axis=-1, keepdims=True)
        sin = np.linalg.norm(np.cross(a, b), axis=-1)
        bad = (sin > 1e-7) | (np.sum(a * b, axis=-1) < 0)
        if np.any(bad):
            i, j, q = np.unravel_index(np.argmax(bad), bad.shape)
            idx = (i, j)
            line = box.reshape(tuple(counts) + (2, 2))[idx][axis, 1]
            lo, hi = box.reshape(tuple(counts) + (2, 2))[idx][1 - axis]
            other = lo + (hi - lo) * q / (2 * k)
            uv = (line, other) if axis == 0 else (other, line)
            name = "uv"[axis]
            angle = np.degrees(np.arcsin(min(1.0, sin[i, j, q])))
            raise ValueError(
                f"surface has a crease along {name}={line:.9g} (the normal turns by "
                f"{angle:.3g} degrees at (u, v)=({uv[0]:.9g}, {uv[1]:.9g})): the offset "
                f"would break there; split the surface along it and offset the parts")
