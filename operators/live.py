"""Live analysis: re-analyse a source when its control points or transform change.

A ``depsgraph_update_post`` handler (registered with the scene settings in
``settings.FreeformAnalysisSettings``, removed on unregister; persistent across file
loads) looks at the ids the depsgraph updated and, when ``scene.freeform_analysis.live``
is on, refreshes every analysis result whose source is among them. It is guarded
against re-entry (its own writes cause further updates) and cheap when nothing changed:
each source's fingerprint (a hash of every spline's points, flags and orders, plus the
world matrix) is compared with the one of the last analysis.

What an update costs:

- geometry (or a non-rigid transform, or the options) changed: the property surfaces are
  rebuilt from the new world-space splines, the grids evaluated, values and colours
  written with ``foreach_set`` (``analysis_mesh.update_result``);
- only a rigid motion (rotation and translation): every property except steepness is
  invariant, so nothing symbolic is rebuilt; the points are re-evaluated through the
  cached basis matrices and the colours rewritten. Steepness is rebuilt on the existing
  fundamental forms with the up axis rotated back into their frame (n̂ turns with the
  surface), which needs no new products.

The exact range (``freeform_range``) and the trichotomy regions/parabolic lines and slope
bands are not recomputed on every update: the result is marked
``freeform_range_stale = True`` and a timer refreshes them once the source has been still
for ``IDLE_DELAY`` seconds (``flush`` does it at once; timers do not run in background
mode). Where the analysis ran with "As Bézier", the refreshed curves are written as
Bézier curves within the same tolerance (``bezier_output.remembered``).
"""
import hashlib
import time
from dataclasses import dataclass

import bpy
import numpy as np

from ..core.analysis import build_property
from . import analysis_mesh as am
from . import bezier_output, convert, limits, results
from .analysis_extras import set_extras_properties, write_extras

IDLE_DELAY = 0.4
_RIGID_TOL = 1e-6  # matrix_world is float32: a rotation is orthogonal to ~1e-7

busy = False
_entries = {}     # source name -> _Entry
_pending = {}     # source name -> perf_counter() of its last live update
stats = {"updates": 0, "unchanged": 0, "moved": 0, "rebuilt": 0}


@dataclass
class _Entry:
    geometry: bytes          # digest of the splines' points and flags
    matrix: np.ndarray       # world matrix of the last update
    forms_matrix: np.ndarray  # world matrix the property surfaces were built at
    options: str
    analysis: object         # analysis_mesh.SourceAnalysis


# ------------------------------------------------------------------ fingerprints
_FLAGS = ("type", "point_count_u", "point_count_v", "order_u", "order_v", "use_endpoint_u",
          "use_endpoint_v", "use_bezier_u", "use_bezier_v", "use_cyclic_u", "use_cyclic_v")


def fingerprint(obj):
    """(digest of every spline's points, flags and orders; world matrix (4, 4))."""
    digest = hashlib.blake2b(digest_size=16)
    for sp in obj.data.splines:
        digest.update(repr(tuple(getattr(sp, f) for f in _FLAGS)).encode())
        co = np.empty(len(sp.points) * 4, dtype=np.float32)
        sp.points.foreach_get("co", co)
        digest.update(co.tobytes())
    return digest.digest(), np.array(obj.matrix_world, dtype=float)


def remember(obj, analysis):
    """Record the state a fresh analysis was made from (``analyze.run_analysis``)."""
    geometry, matrix = fingerprint(obj)
    _entries[obj.name] = _Entry(geometry, matrix, matrix.copy(), analysis.options.to_json(),
                                analysis)
    _pending.pop(obj.name, None)


def forget(name=None):
    if name is None:
        _entries.clear()
        _pending.clear()
    else:
        _entries.pop(name, None)
        _pending.pop(name, None)


def prime(scene):
    """Live was switched on: drop entries of sources that are gone."""
    for name in list(_entries):
        if name not in bpy.data.objects:
            forget(name)


def analysis_results(scene):
    """{source name: analysis result object} in the scene."""
    out = {}
    for ob in scene.objects:
        if ob.get(results.KIND_KEY) == am.KIND and ob.get(results.SOURCE_KEY):
            out[ob[results.SOURCE_KEY]] = ob
    return out


# ------------------------------------------------------------------ updates
def _rigid(delta):
    lin = delta[:3, :3]
    return (np.allclose(lin.T @ lin, np.eye(3), atol=_RIGID_TOL, rtol=0)
            and np.linalg.det(lin) > 0 and np.allclose(delta[3], (0, 0, 0, 1)))


def _read(source):
    pairs, _ = convert.collect_splines([source], world=True)
    if not pairs:
        return []
    return [s for s in pairs[0][1] if s.nvar == 2]


def _stale_range(analysis, result):
    lo, hi = result.get("freeform_range", (np.nan, np.nan))
    analysis.true_range = (float(lo), float(hi))
    analysis.bounded = bool(result.get("freeform_range_bounded", True))
    analysis.tight = bool(result.get("freeform_range_tight", True))
    analysis.excluded = bool(result.get("freeform_range_excludes_poles", False))


def refresh(scene, source, result, force=False):
    """Bring one analysis result up to date with its source. Returns 'unchanged',
    'moved' (rigid motion, no symbolic rebuild) or 'rebuilt'."""
    stats["updates"] += 1
    geometry, matrix = fingerprint(source)
    options_json = result.get("freeform_options") or am.Options().to_json()
    entry = _entries.get(source.name)
    same_geometry = entry is not None and entry.geometry == geometry
    same_options = entry is not None and entry.options == options_json
    if (not force and same_geometry and same_options
            and np.array_equal(entry.matrix, matrix)):
        stats["unchanged"] += 1
        return "unchanged"
    options = am.Options.from_json(options_json)
    splines = _read(source)
    if not splines:
        return "unchanged"
    delta = matrix @ np.linalg.inv(entry.forms_matrix) if entry is not None else None
    if (not force and same_geometry and same_options and _rigid(delta)
            and len(splines) == len(entry.analysis.samples)):
        analysis = entry.analysis
        for sample, spline in zip(analysis.samples, splines):
            sample.spline = spline
            if "up" in options.spec.options:  # not invariant under the rotation
                up = delta[:3, :3].T @ np.asarray(am.UP_AXES[options.up_axis])
                sample.prop = build_property(options.property, sample.prop.forms, up=up)
                sample.evaluate(points=False)
            sample.points = sample.positions(spline)
        am.update_result(result, analysis)
        entry.matrix = matrix
        stats["moved"] += 1
        mode = "moved"
    else:
        am.check_budget(splines, options.resolution_mode, options.resolution)
        analysis = am.SourceAnalysis(source.name, options, am.build_samples(splines, options))
        for sample in analysis.samples:
            sample.evaluate()
        if "developability_verdict" in options.spec.outputs:
            analysis.verdicts = [s.prop.verdict for s in analysis.samples]
        _stale_range(analysis, result)
        am.update_result(result, analysis)
        _entries[source.name] = _Entry(geometry, matrix, matrix.copy(), options_json, analysis)
        stats["rebuilt"] += 1
        mode = "rebuilt"
    result["freeform_range_stale"] = True
    _pending[source.name] = time.perf_counter()
    _ensure_timer()
    return mode


def update_sources(scene, touched):
    """Refresh the analysis results whose source object or curve data is in ``touched``
    (a set of ("Object" | "Curve", name))."""
    done = []
    for source_name, result in analysis_results(scene).items():
        source = bpy.data.objects.get(source_name)
        if source is None or source.type != 'SURFACE':
            continue
        if ("Object", source.name) in touched or ("Curve", source.data.name) in touched:
            try:
                done.append((source_name, refresh(scene, source, result)))
            except am.AnalysisError as error:
                print(f"freeform: live: {source_name}: {error}")
    return done


@bpy.app.handlers.persistent
def on_depsgraph_update(scene, depsgraph):
    """depsgraph_update_post: cheap filter, then ``update_sources``."""
    global busy
    if busy:
        return
    settings = getattr(scene, "freeform_analysis", None)
    if settings is None or not settings.live:
        return
    touched = set()
    for update in depsgraph.updates:
        if not (update.is_updated_geometry or update.is_updated_transform):
            continue
        original = getattr(update.id, "original", update.id)
        if isinstance(original, bpy.types.Object):
            touched.add(("Object", original.name))
        elif isinstance(original, bpy.types.Curve):
            touched.add(("Curve", original.name))
    if not touched:
        return
    busy = True
    try:
        update_sources(scene, touched)
    except Exception as error:  # a handler must never break the depsgraph
        print(f"freeform: live update failed: {type(error).__name__}: {error}")
    finally:
        busy = False


# ------------------------------------------------------------------ idle refresh
def flush(scene=None, names=None):
    """Recompute the exact range (and the property's extras) of sources updated live;
    ``names`` limits it to those sources. Returns the names refreshed."""
    global busy
    scene = scene or bpy.context.scene
    names = list(_pending) if names is None else [n for n in names if n in _pending]
    if not names:
        return []
    found = analysis_results(scene)
    was_busy, busy = busy, True
    try:
        for name in names:
            _pending.pop(name, None)
            entry, result = _entries.get(name), found.get(name)
            if entry is None or result is None:
                continue
            am.compute_true_range(entry.analysis)
            am.update_result(result, entry.analysis, positions=False)
            extras, made = write_extras(scene, name, entry.analysis)
            set_extras_properties(result, extras)
            tolerance = bezier_output.remembered(result)  # analysed with As Bézier
            if tolerance is not None:
                bezier_output.rewrite_curves(
                    made, tolerance, lambda text, n=name: print(f"freeform: live: {n}: {text}"))
    finally:
        busy = was_busy
    return names


def _timer():
    now = time.perf_counter()
    due = [n for n, t in _pending.items() if now - t >= IDLE_DELAY]
    if due:
        try:
            with limits.run_budget():
                flush(bpy.context.scene, due)
        except Exception as error:
            print(f"freeform: live refresh failed: {type(error).__name__}: {error}")
            limits.budget.forget(error)
    return 0.2 if _pending else None


def _ensure_timer():
    if bpy.app.background:
        return  # no event loop: flush() by hand
    if not bpy.app.timers.is_registered(_timer):
        bpy.app.timers.register(_timer, first_interval=IDLE_DELAY)


@bpy.app.handlers.persistent
def on_load_post(*_args):
    forget()


def register_handler():
    handlers = bpy.app.handlers
    if on_depsgraph_update not in handlers.depsgraph_update_post:
        handlers.depsgraph_update_post.append(on_depsgraph_update)
    if on_load_post not in handlers.load_post:
        handlers.load_post.append(on_load_post)


def unregister_handler():
    handlers = bpy.app.handlers
    while on_depsgraph_update in handlers.depsgraph_update_post:
        handlers.depsgraph_update_post.remove(on_depsgraph_update)
    while on_load_post in handlers.load_post:
        handlers.load_post.remove(on_load_post)
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    forget()
