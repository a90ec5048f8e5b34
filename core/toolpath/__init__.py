"""Milling toolpaths from exact surfaces (thesis 5.2), one module per concept:

- ``isocurves``: adaptive isocurves with a proven spacing (Alg. 5.1, Def. 5.3/5.4), and
  the uniform complete isocurves with the same guarantee (``spacing``: the batched Δ²);
  ``adaptive_isocurves_batch``: the isocurve sets of many surfaces in one recursion,
  each equal to its lone call bit for bit;
- ``scallop``: pass spacing from a scallop height with the curvature bound (5.2.1);
- ``finishing``: ball-end passes on the offset by the tool radius, tool side (5.2.2);
- ``extension``: open edges extended along their cross-boundary tangents where their
  offsets must meet another surface's (5.2.2), exact C¹ extension and the keep rule;
- ``clearance``: the manufacturing offset Ô of a many-surface model (eq. 5.2) and the
  3-axis shaft check, certified on a mesh with a proven chord bound, and the unreachable
  area share; ``dropcutter``: the vectorised ball drop-cutter on triangles it uses;
- ``flatten``: curves to polylines within a chord tolerance (hull-proven), and all the
  passes of one surface at once from its running Bézier net (``flatten_isocurves``);
- ``subcurve``: a sub-isocurve of a large surface (an offset) as a Spline, touching only
  the coefficient rows and knots it depends on;
- ``links``: zig-zag order, surface links, retract/rapid/plunge, lengths and time;
- ``arcs``: polylines as G1 lines and G2/G3 arcs within a proven tolerance;
- ``program``: G-code programs (LinuxCNC, grbl and ISO/Fanuc), work-origin presets;
- ``roughing``: layered pocketing with a flat end mill above an allowance (5.2.3);
- ``simulation``: height-map cut of the stock, remaining scallop and gouges.
- ``workers``: independent per-surface work and drop-cutter batches on a thread pool,
  results in input order (the work budget and numpy's error handling the caller's).

Depends on ``core.spline``, ``core.algebra``, ``core.offset`` and ``core.analysis``
(the curvature bound of the scallop spacing); roughing uses ``core.planar``.
"""
from .arcs import Blocks, fit_blocks
from .clearance import ModelClearance, trim_passes, unreachable_share
from .dropcutter import MeshGrid, blocked, drop_heights
from .extension import Extension, extend_surface, find_extensions
from .finishing import (Pass, default_chord_tolerance, finishing_passes, finishing_steps,
                        smooth_pieces, tip_curve, tool_side)
from .program import DIALECTS, ORIGINS, Program, gcode, save_program, work_origin, write_gcode
from .isocurves import (AdaptiveIsocurves, SubIsocurve, adaptive_isocurves,
                        adaptive_isocurves_batch, uniform_isocurves)
from .links import Move, Toolpath, order_passes
from .roughing import Roughing, rough_passes, stock_box, triangulate_model
from .scallop import ScallopSpacing, scallop_height, scallop_spacing, spacing_for_scallop
from .simulation import Simulation, simulate

__all__ = ["AdaptiveIsocurves", "SubIsocurve", "adaptive_isocurves", "adaptive_isocurves_batch",
           "uniform_isocurves",
           "Pass", "default_chord_tolerance", "finishing_passes", "finishing_steps", "smooth_pieces", "tip_curve", "tool_side", "DIALECTS", "gcode",
           "write_gcode", "ORIGINS", "Program", "save_program", "work_origin", "fit_blocks",
           "Blocks",
           "Move", "Toolpath", "order_passes", "ScallopSpacing", "scallop_height",
           "scallop_spacing", "spacing_for_scallop", "Simulation", "simulate", "Roughing",
           "rough_passes", "stock_box", "triangulate_model", "ModelClearance", "trim_passes",
           "unreachable_share", "MeshGrid", "blocked", "drop_heights", "Extension",
           "extend_surface", "find_extensions"]
