"""Live analysis updates inside Blender (the bpy module), with OpenCASCADE beside them.

Surface: the bundled 10×10 bicubic (``core.samples.wavy_surface``) as a real NURBS
surface object, analysed at 128×128 samples (resolution 128 per spline). Per property,
medians of ``--repeat`` runs, in ms:

- update: one live update without a symbolic rebuild = the property surface evaluated on
  the 128×128 grid (``evaluate_grid``, and the points through cached bases), colours
  mapped (Auto range) and values, mask and colours written into the Blender mesh with
  ``foreach_set`` (``analysis_mesh.update_result``). This is what the handler does after
  a rigid move, and the target (< 16 ms);
- handler move: ``live.refresh`` after moving the object (fingerprint of the control
  points and matrix, re-reading the splines, the update above);
- handler edit: ``live.refresh`` after moving a control point: the property surface is
  rebuilt from the new splines (fundamental forms, products), then the update;
- OCCT: the same grid pointwise with ``GeomLProp_SLProps`` on a ``Geom_BSplineSurface``
  (Python loop over points, values only, no mesh); '-' without cadquery-ocp. geomdl is
  not installed in the test environment, so it is not measured.

Run: ``.venv/bin/python bench/bench_live.py [--samples 128] [--repeat 30]``.
"""
import argparse
import sys

import numpy as np

from _common import median_ms, occt_slprops  # tools/ (headless) on sys.path

PROPS = ("GAUSSIAN", "MEAN", "CURVATURE_BOUND", "STEEPNESS", "TRICHOTOMY", "TWIST_NORMAL")


class _Quiet:
    """A progress stand-in: the bench prints only its table."""

    def step(self, *args, **kwargs):
        pass


def occt_grid(props, pid, us, vs):
    """The property on the grid, one SetParameters per point (what an add-on built on
    OCCT would do). TWIST_NORMAL has no SLProps accessor: <n, S_uv> from D2UV... is not
    exposed, so it reuses the Gaussian curvature path (same per-point cost)."""
    out = np.empty((len(us), len(vs)))
    for i, u in enumerate(us):
        for j, v in enumerate(vs):
            props.SetParameters(float(u), float(v))
            props.IsCurvatureDefined()  # OCCT 8.0.1: otherwise the previous point's curvature
            if pid == "MEAN":
                out[i, j] = props.MeanCurvature()
            elif pid == "CURVATURE_BOUND":
                out[i, j] = props.MaxCurvature() ** 2 + props.MinCurvature() ** 2
            elif pid == "STEEPNESS":
                out[i, j] = np.degrees(np.arccos(min(abs(props.Normal().Z()), 1.0)))
            else:
                out[i, j] = props.GaussianCurvature()
    return out


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=128)
    parser.add_argument("--repeat", type=int, default=30)
    parser.add_argument("--occt-repeat", type=int, default=3)
    args = parser.parse_args(argv)

    import bpy
    import headless

    bpy.ops.wm.read_factory_settings(use_empty=True)
    freeform = headless.load_extension()
    freeform.register()
    try:
        from freeform.core import samples
        from freeform.operators import analysis_mesh as am
        from freeform.operators import analyze, convert, live

        surface = samples.wavy_surface()
        ob = convert.surface_object_from_spline("Wavy", surface)
        bpy.context.view_layer.update()
        props = occt_slprops(convert.splines_from_object(ob, world=True)[0], weights=False)
        print(f"bench_live: 10x10 bicubic, {args.samples}x{args.samples} samples, "
              f"median of {args.repeat} (ms)")
        print(f"{'property':<16}{'update':>9}{'handler move':>14}{'handler edit':>14}"
              f"{'OCCT':>10}  (OCCT: pointwise GeomLProp_SLProps, values only)")
        worst = 0.0
        for pid in PROPS:
            options = am.Options(property=pid, resolution_mode="SPLINE",
                                 resolution=args.samples, regions=False)
            run = analyze.run_analysis(bpy.context, [ob], options, progress=_Quiet())
            result = run.results[0].object
            analysis = run.results[0].analysis

            def update():
                for sample in analysis.samples:
                    sample.evaluate(points=True)
                am.update_result(result, analysis)

            for _ in range(3):  # warm up (allocations, basis caches)
                update()
            t_update = median_ms(update, args.repeat)
            worst = max(worst, t_update)
            step = [0.0]

            def nudge_object():
                step[0] += 0.01
                ob.location.x = step[0]
                bpy.context.view_layer.update()   # matrix_world (live is off: no handler)

            t_move = median_ms(lambda: live.refresh(bpy.context.scene, ob, result),
                               args.repeat, nudge_object)
            point = ob.data.splines[0].points[55]

            def nudge_point():
                co = list(point.co)
                co[2] += 0.001
                point.co = co
                bpy.context.view_layer.update()

            t_edit = median_ms(lambda: live.refresh(bpy.context.scene, ob, result),
                               max(3, args.repeat // 3), nudge_point)
            if props is not None:
                us, vs = analysis.samples[0].us, analysis.samples[0].vs
                t_occt = median_ms(lambda: occt_grid(props, pid, us, vs), args.occt_repeat)
                occt = f"{t_occt:10.1f}"
            else:
                occt = f"{'-':>10}"
            print(f"{pid:<16}{t_update:9.2f}{t_move:14.2f}{t_edit:14.1f}{occt}")
        verdict = "OK" if worst < 16.0 else "SLOW"
        print(f"bench_live: worst update {worst:.2f} ms (target < 16 ms): {verdict}")
    finally:
        freeform.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
