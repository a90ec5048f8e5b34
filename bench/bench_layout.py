"""Benchmark of the paper-craft layout (core/layout, thesis 5.3): strip counts, proven
bounds and median times, against the author's C library (IRIT, this machine; issue 12).

- Unit sphere (the standard 9×5 rational quadratic) at ε = 0.01: IRIT 16 strips in 3.6 ms
  (32 the other way), 256 triangles laid out in 3.7 ms, sampled deviation 0.0053.
- Teapot rim and body (first 12 of Newell's patches) at 0.05: IRIT 28 strips in 0.11 ms
  (64 the other way).
- Whole teapot at 1 % of its bounding-box diagonal: target under 0.2 s for the strips,
  under 2 s end to end (tabs, packing, PDF); "missed" is printed when a median misses.
- Developable rulings (rulings='auto'): how many strips are laid out on a ruling
  correspondence, at what bound and twist, and the triangles it costs to unroll them.

Target: no more strips for the same proven bound. Every strip's bound is checked against
the pointwise distance on 10^4 random samples (the tests use 10^5).

Usage: python bench/bench_layout.py [--repeat N]
"""
import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.layout import (ruled_approximation, ruled_approximations, ruled_twist,  # noqa: E402
                         sphere)
from core.layout.unrolling import unroll  # noqa: E402
from core.layout import paper_layout, pdf_bytes  # noqa: E402
from core.layout.paper import directed_strips  # noqa: E402
from core.samples import teapot  # noqa: E402
from bench._common import warm_median_ms  # noqa: E402

IRIT_STRIPS = {"sphere": (16, 32, 3.6), "teapot rim and body": (28, 64, 0.11)}
TEAPOT_TARGET_MS = 200.0  # whole teapot at 1 % of the diagonal, strips only (issue 12)
END_TO_END_TARGET_MS = 2000.0
RNG = np.random.default_rng(1)


def sampled_deviation(surfaces, strips_per_surface, count=10_000):
    worst = 0.0
    for surface, strips in zip(surfaces, strips_per_surface):
        for strip in strips:
            (u0, u1), (v0, v1) = surface.domain
            if strip.direction == "v":
                v0, v1 = strip.span
            else:
                u0, u1 = strip.span
            u, v = RNG.uniform(u0, u1, count), RNG.uniform(v0, v1, count)
            gap = np.linalg.norm(surface(u, v) - strip.surface(u, v), axis=-1).max()
            assert gap <= strip.bound * (1 + 1e-9), (gap, strip.bound)
            worst = max(worst, gap)
    return worst


def _ruling_counts(strips):
    developable = sum(s.ruling == "developable" for s in strips)
    corresponded = sum(s.correspondence is not None for s in strips)
    return f"{developable} developable, {corresponded} of them on a correspondence"


def strips_row(name, surfaces, tol, direction, split, repeat):
    ms, out = warm_median_ms(lambda: ruled_approximations(surfaces, tol, direction, split), repeat)
    count = sum(len(strips) for strips in out)
    bound = max(strip.bound for strips in out for strip in strips)
    dev = sampled_deviation(surfaces, out)
    print(f"  {name:22s} dir {direction} split {split:9s}: {count:3d} strips, bound "
          f"{bound:.4f}, sampled {dev:.4f}, {ms:8.2f} ms")
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    pot = teapot()
    cases = [("sphere", [sphere()], 0.01), ("teapot rim and body", pot[:12], 0.05)]
    # the machine is shared: wall medians mean little above a load of about 1
    print(f"ruled approximation (Alg. 5.2); IRIT: strips one way / the other, ms (load "
          f"average {os.getloadavg()[0]:.1f})")
    for name, surfaces, tol in cases:
        ours, other, ms = IRIT_STRIPS[name]
        print(f"{name} at {tol}: IRIT {ours} strips in {ms} ms ({other} the other way)")
        for split in ("curvature", "middle", "greedy"):
            for direction in ("v", "u"):
                strips_row(name, surfaces, tol, direction, split, args.repeat)
    print("unrolling (Fig. 5.12), chord tolerance = the layout tolerance; IRIT: sphere 256 "
          "triangles in 3.7 ms")
    for name, surfaces, tol in cases:
        for direction in ("v", "u"):
            strips = [ruled_approximation(s, tol, direction, "middle") for s in surfaces]
            ms, pieces = warm_median_ms(lambda: [p for i, st in enumerate(strips)
                                            for p in unroll(st, tol, i)], args.repeat)
            tris = sum(len(p.triangles) for p in pieces)
            print(f"  {name:22s} dir {direction}: {len(pieces):3d} pieces, {tris:5d} triangles,"
                  f" chord bound {max(p.chord_bound for p in pieces):.4f}, worst edge error "
                  f"{max(p.edge_error for p in pieces):.1e}, {ms:8.2f} ms")
    pts = np.concatenate([s.cartesian_coefs().reshape(-1, 3) for s in pot])
    tol = 0.01 * float(np.linalg.norm(pts.max(0) - pts.min(0)))
    print(f"whole teapot at 1 % of the diagonal ({tol:.4f}): target < {TEAPOT_TARGET_MS:g} ms "
          f"(strips only; load average {os.getloadavg()[0]:.1f})")
    for direction in ("u", "v"):  # v: the default of paper_layout and the operator
        for split in ("curvature", "middle", "greedy"):
            strips_row("whole teapot", pot, tol, direction, split, max(1, args.repeat // 2))
    for split in ("curvature", "middle"):  # auto (the demo's choice): both ways, per patch
        for rulings in ("iso", "auto"):
            ms, out = warm_median_ms(lambda: directed_strips(pot, tol, "auto", split, rulings),
                                     max(1, args.repeat // 2))
            strips = [s for st in out[1] for s in st]
            verdict = "met" if ms < TEAPOT_TARGET_MS else "missed"
            print(f"  {'whole teapot':22s} dir auto split {split:9s} rulings {rulings:4s}: "
                  f"{len(strips):3d} strips ({_ruling_counts(strips)}), {ms:8.2f} ms, "
                  f"target {TEAPOT_TARGET_MS:g} ms {verdict}")
    print("developable rulings (rulings='auto'), whole teapot along u: strips laid out on "
          "the correspondence, their bound and twist against the isoparametric strip's")
    ms, out = warm_median_ms(lambda: ruled_approximations(pot, tol, "u", "curvature", "auto"),
                             max(1, args.repeat // 3))
    strips = [s for st in out for s in st]
    used = [s for s in strips if s.correspondence is not None]
    ratio = [s.twist / max(ruled_twist(*s.rails), 1e-300) for s in used]
    print(f"  {len(strips)} strips ({_ruling_counts(strips)}), {ms:8.2f} ms; on a "
          f"correspondence: bound / iso bound up to "
          f"{max(s.bound / max(s.iso_bound, 1e-300) for s in used):.2f}, twist / iso twist "
          f"{min(ratio):.3f}-{max(ratio):.3f}, worst bound {max(s.bound for s in strips):.4f}")
    for rulings in ("iso", "auto"):
        chosen = ruled_approximations(pot, tol, "u", "curvature", rulings)
        ms, pieces = warm_median_ms(lambda: [p for i, st in enumerate(chosen)
                                             for p in unroll(st, tol, i)], max(1, args.repeat // 3))
        print(f"  unrolling rulings {rulings:4s}: {len(pieces)} pieces, "
              f"{sum(len(p.triangles) for p in pieces)} triangles, chord bound "
              f"{max(p.chord_bound for p in pieces):.4f}, worst edge error "
              f"{max(p.edge_error for p in pieces):.1e}, {ms:8.2f} ms")
    print("end to end (strips, unrolling, seams, tabs, packing on A4, PDF): target < 2 s")
    for name, surfaces, t, size, ways in (("sphere", [sphere()], 0.01, 100.0, ("v",)),
                                          ("whole teapot", pot, tol, 150.0, ("v", "u", "auto"))):
        for split, way, rulings in [(split, way, rulings) for way in ways
                                    for split in ("curvature", "middle")
                                    for rulings in ("auto", "iso")]:
            ms, out = warm_median_ms(lambda: (lambda L: (L, pdf_bytes(L.pages)))(
                paper_layout(surfaces, t, way, size=size, split=split, rulings=rulings)),
                max(1, args.repeat // 3))
            layout, pdf = out
            verdict = "met" if ms < END_TO_END_TARGET_MS else "missed"
            print(f"  {name:14s} dir {way:4s} split {split:9s} rulings {rulings:4s}: "
                  f"{layout.strip_count} strips, {len(layout.pieces)} pieces, "
                  f"{len(layout.pages)} pages, PDF {len(pdf) // 1024} kB, bound "
                  f"{layout.bound:.4f}, twist {layout.twist:.3g}, {ms:8.1f} ms, target "
                  f"{END_TO_END_TARGET_MS:g} ms {verdict}")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - start:.1f} s")
