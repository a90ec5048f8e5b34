"""Dump seeded outputs of the core (and the pure-numpy analysis helpers) to an .npz, and
compare two dumps bit for bit: the check that a restructure changed no behaviour.

    python tools/seeded_outputs.py dump out.npz
    python tools/seeded_outputs.py compare before.npz after.npz

Cases: property surfaces (exact coefficients, grid values, true ranges) on the bundled
samples and seeded random surfaces; zeros, contours, sign regions, bounds/extrema,
intersections, offsets (curves, surfaces, trimmed), trichotomy regions, algebra and
composition on seeded random splines; the analysis sampling and zero-set helpers.
"""
import importlib
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _package_alias():
    """Import the repository as package ``ff`` without running its root __init__ (which
    needs bpy), so that modules using ``..core`` relative imports load outside Blender."""
    import types
    if "ff" not in sys.modules:
        pkg = types.ModuleType("ff")
        pkg.__path__ = [str(ROOT)]
        sys.modules["ff"] = pkg


def _first(*names):
    """The first importable module of ``names`` (old and new homes of one module)."""
    _package_alias()
    for name in names:
        try:
            return importlib.import_module(name)
        except ImportError:
            continue
    raise ImportError(names)


def dump(path):
    import core
    from core import Spline, basis
    solve = _first("core.solve")
    alg = _first("core.algebra")
    props = _first("core.analysis", "core.properties")
    offs = _first("core.offset")
    samples = _first("core.samples")
    from tests.helpers.random_splines import random_spline, random_surface
    out = {}

    def put(key, value):
        if isinstance(value, Spline):
            for a, k in enumerate(value.knots):
                out[f"{key}/knots{a}"] = np.asarray(k)
            out[f"{key}/coefs"] = np.asarray(value.coefs)
            out[f"{key}/rational"] = np.asarray(value.rational)
            return
        if isinstance(value, (list, tuple)):
            out[f"{key}/len"] = np.asarray(len(value))
            for i, v in enumerate(value):
                put(f"{key}/{i}", v)
            return
        if isinstance(value, dict):
            for k in sorted(value):
                put(f"{key}/{k}", value[k])
            return
        if value is None:
            out[f"{key}/none"] = np.asarray(0)
            return
        out[key] = np.asarray(value)

    rng = np.random.default_rng(20240611)
    wavy = samples.wavy_surface()
    pot = samples.teapot()
    surfaces = {"wavy": wavy, "pot0": pot[0], "pot7": pot[7],
                "rand0": random_surface(np.random.default_rng(3)),
                "rand1": random_surface(np.random.default_rng(4), rational=False)}
    us, vs = np.linspace(0, 1, 17), np.linspace(0, 1, 13)

    # property surfaces
    for sname, s in surfaces.items():
        lo_u, hi_u = s.domain[0] if hasattr(s, "domain") else (0, 1)
        for pid in sorted(props.PROPERTIES):
            p = props.build(pid, s)
            ex = p.exact
            put(f"prop/{sname}/{pid}/exact", ex if isinstance(ex, Spline) else None)
            for name, comp in sorted(p.components.items()):
                put(f"prop/{sname}/{pid}/comp/{name}", comp)
            d = s.domain
            gu = d[0][0] + us * (d[0][1] - d[0][0])
            gv = d[1][0] + vs * (d[1][1] - d[1][0])
            vals, undef = p.evaluate_grid(gu, gv)
            put(f"prop/{sname}/{pid}/grid", vals)
            put(f"prop/{sname}/{pid}/undef", undef)
            if sname in ("wavy", "pot0", "rand0"):
                tr = p.true_range(tol=1e-3)
                put(f"prop/{sname}/{pid}/range", [tr.lo, tr.hi, tr.attained_lo, tr.attained_hi,
                                                  np.asarray(tr.attained_lo_at, float),
                                                  np.asarray(tr.attained_hi_at, float),
                                                  tr.tight, tr.bounded, tr.excluded,
                                                  tr.excluded_fraction, tr.excluded_boxes])
        for i, r in enumerate(props.trichotomy_regions(s, areas=(sname == "pot0"))):
            put(f"tri/{sname}/{i}", [r.cls, r.outer, r.holes, r.point, r.area_uv,
                                     r.area if r.area is not None else np.nan])

    # solvers on seeded curves and surfaces
    for i in range(12):
        c = random_spline(rng, 1, dim=1)
        z = solve.zeros(c, 0.1)
        put(f"zeros/{i}", [c, z.roots, z.tangential, z.intervals, z.depth_limited])
        e = solve.extrema(c)
        put(f"extrema/{i}", [e.lo, e.min_value, e.min_at, e.hi, e.max_value, e.max_at,
                             e.converged])
        put(f"bounds/{i}", list(solve.bounds(c)))
    for i in range(6):
        s = random_spline(rng, 2, dim=1, max_order=5, extra=3)
        e = solve.extrema(s)
        put(f"extrema2/{i}", [s, e.lo, e.min_value, e.min_at, e.hi, e.max_value, e.max_at])
        c = solve.contours(s, 0.05)
        put(f"contours/{i}", [c.polylines, c.closed, c.flat_regions, c.singular_points,
                              c.points, c.depth_limited, c.cells])
        r = solve.sign_regions(s, 0.05)
        put(f"regions/{i}", [[x.sign, x.outer, x.holes, x.point, x.area_uv] for x in r])
    for i in range(6):
        a = random_spline(rng, 1, dim=2, orders=[int(rng.integers(2, 6))])
        b = random_spline(rng, 1, dim=2, orders=[int(rng.integers(2, 6))])
        x = solve.intersect(a, b)
        put(f"intersect/{i}", [a, b, x.params, x.points, x.tangential, x.depth_limited])
        x = solve.self_intersections(a)
        put(f"selfx/{i}", [x.params, x.points, x.tangential])
    pc = solve.plane_contours(wavy, (0.0, 0.0, 1.0, -0.2))
    put("plane_contours", [pc.polylines, pc.xyz])

    # algebra
    for i in range(8):
        a = random_spline(rng, 2, dim=3, max_order=4)
        b = random_spline(rng, 2, dim=3, max_order=4)
        put(f"alg/{i}/dot", alg.dot(a, b))
        put(f"alg/{i}/cross", alg.cross(a, b))
        put(f"alg/{i}/normal", alg.normal(a))
        put(f"alg/{i}/add", alg.add(a, b))
        put(f"alg/{i}/du", alg.derivative(a, 0))
        put(f"alg/{i}/elev", alg.elevate(a, 1, 2))
        put(f"alg/{i}/comp", alg.component(a, 0))
        uv = random_spline(rng, 1, dim=2, rational=False, max_order=3)
        uv = Spline(uv.knots, 0.5 + 0.4 * np.tanh(uv.coefs))
        put(f"alg/{i}/compose", alg.compose(a, uv))

    # offsets
    t = np.linspace(0.0, 1.0, 10)
    cubic = Spline(basis.uniform_knots(0.0, 1.0, 4, 10),
                   np.stack([t, 0.3 * np.sin(2 * np.pi * t) + 0.1 * np.cos(5 * t)], axis=1))
    for method in ("refine", "perturb"):
        off, bound = offs.offset(cubic, 0.1, 1e-4, method=method)
        put(f"offset/curve/{method}", [off, bound])
        off, bound = offs.offset(wavy, 0.2, 4e-3, method=method)
        put(f"offset/wavy/{method}", [off, bound])
        off, bound = offs.offset(pot[3], 0.05, 1e-3, method=method)
        put(f"offset/pot3/{method}", [off, bound])
    for k, patch in enumerate(pot):   # collapsed edges (the lid's top) included
        off, bound = offs.offset(patch, 0.05, 1e-3, method=("refine", "perturb")[k % 2])
        put(f"offset/pot/{k}", [off, bound])
    r = np.random.default_rng(7)
    ctrl = np.stack([t[:8] / t[7], 0.25 * np.cos(3 * t[:8]) + 0.05 * r.normal(size=8)], axis=1)
    w = r.uniform(0.6, 1.8, size=8)
    rational = Spline(basis.clamped_knots(0.0, 1.0, 4, [0.2, 0.35, 0.6, 0.8]),
                      np.concatenate([ctrl * w[:, None], w[:, None]], axis=1), True)
    ramp = Spline([np.array([0.0, 0.0, 1.0, 1.0])], np.array([[0.05], [0.15]]))
    for method in ("refine", "perturb"):
        off, bound = offs.offset(rational, ramp, 1e-4, method=method)
        put(f"offset/ramp/{method}", [off, bound])
    loop = Spline(basis.uniform_knots(0.0, 1.0, 4, 10),
                  np.stack([t, 0.3 * np.sin(2 * np.pi * t)], axis=1))
    tr = offs.trimmed_offset(loop, 0.25, 1e-4)
    put("trimmed", list(tr))

    # operator-side pure numpy (moved into core by issue 10)
    sampling = _first("core.analysis.sampling", "ff.operators.analysis_sampling")
    zero_sets = _first("core.analysis.zero_sets", "ff.operators.analysis_zero_sets")
    for sname in ("wavy", "pot0"):
        s = surfaces[sname]
        put(f"samp/{sname}/params", list(sampling.sample_parameters(s, "SPAN", 6)))
        put(f"samp/{sname}/counts", list(sampling.sample_counts(s, "SPLINE", 20)))
        fn = zero_sets.level_function(props.build("GAUSSIAN", s).exact, 0.0)
        tol = zero_sets.contour_tolerance(s)
        c = zero_sets.zero_contours(fn, tol)
        put(f"zs/{sname}/contours", [c.polylines, c.closed])
        put(f"zs/{sname}/size", zero_sets.model_size(s))
    np.savez_compressed(path, **out)
    print(f"{len(out)} arrays -> {path}")


def compare(a, b):
    A, B = np.load(a, allow_pickle=True), np.load(b, allow_pickle=True)
    ka, kb = set(A.files), set(B.files)
    bad = sorted(ka ^ kb)
    for k in sorted(ka & kb):
        x, y = A[k], B[k]
        same = x.dtype == y.dtype and x.shape == y.shape and (
            np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fc" else np.array_equal(x, y))
        if not same:
            bad.append(k)
    print(f"{len(ka & kb)} common arrays, {len(bad)} differ/missing")
    for k in bad[:40]:
        print("  ", k)
    return 1 if bad else 0


if __name__ == "__main__":
    if sys.argv[1] == "dump":
        dump(sys.argv[2])
    else:
        sys.exit(compare(sys.argv[2], sys.argv[3]))
