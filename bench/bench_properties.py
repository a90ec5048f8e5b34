"""Property surfaces: build time and live-update time, with OpenCASCADE beside them.

Surface: the bundled 10×10 bicubic (``core.samples.wavy_surface``). Per property:

- build: ``core.properties.build`` on a fresh surface (fundamental forms and the
  components a live update evaluates), median of runs;
- exact: the exact property spline (common-basis rational) on top of that;
- live: one live update at 128×128 samples = ``evaluate_grid`` + ``colormap.map_values``
  (everything but writing the colours into the Blender mesh), median;
- range: ``true_range(1e-6)`` once;
- OCCT: the same 128×128 grid computed pointwise with ``GeomLProp_SLProps`` (Python loop
  over points, as an add-on would have to), median of a few runs; '-' when cadquery-ocp
  is not installed.

Run: ``.venv/bin/python bench/bench_properties.py [--samples 128] [--repeat 30]``.
"""
import argparse
import time

import numpy as np

from _common import median_ms, occt_slprops  # repository root on sys.path
from core import analysis as properties
from core import colormap, samples


def occt_value(props, pid):
    """One point's value from SLProps (after SetParameters)."""
    props.IsCurvatureDefined()  # OCCT 8.0.1: refreshes the curvature of this point
    if pid in ("GAUSSIAN", "DEVELOPABILITY", "TRICHOTOMY"):
        return props.GaussianCurvature()
    if pid == "MEAN":
        return props.MeanCurvature()
    if pid in ("MAX_CURVATURE", "MIN_RADIUS", "CURVATURE_BOUND", "PSI", "PHI"):
        return max(abs(props.MaxCurvature()), abs(props.MinCurvature()))
    n = props.Normal()
    if pid == "STEEPNESS":
        return np.degrees(np.arccos(min(abs(n.Z()), 1.0)))
    if pid == "NORMAL_CURVATURE_U":
        d1, d2 = props.D1U(), props.D2U()
        return (n.X() * d2.X() + n.Y() * d2.Y() + n.Z() * d2.Z()) / d1.SquareMagnitude()
    if pid == "NORMAL_CURVATURE_V":
        d1, d2 = props.D1V(), props.D2V()
        return (n.X() * d2.X() + n.Y() * d2.Y() + n.Z() * d2.Z()) / d1.SquareMagnitude()
    if pid == "SPEED":
        return (props.D1U().SquareMagnitude() + props.D1V().SquareMagnitude()) ** 0.5
    t = props.DUV()
    if pid == "TWIST":
        return t.Magnitude()
    l12 = n.X() * t.X() + n.Y() * t.Y() + n.Z() * t.Z()
    if pid == "TWIST_NORMAL":
        return l12
    return max(t.SquareMagnitude() - l12 * l12, 0.0) ** 0.5  # TWIST_TANGENT


def occt_grid(props, pid, us, vs):
    out = np.empty((len(us), len(vs)))
    for i, u in enumerate(us):
        for j, v in enumerate(vs):
            props.SetParameters(float(u), float(v))
            out[i, j] = occt_value(props, pid)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=128)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--occt-repeat", type=int, default=3)
    args = parser.parse_args(argv)
    surface = samples.wavy_surface()
    n = args.samples
    us, vs = np.linspace(0, 1, n), np.linspace(0, 1, n)
    occt = occt_slprops(surface, weights=True)
    print(f"surface: 10x10 bicubic (core.samples.wavy_surface), live grid {n}x{n}, "
          f"medians of {args.repeat} (OCCT: {args.occt_repeat})")
    head = (f"{'property':20s} {'build ms':>9s} {'exact ms':>9s} {'live ms':>8s} "
            f"{'(eval':>6s} {'colour)':>7s} {'range ms':>9s} {'OCCT ms':>9s} {'x':>6s}")
    print(head)
    print("-" * len(head))
    lives = []
    for pid in properties.PROPERTIES:
        build = median_ms(lambda: properties.build(pid, samples.wavy_surface()), 5)
        prop = properties.build(pid, surface)
        t = time.perf_counter()
        prop.exact
        exact = 1e3 * (time.perf_counter() - t)
        kind = prop.kind
        prop.evaluate_grid(us, vs)  # basis matrices cached from here on (same samples)
        holder = {}

        def live():
            values, undefined = prop.evaluate_grid(us, vs)
            holder["c"] = colormap.map_values(values, undefined, kind)

        live_ms = median_ms(live, args.repeat)
        eval_ms = median_ms(lambda: prop.evaluate_grid(us, vs), args.repeat)
        values, undefined = prop.evaluate_grid(us, vs)
        colour_ms = median_ms(lambda: colormap.map_values(values, undefined, kind), args.repeat)
        t = time.perf_counter()
        prop.true_range(1e-6)
        range_ms = 1e3 * (time.perf_counter() - t)
        if occt is not None:
            occt_ms = median_ms(lambda: occt_grid(occt, pid, us, vs), args.occt_repeat)
            occt_txt, ratio = f"{occt_ms:9.1f}", f"{occt_ms / eval_ms:5.0f}x"
        else:
            occt_txt, ratio = f"{'-':>9s}", ""
        lives.append(live_ms)
        print(f"{pid:20s} {build:9.2f} {exact:9.1f} {live_ms:8.2f} {eval_ms:6.2f} "
              f"{colour_ms:7.2f} {range_ms:9.1f} {occt_txt} {ratio:>6s}")
    print("-" * len(head))
    print(f"live update (eval + colour), median over properties: {np.median(lives):.2f} ms, "
          f"worst {max(lives):.2f} ms (target: < 16 ms including the Blender mesh write)")
    first = 1e3 * min(_first_call() for _ in range(1))
    print(f"first property on a fresh surface, cold caches (build + first live update): "
          f"{first:.1f} ms")


def _first_call():
    surface = samples.wavy_surface()
    t = time.perf_counter()
    prop = properties.build("GAUSSIAN", surface)
    values, undefined = prop.evaluate_grid(np.linspace(0, 1, 128), np.linspace(0, 1, 128))
    colormap.map_values(values, undefined, prop.kind)
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
