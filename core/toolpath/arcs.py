"""Polylines as G1 lines and G2/G3 arcs within a proven tolerance (thesis 5.2: "curves
become lines or arcs within a chord tolerance").

The input is a flattened pass (``flatten``: vertices on the exact curve, every point of
the polyline within the chord tolerance of it). Runs of consecutive vertices become one
block, greedily longest first (galloping then bisection on the run's end), as long as the
block is within ``tol`` of the run *both ways* (Hausdorff), proven in closed form:

- **Line** (one G1 for several segments): the distance from a point to a segment is
  convex, so the polyline's largest distance to the chord is at a vertex; and every
  chord point has a polyline point in its normal plane (the polyline runs from one end
  of the chord to the other), no farther than the polyline's largest distance to the
  chord's line, again at a vertex.
- **Arc** (G17: a circle in XY through the run's ends, its Z linear in the swept angle,
  a helix when Z changes): the radial correspondence (a polyline point q ↔ the arc point
  at q's angle about the centre c) covers both, when the vertices' angles advance
  monotonically (every segment sweeps a part of the arc, and consecutive parts join),
  so the largest correspondence distance bounds the distance both ways. On a segment
  [p_a, p_b] it is at most sqrt(ρ² + ζ²):

  * ρ = max |‖q − c‖ − R| over the segment = max(|‖p_a − c‖ − R|, |‖p_b − c‖ − R|,
    |d_min − R|) (‖q − c‖ is convex along the segment: largest at an end, smallest at
    the foot of the perpendicular from c, clamped);
  * ζ bounds the Z difference: the segment's z is linear in its parameter t, the helix's
    z is linear in the angle, and the angle deviates from linear in t by at most Θ
    (θ(s) = atan(s / h) along the segment's line at distance h from c: its deviation
    from the chord of θ is largest where θ'(s) equals the mean slope, s² = h L / Δθ − h²);
    ζ = max(|e_a|, |e_b|) + |dz/dθ| Θ with e the vertices' z offsets from the helix.

An arc sweeps at most a half turn (its centre well conditioned by its ends; a nearly
full turn would start almost where it ends) and at least ``MIN_SWEEP``. The G-code dialects all take G2/G3 in the
G17 plane with the centre as I J relative to the start (see ``program``).
"""
import numpy as np

MAX_SWEEP = np.pi          # radians per arc (a half turn)
MAX_STEP = 0.5 * np.pi     # radians per polyline segment about the centre
MIN_SWEEP = 0.01           # radians: flatter arcs stay lines (a nearly straight arc's
                           # printed centre would leave its sense to the rounding)
MIN_RUN = 2                # segments an arc must replace (one segment stays a line)


class Blocks:
    """A polyline as blocks: ``kind`` (m,) 'line' / 'arc', ``end`` (m, 3) the end of each
    block (the start is the previous end, the first the polyline's first vertex),
    ``centre`` (m, 2) the XY centre of an arc (NaN for lines), ``ccw`` (m,) True for
    counter-clockwise (G3) seen from +Z, ``bound`` (m,) the proven largest distance
    between each block and the run of the polyline it replaces, both ways, and
    ``runs`` (m + 1,) the vertex index where each block starts (and the last's end)."""

    def __init__(self, start, kind, end, centre, ccw, bound, runs):
        self.start = np.asarray(start, float)
        self.kind = np.asarray(kind)
        self.end = np.asarray(end, float).reshape(-1, 3)
        self.centre = np.asarray(centre, float).reshape(-1, 2)
        self.ccw = np.asarray(ccw, bool)
        self.bound = np.asarray(bound, float)
        self.runs = np.asarray(runs, int)

    def __len__(self):
        return len(self.kind)

    @property
    def arcs(self):
        return int(np.sum(self.kind == "arc"))

    @property
    def lines(self):
        return int(np.sum(self.kind == "line"))


def line_bound(points):
    """Proven Hausdorff distance between the polyline ``points`` (n, 3) and the segment
    from its first to its last vertex (see the module docstring)."""
    a, b = points[0], points[-1]
    ab = b - a
    L2 = float(ab @ ab)
    rel = points[1:-1] - a
    if L2 == 0.0:
        return float(np.linalg.norm(rel, axis=1).max(initial=0.0))
    t = np.clip(rel @ ab / L2, 0.0, 1.0)
    return float(np.linalg.norm(rel - t[:, None] * ab, axis=1).max(initial=0.0))


def _circle_through(a, m, b):
    """Centre (2,) and radius of the circle through three XY points, or None when they
    are (nearly) collinear."""
    ab, am = b - a, m - a
    cross = ab[0] * am[1] - ab[1] * am[0]
    scale = float(ab @ ab + am @ am)
    if abs(cross) <= 1e-12 * scale:
        return None
    ab2, am2 = ab @ ab, am @ am
    # c - a solves 2 [ab; am] (c - a) = [|ab|², |am|²]
    cx = (am[1] * ab2 - ab[1] * am2) / (2.0 * cross)
    cy = (ab[0] * am2 - am[0] * ab2) / (2.0 * cross)
    c = a + np.array([cx, cy])
    return c, float(np.hypot(cx, cy))


def _angle_deviation(pa, pb, c):
    """Per segment (k, 2)→(k,): the largest deviation of the angle about ``c`` from its
    linear interpolation in the segment parameter (closed form, module docstring)."""
    d = pb - pa
    L = np.linalg.norm(d, axis=1)
    safe = np.where(L > 0, L, 1.0)
    u = d / safe[:, None]
    ca = pa - c
    sa = (ca * u).sum(1)                       # along-line coordinate of p_a from the foot
    h = np.abs(ca[:, 0] * u[:, 1] - ca[:, 1] * u[:, 0])  # distance of the line from c
    sb = sa + L
    h = np.maximum(h, 1e-300)
    ta, tb = np.arctan2(sa, h), np.arctan2(sb, h)
    dtheta = tb - ta
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = np.where(dtheta > 0, h * L / dtheta - h * h, 0.0)
    s = np.sqrt(np.maximum(s2, 0.0))
    worst = np.zeros_like(L)
    for cand in (s, -s):
        inside = (cand >= sa) & (cand <= sb) & (L > 0)
        f = np.arctan2(cand, h) - ta - (cand - sa) / safe * dtheta
        worst = np.maximum(worst, np.where(inside, np.abs(f), 0.0))
    return worst


def _arc_box(c, R, theta0, sigma, sweep):
    """XY bounding box (lo (2,), hi (2,)) of the arc from angle ``theta0`` sweeping
    ``sweep`` in the sense ``sigma``: its ends and the axis extremes it passes."""
    angles = [theta0, theta0 + sigma * sweep]
    for k in range(4):
        a = 0.5 * np.pi * k
        if (sigma * (a - theta0)) % (2.0 * np.pi) <= sweep:
            angles.append(a)
    pts = c + R * np.column_stack([np.cos(angles), np.sin(angles)])
    return pts.min(axis=0), pts.max(axis=0)


def arc_fit(points, box=None):
    """The arc (G17 helix) through the first and last of ``points`` (n ≥ 3, 3) and its
    middle vertex by length: (centre (2,), ccw, proven bound) or None when no arc of
    at most ``MAX_SWEEP`` with monotone angles fits (see the module docstring), or when
    it leaves the XY ``box`` ((lo, hi), the stock's plan) that the polyline keeps."""
    xy, z = points[:, :2], points[:, 2]
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    cum = np.r_[0.0, np.cumsum(seg)]
    if cum[-1] <= 0:
        return None
    mid = int(np.clip(np.searchsorted(cum, 0.5 * cum[-1]), 1, len(points) - 2))
    fit = _circle_through(xy[0], xy[mid], xy[-1])
    if fit is None:
        return None
    c, R = fit
    ab, am = xy[-1] - xy[0], xy[mid] - xy[0]
    sigma = 1.0 if ab[0] * am[1] - ab[1] * am[0] < 0 else -1.0  # a→m→b turns left: ccw
    rel = xy - c
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    step = sigma * np.diff(theta)
    step = (step + np.pi) % (2.0 * np.pi) - np.pi
    if np.any(step < 0.0) or np.any(step > MAX_STEP):
        return None
    phi = np.r_[0.0, np.cumsum(step)]
    sweep = phi[-1]
    if not MIN_SWEEP <= sweep <= MAX_SWEEP * (1.0 + 1e-9):  # a half turn, up to rounding
        return None
    if box is not None:
        lo, hi = _arc_box(c, R, theta[0], sigma, sweep)
        if np.any(lo < box[0]) or np.any(hi > box[1]):
            return None
    pa, pb = xy[:-1], xy[1:]
    radius = np.linalg.norm(rel, axis=1)
    d = pb - pa
    L2 = (d * d).sum(1)
    t = np.clip(np.where(L2 > 0, ((c - pa) * d).sum(1) / np.where(L2 > 0, L2, 1.0), 0.0),
                0.0, 1.0)
    dmin = np.linalg.norm(pa + t[:, None] * d - c, axis=1)
    rho = np.maximum(np.abs(dmin - R), np.maximum(np.abs(radius[:-1] - R),
                                                  np.abs(radius[1:] - R)))
    slope = (z[-1] - z[0]) / sweep
    ez = np.abs(z - (z[0] + slope * phi))
    zeta = np.maximum(ez[:-1], ez[1:])
    if slope != 0.0:
        zeta = zeta + abs(slope) * _angle_deviation(pa, pb, c)
    bound = float(np.sqrt(rho * rho + zeta * zeta).max())
    return c, sigma > 0, bound


def fit_blocks(points, tol, arcs=True, box=None):
    """The polyline ``points`` (n, 3) as lines and (with ``arcs``) G17 arcs, each within
    ``tol`` of the run it replaces both ways (proven, module docstring), and arcs inside
    the XY ``box`` (lo (2,), hi (2,)) when given (a line keeps the polyline's box): a
    :class:`Blocks`. Greedy: from each vertex the longest run that fits, an arc
    preferred over a line of the same run."""
    points = np.asarray(points, float)
    tol = float(tol)
    if not tol > 0:
        raise ValueError(f"arc tolerance must be positive, got {tol}")
    n = len(points)
    kinds, ends, centres, ccws, bounds, runs = [], [], [], [], [], [0]
    i = 0
    while i < n - 1:
        def line_ok(j):
            b = line_bound(points[i:j + 1])
            return b if b <= tol else None

        def arc_ok(j):
            fit = arc_fit(points[i:j + 1], box) if arcs else None
            return fit if fit is not None and fit[2] <= tol else None

        j_line, line_b = _longest(i + 1, n - 1, line_ok, 0.0)
        j_arc, arc = _longest(i + MIN_RUN, n - 1, arc_ok, None) if arcs else (None, None)
        if j_arc is not None and j_arc > j_line:
            kinds.append("arc")
            centres.append(arc[0])
            ccws.append(arc[1])
            bounds.append(arc[2])
            j = j_arc
        else:
            kinds.append("line")
            centres.append([np.nan, np.nan])
            ccws.append(False)
            bounds.append(line_b)
            j = j_line
        ends.append(points[j])
        runs.append(j)
        i = j
    return Blocks(points[0], kinds, np.reshape(ends, (-1, 3)), np.reshape(centres, (-1, 2)),
                  ccws, bounds, runs)


def _longest(first, last, ok, first_value):
    """The largest j in [first, last] with ``ok(j)`` (not None), by galloping from
    ``first`` then bisection (greedy: a run that fits is not assumed to make every
    shorter one fit, but each accepted run is checked). ``first_value`` is ok(first)
    when known to hold (a single segment is its own line), else None: computed."""
    if first > last:
        return None, None
    best_value = first_value if first_value is not None else ok(first)
    if best_value is None:
        return None, None
    good, step = first, 1
    bad = None
    while True:
        j = min(good + step, last)
        if j == good:
            break
        value = ok(j)
        if value is None:
            bad = j
            break
        good, best_value = j, value
        step *= 2
    if bad is not None:
        while bad - good > 1:
            j = (good + bad) // 2
            value = ok(j)
            if value is None:
                bad = j
            else:
                good, best_value = j, value
    return good, best_value
