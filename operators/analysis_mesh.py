"""Analysis meshes: a property sampled on each spline's parameter grid, written into one
coloured mesh per source object; shared by ``freeform.analyze`` and the Live handler.

This module is the entry point that the actions import (``from . import analysis_mesh as
am``); the code lives in one module per concept, and every name is re-exported here:

- ``core.analysis.sampling`` (pure numpy): ``Options``, the memory bounds, parameter grids
  (float32 rounded, SPAN or SPLINE), ``SplineSample`` / ``SourceAnalysis`` and
  ``analyze_splines`` (world space: the object transform is applied before any property
  is built);
- ``analysis_write``: the mesh layout, its POINT attributes (``freeform_uv``,
  ``freeform_color``, ``freeform_undefined``, ``freeform_spline``, the value), the result
  object's custom properties (``freeform_range`` ...), ``create_result`` /
  ``update_result`` (Live: ``foreach_set`` only) and the shared material;
- ``core.analysis.zero_sets`` (pure numpy): zero-set functions of property splines
  (collapsed edges divided out, slope bands), their contours and sign regions in (u, v);
- ``region_meshes``: contours lifted onto the surface (curve results) and region meshes
  cut along them, with their surface areas.

Data flows one way: sampling -> write; zero sets -> regions (which use the writer's mesh
and attribute helpers). None of them imports a bundled wheel at import time.
"""
from ..core.analysis.sampling import (  # noqa: F401
    BYTES_PER_VERTEX, MAX_PER_AXIS, MAX_VERTICES, RANGE_MODES, RANGE_TOL, RESOLUTION_MODES,
    UP_AXES, AnalysisError, Options, SourceAnalysis, SplineSample, analyze_splines,
    build_samples, check_budget, compute_true_range, sample_counts, sample_parameters)
from .analysis_write import (  # noqa: F401
    COLOR_ATTR, FLT_MAX, KIND, MATERIAL_NAME, SPLINE_ATTR, UNDEFINED_ATTR, UV_ATTR,
    analysis_material, attribute_name, attribute_values, color_range, colors, create_result,
    mesh_arrays, new_mesh, result_name, set_attribute, show_attribute_colors, stored_range,
    update_result, write_attributes, write_colors, write_positions)
from ..core.analysis.zero_sets import (  # noqa: F401
    CONTOUR_TOL, piece_array, boundary_zero_lines, contour_tolerance, level_function,
    model_size, slope_band_function, zero_contours, zero_regions, zero_set_function)
from .region_meshes import (  # noqa: F401
    AREA_ORDER, LIFT_TOL, curve_result, lift, lifted_polylines, region_cross_section,
    region_mesh, region_mesh_data, surface_area, triangle_mesh_object, triangulate)
from .results import remove_results  # noqa: F401  (analysis code calls am.remove_results)
