"""Scene helpers shared by the operator tests inside Blender."""
import numpy as np

import bpy


def select_only(ob):
    """Make ``ob`` the only selected object and the active one."""
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    ob.select_set(True)
    bpy.context.view_layer.objects.active = ob


def control_points(ob):
    """The first spline's control points (n, 4): x, y, z, weight (to check a source is
    never changed)."""
    sp = ob.data.splines[0]
    co = np.zeros(len(sp.points) * 4, dtype=np.float32)
    sp.points.foreach_get("co", co)
    return co.reshape(-1, 4)


def bezier_samples(ob, count):
    """``count`` points per segment of every Bézier spline of ``ob`` (N, 3), evaluated
    from its stored points and handles (what Blender draws)."""
    v = np.linspace(0, 1, count)
    b = np.stack([(1 - v) ** 3, 3 * v * (1 - v) ** 2, 3 * v ** 2 * (1 - v), v ** 3], 1)
    out = []
    for sp in ob.data.splines:
        assert sp.type == 'BEZIER'
        n = len(sp.bezier_points)
        co, hl, hr = (np.zeros(3 * n) for _ in range(3))
        sp.bezier_points.foreach_get("co", co)
        sp.bezier_points.foreach_get("handle_left", hl)
        sp.bezier_points.foreach_get("handle_right", hr)
        co, hl, hr = co.reshape(-1, 3), hl.reshape(-1, 3), hr.reshape(-1, 3)
        ctrl = np.stack([co[:-1], hr[:-1], hl[1:], co[1:]], axis=1)
        out.append(np.einsum("mk,nkd->nmd", b, ctrl).reshape(-1, 3))
    return np.concatenate(out)


def polyline_distance(a, b):
    """Distance of each point of ``a`` to the polyline through the dense sample ``b`` (the
    two segments at its nearest vertex): above the true distance by at most the
    polyline's chordal error."""
    idx = np.empty(len(a), dtype=int)
    for s in range(0, len(a), 500):
        idx[s:s + 500] = ((a[s:s + 500, None] - b[None]) ** 2).sum(-1).argmin(1)
    best = np.full(len(a), np.inf)
    for j in (idx - 1, idx):
        j = np.clip(j, 0, len(b) - 2)
        p, q = b[j], b[j + 1]
        t = np.clip(((a - p) * (q - p)).sum(1) / np.maximum(((q - p) ** 2).sum(1), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(a - (p + t[:, None] * (q - p)), axis=1))
    return best
