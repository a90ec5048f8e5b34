"""Demo steps for milling toolpaths (thesis 5.2), exposed as ``operators.toolpath.
demo_steps``: the wavy surface in scallop mode with its simulated stock, and the teapot's
32 patches at a fixed spacing; passes coloured by cutting order, links thin, the G-code of
each in the demo's folder (``run.out_dir``)."""
import numpy as np

from ..core import colormap
from ..core.colormap import linear_to_srgb
from ..core.toolpath import write_gcode
from . import toolpath_plan as tp_op
from . import toolpath_write as tw
from .rendering import legend_after

WAVY = tp_op.Options(radius=0.1, scallop=0.01, feed=2.0, plunge_feed=0.5, chord_tol=1e-3,
                     simulate=True, sim_cell=0.02)
# offset tolerance r/100 (the bound is reported): r/1000 made the teapot's offsets six
# times slower to compute and their tip curves eight times denser to draw
TEAPOT = tp_op.Options(radius=0.1, spacing=0.3, side="normal", feed=2.0, plunge_feed=0.5,
                       chord_tol=1e-3, offset_tol=1e-3)
LINK_SRGB = (0.85, 0.85, 0.85)


def _order_key():
    first, last = (linear_to_srgb(c) for c in colormap.ramp(np.array([0.0, 1.0])))
    return [("first passes", tuple(first)), ("last passes", tuple(last)),
            ("links, retracts, rapids", LINK_SRGB)]


def _mill(run, name, options, bevel, summary_key):
    source = run.sources[name][0]
    plan = tp_op.plan_toolpath(run.context, [source], options)
    passes, links, tool, stock = tw.write_toolpath(plan)
    for curve, depth in ((passes, bevel), (links, bevel / 3.0)):
        curve.data.bevel_depth = depth  # curves render only with a bevel
        curve.data.bevel_resolution = 0  # a four-sided tube: a round one costs 3x the render
    stem = name.lower().replace(" ", "_")
    info = {k: passes[k] for k in ("freeform_passes", "freeform_cutting_length",
                                   "freeform_air_length", "freeform_time_s",
                                   "freeform_max_spacing", "freeform_offset_bound")}
    if run.out_dir is not None:
        program = run.out_dir / f"{stem}.ngc"
        write_gcode(str(program), plan.toolpath, dialect="linuxcnc", units="mm",
                    unit_scale=tp_op.unit_scale(run.scene))
        info["gcode"] = program.name
    title = (f"{passes['freeform_passes']} passes, spacing at most "
             f"{passes['freeform_max_spacing']:.3g}, offset bound "
             f"{passes['freeform_offset_bound']:.1e}")
    run.add_view(f"{stem}_toolpath", [source, passes, links, tool], color_type='MATERIAL',
                 title=title, key=_order_key())
    if stock is not None:
        info.update(sim_max_scallop=stock["freeform_max_scallop"],
                    sim_max_gouge=stock["freeform_max_gouge"],
                    sim_gouge_share=stock["freeform_gouge_share"])
        run.add_view(f"{stem}_stock", [stock], after=legend_after(stock.name))
    run.summary[summary_key] = info
    return plan


def wavy_toolpath(run):
    """Scallop height 0.01 for a ball of radius 0.1 on the wavy surface, simulated."""
    _mill(run, "Wavy Surface", WAVY, 0.01, "wavy_toolpath")


def teapot_toolpath(run):
    """Spacing 0.3 on every teapot patch, the tool outside (the patches point out)."""
    _mill(run, "Teapot", TEAPOT, 0.012, "teapot_toolpath")

