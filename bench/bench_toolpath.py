"""Benchmark of adaptive-isocurve toolpaths (core/toolpath, thesis 5.2.1, Alg. 5.1):
sub-isocurve counts, total lengths and median times against the author's C library
(issue 11 figures, this machine), and the uniform complete isocurves with the same proven
guarantee (Fig. 5.1/5.2's claim, measured).

Wavy 8x8 bicubic (control points (x_i, y_j, 0.3 sin(5 x_i) cos(4 y_j)), clamped uniform
knots): delta = 0.01: C library 240 curves of constant u (length 188.9) / 231 of constant
v (198.3) in 10.5 ms; delta = 0.05: 50 / 42 in 2 ms. Teapot rim and body (first 12
patches, each on its own) at delta = 0.05: 924 curves along the profile (length 765) /
340 around (935), in 15 / 5 ms. Target: no more curves and length, within 2x the time.
The teapot patches each get their own isocurve set (not one merged surface), computed in
one batched call (``adaptive_isocurves_batch``: one recursion for the 12 patches, each
result equal to its lone call bit for bit); the lone calls one by one are timed beside it.

The whole teapot (all 32 patches, r = 0.1, delta = 0.05) finishing end to end with the
manufacturing offset Ô (offsets, Ô and the shaft check on the model mesh, ordering,
G-code text): target < 5 s.

Usage: python bench/bench_toolpath.py [--repeat N] [--teapot-repeat N] [--isocurves-only]
"""
import argparse
import os
import time

import _common  # noqa: F401  (puts the repository root on sys.path)
import numpy as np
from _common import median_ms

from core import samples
from core.toolpath import (adaptive_isocurves, adaptive_isocurves_batch, finishing_passes,
                           gcode, order_passes, uniform_isocurves)
from tests.helpers.toolpath_surfaces import teapot_body, wavy_issue

# (label, C curves, C length, C ms); constant u = our direction 'v' (curves run along v)
PEER = {("wavy", 0.01, "v"): (240, 188.9, 10.5), ("wavy", 0.01, "u"): (231, 198.3, 10.5),
        ("wavy", 0.05, "v"): (50, None, 2.0), ("wavy", 0.05, "u"): (42, None, 2.0),
        ("teapot12", 0.05, "u"): (924, 765.0, 15.0), ("teapot12", 0.05, "v"): (340, 935.0, 5.0)}


def run_set(surfaces, delta, direction, batched=True):
    """Each surface its own isocurve set: one batched call, or lone calls one by one."""
    results = adaptive_isocurves_batch(surfaces, delta, direction) if batched else \
        [adaptive_isocurves(s, delta, direction) for s in surfaces]
    return (sum(len(r) for r in results), sum(r.total_length for r in results),
            max(r.max_spacing for r in results))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--teapot-repeat", type=int, default=3)
    parser.add_argument("--isocurves-only", action="store_true",
                        help="skip the whole-teapot finishing run")
    args = parser.parse_args()
    if not args.isocurves_only:
        whole_teapot(args.teapot_repeat)
    cases = {"wavy": [wavy_issue()], "teapot12": samples.teapot()[:12]}
    print(f"{'case':10} {'delta':>6} {'run':>4} {'curves':>7} {'length':>8} {'ms':>7}   "
          f"{'C: curves':>9} {'length':>7} {'ms':>5}   uniform curves / length (ratio)")
    for (name, delta, direction), (pc, pl, pms) in PEER.items():
        surfaces = cases[name]
        count, length, spacing = run_set(surfaces, delta, direction)
        assert spacing <= delta
        ms = median_ms(lambda: run_set(surfaces, delta, direction), args.repeat)
        lone = ""
        if len(surfaces) > 1:
            lone_ms = median_ms(lambda: run_set(surfaces, delta, direction, False), args.repeat)
            lone = f" (batched; one by one {lone_ms:.1f})"
        uni = [uniform_isocurves(s, delta, direction) for s in surfaces]
        ucount, ulength = sum(u[0] for u in uni), sum(u[1] for u in uni)
        print(f"{name:10} {delta:6.2f} {direction:>4} {count:7d} {length:8.1f} {ms:7.1f}   "
              f"{pc:9d} {pl if pl else float('nan'):7.1f} {pms:5.1f}   "
              f"{ucount} / {ulength:.1f} ({ulength / length:.2f}x){lone}")
    body = teapot_body()
    for direction in "uv":
        r = adaptive_isocurves(body, 0.05, direction)
        ms = median_ms(lambda: adaptive_isocurves(body, 0.05, direction), args.repeat)
        print(f"teapot body as one closed C0 surface, run {direction}: {len(r)} curves, "
              f"length {r.total_length:.1f}, {ms:.1f} ms, closed={r.closed}")
    wavy = wavy_issue()
    r = adaptive_isocurves(wavy, 0.01, "u")
    ms = median_ms(lambda: [c.curve for c in adaptive_isocurves(wavy, 0.01, "u")], 5)
    print(f"wavy 0.01 u with every exact .curve Spline built: {ms:.1f} ms")


def whole_teapot(repeat, target_s=5.0):
    """The whole teapot finishing end to end with Ô (issue 11 target: under 5 s)."""
    patches = samples.teapot()
    stages = {}

    def run():
        t0 = time.perf_counter()
        passes, info = finishing_passes(patches, 0.1, spacing=0.05, side="normal",
                                        manufacturing=False)
        t1 = time.perf_counter()
        passes, info = finishing_passes(patches, 0.1, spacing=0.05, side="normal")
        t2 = time.perf_counter()
        tp = order_passes(passes, info)
        text = gcode(tp)
        t3 = time.perf_counter()
        stages.setdefault("passes without Ô", []).append(t1 - t0)
        stages.setdefault("passes with Ô", []).append(t2 - t1)
        stages.setdefault("order + G-code", []).append(t3 - t2)
        return tp, info, text

    for _ in range(repeat):
        tp, info, text = run()
    total = np.median(stages["passes with Ô"]) + np.median(stages["order + G-code"])
    print(f"whole teapot, 32 patches, r 0.1, δ 0.05, with Ô: median {total:.2f} s end to end "
          f"(target < {target_s:g} s{'' if total < target_s else ': missed'}); "
          + ", ".join(f"{k} {np.median(v):.2f} s" for k, v in stages.items()))
    print(f"  {len([m for m in tp.moves if m.kind == 'cut'])} cuts, cutting "
          f"{tp.length('cut'):.1f}, {tp.retracts} retracts, {len(text.splitlines())} "
          f"G-code lines; Ô removed {info['removed_length']:.1f}; unreachable "
          f"{100 * info['unreachable_share']:.1f}% of the area; clear of every patch to "
          f"r - {info['clearance_bound']:.2g} (mesh ε {info['mesh_bound']:.2g}); load "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
