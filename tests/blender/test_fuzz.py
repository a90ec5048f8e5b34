"""Seeded fuzz test (issue 14): random Blender NURBS objects, as a new user might make
them, through ``analyze`` (every property in turn), ``offset``, ``silhouette`` and
``to_bezier`` on every curve (and every tenth other object), ``offset`` on every second,
``tool_regions`` and ``toolpath`` on every fourth and ``paper_layout`` on every fifth
object (``EVERY``). Fails on any crash (an uncaught exception: Blender's "Python:
Traceback"), hang (a run past the per-run limit), run past its time limit by more than
``OVERRUN_SECONDS`` (a step that does not tick the work budget), NaN or inf in a result,
a changed source, or an object outside the "Freeform" collection touched.

The objects: every endpoint/bezier/cyclic combination and order (``nurbs_factory``),
one surface in three gentle (as a user models it) and the rest folded and wrinkled,
weights 1e-4..1e4, poles (a row collapsed to a point), duplicated and all-equal points,
collinear nets, coordinates scaled by 1e6 and 1e-6, negative object scale, POLY and
BEZIER curve splines (planar or 3-D) and POLY splines inside surface objects, empty
objects and a mesh selected by mistake. The parameters are chosen per object from its
size: offsets mostly at a distance and tolerance a user would pick (so that most sound
objects finish), one in five at the extremes (for the refusals). Runs go under a 256 MiB
work budget and a 0.25 s time limit (0.5 s for offsets, tool regions and toolpaths, ``TIME_LIMIT``;
the add-on preferences): nearly all the test's time is runs that stop at their limit, so
the limit sets the test's length. The per-run limit that counts as a hang is 20 s.

Each object draws from its own generator (seed ``(SEED, index)``), so one object can be
run alone: ``FREEFORM_FUZZ_ONLY="108 120"``; ``FREEFORM_FUZZ_LOG=1`` prints every run and
the stack of a run still going ``OVERRUN_SECONDS`` past its limit (where it does not
tick).

Counts per operator (runs, finished, clean refusals, crashes, hangs), the process's peak
resident memory and the run that raised it most (``resource.getrusage``), the longest run
and the worst overrun of a time limit are printed (``pytest -s``).
"""
import faulthandler
import gc
import os
import re
import signal
import sys
import time
import resource
import types

import bpy
import numpy as np
import pytest

import nurbs_factory as nf

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SEED = 14
OBJECTS = int(os.environ.get("FREEFORM_FUZZ_OBJECTS", 300))  # fewer for a quick look
ONLY = [int(i) for i in os.environ.get("FREEFORM_FUZZ_ONLY", "").split()]
# the heaviest operators on every n-th object only (offsets; contours and area meshes;
# offsets, passes and a stock simulation; strips and sheets): each still runs on more
# objects than in the 130-object test (130, 44, 44, 33 runs)
EVERY = {"offset": 2, "tool_regions": 4, "toolpath": 4, "paper_layout": 5}
HANG_SECONDS = 20
# the work budget's time limit per run: 0.25 s, 0.5 s for an offset (its refinement and
# self-intersection test), tool regions (contours, then area meshes) and a toolpath
# (offsets, Ô's clearance mesh, links), the longest sound runs
TIME_LIMIT_DEFAULT = 0.25
TIME_LIMIT = {"offset": 0.5, "tool_regions": 0.5, "toolpath": 0.5}
# a run may end this long after its time limit (the last step before a tick, and the
# writing of the results, which is not budgeted): the worst seen was +0.74 s at a load
# of 7 on 2 cores; a step without ticks ran 4-18 s past it
OVERRUN_SECONDS = 1.5
OPERATORS = ("analyze", "offset", "tool_regions", "silhouette", "to_bezier", "paper_layout",
             "toolpath")
if os.environ.get("FREEFORM_FUZZ_OPS"):  # e.g. "offset toolpath": a quicker look at a few
    OPERATORS = tuple(os.environ["FREEFORM_FUZZ_OPS"].split())


class _Hang(BaseException):
    """Raised by the alarm: a run past HANG_SECONDS (BaseException: no handler eats it)."""


def _where(traceback_text):
    """The innermost extension frame of a traceback in an operator's error text."""
    frames = re.findall(r'File "([^"]+)", line (\d+), in (\S+)', traceback_text)
    ours = [f for f in frames if "site-packages" not in f[0]
            and os.sep + "tests" + os.sep not in f[0]] or frames
    if not ours:
        return ""
    return "(at " + " < ".join(f"{os.path.relpath(path, ROOT)}:{line} in {name}"
                               for path, line, name in ours[:-4:-1]) + ")"


def _alarm(signum, frame):
    raise _Hang()


# ------------------------------------------------------------------ random objects
def _direction(rng):
    """(n, order, endpoint, bezier, cyclic), valid for Blender, small enough to keep the
    whole test within a minute or two (orders 2-5, at most order + 3 points). Order 2
    and the Bezier flag (C0 joints: a crease, which an offset refuses) are drawn less
    often than the smooth cases, so that most sound objects can be offset."""
    while True:
        k = int(rng.choice([2, 3, 4, 5], p=[0.1, 0.3, 0.4, 0.2]))
        n = int(rng.integers(k, k + 4))
        flags = bool(rng.random() < 0.5), bool(rng.random() < 0.2), bool(rng.random() < 0.3)
        if nf.blender_valid(n, k, flags[1], flags[2], flags[0]):
            return (n, k) + flags


def _surface_spec(rng):
    du, dv = _direction(rng), _direction(rng)
    u, v = np.meshgrid(np.linspace(0, 1, du[0]), np.linspace(0, 1, dv[0]), indexing="ij")
    # one surface in three is gentle (heights a tenth, no sideways noise: a surface a
    # user models, on which offsets, tool regions, toolpaths and layouts can finish within
    # the time limit); the rest fold and wrinkle
    rough = 1.0 if rng.random() < 2 / 3 else 0.1
    xyz = np.stack([u, v, 0.3 * rough * rng.normal(0, 1, u.shape)], axis=-1)
    xyz = 10.0 ** rng.uniform(-1, 1) * (xyz + rng.normal(0, 0.3, xyz.shape) * (rough == 1.0))
    w = np.ones(u.shape + (1,)) if rng.random() < 0.5 else rng.uniform(0.3, 3.0, u.shape + (1,))
    return {"ctrl": np.concatenate([xyz, w], axis=-1), "order": (du[1], dv[1]),
            "endpoint": (du[2], dv[2]), "bezier": (du[3], dv[3]), "cyclic": (du[4], dv[4]),
            "resolution": (2, 2)}


def _mutate(rng, spec):
    ctrl = spec["ctrl"]
    kind = rng.integers(0, 13)
    if kind == 0:
        ctrl[..., :3] = ctrl[0, 0, :3]                              # all equal
    elif kind == 1:
        t = rng.random(ctrl.shape[:2])[..., None]
        ctrl[..., :3] = t * rng.normal(0, 1, 3)                     # collinear net
    elif kind == 2:
        ctrl[:, -1, :3] = ctrl[:, -1, :3].mean(axis=0)              # a pole (collapsed row)
    elif kind == 3:
        ctrl[1:2] = ctrl[0:1]                                       # duplicated row
    elif kind == 4:
        ctrl[..., 3] = 10.0 ** rng.uniform(-4, 4, ctrl.shape[:2])  # extreme weights
    elif kind == 5:
        ctrl[..., :3] *= 10.0 ** rng.choice([-6, 6])                # tiny or huge
    elif kind == 6:
        ctrl[0, 0, :3] = ctrl[0, 1, :3]                             # duplicate point
    return spec                                                     # 7..12: as drawn


def _make_object(rng, index):
    """A random object (and sometimes a bystander selected with it); returns the list to
    select."""
    name = f"Fuzz{index}"
    roll = rng.random()
    if roll < 0.06:
        ob = bpy.data.objects.new(name, None)                       # an empty
        bpy.context.scene.collection.objects.link(ob)
        return [ob]
    if roll < 0.12:
        ob = bpy.data.objects.new(name, bpy.data.meshes.new(name))  # a mesh, by mistake
        bpy.context.scene.collection.objects.link(ob)
        return [ob]
    if roll < 0.24:
        specs = [nf.random_curve_spec(rng) for _ in range(rng.integers(1, 3))]
        if rng.random() < 0.6:  # planar (as a planar offset needs), else a 3-D curve
            for spec in specs:
                (spec["triples"] if "triples" in spec else spec["ctrl"])[..., 2] = 0.0
        ob = nf.curve_object(name, specs, dimensions=str(rng.choice(['2D', '3D'])))
    else:
        specs = [_mutate(rng, _surface_spec(rng)) for _ in range(rng.integers(1, 3))]
        ob = nf.surface_object(name, specs)
        if rng.random() < 0.1:                                      # a POLY spline inside
            poly = ob.data.splines.new('POLY')
            poly.points.add(2)
            poly.points.foreach_set("co", rng.normal(0, 1, 12).astype(np.float32))
    if rng.random() < 0.15:
        ob.scale = (-1.0, 1.0, 1.0)                                  # negative scale
        bpy.context.view_layer.update()                              # matrix_world follows
    objects = [ob]
    if rng.random() < 0.1:
        mesh = bpy.data.objects.new(name + " mesh", bpy.data.meshes.new(name + " mesh"))
        bpy.context.scene.collection.objects.link(mesh)
        objects.append(mesh)
    return objects


def _size(objects):
    sizes = []
    for ob in objects:
        if ob.type in {'SURFACE', 'CURVE'}:
            for sp in ob.data.splines:
                pts = [tuple(p.co)[:3] for p in sp.points] or \
                    [tuple(p.co) for p in sp.bezier_points]
                if pts:
                    pts = np.asarray(pts, dtype=float)
                    sizes.append(float(np.ptp(pts, axis=0).max()))
    size = max(sizes, default=1.0)
    return size if np.isfinite(size) and size > 0 else 1.0


# ------------------------------------------------------------------ state checks
def _fingerprint(ob):
    out = [ob.name, ob.type, tuple(round(x, 12) for row in ob.matrix_world for x in row)]
    if ob.type in {'SURFACE', 'CURVE'}:
        for sp in ob.data.splines:
            co = [tuple(p.co) for p in sp.points] + \
                [tuple(p.co) + tuple(p.handle_left) + tuple(p.handle_right)
                 for p in sp.bezier_points]
            out.append((sp.type, sp.order_u, sp.order_v, sp.use_cyclic_u, sp.use_cyclic_v,
                        sp.use_endpoint_u, sp.use_bezier_u, tuple(co)))
    elif ob.type == 'MESH':
        out.append(len(ob.data.vertices))
    return tuple(out)


def _outside_freeform():
    freeform = bpy.data.collections.get("Freeform")
    inside = set(freeform.all_objects.keys()) if freeform is not None else set()
    return {ob.name: _fingerprint(ob) for ob in bpy.data.objects if ob.name not in inside}


# ±inf when a range is unbounded; a strip's twist is inf where its ruling normal vanishes
# (core.layout.twist: unbounded, drawn magenta)
UNBOUNDED_KEYS = ("freeform_range", "freeform_enclosure")
ALWAYS_UNBOUNDED_KEYS = ("freeform_twist",)


def _non_finite(ob):
    """What in a result object holds NaN (or inf, but in a range reported unbounded), or
    None."""
    unbounded = not ob.get("freeform_range_bounded", True)
    for key in ob.keys():
        value = ob[key]
        values = value.to_list() if hasattr(value, "to_list") else [value]
        flat = [v for v in np.asarray(values, dtype=object).ravel() if isinstance(v, float)]
        if any(np.isnan(v) for v in flat):
            return f"{ob.name}[{key!r}] holds NaN"
        if any(np.isinf(v) for v in flat) and not (unbounded and key in UNBOUNDED_KEYS) \
                and key not in ALWAYS_UNBOUNDED_KEYS:
            return f"{ob.name}[{key!r}] holds inf"
    if ob.type == 'MESH':
        co = np.empty(len(ob.data.vertices) * 3, dtype=np.float32)
        ob.data.vertices.foreach_get("co", co)
        if not np.all(np.isfinite(co)):
            return f"{ob.name}: non-finite vertex"
        for attr in ob.data.attributes:
            if attr.data_type == 'FLOAT' and len(attr.data):
                vals = np.empty(len(attr.data), dtype=np.float32)
                attr.data.foreach_get("value", vals)
                if not np.all(np.isfinite(vals)):
                    return f"{ob.name}: non-finite attribute {attr.name}"
    if ob.type in {'SURFACE', 'CURVE'}:
        for sp in ob.data.splines:
            co = np.empty(len(sp.points) * 4, dtype=np.float32)
            sp.points.foreach_get("co", co)
            if not np.all(np.isfinite(co)):
                return f"{ob.name}: non-finite control point"
    return None


def _clear_scene():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob)
    for pool in (bpy.data.curves, bpy.data.meshes, bpy.data.materials):
        for block in list(pool):
            if block.users == 0:
                pool.remove(block)


# ------------------------------------------------------------------ the runs
def _calls(rng, index, size):
    from freeform.core.analysis import PROPERTIES

    props = list(PROPERTIES)
    # offsets: mostly a distance and tolerance a user would pick for the object's size
    # (a few % of it, 1e-3..1e-1.5 of it), one run in five at the extremes (a distance of
    # 30 %, tolerance 1e-4 of the size) for the refusals
    extreme = rng.random() < 0.2
    tol = float(size * 10.0 ** (rng.uniform(-4, -3) if extreme else rng.uniform(-3, -1.5)))
    distance = float(size * (rng.choice([-0.3, 0.3]) if extreme else rng.choice([-0.05, 0.02])))
    return {
        "analyze": lambda: bpy.ops.freeform.analyze(
            property=props[index % len(props)], resolution=int(rng.integers(1, 4)),
            range_mode=str(rng.choice(['AUTO', 'TRUE']))),
        "offset": lambda: bpy.ops.freeform.offset(
            distance=distance, tolerance=tol,
            method=str(rng.choice(['REFINE', 'PERTURB'])), trim=bool(rng.random() < 0.5)),
        "tool_regions": lambda: bpy.ops.freeform.tool_regions(
            radii=" ".join(f"{size * r:.6g}" for r in (0.5, 0.1)), resolution=2),
        "silhouette": lambda: bpy.ops.freeform.silhouette(
            direction=str(rng.choice(['X', 'Y', 'Z']))),
        "to_bezier": lambda: bpy.ops.freeform.to_bezier(
            tolerance=float(size * 10.0 ** rng.uniform(-4, -1.5))),
        "paper_layout": lambda: bpy.ops.freeform.paper_layout(
            tolerance=float(size * 10.0 ** rng.uniform(-3, -1)),
            direction=str(rng.choice(['U', 'V', 'AUTO'])), tabs=bool(rng.random() < 0.5)),
        "toolpath": lambda: bpy.ops.freeform.toolpath(
            tool_radius=float(size * 0.05), spacing=float(size * rng.choice([0.1, 0.25])),
            chord_tolerance=float(size * 1e-3), direction=str(rng.choice(['AUTO', 'U', 'V'])),
            offset_tolerance=float(size * 10.0 ** rng.uniform(-2.5, -1.5)),
            simulate=bool(rng.random() < 0.2), sim_cell=float(size / 64),
            roughing=bool(rng.random() < 0.2), stepdown=float(size * 0.2)),
    }


@pytest.fixture
def fuzz_budget(freeform, monkeypatch):
    prefs = types.SimpleNamespace(work_budget_mib=256, time_limit=1.0, samples_per_span=12)
    monkeypatch.setattr(freeform.ui.preferences, "get", lambda context=None: prefs)
    return prefs


def test_fuzz_operators(freeform, fuzz_budget, capsys):
    counts = {op: dict(runs=0, finished=0, refused=0, crashes=0, hangs=0)
              for op in OPERATORS}
    problems = []
    worst = (0, "")
    slowest = (0.0, "")
    overrun = (-np.inf, "")
    previous = signal.signal(signal.SIGALRM, _alarm)
    # the longest garbage collection during the runs is printed: an overrun of a time
    # limit that is the test process's collector (the suite's heap), not an operator
    pauses = [0.0, 0.0]  # the longest collection (s), the current one's start

    def _timed_collection(phase, info):
        if phase == "start":
            pauses[1] = time.perf_counter()
        else:
            pauses[0] = max(pauses[0], time.perf_counter() - pauses[1])

    gc.callbacks.append(_timed_collection)
    started = time.perf_counter()
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    try:
        for index in ONLY or range(OBJECTS):
            rng = np.random.default_rng((SEED, index))
            _clear_scene()
            selected = _make_object(rng, index)
            size = _size(selected)
            calls = _calls(rng, index, size)
            for op in OPERATORS:
                if index % EVERY.get(op, 1):
                    continue
                if op == "to_bezier" and index % 10 and \
                        not any(ob.type == 'CURVE' for ob in selected):
                    continue  # curves, and one object in ten of the others (the poll)
                for ob in bpy.context.scene.objects:
                    if ob is not None and ob not in selected:
                        ob.select_set(False)
                for ob in selected:
                    ob.select_set(True)
                bpy.context.view_layer.objects.active = selected[0]
                limit = fuzz_budget.time_limit = TIME_LIMIT.get(op, TIME_LIMIT_DEFAULT)
                before = _outside_freeform()
                count = counts[op]
                count["runs"] += 1
                hangs_before = count["hangs"]
                label = f"object {index} {op}"
                rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                t0 = time.perf_counter()
                signal.alarm(HANG_SECONDS)
                if os.environ.get("FREEFORM_FUZZ_LOG"):  # where a run does not tick
                    print(f"fuzz: start {label}", file=sys.__stderr__, flush=True)
                    faulthandler.dump_traceback_later(limit + OVERRUN_SECONDS, repeat=True,
                                                      file=sys.__stderr__)
                try:
                    calls[op]()
                    count["finished"] += 1
                except _Hang:
                    count["hangs"] += 1
                    problems.append(f"{label}: hang (> {HANG_SECONDS} s)")
                except RuntimeError as error:
                    text = str(error)
                    if "_Hang" in text:  # the alarm went off inside the operator
                        where = _where(text)
                        count["hangs"] += 1
                        problems.append(f"{label}: hang (> {HANG_SECONDS} s) {where}")
                    elif "Traceback" in text or "Python:" in text:
                        count["crashes"] += 1
                        lines = [x for x in text.strip().splitlines()
                                 if x.strip() and not x.startswith("Location:")]
                        problems.append(f"{label}: crash: {lines[-1] if lines else text} "
                                        f"{_where(text)}")
                    else:
                        count["refused"] += 1
                        if os.environ.get("FREEFORM_FUZZ_LOG"):
                            print(f"fuzz-refusal: {op}: {text.strip()[:160]}",
                                  file=sys.__stderr__, flush=True)
                except Exception as error:  # noqa: BLE001 (a crash, whatever it is)
                    count["crashes"] += 1
                    problems.append(f"{label}: crash: {type(error).__name__}: {error}")
                finally:
                    signal.alarm(0)
                    faulthandler.cancel_dump_traceback_later()
                took = time.perf_counter() - t0
                if os.environ.get("FREEFORM_FUZZ_LOG"):
                    print(f"fuzz: {label} {selected[0].type} {took:.2f} s "
                          f"{counts[op]}", file=sys.__stderr__, flush=True)
                if took > slowest[0]:
                    slowest = (took, label)
                if took - limit > overrun[0]:
                    overrun = (took - limit, label)
                if took > limit + OVERRUN_SECONDS and count["hangs"] == hangs_before:
                    problems.append(f"{label}: ran {took:.2f} s under a time limit of "
                                    f"{limit:g} s (past it by more than {OVERRUN_SECONDS:g} s)")
                grew = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss
                if grew > worst[0]:
                    worst = (grew, label)
                after = _outside_freeform()
                if after != before:
                    changed = sorted(set(before) ^ set(after)) or \
                        sorted(k for k in before if before[k] != after.get(k))
                    problems.append(f"{label}: touched outside Freeform: {changed[:3]}")
                freeform_collection = bpy.data.collections.get("Freeform")
                for ob in (freeform_collection.all_objects if freeform_collection else ()):
                    bad = _non_finite(ob)
                    if bad:
                        problems.append(f"{label}: {bad}")
            capsys.readouterr()  # the operators' own reports: keep the log small
            if index % 20 == 19:
                with capsys.disabled():
                    print(f"fuzz: {index + 1} objects, {time.perf_counter() - started:.0f} s",
                          flush=True)
    finally:
        signal.signal(signal.SIGALRM, previous)
        gc.callbacks.remove(_timed_collection)
    seconds = time.perf_counter() - started
    now = resource.getrusage(resource.RUSAGE_SELF)
    cpu = now.ru_utime + now.ru_stime - cpu.ru_utime - cpu.ru_stime
    with capsys.disabled():
        # the CPU time says how loaded the machine was (the time limits are wall time)
        print(f"\nfuzz: seed {SEED}, {len(ONLY) or OBJECTS} objects, {seconds:.0f} s "
              f"({cpu:.0f} s CPU, load average {os.getloadavg()[0]:.1f})")
        print(f"{'operator':<14}{'runs':>6}{'finished':>10}{'refused':>9}{'crashes':>9}"
              f"{'hangs':>7}")
        for op, c in counts.items():
            print(f"{op:<14}{c['runs']:>6}{c['finished']:>10}{c['refused']:>9}"
                  f"{c['crashes']:>9}{c['hangs']:>7}")
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"peak RSS of the process {peak:.0f} MiB; the largest rise in one run "
              f"{worst[0] / 1024:.0f} MiB ({worst[1] or 'none'})")
        print(f"longest run {slowest[0]:.2f} s ({slowest[1] or 'none'}); the worst overrun "
              f"of a time limit {overrun[0]:+.2f} s ({overrun[1] or 'none'}), "
              f"{OVERRUN_SECONDS:g} s allowed; the longest garbage collection "
              f"{pauses[0] * 1e3:.0f} ms")
    assert not problems, "\n".join(problems[:30])
    # the runs do real work
    assert sum(c["finished"] for c in counts.values()) > (len(ONLY) or OBJECTS)
