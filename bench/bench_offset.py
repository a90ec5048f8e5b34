"""Benchmark of error-bounded offsets (core/offset.py, thesis ch. 3): control points and
median times, against the author's C library (IRIT 11, gcc -O3, this machine; anchors.md).

Curve: planar cubic with 10 control points in the unit square (uniform knots), offset by
d = 0.1 to 1e-4 in distance. IRIT: subdivision 445 control points in 2.1 ms; adaptive
refinement 195 control points in 45 ms, and then 3.9e-4 in distance (it bounds the squared
error). Target: fewer than 195 control points with the tolerance met, under 5 ms.

Surface: the 10×10 bicubic wavy sample (core.samples.wavy_surface, 4 units wide) offset
by 5 % of its size to 1e-3 of its size. Target: under 1 s.

Every result is checked on 10^5 random samples: the sampled error |‖O − C‖ − d| must stay
below the reported bound, the bound below the tolerance.

Usage: python bench/bench_offset.py [--repeat N]
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core import Spline, basis  # noqa: E402
from core.offset import offset, trimmed_offset  # noqa: E402
from core.samples import wavy_surface  # noqa: E402

from bench._common import versus, warm_median_ms  # noqa: E402

# issue 15, measured on this machine: the C library's subdivision offset of this cubic,
# 0.18 ms at 58 points (its adaptive mode: 32 points, missing the tolerance); targets:
# < 1 ms at no more control points than before (88), the bound proven; the 10x10 surface
# refine offset no slower than before (14.1 ms, unloaded machine)
ISSUE15 = {"curve_ms": 0.18, "curve_target_ms": 1.0, "curve_points": 88,
           "surface_before_ms": 14.1}

IRIT = {"subdivision": (445, 2.1, "meets tol"),
        "adaptive refinement": (195, 45.0, "misses tol: 3.9e-4 in distance")}


def curve():
    t = np.linspace(0.0, 1.0, 10)
    ctrl = np.stack([t, 0.3 * np.sin(2 * np.pi * t) + 0.1 * np.cos(5 * t)], axis=1)
    return Spline(basis.uniform_knots(0.0, 1.0, 4, 10), ctrl)


def sampled(src, off, d):
    rng = np.random.default_rng(0)
    params = [rng.uniform(lo, hi, 100_000) for lo, hi in src.domain]
    return float(np.abs(np.linalg.norm(off(*params) - src(*params), axis=-1) - d).max())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=31)
    args = parser.parse_args()

    c, d, tol = curve(), 0.1, 1e-4
    print(f"planar cubic, 10 control points, d = {d}, tol = {tol:g} (distance)")
    print(f"{'method':<28}{'points':>8}{'median ms':>12}{'bound':>11}{'sampled':>11}")
    for name, (pts, ms, note) in IRIT.items():
        print(f"{'IRIT ' + name:<28}{pts:>8}{ms:>12.2f}{'':>11}{'':>11}   {note}")
    verdicts = []
    for method in ("refine", "perturb"):
        ms, (off, bound) = warm_median_ms(lambda: offset(c, d, tol, method=method), args.repeat)
        err = sampled(c, off, d)
        ok = "ok" if err <= bound <= tol else "FAILED"
        if method == "refine":
            verdicts.append(("cubic offset, refine (%d points, bound %s)" % (off.shape[0], ok),
                             ms, ISSUE15["curve_ms"], ISSUE15["curve_target_ms"],
                             off.shape[0] <= ISSUE15["curve_points"] and ok == "ok"))
        print(f"{'freeform ' + method:<28}{off.shape[0]:>8}{ms:>12.2f}{bound:>11.3g}"
              f"{err:>11.3g}   {ok}; target < 195 points, < 5 ms")

    s = wavy_surface()
    size = float(np.ptp(s.cartesian_coefs().reshape(-1, 3), axis=0).max())
    d, tol = 0.05 * size, 1e-3 * size
    print(f"\nbicubic 10x10 wavy surface, size {size:g}, d = {d:g}, tol = {tol:g}")
    print(f"{'method':<28}{'points':>8}{'median ms':>12}{'bound':>11}{'sampled':>11}")
    for method in ("refine", "perturb"):
        ms, (off, bound) = warm_median_ms(lambda: offset(s, d, tol, method=method), args.repeat)
        err = sampled(s, off, d)
        ok = "ok" if err <= bound <= tol else "FAILED"
        if method == "refine":
            verdicts.append((f"10x10 surface offset, refine (bound {ok})", ms, None,
                             ISSUE15["surface_before_ms"] * 1.05, ok == "ok"))
        shape = "x".join(map(str, off.shape))
        print(f"{'freeform ' + method:<28}{shape:>8}{ms:>12.1f}{bound:>11.3g}{err:>11.3g}"
              f"   {ok}; target < 1000 ms")

    print("\nissue 15 targets (surface: no slower than before, within 5 % noise):")
    for label, ms, peer, target, extra in verdicts:
        versus(label, ms, peer, target, extra_ok=extra)

    r2 = np.sqrt(0.5)
    pts = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                    (1, 0)], float) * [1.0, 0.4]
    w = np.array([1, r2, 1, r2, 1, r2, 1, r2, 1])
    ell = Spline(np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float),
                 np.concatenate([pts * w[:, None], w[:, None]], axis=1), True)
    ms, (pieces, bound) = warm_median_ms(lambda: trimmed_offset(ell, 0.25, 1e-4),
                                    max(3, args.repeat // 4))
    print(f"\ntrimmed inner offset of an ellipse (local loops), d = 0.25, tol = 1e-4: "
          f"{len(pieces)} pieces, {ms:.1f} ms (IRIT's global trimming: 1.96 s on a "
          f"361-point offset)")


if __name__ == "__main__":
    main()
