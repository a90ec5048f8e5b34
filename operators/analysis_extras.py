"""Result writing for a property's extras, as the property registry asks for them
(``PropertySpec.extras``): the trichotomy's parabolic lines and convex / concave / saddle /
flat region meshes cut along them (thesis 4.2.1, eq. 4.10), and the steepness's slope
bands (eq. 6.5). Shared by ``freeform.analyze`` and the Live refresh."""
import numpy as np

from ..core import colormap
from ..core.analysis import PROPERTIES, TRICHOTOMY_CLASSES, developable, region_class
from . import analysis_mesh as am

REGION_CLASSES = tuple(TRICHOTOMY_CLASSES[c] for c in range(4))  # by class


def _class_color(cls):
    return colormap.map_values(np.array([cls]), kind="categorical").rgba[0]


def trichotomy_data(analysis):
    """The parabolic lines and the convex/concave/saddle/flat region meshes of a
    TRICHOTOMY analysis, computed, nothing written: (mesh data per class (``region_mesh_
    data``), lines, closed flags)."""
    parts = {name: [] for name in REGION_CLASSES}
    lines, closed = [], []
    for i, sample in enumerate(analysis.samples):
        if sample.prop.degenerate:  # no normal, no classes (warned by the analysis)
            continue
        spline, forms = sample.spline, sample.prop.forms
        verdict = developable(forms)
        pieces, breaks = am.piece_array(forms.Lh)
        top = float(np.abs(pieces).max()) if pieces.size else 0.0
        if verdict.developable or top == 0.0:
            noise = np.inf  # |L̂| vanishes identically (4.2.1): the whole piece is flat
        else:
            noise = 1e-10 * top / verdict.residual  # 1e-10 of the scale² of the verdict
        sides = []
        fn = am.zero_set_function(pieces, breaks, noise, sides)
        regs = am.zero_regions(fn, am.contour_tolerance(spline))
        edges = am.boundary_zero_lines(spline, sides) if np.isfinite(noise) else []
        more_lines, more_closed = am.lifted_polylines(spline, regs.contours, extra=edges)
        lines += more_lines
        closed += more_closed
        by_class = {name: [] for name in REGION_CLASSES}
        for reg in regs:
            name = REGION_CLASSES[region_class(forms, reg.sign, reg.point)]
            by_class[name].append(reg)
        for name, regs_ in by_class.items():
            if regs_:
                parts[name].append((i, spline, forms, am.region_cross_section(regs_),
                                    sample.us, sample.vs))
    meshes = {name: am.region_mesh_data(parts[name]) for name in REGION_CLASSES}
    return meshes, lines, closed


def trichotomy_regions(scene, source_name, analysis, data=None):
    """Write the parabolic lines and region meshes (``trichotomy_data``, or its ``data``
    computed beforehand). Returns {class: {"area": surface area, "share": fraction}} and
    the created objects."""
    meshes, lines, closed = data if data is not None else trichotomy_data(analysis)
    made, areas = [], {}
    for cls, name in enumerate(REGION_CLASSES):
        ob, areas[name] = am.region_mesh(scene, f"{source_name} {name}", None,
                                         _class_color(cls), source_name, name,
                                         data=meshes[name])
        if ob is not None:
            made.append(ob)
    total = sum(areas.values())
    for ob in made:
        ob["freeform_area_share"] = ob["freeform_area"] / total if total > 0 else 0.0
    curve = am.curve_result(scene, f"{source_name} parabolic", lines, closed, source_name,
                            "parabolic")
    if curve is not None:
        made.append(curve)
    summary = {name: {"area": areas[name], "share": areas[name] / total if total > 0 else 0.0}
               for name in REGION_CLASSES}
    return summary, made


def slope_band_data(analysis, angles):
    """The steepness contours at ``angles`` (degrees), computed, nothing written:
    (lines, closed flags, counts per angle)."""
    up = am.UP_AXES[analysis.options.up_axis]
    lines, closed, counts = [], [], {}
    for angle in angles:
        n = 0
        for sample in (s for s in analysis.samples if not s.prop.degenerate):
            # the up axis in the frame the forms were built in (Live moves rigidly)
            sides = []
            fn = am.slope_band_function(sample.prop.forms,
                                     sample.prop.options.get("up", up), angle, sides)
            cont = am.zero_contours(fn, am.contour_tolerance(sample.spline))
            more, flags = am.lifted_polylines(
                sample.spline, cont, extra=am.boundary_zero_lines(sample.spline, sides))
            lines += more
            closed += flags
            n += len(more)
        counts[f"{angle:g}"] = n
    return lines, closed, counts


def slope_bands(scene, source_name, analysis, angles, data=None):
    """Contours of the steepness at the given angles (degrees) as one curve object
    (``slope_band_data``, or its ``data`` computed beforehand)."""
    lines, closed, counts = data if data is not None else slope_band_data(analysis, angles)
    ob = am.curve_result(scene, f"{source_name} slope bands", lines, closed, source_name,
                         "slope bands")
    if ob is not None:
        ob["freeform_angles"] = [float(a) for a in angles]
    return counts, ob


def extras_data(analysis):
    """Everything ``write_extras`` writes, computed first (so that a refusal or Esc while
    computing leaves the scene as it was): {"regions": ..., "slope_bands": ...}."""
    options = analysis.options
    outputs = options.spec.outputs
    data = {}
    if "trichotomy_regions" in outputs and options.regions:
        data["regions"] = trichotomy_data(analysis)
    if "slope_bands" in outputs and options.slope_angles:
        data["slope_bands"] = slope_band_data(analysis, options.slope_angles)
    return data


def write_extras(scene, source_name, analysis, data=None):
    """The property's extras (see the module docstring) for one analysed source; removes
    extras of an earlier analysis that this one does not make. ``data``: ``extras_data``
    computed beforehand (default: computed here). Returns (summary dict, created
    objects)."""
    options = analysis.options
    outputs = options.spec.outputs
    data = extras_data(analysis) if data is None else data
    extras, made = {}, []
    if "trichotomy_regions" in outputs and options.regions:
        summary, objs = trichotomy_regions(scene, source_name, analysis, data["regions"])
        extras["regions"] = summary
        made += objs
    else:
        for name in REGION_CLASSES + ("parabolic",):
            am.remove_results(scene, source_name, name)
    if "slope_bands" in outputs and options.slope_angles:
        counts, curve = slope_bands(scene, source_name, analysis, options.slope_angles,
                                    data["slope_bands"])
        extras["slope_bands"] = counts
        if curve is not None:
            made.append(curve)
    else:
        am.remove_results(scene, source_name, "slope bands")
    return extras, made


def set_extras_properties(ob, extras):
    if "regions" in extras:
        ob["freeform_region_areas"] = {k: v["area"] for k, v in extras["regions"].items()}
    elif "freeform_region_areas" in ob:
        del ob["freeform_region_areas"]
