import numpy as np
import bpy
from nurbs_factory import surface_object
from tests.blender.test_paper_layout import _sphere_spec, _trough_spec

def test_dbg(freeform):
    from freeform.operators import paper_layout as m
    srcs = [surface_object("Ball", [_sphere_spec()]), surface_object("Trough", [_trough_spec(1.0)]), surface_object("Ridge", [_trough_spec(-1.0)])]
    o = m.LayoutOptions(0.02, size=100.0, fold_angle=5.0)
    lay = m.drain(m.layout_steps(m.layout_input(srcs, o)[0], o))
    for page in lay.pages:
        for k,(pts, tris, bends, hinges) in enumerate(page.sheets):
            tri = np.asarray(tris)
            es = set(map(tuple, np.sort(np.concatenate([tri[:,[0,1]],tri[:,[1,2]],tri[:,[2,0]]]),axis=1).tolist()))
            for j,h in enumerate(hinges):
                for c in np.column_stack([h[:-1],h[1:]]):
                    if tuple(np.sort(c)) not in es:
                        print("not an edge", page.number, k, j, c, np.linalg.norm(pts[c[0]]-pts[c[1]]), len(pts), list(h))
            for c, s in bends:
                    if tuple(np.sort(c)) not in es:
                        print("bend not an edge", c)
