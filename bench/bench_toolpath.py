"""Benchmark of adaptive-isocurve toolpaths (core/toolpath, thesis 5.2.1, Alg. 5.1):
sub-isocurve counts, total lengths and median times against the author's C library
(issue 11 figures, this machine), and the uniform complete isocurves with the same proven
guarantee (Fig. 5.1/5.2's claim, measured).

Wavy 8x8 bicubic (control points (x_i, y_j, 0.3 sin(5 x_i) cos(4 y_j)), clamped uniform
knots): delta = 0.01: C library 240 curves of constant u (length 188.9) / 231 of constant
v (198.3) in 10.5 ms; delta = 0.05: 50 / 42 in 2 ms. Teapot rim and body (first 12
patches, each on its own) at delta = 0.05: 924 curves along the profile (length 765) /
340 around (935), in 15 / 5 ms. Target: no more curves and length, within 2x the time.

Usage: python bench/bench_toolpath.py [--repeat N]
"""
import argparse

import _common  # noqa: F401  (puts the repository root on sys.path)
import numpy as np
from _common import median_ms

from core import samples
from core.toolpath import adaptive_isocurves, uniform_isocurves
from tests.helpers.toolpath_surfaces import teapot_body, wavy_issue

# (label, C curves, C length, C ms); constant u = our direction 'v' (curves run along v)
PEER = {("wavy", 0.01, "v"): (240, 188.9, 10.5), ("wavy", 0.01, "u"): (231, 198.3, 10.5),
        ("wavy", 0.05, "v"): (50, None, 2.0), ("wavy", 0.05, "u"): (42, None, 2.0),
        ("teapot12", 0.05, "u"): (924, 765.0, 15.0), ("teapot12", 0.05, "v"): (340, 935.0, 5.0)}


def run_set(surfaces, delta, direction):
    results = [adaptive_isocurves(s, delta, direction) for s in surfaces]
    return (sum(len(r) for r in results), sum(r.total_length for r in results),
            max(r.max_spacing for r in results))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    cases = {"wavy": [wavy_issue()], "teapot12": samples.teapot()[:12]}
    print(f"{'case':10} {'delta':>6} {'run':>4} {'curves':>7} {'length':>8} {'ms':>7}   "
          f"{'C: curves':>9} {'length':>7} {'ms':>5}   uniform curves / length (ratio)")
    for (name, delta, direction), (pc, pl, pms) in PEER.items():
        surfaces = cases[name]
        count, length, spacing = run_set(surfaces, delta, direction)
        assert spacing <= delta
        ms = median_ms(lambda: run_set(surfaces, delta, direction), args.repeat)
        uni = [uniform_isocurves(s, delta, direction) for s in surfaces]
        ucount, ulength = sum(u[0] for u in uni), sum(u[1] for u in uni)
        print(f"{name:10} {delta:6.2f} {direction:>4} {count:7d} {length:8.1f} {ms:7.1f}   "
              f"{pc:9d} {pl if pl else float('nan'):7.1f} {pms:5.1f}   "
              f"{ucount} / {ulength:.1f} ({ulength / length:.2f}x)")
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


if __name__ == "__main__":
    main()
