"""Long operators in steps (``operators/stepped.py``, issue 14): the modal run driven with
fake timer and Esc events, and all-or-nothing writes.

Headless, ``bpy.ops`` never calls ``invoke`` and there is no window for a timer, so the
operator's own ``invoke``/``modal`` are called on a stand-in (the operator class's
functions bound to a plain object with its properties) with a context whose window
manager records the timer and modal handler; everything else is the real scene.
"""
import types

import bpy
import pytest

from test_analyze import make, saddle_spec, sphere_spec, torus_spec

OPERATORS = {  # bl_idname suffix: properties of the stand-in
    "analyze": dict(property='GAUSSIAN', resolution_mode='SPAN', resolution=3,
                    range_mode='TRUE', range_min=0.0, range_max=1.0, up_axis='Z',
                    slope_angles="", regions=True, as_bezier=False, bezier_tolerance=1e-3),
    "offset": dict(distance=0.1, distance_end=0.1, ramp='NONE', tolerance=1e-2,
                   method='REFINE', trim=True, as_bezier=False, bezier_tolerance=1e-3),
    "tool_regions": dict(radii="2 0.5", resolution_mode='SPAN', resolution=2),
    "silhouette": dict(direction='Z', as_bezier=False, bezier_tolerance=1e-3),
    "to_bezier": dict(tolerance=1e-3),
    "paper_layout": dict(tolerance=0.1, direction='V', sizing='SIZE', size=150.0,
                         scale=10.0, page='A4', page_width=210.0, page_height=297.0,
                         margin=10.0, tabs=True, tab_width=5.0, chord_tolerance=0.0,
                         rulings='ISO', marks=False, fold_angle=3.0, drawing_tolerance=0.05),
    "toolpath": dict(tool_radius=0.3, use_scallop=False, spacing=0.6, scallop=0.01,
                     direction='U', side='UP', flip=False, feed=1.0, plunge_feed=0.5,
                     auto_safe_height=True, safe_height=1.0, chord_tolerance=1e-2,
                     offset_tolerance=1e-2, extend=True, roughing=False, stepdown=0.05,
                     allowance=0.005, rough_radius=0.0, curves='POLY', simulate=False,
                     sim_cell=0.0),
}


def _event(kind, value='NOTHING'):
    return types.SimpleNamespace(type=kind, value=value)


class _WindowManager:
    """Records what invoke and modal ask of the window manager."""

    def __init__(self):
        self.timers, self.handlers, self.removed = [], [], []

    def event_timer_add(self, step, window=None):
        self.timers.append(object())
        return self.timers[-1]

    def event_timer_remove(self, timer):
        self.removed.append(timer)

    def modal_handler_add(self, operator):
        self.handlers.append(operator)


class _Context:
    """bpy.context with a window (so invoke runs modal) and a recording window manager."""

    def __init__(self):
        self.window = object()
        self.window_manager = _WindowManager()
        self.screen = None

    def __getattr__(self, name):
        return getattr(bpy.context, name)


class _Props:
    def __init__(self, explicit):
        self.explicit = explicit

    def is_property_set(self, key):
        return key in self.explicit


def _stand_in(name):
    """A plain object carrying the operator's properties and, bound to it, the functions
    of its registered class (invoke, modal, plan, ...)."""
    cls = getattr(bpy.types, f"FREEFORM_OT_{name}")
    stub = types.SimpleNamespace(**OPERATORS[name], properties=_Props(set(OPERATORS[name])),
                                 reports=[])
    stub.report = lambda kind, text: stub.reports.append((next(iter(kind)), text))
    for klass in reversed(cls.__mro__):
        if ".operators." not in f".{klass.__module__}.":
            continue  # bpy's own (report, ...) stay the stand-in's
        for key, value in vars(klass).items():
            if callable(value) and not key.startswith("__") and key not in OPERATORS[name]:
                setattr(stub, key, types.MethodType(value, stub))
            elif key in ("refusals", "budget_label"):
                setattr(stub, key, value)
    return stub


def _scene_state():
    return sorted((ob.name, ob.type, len(getattr(ob.data, "vertices", ()) or ()))
                  for ob in bpy.data.objects), len(bpy.data.meshes), len(bpy.data.curves)


def _two_sources():
    a = make("Torus", torus_spec(3.0, 1.0))
    b = make("Sphere", sphere_spec(1.0))
    a.select_set(True)
    return a, b


def _result_shapes():
    """Name and size of every result; the ".001" Blender adds when a removed object's
    data (a label's font curve) still holds the name is dropped."""
    import re
    return sorted((re.sub(r"\.\d{3}$", "", ob.name),
                   len(getattr(ob.data, "vertices", getattr(ob.data, "splines", ()))))
                  for ob in bpy.data.collections["Freeform"].all_objects)


def _run_modal_to_the_end(op, most=100):
    """invoke, then timer events until the run ends: (outcome, timer events)."""
    context = _Context()
    assert op.invoke(context, _event('NOTHING')) == {'RUNNING_MODAL'}
    outcome, events = {'RUNNING_MODAL'}, 0
    while outcome == {'RUNNING_MODAL'}:
        outcome = op.modal(context, _event('TIMER'))
        events += 1
        assert events < most
    return outcome, events


@pytest.fixture
def modal_ui(freeform, monkeypatch):
    """invoke takes the interactive path (as in a window)."""
    monkeypatch.setattr(freeform.operators.stepped, "interactive", lambda context: True)
    return freeform


SURFACE_OPERATORS = [name for name in OPERATORS if name != "to_bezier"]


@pytest.mark.parametrize("name", SURFACE_OPERATORS)
def test_esc_cancels_and_writes_nothing(modal_ui, name):
    _two_sources()
    before = _scene_state()
    op, context = _stand_in(name), _Context()
    assert op.invoke(context, _event('NOTHING')) == {'RUNNING_MODAL'}
    assert context.window_manager.handlers == [op] and len(context.window_manager.timers) == 1
    assert op.modal(context, _event('TIMER')) == {'RUNNING_MODAL'}   # one step computed
    assert op.modal(context, _event('MOUSEMOVE')) == {'RUNNING_MODAL'}
    assert op.modal(context, _event('ESC', 'PRESS')) == {'CANCELLED'}
    assert context.window_manager.removed == context.window_manager.timers
    assert _scene_state() == before                                 # nothing written
    assert bpy.data.collections.get("Freeform") is None or \
        not bpy.data.collections["Freeform"].all_objects
    assert any(kind == 'WARNING' and "cancelled" in text for kind, text in op.reports)


@pytest.mark.parametrize("name", SURFACE_OPERATORS)
def test_modal_run_to_the_end_equals_execute(modal_ui, name):
    """Timer events until the run ends: the same results as the operator run at once."""
    _two_sources()
    op = _stand_in(name)
    outcome, events = _run_modal_to_the_end(op)
    assert outcome == {'FINISHED'}, op.reports
    assert events >= 2                                            # it did run in steps
    modal = _result_shapes()
    assert modal
    for ob in list(bpy.data.collections["Freeform"].all_objects):
        bpy.data.objects.remove(ob)
    assert getattr(bpy.ops.freeform, name)(**{k: v for k, v in OPERATORS[name].items()}) \
        == {'FINISHED'}
    direct = _result_shapes()
    assert direct == modal


def test_a_refusal_mid_run_writes_nothing(modal_ui, monkeypatch):
    """Esc is not the only way a run stops: a refusal on the second object ends it too,
    and the first object's regions are not written either."""
    _two_sources()
    before = _scene_state()
    tool_regions = modal_ui.operators.tool_regions
    calls = []
    real = tool_regions.am.zero_regions

    def refuse_on_the_second_source(fn, tol):
        calls.append(1)
        if len(calls) > 2:  # two radii of the first source went through
            raise tool_regions.limits.WorkBudgetExceeded("test: contour refused")
        return real(fn, tol)

    monkeypatch.setattr(tool_regions.am, "zero_regions", refuse_on_the_second_source)
    with pytest.raises(RuntimeError, match="contour refused"):
        bpy.ops.freeform.tool_regions(radii="2 0.5", resolution=2)
    assert len(calls) == 3
    assert _scene_state() == before


def test_silhouette_of_two_sources_all_or_nothing(modal_ui, monkeypatch):
    _two_sources()
    make("Saddle", saddle_spec())
    for name in ("Torus", "Sphere"):
        bpy.data.objects[name].select_set(True)
    before = _scene_state()
    silhouette = modal_ui.operators.silhouette
    real = silhouette.am.zero_contours
    calls = []

    def refuse_third(fn, tol):
        calls.append(1)
        if len(calls) == 3:
            raise silhouette.limits.WorkBudgetExceeded("test: contour refused")
        return real(fn, tol)

    monkeypatch.setattr(silhouette.am, "zero_contours", refuse_third)
    with pytest.raises(RuntimeError, match="contour refused"):
        bpy.ops.freeform.silhouette(direction='Z')
    assert _scene_state() == before


def test_time_limit_counts_the_whole_stepped_run(modal_ui, monkeypatch):
    """The deadline is fixed when the run starts, not renewed per step."""
    import time

    _two_sources()
    prefs = types.SimpleNamespace(work_budget_mib=1024, time_limit=0.05, samples_per_span=12)
    monkeypatch.setattr(modal_ui.ui.preferences, "get", lambda context=None: prefs)
    before = _scene_state()
    op, context = _stand_in("silhouette"), _Context()
    assert op.invoke(context, _event('NOTHING')) == {'RUNNING_MODAL'}
    time.sleep(0.1)
    outcome = {'RUNNING_MODAL'}
    while outcome == {'RUNNING_MODAL'}:
        outcome = op.modal(context, _event('TIMER'))
    assert outcome == {'CANCELLED'}
    assert any("time limit" in text for kind, text in op.reports if kind == 'ERROR')
    assert _scene_state() == before


def test_to_bezier_in_steps_esc_writes_nothing_and_the_end_equals_execute(modal_ui):
    """To Bézier runs one step per spline: Esc after the first writes nothing; timer
    events to the end give the same Bézier objects as the operator run at once."""
    import numpy as np
    from nurbs_factory import curve_object

    t = np.linspace(0, 1, 10)
    for name, freq in (("WaveA", 6), ("WaveB", 4)):
        ctrl = np.stack([t, 0.2 * np.sin(freq * t), 0.1 * t * t, np.ones_like(t)], axis=-1)
        curve_object(name, [{"type": "NURBS", "ctrl": ctrl, "order": 6, "endpoint": True,
                             "bezier": False, "cyclic": False, "resolution": 16}])
    for ob in bpy.data.objects:
        ob.select_set(ob.name in ("WaveA", "WaveB"))
    before = _scene_state()
    op, context = _stand_in("to_bezier"), _Context()
    assert op.invoke(context, _event('NOTHING')) == {'RUNNING_MODAL'}
    assert op.modal(context, _event('TIMER')) == {'RUNNING_MODAL'}
    assert op.modal(context, _event('ESC', 'PRESS')) == {'CANCELLED'}
    assert _scene_state() == before
    outcome, events = _run_modal_to_the_end(_stand_in("to_bezier"))
    assert outcome == {'FINISHED'} and events == 3   # two splines, then the write
    modal = sorted(ob.name for ob in bpy.data.collections["Freeform"].all_objects)
    assert modal == ["WaveA bezier", "WaveB bezier"]
    for ob in list(bpy.data.collections["Freeform"].all_objects):
        bpy.data.objects.remove(ob)
    assert bpy.ops.freeform.to_bezier(tolerance=1e-3) == {'FINISHED'}
    assert sorted(ob.name for ob in bpy.data.collections["Freeform"].all_objects) == modal


def test_analysis_extras_are_computed_before_anything_is_written(modal_ui, monkeypatch):
    """The trichotomy's region meshes are computed with the analysis, not while writing:
    a refusal in the second source's region meshes leaves no result of the first."""
    _two_sources()
    before = _scene_state()
    extras = modal_ui.operators.analysis_extras
    calls = []
    real = extras.am.region_mesh_data

    def refuse_on_the_second_source(parts):
        calls.append(1)
        if len(calls) > 4:  # the four classes of the first source went through
            raise modal_ui.operators.limits.WorkBudgetExceeded("test: region mesh refused")
        return real(parts)

    monkeypatch.setattr(extras.am, "region_mesh_data", refuse_on_the_second_source)
    with pytest.raises(RuntimeError, match="region mesh refused"):
        bpy.ops.freeform.analyze(property='TRICHOTOMY', resolution_mode='SPAN', resolution=3,
                                 regions=True)
    assert len(calls) == 5
    assert _scene_state() == before
