"""What the user selected: the selected (or active) objects, read as world-space NURBS
surfaces with a warning per skipped object, and number lists typed into a text field."""
import numpy as np

from ..core.analysis import fundamental_forms
from ..core.analysis.sampling import AnalysisError
from . import convert, results


def selected_or_active(context):
    """The selected objects, or the active object alone when nothing is selected."""
    objects = list(context.selected_objects)
    if not objects and context.active_object is not None:
        objects = [context.active_object]
    return objects



def poll_surfaces(cls, context, what):
    """Operator poll: a NURBS surface is selected (or active); otherwise the poll message
    says what to select (``poll_message_set``)."""
    objects = selected_or_active(context)
    if any(o.type == 'SURFACE' for o in objects):
        return True
    picked = ", ".join(f"{o.name} ({o.type.lower()})" for o in objects[:3])
    cls.poll_message_set(f"Select a NURBS surface to {what}"
                         + (f" (selected: {picked})" if picked else " (nothing selected)"))
    return False


def read_surfaces(objects):
    """``(list of (obj, [bivariate world-space Spline]), warnings)``: non-surface objects
    and invalid or single-row splines are skipped with a warning naming them (invalid
    splines with Blender's own message)."""
    surfaces, warnings = [], []
    seen = set()
    for obj in objects:
        if obj is None or obj.name in seen:
            continue
        seen.add(obj.name)
        if obj.type != 'SURFACE':
            what = "a Freeform result" if obj.get(results.SOURCE_KEY) is not None else obj.type
            warnings.append(f"object {obj.name!r}: not a NURBS surface ({what}), skipped")
            continue
        surfaces.append(obj)
    found, more = convert.collect_splines(surfaces, world=True)
    warnings += more
    pairs = []
    for obj, splines in found:
        good = [s for s in splines if s.nvar == 2]
        if len(good) < len(splines):
            warnings.append(f"object {obj.name!r}: {len(splines) - len(good)} single-row "
                            "spline(s) skipped (a surface needs two directions)")
        if good:
            pairs.append((obj, good))
    return pairs, warnings


def degenerate_reason(spline):
    """Why a spline has no normal or tangent anywhere (``SurfaceForms.degenerate`` for a
    surface; all control points equal for a curve), or None. Offsets, tool regions and
    silhouettes skip such a spline with a warning."""
    if spline.nvar == 2 and spline.dim == 3:
        return fundamental_forms(spline).degenerate
    points = spline.cartesian_coefs().reshape(-1, spline.dim)
    if not np.any(np.ptp(points, axis=0) > 0):
        return "all control points coincide"
    return None


def skip_degenerate(obj_name, splines, warnings, what):
    """The splines of ``obj_name`` that are not degenerate; one warning per skipped one
    ("<object>, spline <i>: <reason>; skipped (no <what>)")."""
    kept = []
    for index, spline in enumerate(splines):
        reason = degenerate_reason(spline)
        if reason:
            warnings.append(f"{obj_name}, spline {index}: {reason}; skipped (no {what})")
        else:
            kept.append(spline)
    return kept


def parse_numbers(text, what):
    """'2 1, 0.5' -> [2.0, 1.0, 0.5]."""
    out = []
    for token in str(text).replace(",", " ").split():
        try:
            out.append(float(token))
        except ValueError:
            raise AnalysisError(f"{what}: {token!r} is not a number") from None
        if not np.isfinite(out[-1]):
            raise AnalysisError(f"{what}: {token!r} is not a finite number")
    return out
