"""Demo steps for paper craft (thesis 5.3, Fig. 5.11): the unit sphere and the teapot as
ruled strips within a proven tolerance, rendered in 3-D (coloured by twist) and as sheets,
and written as ``sphere_layout.pdf`` / ``teapot_layout.pdf`` with one SVG per sheet beside
the renders (by the sheets view's ``after`` hook, so ``--no-render`` skips the files)."""
import numpy as np

import bpy
from mathutils import Vector

from ..core.layout import sphere, write_pdf, write_svg
from . import convert
from .paper_layout import LayoutOptions, compute_layout, write_layout

SPHERE_TOLERANCE = 0.01  # Fig. 5.11 and the peer's figure: 1 % of the radius
TEAPOT_TOLERANCE_OF_DIAGONAL = 0.01
TOP = Vector((0.0, -0.08, 1.0)).normalized()


def _layout_step(run, name, objects, options, label):
    layout, names, warnings = compute_layout(objects, options)
    pages = write_layout(run.context, layout, names, label)
    strips = [ob for ob in bpy.data.objects if ob.get("freeform_source") == label
              and str(ob.get("freeform_kind", "")).startswith("paper_strip")]
    run.summary[f"{name}_layout"] = {
        "strips": layout.strip_count, "pieces": len(layout.pieces), "pages": len(layout.pages),
        "bound": layout.bound, "tolerance": options.tolerance, "twist": layout.twist,
        "chord_bound": layout.chord_bound, "edge_error": layout.edge_error,
        "scale_mm_per_unit": layout.scale, "warnings": warnings}

    def write_files(path):
        pdf = write_pdf(layout.pages, path.with_name(f"{name}_layout.pdf"))
        return [pdf, *write_svg(layout.pages, path.parent, f"{name}_layout")]

    title = (f"{layout.strip_count} strips, bound {layout.bound:.3g} <= {options.tolerance:.3g},"
             f" worst twist {layout.twist:.3g}")
    run.add_view(f"{name}_strips", strips, title=title)
    labels = [ob for ob in bpy.data.objects if ob.get("freeform_source") == label
              and "_label_" in str(ob.get("freeform_kind", ""))]
    run.add_view(f"{name}_sheets", pages + labels, direction=TOP, after=write_files,
                 title=f"{len(layout.pages)} sheet(s), scale {layout.scale:.3g} mm per unit")


def sphere_layout(run):
    """The unit sphere (9×5 rational quadratic) at 1 % of its radius, bands along v."""
    collection = bpy.data.collections["Samples"]
    obj = convert.surface_object_from_spline("Sphere", [sphere()], collection=collection)
    obj.location = (-7.0, 6.0, 1.0)
    run.context.view_layer.update()
    options = LayoutOptions(SPHERE_TOLERANCE, direction='V', size=100.0)
    _layout_step(run, "sphere", [obj], options, "Sphere Layout")


def teapot_layout(run):
    """The teapot at 1 % of its bounding-box diagonal, the ruling direction per patch."""
    teapot, splines = run.sources["Teapot"]
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in splines])
    tolerance = TEAPOT_TOLERANCE_OF_DIAGONAL * float(np.linalg.norm(np.ptp(pts, axis=0)))
    options = LayoutOptions(tolerance, direction='AUTO', size=150.0)
    _layout_step(run, "teapot", [teapot], options, "Teapot Layout")


DEMO_STEPS = [sphere_layout, teapot_layout]
