"""Curves written as Blender Bézier curves within a proven tolerance (sec. 6.1, Alg. 6.1
through ``core.curves``): the one implementation behind ``freeform.to_bezier`` and the
"As Bézier" output option of the curve results (curve offsets, parabolic lines,
silhouettes, slope bands, offset folds).

- ``approximate_spline``: a ``core.Spline`` curve as a ``CubicApproximation`` (polylines,
  i.e. Blender POLY splines and contour results, through ``fit_cubics``; everything
  else through ``cubic_approximation``), refused beyond ``MAX_POINTS``;
- ``bezier_curve_data`` / ``bezier_curve_object``: the cubics as a Bézier curve;
- ``BezierOutput``: the operator properties of the option (a mixin);
- ``write_as_bezier``: a curve result object rewritten in place as Bézier splines;
  ``rewrite_curves`` / ``write_results_as_bezier`` do it for every curve result of an
  action, with the info line (bound and piece count);
- ``remember`` / ``remembered``: the option kept on an analysis result for the Live
  refresh (``live.flush`` rewrites the parabolic lines and slope bands it redraws);
- ``add_arguments`` / ``tolerance_from`` / ``write_cli_results``: the CLI flags
  ``--bezier --bezier-tolerance T`` of the subcommands that write curve results.
"""
import numpy as np

import bpy

from ..core.curves import cubic_approximation, fit_cubics
from . import cli, convert, results

KIND = "bezier"
# Bézier points per written spline; Blender stores them in one int-indexed array, and
# beyond this the curve is unusable interactively anyway.
MAX_POINTS = 1 << 20


class BezierFailure(ValueError):
    """A spline could not be approximated; the message names the object and spline."""


class BezierOutput:
    """Mixin for operators with curve results: write them as Bézier curves."""
    as_bezier: bpy.props.BoolProperty(
        name="As Bézier", default=False,
        description="Write the curve results as Bézier curves (C¹ piecewise cubics) "
                    "within the Bézier tolerance of the exact result, proven both ways")
    bezier_tolerance: bpy.props.FloatProperty(
        name="Bézier Tolerance", default=1e-3, min=1e-9, soft_min=1e-6, precision=6,
        subtype='DISTANCE', unit='LENGTH',
        description="Proven bound on the distance between the Bézier curve and the exact "
                    "result, both ways, in scene units")


def _is_polyline(spline):
    return not spline.rational and spline.orders[0] == 2


def approximate_spline(spline, tolerance, label):
    """``CubicApproximation`` of a curve ``Spline`` within ``tolerance``; raises
    ``BezierFailure`` (naming ``label``) when it cannot be done or would not fit into a
    Blender spline."""
    try:
        if _is_polyline(spline):  # the control polygon is the curve: fit it, not its edges
            fit = fit_cubics(spline.cartesian_coefs(), tolerance)
        else:
            fit = cubic_approximation(spline, tolerance)
    except ValueError as error:
        raise BezierFailure(f"{label}: {error}") from None
    if len(fit) + 1 > MAX_POINTS:
        raise BezierFailure(f"{label}: {len(fit) + 1} Bézier points exceed the "
                            f"{MAX_POINTS} a Blender curve spline takes; raise the tolerance")
    return fit


def bezier_curve_data(name, fits, matrix=None):
    """A 3-D curve datablock with one Bézier spline per ``CubicApproximation`` (2-D pieces
    padded with z = 0, then mapped by the 4 x 4 ``matrix`` if given: an affine map of
    the control points is exact): point i at the start of piece i, its right handle the
    piece's second control point, the next point's left handle the third. Handles are
    ALIGNED where the cubics join C¹, FREE at corners and the ends."""
    data = bpy.data.curves.new(name, 'CURVE')
    data.dimensions = '3D'
    for fit in fits:
        pieces = np.asarray(fit)
        if pieces.shape[2] < 3:
            pieces = np.concatenate([pieces, np.zeros(pieces.shape[:2] + (3 - pieces.shape[2],))],
                                    axis=2)
        if matrix is not None:
            m = np.asarray(matrix, dtype=float)
            pieces = pieces @ m[:3, :3].T + m[:3, 3]
        n = len(pieces)
        co = np.concatenate([pieces[:, 0], pieces[-1:, 3]])
        left = np.concatenate([pieces[:1, 0], pieces[:, 2]])
        right = np.concatenate([pieces[:, 1], pieces[-1:, 3]])
        sp = data.splines.new('BEZIER')
        sp.bezier_points.add(n)
        for attr, values in (("co", co), ("handle_left", left), ("handle_right", right)):
            sp.bezier_points.foreach_set(attr, values[:, :3].astype(np.float32).ravel())
        smooth = np.concatenate([[False], ~fit.corners, [False]])
        types = np.where(smooth, "ALIGNED", "FREE")
        for point, kind_name in zip(sp.bezier_points, types):  # one enum per point
            point.handle_left_type = kind_name
            point.handle_right_type = kind_name
        # writing the types may have nudged handles; put the exact ones back
        for attr, values in (("co", co), ("handle_left", left), ("handle_right", right)):
            sp.bezier_points.foreach_set(attr, values[:, :3].astype(np.float32).ravel())
    return data


def bezier_curve_object(name, fits, source=None, kind=KIND):
    """A curve object of ``bezier_curve_data``, registered as the ``kind`` result of
    ``source`` in the "Freeform" collection (or linked to the scene without a source)."""
    ob = bpy.data.objects.new(name, bezier_curve_data(name, fits))
    scene = bpy.context.scene
    if source is not None:
        results.result_collection(scene).objects.link(ob)
        results.replace_result(scene, source if isinstance(source, str) else source.name,
                               kind, ob)
    else:
        scene.collection.objects.link(ob)
    return ob


def write_as_bezier(obj, tolerance):
    """Rewrite the curve result ``obj`` in place as Bézier splines within ``tolerance``
    of its splines (in world space; the object keeps its name, transform and result
    registration). Returns ``(bound, pieces)`` and stores them as ``freeform_bezier_bound``
    and ``freeform_bezier_pieces`` (the distance to the exact answer is then at most
    ``freeform_bound`` + ``freeform_bezier_bound`` where the result has its own bound).
    Raises ``BezierFailure`` before changing anything."""
    try:
        splines = convert.splines_from_object(obj, world=True)
    except convert.ConversionError as error:
        raise BezierFailure(str(error)) from None
    fits = [approximate_spline(s, tolerance, f"{obj.name}, spline {i}")
            for i, s in enumerate(splines)]
    old = obj.data
    inverse = np.array(obj.matrix_world.inverted(), dtype=float)
    obj.data = bezier_curve_data(old.name, fits, matrix=inverse)
    if old.users == 0:
        bpy.data.curves.remove(old)
    bound = max(f.bound for f in fits)
    pieces = sum(len(f) for f in fits)
    obj["freeform_bezier_bound"] = float(bound)
    obj["freeform_bezier_tolerance"] = float(tolerance)
    obj["freeform_bezier_pieces"] = int(pieces)
    return bound, pieces


def rewrite_curves(objects, tolerance, warn):
    """Every curve object among ``objects`` rewritten as Bézier splines within
    ``tolerance``; ``warn(text)`` gets each failure (that result stays as it was).
    Returns the info line ("as Bézier: <n> cubics on <k> curve(s), bound <b> ≤
    tolerance <t>"), or None when nothing was written."""
    bounds, count, done = [], 0, 0
    for obj in objects:
        if obj is None or obj.type != 'CURVE':
            continue
        try:
            bound, pieces = write_as_bezier(obj, tolerance)
        except BezierFailure as error:
            warn(f"not written as Bézier: {error}")
            continue
        bounds.append(bound)
        count += pieces
        done += 1
    if not done:
        return None
    return (f"as Bézier: {count} cubics on {done} curve(s), bound {max(bounds):.3g} ≤ "
            f"tolerance {tolerance:.3g}")


def write_results_as_bezier(operator, objects):
    """The option's step in an operator's ``execute``: every curve result in ``objects``
    rewritten when ``operator.as_bezier`` is set. Returns the info line (or None); a
    failure is reported as a warning and leaves that result as it was."""
    if not getattr(operator, "as_bezier", False):
        return None
    return rewrite_curves(objects, operator.bezier_tolerance,
                          lambda text: operator.report({'WARNING'}, text))


# ------------------------------------------------------------------ Live
# The analysis result (the coloured mesh) remembers the option, so that the curves the
# Live refresh rewrites (parabolic lines, slope bands) come out as Bézier curves again.
LIVE_KEY = "freeform_bezier_tolerance"


def remember(result, tolerance):
    """Store ``tolerance`` (None: the option is off) on an analysis result object."""
    if tolerance is None:
        if LIVE_KEY in result:
            del result[LIVE_KEY]
    else:
        result[LIVE_KEY] = float(tolerance)


def remembered(result):
    """The tolerance ``remember`` stored on ``result``, or None."""
    value = result.get(LIVE_KEY)
    return float(value) if value is not None and value > 0 else None


# ------------------------------------------------------------------ CLI
DEFAULT_TOLERANCE = 1e-3


def add_arguments(parser):
    """``--bezier`` and ``--bezier-tolerance`` for a subcommand that writes curve results."""
    parser.add_argument("--bezier", action="store_true",
                        help="write the curve results as Bézier curves (C¹ cubics) within "
                             "--bezier-tolerance, proven both ways")
    parser.add_argument("--bezier-tolerance", type=float, default=None, metavar="T",
                        help=f"with --bezier: proven distance bound of the Bézier curves "
                             f"(default {DEFAULT_TOLERANCE:g})")


def tolerance_from(args):
    """The Bézier tolerance the arguments ask for (None without ``--bezier``); a
    ``cli.CommandError`` when it is not a positive finite number, or given without
    ``--bezier``."""
    tol = getattr(args, "bezier_tolerance", None)
    if not getattr(args, "bezier", False):
        if tol is not None:
            raise cli.CommandError("--bezier-tolerance needs --bezier")
        return None
    tol = DEFAULT_TOLERANCE if tol is None else tol
    if not (np.isfinite(tol) and tol > 0):
        raise cli.CommandError(f"--bezier-tolerance must be a positive finite number, got {tol}")
    return tol


def write_cli_results(tolerance, objects):
    """The CLI's step: rewrite the curve results among ``objects`` (``tolerance`` None:
    nothing), printing warnings and the info line. Returns the info line or None."""
    if tolerance is None:
        return None
    line = rewrite_curves(objects, tolerance, lambda text: print(f"freeform: warning: {text}"))
    if line:
        print(f"freeform: {line}")
    return line
