"""Critical points on the level (section 2.2.1, Fig. 4.5, 4.7): step 6 of
``core.solve.contours``.

Rounding decides on which side of a saddle the contours pass (they miss it by the blur
sqrt(noise / |f''|) ~ 1e-7). The patches that stayed unresolved down to the noise floor
mark them; Newton on the gradient of the original piece finds each, and every contour
passing within the blur is routed through it, so a figure-eight stays one connected set.
A critical point that no contour reaches is an isolated point of the level set.

Shape conventions: Bezier pieces ``(N, k0, k1)``, index 0 along u, 1 along v; (u, v)
points ``(m, 2)`` with one radius of influence each ``(m,)``.
"""
import numpy as np

from .. import budget
from ..spline.bezier import bernstein
from .enclosure import EPS

MAX_CRITICAL = 64              # more critical points on the level than this: a degenerate input


def _critical_on_level(cells, pieces, geo, zero, touch=None):
    """Critical points of f at the level, near the patches recorded during subdivision
    (unresolved with values near the rounding floor): grouped, then Newton on the gradient
    of the original Bezier piece from each group's middle; kept when |f| is at the
    rounding floor there. Returns points (m, 2) and their radius of influence: several
    times the distance over which rounding blurs the level (sqrt(zero / |lambda|), lambda
    the smaller Hessian eigenvalue), at least a few of the patches' size."""
    pts, rad = _touching_critical(pieces, geo, zero, touch)
    pid, lev, iu, iv = cells.near
    if pid.size == 0:
        return _merge_close(pts, rad)
    size = (np.int64(1) << geo.D) >> lev
    lo = geo.uv(pid, iu * size, iv * size)
    hi = geo.uv(pid, (iu + 1) * size, (iv + 1) * size)
    # keep the finest recorded patches around each point: sort by size, then group
    order = np.argsort(size, kind="stable")
    pts, rad = list(pts), list(rad)
    taken = np.zeros(pid.size, bool)
    solves = 0
    for i in order.tolist():
        if taken[i]:
            continue
        solves += 1
        if solves > MAX_CRITICAL:  # the level along a curve, not at points: give up
            return np.zeros((0, 2)), np.zeros(0)
        mid = 0.5 * (lo[i] + hi[i])
        x, value, lam = _piece_critical(pieces, int(pid[i]), mid, geo)
        diag = float(np.hypot(*(hi[i] - lo[i])))
        # every recorded patch containing or touching the point belongs to it
        inside = np.all((lo <= x + diag) & (hi >= x - diag), axis=1)
        taken |= inside
        if abs(value) > 64 * zero or not np.all(np.isfinite(x)):
            continue
        blur = np.sqrt(zero / lam) if lam > 0 else diag
        pts.append(x)
        rad.append(max(16.0 * blur, 4.0 * diag))
    if not pts:
        return np.zeros((0, 2)), np.zeros(0)
    return _merge_close(np.array(pts), np.array(rad))


def _touching_critical(pieces, geo, zero, touch, max_count=4 * MAX_CRITICAL):
    """Critical points on the level found from where cell edges touch it: Newton on the
    gradient of the piece from each candidate; kept when f is at the rounding floor there
    and the Hessian is clearly nondegenerate (a contact of the level along a curve, as at
    the edge of a flat region, has a zero eigenvalue and is no point)."""
    if touch is None or len(touch[0]) == 0 or len(touch[0]) > max_count:
        return np.zeros((0, 2)), np.zeros(0)
    pts, rad = [], []
    for pid, uv in zip(touch[0].tolist(), touch[1]):
        i, j = divmod(pid, geo.S1)
        h = max(geo.bu[i + 1] - geo.bu[i], geo.bv[j + 1] - geo.bv[j])
        x, value, lam = _piece_critical(pieces, pid, uv, geo)
        if abs(value) > 64 * zero or lam * h * h <= 1e4 * zero:
            continue
        if any(np.hypot(*(x - q)) <= 1e-12 * h for q in pts):
            continue
        pts.append(x)
        rad.append(16.0 * np.sqrt(zero / lam))
    return np.array(pts).reshape(-1, 2), np.array(rad)


def _merge_close(pts, rad, rel=1e-3):
    """Points closer than ``rel`` times their radius are one point (the larger radius)."""
    keep_p, keep_r = [], []
    for p, r in zip(pts, rad):
        if keep_p:
            d = np.hypot(*(np.array(keep_p) - p).T)
            close = np.flatnonzero(d <= rel * np.maximum(r, np.array(keep_r)))
            if close.size:
                keep_r[close[0]] = max(r, keep_r[close[0]])
                continue
        keep_p.append(p)
        keep_r.append(r)
    return np.array(keep_p).reshape(-1, 2), np.array(keep_r)


def _piece_critical(pieces, pid, uv, geo):
    """Critical point of Bezier piece ``pid`` near ``uv`` (Newton on the gradient)."""
    # up to 4 * 64 + 64 Newton solves on high-degree pieces: each looks at the time limit
    budget.tick("the critical points on a contour")
    i, j = divmod(pid, geo.S1)
    u0, u1, v0, v1 = geo.bu[i], geo.bu[i + 1], geo.bv[j], geo.bv[j + 1]
    x = np.array([(uv[0] - u0) / (u1 - u0), (uv[1] - v0) / (v1 - v0)])
    c = pieces[pid]
    k0, k1 = c.shape
    if k0 < 3 or k1 < 3:
        return np.asarray(uv, dtype=float), float(
            bernstein(k0, x[0]) @ c @ bernstein(k1, x[1])), 0.0
    cu = (k0 - 1) * np.diff(c, axis=0)
    cv = (k1 - 1) * np.diff(c, axis=1)
    cuu, cuv = (k0 - 2) * np.diff(cu, axis=0), (k1 - 1) * np.diff(cu, axis=1)
    cvv = (k1 - 2) * np.diff(cv, axis=1)

    def ev(coef):
        return bernstein(coef.shape[0], x[0]) @ coef @ bernstein(coef.shape[1], x[1])

    start = x.copy()
    for _ in range(20):
        g = np.array([ev(cu), ev(cv)])
        h = np.array([[ev(cuu), ev(cuv)], [ev(cuv), ev(cvv)]])
        try:
            step = np.linalg.solve(h, g)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        x = x - step
        if np.abs(step).max() < 1e-16:
            break
    if np.abs(x - start).max() > 0.01 or not np.all(np.isfinite(x)):
        x = start  # Newton wandered off: keep the starting point
    value = float(ev(c))
    # not a critical point unless the gradient vanishes to rounding (in local units)
    grad = max(abs(float(ev(cu))), abs(float(ev(cv))))
    if grad > 64 * (k0 + k1) * EPS * float(np.abs(c).max()):
        value = np.inf
    h = np.array([[ev(cuu), ev(cuv)], [ev(cuv), ev(cvv)]])
    # the Hessian in (u, v) units
    scale = np.array([1.0 / (u1 - u0), 1.0 / (v1 - v0)])
    lam = float(np.abs(np.linalg.eigvalsh(h * np.outer(scale, scale))).min())
    return np.array([u0 + (u1 - u0) * x[0], v0 + (v1 - v0) * x[1]]), value, lam


def _merge_points(points, sizes, geo):
    """Singular cells' points (budget-limited cells joined through their middle), merged
    when closer than a few cell sizes; returns the points and their radius (twice the
    cell diagonal). More than MAX_CRITICAL of them is a degenerate input (the level along
    a curve): none are returned then, so nothing is routed."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) == 0 or len(pts) > MAX_CRITICAL:
        return np.zeros((0, 2)), np.zeros(0)
    span = max(geo.bu[-1] - geo.bu[0], geo.bv[-1] - geo.bv[0])
    rad = 4.0 * np.asarray(sizes, dtype=float) * span
    return _merge_close(pts, rad, rel=1.0)


def _route_through(polylines, points, radius):
    """Make every polyline that passes within ``radius`` of a critical point go through
    it: each pass (run of vertices within the radius, where rounding blurs the level)
    is replaced by the point."""
    if len(points) == 0:
        return polylines
    out = []
    for p in polylines:
        closed = len(p) > 3 and np.array_equal(p[0], p[-1])
        body = p[:-1].copy() if closed else p.copy()
        n = len(body)
        for q, r in zip(points, radius):
            d = np.hypot(body[:, 0] - q[0], body[:, 1] - q[1])
            close = d <= r
            if not close.any():
                continue
            shift = 0
            if closed and close[0] and not close.all():
                shift = int(np.argmin(close))  # first vertex outside: runs do not wrap
            cl = np.roll(close, -shift)
            edges = np.flatnonzero(np.diff(np.r_[0, cl.astype(int), 0]))
            keep = np.ones(n, bool)
            for a, b in zip(edges[0::2], edges[1::2]):
                run = (np.arange(a, b) + shift) % n
                body[run] = q          # the pass goes straight through the point
                keep[run[1:]] = False  # (its other vertices are within the blur)
            body, n = body[keep], int(keep.sum())
        p = np.concatenate([body, body[:1]]) if closed else body
        keep = np.r_[True, np.any(p[1:] != p[:-1], axis=1)]
        out.append(p[keep])
    return out

