"""What the user selected: the selected (or active) objects, read as world-space NURBS
surfaces with a warning per skipped object, and number lists typed into a text field."""
from ..core.analysis.sampling import AnalysisError
from . import convert, results


def selected_or_active(context):
    """The selected objects, or the active object alone when nothing is selected."""
    objects = list(context.selected_objects)
    if not objects and context.active_object is not None:
        objects = [context.active_object]
    return objects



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


def parse_numbers(text, what):
    """'2 1, 0.5' -> [2.0, 1.0, 0.5]."""
    out = []
    for token in str(text).replace(",", " ").split():
        try:
            out.append(float(token))
        except ValueError:
            raise AnalysisError(f"{what}: {token!r} is not a number") from None
    return out
