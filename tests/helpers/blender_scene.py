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
