"""Silhouette curves (thesis 6.3, Ch. 2 intro): the zero set of ⟨n̂, d⟩ on the surface.

Orthographic view along d: the silhouette is where the unnormalised normal
n̂ = S_u × S_v = N / w³ (w > 0) is orthogonal to d, i.e. the zero set of the polynomial
scalar spline N·d, which is linear in N's coefficients (eq. 6.6 with z replaced by d).
Perspective view from the eye point e: the silhouette is where n̂ ⟂ (S - e), the zero set
of N·(P - w e) = N·P - w (N·e) (a polynomial spline; P, w the homogeneous numerator and
weight). Both are contoured exactly (``core.solve.contours``) and lifted onto the surface as
"<source> silhouette" curve objects (world space).

Direction: the active 3D view's (its view rotation; perspective views use their eye
point), or a chosen world axis; in background mode, or with no 3D view, VIEW falls back
to the Z axis with a warning.
"""
import bpy
import numpy as np

from ..core.analysis import fundamental_forms
from ..core.spline import Spline
from . import analysis_mesh as am
from . import limits, selection, settings
from .bezier_output import BezierOutput, write_results_as_bezier
from .stepped import Plan, SteppedOperator, drain

KIND = "silhouette"


def silhouette_function(forms, direction=None, eye=None, sides=None):
    """Zero-set function of the silhouette: N·d (orthographic) or N·(P - w e)
    (perspective), deflated at collapsed edges (``analysis_mesh.zero_set_function``;
    ``sides`` receives the domain sides it vanished along)."""
    N = forms.N
    if eye is None:
        d = np.asarray(direction, dtype=float)
        f = Spline(N.knots, (N.coefs @ d)[..., None])
        scale = float(np.abs(N.coefs).max()) * float(np.abs(d).max())
    else:
        e = np.asarray(eye, dtype=float)
        Ne = Spline(N.knots, (N.coefs @ e)[..., None])
        NP = N.dot(forms.P)
        f = NP - (forms.w * Ne if forms.rational else Ne)
        scale = float(np.abs(NP.coefs).max())
    pieces, breaks = am.piece_array(f)
    return am.zero_set_function(pieces, breaks, 1e-12 * (scale or 1.0), sides)


def view_direction(context, choice):
    """(direction (3,) or None, eye (3,) or None, warning or None) for VIEW, X, Y, Z."""
    if choice in am.UP_AXES:
        return np.asarray(am.UP_AXES[choice]), None, None
    rv3d = getattr(context, "region_data", None)
    if not hasattr(rv3d, "view_rotation"):
        rv3d = None
    if rv3d is None and not bpy.app.background:  # e.g. run from the Object menu
        screen = getattr(context, "screen", None)
        for area in (screen.areas if screen is not None else ()):
            if area.type == 'VIEW_3D':
                rv3d = area.spaces.active.region_3d
                break
        else:
            rv3d = None
    if rv3d is None:
        return np.array([0.0, 0.0, 1.0]), None, "no 3D view (background mode): silhouette along Z"
    from mathutils import Vector

    d = rv3d.view_rotation @ Vector((0.0, 0.0, -1.0))
    if rv3d.is_perspective:
        eye = rv3d.view_matrix.inverted().translation
        return np.array(d), np.array(eye), None
    return np.array(d), None, None


def silhouette_steps(source_name, splines, direction=None, eye=None, progress=None):
    """Generator over a source's splines (one step each) computing its silhouette curves
    (world space), writing nothing; returns ``write(scene)`` -> the curve object (None
    when the surface has no silhouette from there)."""
    lines, closed = [], []
    for i, spline in enumerate(splines):
        sides = []
        fn = silhouette_function(fundamental_forms(spline), direction, eye, sides)
        cont = am.zero_contours(fn, am.contour_tolerance(spline))
        more, flags = am.lifted_polylines(spline, cont,
                                          extra=am.boundary_zero_lines(spline, sides))
        lines += more
        closed += flags
        if progress is not None:
            progress.step(f"{source_name} spline {i}")
        yield

    def write(scene):
        ob = am.curve_result(scene, f"{source_name} silhouette", lines, closed, source_name,
                             KIND)
        if ob is not None:
            if eye is None:
                ob["freeform_direction"] = [float(x) for x in direction]
            else:
                ob["freeform_eye"] = [float(x) for x in eye]
        return ob
    return write


def silhouette(scene, source_name, splines, direction=None, eye=None, progress=None):
    """Silhouette curves of a source's splines (world space), computed then written;
    returns the curve object (None when the surface has no silhouette from there)."""
    return drain(silhouette_steps(source_name, splines, direction, eye, progress))(scene)


class NothingSelected(ValueError):
    """No NURBS surface among the selected objects."""


class FREEFORM_OT_silhouette(SteppedOperator, BezierOutput, bpy.types.Operator):
    """Silhouette curves of the selected NURBS surfaces for the view direction or an
    axis: the exact zero set of the normal's component along it (thesis 6.3)"""
    bl_idname = "freeform.silhouette"
    bl_label = "Silhouette Curves"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_OUTLINE'

    direction: bpy.props.EnumProperty(
        name="View", default='VIEW',
        items=[('VIEW', "View", "The active 3D view's direction (Z in background)")]
        + settings.AXIS_ITEMS)

    @classmethod
    def poll(cls, context):
        return selection.poll_surfaces(cls, context, "draw its silhouette")

    def defaults(self, context):
        scene_settings = settings.scene_settings(context)  # (the module name stays usable)
        if scene_settings is not None and not self.properties.is_property_set("direction"):
            self.direction = scene_settings.silhouette_axis

    def plan(self, context):
        pairs, warnings = selection.read_surfaces(selection.selected_or_active(context))
        if not pairs:
            raise NothingSelected("no NURBS surface selected"
                                  + (f"; {warnings[0]}" if warnings else ""))
        direction, eye, note = view_direction(context, self.direction)
        if note:
            warnings.append(note)

        def work(progress):
            # every object computed before any is written: a refusal or Esc on the
            # second object leaves no silhouette of the first
            writes = []
            for obj, splines in pairs:
                splines = selection.skip_degenerate(obj.name, splines, warnings,
                                                    "normal, no silhouette")
                if splines:
                    writes.append((yield from silhouette_steps(obj.name, splines, direction,
                                                               eye, progress)))
            return lambda context: self._finish(context, writes, warnings)
        return Plan("silhouette", sum(len(s) for _, s in pairs), work)

    refusals = (NothingSelected,)
    budget_label = "silhouette"

    def _finish(self, context, writes, warnings):
        made = [ob for ob in (write(context.scene) for write in writes) if ob is not None]
        for warning in warnings:
            self.report({'WARNING'}, warning)
        count = sum(len(ob.data.splines) for ob in made)
        self.report({'INFO'}, f"Silhouette: {count} curve(s) on {len(made)} object(s)")
        bezier = write_results_as_bezier(self, made)
        if bezier:
            self.report({'INFO'}, bezier)
        return {'FINISHED'}


classes = (FREEFORM_OT_silhouette,)
