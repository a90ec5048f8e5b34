"""Ball-end tool regions (thesis 4.3, Fig. 4.14): which share of a surface each tool of a
set of ball-end radii must mill.

The curvature bound ξ = κ1² + κ2² (eq. 4.14) satisfies max(|κ1|, |κ2|)² <= ξ, so where
ξ <= 1/r² no principal curvature exceeds 1/r and a ball of radius r fits the surface
(conservatively: ξ overestimates max κ² by at most a factor 2). With the radii sorted
from the largest r_1 down, tool k mills the band 1/r_{k-1}² < ξ <= 1/r_k², and what is left
(ξ > 1/r_n²) needs a tool smaller than the smallest radius.

ξ is contoured exactly at every level 1/r_k² (its rational numerator minus the level times
its denominator, ``core.solve.sign_regions``, with the surface areas of the regions);
the bands are the differences of the nested regions, and their surface areas are
integrated over the band meshes (``analysis_mesh.surface_area``), so they add up to the
whole surface. Results per source: one mesh per
band, "<source> tool r=<radius>" and "<source> tool smaller" (cut along the contours,
coloured from blue (largest tool) to yellow), the contours as curves ("<source> tool
contours"), and on every band mesh the custom properties ``freeform_tool_radius``,
``freeform_area``, ``freeform_area_share`` plus the whole picture:
``freeform_tool_radii``, ``freeform_tool_shares`` (same order), ``freeform_remainder_share``,
``freeform_total_area``. The operator's info message lists the shares.
"""
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import colormap
from ..core.analysis import build_property, fundamental_forms
from . import analysis_mesh as am
from . import limits, selection, settings
from .bezier_output import BezierOutput, write_results_as_bezier
from .stepped import Plan, SteppedOperator, drain

KIND_PREFIX = "tool region"


@dataclass
class ToolRegions:
    source: str
    radii: list                      # largest first
    areas: list                      # band area per radius
    remainder: float
    total: float
    objects: list = field(default_factory=list)

    @property
    def shares(self):
        return [a / self.total if self.total > 0 else 0.0 for a in self.areas]

    @property
    def remainder_share(self):
        return self.remainder / self.total if self.total > 0 else 0.0

    def message(self):
        fmt = colormap.format_value
        parts = [f"r={fmt(r)}: {100 * s:.1f}%" for r, s in zip(self.radii, self.shares)]
        parts.append(f"smaller than {fmt(self.radii[-1])}: {100 * self.remainder_share:.1f}%")
        return f"{self.source}: " + ", ".join(parts) + f" of {fmt(self.total)} m²"

    def summary(self):
        return {"radii": list(self.radii), "areas": list(self.areas),
                "shares": self.shares, "remainder_area": self.remainder,
                "remainder_share": self.remainder_share, "total_area": self.total}


def _domain_section(spline):
    from ..core import planar

    (u0, u1), (v0, v1) = spline.domain
    return planar.rectangle(u0, v0, u1, v1)


def tool_region_steps(source_name, splines, radii, resolution_mode="SPAN", resolution=12,
                      progress=None):
    """Generator over a source's splines (one step each) computing the bands of the
    curvature bound for the ball-end ``radii`` (world space), writing nothing; returns
    ``write(scene)`` -> ToolRegions, which writes the band meshes and contour curves."""
    radii = sorted({float(r) for r in radii}, reverse=True)
    if not radii or min(radii) <= 0:
        raise am.AnalysisError("tool radii must be positive numbers")
    am.check_budget(splines, resolution_mode, resolution)
    n = len(radii)
    sections = [[] for _ in range(n + 1)]   # per band: (i, spline, forms, CrossSection, us, vs)
    lines, closed = [], []
    for i, spline in enumerate(splines):
        forms = fundamental_forms(spline)
        xi = build_property("CURVATURE_BOUND", forms).exact
        us, vs = am.sample_parameters(spline, resolution_mode, resolution)
        tol = am.contour_tolerance(spline)
        previous = None
        for k, r in enumerate(radii):
            limits.budget.tick("tool regions")
            sides = []
            fn = am.level_function(xi, 1.0 / r ** 2, sides=sides)
            regs = am.zero_regions(fn, tol)
            inside = am.region_cross_section([reg for reg in regs if reg.sign <= 0])
            band = inside if previous is None else inside - previous
            sections[k].append((i, spline, forms, band, us, vs))
            previous = inside
            more, flags = am.lifted_polylines(spline, regs.contours,
                                              extra=am.boundary_zero_lines(spline, sides))
            lines += more
            closed += flags
        sections[n].append((i, spline, forms, _domain_section(spline) - previous, us, vs))
        if progress is not None:
            progress.step(f"{source_name} spline {i}")
        yield
    # the band meshes and their areas too, before anything is written
    meshes = [am.region_mesh_data(band) for band in sections]
    yield
    return lambda scene: _write_tool_regions(scene, source_name, radii, sections, meshes,
                                             lines, closed)


def _write_tool_regions(scene, source_name, radii, sections, meshes, lines, closed):
    n = len(radii)
    am.remove_results(scene, source_name, KIND_PREFIX)
    colours = colormap.ramp(np.linspace(0.15, 1.0, n + 1), "sequential")
    made, areas = [], []
    for k in range(n + 1):
        if k < n:
            name, radius = f"{source_name} tool r={colormap.format_value(radii[k])}", radii[k]
        else:
            name, radius = f"{source_name} tool smaller", None
        ob, area = am.region_mesh(scene, name, sections[k], np.append(colours[k], 1.0),
                                  source_name, f"{KIND_PREFIX} {k}", data=meshes[k])
        areas.append(area)
        if ob is not None:
            ob["freeform_tool_radius"] = radius if radius is not None else 0.0
            ob["freeform_tool_smaller"] = radius is None
            made.append(ob)
    total = sum(areas)
    result = ToolRegions(source_name, radii, areas[:n], areas[n], total)
    for ob in made:
        ob["freeform_area_share"] = ob["freeform_area"] / total if total > 0 else 0.0
        ob["freeform_tool_radii"] = list(radii)
        ob["freeform_tool_shares"] = result.shares
        ob["freeform_remainder_share"] = result.remainder_share
        ob["freeform_total_area"] = total
    result.objects = made
    curve = am.curve_result(scene, f"{source_name} tool contours", lines, closed, source_name,
                            "tool contours")
    if curve is not None:
        curve["freeform_tool_radii"] = list(radii)
        result.objects.append(curve)
    return result


def tool_regions(scene, source_name, splines, radii, resolution_mode="SPAN", resolution=12,
                 progress=None):
    """Bands of the curvature bound for the ball-end ``radii`` on a source's splines
    (world space), computed then written at once. Returns ToolRegions."""
    write = drain(tool_region_steps(source_name, splines, radii, resolution_mode,
                                    resolution, progress))
    return write(scene)


class FREEFORM_OT_tool_regions(BezierOutput, SteppedOperator, bpy.types.Operator):
    """Split the selected NURBS surfaces into the regions each ball-end tool can mill
    (curvature bound ξ <= 1/r², thesis Fig. 4.14) and report each tool's share of the area"""
    bl_idname = "freeform.tool_regions"
    bl_label = "Ball-End Tool Regions"
    bl_options = {'REGISTER', 'UNDO'}
    freeform_icon = 'MOD_SCREW'

    radii: bpy.props.StringProperty(name="Radii", default="",
                                    description="Ball-end radii in scene units, e.g. '2 1 0.5'")
    resolution_mode: bpy.props.EnumProperty(name="Resolution", items=settings.RESOLUTION_ITEMS,
                                            default='SPAN')
    resolution: bpy.props.IntProperty(name="Samples", default=12, soft_min=1, soft_max=128)

    @classmethod
    def poll(cls, context):
        return selection.poll_surfaces(cls, context, "split into tool regions")

    def defaults(self, context):
        scene_settings = settings.scene_settings(context)
        if scene_settings is not None:
            if not self.properties.is_property_set("radii"):
                self.radii = scene_settings.tool_radii
            settings.defaults_from_settings(self, scene_settings,
                                            ("resolution_mode", "resolution"))

    def plan(self, context):
        objects = selection.selected_or_active(context)
        radii = selection.parse_numbers(self.radii, "tool radii")
        if not radii:
            raise am.AnalysisError("give at least one ball-end radius (e.g. '2 1 0.5')")
        if self.resolution < 1:
            raise am.AnalysisError("resolution must be at least 1")
        pairs, warnings = selection.read_surfaces(objects)
        if not pairs:
            raise am.AnalysisError("no NURBS surface selected"
                                   + (f"; {warnings[0]}" if warnings else ""))
        am.check_budget([s for _, sp in pairs for s in sp], self.resolution_mode,
                        self.resolution)
        mode, resolution = self.resolution_mode, self.resolution

        def work(progress):
            # every object computed before any is written: a refusal or Esc on the
            # second object leaves no result of the first
            writes = []
            for obj, splines in pairs:
                splines = selection.skip_degenerate(obj.name, splines, warnings,
                                                    "curvature, no tool regions")
                if not splines:
                    continue
                writes.append((yield from tool_region_steps(obj.name, splines, radii, mode,
                                                            resolution, progress)))
            return lambda context: self._finish(context, writes, warnings)
        return Plan("tool regions", sum(len(s) for _, s in pairs), work)

    refusals = (am.AnalysisError,)
    budget_label = "tool regions"

    def _finish(self, context, writes, warnings):
        done = [write(context.scene) for write in writes]
        for warning in warnings:
            self.report({'WARNING'}, warning)
        if not done:
            self.report({'ERROR'}, "no tool regions: every selected surface is degenerate"
                        + (f"; {warnings[0]}" if warnings else ""))
            return {'CANCELLED'}
        self.report({'INFO'}, "Tool regions: " + "; ".join(r.message() for r in done))
        bezier = write_results_as_bezier(  # the contour curves
            self, [ob for r in done for ob in r.objects if ob.type == 'CURVE'])
        if bezier:
            self.report({'INFO'}, bezier)
        return {'FINISHED'}


classes = (FREEFORM_OT_tool_regions,)
